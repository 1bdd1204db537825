"""The issue-8 accuracy table: the time step against the independent full-model reference.

Every case drives a *stepper* the way a co-simulation master does (inputs sampled at the
communication points, with or without their first time derivatives) and compares its outputs
with :mod:`reference_integrator` (exact for piecewise-constant speed, Newmark-Richardson for
varying speed, closed forms for steady state and statics).  Two steppers:

* ``before``: today's Python integrator, :class:`rotorfe.transient.RotorIntegrator` (it
  takes no input derivatives, no base motion, no detached bearing);
* ``after``: the C step (``fmu_src/step``) through its ctypes binding.

``python tests/accuracy_table.py`` prints the whole table (before / after);
``tests/test_step_accuracy.py`` asserts the issue's tolerances on the ``after`` figures.
Figures are the largest error over the compared channels, relative to each channel's peak
(probe displacements and bearing forces unless a case says otherwise).
"""

from __future__ import annotations

import copy
import math
import sys
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from rotorfe import Excitation, PointUnbalance, RotorSystem, load_model  # noqa: E402

from step import StepError  # noqa: E402

from reference_integrator import (TWO_PI, Pedestal, ReferenceModel,  # noqa: E402
                                  ReferenceResult,
                                  SpeedProfile, coupled_reference, deepthikumar_with_bearings, relative_error, simulate_exact,
                                  simulate_newmark)

EXC = Excitation(ecc_x=(2e-5, 0.0, -1e-5), ecc_y=(0.0, 1e-5), bow_x=(0.0, 1e-5),
                 bow_y=(0.0, 0.0, -5e-6),
                 points=(PointUnbalance(7, 2e-5, 0.3), PointUnbalance(1, 5e-6, 2.0)))
NO_EXC = Excitation()
H_REF = 4e-5          # Newmark steps of the reference (and h/2, Richardson)


# --------------------------------------------------------------------------- models
def cutoff_of(key: str) -> float | None:
    """The steppers' cutoff frequency (Hz) when a key ends in ``@<Hz>``; None: each
    stepper's default (the C step's export: ``"auto"``, rotorfe.export.choose_cutoff;
    rotorfe.transient: 3 kHz)."""
    return float(key.split("@")[1]) if "@" in key else None


def cutoff_options(key: str) -> dict:
    """The ``cutoff_hz`` keyword of a key (none: the default)."""
    return {} if cutoff_of(key) is None else {"cutoff_hz": cutoff_of(key)}


@lru_cache(maxsize=None)
def system(key: str = "deepthikumar2013") -> RotorSystem:
    """Models by key: the bundled rotor, stiff-bearing variants ``k5e6`` ..., ``three``
    (a third bearing, k 8000 N/m, c 55 N s/m, at node 9: detaching it leaves the rotor
    supported); ``@<Hz>`` at the end sets the steppers' cutoff (the model is the same)."""
    if "@" in key:
        return system(key.split("@")[0])
    if key == "deepthikumar2013":
        return RotorSystem(load_model("deepthikumar2013"))
    if key.startswith("k"):
        return deepthikumar_with_bearings(stiffness=float(key[1:]))
    if key == "three" or key.startswith("three_k"):
        import tomllib

        from rotorfe import rotor_from_dict
        from rotorfe.loader import resolve_model_path
        with open(resolve_model_path("deepthikumar2013"), "rb") as fh:
            d = copy.deepcopy(tomllib.load(fh))
        extra = dict(d["bearings"][1])
        extra.update(node=9, name="middle")
        if key != "three":   # three_k<N/m>: a stiffer third bearing, damping 1e-4 s x k
            k = float(key[len("three_k"):])
            for name in list(extra):
                if name.startswith(("kxx", "kyy")):
                    extra[name] = k
                elif name.startswith(("cxx", "cyy")):
                    extra[name] = 1e-4 * k
                elif name.startswith(("kxy", "kyx", "cxy", "cyx")):
                    extra[name] = 0.0
        d["bearings"].append(extra)
        d["name"] = f"deepthikumar2013_{key}_bearings"
        return RotorSystem(rotor_from_dict(d, source="deepthikumar2013 + bearing at node 9"))
    raise KeyError(key)


@lru_cache(maxsize=None)
def reference_model(key: str, exc: Excitation = EXC, detached: tuple = ()) -> ReferenceModel:
    if "@" in key:
        return reference_model(key.split("@")[0], exc, detached)
    return ReferenceModel(system(key), exc, detached=detached)


# --------------------------------------------------------------------------- steppers
class NotSupported(Exception):
    """The stepper cannot do what the case asks (reported as n/a in the table)."""


def _names(sysm: RotorSystem):
    return ReferenceModel(sysm).channel_names


class BeforeStepper:
    """Today's rotorfe.transient.RotorIntegrator behind the rotorstep input/output layout."""

    label = "before (rotorfe.transient)"

    def __init__(self, key: str, exc: Excitation, *, detached=(), start_steady=True):
        from rotorfe import forcing_vectors
        from rotorfe.transient import RotorIntegrator
        if detached:
            raise NotSupported("no detachable bearings")
        sysm = system(key)
        self.nb = len(sysm.rotor.bearings)
        self.np_ = len(sysm.rotor.probes)
        self.integ = RotorIntegrator(sysm, forcing_vectors(sysm, exc), **cutoff_options(key))
        self.steady = start_steady
        all_names = _names(sysm)
        self.names = tuple(n for n in all_names if n.startswith("probe") or "_force_" in n)

    def _split(self, inputs):
        u = np.asarray(inputs, dtype=float)
        forces = np.empty(2 * self.nb)
        for k in range(self.nb):
            if np.any(u[1 + 6 * k + 2:1 + 6 * k + 6]):
                raise NotSupported("no base-motion inputs")
            forces[2 * k:2 * k + 2] = u[1 + 6 * k:3 + 6 * k]
        return float(u[0]), forces

    def init(self, t0, inputs, dinputs=None):
        w, f = self._split(inputs)
        self.integ.start(t0, w, steady=self.steady, forces=f)

    def step(self, t, h, inputs, dinputs=None):      # derivatives: not supported, ignored
        w, f = self._split(inputs)
        self.integ.advance(t, h, w, f)

    def channels(self):
        return np.asarray(self.integ.outputs, dtype=float)

    def angle(self):
        return self.integ.angle


