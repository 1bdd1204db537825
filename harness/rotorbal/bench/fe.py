"""FE-core benchmarks on deepthikumar2013 (issue 2 figures)."""

from __future__ import annotations

import time

import numpy as np

from rotorfe import (Excitation, PointUnbalance, RotorSystem, campbell, forcing_vectors,
                     harmonic_response, load_model, modes)


def _ms(fn, inner: int = 1) -> float:
    t = time.perf_counter()
    for _ in range(inner):
        fn()
    return (time.perf_counter() - t) * 1e3 / inner


def benchmarks():
    rotor = load_model("deepthikumar2013")
    system = RotorSystem(rotor)
    fv = forcing_vectors(system, Excitation(points=(PointUnbalance(7, 1e-5, 0.0),)))
    speeds = 2 * np.pi * np.linspace(1.0, 200.0, 1001)
    harmonic_response(system, speeds, fv.phasor)  # warm-up (imports, BLAS threads)
    return [
        ("assembly", lambda: {"assembly_ms": _ms(lambda: RotorSystem(rotor), 10)}),
        ("modes", lambda: {"modes_one_speed_ms": _ms(lambda: modes(system, 2 * np.pi * 100), 10)}),
        ("harmonic", lambda: {"harmonic_1001_speeds_ms":
                              _ms(lambda: harmonic_response(system, speeds, fv.phasor))}),
        ("campbell", lambda: {"campbell_101_speeds_ms": _ms(
            lambda: campbell(system, 2 * np.pi * np.linspace(0, 200, 101)))}),
    ]
