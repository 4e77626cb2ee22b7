"""SSP 1.0: read a system structure (``.ssd``, or a packed ``.ssp``) into a :class:`Scenario`.

Read with :mod:`xml.etree.ElementTree`; FMU model descriptions with fmpy's
``read_model_description``. Supported (names as in the standard):

- ``ssd:SystemStructureDescription/ssd:System`` with ``ssd:Elements/ssd:Component``
  (``name``, ``source``: a relative URI resolved against the SSD's folder, ``type``
  ``application/x-fmu-sharedlibrary``), ``ssd:Connectors/ssd:Connector`` (``name``,
  ``kind`` input | output | parameter | calculatedParameter, type element
  ``ssc:Real`` | ``ssc:Integer`` | ``ssc:Boolean`` | ``ssc:String``),
  ``ssd:Connections/ssd:Connection`` (``startElement`` / ``endElement`` absent for a
  system connector; optional ``ssc:LinearTransformation``);
- ``ssd:ParameterBindings/ssd:ParameterBinding`` on the system and on components,
  inline (``ssd:ParameterValues/ssv:ParameterSet``) or in an ``.ssv`` file (``source``),
  with ``prefix``; precedence as the standard says: later bindings of one element over
  earlier ones, system level over component level;
- ``ssd:DefaultExperiment`` (``startTime``, ``stopTime``);
- the master's settings: ``ssc:Annotation type="org.pantocat.master"`` (see README.md).

Not supported (refused with a clear error): nested ``ssd:System`` elements, signal
dictionaries, parameter mappings (``.ssm``), ``kind="inout"``, Enumeration and Binary
connectors, mapping transformations other than ``ssc:LinearTransformation``.
"""
from __future__ import annotations

import math
import tempfile
import urllib.parse
import urllib.request
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description

from . import archive
from .errors import (InvalidScenarioError, MissingFileError, NotXMLError, ScenarioError,
                     SettingsError, TypeMismatchError, UnknownComponentError,
                     UnknownConnectorError, UnknownParameterError)
from .settings import ANNOTATION_TYPE, SETTINGS_ATTRIBUTES, MasterSettings, _setting_value, check_settings
from .values import TYPES, parse_value, settable_variable

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
}
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
KINDS = ("input", "output", "parameter", "calculatedParameter")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


# --------------------------------------------------------------------------- data model

@dataclass
class Connector:
    """``ssd:Connector`` of a component or of the system."""
    name: str
    kind: str
    type: str | None  # Real | Integer | Boolean | String (None: taken from the FMU)
    unit: str | None = None


@dataclass
class BoundValue:
    """A value from a parameter binding (or an override), and where it came from."""
    value: Any
    type: str
    origin: str


@dataclass
class Component:
    """``ssd:Component``: one FMU instance."""
    name: str
    source: str              # the URI as written
    path: Path               # the FMU file it resolves to
    model_description: Any   # fmpy.model_description.ModelDescription
    connectors: dict[str, Connector]
    parameters: dict[str, BoundValue] = field(default_factory=dict)
    variables: dict[str, Any] = field(init=False, repr=False)  # name -> fmpy ScalarVariable

    def __post_init__(self):
        self.variables = {v.name: v for v in self.model_description.modelVariables}

    @property
    def can_get_and_set_fmu_state(self) -> bool:
        return bool(self.model_description.coSimulation.canGetAndSetFMUstate)


@dataclass
class Connection:
    """``ssd:Connection``; ``None`` as element means a connector of the system."""
    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    factor: float = 1.0
    offset: float = 0.0

    @property
    def start(self) -> str:
        return _qualified(self.start_element, self.start_connector)

    @property
    def end(self) -> str:
        return _qualified(self.end_element, self.end_connector)

    def __str__(self) -> str:
        return f"{self.start} -> {self.end}"


def _qualified(element: str | None, connector: str) -> str:
    return connector if element is None else f"{element}.{connector}"


