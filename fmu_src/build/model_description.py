"""The one modelDescription.xml writer (FMI 2.0 and 3.0 co-simulation) of every FMU kind.

Every variable, unit and display unit comes from the interface definition
(:mod:`rotorfe.interface` for a rotor, ``fmu_src/pedestal/interface.py`` for the pedestal);
the FMU kinds (pythonfmu, native) differ only in the arguments: model identifier, execution-tool
need, generation tool, description.  FMI 3.0 adds, per Real input, a ``der(<input>)`` Float64
input carrying its first derivative, and the independent variable ``time``
(:func:`derivative_inputs`, :func:`time_value_reference`; the native C tables use the same).
"""

from __future__ import annotations

import datetime
from xml.dom import minidom
from xml.etree import ElementTree as ET

from rotorfe.interface import INTERFACE_VERSION, UNIT_DEFINITIONS

#: How the step reconstructs inputs within a communication step (README "Speed input").
INPUT_RECONSTRUCTION = (
    "Inputs: with fmi2SetRealInputDerivatives (order 1) an input is linear within the step "
    "(u + du s); without, the step reconstructs the speed from the samples as README says "
    "(the angle equals the trapezoidal integral of the sampled speed) and a moving bearing "
    "base as the cubic Hermite of its displacement and velocity samples. When a master gives "
    "derivatives for some inputs of a step, the others are held over that step.")

_LOG_CATEGORIES = (("logStatusWarning", "messages with status warning"),
                   ("logStatusDiscard", "messages with status discard (a step not taken)"),
                   ("logStatusError", "messages with status error"),
                   ("logStatusFatal", "messages with status fatal"),
                   ("logAll", "all messages"))


def _fmt(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return f"{float(x):.17g}"


def description_text(iface, *, options: dict, engine: str) -> str:
    """The description of a rotor FMU: names the model, the build options and the engine."""
    opts = ", ".join(f"{k} = {v}" for k, v in options.items())
    return (f"Flexible rotor-bearing FE model '{iface.model_name}' ({iface.n_nodes} nodes, "
            f"{iface.n_probes} probes, {iface.n_bearings} bearings; {opts}) with distributed "
            "unbalance, bow and point unbalances, driven by a speed input; outputs probe "
            f"displacements, bearing forces and journal motion, angle and keyphasor; {engine}. "
            + INPUT_RECONSTRUCTION + " (FMI 3.0: the der(<input>) inputs carry the "
            "derivatives.)")


def _derivative_unit(unit: str | None) -> str | None:
    if unit is None:
        return None
    return unit[:-2] + "/s2" if unit.endswith("/s") else unit + "/s"


def derivative_inputs(iface) -> list[dict]:
    """FMI 3 inputs that carry the first derivative of each Real input (``der(name)``)."""
    base = len(iface.variables)
    rows = []
    for v in iface.variables:
        if v.causality == "input" and v.type == "Real":
            rows.append({"name": f"der({v.name})", "value_reference": base + len(rows),
                         "of": v, "unit": _derivative_unit(v.unit)})
    return rows


def time_value_reference(iface) -> int:
    """FMI 3 value reference of the independent variable: after the der(...) inputs."""
    return len(iface.variables) + len(derivative_inputs(iface))


def _units_used(iface, units: dict, fmi_version: int) -> dict:
    used = {"s": units["s"]} if fmi_version == 3 else {}
    missing = sorted({v.unit for v in iface.variables if v.unit and v.unit not in units})
    if missing:
        raise ValueError(f"unit definitions: no definition for unit(s) {missing}")
    for v in iface.variables:
        if v.unit:
            used[v.unit] = units[v.unit]
    if fmi_version == 3:
        for d in derivative_inputs(iface):
            if d["unit"] and d["unit"] not in used:
                if d["unit"] in units:
                    used[d["unit"]] = units[d["unit"]]
                else:
                    base = dict(units[d["of"].unit][0])
                    base["s"] = base.get("s", 0) - 1
                    used[d["unit"]] = ({k: e for k, e in base.items() if e}, ())
    return used


def _unit_definitions(parent, units: dict) -> None:
    ud = ET.SubElement(parent, "UnitDefinitions")
    for name, (base, displays) in units.items():
        u = ET.SubElement(ud, "Unit", {"name": name})
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in base.items() if e})
        for dname, factor in displays:
            ET.SubElement(u, "DisplayUnit", {"name": dname, "factor": _fmt(float(factor))})


def _value_attrs(v) -> dict:
    a = {}
    if v.type == "Real":
        if v.unit:
            a["unit"] = v.unit
        if v.display_unit:
            a["displayUnit"] = v.display_unit
    if v.start is not None and v.causality != "output":
        a["start"] = _fmt(bool(v.start) if v.type == "Boolean" else
                          int(v.start) if v.type == "Integer" else float(v.start))
    if v.type != "Boolean":
        for key in ("min", "max"):
            x = getattr(v, key)
            if x is not None:
                a[key] = _fmt(int(x) if v.type == "Integer" else float(x))
    return a


