"""Finite-element matrices of the shaft element (Nelson & McVaugh 1976; Timoshenko option).

Element DOFs are ``[u1, v1, theta_x1, theta_y1, u2, v2, theta_x2, theta_y2]``.  Each bending
plane is a beam with DOFs ``[w1, psi1, w2, psi2]``: in the x-z plane ``w = u``, ``psi =
theta_y``; in the y-z plane ``w = v``, ``psi = -theta_x``.  This is the pairing of the
paper's shape-function matrix (``u = N1 u1 + N2 theta_y1 + ...``, ``v = N1 v1 - N2 theta_x1
+ ...``).  Matrices are integrated exactly by Gauss-Legendre quadrature of the shape
functions, so Euler-Bernoulli and Timoshenko share one code path.
"""

from __future__ import annotations

import numpy as np

from .model import ShaftElement

# Gauss-Legendre points on [0, 1]; 6 points integrate polynomials up to degree 11 exactly.
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(6)
GAUSS_XI = 0.5 * (_GAUSS_X + 1.0)
GAUSS_WEIGHTS = 0.5 * _GAUSS_W

# Plane -> element DOF maps (index, sign).
X_PLANE = (np.array([0, 3, 4, 7]), np.array([1.0, 1.0, 1.0, 1.0]))
Y_PLANE = (np.array([1, 2, 5, 6]), np.array([1.0, -1.0, 1.0, -1.0]))


def _plane_matrix(plane) -> np.ndarray:
    idx, sign = plane
    t = np.zeros((4, 8))
    t[np.arange(4), idx] = sign
    return t


TX = _plane_matrix(X_PLANE)
TY = _plane_matrix(Y_PLANE)


def shear_parameter(element: ShaftElement, timoshenko: bool) -> float:
    """phi = 12 E I / (kappa G A l^2) (-); 0 for Euler-Bernoulli."""
    if not timoshenko:
        return 0.0
    e = element
    kappa = e.shear_factor()
    return 12.0 * e.material.youngs_modulus * e.second_moment / (
        kappa * e.material.shear_modulus * e.area * e.length**2)


def shape_functions(xi, length: float, phi: float = 0.0):
    """Plane shape functions and their s-derivatives at ``xi = s / l``.

    Parameters
    ----------
    xi : array_like
        Local coordinates in [0, 1].
    length : float
        Element length l (m).
    phi : float
        Shear parameter (0 gives Euler-Bernoulli, where ``N1..N4`` are the paper's).

    Returns
    -------
    nw, dnw, npsi, dnpsi : numpy.ndarray
        Each of shape ``(len(xi), 4)``: translation ``w = nw @ [w1, psi1, w2, psi2]``, its
        derivative dw/ds (1/m units), rotation ``psi`` and dpsi/ds.
    """
    x = np.atleast_1d(np.asarray(xi, dtype=float))
    l = length
    d = 1.0 + phi
    one = np.ones_like(x)
    nw = np.stack([1 - 3 * x**2 + 2 * x**3 + phi * (1 - x),
                   l * (x - 2 * x**2 + x**3 + 0.5 * phi * (x - x**2)),
                   3 * x**2 - 2 * x**3 + phi * x,
                   l * (-x**2 + x**3 + 0.5 * phi * (-x + x**2))], -1) / d
    dnw = np.stack([(-6 * x + 6 * x**2 - phi * one) / l,
                    1 - 4 * x + 3 * x**2 + 0.5 * phi * (1 - 2 * x),
                    (6 * x - 6 * x**2 + phi * one) / l,
                    -2 * x + 3 * x**2 + 0.5 * phi * (-1 + 2 * x)], -1) / d
    npsi = np.stack([6 * (-x + x**2) / l,
                     1 - 4 * x + 3 * x**2 + phi * (1 - x),
                     6 * (x - x**2) / l,
                     -2 * x + 3 * x**2 + phi * x], -1) / d
    dnpsi = np.stack([6 * (-1 + 2 * x) / l**2,
                      (-4 + 6 * x - phi * one) / l,
                      6 * (1 - 2 * x) / l**2,
                      (-2 + 6 * x + phi * one) / l], -1) / d
    return nw, dnw, npsi, dnpsi


def element_matrices(element: ShaftElement, timoshenko: bool = False):
    """Mass, stiffness and spin-acceleration matrices of one shaft element.

    Parameters
    ----------
    element : ShaftElement
    timoshenko : bool
        Include shear deformation.

    Returns
    -------
    m : numpy.ndarray
        (8, 8) mass (kg, kg m, kg m^2): translational plus rotary inertia.
    k : numpy.ndarray
        (8, 8) bending (and shear) stiffness (N/m, N, N m).
    ka : numpy.ndarray
        (8, 8) ``Ka = Int rho Ip theta_x^T theta_y ds``; the gyroscopic matrix is
        ``G = Ka - Ka^T`` and ``dW/dt Ka`` is the stiffness a changing speed adds.
    """
    e = element
    l = e.length
    phi = shear_parameter(e, timoshenko)
    nw, dnw, npsi, dnpsi = shape_functions(GAUSS_XI, l, phi)
    w = GAUSS_WEIGHTS * l
    rho = e.material.density
    ei = e.material.youngs_modulus * e.second_moment
    mt = rho * e.area * np.einsum("g,gi,gj->ij", w, nw, nw)
    mr = rho * e.second_moment * np.einsum("g,gi,gj->ij", w, npsi, npsi)
    kb = ei * np.einsum("g,gi,gj->ij", w, dnpsi, dnpsi)
    if phi:
        kga = e.shear_factor() * e.material.shear_modulus * e.area
        gam = dnw - npsi
        kb = kb + kga * np.einsum("g,gi,gj->ij", w, gam, gam)
    mp = mt + mr
    m = TX.T @ mp @ TX + TY.T @ mp @ TY
    k = TX.T @ kb @ TX + TY.T @ kb @ TY
    # theta_x(s) = -npsi @ TY q, theta_y(s) = npsi @ TX q; rho * Ip_area = 2 rho I.
    ka = -2.0 * rho * e.second_moment * TY.T @ np.einsum("g,gi,gj->ij", w, npsi, npsi) @ TX
    return m, k, ka


def disc_matrices(mass: float, polar: float, diametral: float):
    """(4, 4) mass and Ka matrices of a rigid disc at one node (Ka[theta_x, theta_y] = Ip)."""
    m = np.diag([mass, mass, diametral, diametral])
    ka = np.zeros((4, 4))
    ka[2, 3] = polar
    return m, ka