@dataclass
class DefaultExperiment:
    """``ssd:DefaultExperiment``."""
    start_time: float = 0.0
    stop_time: float | None = None


@dataclass
class Scenario:
    """A system structure read from an SSD: the input of :func:`master.simulate`."""
    path: Path                                   # the .ssd or .ssp that was read
    ssd_path: Path                               # the SystemStructure.ssd actually parsed
    name: str                                    # ssd:System name
    components: dict[str, Component]             # in document order
    connectors: dict[str, Connector]             # the system's own connectors
    connections: list[Connection]
    system_values: dict[str, BoundValue]         # values bound to system connectors
    default_experiment: DefaultExperiment
    settings: MasterSettings
    _tempdir: Any = field(default=None, repr=False)

    # -- derived names -----------------------------------------------------
    def connected_inputs(self) -> list[str]:
        """``component.variable`` of every component input fed by a connection."""
        out = []
        for c in self.connections:
            if c.end_element is not None:
                kind = self.components[c.end_element].connectors[c.end_connector].kind
                if kind == "input":
                    out.append(c.end)
        return out

    def output_names(self) -> list[str]:
        """``component.variable`` of every output of every component."""
        return [f"{comp.name}.{v.name}" for comp in self.components.values()
                for v in comp.model_description.modelVariables if v.causality == "output"]

    def variable_names(self) -> list[str]:
        return [f"{comp.name}.{v.name}" for comp in self.components.values()
                for v in comp.model_description.modelVariables]

    def split_name(self, qualified: str) -> tuple[Component, str] | None:
        """``"A.body.m"`` -> (component A, ``"body.m"``); longest component name first."""
        return _split(self.components, qualified)

    # -- lifetime ------------------------------------------------------------
    def close(self) -> None:
        """Remove the folder a packed ``.ssp`` was extracted to."""
        if self._tempdir is not None:
            self._tempdir.cleanup()
            self._tempdir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --------------------------------------------------------------------------- reading

class _Reader:
    """Holds what is needed to name files in messages while one scenario is read."""

    def __init__(self, given: Path, ssd: Path, packed_root: Path | None):
        self.given = given
        self.ssd = ssd
        self.packed_root = packed_root

    def show(self, path: Path) -> str:
        """How a file is named in messages (inside a .ssp: ``model.ssp/resources/a.fmu``)."""
        if self.packed_root is not None:
            try:
                rel = Path(path).resolve().relative_to(self.packed_root.resolve())
                return f"{self.given}/{rel.as_posix()}"
            except ValueError:
                pass
        return str(path)

    @property
    def ssd_name(self) -> str:
        return self.show(self.ssd)

    def resolve(self, uri: str, base: Path, element: str) -> Path:
        parts = urllib.parse.urlsplit(uri)
        if parts.scheme == "file":
            path = Path(urllib.request.url2pathname(parts.path))
        elif len(parts.scheme) > 1:
            raise InvalidScenarioError(
                f"source '{uri}': only relative URIs and file: URIs are supported",
                file=self.ssd_name, element=element, name=uri)
        else:
            path = Path(urllib.parse.unquote(uri))
            if not path.is_absolute():
                path = base / path
        if self.packed_root is not None:
            root = self.packed_root.resolve()
            target = path.resolve()
            if target != root and root not in target.parents:
                raise InvalidScenarioError(
                    f"source '{uri}' points outside the archive", file=self.ssd_name,
                    element=element, name=uri)
        return path


