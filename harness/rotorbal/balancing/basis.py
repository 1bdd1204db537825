"""The unknowns of an unbalance identification and their forcing.

The unknown vector ``theta`` is real and holds, in this order:

- the eccentricity coefficients ``A_0..A_m`` then ``B_0..B_m`` of ``X(z) = sum A_i z^i``,
  ``Y(z) = sum B_i z^i`` (m per m^i, z from node 1 in m; paper eq. 8, ascending here);
- optionally the bow coefficients of ``z^k - l_k(z)`` for k = 2..m_b, X then Y, where
  ``l_k`` is the straight line through ``z^k`` at the bearings.  A straight bow costs the
  shaft no strain (``K_shaft b = 0``) and so cannot be seen; this basis therefore describes
  the bow relative to the line through the bearings, which is what slow roll shows;
- optionally the unbalance of discs, ``(m e)_x`` then ``(m e)_y`` per disc node (kg m).

Each unknown has a forcing phasor ``F_j(w)``: ``w^2 (f0 - i f90)`` for eccentricity and disc
unbalance, ``K_shaft (b0 - i b90)`` for bow (see :mod:`rotorfe.forcing`); the identification
builds each one as an :class:`~rotorfe.forcing.Excitation` (:meth:`UnknownBasis.unit_excitations`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from rotorfe.forcing import Excitation, PointUnbalance


@dataclass(frozen=True)
class UnknownBasis:
    """Layout of the unknowns of one identification.

    Attributes
    ----------
    degree : int
        Eccentricity degree m.
    bow_degree : int or None
        Highest bow power m_b (>= 2), or None without bow unknowns.
    disc_nodes : tuple of int
        1-based nodes whose disc unbalance is unknown.
    bearing_line : tuple of (float, float)
        ``(z_a, z_b)``: the two axial positions (m) through which the bow's straight line is
        taken out (the outermost bearings).
    """

    degree: int
    bow_degree: int | None
    disc_nodes: tuple[int, ...]
    bearing_line: tuple[float, float]

    @property
    def n_ecc(self) -> int:
        return 2 * (self.degree + 1)

    @property
    def n_bow(self) -> int:
        return 0 if self.bow_degree is None else 2 * (self.bow_degree - 1)

    @property
    def n_disc(self) -> int:
        return 2 * len(self.disc_nodes)

    @property
    def size(self) -> int:
        return self.n_ecc + self.n_bow + self.n_disc

    def labels(self) -> list[str]:
        """A short name per unknown, e.g. ``A3``, ``bowB2``, ``disc12_y``."""
        p = self.degree + 1
        out = [f"A{i}" for i in range(p)] + [f"B{i}" for i in range(p)]
        if self.bow_degree is not None:
            ks = range(2, self.bow_degree + 1)
            out += [f"bowA{k}" for k in ks] + [f"bowB{k}" for k in ks]
        for n in self.disc_nodes:
            out += [f"disc{n}_x", f"disc{n}_y"]
        return out

    # ---------------------------------------------------------------- bow basis
    def bow_monomials(self, k: int) -> np.ndarray:
        """Ascending monomial coefficients of ``z^k - l_k(z)`` (length m_b + 1)."""
        za, zb = self.bearing_line
        c = np.zeros(self.bow_degree + 1)
        c[k] = 1.0
        slope = (zb**k - za**k) / (zb - za)
        c[1] -= slope
        c[0] -= za**k - slope * za
        return c

    # ---------------------------------------------------------------- unpacking
    def split(self, theta) -> dict:
        """Eccentricity, bow (full ascending monomials) and disc unbalance of ``theta``."""
        t = np.asarray(theta, dtype=float)
        p = self.degree + 1
        out = {"ecc_x": t[:p].copy(), "ecc_y": t[p:2 * p].copy()}
        if self.bow_degree is not None:
            nb = self.bow_degree - 1
            cb = t[2 * p:2 * p + 2 * nb]
            bx = np.zeros(self.bow_degree + 1)
            by = np.zeros(self.bow_degree + 1)
            for j, k in enumerate(range(2, self.bow_degree + 1)):
                mono = self.bow_monomials(k)
                bx += cb[j] * mono
                by += cb[nb + j] * mono
            out["bow_x"], out["bow_y"] = bx, by
        else:
            out["bow_x"] = out["bow_y"] = np.zeros(0)
        d = t[self.n_ecc + self.n_bow:]
        out["discs"] = [(n, float(d[2 * i]), float(d[2 * i + 1]))
                        for i, n in enumerate(self.disc_nodes)]
        return out

    def excitation(self, theta) -> Excitation:
        """The :class:`rotorfe.forcing.Excitation` that ``theta`` describes."""
        s = self.split(theta)
        points = tuple(PointUnbalance(n, math.hypot(x, y), math.atan2(y, x))
                       for n, x, y in s["discs"])
        return Excitation(ecc_x=tuple(map(float, s["ecc_x"])),
                          ecc_y=tuple(map(float, s["ecc_y"])),
                          bow_x=tuple(map(float, s["bow_x"])),
                          bow_y=tuple(map(float, s["bow_y"])), points=points)

    # ---------------------------------------------------------------- forcing
    def unit_excitations(self) -> list[Excitation]:
        """One :class:`Excitation` per unknown, with that unknown set to 1."""
        p = self.degree + 1
        out = []
        for plane in ("ecc_x", "ecc_y"):
            for i in range(p):
                c = [0.0] * p
                c[i] = 1.0
                out.append(Excitation(**{plane: tuple(c)}))
        if self.bow_degree is not None:
            for plane in ("bow_x", "bow_y"):
                for k in range(2, self.bow_degree + 1):
                    out.append(Excitation(**{plane: tuple(self.bow_monomials(k))}))
        for n in self.disc_nodes:
            out.append(Excitation(points=(PointUnbalance(n, 1.0, 0.0),)))
            out.append(Excitation(points=(PointUnbalance(n, 1.0, 0.5 * math.pi),)))
        return out


def bearing_line(system) -> tuple[float, float]:
    """Axial positions (m) of the outermost bearings: where the bow's line is taken out.

    With fewer than two bearing positions the two ends of the shaft are used.
    """
    z = system.node_positions
    zs = sorted({float(z[b.node - 1]) for b in system.rotor.bearings})
    if len(zs) >= 2:
        return zs[0], zs[-1]
    return float(z[0]), float(z[-1])
