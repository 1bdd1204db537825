"""RotorBearing FMU accuracy: steady 1X against the harmonic solution, step-size
independence, run-up through the first bending critical (all through fmpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmu_driver import FULL_EXCITATION, FULL_PARAMS, PROBES, TWO_PI, Fmu, column, fit_1x
from fmu_fixture import fmu_path
from rotorfe import RotorSystem, forcing_vectors, harmonic_response, load_model

PARAMS, EXC = FULL_PARAMS, FULL_EXCITATION
SPEEDS_HZ = (20.0, 100.0, 150.0, 161.4, 180.0)


@pytest.fixture(scope="module")
def fmu():
    return fmu_path()


@pytest.fixture(scope="module")
def system():
    return RotorSystem(load_model("deepthikumar2013"))


def harmonic_probes(system, speed):
    fv = forcing_vectors(system, EXC)
    q = harmonic_response(system, [speed], fv.phasor([speed]))[0]
    return np.array([q[system.dof(p.node, a)] for p in system.rotor.probes for a in "uv"])


@pytest.mark.parametrize("speed_hz", SPEEDS_HZ)
def test_steady_1x_matches_harmonic(fmu, system, speed_hz):
    """From rest, 1 ms step, settle, then a least-squares 1X fit over whole revolutions."""
    w = TWO_PI * speed_hz
    duration, h = 2.0, 1e-3
    n = int(round(duration / h))
    with Fmu(fmu, params={**PARAMS, "start_steady": False}, speed=w) as f:
        rows = f.run(h, np.full(n, w))
    t = np.arange(n + 1) * h
    theta = np.unwrap(rows[:, column("angle")])
    revs = math.floor(w * 0.25 / TWO_PI)           # whole revolutions in the last 0.25 s
    sel = slice(n - int(round(revs * TWO_PI / w / h)), n + 1)
    ref = harmonic_probes(system, w)
    assert np.allclose(theta, w * t, atol=1e-9)
    for i, name in enumerate(PROBES):
        s = fit_1x(theta[sel], rows[sel, i])
        amp_err = abs(s) / abs(ref[i]) - 1
        phase_err = np.angle(s / ref[i], deg=True)
        assert abs(amp_err) < 0.005, (name, amp_err)
        assert abs(phase_err) < 0.5, (name, phase_err)
        assert abs(amp_err) < 1e-4 and abs(phase_err) < 0.01   # what it really achieves


@pytest.mark.parametrize("case", ["constant", "runup"])
def test_step_size_independence(fmu, case):
    """Outputs at 0.5 and 2 ms steps agree with those at 1 ms within 0.5 % (of the peak)."""
    duration = 1.0
    results = {}
    for h in (5e-4, 1e-3, 2e-3):
        n = int(round(duration / h))
        t = np.arange(n) * h
        w = (np.full(n, TWO_PI * 161.4) if case == "constant"
             else TWO_PI * (150.0 + 30.0 * t / duration))
        with Fmu(fmu, params={**PARAMS, "start_steady": False}, speed=w[0]) as f:
            rows = f.run(h, w)
        results[h] = rows[:: int(round(2e-3 / h))]     # common times: every 2 ms
    ref = results[1e-3][:, :len(PROBES)]
    scale = np.max(np.abs(ref), axis=0)
    for h in (5e-4, 2e-3):
        diff = np.max(np.abs(results[h][:, :len(PROBES)] - ref), axis=0) / scale
        assert np.all(diff < 0.005), (h, diff)


def envelope_peak(speeds_hz, x, y, window=200):
    """Speed of the largest orbit radius (smoothed over ``window`` samples)."""
    r = np.sqrt(x * x + y * y)
    k = np.convolve(r, np.ones(window) / window, mode="same")
    i = int(np.argmax(k[window:-window])) + window
    return speeds_hz[i], k[i]


def test_runup_through_the_first_critical(fmu, system):
    """Peak near the critical; a run-up peaks above it, faster later and lower; a run-down
    peaks below it (the sweep-rate shift of a lightly damped resonance)."""
    fine = np.linspace(150.0, 185.0, 3501)
    q = np.array([harmonic_probes(system, TWO_PI * f) for f in fine[::5]])
    steady_radius = np.abs(q[:, 4])            # probe3 (node 7), circular forward orbit
    f_crit = fine[::5][np.argmax(steady_radius)]
    peak_steady = steady_radius.max()
    h = 1e-3
    found = {}
    for label, f0, f1, rate in (("slow_up", 140.0, 185.0, 5.0), ("fast_up", 140.0, 190.0, 40.0),
                                ("fast_down", 190.0, 140.0, -40.0)):
        n = int(round(abs((f1 - f0) / rate) / h))
        t = np.arange(n) * h
        f_hz = f0 + rate * t
        with Fmu(fmu, params=PARAMS, speed=TWO_PI * f0) as f:
            rows = f.run(h, TWO_PI * f_hz)
        found[label] = envelope_peak(f_hz, rows[1:, column("probe3_x")],
                                     rows[1:, column("probe3_y")])
    (f_slow, a_slow), (f_fast, a_fast), (f_down, a_down) = (
        found["slow_up"], found["fast_up"], found["fast_down"])
    assert 164.0 < f_crit < 170.0
    assert f_crit < f_slow < f_crit + 2.0        # near the critical, a little above
    assert f_fast > f_slow + 0.5                 # faster sweep: later ...
    assert a_fast < a_slow < peak_steady         # ... and lower
    assert f_down < f_crit - 0.5                 # a run-down peaks below the critical