_EXPORTS: dict = {}


def _exported(key: str) -> Path:
    path = _EXPORTS.get(key)
    if path is None:
        from rotorfe.export import export_model
        tmp = Path(tempfile.mkdtemp(prefix="rotorstep_acc_"))
        path = export_model(system(key), tmp / "model.rsm", **cutoff_options(key),
                            shaft_damping_ratio=0.0, n_unbalance=6)
        _EXPORTS[key] = path
    return path


class AfterStepper:
    """The C step (fmu_src/step) through its ctypes binding."""

    label = "after (C step)"

    def __init__(self, key: str, exc: Excitation, *, detached=(), start_steady=True):
        from step import Step
        sysm = system(key)
        s = self.s = Step(_exported(key))
        for axis, coeffs in enumerate((exc.ecc_x, exc.ecc_y)):
            for i, c in enumerate(coeffs):
                s.set_param(s.par_ecc(axis, i), c)
        for axis, coeffs in enumerate((exc.bow_x, exc.bow_y)):
            for i, c in enumerate(coeffs):
                s.set_param(s.par_bow(axis, i), c)
        for j, p in enumerate(exc.points):
            s.set_param(s.par_unbalance(j, 0), p.node)
            s.set_param(s.par_unbalance(j, 1), p.mass_radius)
            s.set_param(s.par_unbalance(j, 2), p.angle)
        for k in detached:
            s.set_param(s.par_detach(k), 1.0)
        s.set_param(s.PAR_START_STEADY, 1.0 if start_steady else 0.0)
        self.names = _names(sysm)
        self._n = len(self.names)

    def init(self, t0, inputs, dinputs=None):
        self.s.init(t0, inputs, dinputs)

    def step(self, t, h, inputs, dinputs=None):
        self.s.step(t, h, inputs, dinputs)

    def channels(self):
        return np.asarray(self.s.outputs[:self._n], dtype=float)

    def angle(self):
        return self.s.outputs[self.s.out_angle()]


class ReferenceStepper:
    """The exact reference behind the stepper interface: a check of the driver, the masters
    and the error measure.  Per communication step the speed is held at its mid-step value
    (from the derivative when given, else the sample) and the inputs are linear (u + du s)."""

    label = "reference stepper (check)"

    def __init__(self, key: str, exc: Excitation, *, detached=(), start_steady=True):
        self.model = reference_model(key, exc, tuple(detached))
        self.names = self.model.channel_names
        self.steady = start_steady
        self.nb = self.model.nb

    def _uf(self, t0, inputs, dinputs):
        u = np.asarray(inputs[1:], dtype=float)
        du = np.zeros_like(u) if dinputs is None else np.asarray(dinputs[1:], dtype=float)
        return lambda t: u[None, :] + du[None, :] * (np.atleast_1d(t) - t0)[:, None]

    def init(self, t0, inputs, dinputs=None):
        m = self.model
        u0 = np.asarray(inputs[1:], dtype=float)
        w0 = float(inputs[0])
        if self.steady:
            from reference_integrator import _initial_state
            self.q, self.v = _initial_state(m, "steady", w0, u0)
        else:
            self.q, self.v = m.static(u0), np.zeros(m.n)
        self.th, self.w_prev = 0.0, w0
        self._ch = m.channels(self.q, self.v, u0[None, :], [w0])[0]

    def step(self, t, h, inputs, dinputs=None):
        w = float(inputs[0]) + (0.5 * h * float(dinputs[0]) if dinputs is not None else 0.0)
        r = simulate_exact(self.model, times=[t, t + h], speeds=[w],
                           inputs=self._uf(t, inputs, dinputs), start=(self.q, self.v),
                           theta0=self.th, speed_before=self.w_prev)
        self.q, self.v, self.th, self.w_prev = r.q[-1], r.v[-1], r.angle[-1], w
        self._ch = r.channels[-1]

    def channels(self):
        return self._ch

    def angle(self):
        return self.th % TWO_PI


STEPPERS = {"before": BeforeStepper, "after": AfterStepper, "check": ReferenceStepper}



# --------------------------------------------------------------------------- driving
@dataclass(frozen=True)
class Run:
    time: np.ndarray
    channels: np.ndarray      # (nt, n_names)
    names: tuple
    angle: np.ndarray


def drive(stepper_cls, key, exc, *, h, t_end, profile: SpeedProfile, inputs=None,
          speed_derivative=False, input_derivatives=False, detached=(), start_steady=True,
          feedback=None) -> Run:
    """Run a stepper at communication step h over [0, t_end].

    ``inputs(t) -> (u, du)`` give the non-speed inputs (nt, 6 nb) and their derivatives;
    ``feedback(outputs_dict) -> u or (u, du)`` (optional) computes inputs from the outputs at
    the current communication point (an explicit loop: external bearing, pedestals), added to
    ``inputs``.
    """
    sysm = system(key)
    nb = len(sysm.rotor.bearings)
    n_in = 1 + 6 * nb
    st = stepper_cls(key, exc, detached=detached, start_steady=start_steady)
    n = int(round(t_end / h))
    t = np.arange(n + 1) * h
    w = np.asarray(profile.speed(t), dtype=float)
    dw = np.asarray(profile.accel(t), dtype=float)
    if inputs is not None:
        u, du = inputs(t)
    else:
        u, du = np.zeros((t.size, 6 * nb)), np.zeros((t.size, 6 * nb))
    give_d = speed_derivative or input_derivatives
    out = np.empty((t.size, len(st.names)))
    ang = np.empty(t.size)

    def vec(i, fb):
        x = np.empty(n_in)
        x[0] = w[i]
        fb_u, fb_du = (None, None) if fb is None else (fb if isinstance(fb, tuple)
                                                       else (fb, None))
        x[1:] = u[i] if fb_u is None else u[i] + fb_u
        d = None
        if give_d:
            d = np.zeros(n_in)
            if speed_derivative:
                d[0] = dw[i]
            if input_derivatives:
                d[1:] = du[i] if fb_du is None else du[i] + fb_du
        return x, d

    fb = None
    x, d = vec(0, fb)
    st.init(0.0, x, d)
    out[0], ang[0] = st.channels(), st.angle()
    for i in range(n):
        if feedback is not None:
            fb = feedback(dict(zip(st.names, out[i])))
        x, d = vec(i, fb)
        st.step(t[i], h, x, d)
        out[i + 1], ang[i + 1] = st.channels(), st.angle()
    return Run(t, out, st.names, ang)


