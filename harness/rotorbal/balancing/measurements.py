"""From measured probe phasors to the rows of the identification (checked).

A probe reading at node n along x is the phasor of the DOF ``u`` of node n, along y that of
``v``; phasors follow :mod:`rotorfe.phasor` (``s = Re(S e^{i theta})``, S = A e^{-i lag}).
When every node has a single probe (one direction), either only those rows are used
(``single_probe="rows"``), or the orbit is taken as forward circular and the missing
direction is made from the measured one (``single_probe="circular"``): for forward whirl
``v`` lags ``u`` by 90 deg, so ``V = -i U`` and ``U = i V``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rotorbal.exceptions import IdentificationError
from rotorbal.phasor_io import PhasorSet

SINGLE_PROBE_OPTIONS = ("circular", "rows")


@dataclass(frozen=True)
class SpeedRows:
    """The measured (or completed) response at one speed.

    Attributes
    ----------
    speed_hz : float
    nodes : tuple of int
        1-based node of each row.
    directions : tuple of str
        ``"x"`` or ``"y"`` of each row.
    dofs : numpy.ndarray of int
        Global DOF index of each row.
    values : numpy.ndarray of complex
        Phasors (m).
    measured : numpy.ndarray of bool
        False for rows made by the circular-orbit assumption.
    """

    speed_hz: float
    nodes: tuple[int, ...]
    directions: tuple[str, ...]
    dofs: np.ndarray
    values: np.ndarray
    measured: np.ndarray

    def minus(self, other: "SpeedRows") -> "SpeedRows":
        """Vector subtraction of another speed's rows (same probes), e.g. slow roll."""
        return SpeedRows(self.speed_hz, self.nodes, self.directions, self.dofs,
                         self.values - other.values, self.measured)


def probe_nodes(system) -> tuple[int, ...]:
    return tuple(sorted(p.node for p in system.rotor.probes))


def speed_rows(system, phasors: PhasorSet, speed_hz: float, *, single_probe: str = "circular",
               label: str = "phasors") -> tuple[SpeedRows, list[str]]:
    """Checked rows at one speed, and the assumptions made.

    Raises
    ------
    IdentificationError
        A node outside the rotor or without a probe in the model, a probe missing at a node
        where other nodes have both directions, an unknown ``single_probe`` option.
    """
    if single_probe not in SINGLE_PROBE_OPTIONS:
        raise IdentificationError([f"single_probe: expected one of {SINGLE_PROBE_OPTIONS}, "
                                   f"got {single_probe!r}"])
    src = phasors.source or label
    sel = phasors.at_speed(speed_hz)
    speed_hz = sel.readings[0].speed_hz
    have = probe_nodes(system)
    n_nodes = system.rotor.n_nodes
    by_node: dict[int, dict[str, complex]] = {}
    problems = []
    for r in sel.readings:
        if not 1 <= r.node <= n_nodes:
            problems.append(f"node {r.node}: expected a node of the rotor (1..{n_nodes})")
        elif r.node not in have:
            problems.append(f"node {r.node}: the model {system.rotor.name!r} has no probe there "
                            f"(probes at nodes {list(have)})")
        by_node.setdefault(r.node, {})[r.direction] = r.value
    if problems:
        raise IdentificationError(sorted(set(problems)), source=src)
    both = [n for n, d in by_node.items() if len(d) == 2]
    single = [n for n, d in by_node.items() if len(d) == 1]
    assumptions = []
    if both and single:
        raise IdentificationError(
            [f"node {n}: missing probe {'y' if 'x' in by_node[n] else 'x'} at {speed_hz:g} Hz "
             f"(nodes {sorted(both)} have both x and y)" for n in sorted(single)], source=src)
    rows = []
    for n in sorted(by_node):
        d = by_node[n]
        if len(d) == 2 or single_probe == "rows":
            rows += [(n, k, d[k], True) for k in ("x", "y") if k in d]
        else:
            (k, val), = d.items()
            other = -1j * val if k == "x" else 1j * val
            pair = {k: (val, True), ("y" if k == "x" else "x"): (other, False)}
            rows += [(n, kk, pair[kk][0], pair[kk][1]) for kk in ("x", "y")]
    if single:
        if single_probe == "circular":
            assumptions.append("one probe per node: forward circular orbit assumed (the other "
                               "direction lags x by 90 deg: V = -i U)")
        else:
            assumptions.append("one probe per node: only the measured rows are used")
    dofs = np.array([system.dof(n, "u" if k == "x" else "v") for n, k, _, _ in rows])
    return (SpeedRows(float(speed_hz), tuple(r[0] for r in rows), tuple(r[1] for r in rows),
                      dofs, np.array([r[2] for r in rows], dtype=complex),
                      np.array([r[3] for r in rows], dtype=bool)), assumptions)


def check_same_probes(a: SpeedRows, b: SpeedRows, src: str = ""):
    """Raise if two speeds were not measured with the same probes."""
    pa = set(zip(a.nodes, a.directions))
    pb = set(zip(b.nodes, b.directions))
    if pa != pb:
        problems = [f"missing probe: node {n} {d} at {b.speed_hz:g} Hz (present at "
                    f"{a.speed_hz:g} Hz)" for n, d in sorted(pa - pb)]
        problems += [f"missing probe: node {n} {d} at {a.speed_hz:g} Hz (present at "
                     f"{b.speed_hz:g} Hz)" for n, d in sorted(pb - pa)]
        raise IdentificationError(problems, source=src or None)
