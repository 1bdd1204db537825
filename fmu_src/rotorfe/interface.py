"""The one definition of the RotorBearing FMU interface.

Every FMU build (the pythonfmu FMU, the native FMUs) and the harness read variable names,
causality, variability, type, unit, display unit, start value, description and value
reference from here.  The interface follows the model: one ``probe<k>_x/_y`` output pair per
probe, the bearing ports per bearing, ``n_unbalance`` point-unbalance slots.

Index spaces follow ``fmu_src/step/rotorstep.h`` (contract v0): each variable carries its
``kind`` (``"input"``, ``"output"`` or ``"param"``) and its ``index`` in the step's input,
output or parameter array.  Value references are the position in :attr:`Interface.variables`:
inputs, then outputs, then parameters, each in the step's index order.

The GUID of an FMU is :func:`guid` of the model definition (:func:`model_definition_json`),
the model data file the step reads, the interface fingerprint (:meth:`Interface.fingerprint`)
and :data:`INTERFACE_VERSION`, so a change of any of them gives another GUID.

Pure Python (no numpy): the FMU may import this at run time.
"""

from __future__ import annotations

import hashlib
import json
import math
import uuid
from dataclasses import asdict, dataclass

#: Version of the FMU interface and of the FMUs built from it (modelDescription ``version``).
INTERFACE_VERSION = "0.2.0"
#: Eccentricity and bow coefficients z^0 .. z^(N_POLY - 1) (rotorstep.h RS_N_POLY).
N_POLY = 6
#: Point-unbalance slots of an FMU unless a build asks for another number.
DEFAULT_UNBALANCE_SLOTS = 6
#: Interface limits: a model beyond them cannot become an FMU.
MAX_PROBES = 64
MAX_BEARINGS = 16
MAX_UNBALANCE = 32
#: Parameters of the step before the unbalance slots (rotorstep.h: [0..26]).
_N_FIXED_PARAMS = 4 * N_POLY + 3

#: Units of the variables: name -> (SI base-unit exponents, ((display unit, factor), ...)),
#: display value = factor * value.  The one place the FMU's unit table is written.
UNIT_DEFINITIONS = {
    "rad/s": ({"rad": 1, "s": -1}, (("rpm", 60.0 / (2.0 * math.pi)),
                                    ("Hz", 1.0 / (2.0 * math.pi)))),
    "m": ({"m": 1}, (("um", 1e6), ("mm", 1e3))),
    "m/s": ({"m": 1, "s": -1}, (("mm/s", 1e3),)),
    "N": ({"kg": 1, "m": 1, "s": -2}, ()),
    "rad": ({"rad": 1}, (("deg", 180.0 / math.pi),)),
    "s": ({"s": 1}, (("ms", 1e3),)),
    "kg.m": ({"kg": 1, "m": 1}, (("g.mm", 1e6),)),
    **{f"m/m{i if i > 1 else ''}": ({"m": 1 - i}, ()) for i in range(1, N_POLY)},
}


class InterfaceError(ValueError):
    """A model does not fit the FMU interface (counts beyond the limits)."""


@dataclass(frozen=True)
class Variable:
    """One FMU variable.

    Attributes
    ----------
    name : str
    value_reference : int
    type : str
        ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    causality : str
        ``"input"``, ``"output"`` or ``"parameter"``.
    variability : str
        ``"continuous"``, ``"discrete"`` or ``"fixed"``.
    kind : str
        Step index space: ``"input"``, ``"output"`` or ``"param"``.
    index : int
        Index in that space (rotorstep.h).
    description : str
    unit, display_unit : str or None
    start : float, int, bool or None
        Start value (None for outputs: calculated).
    min, max : float or None
        Allowed range (inclusive), where one exists.
    group : str
        The name pattern of its family (``probe<k>_x``, ``ecc_x_<i>``), for documentation.
    doc : str
        The family's description with placeholders (``probe <k> (node <node>)``).
    requires : tuple of str
        For a Boolean parameter: the inputs a master must set when it is true (a detached
        bearing needs its force inputs); checked at the end of initialisation.
    """

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    kind: str
    index: int
    description: str
    unit: str | None = None
    display_unit: str | None = None
    start: float | int | bool | None = None
    min: float | None = None
    max: float | None = None
    group: str = ""
    doc: str = ""
    requires: tuple = ()