def compare(run: Run, ref, *, channels=None, every=1) -> float:
    """Largest error over the selected channels relative to each channel's peak."""
    names = channels or [n for n in run.names if n.startswith("probe") or "_force_" in n]
    got = np.column_stack([run.channels[:, run.names.index(n)] for n in names])
    r = np.column_stack([ref.column(n) for n in names])[::every]
    m = min(got.shape[0], r.shape[0])
    return float(relative_error(got[:m], r[:m]).max())


def sampled_inputs(fun, dfun, nb):
    """inputs(t) -> (u, du) from a value and a derivative function of t, (nt, 6 nb) each."""
    def inputs(t):
        return fun(t), dfun(t)
    return inputs


def piecewise_linear_of(inputs, h):
    """The input a stepper sees when given samples and derivatives: u_i + du_i (t - t_i)."""
    def u(t):
        t = np.atleast_1d(t)
        ti = np.floor(t / h + 1e-9) * h
        ui, dui = inputs(ti)
        return ui + dui * (t - ti)[:, None]
    return u


def held_of(inputs, h):
    """The input a stepper sees with samples held over the step."""
    def u(t):
        t = np.atleast_1d(t)
        return inputs(np.floor(t / h + 1e-9) * h)[0]
    return u


# --------------------------------------------------------------------------- references
@lru_cache(maxsize=None)
def ramp_reference(key, w0_hz, w1_hz, rate_hz_s, hold, output_step=1e-3, h=None):
    if "@" in key:   # the reference does not depend on the steppers' cutoff
        return ramp_reference(key.split("@")[0], w0_hz, w1_hz, rate_hz_s, hold, output_step, h)
    if h is None:    # bearing modes of stiff bearings (~2.9 kHz at 5e8 N/m) need finer steps
        h = 1e-5 if key.startswith("k") and float(key[1:]) > 1e7 else H_REF
    dur = (w1_hz - w0_hz) / rate_hz_s
    prof = SpeedProfile.ramp(TWO_PI * w0_hz, TWO_PI * rate_hz_s, dur)
    t_end = round((dur + hold) / output_step) * output_step
    ref = simulate_newmark(reference_model(key), profile=prof, t_end=t_end, h=h,
                           output_step=output_step)
    return prof, t_end, ref


FAST = dict(w0=TWO_PI * 100.0, w1=TWO_PI * 120.0, ta=0.005, tb=0.006, t_end=0.04)


@lru_cache(maxsize=None)
def fast_change_reference():
    f = FAST
    prof = SpeedProfile.piecewise_linear([0.0, f["ta"], f["tb"]], [f["w0"], f["w0"], f["w1"]])
    ref = simulate_newmark(reference_model("deepthikumar2013"), profile=prof,
                           t_end=f["t_end"], h=1e-5, output_step=1e-4)
    return prof, ref


# --------------------------------------------------------------------------- cases
def case_runup(stepper_cls, rate_hz_s, w0_hz, w1_hz, hold=0.02, h=1e-3, key="deepthikumar2013",
               derivatives=False):
    prof, t_end, ref = ramp_reference(key, w0_hz, w1_hz, rate_hz_s, hold)
    run = drive(stepper_cls, key, EXC, h=h, t_end=t_end, profile=prof,
                speed_derivative=derivatives)
    return compare(run, ref, every=int(round(h / 1e-3)) if h >= 1e-3 else 1)


def case_step_independence(stepper_cls, steps=(5e-4, 1e-3, 2e-3, 5e-3)):
    """200 Hz/s through the critical at several steps, speed as samples: error vs the
    reference at each step and the largest pairwise spread of the outputs, at the 10 ms points
    of the ramp (150 -> 185 Hz in 0.175 s; after its end a step without derivatives outputs a
    prediction that continues the ramp for one step)."""
    prof, t_end, ref = ramp_reference("deepthikumar2013", 150.0, 185.0, 200.0, 0.025)
    common = 0.01
    n_keep = int(0.175 / common + 1e-9) + 1          # 0 .. 0.17 s
    ref = ReferenceResult(ref.time[:10 * n_keep:10], ref.speed[:10 * n_keep:10],
                          ref.angle[:10 * n_keep:10], ref.q[:10 * n_keep:10],
                          ref.v[:10 * n_keep:10], ref.channels[:10 * n_keep:10], ref.names)
    runs = {}
    errs = {}
    for h in steps:
        run = drive(stepper_cls, "deepthikumar2013", EXC, h=h, t_end=t_end, profile=prof)
        k = int(round(common / h))
        sub = Run(run.time[::k][:n_keep], run.channels[::k][:n_keep], run.names,
                  run.angle[::k][:n_keep])
        runs[h] = sub
        errs[h] = compare(sub, ref)
    names = [n for n in runs[steps[0]].names if n.startswith("probe") or "_force_" in n]
    idx = [runs[steps[0]].names.index(n) for n in names]
    refc = np.column_stack([ref.column(n) for n in names])
    peak = np.max(np.abs(refc), axis=0)
    spread = 0.0
    for a in steps:
        for b in steps:
            d = np.max(np.abs(runs[a].channels[:, idx] - runs[b].channels[:, idx]), axis=0)
            spread = max(spread, float(np.max(d / peak)))
    return errs, spread