def model_description(iface, *, fmi_version: int, guid: str, model_identifier: str,
                      description: str, needs_execution_tool: bool, generation_tool: str,
                      units: dict | None = None, step_size: float = 1e-3,
                      stop_time: float = 10.0) -> bytes:
    """modelDescription.xml (UTF-8 bytes) of an FMI 2.0 or 3.0 co-simulation FMU.

    Parameters
    ----------
    iface : rotorfe.interface.Interface
        The variables, in value-reference order.
    fmi_version : {2, 3}
    guid : str
        FMI 2 ``guid`` / FMI 3 ``instantiationToken``.
    model_identifier : str
        Name of the binary (binaries/<platform>/<model_identifier>.so).
    description : str
        The FMU's description (e.g. :func:`description_text`).
    needs_execution_tool : bool
    generation_tool : str
    units : dict, optional
        Unit definitions by name, ``{name: (base exponents, ((display, factor), ...))}``;
        default :data:`rotorfe.interface.UNIT_DEFINITIONS`.
    step_size, stop_time : float
        Default experiment (s).
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version: expected 2 or 3, got {fmi_version!r}")
    units = UNIT_DEFINITIONS if units is None else units
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    common = {"modelName": iface.model_name, "description": description, "author": "rotorbal",
              "version": INTERFACE_VERSION, "generationTool": generation_tool,
              "generationDateAndTime": now, "variableNamingConvention": "flat"}
    caps = {"modelIdentifier": model_identifier,
            "needsExecutionTool": _fmt(bool(needs_execution_tool)),
            "canHandleVariableCommunicationStepSize": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false", "maxOutputDerivativeOrder": "0"}
    if fmi_version == 2:
        root = ET.Element("fmiModelDescription", {"fmiVersion": "2.0", "guid": guid, **common,
                                                   "numberOfEventIndicators": "0"})
        ET.SubElement(root, "CoSimulation", {
            **caps, "canInterpolateInputs": "true", "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false",
            "canNotUseMemoryManagementFunctions": "true", "canRunAsynchronuously": "false"})
    else:
        root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0",
                                                   "instantiationToken": guid, **common})
        ET.SubElement(root, "CoSimulation", {
            **caps, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
            "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
            "hasEventMode": "false", "providesIntermediateUpdate": "false"})
    _unit_definitions(root, _units_used(iface, units, fmi_version))
    logs = ET.SubElement(root, "LogCategories")
    for cat, what in _LOG_CATEGORIES:
        ET.SubElement(logs, "Category", {"name": cat, "description": what})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": _fmt(stop_time),
                                              "stepSize": _fmt(step_size)})
    mv = ET.SubElement(root, "ModelVariables")
    outputs = [v for v in iface.variables if v.causality == "output"]
    if fmi_version == 2:
        index = {}
        for i, v in enumerate(iface.variables, start=1):
            index[v.name] = i
            attrs = {"name": v.name, "valueReference": str(v.value_reference),
                     "description": v.description, "causality": v.causality,
                     "variability": v.variability}
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            ET.SubElement(sv, v.type, _value_attrs(v))
        ms = ET.SubElement(root, "ModelStructure")
        outs = ET.SubElement(ms, "Outputs")
        for v in outputs:
            ET.SubElement(outs, "Unknown", {"index": str(index[v.name])})
        iu = ET.SubElement(ms, "InitialUnknowns")
        for v in outputs:
            ET.SubElement(iu, "Unknown", {"index": str(index[v.name])})
    else:
        tag = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
        for v in iface.variables:
            attrs = {"name": v.name, "valueReference": str(v.value_reference),
                     "description": v.description, "causality": v.causality,
                     "variability": v.variability, **_value_attrs(v)}
            ET.SubElement(mv, tag[v.type], attrs)
        ET.SubElement(mv, "Float64", {
            "name": "time", "valueReference": str(time_value_reference(iface)),
            "description": "Simulation time (s)", "causality": "independent",
            "variability": "continuous", "unit": "s"})
        for d in derivative_inputs(iface):
            attrs = {"name": d["name"], "valueReference": str(d["value_reference"]),
                     "description": f"First time derivative of {d['of'].name} over the "
                     "coming step (0 unless set for that step)", "causality": "input",
                     "variability": "continuous", "start": "0.0",
                     "derivative": str(d["of"].value_reference)}
            if d["unit"]:
                attrs["unit"] = d["unit"]
            ET.SubElement(mv, "Float64", attrs)
        ms = ET.SubElement(root, "ModelStructure")
        for v in outputs:
            ET.SubElement(ms, "Output", {"valueReference": str(v.value_reference)})
        for v in outputs:
            ET.SubElement(ms, "InitialUnknown", {"valueReference": str(v.value_reference)})
    return minidom.parseString(ET.tostring(root, encoding="utf-8")).toprettyxml(
        indent="  ", encoding="UTF-8")
