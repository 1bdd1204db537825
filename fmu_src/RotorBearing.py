"""RotorBearing: an FMI 2.0 co-simulation slave over the rotorfe core (a thin adapter).

The physics lives in :mod:`rotorfe` (model, forcing, :mod:`rotorfe.transient`); this module
declares the FMI variables, checks parameter and input values (a bad value is logged with
status error, which the FMU binary turns into fmi2Error), builds the core objects at the end of
initialisation and forwards each ``doStep`` to :class:`rotorfe.transient.RotorIntegrator`.

The core is imported from the copy next to this file (``resources/rotorfe`` inside the FMU)
under a private module name, so the FMU never picks up another ``rotorfe`` on ``sys.path``.
Bare model names are looked up in ``resources/models``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _ensure_site_packages():
    """Make numpy/scipy importable in an interpreter embedded by a plain C host.

    ``python_env.txt`` (written by ``build_fmu.py``) records, as ``site=<dir>`` lines, the
    site directories of the Python that built the FMU; they are added only when numpy is
    not importable.
    """
    if importlib.util.find_spec("numpy") is not None:
        return
    env = HERE / "python_env.txt"
    if env.is_file():
        import site
        for line in env.read_text().splitlines():
            key, _, value = line.partition("=")
            if key == "site" and value not in sys.path:
                site.addsitedir(value)


_ensure_site_packages()

import numpy as np  # noqa: E402
from pythonfmu import Boolean, Fmi2Slave, Integer, Real, String  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability  # noqa: E402


def _load_core():
    """Import ``HERE/rotorfe`` as a private package (one per FMU location)."""
    pkg_dir = HERE / "rotorfe"
    name = "_rotorbearing_core_" + hashlib.sha1(str(pkg_dir).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, pkg_dir / "__init__.py", submodule_search_locations=[str(pkg_dir)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


core = _load_core()
transient = importlib.import_module(core.__name__ + ".transient")
model_mod = importlib.import_module(core.__name__ + ".model")

DEFAULT_MODEL = "deepthikumar2013"
N_POLY = 6          # eccentricity and bow coefficients z^0 .. z^5
N_UNBALANCE = 6     # point unbalances

# Units used by the variables: name -> (SI base-unit exponents, [(display unit, factor)]).
# Display value = factor * value.
UNIT_DEFINITIONS = {
    "rad/s": ({"rad": 1, "s": -1}, [("rpm", 60.0 / (2.0 * math.pi)), ("Hz", 1.0 / (2.0 * math.pi))]),
    "m": ({"m": 1}, [("um", 1e6), ("mm", 1e3)]),
    "N": ({"kg": 1, "m": 1, "s": -2}, []),
    "rad": ({"rad": 1}, [("deg", 180.0 / math.pi)]),
    "s": ({"s": 1}, [("ms", 1e3)]),
    "Hz": ({"s": -1}, []),
    "kg.m": ({"kg": 1, "m": 1}, [("g.mm", 1e6)]),
    "1": ({}, []),
    **{f"m/m{i if i > 1 else ''}": ({"m": 1 - i}, []) for i in range(1, N_POLY)},
}


def _poly_unit(i: int) -> str:
    return "m" if i == 0 else f"m/m{i if i > 1 else ''}"


class _Real(Real):
    """A pythonfmu Real that also writes unit, displayUnit and min/max."""

    def __init__(self, name, *, unit=None, display_unit=None, min=None, **kwargs):
        super().__init__(name, **kwargs)
        self.extra = {k: v for k, v in (("unit", unit), ("displayUnit", display_unit),
                                        ("min", None if min is None else f"{min:.16g}"))
                      if v is not None}

    def to_xml(self):
        element = super().to_xml()
        element.find("Real").attrib.update(self.extra)
        return element


def _interface_counts(models_dir: Path) -> tuple[int, int]:
    """Probes and bearings of the default model: they fix the variable names."""
    rotor = core.load_model(DEFAULT_MODEL, models_dir)
    return len(rotor.probes), len(rotor.bearings)


_INPUT, _PARAM = 1, 2
# Kinds in the table shared with the FMU binary (fmu_src/shim/rotorbearing_shim.c).
KIND_REAL, KIND_INTEGER, KIND_REAL_INPUT = 1, 2, 3
BUFFERS_CATEGORY = "rotorbearing.buffers"


class RotorBearing(Fmi2Slave):
    """Flexible rotor on bearings driven by a speed input, seen through its probes."""

    author = "rotorbal"
    description = ("Flexible rotor-bearing FE model (rotorfe) with distributed unbalance, bow and "
                   "point unbalances, driven by a speed input; outputs probe displacements, "
                   "bearing forces, angle and keyphasor")
    version = "0.1.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = Path(self.resources) if self.resources else HERE
        self._models_dir = resources / "models"
        n_probes, n_bearings = _interface_counts(self._models_dir)
        self.n_probes, self.n_bearings = n_probes, n_bearings
        self._values: list = []
        self._kind: dict[int, int] = {}     # Real vr -> _INPUT or _PARAM
        self._types: dict[int, str] = {}
        self._names: dict[int, str] = {}
        self._units: dict[int, str] = {}
        self._vr: dict[str, int] = {}
        self._integ = None
        self._initialised = False
        self._failed = None
        self._start_time = 0.0

        def real(name, start, causality, description, unit=None, display=None, mn=None):
            var = _Real(name, start=None if causality == Fmi2Causality.output else start,
                        causality=causality, description=description,
                        unit=unit, display_unit=display, min=mn,
                        variability=(Fmi2Variability.fixed if causality == Fmi2Causality.parameter
                                     else Fmi2Variability.continuous),
                        initial=(Fmi2Initial.exact if causality == Fmi2Causality.parameter
                                 else None))
            self._add(var, "Real", start, unit)
            if causality == Fmi2Causality.input:
                self._kind[var.value_reference] = _INPUT
            elif causality == Fmi2Causality.parameter:
                self._kind[var.value_reference] = _PARAM

        def param(cls, type_name, name, start, description):
            var = cls(name, start=start, causality=Fmi2Causality.parameter,
                      variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact,
                      description=description)
            self._add(var, type_name, start, None)

        inp, out, par = Fmi2Causality.input, Fmi2Causality.output, Fmi2Causality.parameter
        # ---- inputs
        real("speed", 0.0, inp, "Rotor speed W (rad/s); zero and negative (reverse rotation) "
             "are valid; the angle is its integral", "rad/s", "rpm")
        for k in range(1, n_bearings + 1):
            for a in "xy":
                real(f"bearing{k}_f{a}", 0.0, inp, f"External force on the shaft at bearing {k}, "
                     f"{a} direction (N): foundation, magnetic bearing or load", "N")
        # ---- outputs (probe and bearing outputs contiguous, in the core's order)
        self._out0 = len(self._values)
        for k in range(1, n_probes + 1):
            for a in "xy":
                real(f"probe{k}_{a}", 0.0, out, f"Shaft centre displacement at probe {k} "
                     f"(model order), {a} direction, bow runout included (m)", "m", "um")
        for k in range(1, n_bearings + 1):
            for a in "xy":
                real(f"bearing{k}_force_{a}", 0.0, out, f"Reaction force of bearing {k}, {a} "
                     "direction: the force the shaft exerts on the bearing and its support, "
                     "k q + c q' (N)", "N")
        self._out1 = len(self._values)
        real("angle", 0.0, out, "Rotor angle from the keyphasor mark, 0 to 2 pi (rad)",
             "rad", "deg")
        real("keyphasor_time", 0.0, out, "Time of the latest once-per-revolution keyphasor "
             "mark, located inside the step (s)", "s")
        var = Integer("revolutions", causality=out, variability=Fmi2Variability.discrete,
                      description="Whole revolutions since the start (negative in reverse "
                                  "rotation)")
        self._add(var, "Integer", 0, None)
        # ---- parameters
        param(String, "String", "model", DEFAULT_MODEL,
              "Rotor model: an embedded model name or a TOML file path; it must have "
              f"{n_probes} probes and {n_bearings} bearings")
        for axis in "xy":
            for i in range(N_POLY):
                real(f"ecc_{axis}_{i}", 0.0, par, f"Mass eccentricity, {axis} component, "
                     f"coefficient of z^{i} (m per m^{i}); z from node 1", _poly_unit(i))
        for axis in "xy":
            for i in range(N_POLY):
                real(f"bow_{axis}_{i}", 0.0, par, f"Shaft bow, {axis} component, coefficient of "
                     f"z^{i} (m per m^{i}); z from node 1", _poly_unit(i))
        for k in range(1, N_UNBALANCE + 1):
            param(Integer, "Integer", f"unbalance{k}_node", 0,
                  f"Node (1-based) of point unbalance {k}; 0 for none")
            real(f"unbalance{k}_mass_radius", 0.0, par, f"Point unbalance {k}: mass times "
                 "radius (kg m)", "kg.m", "g.mm")
            real(f"unbalance{k}_angle", 0.0, par, f"Point unbalance {k}: angle from the "
                 "keyphasor mark in the direction of rotation (rad)", "rad", "deg")
        real("shaft_damping_ratio", 0.0, par, "Shaft material damping: modal damping ratio of "
             "the free-free shaft modes (-); 0 keeps the model file's damping", "1", mn=0.0)
        real("probe_noise", 0.0, par, "White noise added to each probe output at every step "
             "(m rms); 0 for none", "m", "um", mn=0.0)
        param(Integer, "Integer", "noise_seed", 0, "Seed of the probe noise generator (>= 0)")
        real("max_step", 1e-3, par, "Longest internal sub-step (s)", "s", "ms")
        real("cutoff_frequency", 3000.0, par, "Modes below this frequency are integrated in "
             "time, modes above respond quasi-statically (Hz)", "Hz")
        param(Boolean, "Boolean", "start_steady", True,
              "true: start from the synchronous steady state at the initial speed; false: "
              "start at rest (static equilibrium)")
        param(Boolean, "Boolean", "speed_extrapolation", True,
              "true: within a step the speed follows the line through the last two speed "
              "inputs when the slope before agrees (exact for ramps; a jump is held); "
              "false: the speed input is held over the step")
        # Real and Integer values live in numpy arrays (index = value reference) that the
        # FMU binary reads and, for finite inputs, writes directly (see the C front end);
        # Boolean and String values stay in the list.
        n = len(self._values)
        kinds = np.zeros(n, dtype=np.uint8)
        self._rvals = np.zeros(n)
        self._ivals = np.zeros(n, dtype=np.int32)
        for vr, t in self._types.items():
            if t == "Real":
                kinds[vr] = KIND_REAL_INPUT if self._kind.get(vr) == _INPUT else KIND_REAL
                self._rvals[vr] = self._values[vr] or 0.0
            elif t == "Integer":
                kinds[vr] = KIND_INTEGER
                self._ivals[vr] = self._values[vr] or 0
        self._kinds = kinds
        self._real_vrs = frozenset(vr for vr, t in self._types.items() if t == "Real")
        self._int_vrs = frozenset(vr for vr, t in self._types.items() if t == "Integer")
        self.log(f"buffers r={self._rvals.ctypes.data:x} i={self._ivals.ctypes.data:x} "
                 f"k={self._kinds.ctypes.data:x} n={n}", Fmi2Status.ok, BUFFERS_CATEGORY)
        self._vr_speed = self._vr["speed"]
        self._f0 = self._vr_speed + 1
        self._f1 = self._f0 + 2 * n_bearings
        self._vr_angle = self._vr["angle"]
        self._vr_kp = self._vr["keyphasor_time"]
        self._vr_rev = self._vr["revolutions"]

    # ------------------------------------------------------------------ variables
    def _add(self, var, type_name, start, unit):
        vr = len(self._values)
        self._values.append(start)
        self._types[vr] = type_name
        self._names[vr] = var.name
        self._vr[var.name] = vr
        if unit:
            self._units[vr] = unit
        var.getter = lambda vr=vr: self._get(vr)
        var.setter = lambda value, vr=vr: self._set(vr, value)
        self.register_variable(var)
        assert var.value_reference == vr

    def _get(self, vr):
        t = self._types[vr]
        if t == "Real":
            return self._rvals.item(vr)
        if t == "Integer":
            return int(self._ivals[vr])
        return self._values[vr]

    def _store(self, vr, value):
        t = self._types[vr]
        if t == "Real":
            self._rvals[vr] = value
        elif t == "Integer":
            self._ivals[vr] = value
        else:
            self._values[vr] = value

    def _error(self, message: str):
        """Log with status error: the FMU binary then returns fmi2Error for this call.

        '%' is doubled: FMI loggers treat the message as a printf format.
        """
        self.log(message.replace("%", "%%"), Fmi2Status.error)

    def _set(self, vr, value):
        kind = self._kind.get(vr)
        name = self._names.get(vr, f"valueReference {vr}")
        if kind == _INPUT:
            if isinstance(value, float) and math.isfinite(value):
                self._rvals[vr] = value
            else:
                unit = self._units.get(vr, "")
                self._error(f"{name}: expected a finite number ({unit}), got {value!r}; "
                            "the value was not accepted")
        elif vr in self._names and self._initialised:
            self._error(f"{name}: a parameter can only be set before the end of "
                        f"initialisation, got {value!r} during the simulation")
        elif vr in self._names and vr not in self._out_vrs():
            if self._types[vr] == "Integer" and not -2**31 <= value < 2**31:
                self._error(f"{name}: expected a 32-bit integer, got {value!r}")
                return
            self._store(vr, value)
        else:
            self._error(f"{name}: not an input or parameter; it cannot be set")

    def _out_vrs(self):
        return range(self._out0, self._vr_rev + 1)

    def _typed_set(self, vrs, values, type_name, convert):
        for vr, value in zip(vrs, values):
            if self._types.get(vr) != type_name:
                self._error(f"{self._names.get(vr, f'valueReference {vr}')}: not a "
                            f"{type_name} variable")
                continue
            self._set(vr, convert(value))

    def set_real(self, vrs, values):
        rvals = self._rvals
        for vr, value in zip(vrs, values):
            # Fast path for inputs (every step); everything else through _set.
            if self._kind.get(vr) == _INPUT and value - value == 0.0:
                rvals[vr] = value
            elif self._types.get(vr) == "Real":
                self._set(vr, float(value))
            else:
                self._error(f"{self._names.get(vr, f'valueReference {vr}')}: not a Real variable")

    def set_integer(self, vrs, values):
        self._typed_set(vrs, values, "Integer", int)

    def set_boolean(self, vrs, values):
        self._typed_set(vrs, values, "Boolean", bool)

    def set_string(self, vrs, values):
        self._typed_set(vrs, values, "String", str)

    def _typed_get(self, vrs, type_name, zero):
        out = []
        for vr in vrs:
            if self._types.get(vr) == type_name:
                out.append(self._get(vr))
            else:
                self._error(f"{self._names.get(vr, f'valueReference {vr}')}: not a "
                            f"{type_name} variable")
                out.append(zero)
        return out

    def get_real(self, vrs):
        if self._real_vrs.issuperset(vrs):   # fast path (when the binary does not serve it)
            return self._rvals[vrs].tolist()
        return self._typed_get(vrs, "Real", 0.0)

    def get_integer(self, vrs):
        if self._int_vrs.issuperset(vrs):
            return self._ivals[vrs].tolist()
        return self._typed_get(vrs, "Integer", 0)

    def get_boolean(self, vrs):
        return self._typed_get(vrs, "Boolean", False)

    def get_string(self, vrs):
        return self._typed_get(vrs, "String", "")

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._initialise()
        except Exception as exc:   # the host must never see a Python exception
            self._failed = f"initialisation failed: {type(exc).__name__}: {exc}"
            self._error(self._failed)
        self._initialised = True

    def _initialise(self):
        v = lambda name: self._get(self._vr[name])
        problems = []

        def finite(name, *, minimum=None, positive=False, below=None):
            x = v(name)
            if not math.isfinite(x):
                problems.append(f"{name}: expected a finite number, got {x!r}")
            elif positive and x <= 0:
                problems.append(f"{name}: expected > 0, got {x!r}")
            elif minimum is not None and x < minimum:
                problems.append(f"{name}: expected >= {minimum:g}, got {x!r}")
            elif below is not None and x >= below:
                problems.append(f"{name}: expected < {below:g}, got {x!r}")
            return x

        model_name = v("model")
        rotor = None
        try:
            rotor = core.load_model(model_name, self._models_dir)
        except core.ModelError as exc:
            problems.append(f"model: cannot load {model_name!r}: {exc}")
        if rotor is not None and (len(rotor.probes), len(rotor.bearings)) != (
                self.n_probes, self.n_bearings):
            problems.append(
                f"model: {model_name!r} has {len(rotor.probes)} probes and "
                f"{len(rotor.bearings)} bearings; this FMU's interface has {self.n_probes} "
                f"probes and {self.n_bearings} bearings")
            rotor = None
        coeffs = {}
        for group in ("ecc", "bow"):
            for axis in "xy":
                c = [finite(f"{group}_{axis}_{i}") for i in range(N_POLY)]
                while c and c[-1] == 0.0:
                    c.pop()
                coeffs[f"{group}_{axis}"] = tuple(c)
        points = []
        n_nodes = rotor.n_nodes if rotor is not None else None
        for k in range(1, N_UNBALANCE + 1):
            node = v(f"unbalance{k}_node")
            mr = finite(f"unbalance{k}_mass_radius")
            ang = finite(f"unbalance{k}_angle")
            if node == 0:
                if mr != 0.0:
                    problems.append(f"unbalance{k}_node: expected a node for the nonzero "
                                    f"unbalance{k}_mass_radius {mr!r}, got 0 (none)")
                continue
            if n_nodes is not None and not 1 <= node <= n_nodes:
                problems.append(f"unbalance{k}_node: expected a node in 1..{n_nodes} "
                                f"(or 0 for none), got {node!r}")
                continue
            points.append(core.PointUnbalance(node=node, mass_radius=mr, angle=ang))
        ratio = finite("shaft_damping_ratio", minimum=0.0, below=1.0)
        noise = finite("probe_noise", minimum=0.0)
        max_step = finite("max_step", positive=True)
        cutoff = finite("cutoff_frequency", positive=True)
        seed = v("noise_seed")
        if seed < 0:
            problems.append(f"noise_seed: expected >= 0, got {seed!r}")
        speed = self._rvals.item(self._vr_speed)
        if problems or rotor is None:
            self._failed = "; ".join(problems)
            for p in problems:
                self._error(p)
            return
        if ratio > 0.0:
            rotor = dataclasses.replace(rotor, damping=model_mod.Damping(modal_ratio=ratio))
        system = core.RotorSystem(rotor)
        forcing = core.forcing_vectors(system, core.Excitation(points=tuple(points), **coeffs))
        integ = transient.RotorIntegrator(
            system, forcing, cutoff_hz=cutoff, max_step=max_step,
            extrapolate_speed=bool(v("speed_extrapolation")), noise_rms=noise, seed=seed)
        integ.start(self._start_time, speed, steady=bool(v("start_steady")),
                    forces=self._rvals[self._f0:self._f1].copy())
        self._integ = integ
        self._publish()

    def _publish(self):
        integ = self._integ
        rv = self._rvals
        rv[self._out0:self._out1] = integ.outputs
        rv[self._vr_angle] = integ.angle
        rv[self._vr_kp] = integ.keyphasor_time
        self._ivals[self._vr_rev] = integ.revolutions

    def do_step(self, current_time, step_size):
        integ = self._integ
        if integ is None:
            self._error(f"doStep at t = {current_time!r} s: the FMU is not initialised ("
                        f"{self._failed or 'exitInitializationMode was not called'})")
            return True
        rv = self._rvals
        forces = rv[self._f0:self._f1].tolist()
        try:
            integ.advance(current_time, step_size, rv.item(self._vr_speed),
                          forces if any(forces) else None)
        except Exception as exc:   # the host must never see a Python exception
            self._error(f"doStep at t = {current_time!r} s, step {step_size!r} s: "
                        f"{type(exc).__name__}: {exc}")
            return True
        rv[self._out0:self._out1] = integ.outputs
        rv[self._vr_angle] = integ.angle
        rv[self._vr_kp] = integ.keyphasor_time
        self._ivals[self._vr_rev] = integ.revolutions
        return True

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return {"values": list(self._values), "reals": self._rvals.tolist(),
                "integers": self._ivals.tolist(), "initialised": self._initialised,
                "failed": self._failed,
                "integrator": None if self._integ is None else self._integ.get_state()}

    def _set_fmu_state(self, state):
        try:
            if state["integrator"] is not None and self._integ is None:
                self._error("setFMUstate: the state was saved after initialisation; this "
                            "instance is not initialised")
                return
            self._values[:] = state["values"]
            self._rvals[:] = state["reals"]          # in place: the binary holds the address
            self._ivals[:] = state["integers"]
            self._initialised = state["initialised"]
            self._failed = state["failed"]
            if state["integrator"] is not None:
                self._integ.set_state(state["integrator"])
        except Exception as exc:   # the host must never see a Python exception
            self._error(f"setFMUstate: not a state of this FMU ({type(exc).__name__}: {exc})")
