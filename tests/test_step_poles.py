"""The speed tables factored by the complex critical speeds (``table_poles``).

Near a lightly damped critical the C step interpolates each table block as
``(W - p)^k f`` (``fmu_src/step/rotorstep.c``, POLE_NEAR).  Checked here against independent
values: the poles against the reduced dynamic stiffness they must make singular, the steady
state near the first bending critical against the harmonic solution of the full model, and a
run-up through that critical against the same step on the plain (unfactored) tables and
against the full-model Newmark reference.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotorfe import forcing_vectors, harmonic_response
from rotorfe.export import export_model, model_arrays
from test_step_core import (EXC, N_PROBE_CH, library, make_step, probe_dofs, run,  # noqa: F401
                            sweep_reference, system)

import reference_integrator as ri

TWO_PI = 2 * math.pi


@pytest.fixture(scope="module")
def files(system, tmp_path_factory):
    d = tmp_path_factory.mktemp("poles")
    return (export_model(system, d / "poles.rsm"),
            export_model(system, d / "plain.rsm", table_poles=False))


def test_poles_make_the_reduced_dynamic_stiffness_singular(system):
    a = model_arrays(system)
    poles = a["table_poles"][:, 0] + 1j * a["table_poles"][:, 1]
    # the default rotor: the first bending critical's backward and forward poles, both signs
    assert np.sum(np.abs(np.abs(poles.real) - TWO_PI * 165.0) < TWO_PI * 5.0) == 4, poles
    phi = a["phi"]
    kr, cr = phi.T @ system.K(0.0) @ phi, phi.T @ system.C(0.0) @ phi
    gr, mr = phi.T @ system.G @ phi, phi.T @ system.M @ phi
    for p in poles:
        d = kr - p * p * mr + 1j * p * (cr + p * gr)
        sv = np.linalg.svd(d, compute_uv=False)
        assert sv[-1] < 1e-9 * sv[0], (p, sv[-1] / sv[0])
        assert abs(p.imag) <= 0.5 * abs(p.real)
    # the rigid-body modes on the soft bearings (5.6 and 13 Hz): each x/y pair kept once
    low = poles[(poles.real > 0) & (poles.real < TWO_PI * 20.0)]
    assert low.size == 2, low
    for i, p in enumerate(poles):
        for q in poles[i + 1:]:
            assert abs(p - q) >= 0.5 * min(abs(p.imag), abs(q.imag)), (p, q)


def test_undamped_criticals_are_left_to_the_windows():
    """friswell2010_ex5_9_1 has no damping: its poles sit on the real axis, where the C step
    uses its windows; none is exported for the tables."""
    with pytest.warns(RuntimeWarning, match="half-power half-width"):
        a = model_arrays("friswell2010_ex5_9_1")
    assert a["table_poles"].shape == (0, 2)
    assert a["window_speed"].size > 0


@pytest.mark.parametrize("lo_hz, hi_hz", [(140.0, 190.0), (5.0, 25.0)])
def test_steady_state_next_to_the_poles_is_the_harmonic_solution(system, files, library, lo_hz,
                                                                 hi_hz):
    """40 random speeds next to the first bending critical, and next to the rigid-body
    criticals on the soft bearings: where the factored interpolation runs."""
    speeds = np.sort(np.random.default_rng(20261222).uniform(lo_hz, hi_hz, 40)) * TWO_PI
    qs = harmonic_response(system, speeds, forcing_vectors(system, EXC))
    dofs = probe_dofs(system)
    t = np.arange(0.0, 0.004 + 1e-12, 1e-3)
    worst = 0.0
    for w, q in zip(speeds, qs):
        out = run(make_step(files[0], library), t, np.full(t.size, w))
        expected = np.real(q[dofs][None, :] * np.exp(1j * w * t)[:, None])
        for p in range(0, len(dofs), 2):   # each probe relative to its own amplitude
            amp = np.max(np.abs(q[dofs[p:p + 2]]))
            worst = max(worst, np.max(np.abs(out[:, p:p + 2] - expected[:, p:p + 2])) / amp)
    assert worst < 1e-5, worst


def test_runup_through_the_critical_on_factored_tables(files, library):
    """150 -> 180 Hz at 30 Hz/s with derivatives: the factored tables need fewer entries and
    give the plain tables' outputs (a second interpolation of the same exact entries)."""
    h, rate = 1e-3, TWO_PI * 30.0
    t = np.arange(0.0, 1.0 + 1e-12, h)
    speed = TWO_PI * 150.0 + rate * t
    outs, entries = [], []
    for f in files:
        s = make_step(f, library)
        outs.append(run(s, t, speed, np.full(t.size, rate)))
        entries.append(s.table_entries)
    peak = np.max(np.abs(outs[1][:, :N_PROBE_CH]), axis=0)
    diff = np.max(np.abs(outs[0][:, :N_PROBE_CH] - outs[1][:, :N_PROBE_CH]), axis=0) / peak
    assert np.max(diff) < 1e-5, diff
    assert entries[0] < 0.6 * entries[1], entries


def test_sweep_through_the_critical_matches_full_newmark(files, library, sweep_reference):
    """200 Hz/s through the first bending critical (158 -> 178 Hz) on the factored tables:
    within the step's bound (0.2 % of the peaks) of the full-model Newmark reference."""
    prof, dur, ref = sweep_reference
    t = np.arange(0.0, dur + 1e-12, 1e-3)
    out = run(make_step(files[0], library), t, prof.speed(t), prof.accel(t))
    r = ref.channels[np.round(t / 5e-4).astype(int), :N_PROBE_CH]
    assert ri.relative_error(out[:, :N_PROBE_CH], r).max() < 2e-3
