"""Distributed unbalance as polynomial eccentricity (paper §3.1, after Yang & Lin).

The global eccentricity is ``X(z) = sum_i A_i z^i``, ``Y(z) = sum_i B_i z^i`` (m per m^i),
with z along the axis from node 1 (m).  Coefficient vectors here are in ASCENDING powers
``[A_0, A_1, ..., A_m]``; the paper orders them descending (``Um = [A_m..A_0, B_m..B_0]``),
and :func:`paper_matrices` gives its matrices in its own order.

Each element carries a local curve ``x(xi) = sum a_i xi^i`` matched to the global curve
at its nodes (eq. 11-20): for odd m, value and derivatives up to ``(m-1)/2`` at both nodes;
for even m, up to ``m/2`` at the first node and ``m/2 - 1`` at the second.  Either way the
local curve of a degree-m global curve is that curve itself, re-expanded on the element.
The consistent nodal forces (eq. 21-28) integrate the shape functions against the local
curve with the element's mass per unit length, exactly (Gauss-Legendre).
"""

from __future__ import annotations

from math import factorial

import numpy as np

from .assembly import RotorSystem
from .elements import TX, TY, shape_functions, shear_parameter
from .exceptions import ForcingError

MAX_DEGREE = 9


def check_degree(degree) -> int:
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not (
            0 <= degree <= MAX_DEGREE):
        raise ForcingError(f"degree: expected an integer in 0..{MAX_DEGREE}, got {degree!r}")
    return int(degree)


def node_conditions(degree: int) -> tuple[int, int]:
    """Highest derivative order matched at the first and second node of an element."""
    m = check_degree(degree)
    if m % 2:
        k = (m - 1) // 2
        return k, k
    return m // 2, m // 2 - 1


def _derivative_row(z: float, order: int, degree: int) -> np.ndarray:
    """Row r with ``r @ [A_0..A_m] = d^order/dz^order X(z)``."""
    row = np.zeros(degree + 1)
    for i in range(order, degree + 1):
        row[i] = factorial(i) / factorial(i - order) * z ** (i - order)
    return row


def element_global_map(z1: float, z2: float, degree: int) -> np.ndarray:
    """``S_L^e`` (eq. 17-18): global coefficients -> nodal values and derivatives.

    Rows: ``X(z1), X'(z1), ..., X^(k1)(z1), X(z2), ..., X^(k2)(z2)``; columns ascending A_i.
    """
    k1, k2 = node_conditions(degree)
    rows = [_derivative_row(z1, r, degree) for r in range(k1 + 1)]
    rows += [_derivative_row(z2, r, degree) for r in range(k2 + 1)]
    return np.array(rows)


def element_local_map(length: float, degree: int) -> np.ndarray:
    """``S_l^e`` (eq. 13-14): nodal values and derivatives -> local coefficients a_0..a_m.

    The inverse of the matrix of eq. 11-12 (which, as printed, is not the inverse of eq. 13).
    """
    k1, k2 = node_conditions(degree)
    h = []
    for xi, kmax in ((0.0, k1), (1.0, k2)):
        for r in range(kmax + 1):
            # d^r/dz^r x(xi) = l^-r sum_i a_i i!/(i-r)! xi^(i-r)
            h.append(_derivative_row(xi, r, degree) / length**r)
    return np.linalg.inv(np.array(h))


def local_coefficients(z1: float, length: float, global_coeffs) -> np.ndarray:
    """Local coefficients a_0..a_m of one element from global A_0..A_m (eq. 20)."""
    a = np.asarray(global_coeffs, dtype=float)
    m = a.size - 1
    return element_local_map(length, m) @ element_global_map(z1, z1 + length, m) @ a


def shape_moments(length: float, degree: int, phi: float = 0.0) -> np.ndarray:
    """``Int_0^l N_k(s) xi^i ds`` for k = 1..4, i = 0..m: shape (4, m+1) (eq. 24-25)."""
    npts = (degree + 3) // 2 + 2
    x, wts = np.polynomial.legendre.leggauss(npts)
    xi = 0.5 * (x + 1.0)
    wts = 0.5 * wts * length
    nw = shape_functions(xi, length, phi)[0]
    powers = xi[:, None] ** np.arange(degree + 1)[None, :]
    return np.einsum("g,gk,gi->ki", wts, nw, powers)