def case_fast_change(stepper_cls, *, h, derivatives):
    prof, ref = fast_change_reference()
    run = drive(stepper_cls, "deepthikumar2013", EXC, h=h, t_end=FAST["t_end"], profile=prof,
                speed_derivative=derivatives)
    return compare(run, ref, every=int(round(h / 1e-4)))


def case_angle_trapezoid(stepper_cls, h, w0=TWO_PI * 10.0, acc=TWO_PI * 200.0, t_end=0.2):
    """Largest |angle - trapezoid of the samples| (rad) from the second step on."""
    prof = SpeedProfile.ramp(w0, acc, 10.0)
    n = int(round(t_end / h))
    run = drive(stepper_cls, "deepthikumar2013", EXC, h=h, t_end=n * h, profile=prof)
    w = prof.speed(run.time)
    trap = np.concatenate([[0.0], np.cumsum(0.5 * h * (w[1:] + w[:-1]))])
    d = np.angle(np.exp(1j * (run.angle - trap)))
    return float(np.max(np.abs(d[2:])))


@lru_cache(maxsize=None)
def steady_speeds_hz():
    """5..200 Hz every 5 Hz plus the peaks (criticals) of the probe amplitudes."""
    m = reference_model("deepthikumar2013")
    grid = np.arange(5.0, 200.0 + 1e-9, 0.05)
    amp = np.array([np.abs(m.harmonic(TWO_PI * f)[np.concatenate(m.probe_dofs)]).max()
                    for f in grid])
    peaks = [grid[i] for i in range(1, grid.size - 1) if amp[i] > amp[i - 1]
             and amp[i] >= amp[i + 1]]
    return tuple(sorted(set(np.round(np.arange(5.0, 200.1, 5.0), 6)) | set(np.round(peaks, 6))))


def case_steady_state(stepper_cls, speeds_hz=None, steps=20, h=1e-3):
    """Largest error (relative to the probe's amplitude) against the harmonic solution."""
    speeds = steady_speeds_hz() if speeds_hz is None else speeds_hz
    m = reference_model("deepthikumar2013")
    worst = (0.0, None)
    for f in speeds:
        w = TWO_PI * f
        run = drive(stepper_cls, "deepthikumar2013", EXC, h=h, t_end=steps * h,
                    profile=SpeedProfile.constant(w))
        q = m.harmonic(w)
        for p, dofs in enumerate(m.probe_dofs):
            ref = np.real(q[dofs][None, :] * np.exp(1j * w * run.time)[:, None])
            got = np.column_stack([run.channels[:, run.names.index(f"probe{p + 1}_{a}")]
                                   for a in "xy"])
            err = np.max(np.abs(got - ref)) / np.abs(q[dofs]).max()
            if err > worst[0]:
                worst = (float(err), float(f))
    return worst


STEP_FORCE = dict(w=TWO_PI * 123.4, t_on=0.01, force=100.0, t_end=0.1)


def _step_force_inputs(t):
    t = np.atleast_1d(t)
    u = np.zeros((t.size, 12))
    u[:, 0] = np.where(t >= STEP_FORCE["t_on"] - 1e-12, STEP_FORCE["force"], 0.0)
    return u, np.zeros_like(u)


@lru_cache(maxsize=None)
def step_force_reference(h=1e-3):
    s = STEP_FORCE
    t = np.arange(0.0, s["t_end"] + 1e-12, h)
    return simulate_exact(reference_model("deepthikumar2013"), times=t,
                          speeds=np.full(t.size - 1, s["w"]), inputs=held_of(_step_force_inputs,
                                                                                h))


def case_step_force(stepper_cls, h=1e-3):
    s = STEP_FORCE
    run = drive(stepper_cls, "deepthikumar2013", EXC, h=h, t_end=s["t_end"],
                profile=SpeedProfile.constant(s["w"]), inputs=_step_force_inputs,
                input_derivatives=True)
    return compare(run, step_force_reference(h))


T_ON = 0.005     # force and base inputs switch on at this sample (zero before: every start
                 # convention agrees)


def _switched_on(fun):
    def inputs(t):
        t = np.atleast_1d(t)
        u, du = fun(t - T_ON)
        on = (t >= T_ON - 1e-12)[:, None]
        return np.where(on, u, 0.0), np.where(on, du, 0.0)
    return inputs


def _force_500_wave(t):
    t = np.atleast_1d(t)
    u = np.zeros((t.size, 12))
    du = np.zeros_like(u)
    om = TWO_PI * 500.0
    u[:, 6] = 10.0 * np.sin(om * t + 0.7)                 # bearing 2 fx
    du[:, 6] = 10.0 * om * np.cos(om * t + 0.7)
    u[:, 1] = 5.0 * np.cos(om * t)                       # bearing 1 fy
    du[:, 1] = -5.0 * om * np.sin(om * t)
    return u, du


_force_500 = _switched_on(_force_500_wave)


def case_force_500(stepper_cls):
    return case_inputs(stepper_cls, "force_500")


STATIC_F = (10.0, -4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.5, 0.0, 0.0, 0.0, 0.0)


def case_static(stepper_cls):
    """W = 0, constant forces, start at rest: relative error against K^-1 f."""
    m = reference_model("deepthikumar2013", NO_EXC)
    u = np.array(STATIC_F)
    q = m.static(u)
    ref_ch = m.channels(q[None, :], np.zeros((1, m.n)), u[None, :], [0.0])[0]

    def inputs(t):
        t = np.atleast_1d(t)
        return np.tile(u, (t.size, 1)), np.zeros((t.size, u.size))

    run = drive(stepper_cls, "deepthikumar2013", NO_EXC, h=1e-3, t_end=0.005,
                profile=SpeedProfile.constant(0.0), inputs=inputs, start_steady=False)
    names = [n for n in run.names if n.startswith("probe") or "_force_" in n]
    got = np.column_stack([run.channels[:, run.names.index(n)] for n in names])
    want = np.array([ref_ch[m.channel_names.index(n)] for n in names])
    return float(np.max(np.abs(got - want[None, :])) / np.max(np.abs(want)))


