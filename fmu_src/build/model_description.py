"""FMI 2.0 co-simulation modelDescription.xml from the one interface definition.

Every variable, unit and display unit comes from :mod:`rotorfe.interface`; the FMU kinds
differ only in the arguments (model identifier, execution-tool need, generation tool).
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


def _fmt(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    return f"{float(x):.17g}"


def description_text(iface, *, options: dict) -> str:
    """The modelDescription's description: names the model and the build options."""
    opts = ", ".join(f"{k} = {v}" for k, v in options.items())
    return (f"Flexible rotor-bearing FE model '{iface.model_name}' ({iface.n_nodes} nodes, "
            f"{iface.n_probes} probes, {iface.n_bearings} bearings; {opts}) with distributed "
            "unbalance, bow and point unbalances, driven by a speed input; outputs probe "
            "displacements, bearing forces and journal motion, angle and keyphasor. "
            + INPUT_RECONSTRUCTION)


def model_description_fmi2(iface, *, guid: str, model_identifier: str, options: dict,
                           needs_execution_tool: bool, generation_tool: str,
                           step_size: float = 1e-3, stop_time: float = 10.0) -> bytes:
    """modelDescription.xml (UTF-8 bytes) of an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    iface : rotorfe.interface.Interface
    guid : str
    model_identifier : str
        Name of the binary (binaries/<platform>/<model_identifier>.so).
    options : dict
        Build options to name in the description (e.g. cutoff frequency).
    needs_execution_tool : bool
    generation_tool : str
    step_size, stop_time : float
        Default experiment (s).
    """
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_identifier, "guid": guid,
        "description": description_text(iface, options=options), "author": "rotorbal",
        "version": INTERFACE_VERSION, "generationTool": generation_tool,
        "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc)
        .strftime("%Y-%m-%dT%H:%M:%SZ"),
        "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier,
        "needsExecutionTool": _fmt(needs_execution_tool),
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "true", "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    used = []
    for v in iface.variables:
        if v.unit and v.unit not in used:
            used.append(v.unit)
    missing = [u for u in used if u not in UNIT_DEFINITIONS]
    if missing:
        raise ValueError(f"rotorfe.interface.UNIT_DEFINITIONS: no definition for unit(s) "
                         f"{missing}")
    units = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        base, displays = UNIT_DEFINITIONS[name]
        unit = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in base.items() if e})
        for dname, factor in displays:
            ET.SubElement(unit, "DisplayUnit", name=dname, factor=f"{factor:.17g}")
    cats = ET.SubElement(root, "LogCategories")
    for name, what in (("logStatusWarning", "messages with status warning"),
                       ("logStatusDiscard", "messages with status discard"),
                       ("logStatusError", "messages with status error"),
                       ("logStatusFatal", "messages with status fatal"),
                       ("logAll", "all messages")):
        ET.SubElement(cats, "Category", name=name, description=what)
    ET.SubElement(root, "DefaultExperiment", startTime="0", stopTime=_fmt(stop_time),
                  stepSize=_fmt(step_size))
    mv = ET.SubElement(root, "ModelVariables")
    outputs = []
    for i, v in enumerate(iface.variables, start=1):
        attrs = {"name": v.name, "valueReference": str(v.value_reference),
                 "description": v.description, "causality": v.causality,
                 "variability": v.variability}
        if v.causality == "parameter":
            attrs["initial"] = "exact"
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        t = {}
        if v.unit:
            t["unit"] = v.unit
        if v.display_unit:
            t["displayUnit"] = v.display_unit
        if v.min is not None:
            t["min"] = _fmt(int(v.min) if v.type == "Integer" else float(v.min))
        if v.max is not None:
            t["max"] = _fmt(int(v.max) if v.type == "Integer" else float(v.max))
        if v.start is not None:
            t["start"] = _fmt(v.start)
        ET.SubElement(sv, v.type, t)
        if v.causality == "output":
            outputs.append(i)
    ms = ET.SubElement(root, "ModelStructure")
    out_el = ET.SubElement(ms, "Outputs")
    for i in outputs:
        ET.SubElement(out_el, "Unknown", index=str(i))
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for i in outputs:
        ET.SubElement(init_el, "Unknown", index=str(i))
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")
