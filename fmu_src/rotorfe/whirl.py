"""Forward and backward whirl of elliptical orbits (paper eq. 38-42, derived afresh).

An orbit ``u = Uc cos wt + Us sin wt``, ``v = Vc cos wt + Vs sin wt`` has complex amplitudes
``U = Uc - i Us`` and ``V = Vc - i Vs`` (``u = Re(U e^{iwt})``).  Then
``r = u + i v = Ff e^{i(wt + b1)} + Fb e^{-i(wt - b2)}`` with
``Ff e^{i b1} = (U + i V) / 2`` and ``Fb e^{i b2} = conj(U - i V) / 2``:
``Ff = |U + iV| / 2`` and ``Fb = |U - iV| / 2``.  The printed eq. 41-42 do not give
``Ff = 1, Fb = 0`` for ``u = cos wt, v = sin wt``; these do.  The semi-axes of the ellipse
are ``Ff + Fb`` and ``|Ff - Fb|``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WhirlComponents:
    """Forward/backward decomposition of one or more orbits (unit of the inputs)."""

    forward: np.ndarray
    backward: np.ndarray
    forward_phase: np.ndarray
    backward_phase: np.ndarray

    @property
    def major(self) -> np.ndarray:
        return self.forward + self.backward

    @property
    def minor(self) -> np.ndarray:
        return np.abs(self.forward - self.backward)

    @property
    def direction(self) -> np.ndarray:
        """``"forward"`` where the forward radius dominates, else ``"backward"``."""
        return np.where(self.forward >= self.backward, "forward", "backward")


def whirl_components(u, v) -> WhirlComponents:
    """Decompose orbits with complex amplitudes ``u = U``, ``v = V`` (``x = Re(U e^{iwt})``).

    Parameters
    ----------
    u, v : array_like of complex
        Complex amplitudes of the x and y motion.

    Returns
    -------
    WhirlComponents
        Radii ``Ff``, ``Fb`` and angles ``b1``, ``b2`` (rad).
    """
    u = np.asarray(u, dtype=complex)
    v = np.asarray(v, dtype=complex)
    f = 0.5 * (u + 1j * v)
    b = 0.5 * np.conj(u - 1j * v)
    return WhirlComponents(np.abs(f), np.abs(b), np.angle(f), np.angle(b))


def whirl_from_cos_sin(uc, us, vc, vs) -> WhirlComponents:
    """Same as :func:`whirl_components` from the cos/sin coefficients of eq. 38."""
    return whirl_components(np.asarray(uc) - 1j * np.asarray(us),
                            np.asarray(vc) - 1j * np.asarray(vs))