def case_stiff(stepper_cls, stiffness, w0_hz=100.0, w1_hz=118.0, rate=100.0, cutoff_hz=None,
               journals=True):
    """100 Hz/s through the first critical of the stiff-bearing rotor (107..111 Hz: the
    bending mode with nodes near the bearings, nearly undamped); ``cutoff_hz`` None: the
    steppers' default.
    Every channel the stepper shares with the reference: probes, journal displacements and
    velocities, bearing forces (the journals of stiff bearings barely move: relative to their
    own peak they are the strictest); ``journals=False``: probes and bearing forces."""
    key = f"k{stiffness:g}" + ("" if cutoff_hz is None else f"@{cutoff_hz:g}")
    prof, t_end, ref = ramp_reference(key, w0_hz, w1_hz, rate, 0.0)
    run = drive(stepper_cls, key, EXC, h=1e-3, t_end=t_end, profile=prof)
    return compare(run, ref, channels=[n for n in run.names if n in ref.names] if journals
                   else None)


@lru_cache(maxsize=None)
def rest_runup_reference(key, rate_hz_s, w1_hz, t_end):
    prof = SpeedProfile.ramp(0.0, TWO_PI * rate_hz_s, w1_hz / rate_hz_s)
    return prof, simulate_newmark(reference_model(key), profile=prof, t_end=t_end, h=2e-5,
                                  start="rest")


def case_rest_runup(stepper_cls, stiffness=5e6, rate_hz_s=1000.0, w1_hz=150.0, t_end=0.2):
    """Run-up from rest (W = 0, static) through the critical, speed with derivatives (the
    pedestal rows' speed history, without pedestals)."""
    key = f"k{stiffness:g}"
    prof, ref = rest_runup_reference(key, rate_hz_s, w1_hz, t_end)
    run = drive(stepper_cls, key, EXC, h=1e-3, t_end=t_end, profile=prof,
                speed_derivative=True, start_steady=False)
    return compare(run, ref)


def _base_motion_wave(t):
    t = np.atleast_1d(t)
    u = np.zeros((t.size, 12))
    du = np.zeros_like(u)
    o1, o2 = TWO_PI * 50.0, TWO_PI * 30.0
    u[:, 2], u[:, 4] = 1e-5 * np.sin(o1 * t), 1e-5 * o1 * np.cos(o1 * t)      # b1 x, vx
    du[:, 2], du[:, 4] = 1e-5 * o1 * np.cos(o1 * t), -1e-5 * o1 * o1 * np.sin(o1 * t)
    u[:, 9], u[:, 11] = 5e-6 * np.cos(o2 * t), -5e-6 * o2 * np.sin(o2 * t)    # b2 y, vy
    du[:, 9], du[:, 11] = -5e-6 * o2 * np.sin(o2 * t), -5e-6 * o2 * o2 * np.cos(o2 * t)
    return u, du


_base_motion = _switched_on(_base_motion_wave)


INPUT_CASES = {"force_500": _force_500, "base_motion": _base_motion}


@lru_cache(maxsize=None)
def input_reference(name, h=1e-3, t_end=0.1, speed=TWO_PI * 100.0):
    """Exact reference fed the piecewise-linear input a stepper sees (sample + derivative)."""
    t = np.arange(0.0, t_end + 1e-12, h)
    return simulate_exact(reference_model("deepthikumar2013"), times=t,
                          speeds=np.full(t.size - 1, speed),
                          inputs=piecewise_linear_of(INPUT_CASES[name], h))


def case_inputs(stepper_cls, name, *, journals=False, h=1e-3, t_end=0.1):
    """Inputs given with derivatives at constant speed (100 Hz); ``journals``: compare the
    journal displacements too."""
    run = drive(stepper_cls, "deepthikumar2013", EXC, h=h, t_end=t_end,
                profile=SpeedProfile.constant(TWO_PI * 100.0), inputs=INPUT_CASES[name],
                input_derivatives=True)
    names = None
    if journals:
        names = [n for n in run.names if not n.endswith(("_vx", "_vy"))]
    return compare(run, input_reference(name, h, t_end), channels=names)


def case_base_motion(stepper_cls):
    return case_inputs(stepper_cls, "base_motion", journals=True)


DETACH = dict(rate=TWO_PI * 500.0, t_end=0.2, k=2)      # third bearing (node 9) detached


def detached_profile():
    return SpeedProfile.ramp(0.0, DETACH["rate"], 10.0)


@lru_cache(maxsize=None)
def detached_reference(key="three"):
    prof = detached_profile()
    m = ReferenceModel(system(key), Excitation(ecc_x=EXC.ecc_x, ecc_y=EXC.ecc_y,
                                               points=EXC.points))
    h = 2e-5 if key == "three" else 5e-6
    return prof, simulate_newmark(m, profile=prof, t_end=DETACH["t_end"], h=h,
                                  output_step=1e-4, start="rest")


def detached_loop_gain(key="three") -> float:
    """Static gain of the explicit external-bearing loop: the detached bearing's stiffness
    times the rotor's static compliance at that journal with the bearing detached (x
    direction; K^-1 of the other bearings and the shaft).  The step's quasi-static part
    answers a force within the same step, so the loop f -> -k S f diverges at any step size
    once this exceeds 1."""
    sysm = system(key)
    k = DETACH["k"]
    brg = sysm.rotor.bearings[k]
    kk, _ = brg.coefficients(0.0)
    K = np.array(sysm.K(0.0), dtype=float)     # a copy: modified below
    d = sysm.dof(brg.node, "u")
    K[np.ix_([d, d + 1], [d, d + 1])] -= kk     # detach it (u, v of the node)
    return float(kk[0, 0] * np.linalg.inv(K)[d, d])


