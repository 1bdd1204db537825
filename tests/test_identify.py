"""Identification of distributed unbalance and bow on synthetic data from the harmonic solver."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from rotorfe.forcing import Excitation, PointUnbalance

from rotorbal.balancing import Identification, identify
from rotorbal.balancing.study import (add_noise, bow_error, coefficient_error, noise_study,
                                      norm_error, paper_size_truth, synthetic_phasors)
from rotorbal.exceptions import IdentificationError, IllConditionedWarning, PhasorFileError
from rotorbal.phasor_io import MeasuredPhasor, PhasorSet


@pytest.fixture(scope="module")
def truth(deepthi):
    return paper_size_truth(deepthi.rotor.length)


@pytest.fixture(scope="module")
def ecc_only(truth):
    return Excitation(ecc_x=truth.ecc_x, ecc_y=truth.ecc_y)


def _drop(pset, node, direction):
    return PhasorSet.from_readings([r for r in pset.readings
                                    if not (r.node == node and r.direction == direction)])


def test_round_trip_recovers_the_cubic_to_1e_8(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [100.0])
    ident = identify(deepthi, data, degree=3)
    np.testing.assert_allclose(ident.x_coeffs, ecc_only.ecc_x, rtol=1e-8)
    np.testing.assert_allclose(ident.y_coeffs, ecc_only.ecc_y, rtol=1e-8)
    assert ident.rank == 8 and ident.n_rows == 20 and ident.n_measured_rows == 20
    assert ident.relative_residual < 1e-9
    assert ident.well_conditioned
    assert len(ident.singular_values) == 8
    assert ident.condition_number == pytest.approx(
        ident.singular_values[0] / ident.singular_values[-1])


@pytest.mark.parametrize("degree", range(0, 6))
def test_round_trip_for_every_degree(deepthi, degree):
    rng = np.random.default_rng(degree)
    exc = Excitation(ecc_x=tuple(rng.normal(size=degree + 1) * 1e-4),
                     ecc_y=tuple(rng.normal(size=degree + 1) * 1e-4))
    speeds = [40.0, 70.0, 100.0]     # 5 probes carry 5 complex equations per speed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        ident = identify(deepthi, synthetic_phasors(deepthi, exc, speeds), degree=degree)
    assert coefficient_error(ident, exc) < 1e-7 * max(1.0, ident.condition_number_scaled / 1e3)


def test_x_probes_with_a_circular_orbit_give_the_full_answer(deepthi, ecc_only):
    full = identify(deepthi, synthetic_phasors(deepthi, ecc_only, [100.0]))
    xonly = synthetic_phasors(deepthi, ecc_only, [100.0], directions=("x",))
    circ = identify(deepthi, xonly, single_probe="circular")
    rows = identify(deepthi, xonly, single_probe="rows")
    assert circ.n_measured_rows == 10 and circ.n_rows == 20 and rows.n_rows == 10
    assert any("circular" in a for a in circ.assumptions)
    for ident in (circ, rows):
        np.testing.assert_allclose(ident.x_coeffs, full.x_coeffs, rtol=1e-8)
        np.testing.assert_allclose(ident.y_coeffs, full.y_coeffs, rtol=1e-8)


def test_noise_study_two_percent_two_degrees(deepthi, ecc_only):
    """Gaussian noise, std 2 % on amplitude and 2 deg on phase, seeds 0..19."""
    study = noise_study(deepthi, truth=ecc_only, levels=((0.01, 1.0), (0.02, 2.0), (0.05, 5.0)),
                        seeds=range(20))
    r1, r2, r5 = study.rows
    assert r2.norm_error_mean < 0.10
    # the error grows with the noise
    assert r1.norm_error_mean < r2.norm_error_mean < r5.norm_error_mean
    assert r1.coeff_error_mean < r2.coeff_error_mean < r5.coeff_error_mean
    csv_lines = study.to_csv().splitlines()
    assert all(len(line.split(",")) == len(csv_lines[0].split(",")) for line in csv_lines)
    assert "norm_error_mean_pct" in csv_lines[0] and "bow_norm_error_mean_pct" in csv_lines[0]


def test_noise_is_seeded(deepthi, ecc_only):
    clean = synthetic_phasors(deepthi, ecc_only, [100.0])
    a = add_noise(clean, amplitude=0.02, phase_deg=2.0, rng=np.random.default_rng(5))
    b = add_noise(clean, amplitude=0.02, phase_deg=2.0, rng=np.random.default_rng(5))
    c = add_noise(clean, amplitude=0.02, phase_deg=2.0, rng=np.random.default_rng(6))
    assert a.readings == b.readings and a.readings != c.readings


def test_joint_identification_recovers_bow_and_eccentricity(deepthi, truth):
    data = synthetic_phasors(deepthi, truth, [20.0, 100.0])
    joint = identify(deepthi, data, slow_roll_speed_hz=20.0, method="joint")
    assert coefficient_error(joint, truth) < 1e-7
    assert abs(bow_error(joint, truth, deepthi.rotor.length)) < 1e-7
    np.testing.assert_allclose(joint.bow_x_coeffs, truth.bow_x, rtol=0, atol=1e-10)
    np.testing.assert_allclose(joint.bow_y_coeffs, truth.bow_y, rtol=0, atol=1e-10)
    assert joint.speeds_hz == (20.0, 100.0) and joint.rank == 12


def test_subtraction_is_biased_by_bow_and_joint_is_not(deepthi, truth):
    data = synthetic_phasors(deepthi, truth, [20.0, 100.0])
    sub = identify(deepthi, data, slow_roll_speed_hz=20.0, method="subtract")
    joint = identify(deepthi, data, slow_roll_speed_hz=20.0, method="joint")
    length = deepthi.rotor.length
    bias = abs(norm_error(sub, truth, length))
    assert bias > 0.10                       # measured: about 26 %
    assert abs(norm_error(joint, truth, length)) < 1e-7
    assert coefficient_error(sub, truth) > 100 * coefficient_error(joint, truth)


def test_joint_with_noise_within_ten_percent_for_a_true_slow_roll(deepthi, truth):
    """2 % / 2 deg noise, seeds 0..19.  With slow roll below the rigid-body criticals (5 Hz)
    both the eccentricity and the bow are within 10 %."""
    study = noise_study(deepthi, truth=truth, slow_roll_hz=5.0, levels=((0.02, 2.0),),
                        seeds=range(20), methods=("subtract", "joint"))
    sub, joint = study.rows
    assert joint.norm_error_mean < 0.10
    assert joint.bow_error_mean < 0.10
    assert sub.norm_error_mean > joint.norm_error_mean


def test_joint_with_noise_at_the_papers_speeds(deepthi, truth):
    """At the paper's 20 Hz (above both rigid-body criticals) the bow's response is mostly
    rigid-body motion and the bow is harder to see: the eccentricity stays within 10 % (rows
    weighted by 1/|reading|, the weights for noise proportional to amplitude), the bow's
    Norm error is larger (about 20 %) and stacking more speeds reduces it."""
    one = noise_study(deepthi, truth=truth, slow_roll_hz=20.0, levels=((0.02, 2.0),),
                      seeds=range(20), methods=("subtract", "joint"), weighting="relative")
    sub, joint = one.rows
    assert joint.norm_error_mean < 0.10
    assert sub.norm_error_mean > 2 * joint.norm_error_mean
    more = noise_study(deepthi, truth=truth, slow_roll_hz=20.0, levels=((0.02, 2.0),),
                       speeds_hz=(40.0, 60.0, 80.0, 100.0), seeds=range(20),
                       methods=("joint",), weighting="relative").rows[0]
    assert more.bow_error_mean < joint.bow_error_mean
    assert more.norm_error_mean < 0.10


def test_several_speeds_stack_into_one_solve(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [60.0, 80.0, 100.0])
    ident = identify(deepthi, data)
    assert ident.speeds_hz == (60.0, 80.0, 100.0) and ident.n_rows == 60
    np.testing.assert_allclose(ident.x_coeffs, ecc_only.ecc_x, rtol=1e-8)
    only = identify(deepthi, data, speeds_hz=[80.0])
    assert only.speeds_hz == (80.0,)


def test_disc_unbalance_unknowns(deepthi, ecc_only):
    disc = PointUnbalance(12, 4e-5, math.radians(200.0))
    exc = Excitation(ecc_x=ecc_only.ecc_x, ecc_y=ecc_only.ecc_y, points=(disc,))
    data = synthetic_phasors(deepthi, exc, [60.0, 100.0])
    ident = identify(deepthi, data, disc_nodes=(12,))
    (got,) = ident.disc_unbalances
    assert got.node == 12
    assert got.mass_radius == pytest.approx(disc.mass_radius, rel=1e-7)
    assert math.degrees(got.angle) % 360 == pytest.approx(200.0, abs=1e-5)
    np.testing.assert_allclose(ident.x_coeffs, ecc_only.ecc_x, rtol=1e-7)


def test_tikhonov_shrinks_the_solution_and_is_reported(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [100.0])
    plain = identify(deepthi, data)
    reg = identify(deepthi, data, tikhonov=1e-2)
    assert reg.tikhonov == 1e-2 and plain.tikhonov == 0.0
    assert reg.norm < plain.norm
    assert reg.residual > plain.residual


def test_ill_conditioned_problem_warns(deepthi):
    rng = np.random.default_rng(1)
    exc = Excitation(ecc_x=tuple(rng.normal(size=6) * 1e-4), ecc_y=tuple(rng.normal(size=6) * 1e-4))
    data = synthetic_phasors(deepthi, exc, [100.0])
    with pytest.warns(IllConditionedWarning) as caught:
        ident = identify(deepthi, data, degree=5)
    # 5 probes give 5 complex equations at one speed: 6 complex unknowns cannot be separated
    messages = " ".join(str(w.message) for w in caught)
    assert "condition number" in messages and "rank deficient" in messages
    assert not ident.well_conditioned and ident.rank < 12


def test_json_round_trip(deepthi, truth):
    data = synthetic_phasors(deepthi, truth, [20.0, 100.0])
    ident = identify(deepthi, data, slow_roll_speed_hz=20.0, method="joint")
    d = json.loads(ident.to_json())
    for key in ("degree", "x_coeffs", "y_coeffs", "norm_x_m", "norm_y_m", "norm_m",
                "condition_number", "residual"):
        assert key in d
    back = Identification.from_dict(d)
    assert back.x_coeffs == ident.x_coeffs and back.bow_y_coeffs == ident.bow_y_coeffs
    assert back.slow_roll is not None
    assert back.slow_roll_amplitude(7) == pytest.approx(ident.slow_roll_amplitude(7))
    assert back.norm == pytest.approx(ident.norm)
    assert ident.to_csv().splitlines()[0] == "power,x_m,y_m,bow_x_m,bow_y_m"


# ------------------------------------------------------------------ bad input
def test_fewer_measurements_than_unknowns(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [100.0], nodes=(1, 7), directions=("x",))
    with pytest.raises(IdentificationError, match="fewer measurements than unknowns"):
        identify(deepthi, data, degree=3)


def test_node_without_probe(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [100.0], nodes=(1, 4, 5, 7, 9, 12))
    with pytest.raises(IdentificationError, match="node 5: the model .* has no probe"):
        identify(deepthi, data)


def test_node_outside_the_rotor(deepthi):
    data = PhasorSet.from_readings([MeasuredPhasor(20, "x", 100.0, 1e-5, 0.0)])
    with pytest.raises(IdentificationError, match=r"node 20: expected a node of the rotor"):
        identify(deepthi, data)


def test_missing_probe(deepthi, ecc_only):
    data = _drop(synthetic_phasors(deepthi, ecc_only, [100.0]), 4, "y")
    with pytest.raises(IdentificationError, match="node 4: missing probe y"):
        identify(deepthi, data)


def test_missing_probe_at_one_speed(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [60.0, 100.0])
    data = PhasorSet.from_readings([r for r in data.readings
                                    if not (r.node == 9 and r.speed_hz == 60.0)])
    with pytest.raises(IdentificationError, match="missing probe: node 9 x at 60 Hz"):
        identify(deepthi, data)


def test_repeated_probe(deepthi):
    r = MeasuredPhasor(1, "x", 100.0, 1e-5, 10.0)
    with pytest.raises(PhasorFileError, match="repeats"):
        PhasorSet.from_readings([r, r])


def test_unknown_speed_and_bad_options(deepthi, ecc_only):
    data = synthetic_phasors(deepthi, ecc_only, [100.0])
    with pytest.raises(PhasorFileError, match="speed_hz: expected one of"):
        identify(deepthi, data, speeds_hz=[50.0])
    with pytest.raises(IdentificationError, match="speed: expected a speed > 0"):
        identify(deepthi, data, speeds_hz=[0.0])
    with pytest.raises(IdentificationError, match="method"):
        identify(deepthi, data, method="guess")
    with pytest.raises(IdentificationError, match="degree"):
        identify(deepthi, data, degree=-1)
    with pytest.raises(IdentificationError, match="bow_degree"):
        identify(deepthi, data, method="joint", bow_degree=1)
    with pytest.raises(IdentificationError, match="disc_nodes"):
        identify(deepthi, data, disc_nodes=(0,))
    with pytest.raises(IdentificationError, match="single_probe"):
        identify(deepthi, data, single_probe="elliptic")
    with pytest.raises(IdentificationError, match="slow-roll speed"):
        identify(deepthi, data, slow_roll_speed_hz=100.0)
