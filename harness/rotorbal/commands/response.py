"""``rotorbal response``: synchronous response at the probes over a speed grid."""

from __future__ import annotations

import math

import numpy as np

from rotorfe import Excitation, PointUnbalance, forcing_vectors, harmonic_response
from rotorfe.exceptions import ForcingError
from rotorfe.phasor import to_amp_lag

from ._common import add_model_argument, load_system, parse_speed_grid


def register(sub) -> None:
    p = sub.add_parser("response", help="synchronous (1X) response at the probes")
    add_model_argument(p)
    p.add_argument("--speeds", required=True, metavar="START:STOP:COUNT",
                   help="speed grid in Hz, e.g. 5:200:391")
    p.add_argument("--unbalance", action="append", default=[], metavar="NODE:KG_M:DEG",
                   help="point unbalance: node, mass x radius (kg m), angle (deg, in the "
                        "rotor frame from the keyphasor mark, with rotation); repeatable")
    p.add_argument("--csv", metavar="FILE", help="write the probe phasors as CSV")
    p.set_defaults(func=run)


def parse_unbalance(text: str) -> PointUnbalance:
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        node, me, deg = int(parts[0]), float(parts[1]), float(parts[2])
    except ValueError:
        raise ForcingError(f"--unbalance: expected NODE:KG_M:DEG, got {text!r}") from None
    if not (math.isfinite(me) and math.isfinite(deg)):
        raise ForcingError(f"--unbalance: expected finite numbers, got {text!r}")
    return PointUnbalance(node=node, mass_radius=me, angle=math.radians(deg))


def excitation_from_args(args) -> Excitation:
    return Excitation(points=tuple(parse_unbalance(u) for u in args.unbalance))


def probe_response(system, speeds_hz, excitation):
    """Complex x and y response at every probe: two arrays (n_speeds, n_probes) (m)."""
    fv = forcing_vectors(system, excitation)
    q = harmonic_response(system, 2 * np.pi * speeds_hz, fv.phasor)
    ix = [system.dof(p.node, "u") for p in system.rotor.probes]
    iy = [system.dof(p.node, "v") for p in system.rotor.probes]
    return q[:, ix], q[:, iy]


def run(args) -> int:
    system = load_system(args.model)
    speeds = parse_speed_grid(args.speeds)
    exc = excitation_from_args(args)
    qx, qy = probe_response(system, speeds, exc)
    rows = []
    for i, s in enumerate(speeds):
        for j, p in enumerate(system.rotor.probes):
            for d, q in (("x", qx), ("y", qy)):
                amp, lag = to_amp_lag(q[i, j])
                rows.append((p.node, d, float(s), float(amp) * 1e6, float(lag)))
    if args.csv:
        write_rows(args.csv, rows)
    print(f"{system.rotor.name}: 1X response (um 0-peak / deg lag)")
    header = f"{'speed_hz':>9} " + " ".join(f"{p.name + '_' + d:>16}" for p in
                                            system.rotor.probes for d in "xy")
    print(header)
    step = max(1, len(speeds) // 20)
    n = len(system.rotor.probes)
    for i in range(0, len(speeds), step):
        cells = rows[i * 2 * n:(i + 1) * 2 * n]
        print(f"{speeds[i]:9.2f} " + " ".join(f"{a:9.2f}/{ph:6.1f}" for _, _, _, a, ph in cells))
    if args.csv:
        print(f"wrote {args.csv}")
    return 0


def write_rows(path, rows) -> None:
    """Phasor CSV: node,direction,speed_hz,amplitude_um,phase_deg (atomic write)."""
    import csv
    import os
    import tempfile
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(suffix=".csv", dir=directory)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["node", "direction", "speed_hz", "amplitude_um", "phase_deg"])
            for node, d, s, a, ph in rows:
                w.writerow([node, d, f"{s:.10g}", f"{a:.10g}", f"{ph:.10g}"])
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