def _external_loop(stepper_cls, key_fmu, key_ref, h, dk, dc, detached):
    """Run-up from rest at 500 Hz/s with bearing 3's force -(dk x + dc v) fed from its journal
    outputs (held over the step) against the monolithic reference of ``key_ref``; inf when
    the loop blows up."""
    k, nb = DETACH["k"], 3
    exc = Excitation(ecc_x=EXC.ecc_x, ecc_y=EXC.ecc_y, points=EXC.points)

    def feedback(o):
        x = np.array([o[f"bearing{k + 1}_x"], o[f"bearing{k + 1}_y"]])
        v = np.array([o[f"bearing{k + 1}_vx"], o[f"bearing{k + 1}_vy"]])
        u = np.zeros(6 * nb)
        u[6 * k:6 * k + 2] = -(dk @ x + dc @ v)
        return u

    with np.errstate(over="ignore", invalid="ignore"):
        try:
            run = drive(stepper_cls, key_fmu, exc, h=h, t_end=DETACH["t_end"],
                        profile=detached_profile(), detached=detached, feedback=feedback)
        except StepError:    # the C step refuses non-finite inputs: the loop diverged
            return math.inf
    if not np.all(np.isfinite(run.channels)):
        return math.inf
    ref = detached_reference(key_ref)[1]
    names = [n for n in run.names if n.startswith("probe") or n.startswith(("bearing1_f",
                                                                           "bearing2_f"))]
    return compare(run, ref, channels=names, every=int(round(h / 1e-4)))


def case_detached(stepper_cls, h=1e-4, key="three"):
    """Bearing 3 detached, its force closed by the master from the journal outputs
    (f = -(k x + c v), held over the step), run-up from rest at 500 Hz/s.  ``key``: the
    rotor (``three``: the third bearing as the others, 8000 N/m; ``three_k<N/m>``: stiffer).
    A run that blows up returns inf."""
    kk, cc = system(key).rotor.bearings[DETACH["k"]].coefficients(0.0)
    return _external_loop(stepper_cls, key, key, h, kk, cc, (DETACH["k"],))


def case_linearised(stepper_cls, h=1e-3, key_fmu="three_k7e5", key_true="three_k1e6"):
    """A stiff external bearing kept inside the step at a linearisation (the rotor of
    ``key_fmu``, bearing 3 attached), the master feeding only the remainder
    f = -((k_true - k_lin) x + (c_true - c_lin) v) through the force inputs, against the
    monolithic reference of ``key_true``; run-up from rest at 500 Hz/s."""
    k = DETACH["k"]
    k_lin, c_lin = system(key_fmu).rotor.bearings[k].coefficients(0.0)
    k_true, c_true = system(key_true).rotor.bearings[k].coefficients(0.0)
    return _external_loop(stepper_cls, key_fmu, key_true, h, k_true - k_lin, c_true - c_lin, ())


PEDESTAL = dict(mass=50.0, zeta=0.02, bearing=5e6, rate=TWO_PI * 1000.0, w1=TWO_PI * 150.0,
                t_end=0.2)


def _pedestals(kp):
    p = PEDESTAL
    return [Pedestal(p["mass"], kp, 2.0 * p["zeta"] * math.sqrt(kp * p["mass"]))] * 2


@lru_cache(maxsize=None)
def pedestal_reference(kp, constant=None, t_end=None):
    """Run-up from rest (constant None; Newmark-Richardson, 20/10 us) or ``constant`` speed
    (rad/s) from rest at t = 0 (the exact method: the sudden unbalance excites every mode,
    which Newmark at 20 us would get wrong by 0.5 %)."""
    p = PEDESTAL
    t_end = p["t_end"] if t_end is None else t_end
    key = f"k{p['bearing']:g}"
    if constant is not None:
        prof = SpeedProfile.constant(constant)
        t = np.arange(0.0, t_end + 1e-12, 1e-3)
        m = ReferenceModel(system(key), EXC, pedestals=_pedestals(kp))
        return prof, simulate_exact(m, times=t, speeds=np.full(t.size - 1, constant),
                                    start="rest")
    prof = SpeedProfile.ramp(0.0, p["rate"], p["w1"] / p["rate"])
    ref = coupled_reference(system(key), EXC, pedestals=_pedestals(kp), profile=prof,
                            t_end=t_end, output_step=1e-3, h=2e-5, start="rest")
    return prof, ref