def _poly_unit(i: int) -> str:
    return "m" if i == 0 else f"m/m{i if i > 1 else ''}"


@dataclass(frozen=True)
class Interface:
    """The FMU interface of one model.

    Attributes
    ----------
    model_name : str
    n_probes, n_bearings, n_unbalance, n_nodes : int
    probe_nodes : tuple of int
        Node (1-based) of each probe, model order.
    variables : tuple of Variable
        In value-reference order.
    """

    model_name: str
    n_probes: int
    n_bearings: int
    n_unbalance: int
    n_nodes: int
    probe_nodes: tuple
    variables: tuple

    # ------------------------------------------------------------------ look-up
    def __getitem__(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(f"{name!r}: no such variable in the interface of model "
                       f"{self.model_name!r}")

    def names(self, *, causality: str | None = None, kind: str | None = None) -> tuple:
        """Variable names, optionally of one causality or step index space."""
        return tuple(v.name for v in self.variables
                     if (causality is None or v.causality == causality)
                     and (kind is None or v.kind == kind))

    @property
    def probe_outputs(self) -> tuple:
        """``probe<k>_x, probe<k>_y`` for k = 1 .. n_probes (model order)."""
        return tuple(probe_name(k, a) for k in range(1, self.n_probes + 1) for a in "xy")

    @property
    def bearing_force_outputs(self) -> tuple:
        """``bearing<k>_force_x, bearing<k>_force_y`` for each bearing."""
        return tuple(f"bearing{k}_force_{a}" for k in range(1, self.n_bearings + 1)
                     for a in "xy")

    @property
    def force_inputs(self) -> tuple:
        """``bearing<k>_fx, bearing<k>_fy`` for each bearing."""
        return tuple(f"bearing{k}_f{a}" for k in range(1, self.n_bearings + 1) for a in "xy")

    def layout(self) -> dict:
        """Sizes of the step's index spaces (compare with ``rs_layout``)."""
        return {"n_probes": self.n_probes, "n_bearings": self.n_bearings,
                "n_unbalance": self.n_unbalance, "n_nodes": self.n_nodes,
                "n_in": sum(v.kind == "input" for v in self.variables),
                "n_out": sum(v.kind == "output" for v in self.variables),
                "n_par": sum(v.kind == "param" for v in self.variables)}

    def to_dict(self) -> dict:
        """JSON-ready form (the FMU carries it as ``resources/interface.json``)."""
        return {"model_name": self.model_name, "n_probes": self.n_probes,
                "n_bearings": self.n_bearings, "n_unbalance": self.n_unbalance,
                "n_nodes": self.n_nodes, "probe_nodes": list(self.probe_nodes),
                "version": INTERFACE_VERSION,
                "variables": [asdict(v) for v in self.variables]}

    def fingerprint(self) -> str:
        """SHA-256 (hex) of the variable table and the version; the model name is left out
        (the model data hash covers the model)."""
        d = self.to_dict()
        del d["model_name"]
        text = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def probe_name(k: int, axis: str) -> str:
    """Output name of probe ``k`` (1-based, model order), ``axis`` ``"x"`` or ``"y"``."""
    return f"probe{k}_{axis}"


def interface_for(rotor, *, n_unbalance: int = DEFAULT_UNBALANCE_SLOTS) -> Interface:
    """The FMU interface of a rotor model.

    Parameters
    ----------
    rotor : rotorfe.Rotor
    n_unbalance : int
        Point-unbalance slots (1 .. MAX_UNBALANCE).

    Raises
    ------
    InterfaceError
        Probe, bearing or unbalance-slot counts beyond the interface limits (all named).
    """
    n_probes, n_bearings = len(rotor.probes), len(rotor.bearings)
    problems = []
    if not 1 <= n_probes <= MAX_PROBES:
        problems.append(f"{n_probes} probes (expected 1 .. {MAX_PROBES})")
    if not 1 <= n_bearings <= MAX_BEARINGS:
        problems.append(f"{n_bearings} bearings (expected 1 .. {MAX_BEARINGS})")
    if not (isinstance(n_unbalance, int) and 1 <= n_unbalance <= MAX_UNBALANCE):
        problems.append(f"{n_unbalance!r} unbalance slots (expected 1 .. {MAX_UNBALANCE})")
    if problems:
        raise InterfaceError(f"model {rotor.name!r}: cannot become an FMU: "
                             + "; ".join(problems))
    n_nodes = int(rotor.n_nodes)
    rows: list[dict] = []

    docs: dict[str, str] = {}

    def add(name, type_, causality, kind, index, text, group=None, fmt=None, **kw):
        """One variable; ``text`` is a description template ({k}, {node}, {p}, ... from
        ``fmt``); the family's documentation shows the placeholders as <k>, <node>, ..."""
        variability = {"input": "continuous", "output": "continuous",
                       "parameter": "fixed"}[causality]
        if type_ != "Real" and causality != "parameter":
            variability = "discrete"
        fmt = fmt or {}
        group = group or name
        docs.setdefault(group, text.format(**{key: f"<{key}>" for key in fmt}))
        rows.append(dict(name=name, type=type_, causality=causality, variability=variability,
                         kind=kind, index=index, description=text.format(**fmt),
                         group=group, **kw))

    # ---- inputs (rotorstep.h: speed, then per bearing fx, fy, base x, y, vx, vy)
    add("speed", "Real", "input", "input", 0, "Rotor speed W (rad/s); zero and negative "
        "(reverse rotation) are valid; the angle is its integral; a first derivative "
        "(fmi2SetRealInputDerivatives) makes W linear within the step",
        unit="rad/s", display_unit="rpm", start=0.0)
    for k in range(1, n_bearings + 1):
        base = 1 + 6 * (k - 1)
        for j, a in enumerate("xy"):
            add(f"bearing{k}_f{a}", "Real", "input", "input", base + j,
                "External force on the shaft at bearing {k}, " + a + " direction (N): "
                "foundation, external bearing model or load; linear within the step with a "
                "derivative", f"bearing<k>_f{a}", {"k": k}, unit="N", start=0.0)
        for j, a in enumerate("xy"):
            add(f"bearing{k}_base_{a}", "Real", "input", "input", base + 2 + j,
                "Displacement of the base (pedestal) of bearing {k}, " + a + " direction (m): "
                "the internal bearing acts between journal and base; without derivatives "
                "the step follows the cubic Hermite of the displacement and velocity samples "
                "(the velocity input the derivative of this one)", f"bearing<k>_base_{a}",
                {"k": k}, unit="m", display_unit="um", start=0.0)
        for j, a in enumerate("xy"):
            add(f"bearing{k}_base_v{a}", "Real", "input", "input", base + 4 + j,
                "Velocity of the base (pedestal) of bearing {k}, " + a + " direction (m/s)",
                f"bearing<k>_base_v{a}", {"k": k}, unit="m/s", start=0.0)
    # ---- outputs (rotorstep.h: probes, per bearing force, journal x/y, vx/vy, then angle..)
    i = 0
    for k in range(1, n_probes + 1):
        node = {"k": k, "node": rotor.probes[k - 1].node}
        for a in "xy":
            add(probe_name(k, a), "Real", "output", "output", i,
                "Shaft centre displacement at probe {k} (node {node}), " + a + " direction, "
                "bow runout included (m)", f"probe<k>_{a}", node, unit="m", display_unit="um")
            i += 1
    for k in range(1, n_bearings + 1):
        node = {"k": k, "node": rotor.bearings[k - 1].node}
        for a in "xy":
            add(f"bearing{k}_force_{a}", "Real", "output", "output", i,
                "Force the shaft exerts on bearing {k} (node {node}) and its base, " + a
                + " direction (N); zero when the bearing is detached", f"bearing<k>_force_{a}",
                node, unit="N")
            i += 1
        for a in "xy":
            add(f"bearing{k}_{a}", "Real", "output", "output", i,
                "Journal displacement at bearing {k} (node {node}), " + a + " direction, fixed "
                "frame, no bow runout (m)", f"bearing<k>_{a}", node, unit="m",
                display_unit="um")
            i += 1
        for a in "xy":
            add(f"bearing{k}_v{a}", "Real", "output", "output", i,
                "Journal velocity at bearing {k} (node {node}), " + a + " direction (m/s)",
                f"bearing<k>_v{a}", node, unit="m/s")
            i += 1
    add("angle", "Real", "output", "output", i, "Rotor angle from the keyphasor mark, 0 to "
        "2 pi (rad)", unit="rad", display_unit="deg")
    add("keyphasor_time", "Real", "output", "output", i + 1, "Time of the latest "
        "once-per-revolution keyphasor mark, located inside the step (s)", unit="s")
    add("revolutions", "Integer", "output", "output", i + 2, "Whole revolutions since the "
        "start (negative in reverse rotation)")
    # ---- parameters (rotorstep.h order)
    j = 0
    for group, what in (("ecc", "Mass eccentricity"), ("bow", "Shaft bow")):
        for axis in "xy":
            for p in range(N_POLY):
                add(f"{group}_{axis}_{p}", "Real", "parameter", "param", j,
                    what + ", " + axis + " component, coefficient of z^{i} (m per m^{i}); z "
                    "from node 1", f"{group}_{axis}_<i>", {"i": p}, unit=_poly_unit(p),
                    start=0.0)
                j += 1
    add("probe_noise", "Real", "parameter", "param", j, "White noise added to each probe "
        "output at every step (m rms); 0 for none", unit="m", display_unit="um", start=0.0,
        min=0.0)
    add("noise_seed", "Integer", "parameter", "param", j + 1, "Seed of the probe noise "
        "generator (>= 0)", start=0, min=0, max=2**31 - 1)
    add("start_steady", "Boolean", "parameter", "param", j + 2, "true: start from the "
        "synchronous steady state at the initial speed; false: start at rest (static "
        "equilibrium)", start=True)
    assert j + 3 == _N_FIXED_PARAMS
    for u in range(1, n_unbalance + 1):
        base = _N_FIXED_PARAMS + 3 * (u - 1)
        add(f"unbalance{u}_node", "Integer", "parameter", "param", base,
            "Node (1-based, 1.." + str(n_nodes) + ") of point unbalance {j}; 0 for none",
            "unbalance<j>_node", {"j": u}, start=0, min=0, max=n_nodes)
        add(f"unbalance{u}_mass_radius", "Real", "parameter", "param", base + 1,
            "Point unbalance {j}: mass times radius (kg m)", "unbalance<j>_mass_radius",
            {"j": u}, unit="kg.m", display_unit="g.mm", start=0.0)
        add(f"unbalance{u}_angle", "Real", "parameter", "param", base + 2,
            "Point unbalance {j}: angle from the keyphasor mark in the direction of rotation "
            "(rad)", "unbalance<j>_angle", {"j": u}, unit="rad", display_unit="deg",
            start=0.0)
    for k in range(1, n_bearings + 1):
        add(f"bearing{k}_detached", "Boolean", "parameter", "param",
            _N_FIXED_PARAMS + 3 * n_unbalance + k - 1,
            "true: the internal bearing {k} exerts no force; an external bearing model closes "
            "the loop through bearing{k}_x/_y/_vx/_vy and bearing{k}_fx/_fy",
            "bearing<k>_detached", {"k": k}, start=False,
            requires=(f"bearing{k}_fx", f"bearing{k}_fy"))
    variables = tuple(Variable(value_reference=vr, doc=docs[row["group"]], **row)
                      for vr, row in enumerate(rows))
    return Interface(model_name=rotor.name, n_probes=n_probes, n_bearings=n_bearings,
                     n_unbalance=n_unbalance, n_nodes=n_nodes,
                     probe_nodes=tuple(int(p.node) for p in rotor.probes),
                     variables=variables)


def markdown_table(iface: Interface) -> str:
    """The variable table of README (one row per name family, the first member's text)."""
    def fmt(x):
        if x is None:
            return ""
        if isinstance(x, bool):
            return "true" if x else "false"
        return f"{x:g}" if isinstance(x, float) else str(x)

    lines = ["| name | causality | type | unit | display | start | description |",
             "|---|---|---|---|---|---|---|"]
    units: dict[str, list] = {}
    for v in iface.variables:
        units.setdefault(v.group, [])
        if v.unit not in units[v.group]:
            units[v.group].append(v.unit)
    seen = set()
    for v in iface.variables:
        if v.group in seen:
            continue
        seen.add(v.group)
        u = units[v.group]
        unit = (u[0] or "") if len(u) == 1 else f"{u[0]} .. {u[-1]}"
        lines.append(f"| `{v.group}` | {v.causality} | {v.type} | {unit} | "
                     f"{v.display_unit or ''} | {fmt(v.start)} | {v.doc} |")
    return "\n".join(lines) + "\n"


def interface_from_dict(d: dict) -> Interface:
    """The inverse of :meth:`Interface.to_dict` (as read from an FMU's interface.json)."""
    return Interface(model_name=d["model_name"], n_probes=d["n_probes"],
                     n_bearings=d["n_bearings"], n_unbalance=d["n_unbalance"],
                     n_nodes=d["n_nodes"], probe_nodes=tuple(d["probe_nodes"]),
                     variables=tuple(Variable(**{**v, "requires": tuple(v.get("requires", ()))})
                                     for v in d["variables"]))


def _plain(x):
    """A JSON-ready copy: dataclasses as dicts, arrays and tuples as lists, numpy scalars as
    Python numbers (no numpy import needed here)."""
    import dataclasses
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if hasattr(x, "tolist"):
        return _plain(x.tolist())
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    return x


def model_definition_json(rotor, options: dict) -> str:
    """The model an FMU is built from, as canonical JSON: the rotor definition (every field
    of :class:`rotorfe.Rotor` but the file it was read from, exact floats) and the export
    options.  Its SHA-256 is the
    model part of the GUID: reproducible from the model file on any machine (the exported
    matrices are not byte-reproducible: BLAS rounding depends on the thread count)."""
    plain = _plain(rotor)
    plain.pop("source", None)        # where it was read from: not part of the model
    d = {"rotor": plain, "options": _plain(dict(options))}
    return json.dumps(d, sort_keys=True, separators=(",", ":"))


def guid(*hashes: str, version: str = INTERFACE_VERSION) -> str:
    """FMU GUID: a UUID-formatted SHA-256 of the given hashes and the version, for the rotor
    FMUs ``guid(model_sha256, data_sha256, interface_sha256)``: the hashes of the model
    definition (:func:`model_definition_json`), of the exported model data file and of the
    interface (:meth:`Interface.fingerprint`)."""
    text = "\n".join((*hashes, version))
    h = hashlib.sha256(text.encode()).digest()
    return "{" + str(uuid.UUID(bytes=h[:16])) + "}"


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file's bytes (the model data file)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def export_model_data(rotor, out, *, cutoff_hz: float, shaft_damping_ratio: float,
                      n_unbalance: int):
    """Write the model data an FMU's step reads (``rotorfe.export``) with the build options;
    the one way FMU builds and the harness's model check produce it (same bytes, same hash).

    Returns
    -------
    pathlib.Path
    """
    from .export import export_model
    return export_model(rotor, out, cutoff_hz=cutoff_hz,
                        shaft_damping_ratio=shaft_damping_ratio, n_unbalance=n_unbalance)
