"""Complex modes, Campbell diagram and critical speeds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from .assembly import RotorSystem
from .dofs import every
from .exceptions import SpeedGridError
from .whirl import whirl_components
from .jsonio import dumps
from .units import TWO_PI


@dataclass(frozen=True)
class Modes:
    """Damped modes at one speed, sorted by frequency.

    Attributes
    ----------
    speed : float
        (rad/s).
    eigenvalues : numpy.ndarray
        lambda = sigma + i w_d (1/s), Im > 0.
    frequency_hz : numpy.ndarray
        Damped natural frequency w_d / 2 pi (Hz).
    damping_ratio : numpy.ndarray
        -sigma / |lambda| (-).
    whirl : numpy.ndarray of str
        ``"forward"``, ``"backward"`` or ``"mixed"`` (relative to the rotation direction).
    shapes : numpy.ndarray
        (ndof, n_modes) complex displacement shapes, unit max translation.
    shaft_energy_fraction : numpy.ndarray
        Share of the strain energy stored in the shaft rather than the bearings (-): near 0
        for rigid-body modes on soft supports, near 1 for bending modes.
    """

    speed: float
    eigenvalues: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    whirl: np.ndarray
    shapes: np.ndarray
    shaft_energy_fraction: np.ndarray

    @property
    def natural_frequency_hz(self) -> np.ndarray:
        """Undamped-equivalent natural frequency |lambda| / 2 pi (Hz)."""
        return np.abs(self.eigenvalues) / TWO_PI

    def to_json(self) -> str:
        return dumps({"speed_hz": self.speed / TWO_PI, "modes": [
            {"frequency_hz": float(f), "damping_ratio": float(z), "whirl": str(w)}
            for f, z, w in zip(self.frequency_hz, self.damping_ratio, self.whirl)]}, indent=None)


def classify_whirl(shapes: np.ndarray, speed: float = 1.0, tol: float = 1e-3):
    """Whirl direction of mode shapes: forward, backward or mixed.

    Parameters
    ----------
    shapes : numpy.ndarray
        (ndof,) or (ndof, n_modes) complex shapes.
    speed : float
        Rotor speed (rad/s); its sign sets what "forward" means.
    tol : float
        Nodes whose orbit is below ``tol`` of the mode's largest are ignored.

    Returns
    -------
    str or numpy.ndarray of str
    """
    single = shapes.ndim == 1
    v = shapes[:, None] if single else shapes
    w = whirl_components(v[every("u")], v[every("v")])
    fwd, bwd = (w.backward, w.forward) if speed < 0 else (w.forward, w.backward)
    size = fwd + bwd
    keep = size > tol * size.max(axis=0, keepdims=True)
    f = fwd > bwd
    all_f = np.all(f | ~keep, axis=0)
    no_f = ~np.any(f & keep, axis=0)
    out = np.where(all_f, "forward", np.where(no_f, "backward", "mixed"))
    return str(out[0]) if single else out


def _circular_pairs(lam, vec, rtol: float = 1e-6):
    """Degenerate pairs (equal eigenvalues within ``rtol``, e.g. at standstill on isotropic
    supports, or a symmetric rotor without gyroscopic coupling) as their backward and forward
    circular whirl, in that order.  Any combination of the two is a mode; the solver returns
    an arbitrary (often planar) one, whose whirl label means nothing.  In place."""
    j = 0
    while j < lam.size - 1:
        if abs(lam[j + 1] - lam[j]) > rtol * abs(lam[j]):
            j += 1
            continue
        pair = vec[:, j:j + 2].copy()
        u, v = pair[every("u")], pair[every("v")]
        # forward: U + iV, backward: U - iV (rotorfe.whirl); cancel the other part
        for k, cancel in ((j, u + 1j * v), (j + 1, u - 1j * v)):
            c = np.linalg.svd(cancel)[2][-1].conj()
            vec[:, k] = pair @ c
        j += 2


# Above this many DOFs, a request for the lowest few modes uses the sparse shift-invert
# eigensolver (below it the dense QR algorithm on the whole state matrix is faster).
SPARSE_MIN_DOF = 160
METHODS = ("auto", "dense", "sparse")


def modes(system: RotorSystem, speed: float = 0.0, *, n_modes: int | None = None,
          method: str = "auto") -> Modes:
    """Damped complex modes at a speed.

    Parameters
    ----------
    system : RotorSystem
    speed : float
        Rotor speed W (rad/s).
    n_modes : int, optional
        Keep the lowest ``n_modes`` (default: all oscillatory modes).
    method : {"auto", "dense", "sparse"}
        ``dense``: every eigenvalue of the 2 ndof state matrix (LAPACK).  ``sparse``: the
        lowest ``n_modes`` by shift-invert Arnoldi about 0 (ARPACK) on the sparse
        factorisation of K; needs ``n_modes``.  ``auto`` (default) takes ``sparse`` when
        ``n_modes`` is given, is at most a quarter of the DOFs and the model has at least
        :data:`SPARSE_MIN_DOF` DOFs.  Shift-invert finds the modes of smallest ``|lambda|``;
        a mode with damping ratio near 1 can therefore rank later than by damped frequency
        (margin: twice the modes asked for plus 8).

    Returns
    -------
    Modes
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    n = system.ndof
    use_sparse = method == "sparse" or (
        method == "auto" and n_modes is not None and n >= SPARSE_MIN_DOF
        and 4 * n_modes <= n)
    if use_sparse:
        if n_modes is None:
            raise ValueError("method 'sparse': give n_modes (the lowest modes to compute)")
        k_shaft, m_sp, g_sp, c_shaft = _sparse_matrices(system)
        kb, cb = _sparse_bearings(system, speed)
        k = k_shaft + kb
        lam, vec = _sparse_eig(k, c_shaft + cb + speed * g_sp, m_sp, n_modes)
    else:
        k = system.K(speed)
        lam, vec = _dense_eig(system, k, system.C(speed) + speed * system.G)
    order = np.argsort(lam.imag)
    if n_modes is not None:
        order = order[:n_modes]
    lam = lam[order]
    vec = vec[:, order]
    _circular_pairs(lam, vec)
    # Normalise: largest translation 1 and real.
    trans = np.vstack([vec[every("u")], vec[every("v")]])
    imax = np.abs(trans).argmax(axis=0)
    peak = trans[imax, np.arange(trans.shape[1])]
    vec = vec / peak
    whirl = classify_whirl(vec, speed)
    k_shaft = _sparse_matrices(system)[0] if use_sparse else system.K_shaft
    e_shaft = np.real(np.sum(vec.conj() * (k_shaft @ vec), axis=0))
    e_brg = np.real(np.sum(vec.conj() * ((k - k_shaft) @ vec), axis=0))
    frac = e_shaft / np.where(e_shaft + e_brg > 0, e_shaft + e_brg, 1.0)
    return Modes(speed=float(speed), eigenvalues=lam, frequency_hz=lam.imag / TWO_PI,
                 damping_ratio=-lam.real / np.abs(lam), whirl=whirl, shapes=vec,
                 shaft_energy_fraction=frac)