class _PedestalMaster:
    """Each pedestal (x and y) stepped exactly over the communication step with the bearing
    force linear in the step.  Jacobi (both sides use the values at the step start): F + F' s,
    F' = k (v_j - v_b) + c (backward difference of v_j - v_b).  ``sequential`` (rotor first,
    then the pedestals over the same step): F interpolated between the step's two ends."""

    def __init__(self, kp, h, nb, *, displacement_in: bool, sequential: bool = False):
        import scipy.linalg
        ped = _pedestals(kp)[0]
        a = np.zeros((4, 4))          # [x, v, F, F']
        a[0, 1] = 1.0
        a[1] = (-ped.stiffness / ped.mass, -ped.damping / ped.mass, 1.0 / ped.mass, 0.0)
        a[2, 3] = 1.0
        self.e = scipy.linalg.expm(a * h)
        self.h = h
        self.dforce = np.zeros((nb, 2))
        self.rel_v = np.zeros((nb, 2))
        self.ped = ped
        self.state = np.zeros((nb, 2, 2))       # bearing, axis, (x, v)
        self.force = np.zeros((nb, 2))
        self.nb = nb
        self.first = True
        self.displacement_in = displacement_in
        self.sequential = sequential
        if sequential and not displacement_in:
            raise ValueError("sequential coupling: displacement-in only")

    def __call__(self, o):
        if self.sequential:
            return self._sequential(o)
        if not self.first:
            self._advance(self.dforce)
        for k in range(self.nb):
            self.force[k] = (o[f"bearing{k + 1}_force_x"], o[f"bearing{k + 1}_force_y"])
            kk, cc = self.bearing
            if not self.displacement_in:    # the output is k q + c q' (fixed base)
                self.force[k] -= kk @ self.state[k, :, 0] + cc @ self.state[k, :, 1]
            if f"bearing{k + 1}_vx" in o:
                rel = np.array([o[f"bearing{k + 1}_vx"], o[f"bearing{k + 1}_vy"]]) \
                    - self.state[k, :, 1]
                acc_rel = np.zeros(2) if self.first else (rel - self.rel_v[k]) / self.h
                self.dforce[k] = kk @ rel + cc @ acc_rel
                self.rel_v[k] = rel
            else:                           # no journal velocity output: backward difference
                self.dforce[k] = 0.0 if self.first else (self.force[k] - self.rel_v[k]) / self.h
                self.rel_v[k] = self.force[k]
        self.first = False
        return self._inputs()

    def _sequential(self, o):
        new = np.array([[o[f"bearing{k + 1}_force_x"], o[f"bearing{k + 1}_force_y"]]
                        for k in range(self.nb)])
        if not self.first:
            self._advance((new - self.force) / self.h)
        self.first = False
        self.force = new
        return self._inputs()

    def _advance(self, dforce):
        """Each pedestal over one step under the force ``self.force + dforce s``."""
        for k in range(self.nb):
            for ax in range(2):
                x, v = self.state[k, ax]
                self.state[k, ax] = (self.e @ np.array(
                    [x, v, self.force[k, ax], dforce[k, ax]]))[:2]

    def _inputs(self):
        """The rotor's inputs from the pedestal states: base motion (with derivatives) or,
        force in, the bearing's pull of the moving base."""
        u = np.zeros(6 * self.nb)
        du = np.zeros(6 * self.nb)
        p = self.ped
        for k in range(self.nb):
            x, v = self.state[k, :, 0], self.state[k, :, 1]
            acc = (self.force[k] - p.stiffness * x - p.damping * v) / p.mass
            if self.displacement_in:
                u[6 * k + 2:6 * k + 4], u[6 * k + 4:6 * k + 6] = x, v
                du[6 * k + 2:6 * k + 4], du[6 * k + 4:6 * k + 6] = v, acc
            else:
                kk, cc = self.bearing
                u[6 * k:6 * k + 2] = kk @ x + cc @ v
        return u, du


def case_pedestals(stepper_cls, kp, h=1e-3, constant=None, t_end=None, sequential=False):
    """Rotor on 50 kg pedestals (5e6 N/m bearings), pedestals stepped by the master and
    coupled at h: the after stepper gets displacement/velocity in (with derivatives), the
    before stepper the bearing force of the base motion as force input.  Run-up from rest at
    1000 Hz/s to 150 Hz (or at the ``constant`` speed, rad/s, from rest at t = 0)."""
    p = PEDESTAL
    key = f"k{p['bearing']:g}"
    t_end = p["t_end"] if t_end is None else t_end
    prof, ref = pedestal_reference(kp, constant, t_end)
    master = _PedestalMaster(kp, h, 2, displacement_in=stepper_cls is not BeforeStepper,
                             sequential=sequential)
    brg = system(key).rotor.bearings[0]
    master.bearing = brg.coefficients(0.0)
    run = drive(stepper_cls, key, EXC, h=h, t_end=t_end, profile=prof, feedback=master,
                input_derivatives=True, speed_derivative=True, start_steady=False)
    names = [n for n in run.names if n.startswith("probe") or "_force_" in n]
    if h < 1e-3:     # the reference is given every 1 ms
        k = int(round(1e-3 / h))
        run = Run(run.time[::k], run.channels[::k], run.names, run.angle[::k])
        h = 1e-3
    return compare(run, ref, channels=names, every=int(round(h / 1e-3)))


# --------------------------------------------------------------------------- the table
def auto_cutoff(stiffness) -> str:
    """The C step's default cutoff of a stiff-bearing variant, as a label suffix."""
    from rotorfe.export import choose_cutoff
    c = choose_cutoff(system(f"k{stiffness:g}"))
    return f"; after: cutoff {c.cutoff_hz:g} Hz, {c.n_modes} modes"


