"""The C step's sweep series (fmu_src/step/rotorstep.c, sweep_entry and sweep_series; README
"The C time step", Speed changes): where a step takes the moving steady state's particular
solution from the series, its outputs must be those of the full-model Newmark reference and
of the same step solving that particular solution instead (rs_set_sweep_series(0), the
quadratic-envelope solve through the reduced resolvent: a second method); where the series'
next term is not negligible the step must not take it."""

from __future__ import annotations

import math

import numpy as np

import reference_integrator as ri
from test_step_core import (EXC, N_PROBE_CH, library, make_step, model_file,  # noqa: F401
                            run, system)

TWO_PI = 2 * math.pi


def on_and_off(model_file, library, t, speed, accel):
    """Outputs of the step with the series allowed and forbidden, and the series' step count."""
    on, off = make_step(model_file, library), make_step(model_file, library)
    off.set_sweep_series(False)
    o_on, o_off = run(on, t, speed, accel), run(off, t, speed, accel)
    assert off.sweep_series_steps == 0
    return o_on, o_off, on.sweep_series_steps


def test_series_run_up_matches_full_newmark_and_the_solved_steps(system, model_file, library):
    """50 Hz/s from 60 to 80 Hz (between the bearing modes and the first bending critical):
    the series is taken nearly everywhere; within 0.2 % of Newmark's peaks, as the solved
    steps are, and within 1e-5 of the peaks of the solved steps' outputs."""
    w0, acc, dur = TWO_PI * 60.0, TWO_PI * 50.0, 0.4
    prof = ri.SpeedProfile.ramp(w0, acc, dur)
    ref = ri.simulate_newmark(ri.ReferenceModel(system, EXC), profile=prof, t_end=dur,
                              h=2e-5, output_step=5e-4)
    t = np.arange(0.0, dur + 1e-12, 1e-3)
    o_on, o_off, n_series = on_and_off(model_file, library, t, prof.speed(t), prof.accel(t))
    assert n_series > 0.9 * (len(t) - 1), n_series
    r = ref.channels[np.round(t / 5e-4).astype(int), :N_PROBE_CH]
    assert ri.relative_error(o_on[:, :N_PROBE_CH], r).max() < 2e-3
    assert ri.relative_error(o_off[:, :N_PROBE_CH], r).max() < 2e-3
    peak = np.max(np.abs(o_off[:, :-3]), axis=0)
    live = peak > 0
    assert np.max(np.abs(o_on - o_off)[:, :-3][:, live] / peak[live]) < 1e-5


def test_series_on_a_slow_run_up_from_low_speed_agrees_with_the_solved_steps(model_file,
                                                                             library):
    """10 Hz/s from 5 to 180 Hz, through the first bending critical: the series is taken
    where its next term is negligible (most of the run, not at low speed where the
    response changes fast relative to itself, nor next to the critical) and the outputs
    stay within 1e-5 of the peaks of the solved steps."""
    w0, acc, dur = TWO_PI * 5.0, TWO_PI * 10.0, 17.5
    t = np.arange(0.0, dur + 1e-12, 1e-3)
    o_on, o_off, n_series = on_and_off(model_file, library, t, w0 + acc * t,
                                       np.full_like(t, acc))
    n = len(t) - 1
    assert 0.4 * n < n_series < 0.95 * n, n_series / n
    peak = np.max(np.abs(o_off[:, :-3]), axis=0)
    live = peak > 0
    assert np.max(np.abs(o_on - o_off)[:, :-3][:, live] / peak[live]) < 1e-5


def test_series_is_not_taken_through_the_critical_at_1000_hz_s(model_file, library):
    """1000 Hz/s from 130 to 200 Hz: the series' next term is far from negligible there
    (|a|^3 b3 > 1e-6), so every step solves and the outputs are the solved ones exactly."""
    w0, acc, dur = TWO_PI * 130.0, TWO_PI * 1000.0, 0.07
    t = np.arange(0.0, dur + 1e-12, 1e-3)
    o_on, o_off, n_series = on_and_off(model_file, library, t, w0 + acc * t,
                                       np.full_like(t, acc))
    assert n_series == 0
    assert np.array_equal(o_on, o_off)
