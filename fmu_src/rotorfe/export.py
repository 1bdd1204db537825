"""Model data file for the C time step (``fmu_src/step``): rotorfe stays the only source.

:func:`export_model` writes everything the C step needs to advance a rotor: the full-model
matrices (the C step solves the full-model synchronous response itself, lazily on a speed
grid), the reduced basis of the transient part, the bearings, probes and *unit load shapes*
(eccentricity and bow per polynomial coefficient), from which the C step forms the load
vectors at ``rs_init`` from its runtime parameters (eccentricity and bow coefficients, point
unbalances at any node, force and base-motion inputs).  Options that change matrices (cutoff
frequency, shaft damping ratio, the model) are export options.

File format (little-endian, version 1)::

    magic   8 bytes  b"RSMODEL1"
    n       uint32   number of arrays
    n times:
        name_len uint32, name (ASCII, name_len bytes)
        kind     uint8   ord('f') float64 or ord('i') int64
        ndim     uint8   0..3
        pad      uint16  0
        dims     ndim x uint64
        data     prod(dims) values, row-major (C order)

Arrays (``nd`` DOFs = 4 per node, ``r`` reduced modes, ``nb`` bearings, ``np`` probes)::

    counts      int   [nd, n_nodes, np, nb, r, n_unbalance]
    options     float [cutoff_hz (Hz, the number used), speed_step (rad/s),
                       propagator_speed_step (rad/s), max_speed (rad/s), shaft_damping_ratio]
    M, K_shaft, C_shaft, G, Ka      (nd, nd)  mass, shaft stiffness (no bearings), shaft
                                              damping, gyroscopic, spin-acceleration stiffness
    bearing_node int (nb)   1-based;  bearing_K, bearing_C (nb, 2, 2) N/m, N s/m
    probe_node   int (np)   1-based
    phi          (nd, r)    undamped non-rotating modes below the cutoff, mass-normalised
    omega        (r)        their natural frequencies (rad/s)
    window_speed (nw)       critical speeds (rad/s) of resonances the speed tables cannot
                            resolve: within 20 table spacings of +-these the C step uses the
                            reduced model's 1X response with a static high-mode correction
    table_poles  (npole, 2) complex critical speeds p (re, im; rad/s) of the reduced model
                            (the roots of det(Kr - W^2 + i W (Cr + W Gr)) in W) with
                            |Im p| <= 0.5 |Re p|, resolved by the table grid (|Im p| >=
                            2 speed_step), |Re p| <= 1.1 max_speed, a pair closer than half
                            its |Im p| kept once: the C step interpolates the speed tables
                            near them as (W - p)^k times each block
                            (see complex_critical_speeds)
    ecc_x_f0, ecc_x_f90, ecc_y_f0, ecc_y_f90   (6, nd)  force per unit W^2 of the unit
                 eccentricity coefficient z^i in x (resp. y), f0 and f90 as in rotorfe.forcing
    bow_x_b0, bow_x_b90, bow_y_b0, bow_y_b90   (6, nd)  nodal bow of the unit coefficient z^i

Point unbalances need no shapes: a mass-radius ``me`` at angle ``a`` at node n gives
``f0 = me (cos a, sin a)`` and ``f90 = me (-sin a, cos a)`` at the node's (u, v).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
import os
import struct
import tempfile
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from .assembly import RotorSystem
from .exceptions import ExportError
from .eccentricity import eccentricity_force_matrices
from .dofs import translation_dofs
from .forcing import Excitation, bow_shape
from .model import Damping, Rotor

MAGIC = b"RSMODEL1"
N_POLY = 6          # polynomial coefficients z^0..z^5 (RS_N_POLY in rotorstep.h)
TWO_PI = 2.0 * math.pi
AUTO = "auto"                 # cutoff_hz: follow the model (choose_cutoff)
DEFAULT_CUTOFF_HZ = 3000.0    # the automatic cutoff's lowest value
MAX_AUTO_CUTOFF_HZ = 30000.0  # ... and its highest
HIGH_MODE_SHARE = 2e-3        # the accuracy bound of the step (0.2 % of a channel's peak)


def _system(system_or_model, shaft_damping_ratio: float) -> RotorSystem:
    if isinstance(system_or_model, RotorSystem):
        rotor = system_or_model.rotor
        if not shaft_damping_ratio:
            return system_or_model
    elif isinstance(system_or_model, Rotor):
        rotor = system_or_model
    else:
        from .loader import load_model
        rotor = load_model(system_or_model)
    if shaft_damping_ratio:
        rotor = dataclasses.replace(rotor, damping=Damping(modal_ratio=shaft_damping_ratio))
    return RotorSystem(rotor)


def _modes_below(system: RotorSystem, f_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Undamped non-rotating modes, mass-normalised, in increasing frequency: every mode
    below ``f_hz`` and at least one above it when the model has one.

    Returns ``(w2, phi)``: squared natural frequencies (rad^2/s^2) and shapes (ndof, k).
    """
    k0 = system.K(0.0)
    k0 = 0.5 * (k0 + k0.T)
    m = system.M
    wc2 = (TWO_PI * f_hz) ** 2
    n = k0.shape[0]
    if n <= 200:
        return scipy.linalg.eigh(k0, m)
    # shift-invert Lanczos about 0 on the sparse (banded) matrices, enlarging the number
    # of modes until one lies above f_hz
    ks, ms = scipy.sparse.csc_matrix(k0), scipy.sparse.csc_matrix(m)
    k = 16
    while True:
        k = min(k, n - 2)
        w2, phi = scipy.sparse.linalg.eigsh(ks, k=k, M=ms, sigma=0.0, which="LM")
        order = np.argsort(w2)
        w2, phi = w2[order], phi[:, order]
        if w2[-1] > wc2 or k >= n - 2:
            break
        k *= 2
    # M-normalise (eigsh returns M-orthonormal vectors already; enforce it)
    phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, m @ phi))[None, :]
    return w2, phi