def _oscillatory(lam, vec, n):
    scale = np.abs(lam).max() if lam.size else 1.0
    osc = lam.imag > 1e-9 * scale
    return lam[osc], vec[:n, osc]


def _dense_eig(system, k, c):
    """Every eigenpair of the first-order form ``[[0, I], [-M^-1 K, -M^-1 C]]``."""
    n = system.ndof
    minv_k = scipy.linalg.cho_solve(_mass_factor(system), np.hstack([k, c]))
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv_k[:, :n]
    a[n:, n:] = -minv_k[:, n:]
    lam, vec = scipy.linalg.eig(a, check_finite=False, overwrite_a=True)
    return _oscillatory(lam, vec, n)


def _sparse_eig(k, c, m_sp, n_modes):
    """Lowest eigenpairs by shift-invert about 0 of the pencil ``A z = lambda B z``.

    ``A = [[0, I], [-K, -C]]``, ``B = diag(I, M)``, ``z = [q; q']``.  ARPACK iterates with
    ``T = A^-1 B`` (eigenvalues ``1 / lambda``, largest first); ``A^-1`` needs only the sparse
    LU of K: ``A [x1; x2] = [b1; b2]`` gives ``x2 = b1``, ``x1 = -K^-1 (b2 + C b1)``.
    """
    import scipy.sparse
    import scipy.sparse.linalg
    n = k.shape[0]
    lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(k))
    c_sp = scipy.sparse.csr_matrix(c)

    def matvec(x):
        x = np.asarray(x).ravel()
        b1, b2 = x[:n], m_sp @ x[n:]
        return np.concatenate([-lu.solve(b2 + c_sp @ b1), b1])

    op = scipy.sparse.linalg.LinearOperator((2 * n, 2 * n), matvec=matvec, dtype=np.float64)
    n_ask = min(2 * n_modes + 8, 2 * n - 2)
    # a fixed start vector: ARPACK's own is random, so the same call gave modes that differed
    # from run to run in their last digits (residuals 1.3e-10 .. 1.4e-9 of the pencil's scale
    # on a 164-DOF rotor); a seeded one gives the same modes every time
    v0 = np.random.default_rng(0).standard_normal(2 * n)
    while True:
        try:
            mu, z = scipy.sparse.linalg.eigs(op, k=n_ask, which="LM", v0=v0,
                                             ncv=min(2 * n_ask + 20, 2 * n))
        except scipy.sparse.linalg.ArpackNoConvergence as exc:
            # Repeated eigenvalues (isotropic rotor at rest) can stall the last Ritz pair:
            # keep what converged if it is enough, else ask for more.
            mu, z = exc.eigenvalues, exc.eigenvectors
        lam_o, vec_o = _oscillatory(1.0 / mu, z, n)
        if lam_o.size >= n_modes or n_ask >= 2 * n - 2:
            return lam_o, vec_o
        n_ask = min(2 * n_ask, 2 * n - 2)


