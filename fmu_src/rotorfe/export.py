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
    options     float [cutoff_hz, speed_step (rad/s), propagator_speed_step (rad/s),
                       max_speed (rad/s), shaft_damping_ratio]
    M, K_shaft, C_shaft, G, Ka      (nd, nd)  mass, shaft stiffness (no bearings), shaft
                                              damping, gyroscopic, spin-acceleration stiffness
    bearing_node int (nb)   1-based;  bearing_K, bearing_C (nb, 2, 2) N/m, N s/m
    probe_node   int (np)   1-based
    phi          (nd, r)    undamped non-rotating modes below the cutoff, mass-normalised
    omega        (r)        their natural frequencies (rad/s)
    window_speed (nw)       critical speeds (rad/s) of resonances the speed tables cannot
                            resolve: within 20 table spacings of +-these the C step uses the
                            reduced model's 1X response with a static high-mode correction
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
from .exceptions import ExportError  # noqa: F401 (re-exported: rotorfe.export.ExportError)
from .eccentricity import eccentricity_force_matrices
from .forcing import Excitation, bow_shape
from .model import Damping, Rotor

MAGIC = b"RSMODEL1"
N_POLY = 6          # polynomial coefficients z^0..z^5 (RS_N_POLY in rotorstep.h)
TWO_PI = 2.0 * math.pi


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


def reduced_basis(system: RotorSystem, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Mass-normalised undamped non-rotating modes below ``cutoff_hz`` (at least one).

    Returns ``(phi, omega)``: shape (ndof, r) and natural frequencies (rad/s).
    """
    k0 = system.K(0.0)
    k0 = 0.5 * (k0 + k0.T)
    m = system.M
    wc2 = (TWO_PI * cutoff_hz) ** 2
    n = k0.shape[0]
    if n <= 200:
        w2, phi = scipy.linalg.eigh(k0, m)
    else:
        # shift-invert Lanczos about 0 on the sparse (banded) matrices, enlarging the number
        # of modes until one lies above the cutoff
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
    keep = max(int(np.sum(w2 < wc2)), 1)
    omega = np.sqrt(np.clip(w2[:keep], 0.0, None))
    return phi[:, :keep], omega


def resonance_half_width(system: RotorSystem, phi: np.ndarray, max_speed: float,
                         n_speeds: int = 9) -> float:
    """Smallest half-power half-width |Re(lambda)| (rad/s) of the reduced model's poles whose
    frequency is below ``max_speed``, over speeds 0..max_speed (inf when none).

    A synchronous resonance at such a pole is a peak of width ~2 |Re(lambda)| in speed: the
    speed tables must resolve it.
    """
    r = phi.shape[1]
    kr = phi.T @ system.K(0.0) @ phi
    cr = phi.T @ system.C(0.0) @ phi
    gr = phi.T @ system.G @ phi
    best = math.inf
    for w in np.linspace(0.0, max_speed, n_speeds):
        a = np.block([[np.zeros((r, r)), np.eye(r)], [-kr, -(cr + w * gr)]])
        lam = np.linalg.eigvals(a)
        sel = (np.abs(lam.imag) > 0) & (np.abs(lam.imag) < max_speed * 1.05)
        if np.any(sel):
            best = min(best, float(np.min(np.abs(lam.real[sel]))))
    return best


def unresolved_critical_speeds(system: RotorSystem, phi: np.ndarray, max_speed: float,
                               width: float) -> np.ndarray:
    """Synchronous crossing speeds (rad/s, > 0) of the reduced model's poles narrower than
    ``width`` (half-power half-width |Re(lambda)|), below ``max_speed``.

    Found per pole by the fixed point W = Im(lambda(W)) of the pole branch (gyroscopic
    stiffening moves it with speed).
    """
    r = phi.shape[1]
    kr = phi.T @ system.K(0.0) @ phi
    cr = phi.T @ system.C(0.0) @ phi
    gr = phi.T @ system.G @ phi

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


def model_arrays(system_or_model, *, cutoff_hz: float = 3000.0,
                 shaft_damping_ratio: float = 0.0, n_unbalance: int = 6,
                 speed_step: float | None = None, propagator_speed_step: float = 5.0,
                 max_speed: float = TWO_PI * 500.0) -> dict[str, np.ndarray]:
    """The named arrays :func:`export_model` writes (see the module docstring).

    Raises
    ------
    ExportError
        Listing every bad option, or a model the C step cannot take (speed-dependent
        bearings).
    """
    problems = []
    for name, value in (("cutoff_hz", cutoff_hz),
                        ("speed_step", 1.0 if speed_step is None else speed_step),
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


def export_model(system_or_model, path, *, cutoff_hz: float = 3000.0,
                 shaft_damping_ratio: float = 0.0, n_unbalance: int = 6,
                 speed_step: float | None = None, propagator_speed_step: float = 5.0,
                 max_speed: float = TWO_PI * 500.0) -> Path:
    """Write the model data file of the C time step.

    Parameters
    ----------
    system_or_model : RotorSystem, Rotor or str
        The rotor (a model name or TOML path is loaded with :func:`rotorfe.load_model`).
    path : path-like
        File to write (atomically: a complete file or none).
    cutoff_hz : float
        Undamped non-rotating modes below this frequency (Hz) carry the transient.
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

    Returns
    -------
    pathlib.Path
    """
    data = encode(model_arrays(system_or_model, cutoff_hz=cutoff_hz,
                               shaft_damping_ratio=shaft_damping_ratio,
                               n_unbalance=n_unbalance, speed_step=speed_step,
                               propagator_speed_step=propagator_speed_step,
                               max_speed=max_speed))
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