def parse_xml(path: Path, shown: str, expected: str) -> ET.Element:
    """Parse ``path``; its root must be ``expected`` (``prefix:Tag``)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise NotXMLError(f"not well-formed XML ({err})", file=shown) from None
    except OSError as err:
        raise MissingFileError(f"cannot be read ({err.strerror})", file=shown) from None
    prefix, tag = expected.split(":")
    if root.tag != _q(prefix, tag):
        raise NotXMLError(
            f"root element is '{root.tag}', expected {expected} ({NS[prefix]})", file=shown)
    return root


def _type_element(elem: ET.Element, prefix: str) -> tuple[str | None, str | None, ET.Element | None]:
    for child in elem:
        for t in TYPES + ("Enumeration", "Binary"):
            if child.tag == _q(prefix, t):
                return t, child.get("unit"), child
    return None, None, None


def _find_annotations(root: ET.Element) -> list[ET.Element]:
    found = []
    system = root.find("ssd:System", NS)
    places = [root, system, root.find("ssd:DefaultExperiment", NS)]
    for place in places:
        if place is None:
            continue
        for ann in place.findall("ssd:Annotations/ssc:Annotation", NS):
            if ann.get("type") == ANNOTATION_TYPE:
                found.append(ann)
    return found


def read_scenario(path: str | Path) -> Scenario:
    """Read an ``.ssd`` file, or an ``.ssp`` archive with ``SystemStructure.ssd`` at its root."""
    path = Path(path)
    if not path.exists():
        raise MissingFileError("file not found", file=path)
    tempdir = None
    packed_root = None
    if path.is_dir():
        ssd_path = path / "SystemStructure.ssd"
        if not ssd_path.is_file():
            raise MissingFileError("folder has no SystemStructure.ssd", file=path)
    elif path.suffix.lower() == ".ssp" or (path.suffix.lower() != ".ssd" and zipfile.is_zipfile(path)):
        names = archive.check_archive(path)
        if "SystemStructure.ssd" not in names:
            raise InvalidScenarioError("archive has no SystemStructure.ssd at its root", file=path)
        tempdir = tempfile.TemporaryDirectory(prefix="pantocat_ssp_")
        packed_root = Path(tempdir.name)
        try:
            archive.extract(path, packed_root)
        except BaseException:
            tempdir.cleanup()
            raise
        ssd_path = packed_root / "SystemStructure.ssd"
    else:
        ssd_path = path
    try:
        scenario = _read_ssd(_Reader(path, ssd_path, packed_root))
    except BaseException:
        if tempdir is not None:
            tempdir.cleanup()
        raise
    scenario.path = path
    scenario._tempdir = tempdir
    return scenario


def _read_ssd(r: _Reader) -> Scenario:
    root = parse_xml(r.ssd, r.ssd_name, "ssd:SystemStructureDescription")
    system = root.find("ssd:System", NS)
    if system is None:
        raise InvalidScenarioError("no ssd:System element", file=r.ssd_name)
    base = r.ssd.parent
    sys_name = system.get("name", "")

    # -- elements
    components: dict[str, Component] = {}
    pending_bindings: list[tuple[str | None, ET.Element]] = []
    elements = system.find("ssd:Elements", NS)
    for elem in (list(elements) if elements is not None else []):
        if elem.tag == _q("ssd", "Component"):
            comp, bindings = _read_component(r, elem, base)
            if comp.name in components:
                raise InvalidScenarioError(f"duplicate component name '{comp.name}'",
                                           file=r.ssd_name, element="ssd:Elements", name=comp.name)
            components[comp.name] = comp
            pending_bindings.extend((comp.name, b) for b in bindings)
        elif elem.tag in (_q("ssd", "System"), _q("ssd", "SignalDictionaryReference")):
            local = elem.tag.split("}")[1]
            raise InvalidScenarioError(
                f"ssd:{local} '{elem.get('name')}' inside ssd:Elements is not supported "
                "(flat systems of ssd:Component only)", file=r.ssd_name, element="ssd:Elements",
                name=elem.get("name"))
    if not components:
        raise InvalidScenarioError("the system has no ssd:Component", file=r.ssd_name,
                                   element=f"ssd:System '{sys_name}'")

    # -- system connectors
    sys_connectors: dict[str, Connector] = {}
    for c in system.findall("ssd:Connectors/ssd:Connector", NS):
        conn = _read_connector(r, c, f"ssd:System '{sys_name}'")
        sys_connectors[conn.name] = conn

    if system.find("ssd:SignalDictionaries", NS) is not None:
        raise InvalidScenarioError("ssd:SignalDictionaries are not supported", file=r.ssd_name,
                                   element=f"ssd:System '{sys_name}'")

    # -- connections
    connections = _read_connections(r, system, components, sys_connectors)

    # -- parameter bindings: component level first, then system level (takes precedence)
    system_values: dict[str, BoundValue] = {}
    for comp_name, binding in pending_bindings:
        comp = components[comp_name]
        for name, bound, where in _read_binding(r, binding, base, f"ssd:Component '{comp_name}'"):
            _bind_component(r, comp, name, bound, where)
    for binding in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        for name, bound, where in _read_binding(r, binding, base, f"ssd:System '{sys_name}'"):
            _bind_system_level(r, components, sys_connectors, system_values, name, bound, where)

    # -- default experiment
    experiment = DefaultExperiment()
    de = root.find("ssd:DefaultExperiment", NS)
    if de is not None:
        for attr, fname in (("startTime", "start_time"), ("stopTime", "stop_time")):
            if de.get(attr) is not None:
                value = parse_value(de.get(attr), "Real", file=r.ssd_name,
                                    element="ssd:DefaultExperiment", name=attr)
                if not math.isfinite(value):
                    raise InvalidScenarioError(f"{attr} must be a finite number of seconds (got {de.get(attr)})",
                                               file=r.ssd_name, element="ssd:DefaultExperiment", name=attr)
                setattr(experiment, fname, value)

    # -- master settings
    annotations = _find_annotations(root)
    if len(annotations) > 1:
        raise SettingsError(f"{len(annotations)} annotations of type '{ANNOTATION_TYPE}'; "
                            "expected at most one", file=r.ssd_name,
                            element=f"ssc:Annotation type='{ANNOTATION_TYPE}'")
    settings = MasterSettings()
    if annotations:
        settings, own_values = _read_settings(r, annotations[0])
        for name, bound, where in own_values:  # after the SSD's bindings: they take precedence
            _bind_system_level(r, components, sys_connectors, system_values, name, bound, where)

    scenario = Scenario(path=r.given, ssd_path=r.ssd, name=sys_name, components=components,
                        connectors=sys_connectors, connections=connections,
                        system_values=system_values, default_experiment=experiment,
                        settings=settings)
    check_settings(scenario, settings, file=r.ssd_name)
    return scenario


def _bind_system_level(r, components, sys_connectors, system_values, name: str, bound: BoundValue, where):
    """Bind ``name`` (a system connector or 'component.variable') as a system-level binding does."""
    if name in sys_connectors:
        conn = sys_connectors[name]
        if conn.type is not None and conn.type != bound.type and not (
                conn.type == "Real" and bound.type == "Integer"):
            raise TypeMismatchError(
                f"system connector '{name}' is {conn.type}, the bound value is "
                f"{bound.type}", file=where[0], element=where[1], name=name)
        system_values[name] = bound
        return
    split = _split(components, name)
    if split is None:
        raise UnknownParameterError(
            f"parameter '{name}' names neither a system connector nor "
            f"'component.variable' (components: {', '.join(components)})",
            file=where[0], element=where[1], name=name)
    comp, var = split
    _bind_component(r, comp, var, bound, where, qualified=name)


def _split(components: dict[str, Component], qualified: str):
    for comp_name in sorted(components, key=len, reverse=True):
        if qualified.startswith(comp_name + "."):
            return components[comp_name], qualified[len(comp_name) + 1:]
    return None


def _read_component(r: _Reader, elem: ET.Element, base: Path):
    name = elem.get("name")
    if not name:
        raise InvalidScenarioError("ssd:Component without a name", file=r.ssd_name,
                                   element="ssd:Elements")
    where = f"ssd:Component '{name}'"
    ctype = elem.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        raise InvalidScenarioError(f"type '{ctype}' is not supported (only {FMU_TYPE})",
                                   file=r.ssd_name, element=where, name=name)
    source = elem.get("source")
    if not source:
        raise InvalidScenarioError("no source attribute", file=r.ssd_name, element=where,
                                   name=name)
    fmu = r.resolve(source, base, where)
    if fmu.is_dir():
        raise MissingFileError(f"FMU '{source}' is a folder, not an .fmu file ({r.show(fmu)})",
                               file=r.ssd_name, element=where, name=source)
    if not fmu.is_file():
        raise MissingFileError(f"FMU '{source}' not found (looked for {r.show(fmu)})",
                               file=r.ssd_name, element=where, name=source)
    archive.check_archive(fmu)  # zip-slip and "is a ZIP", before anything is extracted
    try:
        md = read_model_description(str(fmu))
    except ScenarioError:
        raise
    except Exception as err:  # fmpy raises plain exceptions for bad model descriptions
        raise InvalidScenarioError(f"cannot read the FMU's modelDescription.xml: {err}",
                                   file=r.show(fmu), element=where, name=name) from None
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise InvalidScenarioError(
            f"FMU '{source}' is not an FMI 2.0 co-simulation FMU "
            f"(fmiVersion {md.fmiVersion}, co-simulation: {md.coSimulation is not None})",
            file=r.ssd_name, element=where, name=name)
    variables = {v.name: v for v in md.modelVariables}
    connectors: dict[str, Connector] = {}
    for c in elem.findall("ssd:Connectors/ssd:Connector", NS):
        conn = _read_connector(r, c, where)
        cwhere = f"ssd:Connector '{conn.name}' of component '{name}'"
        var = variables.get(conn.name)
        if var is None:
            raise UnknownConnectorError(
                f"FMU '{source}' has no variable '{conn.name}'", file=r.ssd_name,
                element=cwhere, name=f"{name}.{conn.name}")
        fmu_type = var.type
        if conn.type is None:
            conn.type = fmu_type
        elif conn.type != fmu_type:
            raise TypeMismatchError(
                f"declared ssc:{conn.type}, the FMU variable is {fmu_type}",
                file=r.ssd_name, element=cwhere, name=f"{name}.{conn.name}")
        if conn.kind != var.causality:
            raise InvalidScenarioError(
                f"kind '{conn.kind}' does not match the FMU variable's causality "
                f"'{var.causality}'", file=r.ssd_name, element=cwhere,
                name=f"{name}.{conn.name}")
        if conn.name in connectors:
            raise InvalidScenarioError("duplicate connector", file=r.ssd_name, element=cwhere,
                                       name=f"{name}.{conn.name}")
        connectors[conn.name] = conn
    bindings = elem.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)
    comp = Component(name=name, source=source, path=fmu, model_description=md,
                     connectors=connectors)
    return comp, bindings


def _read_connector(r: _Reader, c: ET.Element, owner: str) -> Connector:
    name = c.get("name")
    if not name:
        raise InvalidScenarioError("ssd:Connector without a name", file=r.ssd_name, element=owner)
    kind = c.get("kind")
    where = f"ssd:Connector '{name}' of {owner}"
    if kind not in KINDS:
        raise InvalidScenarioError(
            f"kind '{kind}' is not supported (expected one of {', '.join(KINDS)})",
            file=r.ssd_name, element=where, name=name)
    type_, unit, _ = _type_element(c, "ssc")
    if type_ in ("Enumeration", "Binary"):
        raise InvalidScenarioError(f"connector type ssc:{type_} is not supported",
                                   file=r.ssd_name, element=where, name=name)
    return Connector(name=name, kind=kind, type=type_, unit=unit)


def _read_connections(r, system, components, sys_connectors) -> list[Connection]:
    connections = []
    fed: dict[str, Connection] = {}
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        conn = Connection(c.get("startElement"), c.get("startConnector") or "",
                          c.get("endElement"), c.get("endConnector") or "")
        where = f"ssd:Connection '{conn}'"
        ends = []
        for role, element, connector in (("start", conn.start_element, conn.start_connector),
                                         ("end", conn.end_element, conn.end_connector)):
            if not connector:
                raise InvalidScenarioError(f"no {role}Connector attribute", file=r.ssd_name,
                                           element=where)
            if element is None:
                found = sys_connectors.get(connector)
                if found is None:
                    raise UnknownConnectorError(
                        f"'{connector}' is not a connector of the system "
                        f"(system connectors: {', '.join(sys_connectors) or 'none'})",
                        file=r.ssd_name, element=where, name=connector)
                source_kinds, sink_kinds = ("input", "parameter"), ("output",)
            else:
                comp = components.get(element)
                if comp is None:
                    raise UnknownComponentError(
                        f"unknown component '{element}' (components: {', '.join(components)})",
                        file=r.ssd_name, element=where, name=element)
                found = comp.connectors.get(connector)
                if found is None:
                    hint = ("it is a variable of the FMU but not declared in the component's "
                            "ssd:Connectors" if connector in comp.variables
                            else f"connectors: {', '.join(comp.connectors) or 'none'}")
                    raise UnknownConnectorError(
                        f"component '{element}' has no connector '{connector}' ({hint})",
                        file=r.ssd_name, element=where, name=f"{element}.{connector}")
                source_kinds, sink_kinds = ("output", "calculatedParameter"), ("input", "parameter")
            allowed = source_kinds if role == "start" else sink_kinds
            if found.kind not in allowed:
                raise InvalidScenarioError(
                    f"{role} '{_qualified(element, connector)}' has kind '{found.kind}'; a "
                    f"connection {role} {'on a component' if element else 'on the system'} "
                    f"must be {' or '.join(allowed)}", file=r.ssd_name, element=where,
                    name=_qualified(element, connector))
            ends.append(found)
        start, end = ends
        if start.type is None and end.type is not None:
            start.type = end.type
        if end.type is None and start.type is not None:
            end.type = start.type
        if start.type != end.type:
            raise TypeMismatchError(
                f"types differ: '{conn.start}' is {start.type}, '{conn.end}' is {end.type}",
                file=r.ssd_name, element=where, name=conn.end)
        transformation = None
        for child in c:
            local = child.tag.split("}")[-1]
            if local == "LinearTransformation":
                transformation = child
            elif local.endswith("MappingTransformation"):
                raise InvalidScenarioError(f"{local} is not supported", file=r.ssd_name,
                                           element=where)
        if transformation is not None:
            if start.type != "Real":
                raise InvalidScenarioError("LinearTransformation on a non-Real connection",
                                           file=r.ssd_name, element=where)
            conn.factor = parse_value(transformation.get("factor", "1.0"), "Real",
                                      file=r.ssd_name, element=where, name="factor")
            conn.offset = parse_value(transformation.get("offset", "0.0"), "Real",
                                      file=r.ssd_name, element=where, name="offset")
        if conn.end in fed:
            raise InvalidScenarioError(
                f"'{conn.end}' is already fed by '{fed[conn.end].start}'", file=r.ssd_name,
                element=where, name=conn.end)
        fed[conn.end] = conn
        connections.append(conn)
    return connections


def _read_binding(r: _Reader, binding: ET.Element, base: Path, owner: str):
    """Yield (name with prefix, BoundValue, (file, element)) for one ssd:ParameterBinding."""
    where = f"ssd:ParameterBinding of {owner}"
    btype = binding.get("type", PARAMETER_SET_TYPE)
    if btype != PARAMETER_SET_TYPE:
        raise InvalidScenarioError(f"binding type '{btype}' is not supported",
                                   file=r.ssd_name, element=where)
    if binding.find("ssd:ParameterMapping", NS) is not None:
        raise InvalidScenarioError("ssd:ParameterMapping is not supported", file=r.ssd_name,
                                   element=where)
    if binding.get("sourceBase", "SSD") != "SSD":
        raise InvalidScenarioError("sourceBase='component' is not supported",
                                   file=r.ssd_name, element=where)
    prefix = binding.get("prefix", "") or ""
    source = binding.get("source")
    sets = []
    if source:
        ssv = r.resolve(source, base, where)
        if not ssv.is_file():
            raise MissingFileError(f"parameter file '{source}' not found (looked for {r.show(ssv)})",
                                   file=r.ssd_name, element=where, name=source)
        shown = r.show(ssv)
        sets.append((shown, parse_xml(ssv, shown, "ssv:ParameterSet")))
    for ps in binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
        sets.append((r.ssd_name, ps))
    for shown, ps in sets:
        for pname, bound, where in _parameter_set_values(ps, shown, owner):
            yield prefix + pname, bound, where


def _parameter_set_values(ps: ET.Element, shown: str, owner: str):
    """Yield (name, BoundValue, (file, element)) for each ssv:Parameter of an ssv:ParameterSet."""
    for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
        pname = p.get("name")
        pwhere = f"ssv:Parameter '{pname}' (binding of {owner})"
        if not pname:
            raise InvalidScenarioError("ssv:Parameter without a name", file=shown,
                                       element=pwhere)
        type_, _unit, value_elem = _type_element(p, "ssv")
        if type_ is None:
            raise InvalidScenarioError("no value element (ssv:Real, ssv:Integer, ...)",
                                       file=shown, element=pwhere, name=pname)
        if type_ == "Binary":
            raise InvalidScenarioError("ssv:Binary values are not supported", file=shown,
                                       element=pwhere, name=pname)
        value = parse_value(value_elem.get("value"), type_, file=shown, element=pwhere,
                            name=pname)
        yield pname, BoundValue(value, type_, f"{shown}: {pwhere}"), (shown, pwhere)


def _bind_component(r, comp: Component, var_name: str, bound: BoundValue, where,
                    qualified: str | None = None):
    qualified = qualified or f"{comp.name}.{var_name}"
    var = settable_variable(comp, var_name, qualified=qualified, file=where[0], element=where[1])
    value = bound.value
    if var.type != bound.type:
        if var.type == "Real" and bound.type == "Integer":
            value = float(value)
        elif var.type == "Enumeration" and bound.type in ("Integer", "Enumeration"):
            pass
        else:
            raise TypeMismatchError(
                f"'{qualified}' is a {var.type} variable, the bound value is {bound.type}",
                file=where[0], element=where[1], name=qualified)
    comp.parameters[var_name] = BoundValue(value, var.type, bound.origin)


def _read_settings(r: _Reader, annotation: ET.Element):
    """The master settings, and the parameter values that only this master applies.

    The settings are the attributes of the one element inside the annotation. That element
    may hold ``ssv:ParameterSet`` elements with 'component.variable' names: values for a
    master that solves the initialization loop (other importers ignore the annotation).
    """
    where = f"ssc:Annotation type='{ANNOTATION_TYPE}'"
    children = list(annotation)
    if len(children) != 1:
        raise SettingsError(
            f"expected exactly one settings element inside, found {len(children)}",
            file=r.ssd_name, element=where)
    values = {}
    for attr, text in children[0].attrib.items():
        local = attr.split("}")[-1]
        if local not in SETTINGS_ATTRIBUTES:
            raise SettingsError(
                f"unknown attribute '{local}' (known: {', '.join(SETTINGS_ATTRIBUTES)})",
                file=r.ssd_name, element=where, name=local)
        fname, kind = SETTINGS_ATTRIBUTES[local]
        values[fname] = _setting_value(local, kind, text, origin=where, file=r.ssd_name)
    own_values = []
    for child in children[0]:
        if child.tag != _q("ssv", "ParameterSet"):
            raise SettingsError(
                f"unexpected element '{child.tag.split('}')[-1]}' in the settings (only "
                "ssv:ParameterSet)", file=r.ssd_name, element=where)
        own_values += _parameter_set_values(child, r.ssd_name, where)
    return MasterSettings(**values), own_values


__all__ = [
    "NS", "Connector", "Component", "Connection", "BoundValue", "DefaultExperiment", "Scenario",
    "read_scenario",
]
