"""Forward/backward whirl decomposition (eq. 38-42, derived afresh) and its use in predictions."""

from __future__ import annotations

import numpy as np
import pytest

from rotorfe.forcing import Excitation
from rotorfe.whirl import whirl_components, whirl_from_cos_sin

from rotorbal.balancing import predict


def test_forward_circular_orbit_has_forward_radius_one():
    w = whirl_from_cos_sin(1.0, 0.0, 0.0, 1.0)       # u = cos wt, v = sin wt
    assert w.forward == pytest.approx(1.0)
    assert w.backward == pytest.approx(0.0, abs=1e-15)
    assert w.direction == "forward"


def test_backward_circular_orbit_has_backward_radius_one():
    w = whirl_from_cos_sin(1.0, 0.0, 0.0, -1.0)      # u = cos wt, v = -sin wt
    assert w.forward == pytest.approx(0.0, abs=1e-15)
    assert w.backward == pytest.approx(1.0)
    assert w.direction == "backward"


def test_the_printed_eq_42_fails_the_forward_circular_case():
    # eq. 42 as printed: Ff = 1/2 sqrt((Us + Vc)^2 + (-Uc + Vs)^2)
    uc, us, vc, vs = 1.0, 0.0, 0.0, 1.0
    printed_ff = 0.5 * np.hypot(us + vc, -uc + vs)
    assert printed_ff == pytest.approx(0.0)
    assert whirl_from_cos_sin(uc, us, vc, vs).forward == pytest.approx(1.0)


@pytest.mark.parametrize("a, b, tilt", [(3.0, 1.0, 0.0), (2.0, 0.5, 0.7), (1.0, 1.0, 0.3),
                                        (1.0, 0.0, 1.2), (0.5, -2.0, 2.0)])
def test_ellipse_radii_give_its_semi_axes(a, b, tilt):
    """u + iv = e^{i tilt} (a cos wt + i b sin wt): semi-axes |a| and |b|; forward if
    a b > 0.  Checked against the sampled orbit too."""
    c, s = np.cos(tilt), np.sin(tilt)
    # u = a c cos - b s sin, v = a s cos + b c sin
    w = whirl_from_cos_sin(a * c, -b * s, a * s, b * c)
    assert w.forward == pytest.approx(abs(a + b) / 2)
    assert w.backward == pytest.approx(abs(a - b) / 2)
    assert w.major == pytest.approx(max(abs(a), abs(b)))
    assert w.minor == pytest.approx(min(abs(a), abs(b)))
    t = np.linspace(0, 2 * np.pi, 20001)
    u = a * c * np.cos(t) - b * s * np.sin(t)
    v = a * s * np.cos(t) + b * c * np.sin(t)
    assert np.hypot(u, v).max() == pytest.approx(w.major, rel=1e-6)
    assert np.hypot(u, v).min() == pytest.approx(w.minor, abs=1e-6)


def test_decomposition_reconstructs_the_orbit():
    rng = np.random.default_rng(3)
    uc, us, vc, vs = rng.normal(size=4)
    w = whirl_from_cos_sin(uc, us, vc, vs)
    t = np.linspace(0, 2 * np.pi, 50)
    r = (uc * np.cos(t) + us * np.sin(t)) + 1j * (vc * np.cos(t) + vs * np.sin(t))
    rebuilt = (w.forward * np.exp(1j * (t + w.forward_phase))
               + w.backward * np.exp(-1j * (t - w.backward_phase)))
    np.testing.assert_allclose(rebuilt, r, atol=1e-12)


def test_unbalance_orbits_of_an_isotropic_rotor_are_forward_circular(deepthi):
    p = predict(deepthi, Excitation(ecc_x=(1e-5, 2e-5), ecc_y=(0.0, -1e-5)),
                [50.0, 120.0, 170.0], nodes=(1, 7, 12))
    wc = p.whirl
    assert np.all(wc.backward < 1e-9 * wc.forward)
    np.testing.assert_allclose(p.amplitude, np.abs(p.u), rtol=1e-9)
