"""Forcing: point unbalance, distributed eccentricity and bow; harmonic and time forms; the
angle and phase conventions; slow-roll response of a bow."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorfe.exceptions import ForcingError
from rotorfe.forcing import Excitation, PointUnbalance, bow_shape, forcing_vectors
from rotorfe.harmonic import harmonic_response
from rotorfe.phasor import from_amp_lag, to_amp_lag

MIXED = Excitation(ecc_x=(1e-5, -2e-5, 3e-5, -1e-5), ecc_y=(-4e-6, 1e-5, 0.0, 2e-6),
                   bow_x=(0.0, 0.0, 3e-5, -1e-5), bow_y=(1e-5, 0.0, -2e-5),
                   points=(PointUnbalance(12, 2e-5, 1.1), PointUnbalance(4, 5e-6, 4.0)))


def test_time_form_is_the_real_part_of_the_harmonic_form(deepthi):
    fv = forcing_vectors(deepthi, MIXED)
    w = 2 * math.pi * 73.0
    phasor = fv.phasor([w])[0]
    for theta in np.linspace(0.0, 2 * math.pi, 9):
        np.testing.assert_allclose(fv.at(theta, w, 0.0), np.real(phasor * np.exp(1j * theta)),
                                   rtol=1e-12, atol=1e-12 * np.abs(phasor).max())


def test_point_unbalance_force_is_the_inertia_of_the_rotating_mass(deepthi):
    """f = -m r'' for a mass m at radius e, angle a in the rotor frame, rotor angle theta(t)
    with speed W and acceleration W': checks both the W^2 and the W' terms."""
    me, a = 3e-5, 0.7
    fv = forcing_vectors(deepthi, Excitation(points=(PointUnbalance(7, me, a),)))
    i = deepthi.dof(7, "u")
    theta0, w0, acc = 0.4, 150.0, 35.0
    h = 2e-6

    def pos(t):
        th = theta0 + w0 * t + 0.5 * acc * t * t
        return me * np.array([math.cos(th + a), math.sin(th + a)])

    r2 = (pos(h) - 2 * pos(0.0) + pos(-h)) / h**2
    f = fv.at(theta0, w0, acc)
    np.testing.assert_allclose(f[i:i + 2], -r2, rtol=1e-6)


def test_angle_convention_force_lag_is_minus_the_unbalance_angle(deepthi):
    # An unbalance at angle a (with rotation, from the mark) is at fixed angle theta + a, so
    # the x force peaks at theta = -a: its phase lag is (360 - a) deg.
    a = 75.0
    fv = forcing_vectors(deepthi, Excitation(points=(PointUnbalance(1, 1e-4, math.radians(a)),)))
    w = 100.0
    f = fv.phasor([w])[0]
    amp, lag = to_amp_lag(f[deepthi.dof(1, "u")])
    assert amp == pytest.approx(1e-4 * w * w, rel=1e-14)
    assert lag == pytest.approx(360.0 - a, abs=1e-10)
    # the y force lags x by 90 deg (forward rotation)
    assert to_amp_lag(f[deepthi.dof(1, "v")])[1] == pytest.approx((360.0 - a + 90.0) % 360.0)


def test_phasor_helpers_round_trip_and_follow_the_lag_convention():
    s = from_amp_lag(2.0, 30.0)
    # s(t) = A cos(theta - phi): the positive peak is at theta = phi
    th = np.radians(30.0)
    assert np.real(s * np.exp(1j * th)) == pytest.approx(2.0)
    amp, lag = to_amp_lag(s)
    assert (amp, lag) == pytest.approx((2.0, 30.0))
    assert to_amp_lag(from_amp_lag(1.0, 360.0))[1] == pytest.approx(0.0, abs=1e-12)


def test_eccentricity_phasor_is_w2_ex_minus_i_ey_times_a_plus_ib(deepthi):
    from rotorfe.eccentricity import eccentricity_force_matrices
    a = np.array(MIXED.ecc_x)
    b = np.array(MIXED.ecc_y)
    ex, ey = eccentricity_force_matrices(deepthi, 3)
    fv = forcing_vectors(deepthi, Excitation(ecc_x=MIXED.ecc_x, ecc_y=MIXED.ecc_y))
    w = 321.0
    np.testing.assert_allclose(fv.phasor([w])[0], w * w * (ex - 1j * ey) @ (a + 1j * b),
                               rtol=1e-12, atol=1e-15)


def test_bow_force_is_shaft_stiffness_times_bow_and_a_straight_bow_is_free(deepthi):
    fv = forcing_vectors(deepthi, Excitation(bow_x=(1e-4, -3e-4), bow_y=(2e-4, 5e-4)))
    scale = np.abs(deepthi.K_shaft).max() * 1e-4
    assert np.abs(fv.kb0).max() < 1e-9 * scale and np.abs(fv.kb90).max() < 1e-9 * scale
    fv2 = forcing_vectors(deepthi, MIXED)
    np.testing.assert_allclose(fv2.kb0, deepthi.K_shaft @ fv2.b0)
    np.testing.assert_allclose(fv2.kb90, deepthi.K_shaft @ fv2.b90)


def test_bow_shape_values_slopes_and_rotation(deepthi):
    exc = Excitation(bow_x=(1e-5, 2e-5, -3e-5), bow_y=(0.0, -1e-5, 0.0, 4e-5))
    b0, b90 = bow_shape(deepthi, exc)
    z = deepthi.node_positions
    P = np.polynomial.polynomial
    np.testing.assert_allclose(b0[0::4], P.polyval(z, exc.bow_x))
    np.testing.assert_allclose(b0[1::4], P.polyval(z, exc.bow_y))
    np.testing.assert_allclose(b0[3::4], P.polyval(z, P.polyder(exc.bow_x)))   # theta_y = X'
    np.testing.assert_allclose(b0[2::4], -P.polyval(z, P.polyder(exc.bow_y)))  # theta_x = -Y'
    np.testing.assert_allclose(b90[0::4], -b0[1::4])
    np.testing.assert_allclose(b90[1::4], b0[0::4])


def test_slow_roll_response_of_a_bow_is_the_bow_less_its_bearing_line(deepthi):
    # Bow nonzero at the bearings (nodes 1 and 12): q(w -> 0) = bow - line through bearings.
    exc = Excitation(bow_x=(5e-5, -1e-4, 2e-4, -6e-5), bow_y=(-3e-5, 4e-5, 1e-4))
    fv = forcing_vectors(deepthi, exc)
    q = harmonic_response(deepthi, [1e-3], fv)[0]
    z = deepthi.node_positions
    P = np.polynomial.polynomial

    def less_line(coeffs):
        bz = P.polyval(z, coeffs)
        return bz - (bz[0] + (bz[-1] - bz[0]) * z / z[-1])

    x, y = less_line(exc.bow_x), less_line(exc.bow_y)
    # the bow turns with the shaft: u = X cos(wt) - Y sin(wt), v = X sin(wt) + Y cos(wt),
    # i.e. U = X + iY and V = Y - iX
    tol = 1e-7 * np.abs(np.r_[x, y]).max()
    np.testing.assert_allclose(q[0::4], x + 1j * y, rtol=0, atol=tol)
    np.testing.assert_allclose(q[1::4], y - 1j * x, rtol=0, atol=tol)


def test_bow_runout_vectors_are_interpolated_through_the_nodes(deepthi):
    runout = ((1, 0.0, 0.0), (4, 5e-5, -1e-5), (7, 8e-5, 2e-5), (12, 0.0, 0.0))
    b0, _ = bow_shape(deepthi, Excitation(bow_runout=runout))
    for node, x, y in runout:
        assert b0[deepthi.dof(node, "u")] == pytest.approx(x, abs=1e-15)
        assert b0[deepthi.dof(node, "v")] == pytest.approx(y, abs=1e-15)


@pytest.mark.parametrize("exc, match", [
    (Excitation(ecc_x=(1e-5, float("nan"))), r"ecc_x\[1\]"),
    (Excitation(points=(PointUnbalance(13, 1e-5, 0.0),)), r"points\[0\].node"),
    (Excitation(points=(PointUnbalance(2, float("inf"), 0.0),)), "mass_radius"),
    (Excitation(bow_runout=((3, 1e-5, 0.0),)), "two or more"),
    (Excitation(bow_runout=((3, 1e-5, 0.0), (3, 0.0, 0.0))), "twice"),
    (Excitation(bow_y=tuple([1e-6] * 11)), "at most 10"),
])
def test_bad_forcing_is_refused_with_the_field_named(deepthi, exc, match):
    with pytest.raises(ForcingError, match=match):
        forcing_vectors(deepthi, exc)
