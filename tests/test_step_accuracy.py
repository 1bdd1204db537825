"""The C time step (fmu_src/step, through its ctypes binding) against the independent
full-model reference: one test per row of issue 8's error table and per bullet of its
"What it must do" list.  The cases, the references and the error measure live in
tests/accuracy_table.py (which also prints the before/after table for README).
Figures are the largest error over the probe and bearing-force channels relative to each
channel's peak; the references are cached per test session."""

from __future__ import annotations

import pytest

from accuracy_table import (AfterStepper, case_angle_trapezoid, case_base_motion,
                            case_detached, case_fast_change, case_force_500, case_rest_runup,
                            case_runup, case_static, case_steady_state, case_step_force,
                            case_linearised, detached_loop_gain,
                            case_step_independence, case_stiff, steady_speeds_hz)

S = AfterStepper


@pytest.mark.parametrize("rate, w0, w1", [
    (5.0, 166.0, 168.0),          # slow run-up over the first bending critical
    (200.0, 150.0, 185.0),        # fast run-up through it
    (1000.0, 130.0, 200.0),       # very fast run-up
    (-200.0, 185.0, 150.0),       # coast-down through it
    (-200.0, -150.0, -185.0),     # reverse rotation
])
def test_run_up_coast_down_and_reverse_within_0p2_percent(rate, w0, w1):
    assert case_runup(S, rate, w0, w1) < 2e-3


@pytest.mark.parametrize("h, derivatives", [(1e-3, True), (1e-4, False)])
def test_speed_change_100_to_120_hz_within_1_ms_within_1_percent(h, derivatives):
    """The dW/dt (tangential) forcing of a fast change: given with derivatives at 1 ms, or
    as samples every 0.1 ms."""
    assert case_fast_change(S, h=h, derivatives=derivatives) < 1e-2


def test_200_hz_s_ramp_at_0p5_to_5_ms_steps_within_0p2_percent_and_agreeing_within_0p05():
    errs, spread = case_step_independence(S)
    assert max(errs.values()) < 2e-3, errs
    assert spread < 5e-4, spread


@pytest.mark.parametrize("h", [1e-4, 5e-4, 1e-3, 2e-3, 5e-3])
def test_angle_without_derivatives_is_the_trapezoid_of_the_samples(h):
    """A sampled linear ramp, no derivatives given: no start-up lag at any step."""
    assert case_angle_trapezoid(S, h) < 1e-9


def test_steady_state_is_the_harmonic_solution_at_every_probe_5_to_200_hz():
    speeds = steady_speeds_hz()
    # the criticals are in the list: the rigid-body modes and the first bending peak
    assert any(160.0 < f < 170.0 and f % 5 for f in speeds)
    assert any(f < 20.0 and f % 5 for f in speeds)
    worst, at = case_steady_state(S)
    assert worst < 1e-4, (worst, at)


def test_step_force_at_a_bearing_at_an_off_grid_speed_within_0p5_percent():
    assert case_step_force(S) < 5e-3


def test_500_hz_bearing_forces_given_with_derivatives_within_0p5_percent():
    """The reference is fed the same piecewise-linear force (sample + derivative x time)."""
    assert case_force_500(S) < 5e-3


def test_moving_bearing_bases_given_with_derivatives_within_0p5_percent():
    """Base displacement and velocity inputs (50 Hz at bearing 1 x, 30 Hz at bearing 2 y);
    probes, bearing forces k (q_j - x_b) + c (q_j' - v_b) and journal displacements."""
    assert case_base_motion(S) < 5e-3


def test_static_deflection_under_constant_forces_is_exact():
    # exact up to rounding: K couples a stiff shaft (1e8 N/m) with soft bearings (1.5e3 N/m)
    assert case_static(S) < 1e-7


@pytest.mark.parametrize("stiffness", [5e6, 5e7, 5e8])
def test_stiff_bearings_100_hz_s_through_the_critical_within_0p2_percent(stiffness):
    """100 -> 118 Hz over the nearly undamped first critical (107..111 Hz), at the export's
    default cutoff ("auto": raised with the bearing stiffness, rotorfe.export.choose_cutoff)."""
    assert case_stiff(S, stiffness) < 2e-3


def test_stiff_bearings_at_a_3_khz_cutoff_miss_the_bound():
    """What the automatic cutoff is for: 5e8 N/m bearings put bearing modes above 3 kHz, and
    an explicit 3 kHz cutoff (honoured) leaves the bearing-force channels far off."""
    assert case_stiff(S, 5e8, cutoff_hz=3000.0) > 1e-2


@pytest.mark.parametrize("stiffness", [5e8])
def test_stiff_bearings_100_hz_s_above_the_critical_within_0p2_percent(stiffness):
    """Probes and bearing forces.  (The journal velocities of 5e8 N/m bearings are 0.53 %
    off here against the 10 us reference at 10 kHz, the automatic and 30 kHz cutoffs alike,
    0.28 % against a 2.5 or 1.25 us one: not a truncation effect.)"""
    assert case_stiff(S, stiffness, 140.0, 150.0, journals=False) < 2e-3


def test_stiff_bearings_1000_hz_s_from_rest_through_the_critical_within_0p2_percent():
    """5e6 N/m bearings, 0 -> 150 Hz at 1000 Hz/s from rest, speed with derivatives."""
    assert case_rest_runup(S) < 2e-3


def test_detached_bearing_closed_by_an_external_bearing_loop_within_1_percent():
    """Bearing 3 (node 9) detached; the master closes it with f = -(k x + c v) from the
    journal outputs every 0.1 ms; the reference has the bearing attached."""
    assert case_detached(S) < 1e-2


def test_explicit_external_bearing_loop_holds_while_its_static_gain_is_below_1():
    """README's step limit of the explicit external-bearing loop: the step's quasi-static
    part answers the force within the step, so the loop's static gain k S (k the external
    bearing, S the rotor's static compliance at its journal) decides, not the step: gain 0.91
    (8000 N/m) holds 1 % at 1 ms; gain 113 (1e6 N/m) diverges even at 0.1 ms."""
    assert detached_loop_gain("three") < 1.0 < detached_loop_gain("three_k1e6")
    assert case_detached(S, h=1e-3) < 1e-2
    assert not case_detached(S, h=1e-4, key="three_k1e6") < 1.0


def test_stiff_external_bearing_on_a_linearisation_inside_the_step_is_stable():
    """README's remedy: the 1e6 N/m bearing kept inside at 7e5 N/m (30 % off), the master
    feeding the remainder: stable and within 1 % at 0.1 ms (the detached loop diverges)."""
    assert case_linearised(S, h=1e-4) < 1e-2