def _sparse_matrices(system):
    """K_shaft, M, G and the shaft damping as sparse matrices (cached on the system)."""
    cache = getattr(system, "_sparse_cache", None)
    if cache is None:
        import scipy.sparse
        cache = tuple(scipy.sparse.csr_matrix(a) for a in (system.K_shaft, system.M, system.G,
                                                            system.C_shaft))
        system._sparse_cache = cache
    return cache


def _sparse_bearings(system, speed):
    """Bearing stiffness and damping at ``speed`` as sparse matrices (2 x 2 blocks)."""
    import scipy.sparse
    rows, cols, kv, cv = [], [], [], []
    for idx, b in system._bearing_dofs:
        kk, cc = b.coefficients(speed)
        for i in range(2):
            for j in range(2):
                rows.append(idx[i])
                cols.append(idx[j])
                kv.append(kk[i, j])
                cv.append(cc[i, j])
    shape = (system.ndof, system.ndof)
    return (scipy.sparse.csr_matrix((kv, (rows, cols)), shape=shape),
            scipy.sparse.csr_matrix((cv, (rows, cols)), shape=shape))


def _mass_factor(system: RotorSystem):
    fac = getattr(system, "_mass_cho", None)
    if fac is None:
        fac = scipy.linalg.cho_factor(system.M)
        system._mass_cho = fac
    return fac