def rows():
    """(case label, tolerance text, function(stepper_cls) -> figure text)."""
    pct = lambda x: f"{100 * x:.3g} %"          # noqa: E731
    out = [
        ("run-up 5 Hz/s, 166 -> 168 Hz (samples, 1 ms)", "0.2 %",
         lambda s: pct(case_runup(s, 5.0, 166.0, 168.0))),
        ("run-up 200 Hz/s, 150 -> 185 Hz", "0.2 %",
         lambda s: pct(case_runup(s, 200.0, 150.0, 185.0))),
        ("run-up 1000 Hz/s, 130 -> 200 Hz", "0.2 %",
         lambda s: pct(case_runup(s, 1000.0, 130.0, 200.0))),
        ("coast-down -200 Hz/s, 185 -> 150 Hz", "0.2 %",
         lambda s: pct(case_runup(s, -200.0, 185.0, 150.0))),
        ("reverse rotation -200 Hz/s, -150 -> -185 Hz", "0.2 %",
         lambda s: pct(case_runup(s, -200.0, -150.0, -185.0))),
        ("100 -> 120 Hz within 1 ms, 1 ms steps with derivatives", "1 %",
         lambda s: pct(case_fast_change(s, h=1e-3, derivatives=True))),
        ("100 -> 120 Hz within 1 ms, 0.1 ms samples", "1 %",
         lambda s: pct(case_fast_change(s, h=1e-4, derivatives=False))),
        ("200 Hz/s ramp at 0.5 / 1 / 2 / 5 ms (vs reference; spread)", "0.2 %; 0.05 %",
         lambda s: (lambda e: " / ".join(pct(x) for x in e[0].values()) + f"; {pct(e[1])}")(
             case_step_independence(s))),
        ("angle - trapezoid of samples, ramp, 0.1 / 0.5 / 1 / 2 / 5 ms (rad)", "1e-9 rad",
         lambda s: " / ".join(f"{case_angle_trapezoid(s, h):.2g}"
                              for h in (1e-4, 5e-4, 1e-3, 2e-3, 5e-3))),
        ("steady state vs harmonic, 5..200 Hz + criticals (worst, at Hz)", "1e-4",
         lambda s: (lambda e: f"{e[0]:.2g} at {e[1]:g} Hz")(case_steady_state(s))),
        ("100 N step force at bearing 1, 123.4 Hz", "0.5 %",
         lambda s: pct(case_step_force(s))),
        ("500 Hz bearing forces with derivatives, 1 ms", "0.5 %",
         lambda s: pct(case_force_500(s))),
        ("static deflection under constant forces", "1e-7 (rounding: cond K)",
         lambda s: f"{case_static(s):.2g}"),
        (f"5e6 N/m bearings, 100 Hz/s, 100 -> 118 Hz (critical 107 Hz){auto_cutoff(5e6)}",
         "0.2 %", lambda s: pct(case_stiff(s, 5e6))),
        (f"5e7 N/m bearings, 100 Hz/s (critical 111 Hz){auto_cutoff(5e7)}", "0.2 %",
         lambda s: pct(case_stiff(s, 5e7))),
        (f"5e8 N/m bearings, 100 Hz/s (critical 111.4 Hz){auto_cutoff(5e8)}", "0.2 %",
         lambda s: pct(case_stiff(s, 5e8))),
        ("5e8 N/m bearings, 100 Hz/s, cutoff 3 kHz (the former default)", "n/a",
         lambda s: pct(case_stiff(s, 5e8, cutoff_hz=3000.0))),
        ("5e6 N/m bearings, 1000 Hz/s from rest, 0 -> 150 Hz", "0.2 %",
         lambda s: pct(case_rest_runup(s))),
        ("moving bearing bases (50 / 30 Hz) with derivatives", "0.5 %",
         lambda s: pct(case_base_motion(s))),
        ("detached bearing + external force loop, 0.1 ms", "1 %",
         lambda s: pct(case_detached(s))),
        ("the same loop at 1 / 2 ms (static loop gain 0.91)", "1 % at 1 ms",
         lambda s: pct(case_detached(s, h=1e-3)) + " / " + pct(case_detached(s, h=2e-3))),
        ("the same loop, third bearing 1e6 N/m (static loop gain 113), 0.1 ms", "diverges",
         lambda s: pct(case_detached(s, h=1e-4, key="three_k1e6"))),
    ]
    def both_schemes(s, kp):
        jac = pct(case_pedestals(s, kp))
        if s is BeforeStepper:
            return jac + " / n/a"
        return jac + " / " + pct(case_pedestals(s, kp, sequential=True))

    for kp in (1e6, 1e7, 1e8):
        out.append((f"50 kg / {kp:g} N/m pedestals, 5e6 N/m bearings, coupled at 1 ms "
                    "(Jacobi / sequential)", "1 %", lambda s, kp=kp: both_schemes(s, kp)))
    return out


def table(which=("before", "after")) -> str:
    lines = ["| case | tolerance | " + " | ".join(STEPPERS[w].label for w in which) + " |",
             "|---|---|" + "---|" * len(which)]
    print("\n".join(lines), flush=True)
    for label, tol, fun in rows():
        cells = []
        for w in which:
            try:
                cells.append(fun(STEPPERS[w]))
            except NotSupported as e:
                cells.append(f"n/a ({e})")
            except Exception as e:       # report, do not hide: the table is a measurement
                cells.append(f"failed: {type(e).__name__}: {str(e)[:80]}")
        lines.append(f"| {label} | {tol} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    return "\n".join(lines)


def coupling_table(which=("check", "after"), steps=(1e-3, 2.5e-4, 1e-4), speeds_hz=(50.0, 150.0),
                   kp=1e7) -> str:
    """The pedestal coupling at constant speed from rest against the step size, Jacobi and
    sequential: ``check`` (the exact rotor reference as the stepper) measures the coupling
    scheme alone."""
    lines = ["| speed | communication step | scheme | "
             + " | ".join(STEPPERS[w].label for w in which) + " |",
             "|---|---|---|" + "---|" * len(which)]
    print("\n".join(lines), flush=True)
    for f in speeds_hz:
        for h in steps:
            for seq in (False, True):
                cells = []
                for w in which:
                    if seq and w == "before":
                        cells.append("n/a")
                        continue
                    try:
                        e = case_pedestals(STEPPERS[w], kp, h=h, constant=TWO_PI * f,
                                           sequential=seq)
                        cells.append(f"{100 * e:.3g} %")
                    except Exception as e:       # a measurement: report, do not hide
                        cells.append(f"failed: {type(e).__name__}: {str(e)[:80]}")
                lines.append(f"| {f:g} Hz | {1e3 * h:g} ms | "
                             f"{'sequential' if seq else 'Jacobi'} | " + " | ".join(cells) + " |")
                print(lines[-1], flush=True)
    return "\n".join(lines)


def pedestal_runup_table(which=("check", "after")) -> str:
    """The table's pedestal rows (run-up from rest through the critical, 1 ms) with the exact
    rotor as the stepper beside the C step: what the coupling alone costs there."""
    lines = ["| pedestal stiffness | scheme | " + " | ".join(STEPPERS[w].label for w in which)
             + " |", "|---|---|" + "---|" * len(which)]
    print("\n".join(lines), flush=True)
    for kp in (1e6, 1e7, 1e8):
        for seq in (False, True):
            cells = [f"{100 * case_pedestals(STEPPERS[w], kp, sequential=seq):.3g} %"
                     for w in which]
            lines.append(f"| {kp:g} N/m | {'sequential' if seq else 'Jacobi'} | "
                         + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    cells = [f"{100 * case_rest_runup(STEPPERS[w]):.3g} %" for w in which]
    lines.append("| none (fixed bases) | - | " + " | ".join(cells) + " |")
    print(lines[-1], flush=True)
    return "\n".join(lines)


if __name__ == "__main__":
    args = tuple(sys.argv[1:])
    if args[:1] == ("coupling",):
        coupling_table(args[1:] or ("check", "after"))
    elif args[:1] == ("pedestals",):
        pedestal_runup_table(args[1:] or ("check", "after"))
    else:
        table(args or ("before", "after"))
