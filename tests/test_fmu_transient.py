"""The FMU's time integrator (rotorfe.transient) without FMI: steady state, transients
against an independent full-model Newmark integration, keyphasor, forces, state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorfe import (Excitation, PointUnbalance, RotorSystem, forcing_vectors,
                     harmonic_response, load_model)
from rotorfe.transient import RotorIntegrator, TransientError, simulate

TWO_PI = 2 * math.pi
EXC = Excitation(ecc_x=(20e-6, 0.0, 0.0), ecc_y=(0.0, 10e-6), bow_x=(0.0, 1e-5),
                 points=(PointUnbalance(7, 2e-5, 0.3),))


@pytest.fixture(scope="module")
def system():
    return RotorSystem(load_model("deepthikumar2013"))


@pytest.fixture(scope="module")
def forcing(system):
    return forcing_vectors(system, EXC)


def probe_dofs(system):
    return [system.dof(p.node, a) for p in system.rotor.probes for a in "uv"]


def fit_1x(t, theta, y):
    """Least-squares 1X phasor S (s = Re(S e^{i theta})) with an offset."""
    a = np.column_stack([np.cos(theta), np.sin(theta), np.ones_like(t)])
    c = np.linalg.lstsq(a, y, rcond=None)[0]
    return c[0] - 1j * c[1]


@pytest.mark.parametrize("speed_hz", [0.0, 20.0, 161.4, -100.0])
def test_steady_start_is_the_harmonic_solution(system, forcing, speed_hz):
    w = TWO_PI * speed_hz
    integ = RotorIntegrator(system, forcing)
    t = np.arange(0.0, 0.05 + 1e-12, 1e-3)
    res = simulate(integ, time=t, speed=np.full(t.size, w))
    if w < 0:   # the core's harmonic solver takes increasing speeds; solve at -|w|
        q = np.linalg.solve(system.K() - w * w * system.M + 1j * w * (system.C() + w * system.G),
                            forcing.phasor([w])[0])
    else:
        q = harmonic_response(system, [w], forcing.phasor([w]))[0]
    expected = np.real(q[probe_dofs(system)][None, :] * np.exp(1j * w * t)[:, None])
    got = res.outputs[:, :len(probe_dofs(system))]
    # interpolation of the steady-state table in speed: ~1e-5 near the critical
    assert np.max(np.abs(got - expected)) < 5e-5 * np.max(np.abs(expected))


def test_start_from_rest_settles_to_the_harmonic_solution(system, forcing):
    w = TWO_PI * 100.0
    integ = RotorIntegrator(system, forcing)
    t = np.arange(0.0, 3.0 + 1e-12, 1e-3)
    res = simulate(integ, time=t, speed=np.full(t.size, w), steady_start=False)
    # At rest the probes read the static bow deflection, not the steady orbit.
    q0 = harmonic_response(system, [0.0], forcing.phasor([0.0]))[0].real
    assert np.allclose(res.outputs[0, :10], q0[probe_dofs(system)], rtol=1e-6, atol=1e-12)
    q = harmonic_response(system, [w], forcing.phasor([w]))[0][probe_dofs(system)]
    sel = t > 2.9
    theta = w * t[sel]
    for i, ref in enumerate(q):
        s = fit_1x(t[sel], theta, res.outputs[sel, i])
        assert abs(abs(s) / abs(ref) - 1) < 1e-4
        assert abs(np.angle(s / ref, deg=True)) < 0.01


def newmark_reference(system, forcing, w0, acc, duration, h):
    """Full-model average-acceleration Newmark, exact W(t), W'(t) and forcing at each step."""
    m, k, c, g, ka = system.M, system.K(0.0), system.C(0.0), system.G, system.Ka
    q_h = harmonic_response(system, [w0], forcing.phasor([w0]))[0]
    q, v = q_h.real.copy(), (1j * w0 * q_h).real.copy()
    a = np.linalg.solve(m, forcing.at(0.0, w0, acc) - (c + w0 * g) @ v - (k + acc * ka) @ q)
    n = int(round(duration / h))
    out = np.empty((n + 1, q.size))
    out[0] = q
    for i in range(n):
        t1 = (i + 1) * h
        w1 = w0 + acc * t1
        ct, kt = c + w1 * g, k + acc * ka
        f1 = forcing.at(w0 * t1 + 0.5 * acc * t1 * t1, w1, acc)
        q1 = np.linalg.solve(kt + 2 / h * ct + 4 / h**2 * m,
                             f1 + m @ (4 / h**2 * q + 4 / h * v + a) + ct @ (2 / h * q + v))
        v1 = 2 / h * (q1 - q) - v
        a = 4 / h**2 * (q1 - q) - 4 / h * v - a
        q, v = q1, v1
        out[i + 1] = q
    return out


def test_fast_sweep_through_the_critical_matches_full_newmark(system, forcing):
    """140 Hz/s through the first bending critical: a large sweep transient."""
    w0, w1, duration = TWO_PI * 150.0, TWO_PI * 185.0, 0.25
    acc = (w1 - w0) / duration
    # Newmark's own error (~0.1 % here at 20 us) removed by Richardson extrapolation.
    h_ref = 4e-5
    ref = (4 * newmark_reference(system, forcing, w0, acc, duration, h_ref / 2)[::2]
           - newmark_reference(system, forcing, w0, acc, duration, h_ref)) / 3
    dofs = probe_dofs(system)
    # Most of the difference is the angle lag from the first two steps, which hold the
    # speed (no input slope known yet): acc h^2 = 0.9 mrad at 1 ms, 3.5 mrad at 2 ms.
    for h, tol in ((1e-3, 2e-3), (2e-3, 4e-3)):
        t = np.arange(0.0, duration + 1e-12, h)
        res = simulate(RotorIntegrator(system, forcing), time=t, speed=w0 + acc * t)
        idx = np.round(t / h_ref).astype(int)
        r = ref[idx][:, dofs]
        err = np.max(np.abs(res.outputs[:, :len(dofs)] - r)) / np.max(np.abs(r))
        assert err < tol, (h, err)


