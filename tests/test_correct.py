"""Corrections: the paper's modal correction (eq. 33-35), the optimal one, predictions."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from rotorfe.eccentricity import evaluate
from rotorfe.forcing import Excitation
from rotorfe.modal import modes

from rotorbal.balancing import (identify, optimal_correction, paper_correction, predict,
                                target_mode)
from rotorbal.balancing.correct import lumped_shaft_masses
from rotorbal.balancing.study import paper_size_truth, synthetic_phasors
from rotorbal.exceptions import CorrectionError


@pytest.fixture(scope="module")
def ident(deepthi):
    """Joint identification of the paper-size eccentricity and bow from 20 and 100 Hz."""
    truth = paper_size_truth(deepthi.rotor.length)
    data = synthetic_phasors(deepthi, truth, [20.0, 100.0])
    return identify(deepthi, data, slow_roll_speed_hz=20.0, method="joint")


@pytest.fixture(scope="module")
def ecc_ident(deepthi):
    """Eccentricity only (no bow, no runout): the setting of the paper's eq. 33."""
    truth = paper_size_truth(deepthi.rotor.length)
    data = synthetic_phasors(deepthi, Excitation(ecc_x=truth.ecc_x, ecc_y=truth.ecc_y),
                             [100.0])
    return identify(deepthi, data)


@pytest.fixture(scope="module")
def tm(deepthi):
    return target_mode(deepthi)


def test_target_mode_is_the_first_forward_bending_mode_at_its_critical(deepthi):
    tm = target_mode(deepthi)
    assert tm.shaft_energy_fraction > 0.9
    m = modes(deepthi, 2 * math.pi * tm.frequency_hz)
    fwd = [j for j in range(m.frequency_hz.size) if m.whirl[j] == "forward"]
    # a fixed point: at that speed, a forward mode has that frequency
    assert min(abs(m.frequency_hz[j] - tm.frequency_hz) for j in fwd) < 1e-6 * tm.frequency_hz
    # lower forward modes are rigid-body modes
    lower = [j for j in fwd if m.frequency_hz[j] < tm.frequency_hz - 1.0]
    assert lower and all(m.shaft_energy_fraction[j] < 0.5 for j in lower)
    assert np.abs(tm.shape_u).max() == pytest.approx(1.0)
    second = target_mode(deepthi, 2.5 * tm.frequency_hz)
    assert second.frequency_hz > 2 * tm.frequency_hz


def test_lumped_masses_sum_to_the_shaft_mass(deepthi):
    assert lumped_shaft_masses(deepthi).sum() == pytest.approx(deepthi.rotor.shaft_mass)


def test_paper_correction_cancels_modal_unbalance_over_acr(deepthi, ecc_ident, tm):
    """eq. 33: U_c lambda(c) = - sum m_p e(z_p) lambda(z_p) / Acr, in x and y."""
    c = paper_correction(deepthi, ecc_ident, plane_node=1, control_node=7, mode=tm,
                         allowable=200e-6,
                         slow_roll_amplitude=109e-6)
    assert c.amplification_factor == pytest.approx(200 / 109)
    lam = target_mode(deepthi).shape_u
    m = c.masses[0]
    ux, uy = c.modal_unbalance
    acr = c.amplification_factor
    assert m.mass_radius * math.cos(m.angle) * lam[0] == pytest.approx(-ux / acr, rel=1e-12)
    assert m.mass_radius * math.sin(m.angle) * lam[0] == pytest.approx(-uy / acr, rel=1e-12)
    # the modal unbalance is the lumped sum of the identified curve
    x = evaluate(ecc_ident.x_coeffs, deepthi.node_positions)
    assert ux == pytest.approx(np.sum(lumped_shaft_masses(deepthi) * x * lam), rel=1e-12)


def test_paper_correction_scales_with_acr_and_rotates_with_the_unbalance(deepthi, ecc_ident,
                                                                         tm):
    base = paper_correction(deepthi, ecc_ident, plane_node=1, control_node=7, mode=tm,
                            allowable=200e-6, slow_roll_amplitude=100e-6)
    double = paper_correction(deepthi, ecc_ident, plane_node=1, control_node=7, mode=tm,
                              allowable=400e-6, slow_roll_amplitude=100e-6)
    assert double.mass_radius == pytest.approx(base.mass_radius / 2, rel=1e-12)
    # turn the eccentricity by +90 deg in the rotor frame: (X, Y) -> (-Y, X)
    turned = replace(ecc_ident, x_coeffs=tuple(-c for c in ecc_ident.y_coeffs),
                     y_coeffs=ecc_ident.x_coeffs)
    rot = paper_correction(deepthi, turned, plane_node=1, control_node=7, mode=tm,
                           allowable=200e-6,
                           slow_roll_amplitude=100e-6)
    assert rot.mass_radius == pytest.approx(base.mass_radius, rel=1e-12)
    assert (rot.angle_deg - base.angle_deg) % 360 == pytest.approx(90.0, abs=1e-9)


def test_correction_with_acr_one_removes_most_of_the_peak(deepthi, ecc_ident, tm):
    c = paper_correction(deepthi, ecc_ident, plane_node=1, control_node=7, mode=tm,
                         allowable=1e-4,
                         slow_roll_amplitude=1e-4)
    assert c.peak_after < 0.5 * c.peak_before
    lo, hi = c.band_hz
    assert lo < c.peak_speed_before_hz < hi
    assert abs(c.peak_speed_before_hz - c.mode_frequency_hz) < 0.02 * c.mode_frequency_hz


