"""Helpers for the master's tests: build the test FMUs, write SSD/SSV files.

The FMU sources (one slave class each, unique module and class names) are beside
this file; they are built with pythonfmu, with canGetAndSetFMUstate declared.
"""
from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

HERE = Path(__file__).parent
SOURCES = {
    "PcmOscillatorA": HERE / "pcm_oscillator_a.py",
    "PcmOscillatorB": HERE / "pcm_oscillator_b.py",
    "PcmStepLimiter": HERE / "pcm_step_limiter.py",
    "PcmFaulty": HERE / "pcm_faulty.py",
}

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
PC = "urn:org.pantocat.master"
for prefix, uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("pc", PC)):
    ET.register_namespace(prefix, uri)


def build_fmus(dest: Path, *, handle_state: bool = True) -> dict[str, Path]:
    """Build every test FMU into ``dest``; return {model name: path}."""
    from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    saved = list(sys.path)
    try:
        out = {}
        for name, script in SOURCES.items():
            out[name] = Path(FmuBuilder.build_FMU(script, dest=dest,
                                                  canGetAndSetFMUstate=handle_state))
        return out
    finally:
        sys.path[:] = saved


def _e(parent, ns, tag, **attrib):
    return ET.SubElement(parent, f"{{{ns}}}{tag}",
                         {k: str(v) for k, v in attrib.items() if v is not None})


def _parameter_set(parent, values: dict):
    ps = _e(parent, SSV, "ParameterSet", version="1.0", name="params")
    params = _e(ps, SSV, "Parameters")
    for name, (type_, value) in values.items():
        p = _e(params, SSV, "Parameter", name=name)
        if type_ == "Boolean":
            value = "true" if value else "false"
        _e(p, SSV, type_, value=value)
    return ps


def _bindings(parent, bindings):
    if not bindings:
        return
    pbs = _e(parent, SSD, "ParameterBindings")
    for b in bindings:
        pb = _e(pbs, SSD, "ParameterBinding", source=b.get("source"), prefix=b.get("prefix"))
        if "values" in b:
            _parameter_set(_e(pb, SSD, "ParameterValues"), b["values"])


def write_ssv(path: Path, values: dict) -> Path:
    """An .ssv file: values = {name: (type, value)}."""
    root = ET.Element(f"{{{SSV}}}ParameterSet", {"version": "1.0", "name": path.stem})
    params = _e(root, SSV, "Parameters")
    for name, (type_, value) in values.items():
        p = _e(params, SSV, "Parameter", name=name)
        _e(p, SSV, type_, value=value)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="UTF-8")
    return path


def write_ssd(path: Path, components: list[dict], connections: list[tuple], *,
              settings: dict | None = None, start: float | None = 0.0,
              stop: float | None = 1.0, system_connectors=(), system_bindings=(),
              master_values: dict | None = None) -> Path:
    """Write an SSD.

    components: [{"name", "source", "connectors": [(name, kind, type)], "bindings": [...]}]
      a binding is {"source": "x.ssv"} or {"values": {name: (type, value)}} (+ "prefix");
    connections: [("A.x", "B.x_in")], a name without a dot is a system connector;
    settings: attributes of the master annotation;
    master_values: {"A.k": (type, value)}, an ssv:ParameterSet inside it (values only this master applies).
    """
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription",
                      {"version": "1.0", "name": path.stem})
    system = _e(root, SSD, "System", name="system")
    if system_connectors:
        conns = _e(system, SSD, "Connectors")
        for name, kind, type_ in system_connectors:
            c = _e(conns, SSD, "Connector", name=name, kind=kind)
            if type_:
                _e(c, SSC, type_)
    _bindings(system, system_bindings)
    elements = _e(system, SSD, "Elements")
    for comp in components:
        ce = _e(elements, SSD, "Component", name=comp["name"], source=comp["source"],
                type="application/x-fmu-sharedlibrary")
        if comp.get("connectors"):
            conns = _e(ce, SSD, "Connectors")
            for name, kind, type_ in comp["connectors"]:
                c = _e(conns, SSD, "Connector", name=name, kind=kind)
                if type_:
                    _e(c, SSC, type_)
        _bindings(ce, comp.get("bindings"))
    if connections:
        cs = _e(system, SSD, "Connections")
        for item in connections:
            start_, end_ = item[0], item[1]
            attrib = {}
            for role, name in (("start", start_), ("end", end_)):
                if "." in name:
                    element, connector = name.split(".", 1)
                    attrib[f"{role}Element"] = element
                else:
                    connector = name
                attrib[f"{role}Connector"] = connector
            c = _e(cs, SSD, "Connection", **attrib)
            if len(item) > 2:
                factor, offset = item[2]
                _e(c, SSC, "LinearTransformation", factor=factor, offset=offset)
    if settings is not None:
        anns = _e(system, SSD, "Annotations")
        ann = _e(anns, SSC, "Annotation", type="org.pantocat.master")
        settings_element = _e(ann, PC, "Master", **settings)
        if master_values:
            _parameter_set(settings_element, master_values)
    if start is not None or stop is not None:
        _e(root, SSD, "DefaultExperiment", startTime=start, stopTime=stop)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="UTF-8")
    return path


def rel(target: Path, folder: Path) -> str:
    """A relative URI from ``folder`` to ``target``."""
    return Path(os.path.relpath(target, folder)).as_posix()


OSC_A = [("F", "input", "Real"), ("x", "output", "Real"), ("v", "output", "Real")]
OSC_B = [("x_in", "input", "Real"), ("F", "output", "Real"), ("x", "output", "Real"),
         ("v", "output", "Real")]
LIMITER = [("u", "input", "Real"), ("y", "output", "Real"), ("n_steps", "output", "Integer")]


def oscillator_ssd(folder: Path, fmus: dict, *, settings: dict | None = None,
                   params_a: dict | None = None, params_b: dict | None = None,
                   limiter: dict | None = None, stop: float = 1.0,
                   name: str = "oscillator.ssd") -> Path:
    """The two-mass oscillator split over two FMUs (A: mass 1, B: mass 2 + coupling
    spring); optionally a PcmStepLimiter 'L' fed by A.x (parameters ``limiter``)."""
    folder.mkdir(parents=True, exist_ok=True)
    bind = lambda values: ([{"values": {k: ("Real", v) if not isinstance(v, tuple) else v
                                        for k, v in values.items()}}] if values else [])
    components = [
        {"name": "A", "source": rel(fmus["PcmOscillatorA"], folder), "connectors": OSC_A,
         "bindings": bind(params_a)},
        {"name": "B", "source": rel(fmus["PcmOscillatorB"], folder), "connectors": OSC_B,
         "bindings": bind(params_b)},
    ]
    connections = [("A.x", "B.x_in"), ("B.F", "A.F")]
    if limiter is not None:
        components.append({"name": "L", "source": rel(fmus["PcmStepLimiter"], folder),
                           "connectors": LIMITER, "bindings": bind(limiter)})
        connections.append(("A.x", "L.u"))
    return write_ssd(folder / name, components, connections, settings=settings, stop=stop)