def reduced_basis(system: RotorSystem, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Mass-normalised undamped non-rotating modes below ``cutoff_hz`` (at least one).

    Returns ``(phi, omega)``: shape (ndof, r) and natural frequencies (rad/s).
    """
    w2, phi = _modes_below(system, cutoff_hz)
    keep = max(int(np.sum(w2 < (TWO_PI * cutoff_hz) ** 2)), 1)
    omega = np.sqrt(np.clip(w2[:keep], 0.0, None))
    return phi[:, :keep], omega


# --------------------------------------------------------------------------- the cutoff
def output_rows(system: RotorSystem) -> tuple[list[int], list[str]]:
    """The displacement rows the step outputs: every probe's and every journal's (u, v).

    Returns ``(dofs, names)`` with names as in the interface (``probe<k>_x``,
    ``bearing<k>_x``, ...).
    """
    dofs, names = [], []
    for kind, items in (("probe", system.rotor.probes), ("bearing", system.rotor.bearings)):
        for k, item in enumerate(items, start=1):
            for axis, d in zip("xy", translation_dofs(item.node)):
                dofs.append(d)
                names.append(f"{kind}{k}_{axis}")
    return dofs, names


def criterion_loads(system: RotorSystem) -> np.ndarray:
    """The loads of the cutoff criterion, columns of shape (ndof, nl): unit x and y forces at
    every bearing node (external forces, base motion through the bearing and the bearing
    dampers act there) and the eccentricity force shape of every unit polynomial
    coefficient in x and in y (the unbalance loads the step forms; per unit W^2)."""
    eye = np.eye(system.ndof)
    cols = [eye[:, d] for b in system.rotor.bearings for d in translation_dofs(b.node)]
    ex, ey = eccentricity_force_matrices(system, N_POLY - 1)   # as in _unit_shapes
    return np.column_stack(cols + list(ex.T) + list(ey.T))


def high_mode_share(system: RotorSystem, phi: np.ndarray, omega: np.ndarray,
                    loads: np.ndarray | None = None, rows=None) -> np.ndarray:
    """Per output row, the share of the static response to ``loads`` that the modes left
    out of ``phi`` carry.

    With the residual flexibility ``R = K^-1 - Phi diag(omega^-2) Phi^T`` (``K`` at rest,
    bearings included), row ``o`` and the load columns ``F``:
    ``|R F|_o / |K^-1 F|_o``, each the Euclidean norm over the load columns.

    Parameters
    ----------
    system : RotorSystem
    phi, omega : numpy.ndarray
        Mass-normalised modes (ndof, r) and their natural frequencies (rad/s).
    loads : numpy.ndarray, optional
        Load columns (ndof, nl); default :func:`criterion_loads`.
    rows : sequence of int, optional
        DOF indices; default the probes' and journals' (:func:`output_rows`).

    Returns
    -------
    numpy.ndarray
        One share per row (0 where the row's static response is 0).
    """
    f = criterion_loads(system) if loads is None else np.asarray(loads, dtype=float)
    if f.ndim == 1:
        f = f[:, None]
    rows = output_rows(system)[0] if rows is None else list(rows)
    k0 = system.K(0.0)
    static = scipy.linalg.solve(0.5 * (k0 + k0.T), f, assume_a="sym")[rows]
    modal = phi[rows] @ ((phi.T @ f) / (omega ** 2)[:, None])
    den = np.linalg.norm(static, axis=1)
    return np.linalg.norm(static - modal, axis=1) / np.where(den > 0, den, 1.0)


@dataclasses.dataclass(frozen=True)
class CutoffChoice:
    """The automatic cutoff (:func:`choose_cutoff`).

    Attributes
    ----------
    cutoff_hz : float
        The cutoff frequency (Hz); an explicit ``cutoff_hz`` of this value gives the same
        modes.
    n_modes : int
        Modes below it.
    share : float
        Largest share (:func:`high_mode_share`) over the output rows at this cutoff.
    row : str
        The output row where it occurs.
    met : bool
        Whether ``share <= tol``.
    """

    cutoff_hz: float
    n_modes: int
    share: float
    row: str
    met: bool


def _between(lo: float, hi: float) -> float:
    """A cutoff strictly between two natural frequencies (Hz): their geometric mean, rounded
    to 3 significant digits when that stays strictly between."""
    c = math.sqrt(lo * hi)
    r = float(f"{c:.3g}")
    return r if lo * (1 + 1e-9) < r < hi * (1 - 1e-9) else c


def choose_cutoff(system_or_model, *, min_hz: float = DEFAULT_CUTOFF_HZ,
                  max_hz: float = MAX_AUTO_CUTOFF_HZ,
                  tol: float = HIGH_MODE_SHARE) -> CutoffChoice:
    """The lowest cutoff, at least ``min_hz``, at which the modes above it carry at most
    ``tol`` of the static response of every output row (probes and journals) to the bearing-
    node and unbalance loads (:func:`high_mode_share`, :func:`criterion_loads`).

    Why this share: the step takes the static part of the modes above the cutoff exactly for
    the external, base-motion and sweep loads; what truncation loses is their part of the
    response to the transient's own damping and gyroscopic forces, which act mostly through
    the bearing dampers, at the bearing nodes.  That part is this share of the rows'
    response to such forces, so a share within the step's accuracy bound (0.2 %) keeps it
    within the bound as long as those forces are no larger than the loads that drive the
    channel.  Candidate cutoffs lie between consecutive distinct natural frequencies (so a
    doublet is kept whole).

    When no cutoff below ``max_hz`` meets ``tol`` (e.g. journals on near-rigid supports,
    whose static response lives in bearing modes far above), the cutoff is the lowest whose
    share is at most twice the share with every mode below ``max_hz`` (modes that do not
    reduce it are not worth their cost), with a RuntimeWarning.

    Parameters
    ----------
    system_or_model : RotorSystem, Rotor or str
    min_hz, max_hz : float
        Range of the cutoff (Hz).
    tol : float
        Largest share of the modes above the cutoff.

    Returns
    -------
    CutoffChoice
    """
    system = _system(system_or_model, 0.0)
    names = output_rows(system)[1]
    loads = criterion_loads(system)
    w2, phi = _modes_below(system, min_hz)
    omega = np.sqrt(np.clip(w2, 0.0, None))

    def share(n):
        s = high_mode_share(system, phi[:, :n], omega[:n], loads)
        return float(s.max()), names[int(np.argmax(s))]

    n0 = max(int(np.sum(omega < TWO_PI * min_hz)), 1)
    s0, row0 = share(n0)
    if s0 <= tol:       # the usual case: one share, no modes beyond min_hz needed
        return CutoffChoice(float(min_hz), n0, s0, row0, True)
    w2, phi = _modes_below(system, max_hz)
    omega = np.sqrt(np.clip(w2, 0.0, None))
    freq = omega / TWO_PI
    tried = [(float(min_hz), n0, s0, row0)]
    for n in range(n0 + 1, freq.size + 1):
        if freq[n - 1] >= max_hz:
            break
        if n < freq.size and freq[n] - freq[n - 1] <= 1e-6 * freq[n]:
            continue            # inside a doublet
        upper = freq[n] if n < freq.size else 2.0 * freq[n - 1]
        cut = min(_between(freq[n - 1], upper), float(max_hz))
        tried.append((cut, n) + share(n))
        if tried[-1][2] <= tol:
            return CutoffChoice(*tried[-1], True)
    best, best_row = tried[-1][2:]
    cut, n, s, row = next(t for t in tried if t[2] <= 2.0 * best)
    warnings.warn(f"{system.rotor.name}: no cutoff below {max_hz:g} Hz leaves the modes above "
                  f"it at most {tol:g} of the static response of every output row (with every "
                  f"mode below {max_hz:g} Hz they carry {best:.3g} at {best_row}); using "
                  f"cutoff_hz={cut:g} ({n} modes, {s:.3g} at {row}): that channel's transient "
                  "may be off by up to that share; pass cutoff_hz explicitly to choose",
                  RuntimeWarning, stacklevel=2)
    return CutoffChoice(cut, n, s, row, False)


def resolve_cutoff(system_or_model, cutoff_hz) -> float:
    """The cutoff frequency (Hz) an export uses: ``"auto"`` -> :func:`choose_cutoff`, a
    number > 0 as given.

    Raises
    ------
    ExportError
        Neither ``"auto"`` nor a finite number > 0.
    """
    if cutoff_problem(cutoff_hz):
        raise ExportError(cutoff_problem(cutoff_hz))
    if isinstance(cutoff_hz, str):
        return choose_cutoff(system_or_model).cutoff_hz
    return float(cutoff_hz)


def cutoff_problem(cutoff_hz) -> str | None:
    """What is wrong with a ``cutoff_hz`` option (None: ``"auto"`` or a finite number > 0)."""
    if isinstance(cutoff_hz, str) and cutoff_hz == AUTO:
        return None
    if isinstance(cutoff_hz, (int, float)) and not isinstance(cutoff_hz, bool) and (
            math.isfinite(cutoff_hz) and cutoff_hz > 0):
        return None
    return f"cutoff_hz: expected {AUTO!r} or a finite number > 0, got {cutoff_hz!r}"


def _reduced_matrices(system: RotorSystem, phi: np.ndarray):
    """Kr, Cr, Gr of the mass-normalised basis phi (the reduced mass is the identity)."""
    return (phi.T @ system.K(0.0) @ phi, phi.T @ system.C(0.0) @ phi,
            phi.T @ system.G @ phi)


def resonance_half_width(system: RotorSystem, phi: np.ndarray, max_speed: float,
                         n_speeds: int = 9) -> float:
    """Smallest half-power half-width |Re(lambda)| (rad/s) of the reduced model's poles whose
    frequency is below ``max_speed``, over speeds 0..max_speed (inf when none).

    A synchronous resonance at such a pole is a peak of width ~2 |Re(lambda)| in speed: the
    speed tables must resolve it.
    """
    r = phi.shape[1]
    kr, cr, gr = _reduced_matrices(system, phi)
    best = math.inf
    for w in np.linspace(0.0, max_speed, n_speeds):
        a = np.block([[np.zeros((r, r)), np.eye(r)], [-kr, -(cr + w * gr)]])
        lam = np.linalg.eigvals(a)
        sel = (np.abs(lam.imag) > 0) & (np.abs(lam.imag) < max_speed * 1.05)
        if np.any(sel):
            best = min(best, float(np.min(np.abs(lam.real[sel]))))
    return best


def complex_critical_speeds(system: RotorSystem, phi: np.ndarray, max_speed: float,
                            speed_step: float) -> np.ndarray:
    """The reduced model's complex critical speeds the C step factors out of its speed tables.

    The synchronous response ``D(W)^-1 f`` of the reduced model, ``D(W) = Kr + W (i Cr) +
    W^2 (i Gr - I)``, is singular at the roots ``p`` of ``det D(W)``: the eigenvalues of the
    quadratic pencil in ``W``.  Kept: those near the real axis (``|Im p| <= 0.5 |Re p|``),
    near which a cubic Hermite of the response converges slowly, that the table grid
    resolves (``|Im p| >= 2 speed_step``; narrower ones are windows, see
    :func:`unresolved_critical_speeds`), with ``|Re p| <= 1.1 max_speed``.  Of two poles
    closer than half the imaginary part of either (the near-degenerate x/y pair of a mode on
    isotropic bearings, split a little by gyroscopics) one is kept: the unbalance response has
    a simple pole there, and factoring it twice would amplify the interpolation error.

    Returns
    -------
    numpy.ndarray
        Shape (npole, 2): real and imaginary parts (rad/s), sorted by real part.
    """
    r = phi.shape[1]
    kr, cr, gr = _reduced_matrices(system, phi)
    z, eye = np.zeros((r, r)), np.eye(r)
    # linearised pencil: [0 I; -Kr -iCr] v = W [I 0; 0 iGr - I] v
    lam = scipy.linalg.eigvals(np.block([[z, eye], [-kr, -1j * cr]]),
                               np.block([[eye, z], [z, 1j * gr - eye]]))
    lam = lam[np.isfinite(lam)]
    keep = ((np.abs(lam.imag) <= 0.5 * np.abs(lam.real))
            & (np.abs(lam.imag) >= 2.0 * speed_step)
            & (np.abs(lam.real) <= 1.1 * max_speed))
    kept: list[complex] = []
    for p in np.sort_complex(lam[keep]):
        if not any(abs(p - q) < 0.5 * min(abs(p.imag), abs(q.imag)) for q in kept):
            kept.append(complex(p))
    lam = np.array(kept, dtype=complex)
    return np.column_stack([lam.real, lam.imag]).reshape(-1, 2)


def unresolved_critical_speeds(system: RotorSystem, phi: np.ndarray, max_speed: float,
                               width: float) -> np.ndarray:
    """Synchronous crossing speeds (rad/s, > 0) of the reduced model's poles narrower than
    ``width`` (half-power half-width |Re(lambda)|), below ``max_speed``.

    Found per pole by the fixed point W = Im(lambda(W)) of the pole branch (gyroscopic
    stiffening moves it with speed).
    """
    r = phi.shape[1]
    kr, cr, gr = _reduced_matrices(system, phi)

    def poles(w):
        return np.linalg.eigvals(np.block([[np.zeros((r, r)), np.eye(r)],
                                           [-kr, -(cr + w * gr)]]))

    def upper(w):   # poles of positive frequency, in increasing frequency
        p = poles(w)
        p = p[p.imag > 0]
        return p[np.argsort(p.imag)]

    found = []
    lam0 = upper(0.0)
    for k in np.nonzero((np.abs(lam0.real) < width) & (lam0.imag < 1.2 * max_speed))[0]:
        # branch k (k-th frequency; a forward/backward pair splits with speed)
        w = float(lam0[k].imag)
        for _ in range(50):
            w_new = float(upper(w)[k].imag)
            if abs(w_new - w) < 1e-10 * w:
                break
            w = w_new
        if w < max_speed and not any(abs(w - f) < 1e-6 * w for f in found):
            found.append(w)
    return np.array(sorted(found))


def _unit_shapes(system: RotorSystem) -> dict[str, np.ndarray]:
    """Force (per W^2) and bow shapes of each unit polynomial coefficient (rotorfe.forcing
    conventions: f0 = ex a + ey b, f90 = -ex b + ey a)."""
    ex, ey = eccentricity_force_matrices(system, N_POLY - 1)
    out = {"ecc_x_f0": ex.T.copy(), "ecc_x_f90": ey.T.copy(),
           "ecc_y_f0": ey.T.copy(), "ecc_y_f90": -ex.T}
    n = system.ndof
    for k in ("bow_x_b0", "bow_x_b90", "bow_y_b0", "bow_y_b90"):
        out[k] = np.zeros((N_POLY, n))
    for i in range(N_POLY):
        unit = tuple(1.0 if j == i else 0.0 for j in range(i + 1))
        out["bow_x_b0"][i], out["bow_x_b90"][i] = bow_shape(system, Excitation(bow_x=unit))
        out["bow_y_b0"][i], out["bow_y_b90"][i] = bow_shape(system, Excitation(bow_y=unit))
    return out


def model_arrays(system_or_model, *, cutoff_hz: float | str = AUTO,
                 shaft_damping_ratio: float = 0.0, n_unbalance: int = 6,
                 speed_step: float | None = None, propagator_speed_step: float = 5.0,
                 max_speed: float = TWO_PI * 500.0,
                 table_poles: bool = True) -> dict[str, np.ndarray]:
    """The named arrays :func:`export_model` writes (see the module docstring).

    Raises
    ------
    ExportError
        Listing every bad option, or a model the C step cannot take (speed-dependent
        bearings).
    """
    problems = []
    if cutoff_problem(cutoff_hz):
        problems.append(cutoff_problem(cutoff_hz))
    for name, value in (("speed_step", 1.0 if speed_step is None else speed_step),
                        ("propagator_speed_step", propagator_speed_step),
                        ("max_speed", max_speed)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            problems.append(f"{name}: expected a finite number > 0, got {value!r}")
    if not (isinstance(shaft_damping_ratio, (int, float)) and 0.0 <= shaft_damping_ratio < 1.0):
        problems.append(f"shaft_damping_ratio: expected a number in [0, 1), got "
                        f"{shaft_damping_ratio!r}")
    if isinstance(n_unbalance, bool) or not isinstance(n_unbalance, int) or not (
            0 <= n_unbalance <= 64):
        problems.append(f"n_unbalance: expected an integer in 0..64, got {n_unbalance!r}")
    if not isinstance(table_poles, bool):
        problems.append(f"table_poles: expected True or False, got {table_poles!r}")
    if problems:
        raise ExportError("; ".join(problems))
    system = _system(system_or_model, float(shaft_damping_ratio))
    rotor = system.rotor
    dep = [b.name or str(b.node) for b in rotor.bearings if b.speed_dependent]
    if dep:
        nodes = [b.node for b in rotor.bearings if b.speed_dependent]
        raise ExportError(f"bearings {dep} (nodes {nodes}): speed-dependent bearing tables "
                          "(speed_hz with coefficient lists) are not supported by the C step; "
                          "expected constant coefficients (modal, campbell, response, identify "
                          "and correct take such rotors)")
    cutoff_hz = resolve_cutoff(system, cutoff_hz)
    phi, omega = reduced_basis(system, cutoff_hz)
    half_width = resonance_half_width(system, phi, max_speed)
    if speed_step is None:
        # a quarter of the narrowest resonance half-width, at most 0.625 rad/s, at least
        # 0.25 rad/s (memory of the lazily built tables)
        speed_step = max(min(0.625, 0.25 * half_width), 0.25)
    windows = unresolved_critical_speeds(system, phi, max_speed, 2.0 * speed_step)
    if half_width < 2.0 * speed_step:
        warnings.warn(f"{rotor.name}: a resonance below max_speed has a half-power half-width "
                      f"of {half_width:.3g} rad/s, narrower than 2 x speed_step = "
                      f"{2 * speed_step:.3g} rad/s: the C step treats the speeds within "
                      f"20 x speed_step of its critical speeds {np.round(windows, 3).tolist()} "
                      "rad/s with the reduced model's own 1X response (steady state there "
                      "not the full model's)", RuntimeWarning, stacklevel=3)
    arrays = {
        "counts": np.array([system.ndof, rotor.n_nodes, len(rotor.probes), len(rotor.bearings),
                            phi.shape[1], n_unbalance], dtype=np.int64),
        "options": np.array([cutoff_hz, speed_step, propagator_speed_step, max_speed,
                             shaft_damping_ratio], dtype=float),
        "M": system.M, "K_shaft": system.K_shaft, "C_shaft": system.C_shaft,
        "G": system.G, "Ka": system.Ka,
        "bearing_node": np.array([b.node for b in rotor.bearings], dtype=np.int64),
        "bearing_K": np.array([b.stiffness for b in rotor.bearings], dtype=float).reshape(-1, 2, 2),
        "bearing_C": np.array([b.damping for b in rotor.bearings], dtype=float).reshape(-1, 2, 2),
        "probe_node": np.array([p.node for p in rotor.probes], dtype=np.int64),
        "phi": phi, "omega": omega,
        "window_speed": np.asarray(windows, dtype=float).reshape(-1),
        "table_poles": (complex_critical_speeds(system, phi, max_speed, speed_step)
                        if table_poles else np.zeros((0, 2))),
    }
    arrays.update(_unit_shapes(system))
    return arrays


def encode(arrays: dict[str, np.ndarray]) -> bytes:
    """The file bytes of named arrays (format in the module docstring)."""
    parts = [MAGIC, struct.pack("<I", len(arrays))]
    for name, value in arrays.items():
        a = np.asarray(value)
        if a.dtype.kind in "iub":
            kind, a = b"i", a.astype("<i8")
        else:
            kind, a = b"f", a.astype("<f8")
        if a.ndim > 3:
            raise ExportError(f"{name}: expected at most 3 dimensions, got {a.ndim}")
        raw = name.encode("ascii")
        parts.append(struct.pack("<I", len(raw)) + raw + kind + struct.pack("<BH", a.ndim, 0))
        parts.append(struct.pack(f"<{a.ndim}Q", *a.shape))
        parts.append(np.ascontiguousarray(a).tobytes())
    return b"".join(parts)


def decode(data: bytes) -> dict[str, np.ndarray]:
    """Named arrays from file bytes (the inverse of :func:`encode`)."""
    if data[:8] != MAGIC:
        raise ExportError(f"magic: expected {MAGIC!r}, got {data[:8]!r}")
    (n,), pos = struct.unpack_from("<I", data, 8), 12
    out = {}
    for _ in range(n):
        (ln,) = struct.unpack_from("<I", data, pos)
        name = data[pos + 4:pos + 4 + ln].decode("ascii")
        pos += 4 + ln
        kind, ndim, _pad = struct.unpack_from("<cBH", data, pos)
        pos += 4
        dims = struct.unpack_from(f"<{ndim}Q", data, pos)
        pos += 8 * ndim
        dt = np.dtype("<i8" if kind == b"i" else "<f8")
        count = int(np.prod(dims)) if ndim else 1
        out[name] = np.frombuffer(data, dt, count, pos).reshape(dims).copy()
        pos += count * 8
    return out


def export_model(system_or_model, path, *, cutoff_hz: float | str = AUTO,
                 shaft_damping_ratio: float = 0.0, n_unbalance: int = 6,
                 speed_step: float | None = None, propagator_speed_step: float = 5.0,
                 max_speed: float = TWO_PI * 500.0, table_poles: bool = True) -> Path:
    """Write the model data file of the C time step.

    Parameters
    ----------
    system_or_model : RotorSystem, Rotor or str
        The rotor (a model name or TOML path is loaded with :func:`rotorfe.load_model`).
    path : path-like
        File to write (atomically: a complete file or none).
    cutoff_hz : float or "auto"
        Undamped non-rotating modes below this frequency (Hz) carry the transient; the
        others respond quasi-statically.  ``"auto"`` (default): :func:`choose_cutoff`, at
        least 3 kHz, raised until the modes above carry at most 0.2 % of the static
        response of every probe and journal row to the bearing-node and unbalance loads
        (a RuntimeWarning when no cutoff below 30 kHz does).  The file's ``options``
        hold the number used.
    shaft_damping_ratio : float
        Modal damping ratio of the free-free shaft modes; 0 keeps the model's damping.
    n_unbalance : int
        Point-unbalance parameter slots.
    speed_step : float, optional
        Grid spacing of the full-model synchronous-response table (rad/s; cubic Hermite
        with exact speed derivatives between grid points).  Default: a quarter of the
        narrowest resonance half-width below ``max_speed`` (:func:`resonance_half_width`),
        at most 0.625 rad/s.
    propagator_speed_step : float
        Grid spacing of the transient propagators (rad/s; linear interpolation).
    max_speed : float
        Largest |speed| the step accepts (rad/s).
    table_poles : bool
        Write the complex critical speeds (:func:`complex_critical_speeds`) by which the C step
        factors its speed tables near lightly damped criticals (fewer table entries, the same
        midpoint checks); False: the plain cubic Hermite everywhere.

    Returns
    -------
    pathlib.Path
    """
    data = encode(model_arrays(system_or_model, cutoff_hz=cutoff_hz,
                               shaft_damping_ratio=shaft_damping_ratio,
                               n_unbalance=n_unbalance, speed_step=speed_step,
                               propagator_speed_step=propagator_speed_step,
                               max_speed=max_speed, table_poles=table_poles))
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