def element_force_matrix(element, z1: float, degree: int, timoshenko: bool = False):
    """Plane nodal forces of an element per global coefficient: shape (4, m+1).

    ``f_plane = mu * Int N^T x(xi) ds = (mu * moments @ Sl @ SL) @ A`` (eq. 21-27,
    with the factor mu that the paper's eq. 24-25 drop).
    """
    phi = shear_parameter(element, timoshenko)
    mom = shape_moments(element.length, degree, phi)
    sl = element_local_map(element.length, degree)
    sg = element_global_map(z1, z1 + element.length, degree)
    return element.mass_per_length * mom @ sl @ sg


def eccentricity_force_matrices(system: RotorSystem, degree: int):
    """Assembled nodal-force matrices of the two eccentricity planes (eq. 28).

    Parameters
    ----------
    system : RotorSystem
    degree : int
        Polynomial degree m.

    Returns
    -------
    ex, ey : numpy.ndarray
        Shape (ndof, m+1).  The force (N, N m) of the eccentricity field ``(X, Y)`` frozen at
        rotor angle 0, per unit speed squared, is ``ex @ A + ey @ B``.  The synchronous force
        phasor at speed w is ``w^2 (ex - i ey) @ (A + i B)`` (see :mod:`rotorfe.forcing`).
    """
    m = check_degree(degree)
    rotor = system.rotor
    z = rotor.node_positions
    ex = np.zeros((system.ndof, m + 1))
    ey = np.zeros_like(ex)
    for e, el in enumerate(rotor.elements):
        fp = element_force_matrix(el, z[e], m, rotor.timoshenko)
        s = slice(4 * e, 4 * e + 8)
        ex[s] += TX.T @ fp
        ey[s] += TY.T @ fp
    return ex, ey


def paper_matrices(system: RotorSystem, degree: int = 3):
    """The paper's F, Sl and SL (eq. 15, 19, 28) in its ordering, for exposition and tests.

    Returns
    -------
    f : numpy.ndarray
        (ndof, 2n(m+1)): nodal force per unit speed squared from the local coefficients
        ``um = [a_m1..a_01, b_m1..b_01, ..., a_mn..a_0n, b_mn..b_0n]``.
    sl : numpy.ndarray
        (2n(m+1), 2n(m+1)): nodal values/derivatives -> local coefficients.
    sg : numpy.ndarray
        (2n(m+1), 2(m+1)): global ``Um = [A_m..A_0, B_m..B_0]`` -> nodal values/derivatives.
    """
    m = check_degree(degree)
    rotor = system.rotor
    z = rotor.node_positions
    n = len(rotor.elements)
    p = m + 1
    rev = np.arange(m, -1, -1)  # descending order of the paper
    f = np.zeros((system.ndof, 2 * n * p))
    sl = np.zeros((2 * n * p, 2 * n * p))
    sg = np.zeros((2 * n * p, 2 * p))
    for e, el in enumerate(rotor.elements):
        phi = shear_parameter(el, rotor.timoshenko)
        mom = el.mass_per_length * shape_moments(el.length, m, phi)[:, rev]
        sle = element_local_map(el.length, m)[rev]
        sge = element_global_map(z[e], z[e] + el.length, m)[:, rev]
        dofs = slice(4 * e, 4 * e + 8)
        for plane, t in ((0, TX), (1, TY)):
            r = slice((2 * e + plane) * p, (2 * e + plane + 1) * p)
            f[dofs, r] += t.T @ mom
            sl[r, r] = sle
            sg[r, plane * p:(plane + 1) * p] = sge
    return f, sl, sg


def norm(coeffs, length: float) -> float:
    """Norm of an eccentricity polynomial, ``sqrt(Int_0^L X(z)^2 dz)`` (eq. 32) (m m^0.5)."""
    c = np.asarray(coeffs, dtype=float)
    sq = np.polynomial.polynomial.polymul(c, c)
    integ = np.polynomial.polynomial.polyint(sq)
    return float(np.sqrt(max(np.polynomial.polynomial.polyval(length, integ), 0.0)))


def evaluate(coeffs, z) -> np.ndarray:
    """X(z) from ascending coefficients (m)."""
    return np.polynomial.polynomial.polyval(np.asarray(z, dtype=float),
                                            np.asarray(coeffs, dtype=float))
