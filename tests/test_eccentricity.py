"""Distributed eccentricity: local-global maps (eq. 11-20), element force integrals (eq. 21-28),
the paper's matrices and the Norm (eq. 32), against closed forms."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from scipy.integrate import quad

from rotorfe.eccentricity import (MAX_DEGREE, check_degree, eccentricity_force_matrices,
                                  element_force_matrix, element_global_map, element_local_map,
                                  evaluate, local_coefficients, node_conditions, norm,
                                  paper_matrices, shape_moments)
from rotorfe.exceptions import ForcingError

# Plane shape functions (paper §3.1.2) as polynomials in xi, times powers of l:
# N_k = l^p_k * sum c_j xi^j.
_SHAPES = {1: (0, (1, 0, -3, 2)), 2: (1, (0, 1, -2, 1)), 3: (0, (0, 0, 3, -2)),
           4: (1, (0, 0, -1, 1))}


def closed_moment(k: int, i: int) -> Fraction:
    """Int_0^1 N_k(xi) xi^i dxi / l^p_k, exactly."""
    _, c = _SHAPES[k]
    return sum(Fraction(cj, j + i + 1) for j, cj in enumerate(c))


@pytest.mark.parametrize("length", [0.018, 0.147, 1.0, 2.5])
def test_shape_moments_equal_closed_forms(length):
    mom = shape_moments(length, MAX_DEGREE)
    for k in range(1, 5):
        p, _ = _SHAPES[k]
        for i in range(MAX_DEGREE + 1):
            exact = float(closed_moment(k, i)) * length ** (p + 1)
            assert mom[k - 1, i] == pytest.approx(exact, rel=1e-12, abs=1e-15 * length**2)


def test_shape_moments_match_the_values_printed_in_eq_24():
    # eq. 24, columns a3, a2, a1, a0: rows N1, N2, N3, N4 (the paper's matrix without mu).
    l = 0.147
    mom = shape_moments(l, 3)[:, ::-1]
    printed = np.array([[l / 28, l / 15, 3 * l / 20, l / 2],
                        [l**2 / 105, l**2 / 60, l**2 / 30, l**2 / 12],
                        [3 * l / 14, 4 * l / 15, 7 * l / 20, l / 2],
                        [-l**2 / 42, -l**2 / 30, -l**2 / 20, -l**2 / 12]])
    np.testing.assert_allclose(mom, printed, rtol=1e-12)


@pytest.mark.parametrize("degree", range(0, 6))
def test_node_conditions_count_m_plus_one(degree):
    k1, k2 = node_conditions(degree)
    assert (k1 + 1) + (k2 + 1) == degree + 1
    if degree % 2:
        assert k1 == k2 == (degree - 1) // 2
    else:
        assert (k1, k2) == (degree // 2, degree // 2 - 1)


@pytest.mark.parametrize("degree", range(0, 6))
def test_global_curve_reproduces_itself_on_every_element(deepthi, degree):
    rng = np.random.default_rng(degree)
    coeffs = rng.normal(size=degree + 1) * 1e-4
    z = deepthi.node_positions
    xi = np.linspace(0.0, 1.0, 7)
    for e, el in enumerate(deepthi.rotor.elements):
        a = local_coefficients(z[e], el.length, coeffs)
        local = np.polynomial.polynomial.polyval(xi, a)
        glob = evaluate(coeffs, z[e] + xi * el.length)
        scale = np.abs(coeffs).sum()
        np.testing.assert_allclose(local, glob, rtol=0, atol=1e-12 * scale)


def test_cubic_local_coefficients_are_eq_13(deepthi):
    # eq. 13: a0 = X(l1), a1 = l X'(l1), a2 = -3X1 - 2l X1' + 3X2 - l X2',
    # a3 = 2X1 + l X1' - 2X2 + l X2'
    c = np.array([-0.00042, 0.00516, -0.01076, 0.00568])
    dc = np.polynomial.polynomial.polyder(c)
    z = deepthi.node_positions
    for e, el in enumerate(deepthi.rotor.elements):
        l, z1, z2 = el.length, z[e], z[e + 1]
        x1, x2 = evaluate(c, z1), evaluate(c, z2)
        d1, d2 = evaluate(dc, z1), evaluate(dc, z2)
        expected = [x1, l * d1, -3 * x1 - 2 * l * d1 + 3 * x2 - l * d2,
                    2 * x1 + l * d1 - 2 * x2 + l * d2]
        np.testing.assert_allclose(local_coefficients(z1, l, c), expected, rtol=1e-12,
                                   atol=1e-16)


def test_local_map_inverts_the_nodal_conditions():
    for degree in range(0, 6):
        sl = element_local_map(0.141, degree)
        sg = element_global_map(0.3, 0.441, degree)
        assert sl.shape == (degree + 1, degree + 1)
        assert sg.shape == (degree + 1, degree + 1)
        # a local curve equal to the global one: Sl SL must be invertible
        assert abs(np.linalg.det(sl @ sg)) > 0


def test_element_force_matrix_equals_direct_integration(deepthi):
    c = np.array([3e-4, -2e-3, 4e-3, -1.5e-3])
    z = deepthi.node_positions
    for e in (0, 3, 5, 10):
        el = deepthi.rotor.elements[e]
        l = el.length
        f = element_force_matrix(el, z[e], 3) @ c
        shapes = [lambda x: 1 - 3 * x**2 + 2 * x**3, lambda x: l * (x - 2 * x**2 + x**3),
                  lambda x: 3 * x**2 - 2 * x**3, lambda x: l * (-x**2 + x**3)]
        for k, n in enumerate(shapes):
            ref = el.mass_per_length * l * quad(
                lambda x: n(x) * evaluate(c, z[e] + x * l), 0, 1, epsabs=0, epsrel=1e-13)[0]
            assert f[k] == pytest.approx(ref, rel=1e-12, abs=1e-18)


@pytest.mark.parametrize("degree", [0, 1, 3, 5])
def test_assembled_force_has_the_resultant_and_moment_of_the_load(deepthi, degree):
    """Consistent loads reproduce the virtual work of rigid motions exactly:
    sum F_u = Int mu X dz and sum (z F_u + M_theta_y) = Int mu z X dz (stepped mu)."""
    rng = np.random.default_rng(10 + degree)
    a = rng.normal(size=degree + 1) * 1e-4
    b = rng.normal(size=degree + 1) * 1e-4
    ex, ey = eccentricity_force_matrices(deepthi, degree)
    f = ex @ a + ey @ b
    z = deepthi.node_positions
    P = np.polynomial.polynomial
    rx = ry = mx = my = 0.0
    for e, el in enumerate(deepthi.rotor.elements):
        for coeffs, acc in ((a, "x"), (b, "y")):
            ia = P.polyint(coeffs)
            iza = P.polyint(P.polymul([0, 1], coeffs))
            r = el.mass_per_length * (P.polyval(z[e + 1], ia) - P.polyval(z[e], ia))
            m = el.mass_per_length * (P.polyval(z[e + 1], iza) - P.polyval(z[e], iza))
            if acc == "x":
                rx, mx = rx + r, mx + m
            else:
                ry, my = ry + r, my + m
    assert f[0::4].sum() == pytest.approx(rx, rel=1e-12)
    assert f[1::4].sum() == pytest.approx(ry, rel=1e-12)
    # x-z plane: u = z, theta_y = 1;  y-z plane: v = z, theta_x = -1
    assert (z @ f[0::4] + f[3::4].sum()) == pytest.approx(mx, rel=1e-12)
    assert (z @ f[1::4] - f[2::4].sum()) == pytest.approx(my, rel=1e-12)


def test_constant_eccentricity_force_is_eccentricity_times_shaft_mass(deepthi):
    ex, ey = eccentricity_force_matrices(deepthi, 0)
    e = 2e-5
    assert ex[0::4, 0].sum() * e == pytest.approx(e * deepthi.rotor.shaft_mass, rel=1e-12)
    assert np.all(ex[1::4] == 0) and np.all(ey[0::4] == 0)


def test_paper_matrices_assemble_to_the_same_force(deepthi):
    f, sl, sg = paper_matrices(deepthi, 3)
    n = len(deepthi.rotor.elements)
    assert f.shape == (deepthi.ndof, 2 * n * 4)
    assert sl.shape == (2 * n * 4, 2 * n * 4) and sg.shape == (2 * n * 4, 8)
    a = np.array([-0.00042, 0.00516, -0.01076, 0.00568])
    b = np.array([-0.00136, 0.01909, -0.04028, 0.02085])
    um = np.concatenate([a[::-1], b[::-1]])          # the paper's [A3..A0, B3..B0]
    ex, ey = eccentricity_force_matrices(deepthi, 3)
    np.testing.assert_allclose(f @ sl @ sg @ um, ex @ a + ey @ b, rtol=1e-12,
                               atol=1e-12 * np.abs(ex @ a).max())


def test_norm_closed_forms():
    assert norm([3e-4], 1.198) == pytest.approx(3e-4 * np.sqrt(1.198), rel=1e-14)
    assert norm([0.0, 1.0], 2.0) == pytest.approx(np.sqrt(8.0 / 3.0), rel=1e-14)
    # (1 + z)^2 integrates to ((1+L)^3 - 1)/3
    assert norm([1.0, 1.0], 0.5) == pytest.approx(np.sqrt((1.5**3 - 1) / 3), rel=1e-14)
    c = [-0.00042, 0.00516, -0.01076, 0.00568]
    ref = np.sqrt(quad(lambda z: evaluate(c, z) ** 2, 0, 1.198, epsrel=1e-13)[0])
    assert norm(c, 1.198) == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize("bad", [-1, MAX_DEGREE + 1, 2.5, True, "3"])
def test_bad_degree_is_refused(bad):
    with pytest.raises(ForcingError, match="degree"):
        check_degree(bad)
