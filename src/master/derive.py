"""Derived scenarios: an SSD written from another with components removed or parameters bound.

A study's variants (the model without one domain, with one switch changed) are SSP
scenarios of their own, so the master needs to know nothing about them and each can
be rerun by hand. :func:`derive_scenario` edits the given ``.ssd``:

- each dropped ``ssd:Component`` goes, with every ``ssd:Connection`` to or from it
  (the inputs it fed keep their start values), its names in the master's settings
  (``order``; ``convergenceVariables`` and ``outputs`` entries that no longer name a
  connected input or match a variable) and the inline ``ssv:Parameter`` values that
  name it;
- each binding is added in one system-level ``ssv:ParameterSet`` (the system level
  takes precedence over a component's bindings, a later binding over earlier ones),
  and any value the master's own annotation gave the same name is removed (the
  annotation would override it);
- relative FMU and ``.ssv`` sources are rewritten for the new file's folder;
- XML comments of the original are not carried over (they may describe what was
  removed); a comment at the top says what the file was derived from.

The result is read back with :func:`master.read_scenario` before it is returned, so a
variant the master cannot run is refused with the reader's message.
"""
from __future__ import annotations

import os
import re
import urllib.parse
import xml.etree.ElementTree as ET
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any, Mapping

from .errors import InvalidScenarioError, UnknownComponentError, UnknownParameterError
from .settings import ANNOTATION_TYPE, SETTINGS_ATTRIBUTES
from .ssp import NS, _q, read_scenario
from .values import coerce, settable_variable

_DERIVED_SET = "derived"


def derive_scenario(source: str | Path, target: str | Path, *, drop: tuple[str, ...] | list[str] = (),
                    bindings: Mapping[str, Any] | None = None, description: str = "") -> Path:
    """Write ``target``, the ``.ssd`` ``source`` without the components ``drop`` and with
    ``bindings`` ({"Component.variable": value}) bound; return ``target``.

    Unknown components or parameters, and a packed ``.ssp``, are refused (a ScenarioError
    naming them) before anything is written. ``description`` goes in the top comment.
    """
    source, target = Path(source), Path(target)
    bindings = dict(bindings or {})
    if source.is_dir() or source.suffix.lower() != ".ssd":
        raise InvalidScenarioError("a variant is derived from an .ssd file (unpack a .ssp archive first)",
                                   file=source)
    with read_scenario(source) as scenario:
        for name in drop:
            if name not in scenario.components:
                raise UnknownComponentError(f"cannot drop unknown component '{name}' (components: "
                                            f"{', '.join(scenario.components)})", file=source, name=name)
        typed = {}
        for qualified, value in bindings.items():
            split = scenario.split_name(qualified)
            if split is None or split[0].name in drop:
                raise UnknownParameterError(f"cannot bind '{qualified}': no such 'component.variable' "
                                            f"(components: {', '.join(c for c in scenario.components if c not in drop)})",
                                            file=source, name=qualified)
            component, variable_name = split
            variable = settable_variable(component, variable_name, qualified=qualified, file=source)
            typed[qualified] = (variable.type, coerce(value, variable.type, what=qualified, file=source))
        kept = [c for c in scenario.components.values() if c.name not in drop]
        variable_names = [f"{c.name}.{v.name}" for c in kept for v in c.model_description.modelVariables]
        variable_names += [n for n, c in scenario.connectors.items() if c.kind == "output"]
        connected_inputs = {c.end for c in scenario.connections
                            if c.start_element not in drop and c.end_element not in drop}

    _register_prefixes(source)
    tree = ET.parse(source)  # (the default parser drops comments)
    root = tree.getroot()
    system = root.find("ssd:System", NS)
    gone = {*drop}

    def names_gone(qualified: str) -> bool:
        return qualified in typed or any(qualified.startswith(f"{name}.") for name in gone)

    elements = system.find("ssd:Elements", NS)
    for component in list(elements):
        if component.get("name") in gone:
            elements.remove(component)
    connections = system.find("ssd:Connections", NS)
    if connections is not None:
        for connection in list(connections):
            if connection.get("startElement") in gone or connection.get("endElement") in gone:
                connections.remove(connection)
    for binding in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = binding.get("prefix", "") or ""
        for parameters in binding.findall("ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters", NS):
            _remove_parameters(parameters, lambda name: names_gone(prefix + name))
    for annotation in root.iter(_q("ssc", "Annotation")):
        if annotation.get("type") != ANNOTATION_TYPE or len(annotation) != 1:
            continue
        settings = annotation[0]
        _filter_names(settings, "order", lambda name: name not in gone)
        _filter_names(settings, "convergenceVariables", lambda name: name in connected_inputs)
        _filter_names(settings, "outputs", lambda pattern: any(fnmatchcase(n, pattern) for n in variable_names))
        for parameters in settings.findall("ssv:ParameterSet/ssv:Parameters", NS):
            _remove_parameters(parameters, names_gone)
    _rebase_sources(root, source.parent, target.parent)
    if typed:
        _add_system_binding(system, typed)

    what = description or ", ".join([*(f"{name} removed" for name in drop),
                                     *(f"{name} = {_text(value)}" for name, (_, value) in typed.items())])
    root.insert(0, ET.Comment(f" Derived from {source} ({what or 'unchanged'}); "
                              f"rerun: pantocat run {target.name} ".replace("--", "- -")))
    ET.indent(tree, space="  ")
    target.parent.mkdir(parents=True, exist_ok=True)
    tree.write(target, encoding="UTF-8", xml_declaration=True)
    read_scenario(target).close()  # refuses a variant the master cannot run, naming the file
    return target