def check_speed_grid(speeds, *, name: str = "speeds", allow_single: bool = True) -> np.ndarray:
    """Validate a speed grid: non-empty, finite, strictly increasing.

    Raises
    ------
    SpeedGridError
    """
    s = np.atleast_1d(np.asarray(speeds, dtype=float))
    problems = []
    if s.size == 0:
        problems.append(f"{name}: expected at least one speed, got an empty grid")
    elif not np.all(np.isfinite(s)):
        problems.append(f"{name}: expected finite speeds, got {s[~np.isfinite(s)][:3].tolist()}")
    elif s.size > 1 and np.any(np.diff(s) <= 0):
        i = int(np.argmax(np.diff(s) <= 0))
        problems.append(f"{name}: expected strictly increasing speeds, got {s[i]:g} then "
                        f"{s[i + 1]:g} at positions {i} and {i + 1}")
    elif s.size == 1 and not allow_single:
        problems.append(f"{name}: expected at least two speeds, got one")
    if problems:
        raise SpeedGridError("; ".join(problems))
    return s


@dataclass(frozen=True)
class Campbell:
    """Modes tracked over a speed range.

    Attributes
    ----------
    speeds : numpy.ndarray
        (rad/s), shape (n_speeds,).
    frequency_hz, damping_ratio : numpy.ndarray
        Shape (n_speeds, n_modes); column j follows one mode across speeds (MAC tracking).
    whirl : numpy.ndarray of str
        Shape (n_speeds, n_modes).

    The core draws nothing: plot one with :func:`rotorbal.plots.plot_campbell`.
    """

    speeds: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    whirl: np.ndarray

    @property
    def speeds_hz(self) -> np.ndarray:
        return self.speeds / TWO_PI

    def critical_speeds(self, order: float = 1.0) -> list[dict]:
        """Speeds where a tracked mode crosses the ``order`` x speed line.

        Returns
        -------
        list of dict
            ``{"mode": j, "speed_hz": ..., "whirl": ...}`` sorted by speed; ``mode`` counts
            the tracked modes from 1, as the text output and the plots do.
        """
        out = []
        s = self.speeds_hz
        for j in range(self.frequency_hz.shape[1]):
            g = self.frequency_hz[:, j] - order * s
            idx = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0)[0]
            for i in idx:
                if g[i] == g[i + 1]:
                    continue
                t = g[i] / (g[i] - g[i + 1])
                out.append({"mode": j + 1, "speed_hz": float(s[i] + t * (s[i + 1] - s[i])),
                            "whirl": str(self.whirl[i if t < 0.5 else i + 1, j])})
        return sorted(out, key=lambda d: d["speed_hz"])

    def to_json(self) -> str:
        return dumps({"speeds_hz": self.speeds_hz.tolist(),
                           "frequency_hz": self.frequency_hz.tolist(),
                           "damping_ratio": self.damping_ratio.tolist(),
                           "whirl": self.whirl.tolist(),
                           "critical_speeds_1x": self.critical_speeds()}, indent=None)


def campbell(system: RotorSystem, speeds, *, n_modes: int = 8) -> Campbell:
    """Track the lowest ``n_modes`` modes over ``speeds`` (rad/s) by modal assurance criterion."""
    s = check_speed_grid(speeds)
    n_track = n_modes
    freqs = np.empty((s.size, n_track))
    damp = np.empty_like(freqs)
    whirl = np.empty((s.size, n_track), dtype=object)
    prev = None
    for i, w in enumerate(s):
        m = modes(system, w, n_modes=n_track + 4)
        shapes = m.shapes
        if prev is None:
            sel = np.arange(n_track)
        else:
            mac = np.abs(prev.conj().T @ shapes) ** 2 / np.outer(
                np.real(np.sum(prev.conj() * prev, 0)), np.real(np.sum(shapes.conj() * shapes, 0)))
            # Assignment maximising the summed MAC (shape similarity only; no frequency term).
            row, col = linear_sum_assignment(-mac)
            sel = col[np.argsort(row)]
        freqs[i] = m.frequency_hz[sel]
        damp[i] = m.damping_ratio[sel]
        whirl[i] = m.whirl[sel]
        prev = shapes[:, sel]
    return Campbell(speeds=s, frequency_hz=freqs, damping_ratio=damp, whirl=whirl.astype(str))
