"""SVD least squares with column scaling, rank truncation and optional Tikhonov filtering.

The columns of the identification matrix carry different units (``A_3`` in m/m^3 beside
``A_0`` in m, bow and disc unknowns in other units), so the matrix is solved with columns
scaled to unit 2-norm (``S D^-1``, D = diag of column norms).  Both condition numbers are
reported: that of the matrix as it stands (the paper's "condition number of the reduced
matrix S", which depends on the units of the unknowns) and that of the scaled one, which
measures how well the probes separate the unknowns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LstsqSolution:
    """Result of :func:`solve`.

    Attributes
    ----------
    x : numpy.ndarray
        Solution in the original unknowns.
    singular_values : numpy.ndarray
        Of the matrix as given, decreasing.
    singular_values_scaled : numpy.ndarray
        Of the column-scaled matrix, decreasing.
    condition_number, condition_number_scaled : float
        sigma_max / sigma_min of each (inf when rank deficient).
    rank : int
        Numerical rank of the scaled matrix at ``rcond``.
    residual : float
        ``||A x - b||`` (unit of b).
    relative_residual : float
        ``||A x - b|| / ||b||`` (-).
    tikhonov : float
        Regularisation parameter relative to the largest scaled singular value (0 if none).
    rcond : float
        Relative threshold below which singular values count as zero.
    """

    x: np.ndarray
    singular_values: np.ndarray
    singular_values_scaled: np.ndarray
    condition_number: float
    condition_number_scaled: float
    rank: int
    residual: float
    relative_residual: float
    tikhonov: float
    rcond: float


def _cond(s: np.ndarray) -> float:
    return float(s[0] / s[-1]) if s.size and s[-1] > 0 else float("inf")


def solve(a: np.ndarray, b: np.ndarray, *, tikhonov: float | None = None,
          rcond: float | None = None) -> LstsqSolution:
    """Least-squares solution of ``a x = b`` (real, overdetermined or square).

    Parameters
    ----------
    a : numpy.ndarray
        (n_rows, n_unknowns).
    b : numpy.ndarray
        (n_rows,).
    tikhonov : float, optional
        lambda / sigma_max of the scaled matrix: minimises
        ``||a x - b||^2 + lambda^2 ||D x||^2`` (D the column norms).
    rcond : float, optional
        Relative singular-value cut-off; default ``max(shape) * eps``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    norms = np.linalg.norm(a, axis=0)
    d = np.where(norms > 0, norms, 1.0)
    a_s = a / d
    u, s, vt = np.linalg.svd(a_s, full_matrices=False)
    s_raw = np.linalg.svd(a, compute_uv=False)
    if rcond is None:
        rcond = max(a.shape) * np.finfo(float).eps
    keep = s > rcond * (s[0] if s.size else 0.0)
    rank = int(keep.sum())
    beta = u.T @ b
    lam = 0.0 if not tikhonov else float(tikhonov) * float(s[0])
    filt = np.zeros_like(s)
    filt[keep] = s[keep] / (s[keep] ** 2 + lam**2)
    y = vt.T @ (filt * beta)
    x = y / d
    r = a @ x - b
    nb = float(np.linalg.norm(b))
    return LstsqSolution(
        x=x, singular_values=s_raw, singular_values_scaled=s,
        condition_number=_cond(s_raw), condition_number_scaled=_cond(s), rank=rank,
        residual=float(np.linalg.norm(r)),
        relative_residual=float(np.linalg.norm(r) / nb) if nb > 0 else 0.0,
        tikhonov=float(tikhonov or 0.0), rcond=float(rcond))