def _register_prefixes(path: Path) -> None:
    """Keep the document's own namespace prefixes (ssd, ssc, ssv and the annotations') on writing."""
    for _event, (prefix, uri) in ET.iterparse(path, events=("start-ns",)):
        if prefix and not prefix.startswith("ns"):  # (ElementTree reserves ns0, ns1, ...)
            ET.register_namespace(prefix, uri)


def _remove_parameters(parameters: ET.Element, gone) -> None:
    for parameter in list(parameters):
        if parameter.tag == _q("ssv", "Parameter") and gone(parameter.get("name", "")):
            parameters.remove(parameter)


def _filter_names(settings: ET.Element, attribute: str, keep) -> None:
    """Keep the entries of a names setting (``order``, ...) that ``keep``; none left: the default."""
    assert SETTINGS_ATTRIBUTES[attribute][1] == "names", attribute
    if attribute not in settings.attrib:
        return
    entries = [entry for entry in re.split(r"[\s,]+", settings.get(attribute).strip()) if entry and keep(entry)]
    if entries:
        settings.set(attribute, " ".join(entries))
    else:
        del settings.attrib[attribute]


def _rebase_sources(root: ET.Element, old_base: Path, new_base: Path) -> None:
    """Rewrite every relative ``source`` (FMUs, .ssv files) from ``old_base`` to ``new_base``."""
    for element in root.iter():
        uri = element.get("source")
        if not uri or len(urllib.parse.urlsplit(uri).scheme) > 1:
            continue  # absent, or a file: (or other) URI that does not depend on the folder
        path = Path(urllib.parse.unquote(uri))
        if path.is_absolute():
            continue
        moved = os.path.relpath((old_base / path).resolve(), new_base.resolve())
        element.set("source", urllib.parse.quote(Path(moved).as_posix()))


def _add_system_binding(system: ET.Element, typed: dict[str, tuple[str, Any]]) -> None:
    bindings = system.find("ssd:ParameterBindings", NS)
    if bindings is None:
        bindings = ET.Element(_q("ssd", "ParameterBindings"))
        # SSD schema order: Connectors, ElementGeometry, ParameterBindings, then Elements
        place = next((k for k, child in enumerate(system)
                      if child.tag not in (_q("ssd", "Connectors"), _q("ssd", "ElementGeometry"))), len(system))
        system.insert(place, bindings)
    binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
    values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
    parameter_set = ET.SubElement(values, _q("ssv", "ParameterSet"), {"version": "1.0", "name": _DERIVED_SET})
    parameters = ET.SubElement(parameter_set, _q("ssv", "Parameters"))
    for name, (type_, value) in typed.items():
        parameter = ET.SubElement(parameters, _q("ssv", "Parameter"), {"name": name})
        ET.SubElement(parameter, _q("ssv", type_), {"value": _text(value)})


def _text(value: Any) -> str:
    """An FMI value as SSP text (``true``, ``1e-06``, ``3``).

    >>> _text(True), _text(1e-6), _text(3), _text("a")
    ('true', '1e-06', '3', 'a')
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


__all__ = ["derive_scenario"]
