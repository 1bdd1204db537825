"""The C time step (fmu_src/step) through its ctypes binding: model file, steady state against
the harmonic solution, transients against the independent full-model references of
tests/reference_integrator.py, input reconstruction, forces, base motion, detach, state, errors.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from rotorfe import (Excitation, PointUnbalance, RotorSystem, forcing_vectors,
                     harmonic_response, harmonic_response_block, load_model)
from rotorfe.export import ExportError, decode, encode, export_model, model_arrays
from step import Step, StepError, build_library

import reference_integrator as ri

TWO_PI = 2 * math.pi
EXC = Excitation(ecc_x=(20e-6, 0.0, 0.0), ecc_y=(0.0, 10e-6), bow_y=(0.0, 0.0, 2e-5),
                 points=(PointUnbalance(7, 2e-5, 0.3), PointUnbalance(4, 1e-5, 2.0)))
N_PROBE_CH = 10


@pytest.fixture(scope="module")
def system():
    return RotorSystem(load_model("deepthikumar2013"))


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    return build_library(tmp_path_factory.mktemp("lib"))


@pytest.fixture(scope="module")
def model_file(system, tmp_path_factory):
    return export_model(system, tmp_path_factory.mktemp("model") / "rotor.rsm")


def make_step(model_file, library, exc=EXC, **params) -> Step:
    s = Step(model_file, library=library)
    for i, v in enumerate(exc.ecc_x):
        s.set_param(s.par_ecc(0, i), v)
    for i, v in enumerate(exc.ecc_y):
        s.set_param(s.par_ecc(1, i), v)
    for i, v in enumerate(exc.bow_x):
        s.set_param(s.par_bow(0, i), v)
    for i, v in enumerate(exc.bow_y):
        s.set_param(s.par_bow(1, i), v)
    for j, p in enumerate(exc.points):
        s.set_param(s.par_unbalance(j, 0), p.node)
        s.set_param(s.par_unbalance(j, 1), p.mass_radius)
        s.set_param(s.par_unbalance(j, 2), p.angle)
    for k, v in params.items():
        s.set_param(getattr(s, k) if isinstance(k, str) and k.isupper() else int(k), v)
    return s


def run(s: Step, t, speed, dspeed=None, inputs=None, dinputs=None) -> np.ndarray:
    """Outputs at every time of t; inputs (nt, n_in - 1) beside the speed (optional)."""
    n_in = s.layout.n_in

    def vec(k, w, rest):
        u = [0.0] * n_in
        u[0] = float(w[k])
        if rest is not None:
            u[1:] = [float(x) for x in rest[k]]
        return u

    s.init(t[0], vec(0, speed, inputs),
           None if dspeed is None else vec(0, dspeed, dinputs))
    out = [s.outputs]
    for k in range(len(t) - 1):
        s.step(t[k], t[k + 1] - t[k], vec(k, speed, inputs),
               None if dspeed is None else vec(k, dspeed, dinputs))
        out.append(s.outputs)
    return np.array(out)


def probe_dofs(system):
    return [system.dof(p.node, a) for p in system.rotor.probes for a in "uv"]


# ------------------------------------------------------------------ model file
def test_model_file_round_trip_and_bad_options(system):
    arrays = model_arrays(system)
    back = decode(encode(arrays))
    assert list(back) == list(arrays)
    for k in arrays:
        assert np.array_equal(back[k], arrays[k]), k
    with pytest.raises(ExportError) as e:
        model_arrays(system, cutoff_hz=-1.0, max_speed=float("nan"), n_unbalance=100)
    msg = str(e.value)
    assert "cutoff_hz" in msg and "max_speed" in msg and "n_unbalance" in msg


def test_library_rejects_a_file_that_is_not_a_model(tmp_path, library):
    bad = tmp_path / "bad.rsm"
    bad.write_bytes(b"not a model file at all")
    with pytest.raises(StepError, match="RSMODEL1"):
        Step(bad, library=library)
    trunc = tmp_path / "trunc.rsm"
    trunc.write_bytes(encode({"counts": np.arange(6)})[:-8])
    with pytest.raises(StepError, match="truncated"):
        Step(trunc, library=library)


# ------------------------------------------------------------------ steady state
def test_steady_state_anywhere_between_table_points_is_the_harmonic_solution(system, model_file,
                                                                           library):
    """The speed tables are adaptive (coarse far from resonances, fine near them): 60 speeds
    drawn at random over 5..200 Hz land anywhere within the table intervals."""
    speeds = np.sort(np.random.default_rng(20261218).uniform(5.0, 200.0, 60)) * TWO_PI
    fv = forcing_vectors(system, EXC)
    qs = harmonic_response(system, speeds, fv)
    dofs = probe_dofs(system)
    h = 1e-3
    t = np.arange(0.0, 0.005 + 1e-12, h)
    worst = 0.0
    for w, q in zip(speeds, qs):
        out = run(make_step(model_file, library), t, np.full(t.size, w))
        expected = np.real(q[dofs][None, :] * np.exp(1j * w * t)[:, None])
        for p in range(0, len(dofs), 2):   # each probe relative to its own amplitude
            amp = np.max(np.abs(q[dofs[p:p + 2]]))
            err = np.max(np.abs(out[:, p:p + 2] - expected[:, p:p + 2])) / amp
            worst = max(worst, err)
    assert worst < 1e-5, worst


@pytest.mark.parametrize("speed_hz", [20.0, 100.3, 161.4, 167.3, 199.9, -100.7])
def test_steady_state_is_the_harmonic_solution(system, model_file, library, speed_hz):
    w = TWO_PI * speed_hz
    s = make_step(model_file, library)
    h = 1e-3
    t = np.arange(0.0, 0.03 + 1e-12, h)
    out = run(s, t, np.full(t.size, w))
    fv = forcing_vectors(system, EXC)
    q = harmonic_response_block(system, [w], fv)[0] if w < 0 else \
        harmonic_response(system, [w], fv)[0]
    dofs = probe_dofs(system)
    expected = np.real(q[dofs][None, :] * np.exp(1j * w * t)[:, None])
    err = np.max(np.abs(out[:, :N_PROBE_CH] - expected)) / np.max(np.abs(q[dofs]))
    assert err < 1e-5, err
    # journal displacement and bearing force outputs of the same solution
    for k, b in enumerate(system.rotor.bearings):
        qj = q[[system.dof(b.node, "u"), system.dof(b.node, "v")]]
        j = np.real(qj[None, :] * np.exp(1j * w * t)[:, None])
        f = np.real(((b.stiffness + 1j * w * b.damping) @ qj)[None, :]
                    * np.exp(1j * w * t)[:, None])
        got_j = out[:, [s.out_journal(k, 0), s.out_journal(k, 1)]]
        got_f = out[:, [s.out_bearing_force(k, 0), s.out_bearing_force(k, 1)]]
        assert np.max(np.abs(got_j - j)) < 1e-5 * np.max(np.abs(qj))
        assert np.max(np.abs(got_f - f)) < 1e-5 * np.max(np.abs(f))


def test_keyphasor_and_revolutions_at_constant_speed(model_file, library):
    w = TWO_PI * 37.3
    s = make_step(model_file, library)
    t = np.arange(0.0, 0.2 + 1e-12, 1e-3)
    out = run(s, t, np.full(t.size, w))
    rev = out[:, s.out_revolutions()]
    kp = out[:, s.out_keyphasor_time()]
    ang = out[:, s.out_angle()]
    assert np.array_equal(rev, np.floor(w * t / TWO_PI))
    marks = TWO_PI * rev / w          # exact time of the latest mark
    sel = rev > 0
    assert np.allclose(kp[sel], marks[sel], atol=1e-12)
    assert np.allclose(ang, np.mod(w * t, TWO_PI), atol=1e-9)
    s.init(0.0, [-w] + [0.0] * (s.layout.n_in - 1))     # reverse rotation
    s.step(0.0, 0.1, [-w] + [0.0] * (s.layout.n_in - 1))
    assert s.outputs[s.out_revolutions()] == math.floor(-w * 0.1 / TWO_PI)


def test_keyphasor_time_changes_only_at_a_new_mark_through_dwells_and_ramps(model_file, library):
    """Sampled speed (no derivatives): the step corrects the previous step when the next
    sample arrives; a mark once published must not be re-published (a host reads every change
    of keyphasor_time as a new mark).  Dwell at 150 Hz, then a ramp at 10 Hz/s from 4.4 s,
    0.25 ms steps (at 150 Hz marks fall on step ends; the ramp's first sample corrects a step
    that ends on a mark)."""
    h = 2.5e-4
    t = np.arange(int(round(4.6 / h)) + 1) * h
    w = TWO_PI * np.where(t <= 4.4, 150.0, 150.0 + 10.0 * (t - 4.4))
    s = make_step(model_file, library)
    out = run(s, t, w)
    rev = out[:, s.out_revolutions()]
    kp = out[:, s.out_keyphasor_time()]
    changed = np.flatnonzero(kp[1:] != kp[:-1]) + 1
    assert np.all(np.diff(kp[changed]) > 0)
    assert np.array_equal(changed, np.flatnonzero(rev[1:] != rev[:-1]) + 1)
    # the mark times are those of the trapezoidal angle of the samples
    th = np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * h)))
    for i in changed[1:]:
        j = i - 1
        s_cross = (TWO_PI * rev[i] - th[j]) / (0.5 * (w[j] + w[i]))
        assert abs(kp[i] - (t[j] + s_cross)) < 1e-6


# ------------------------------------------------------------------ transients
@pytest.fixture(scope="module")
def sweep_reference(system):
    """200 Hz/s through the first bending critical (158 -> 178 Hz), from the steady state."""
    w0, acc, dur = TWO_PI * 158.0, TWO_PI * 200.0, 0.1
    prof = ri.SpeedProfile.ramp(w0, acc, dur)
    ref = ri.simulate_newmark(ri.ReferenceModel(system, EXC), profile=prof, t_end=dur,
                              h=2e-5, output_step=5e-4)
    return prof, dur, ref


def test_sweep_with_derivatives_matches_full_newmark_at_any_step(model_file, library,
                                                                 sweep_reference):
    prof, dur, ref = sweep_reference
    s = make_step(model_file, library)
    outs = {}
    for h in (5e-4, 1e-3, 2e-3, 5e-3):
        t = np.arange(0.0, dur + 1e-12, h)
        out = run(s, t, prof.speed(t), prof.accel(t))
        r = ref.channels[np.round(t / 5e-4).astype(int), :N_PROBE_CH]
        err = ri.relative_error(out[:, :N_PROBE_CH], r).max()
        assert err < 2e-3, (h, err)
        outs[h] = (t, out)
    # the outputs at 0.5, 1, 2 and 5 ms agree (common times: every 10 ms)
    peak = np.max(np.abs(ref.channels[:, :N_PROBE_CH]))
    _, o_fine = outs[5e-4]
    for h, (t, out) in outs.items():
        k, kf = int(round(1e-2 / h)), int(round(1e-2 / 5e-4))
        d = out[::k, :N_PROBE_CH] - o_fine[::kf, :N_PROBE_CH][:out[::k].shape[0]]
        assert np.max(np.abs(d)) < 5e-4 * peak, h


def test_sampled_ramp_angle_is_the_trapezoid_of_the_samples(model_file, library):
    """No derivatives: the angle on a sampled linear ramp is the trapezoidal integral of the
    samples (after the first step, which has no slope yet), at 0.1 to 5 ms."""
    w0, acc = TWO_PI * 50.0, TWO_PI * 300.0
    s = make_step(model_file, library)
    for h in (1e-4, 1e-3, 5e-3):
        t = np.arange(0.0, 0.05 + 1e-12, h)
        w = w0 + acc * t
        out = run(s, t, w)
        trap = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * h)])
        got = out[:, s.out_angle()] + TWO_PI * out[:, s.out_revolutions()]
        assert np.allclose(got[2:], trap[2:], atol=1e-9 * trap[-1]), h
        # the first step held the speed: lag acc h^2 / 2 there only
        assert abs(got[1] - (trap[1] - 0.5 * acc * h * h)) < 1e-9 * trap[-1]


def test_sampled_sweep_matches_the_reference(model_file, library, sweep_reference):
    prof, dur, ref = sweep_reference
    s = make_step(model_file, library)
    t = np.arange(0.0, dur + 1e-12, 1e-3)
    out = run(s, t, prof.speed(t))
    r = ref.channels[np.round(t / 5e-4).astype(int), :N_PROBE_CH]
    assert ri.relative_error(out[:, :N_PROBE_CH], r).max() < 2e-3


def test_fast_speed_change_carries_the_tangential_forcing(system, model_file, library):
    """100 -> 120 Hz within 1 ms (the dW/dt forcing of the change), with derivatives at 1 ms
    steps and as samples at 0.1 ms: within 1 % of the peak of full Newmark."""
    tk = [0.0, 0.01, 0.011, 1.0]
    prof = ri.SpeedProfile.piecewise_linear(tk, [TWO_PI * 100, TWO_PI * 100,
                                                 TWO_PI * 120, TWO_PI * 120])
    dur = 0.05
    ref = ri.simulate_newmark(ri.ReferenceModel(system, EXC), profile=prof, t_end=dur,
                              h=1e-5, output_step=1e-4)
    s = make_step(model_file, library)
    for h, deriv in ((1e-3, True), (1e-4, False)):
        t = np.arange(0.0, dur + 1e-12, h)
        out = run(s, t, prof.speed(t), prof.accel(t + 1e-9) if deriv else None)
        r = ref.channels[::int(round(h / 1e-4)), :N_PROBE_CH]
        err = ri.relative_error(out[:, :N_PROBE_CH], r).max()
        assert err < 1e-2, (h, deriv, err)


# ------------------------------------------------------------------ forces and supports
def input_index(s, what, k, axis):
    return {"f": s.in_force, "x": s.in_base_disp, "v": s.in_base_vel}[what](k, axis) - 1


def test_constant_force_gives_the_exact_static_deflection(system, model_file, library):
    s = make_step(model_file, library, exc=Excitation())
    n_rest = s.layout.n_in - 1
    u = np.zeros(n_rest)
    u[input_index(s, "f", 0, 0)] = 100.0
    u[input_index(s, "f", 1, 1)] = -40.0
    t = np.arange(0.0, 0.01 + 1e-12, 1e-3)
    s.set_param(s.PAR_START_STEADY, 0)
    out = run(s, t, np.zeros(t.size), inputs=np.tile(u, (t.size, 1)))
    f = np.zeros(system.ndof)
    f[system.dof(1, "u")] = 100.0
    f[system.dof(12, "v")] = -40.0
    q = np.linalg.solve(system.K(0.0), f)
    # two LU solves of K (condition number ~1e11: soft bearings, stiff shaft) agree to ~1e-8
    assert np.allclose(out[:, :N_PROBE_CH], q[probe_dofs(system)][None, :], rtol=1e-6,
                       atol=1e-6 * np.max(np.abs(q)))


def test_force_ramp_with_derivatives_matches_the_exact_reference(system, model_file, library):
    """A piecewise-linear force (given with derivatives) at constant speed."""
    w = TWO_PI * 60.0
    s = make_step(model_file, library)
    n_rest = s.layout.n_in - 1
    model = ri.ReferenceModel(system, EXC)
    h = 1e-3
    t = np.arange(0.0, 0.06 + 1e-12, h)
    slope = np.zeros(n_rest)
    slope[input_index(s, "f", 0, 1)] = 5000.0      # N/s for 20 ms, then held
    slope[input_index(s, "f", 1, 0)] = -2000.0

    def u_of(tt):
        tt = np.atleast_1d(tt)
        return np.minimum(tt, 0.02)[:, None] * slope[None, :]

    du = np.where((t < 0.02 - 1e-12)[:, None], slope[None, :], 0.0)
    out = run(s, t, np.full(t.size, w), np.zeros(t.size), inputs=u_of(t), dinputs=du)
    ref = ri.simulate_exact(model, times=t, speeds=np.full(t.size - 1, w), inputs=u_of)
    r = ref.channels[:, :N_PROBE_CH]
    assert np.max(np.abs(out[:, :N_PROBE_CH] - r)) < 5e-3 * np.max(np.abs(r))


def test_base_motion_acts_through_the_bearing(system, model_file, library):
    """A constant base displacement and a force: statics K q = f + k x_b; the bearing forces
    k (q_j - x_b) balance the applied force."""
    s = make_step(model_file, library, exc=Excitation())
    s.set_param(s.PAR_START_STEADY, 0)
    n_rest = s.layout.n_in - 1
    u = np.zeros(n_rest)
    u[input_index(s, "x", 1, 0)] = 1e-4
    u[input_index(s, "f", 0, 0)] = 10.0
    t = np.arange(0.0, 0.005 + 1e-12, 1e-3)
    out = run(s, t, np.zeros(t.size), inputs=np.tile(u, (t.size, 1)))
    b = system.rotor.bearings[1]
    f = np.zeros(system.ndof)
    dj = [system.dof(b.node, "u"), system.dof(b.node, "v")]
    f[dj] = b.stiffness @ np.array([1e-4, 0.0])
    f[system.dof(1, "u")] += 10.0
    q = np.linalg.solve(system.K(0.0), f)
    assert np.allclose(out[-1, [s.out_journal(1, 0), s.out_journal(1, 1)]], q[dj], rtol=1e-6)
    fx = out[-1, s.out_bearing_force(0, 0)] + out[-1, s.out_bearing_force(1, 0)]
    assert abs(fx - 10.0) < 1e-6 * 10.0


def test_detached_bearing_exerts_no_force(tmp_path, library):
    """Three bearings, the middle one detached: it exerts no force and the statics are those of
    the rotor on the other two; detaching a bearing the rotor needs is refused."""
    from conftest import shaft_dict
    from rotorfe import rotor_from_dict
    d = shaft_dict(n_el=8, bearings=[{"node": n, "kxx_n_m": 1e6, "kyy_n_m": 1e6,
                                      "cxx_n_s_m": 100.0, "cyy_n_s_m": 100.0}
                                     for n in (1, 5, 9)])
    d["probes"] = [{"node": 3, "name": "a"}, {"node": 7, "name": "b"}]
    system = RotorSystem(rotor_from_dict(d))
    path = export_model(system, tmp_path / "three.rsm")
    s = Step(path, library=library)
    s.set_param(s.par_detach(1), 1)
    s.set_param(s.PAR_START_STEADY, 0)
    u = [0.0] * s.layout.n_in
    u[s.in_force(1, 0)] = 10.0            # external force where the detached bearing was
    s.init(0.0, u)
    for k in range(3):
        s.step(k * 1e-3, 1e-3, u)
    k_mat = system.K(0.0).copy()
    b = system.rotor.bearings[1]
    dj = [system.dof(b.node, "u"), system.dof(b.node, "v")]
    k_mat[np.ix_(dj, dj)] -= b.stiffness
    f = np.zeros(system.ndof)
    f[dj[0]] = 10.0
    q = np.linalg.solve(k_mat, f)
    out = np.array(s.outputs)
    assert np.allclose(out[:4], q[probe_dofs(system)], rtol=1e-7, atol=1e-7 * np.abs(q).max())
    assert out[s.out_bearing_force(1, 0)] == 0.0 and out[s.out_bearing_force(1, 1)] == 0.0
    assert np.allclose(out[[s.out_journal(1, 0), s.out_journal(1, 1)]], q[dj], rtol=1e-7)
    fx = out[s.out_bearing_force(0, 0)] + out[s.out_bearing_force(2, 0)]
    assert abs(fx - 10.0) < 1e-6
    s.set_param(s.par_detach(0), 1)
    s.set_param(s.par_detach(2), 1)
    with pytest.raises(StepError, match="not supported"):
        s.init(0.0, u)


# ------------------------------------------------------------------ state and errors
def test_state_round_trip_continues_identically(model_file, library):
    s = make_step(model_file, library, PAR_PROBE_NOISE=1e-6, PAR_NOISE_SEED=3)
    n_in = s.layout.n_in
    s.init(0.0, [TWO_PI * 100] + [0.0] * (n_in - 1))
    for k in range(5):
        s.step(k * 1e-3, 1e-3, [TWO_PI * (100 + k)] + [0.0] * (n_in - 1))
    blob = s.get_state()
    first = []
    for k in range(5, 10):
        s.step(k * 1e-3, 1e-3, [TWO_PI * (100 + k)] + [0.0] * (n_in - 1))
        first.append(s.outputs)
    s.set_state(blob)
    again = []
    for k in range(5, 10):
        s.step(k * 1e-3, 1e-3, [TWO_PI * (100 + k)] + [0.0] * (n_in - 1))
        again.append(s.outputs)
    assert first == again
    with pytest.raises(StepError, match="bytes"):
        s.set_state(blob[:-8])


def test_bad_calls_give_errors_naming_the_value(model_file, library):
    s = make_step(model_file, library)
    n_in = s.layout.n_in
    s.set_param(s.par_unbalance(0, 0), 13)
    with pytest.raises(StepError, match="unbalance1_node.*13"):
        s.init(0.0, [0.0] * n_in)
    s.set_param(s.par_unbalance(0, 0), 7)
    s.init(0.0, [10.0] + [0.0] * (n_in - 1))
    before = s.get_state()
    with pytest.raises(StepError, match="input 3.*nan"):
        s.step(0.0, 1e-3, [10.0, 0.0, 0.0, float("nan")] + [0.0] * (n_in - 4))
    with pytest.raises(StepError, match="step.*-0.001"):
        s.step(0.0, -1e-3, [10.0] + [0.0] * (n_in - 1))
    with pytest.raises(StepError, match="max_speed"):
        s.step(0.0, 1e-3, [1e5] + [0.0] * (n_in - 1))
    assert s.get_state() == before          # a refused step changes nothing
    s.step(0.0, 1e-3, [10.0] + [0.0] * (n_in - 1))
    with pytest.raises(StepError, match="parameter index"):
        s.set_param(999, 1.0)


def test_export_warns_about_a_resonance_the_tables_cannot_resolve(tmp_path):
    stiff = ri.deepthikumar_with_bearings(5e7)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        export_model(stiff, tmp_path / "stiff.rsm")
    assert any("half-width" in str(w.message) for w in rec)


@pytest.mark.parametrize("stiffness, cutoff_hz, channels, tol", [
    (5e6, "auto", "all", 2e-3), (5e8, 3000.0, "midshaft", 2e-3), (5e8, "auto", "all", 5e-3)])
def test_stiff_bearings_through_a_nearly_undamped_critical(tmp_path, library, stiffness,
                                                            cutoff_hz, channels, tol):
    """5e6 / 5e8 N/m bearings: the first bending mode has a half-power half-width of 0.14 /
    1.5e-5 rad/s; a 100 Hz/s run-up through its critical speeds within 0.2 % of the peak of
    each channel (probes, journals, bearing forces) at the export's default cutoff ("auto":
    on 5e8 N/m bearings it keeps the bearing modes that the journal channels - probes 1 and
    5 sit at the bearings - need); with an explicit 3 kHz the mid-shaft probes 2-4 still
    are.  On 5e8 N/m bearings the bound is 0.5 %: this test's 20 us Newmark reference is
    itself 0.33 % off its Richardson-extrapolated value (10 / 5 us) on the journal
    velocities, and the step 0.34 % off it at any cutoff from 10 to 30 kHz (tests/
    test_step_accuracy.py checks the 5e8 N/m run-up at 0.2 % on every channel against the
    Richardson reference)."""
    system = ri.deepthikumar_with_bearings(stiffness)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        path = export_model(system, tmp_path / "stiff.rsm", cutoff_hz=cutoff_hz)
    w0, acc, dur = TWO_PI * 104.5, TWO_PI * 100.0, 0.085
    prof = ri.SpeedProfile.ramp(w0, acc, dur)
    ref = ri.simulate_newmark(ri.ReferenceModel(system, EXC), profile=prof, t_end=dur,
                              h=2e-5, output_step=1e-3)
    s = make_step(path, library)
    t = np.arange(0.0, dur + 1e-12, 1e-3)
    cols = slice(2, 8) if channels == "midshaft" else slice(0, ref.channels.shape[1])
    for deriv in (True, False):
        out = run(s, t, prof.speed(t), prof.accel(t) if deriv else None)
        err = ri.relative_error(out[:, cols], ref.channels[:, cols]).max()
        assert err < tol, (deriv, err)


def _stiff_step(tmp_path, library):
    """The rotor on 5e6 N/m bearings and its step, started from rest."""
    system = ri.deepthikumar_with_bearings(5e6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        path = export_model(system, tmp_path / "k5e6.rsm")
    s = Step(path, library=library)
    s.set_param(s.PAR_START_STEADY, 0)
    return system, s


def test_moving_base_matches_the_exact_reference(tmp_path, library):
    """An 80 Hz base motion of bearing 2 under 5e6 N/m bearings (displacement and velocity
    inputs, piecewise linear at 0.1 ms with derivatives): the rotor's response and the
    bearing channels follow the exact reference fed the same inputs."""
    system, s = _stiff_step(tmp_path, library)
    h, dur, om, amp = 1e-4, 0.03, TWO_PI * 80.0, 1e-5
    t = np.arange(0.0, dur + 1e-12, h)
    n_rest = s.layout.n_in - 1
    ix, iv = input_index(s, "x", 1, 0), input_index(s, "v", 1, 0)

    def u_pl(tt):
        tt = np.atleast_1d(tt)
        u = np.zeros((tt.size, n_rest))
        u[:, ix] = np.interp(tt, t, amp * np.sin(om * t))
        u[:, iv] = np.interp(tt, t, amp * om * np.cos(om * t))
        return u

    u = u_pl(t)
    du = np.zeros_like(u)
    du[:-1] = np.diff(u, axis=0) / h
    w = np.full(t.size, TWO_PI * 50.0)
    out = run(s, t, w, np.zeros(t.size), inputs=u, dinputs=du)
    ref = ri.simulate_exact(ri.ReferenceModel(system, Excitation()), times=t, speeds=w[:-1],
                            inputs=u_pl, start="rest")
    r = ref.channels
    assert np.max(np.abs(out[:, :N_PROBE_CH] - r[:, :N_PROBE_CH])) < 1e-4 * np.max(
        np.abs(r[:, :N_PROBE_CH]))
    for k in range(2):   # bearing force and journal x channels of both bearings
        for col in (s.out_bearing_force(k, 0), s.out_journal(k, 0), s.out_journal_vel(k, 0)):
            assert np.max(np.abs(out[:, col] - r[:, col])) < 5e-3 * np.max(np.abs(r[:, col]))


@pytest.mark.parametrize("freq_hz, bound", [(20.0, 0.01), (40.0, 0.03)])
def test_sampled_base_motion_follows_the_hermite_of_the_samples(freq_hz, bound, tmp_path,
                                                                library):
    """Base motion given as 1 ms samples of x and v without derivatives (what libcosim gives
    a rotor on pedestal FMUs): the step follows the cubic Hermite of the samples.  Against
    the exact reference fed the true sinusoid (5e6 N/m bearings, probes and bearing forces,
    each relative to its peak): measured 0.60 % at 20 Hz and 2.1 % at 40 Hz, where the
    exact response to the samples linear in between (the former reconstruction) is 3.5 %
    and 20 % off; the outputs are the one-step predictions a master reads."""
    system, s = _stiff_step(tmp_path, library)
    h, dur, om, amp, w = 1e-3, 0.05, TWO_PI * freq_hz, 1e-5, TWO_PI * 50.0
    n_rest = s.layout.n_in - 1
    ix, iv = input_index(s, "x", 1, 0), input_index(s, "v", 1, 0)

    def true_u(tt):
        tt = np.atleast_1d(tt)
        u = np.zeros((tt.size, n_rest))
        u[:, ix] = amp * np.sin(om * tt)
        u[:, iv] = amp * om * np.cos(om * tt)
        return u

    def linear_between(times):
        samples = true_u(times)
        return lambda tt: np.column_stack([np.interp(np.atleast_1d(tt), times, samples[:, j])
                                           for j in range(n_rest)])

    t = np.arange(0.0, dur + 1e-12, h)
    out = run(s, t, np.full(t.size, w), inputs=true_u(t))
    fine = np.arange(0.0, dur + 1e-12, h / 50)       # the true motion, to 3e-6 of it
    model = ri.ReferenceModel(system, Excitation())
    ref = ri.simulate_exact(model, times=fine, speeds=np.full(fine.size - 1, w),
                            inputs=linear_between(fine), start="rest").channels[::50]
    lin = ri.simulate_exact(model, times=t, speeds=np.full(t.size - 1, w),
                            inputs=linear_between(t), start="rest").channels
    cols = list(range(N_PROBE_CH)) + [s.out_bearing_force(k, a) for k in range(2)
                                      for a in range(2)]
    peak = np.max(np.abs(ref[:, cols]), axis=0)
    err = np.max(np.max(np.abs(out[:, cols] - ref[:, cols]), axis=0) / peak)
    err_linear = np.max(np.max(np.abs(lin[:, cols] - ref[:, cols]), axis=0) / peak)
    assert err < bound
    assert err < err_linear / 4


def test_sources_are_strict_c99(tmp_path):
    """The library compiles as strict C99 without warnings (no POSIX extensions; gcc's
    builtins and pragmas only where the AVX2 copy is built: the same sources build for win64
    with mingw)."""
    import subprocess
    from step.rotorstep import HERE, SOURCES
    for src in SOURCES:
        res = subprocess.run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
                              "-O2", "-c", str(HERE / src), "-o", str(tmp_path / "rs.o")],
                             capture_output=True, text=True)
        assert res.returncode == 0, (src, res.stderr)


def test_linear_propagator_interpolation_errs_alike_at_every_speed(system):
    """README ("Tried and not kept", third session of 2026-12-22): the step interpolates the
    propagator e^{A(W) h} linearly between grid speeds ``propagator_speed_step`` apart, and
    an adaptive grid would gain nothing, because W enters the reduced first-order system
    only linearly (through W Gr), so the interpolation error at a grid interval's midpoint,
    against the exponential taken there (scipy's expm: a second method), is nearly the same
    at every speed, 8.6e-8 to 8.7e-8 of the largest entry for the default rotor at 1 ms."""
    from scipy.linalg import expm

    from rotorfe import export as ex

    arrays = model_arrays(system)
    d_w = float(arrays["options"][2])          # propagator_speed_step (rad/s)
    kr, cr, gr = ex._reduced_matrices(system, arrays["phi"])
    r, h = kr.shape[0], 1e-3

    def prop(w):
        a = np.zeros((2 * r, 2 * r))
        a[:r, r:] = np.eye(r)
        a[r:, :r] = -kr
        a[r:, r:] = -(cr + w * gr)
        return expm(a * h)

    errs = []
    for w0 in (0.0, 100.0, 300.0, 600.0, 900.0, 1100.0):
        mid = prop(w0 + d_w / 2)
        lin = 0.5 * (prop(w0) + prop(w0 + d_w))
        errs.append(np.abs(lin - mid).max() / np.abs(mid).max())
    assert max(errs) < 1e-7, errs   # measured 8.6e-8 .. 8.7e-8
    assert max(errs) < 1.03 * min(errs), errs


def _reduced_propagator(system, arrays):
    from scipy.linalg import expm

    from rotorfe import export as ex

    kr, cr, gr = ex._reduced_matrices(system, arrays["phi"])
    r = kr.shape[0]

    def prop(w, h):
        a = np.zeros((2 * r, 2 * r))
        a[:r, r:] = np.eye(r)
        a[r:, :r] = -kr
        a[r:, r:] = -(cr + w * gr)
        return expm(a * h)

    return prop


@pytest.mark.parametrize("h", [1e-4, 1e-3, 2e-3, 5e-3, 1e-2])
def test_propagator_fill_errs_far_below_the_linear_interpolation(system, model_file, library, h):
    """README ("Fewer exponentials"): the C step takes the propagator's exponential at every
    F-th grid speed and fills the grid points between with the cubic through the four nearest
    (fill_factor).  Against scipy's expm at every fill point of a coarse interval (a second
    method), the fill's error is at most 1 % of the error the step already makes by
    interpolating linearly between grid points, at every step size, for the F the C step
    picks; the default rotor at 1 ms takes F = 8 (measured: 3.5e-11 against 8.6e-8)."""
    arrays = model_arrays(system)
    d_w = float(arrays["options"][2])
    prop = _reduced_propagator(system, arrays)
    s = make_step(model_file, library)
    run(s, np.array([0.0, h]), np.full(2, TWO_PI * 50.0))
    f = s.propagator_fill(h)
    assert f in (1, 2, 4, 8)
    if h == 1e-3:
        assert f == 8
    if f == 1:
        return
    worst_fill = worst_lin = 0.0
    for w0 in (0.0, 640.0):   # grid speeds on the coarse lattice (multiples of 8 d_w)
        p = [prop(w0 + k * f * d_w, h) for k in (-1, 0, 1, 2)]
        for i in range(1, f):
            x = i / f
            lag = [-x * (x - 1) * (x - 2) / 6, (x + 1) * (x - 1) * (x - 2) / 2,
                   -(x + 1) * x * (x - 2) / 2, (x + 1) * x * (x - 1) / 6]
            exact = prop(w0 + x * f * d_w, h)
            fill = sum(c * q for c, q in zip(lag, p))
            worst_fill = max(worst_fill, np.abs(fill - exact).max() / np.abs(exact).max())
        mid = prop(w0 + d_w / 2, h)
        lin = 0.5 * (prop(w0, h) + prop(w0 + d_w, h))
        worst_lin = max(worst_lin, np.abs(lin - mid).max() / np.abs(mid).max())
    assert worst_fill <= 0.01 * worst_lin, (f, worst_fill, worst_lin)


def test_propagator_fill_leaves_the_run_up_unchanged_with_a_sixth_of_the_exponentials(
        model_file, library):
    """The same run-up (5 -> 180 Hz in 3.5 s, 1 ms, from fresh instances) with the
    propagator grid filled between exponentials and with an exponential at every grid point
    (rs_set_propagator_fill(0)): outputs within 1e-9 of each channel's peak, and the fill
    takes at most a sixth of the exponentials (each grid point's own, without it)."""
    h, n, acc = 1e-3, 3500, TWO_PI * 50.0
    on, off = make_step(model_file, library), make_step(model_file, library)
    off.set_propagator_fill(False)

    def ramp(s):   # one step size exactly (run() takes differences of the time grid)
        u = [0.0] * s.layout.n_in
        du = [0.0] * s.layout.n_in
        du[0] = acc
        u[0] = TWO_PI * 5.0
        s.init(0.0, u, du)
        out = [s.outputs]
        for k in range(n):
            u[0] = TWO_PI * 5.0 + acc * k * h
            s.step(k * h, h, u, du)
            out.append(s.outputs)
        return np.array(out)

    o_on, o_off = ramp(on), ramp(off)
    peak = np.abs(o_off[:, :N_PROBE_CH]).max(axis=0)
    dev = (np.abs(o_on[:, :N_PROBE_CH] - o_off[:, :N_PROBE_CH]).max(axis=0) / peak).max()
    assert dev < 1e-9, dev
    assert off.propagator_exps > 200   # every grid point visited: (180 - 5) 2 pi / 5 + 1
    assert on.propagator_exps * 6 <= off.propagator_exps, (on.propagator_exps, off.propagator_exps)
