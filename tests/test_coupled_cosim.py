"""The system-level example in a real multi-FMU master: libcosim (libcosimpy) runs the
native rotor FMU (5e6 N/m bearings) on one native pedestal FMU per bearing, coupled
force-out / displacement-in, against the monolithic reference (rotor and pedestal masses in
one model, tests/reference_integrator.coupled_reference).

libcosim gives no input derivatives, so each FMU reconstructs its inputs from the samples:
the rotor follows the pedestal's motion as the cubic Hermite of its x and v samples (the
previous step re-done once the next sample is known, the prediction continuing the cubic),
the pedestal the bearing force as the quadratic through three samples (re-done), predicted
from the bearing's rate r = kb (vj - v), the journal's velocity (the rotor's
bearing<k>_vx/_vy) against its own, and the backward difference of r for the second
derivative.  Measured (run-up from 5 Hz at 100 Hz/s for 0.5 s from rest, 50 kg undamped
pedestals), max error over the rotor and pedestal channels in % of the channel peak:

    pedestal   1 ms    0.5 ms   0.25 ms   (1 ms: the rate alone / the force's secant)
    1e6 N/m    0.543   0.040    0.013     1.07 / 1.68
    1e7 N/m    0.434   0.041    0.011     0.68 / 1.42
    1e8 N/m    0.619   0.245    0.024     1.12 / 2.01

(before, rotor linear between samples and pedestal force linear: 53 / 4.9 / 39 % at 1 ms).
The issue's 1 % at 1 ms is met on all three (README, "Coupling example": continuing the
force's quadratic, or a second-order difference of the rate, is unstable at 1 ms).  On the
1e8 N/m pedestals the 0.5 ms error is the phase drift of their 224 Hz mode, which the start
excites (0.5 % of the peak) and which the rotor's continued Hermite of the base motion
detunes by 7.6e-4 (from the drift); the rate alone gave 0.226 % there.  The tests assert the 1 ms bound and
the gain over the secant, the convergence (better than second order from 1 to 0.25 ms),
that the 1 ms coupling stays bounded over a long run, and what a longer run-up through the
rotor's bending critical costs (3.2-26 % at 1 ms, 0.10-0.29 % at 0.25 ms; 2 ms diverges).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from coupled_cosim import bearing_stiffness, run_coupled, system_structure
from fmu_fixture import ROOT
from native_support import built_fmu
from reference_integrator import (Pedestal, ReferenceModel, SpeedProfile, coupled_reference,
                                  relative_error)
from rotorfe import Excitation, PointUnbalance, RotorSystem, load_model

TWO_PI = 2 * math.pi
MODEL = ROOT / "tests/models/deepthikumar2013_k5e6.toml"
MASS, T_END = 50.0, 0.5
STEPS = (1e-3, 5e-4, 2.5e-4)
PROFILE = SpeedProfile.ramp(2 * math.pi * 5.0, 2 * math.pi * 100.0, 10.0)
UNBALANCE = {"unbalance1_node": 7, "unbalance1_mass_radius": 2e-5, "unbalance1_angle": 0.0}
ROTOR_CHANNELS = ["probe3_x", "probe1_y", "bearing1_force_x", "bearing2_force_y", "bearing1_x"]
PEDESTAL_CHANNELS = [("pedestal1", "x", "pedestal1_x"), ("pedestal2", "y", "pedestal2_y")]
CHANNELS = [("rotor", c) for c in ROTOR_CHANNELS] + [p[:2] for p in PEDESTAL_CHANNELS]
BOUND_1MS = 0.01           # the 1 %; measured 0.543 / 0.434 / 0.619 %
CRITICAL_1MS, CRITICAL_05MS, CRITICAL_025MS = 0.3, 0.035, 0.0035   # through the critical


def _config(folder, stiffness, h, speed0, rate=True, damping=0.0):
    """rate: the pedestals continue the force from the bearing's rate (else the secant);
    damping: the pedestals' (N s/m)."""
    return system_structure(
        folder, rotor_fmu=built_fmu(str(MODEL), 2, ("linux64",)),
        pedestal_fmu=built_fmu("pedestal", 2, ("linux64",)),
        pedestals=[(MASS, stiffness, damping)] * 2, step=h,
        bearings=bearing_stiffness(load_model(MODEL)) if rate else None,
        rotor_values={"speed": float(speed0), "start_steady": False, **UNBALANCE})