def test_keyphasor_and_revolutions(system, forcing):
    w = TWO_PI * 37.0
    integ = RotorIntegrator(system, forcing)
    t = np.arange(0.0, 0.2 + 1e-12, 1e-3)
    res = simulate(integ, time=t, speed=np.full(t.size, w))
    turns = np.floor(w * t / TWO_PI + 1e-12)
    assert np.array_equal(res.revolutions, turns.astype(int))
    assert np.allclose(res.keyphasor_time, turns * TWO_PI / w, atol=1e-12)
    assert np.allclose(res.angle, np.mod(w * t, TWO_PI), atol=1e-9)
    # Reverse rotation counts down and marks the crossings of angle 0.
    res = simulate(RotorIntegrator(system, forcing), time=t, speed=np.full(t.size, -w))
    assert res.revolutions[-1] == -math.ceil(w * t[-1] / TWO_PI)
    assert np.all((res.angle >= 0) & (res.angle < TWO_PI))
    last = math.floor(w * t[-1] / TWO_PI) * TWO_PI / w
    assert res.keyphasor_time[-1] == pytest.approx(last, abs=1e-12)


def test_ramp_angle_is_the_integral_of_the_speed(system, forcing):
    """Speed extrapolated within steps: the angle of a ramp is exact for any step."""
    w0, acc = TWO_PI * 10.0, 300.0
    for h in (5e-4, 2e-3):
        t = np.arange(0.0, 0.4 + 1e-12, h)
        res = simulate(RotorIntegrator(system, forcing), time=t, speed=w0 + acc * t)
        theta = w0 * t + 0.5 * acc * t * t
        # The first two steps hold the speed (no slope yet, then a slope without one to
        # confirm it), which lags the angle by acc h^2 for good; exact after that.
        lag = np.angle(np.exp(1j * (res.angle - theta)))
        assert np.allclose(lag[2:], -acc * h * h, atol=1e-9)


def test_jump_in_the_speed_input_is_held_not_extrapolated(system, forcing):
    integ = RotorIntegrator(system, forcing)
    integ.start(0.0, 100.0)
    for i in range(3):
        integ.advance(i * 1e-3, 1e-3, 100.0)
    integ.advance(3e-3, 1e-3, 600.0)           # a jump: no overshoot to 1100 rad/s
    assert integ.speed == 600.0 and integ.accel == 0.0
    integ.advance(4e-3, 1e-3, 600.0)
    assert integ.speed == 600.0


def test_static_external_force_balances_the_bearings(system):
    no_excitation = forcing_vectors(system, Excitation())
    integ = RotorIntegrator(system, no_excitation)
    f = np.array([10.0, -4.0, 0.0, 2.5])      # b1_x, b1_y, b2_x, b2_y (N)
    t = np.arange(0.0, 2.0 + 1e-12, 1e-3)
    res = simulate(integ, time=t, speed=np.zeros(t.size), forces=np.tile(f, (t.size, 1)),
                   steady_start=False)
    forces = res.outputs[-1, 10:]
    # The supports carry what is applied: sum of bearing reactions = applied forces.
    assert forces[0] + forces[2] == pytest.approx(f[0] + f[2], rel=1e-6)
    assert forces[1] + forces[3] == pytest.approx(f[1] + f[3], rel=1e-6)
    b = np.zeros(system.ndof)
    for i, brg in enumerate(system.rotor.bearings):
        b[4 * (brg.node - 1)], b[4 * (brg.node - 1) + 1] = f[2 * i], f[2 * i + 1]
    q = np.linalg.solve(system.K(), b)
    assert np.allclose(res.outputs[-1, :10], q[probe_dofs(system)], rtol=1e-4, atol=1e-12)


def test_state_round_trip_continues_identically(system, forcing):
    integ = RotorIntegrator(system, forcing, noise_rms=1e-6, seed=3)
    w = TWO_PI * np.linspace(50, 60, 201)
    integ.start(0.0, w[0])
    for i in range(100):
        integ.advance(i * 1e-3, 1e-3, w[i])
    saved = integ.get_state()
    first = []
    for i in range(100, 200):
        integ.advance(i * 1e-3, 1e-3, w[i])
        first.append(integ.outputs.copy())
    other = RotorIntegrator(system, forcing, noise_rms=1e-6, seed=99)
    other.set_state(saved)
    for i in range(100, 200):
        other.advance(i * 1e-3, 1e-3, w[i])
        assert np.array_equal(other.outputs, first[i - 100])


def test_bad_inputs_raise_transient_error(system, forcing):
    integ = RotorIntegrator(system, forcing)
    with pytest.raises(TransientError, match="speed"):
        integ.advance(0.0, 1e-3, math.nan)
    with pytest.raises(TransientError, match="step"):
        integ.advance(0.0, 0.0, 10.0)
    with pytest.raises(TransientError, match="forces"):
        integ.advance(0.0, 1e-3, 10.0, [1.0, math.inf, 0.0, 0.0])
    with pytest.raises(TransientError, match="max_step"):
        RotorIntegrator(system, forcing, max_step=-1.0)