def test_peaks_agree_with_a_dense_prediction(deepthi, ident, tm):
    c = paper_correction(deepthi, ident, plane_node=1, control_node=7, mode=tm,
                         allowable=400e-6)
    speeds = np.linspace(*c.band_hz, 4001)
    p = predict(deepthi, ident.excitation, speeds, nodes=(7,))
    peak, speed = p.peak(7)
    assert c.peak_before >= peak * (1 - 1e-9)
    assert c.peak_before == pytest.approx(peak, rel=1e-4)
    assert c.peak_speed_before_hz == pytest.approx(speed, abs=2 * (speeds[1] - speeds[0]))
    assert not c.runout_added          # joint: the bow is modelled, not added as runout


def test_subtract_prediction_adds_the_runout(deepthi, tm):
    truth = paper_size_truth(deepthi.rotor.length)
    data = synthetic_phasors(deepthi, truth, [20.0, 100.0])
    sub = identify(deepthi, data, slow_roll_speed_hz=20.0, method="subtract")
    c = paper_correction(deepthi, sub, plane_node=1, control_node=7, mode=tm,
                         allowable=400e-6)
    assert c.runout_added
    # at the slow-roll speed the "before" prediction is the eccentricity's response plus
    # the slow-roll reading itself
    p = c.before
    k = int(np.argmin(np.abs(p.speeds_hz - 20.0)))
    u7 = p.u[k, p.column(7)]
    ecc = predict(deepthi, sub.eccentricity, [p.speeds_hz[k]], nodes=(7,))
    assert u7 == pytest.approx(ecc.u[0, 0] + sub.slow_roll.value(7, "x", 20.0), rel=1e-9)


def test_optimal_is_no_worse_than_the_paper_and_more_planes_help(deepthi, ident, tm):
    paper = paper_correction(deepthi, ident, plane_node=1, control_node=7, mode=tm,
                             allowable=400e-6)
    one = optimal_correction(deepthi, ident, planes=[1], control_nodes=[7], mode=tm)
    two = optimal_correction(deepthi, ident, planes=[1, 12], control_nodes=[7], mode=tm)
    assert one.band_hz == paper.band_hz
    assert one.peak_after <= paper.peak_after * (1 + 1e-6)
    assert one.peak_after < one.peak_before
    assert two.peak_after <= one.peak_after * (1 + 1e-3)
    assert len(two.masses) == 2 and {m.node for m in two.masses} == {1, 12}
    d = json.loads(two.to_json())
    assert d["plane_node"] == 1 and len(d["planes"]) == 2


def test_optimal_respects_a_limit(deepthi, ident, tm):
    free = optimal_correction(deepthi, ident, planes=[1], control_nodes=[7], mode=tm)
    after = free.after
    u, v = after.at(1, 20.0)
    from rotorfe.whirl import whirl_components
    amp_free = float(whirl_components(u, v).major)
    limit = 0.8 * amp_free
    held = optimal_correction(deepthi, ident, planes=[1], control_nodes=[7], mode=tm,
                              limits=[(1, 20.0, limit)])
    p = predict(deepthi, replace(ident.excitation, points=tuple(held.masses)), [20.0],
                nodes=(1,))
    assert p.amplitude[0, 0] <= limit * (1 + 1e-4)
    assert held.peak_after >= free.peak_after * (1 - 1e-6)
    assert any("is active" in n for n in held.notes)


def test_correction_json_has_the_documented_keys(deepthi, ident, tm):
    c = paper_correction(deepthi, ident, plane_node=1, control_node=7, mode=tm,
                         allowable=400e-6)
    d = json.loads(c.to_json())
    for key in ("mass_radius_g_mm", "angle_deg", "plane_node", "amplification_factor",
                "peak_before_um", "peak_after_um", "peak_speed_hz"):
        assert key in d
    assert d["mass_radius_g_mm"] == pytest.approx(c.mass_radius * 1e6)
    assert 0 <= d["angle_deg"] < 360
    assert c.to_csv().splitlines()[0] == "method,plane_node,mass_radius_g_mm,angle_deg"
    assert c.after.to_csv().splitlines()[0].startswith("speed_hz,node,x_amplitude_um")


@pytest.mark.parametrize("kw, match", [
    ({"plane_node": 0}, "plane_node: expected a node of the rotor"),
    ({"plane_node": 13}, "plane_node: expected a node of the rotor"),
    ({"control_node": 99}, "control_node"),
    ({"allowable": -1e-4}, "allowable: expected an amplitude > 0"),
    ({"allowable": 1e-6}, r"Acr >= 1"),
    ({"mode": -5.0}, "mode: expected a frequency > 0"),
    ({"band_hz": (200.0, 100.0)}, "band_hz"),
])
def test_bad_correction_input(deepthi, ident, kw, match):
    args = dict(plane_node=1, control_node=7, allowable=400e-6)
    args.update(kw)
    with pytest.raises(CorrectionError, match=match):
        paper_correction(deepthi, ident, **args)


def test_no_slow_roll_amplitude_is_an_error(deepthi, ecc_ident, tm):
    with pytest.raises(CorrectionError, match="slow_roll_amplitude"):
        paper_correction(deepthi, ecc_ident, plane_node=1, control_node=7, mode=tm,
                         allowable=2e-4)


def test_bad_optimal_input(deepthi, ident, tm):
    with pytest.raises(CorrectionError, match="planes: a plane is given twice"):
        optimal_correction(deepthi, ident, planes=[1, 1], control_nodes=[7], mode=tm)
    with pytest.raises(CorrectionError, match="planes: expected at least one"):
        optimal_correction(deepthi, ident, planes=[], control_nodes=[7])
    with pytest.raises(CorrectionError, match=r"limits\[0\]"):
        optimal_correction(deepthi, ident, planes=[1], control_nodes=[7], mode=tm,
                           limits=[(1, 20.0)])