@pytest.mark.parametrize("stiffness", [1e6, 1e7, 1e8])
def test_rotor_on_pedestals_in_libcosim_against_the_monolithic_reference(stiffness, tmp_path):
    h_ref = 5e-5                             # a divisor of every step
    ref = coupled_reference(RotorSystem(load_model(MODEL)),
                            Excitation(points=(PointUnbalance(7, 2e-5, 0.0),)),
                            pedestals=[Pedestal(MASS, stiffness)] * 2, profile=PROFILE,
                            t_end=T_END, output_step=h_ref, start="rest")
    cols = [ref.names.index(c) for c in ROTOR_CHANNELS + [p[2] for p in PEDESTAL_CHANNELS]]
    worst = []
    for h, rate in [(h, True) for h in STEPS] + [(STEPS[0], False)]:
        config = _config(tmp_path / f"h{h:g}{rate}", stiffness, h, PROFILE.speed(0.0), rate)
        n = int(round(T_END / h))
        got = run_coupled(config, n_steps=n, step=h, channels=CHANNELS, speed=PROFILE.speed)
        every = int(round(h / h_ref))
        expected = ref.channels[every::every, :][:n][:, cols]
        assert got.shape == expected.shape and np.all(np.isfinite(got))
        worst.append(float(np.max(relative_error(got, expected))))
    e1, e05, e025, e1_secant = worst
    assert e1 < BOUND_1MS                    # before: 53 / 4.9 / 39 %
    assert e1 < 0.4 * e1_secant              # against the secant: 0.32 / 0.31 / 0.31
    assert e1 / e025 > 16 and e05 < 0.5 * e1     # faster than second order: 42 / 39 / 26
    assert e025 < 3.5e-4


@pytest.mark.parametrize("stiffness", [1e6, 1e7, 1e8])
def test_the_1ms_coupling_stays_bounded_over_a_long_run(stiffness, tmp_path):
    """Run-up to 55 Hz, then 55 Hz held, 4 s: the 1 ms run against the same system at 0.25 ms
    (0.02 % from the reference above).  A coupling whose reconstruction pumps energy into the
    rotor's 590 Hz journal mode grows without bound (the pedestal continuing its quadratic:
    x 200 per 0.5 s); this one stays bounded (largest amplitude over the last second 0.996 /
    0.988 / 1.002 of the fine run's) and its error only drifts with the phase of the
    undamped pedestal modes (ratio 1e-6 .. 1e-4) that the start excites: 4.8 / 10.2 / 0.62 %
    over the last second (with the rate alone: 3.6 / 10.1 / 1.26 %; with the force's secant:
    2.57 / 10.6 / 2.36 %)."""
    def speed(t):
        return 2 * math.pi * min(5.0 + 100.0 * t, 55.0)

    t_end, runs = 4.0, {}
    for h in (1e-3, 2.5e-4):
        config = _config(tmp_path / f"long{h:g}", stiffness, h, speed(0.0))
        runs[h] = run_coupled(config, n_steps=int(round(t_end / h)), step=h,
                              channels=CHANNELS, speed=speed)
    coarse, fine = runs[1e-3], runs[2.5e-4][3::4]
    peak = np.max(np.abs(fine), axis=0)
    last = slice(-1000, None)                # the last second
    err_last = np.max(np.abs(coarse[last] - fine[last]) / peak)
    growth = np.max(np.max(np.abs(coarse[last]), axis=0) / np.max(np.abs(fine[last]), axis=0))
    assert err_last < 0.12
    assert growth < 1.1


@pytest.mark.parametrize("stiffness", [1e6, 1e7, 1e8])
def test_through_the_bending_critical_and_the_step_limit(stiffness, tmp_path):
    """The same run-up for 2 s (to 205 Hz, through the rotor's nearly undamped bending
    critical) against the monolithic reference: measured 10.7 / 25.9 / 3.21 % at 1 ms,
    0.942 / 2.66 / 0.804 % at 0.5 ms, 0.141 / 0.103 / 0.289 % at 0.25 ms; 2 ms diverges
    (with the rate alone: 9.56 / 23.4 / 6.65 % at 1 ms, 1.45 / 2.71 / 0.517 % at 0.5 ms,
    0.181 / 0.174 / 0.274 % at 0.25 ms; with the force's secant: 25.4 / 34.4 / 16.7 % at 1
    ms, 0.292 / 0.376 / 0.288 % at 0.25 ms; before, linear reconstructions: 62 / 267 / 8e4 %
    at 1 ms, 9.9 / 59 / 2.0 % at 0.25 ms).  README states these."""
    t_end, h_ref, runs = 2.0, 2.5e-4, {}
    ref = coupled_reference(RotorSystem(load_model(MODEL)),
                            Excitation(points=(PointUnbalance(7, 2e-5, 0.0),)),
                            pedestals=[Pedestal(MASS, stiffness)] * 2, profile=PROFILE,
                            t_end=t_end, output_step=h_ref, start="rest")
    cols = [ref.names.index(c) for c in ROTOR_CHANNELS + [p[2] for p in PEDESTAL_CHANNELS]]
    errors = {}
    for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
        config = _config(tmp_path / f"crit{h:g}", stiffness, h, PROFILE.speed(0.0))
        n = int(round(t_end / h))
        got = run_coupled(config, n_steps=n, step=h, channels=CHANNELS, speed=PROFILE.speed)
        every = int(round(h / h_ref))
        expected = ref.channels[every::every, :][:n][:, cols]
        with np.errstate(all="ignore"):
            errors[h] = float(np.max(relative_error(got, expected)))
    assert not errors[2e-3] < 5.0            # diverged (or not finite)
    assert errors[1e-3] < CRITICAL_1MS
    assert errors[5e-4] < CRITICAL_05MS
    assert errors[2.5e-4] < CRITICAL_025MS


@pytest.mark.parametrize("stiffness", [1e6, 1e7, 1e8])
def test_a_fast_runup_through_the_critical_on_damped_pedestals(stiffness, tmp_path):
    """The run of the accuracy table's pedestal rows (README "Accuracy against the full-model
    reference"; pedestals damped at 2 %, 1000 Hz/s from rest to 150 Hz through the rotor's
    107 Hz critical, then 150 Hz, 0.2 s) in libcosim with the pedestal FMUs, the point
    unbalance and channels of the tests above (the table excites and compares more): 3.19 /
    4.47 / 1.43 % at 1 ms, 0.372 / 0.371 / 0.308 % at 0.5 ms, 0.193 / 0.183 / 0.183 % at
    0.25 ms (the table's masters, base motion linear within the step: 8.46 / 19 / 3.22 % at
    1 ms, Jacobi).  README states these."""
    damping = 2 * 0.02 * math.sqrt(stiffness * MASS)
    profile = SpeedProfile.ramp(0.0, TWO_PI * 1000.0, 0.15)
    t_end, h_ref = 0.2, 5e-5
    ref = coupled_reference(RotorSystem(load_model(MODEL)),
                            Excitation(points=(PointUnbalance(7, 2e-5, 0.0),)),
                            pedestals=[Pedestal(MASS, stiffness, damping)] * 2,
                            profile=profile, t_end=t_end, output_step=h_ref, start="rest")
    cols = [ref.names.index(c) for c in ROTOR_CHANNELS + [p[2] for p in PEDESTAL_CHANNELS]]
    errors = {}
    for h in STEPS:
        config = _config(tmp_path / f"fast{h:g}", stiffness, h, profile.speed(0.0),
                         damping=damping)
        n = int(round(t_end / h))
        got = run_coupled(config, n_steps=n, step=h, channels=CHANNELS, speed=profile.speed)
        every = int(round(h / h_ref))
        expected = ref.channels[every::every, :][:n][:, cols]
        assert np.all(np.isfinite(got))
        errors[h] = float(np.max(relative_error(got, expected)))
    assert errors[1e-3] < 0.06
    assert errors[5e-4] < 0.005 and errors[2.5e-4] < 0.0025


def _secant(z):
    """One-step prediction of a sampled e^{i w t} from its last two samples (the pedestal's
    force prediction without bearing_stiffness, fmu_src/pedestal/pedestal.c), for
    z = e^{i w h}."""
    return 2.0 - 1.0 / z


def _with_rate(theta):
    """One-step prediction of a sampled e^{i w t} from its last sample and its exact rate,
    continued linearly (the pedestal's force prediction of the fifth 2026-12-22 session), for
    theta = w h."""
    return 1.0 + 1j * theta


def _with_rate_and_its_difference(theta, second_order=False):
    """The same with the second derivative from a backward difference of the exact rate
    samples (the pedestal's force prediction, fmu_src/pedestal/pedestal.c; second_order:
    the three-point difference, tried and not kept), for theta = w h."""
    z = np.exp(1j * theta)
    diff = (1.5 - 2.0 / z + 0.5 / z**2) if second_order else (1.0 - 1.0 / z)
    return 1.0 + 1j * theta + 0.5 * 1j * theta * diff


def _hermite_continued(z, theta):
    """The cubic Hermite through the last two samples of e^{i w t} and its exact rate,
    continued one step (the rotor's base-motion prediction: displacement and velocity
    samples), for z = e^{i theta}, theta = w h."""
    u = 2.0                                    # t = +h on the interval [-h, 0]
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 / z + h10 * 1j * theta / z + h01 + h11 * 1j * theta


def test_the_one_step_predictors_at_the_pedestal_modes():
    """README "Coupling example": the coupled modes with most of their kinetic energy in the
    pedestals (eigenvalues of the monolithic model's M and K) sit where a one-step
    prediction from force samples is off by more than the component itself on the 1e8 N/m
    pedestals, while the base motion, predicted with its velocity samples, is not.  The
    force continued at its exact rate (the bearing's) errs by about half the secant's; with
    the backward difference of the rate for the second derivative (the pedestal's
    predictor) by a third of that at the 1X of 55 Hz and the 1e6 / 1e7 N/m pedestal modes.
    The gains at the Nyquist frequency, where the rotor's journal modes alias: 3 (secant),
    3.3 (rate), 6.4 (the pedestal's, stable at 1 ms), 9.5 (a three-point difference) and
    11 (a cubic Hermite of the force and its rate), the last two unstable at 1 ms."""
    import scipy.linalg

    system, h, found = RotorSystem(load_model(MODEL)), 1e-3, {}
    for stiffness in (1e6, 1e7, 1e8):
        model = ReferenceModel(system, pedestals=[Pedestal(MASS, stiffness)] * 2)
        lam, vec = scipy.linalg.eigh(model.K(0.0), model.M)
        pd = np.concatenate(model.ped_dofs)
        share = np.einsum("ij,ik,kj->j", vec[pd], model.M[np.ix_(pd, pd)], vec[pd])
        i = int(np.argmax(share > 0.5))        # the lowest such mode (ascending order)
        found[stiffness] = math.sqrt(lam[i]) / TWO_PI
    assert 20 < found[1e6] < 25 and 65 < found[1e7] < 75 and 215 < found[1e8] < 230
    errors = {}
    for stiffness, f in list(found.items()) + [("1X", 55.0)]:
        theta = TWO_PI * f * h
        z = np.exp(1j * theta)
        errors[stiffness] = (abs(_secant(z) - z), abs(_hermite_continued(z, theta) - z),
                             abs(_with_rate(theta) - z),
                             abs(_with_rate_and_its_difference(theta) - z))
    assert errors[1e6][0] < 0.03 and errors[1e7][0] < 0.25     # 0.019, 0.19
    assert errors[1e8][0] > 1.5                                  # 1.65: no prediction left
    assert errors[1e8][1] < 0.6 and errors[1e6][1] < 1e-4        # 0.58, 6e-5
    for e in errors.values():                                    # 0.0095, 0.096, 0.92, 0.060
        assert e[2] < 0.6 * e[0]
    for key in (1e6, 1e7, "1X"):                                 # 0.0011, 0.035, 0.017
        assert errors[key][3] < 0.4 * errors[key][2]
    assert errors[1e8][3] > 0.9                                  # 0.995: none left either
    z = np.exp(1j * math.pi)                                     # the Nyquist frequency
    gains = [abs(_secant(z)), abs(_with_rate(math.pi)),
             abs(_with_rate_and_its_difference(math.pi)),
             abs(_with_rate_and_its_difference(math.pi, second_order=True)),
             abs(_hermite_continued(z, math.pi))]                # 3, 3.30, 6.36, 9.48, 10.98
    assert gains == sorted(gains) and gains[2] < 6.5 < gains[3]
