"""C time-step benchmarks (issue 8 figures), deepthikumar2013 and the same rotor meshed 10x finer.

* ``step_c_loop``: the C step alone, timed in a C loop (``fmu_src/step/rsbench.c``, process
  CPU time, no Python): ns per 1 ms step at constant speed (100 Hz), in a run-up 5 -> 180 Hz
  with the speed derivative given, and in the same run-up as samples (no derivatives: the
  trapezoid corrector); tables warmed by a first pass; median of 5 passes inside, 20000 steps
  each.  Also the CPU time of the first ``rs_init`` (table set-up), and ``runup_cold``: a
  whole run-up 5 -> 180 Hz over 35 s from a fresh instance, its tables built on the way
  (median of 5 fresh instances).  Last ``yardstick_matvec28_ns``, the machine's own speed
  in the same process: ns per product of a fixed 28 x 28 matrix with a vector, code and
  flags fixed, so that step figures of different days (this machine's speed varies by 2x
  and more) can be compared in proportion.
* ``step_setup``: wall time of ``rotorfe.export.export_model`` (modal basis, unit load shapes,
  file) for both meshes.
"""

from __future__ import annotations

import copy
import subprocess
import tempfile
import time
import tomllib
from functools import lru_cache
from pathlib import Path

from rotorfe import RotorSystem, rotor_from_dict
from rotorfe.export import export_model
from rotorfe.loader import resolve_model_path
from step import OPT_FLAGS, SOURCES

FINE = 10
_STEP_SRC = Path(__file__).resolve().parents[3] / "fmu_src" / "step"


def refined_model_dict(name: str = "deepthikumar2013", factor: int = FINE) -> dict:
    """A model dict with every element split into ``factor`` equal elements (same rotor)."""
    with open(resolve_model_path(name), "rb") as fh:
        d = copy.deepcopy(tomllib.load(fh))

    def node(n: int) -> int:
        return factor * (n - 1) + 1

    for el in d["elements"]:
        el["length_m"] = el["length_m"] / factor
        el["count"] = el.get("count", 1) * factor
    for key in ("discs", "bearings", "probes"):
        for item in d.get(key, []):
            item["node"] = node(item["node"])
    bal = d.get("balancing", {})
    if "plane_node" in bal:
        bal["plane_node"] = node(bal["plane_node"])
    for lim in bal.get("limits", []):
        lim["node"] = node(lim["node"])
    d["name"] = f"{d['name']}_x{factor}"
    return d


def _fine_system() -> RotorSystem:
    # The core's support check compares stiffness eigenvalues with 1e-12 of the largest
    # diagonal entry; 10x shorter elements raise the shaft terms 1000x over the 1500 N/m
    # bearings, so that check reports rigid-body modes that are not there.
    return RotorSystem(rotor_from_dict(refined_model_dict()), require_support=False)


@lru_cache(maxsize=1)
def _workdir() -> tuple[Path, Path, Path]:
    """(rsbench binary, default model file, fine model file), built once per process."""
    tmp = Path(tempfile.mkdtemp(prefix="rotorbal-step-bench-"))
    exe = tmp / "rsbench"
    subprocess.run(["gcc", "-std=c99", *OPT_FLAGS, "-o", str(exe), str(_STEP_SRC / "rsbench.c"),
                    *(str(_STEP_SRC / s) for s in SOURCES), "-lm"], check=True)
    base = export_model("deepthikumar2013", tmp / "base.rsm")
    fine = export_model(_fine_system(), tmp / "fine.rsm")
    return exe, base, fine


def _rsbench(model: Path) -> dict[str, float]:
    exe = _workdir()[0]
    res = subprocess.run([str(exe), str(model), "20000", "5"], capture_output=True,
                         text=True, check=True)
    return {k: float(v) for k, v in (line.split() for line in res.stdout.splitlines())}


def _c_loop() -> dict[str, float]:
    _, base, fine = _workdir()
    out = {}
    for tag, path in (("", base), (f"_fine{FINE}x", fine)):
        for key, value in _rsbench(path).items():
            out[f"step_{key}{tag}"] = value
    return out


def _setup() -> dict[str, float]:
    tmp = Path(tempfile.mkdtemp(prefix="rotorbal-step-setup-"))
    t = time.perf_counter()
    export_model("deepthikumar2013", tmp / "a.rsm")
    t_base = time.perf_counter() - t
    t = time.perf_counter()
    export_model(_fine_system(), tmp / "b.rsm")
    t_fine = time.perf_counter() - t
    return {"step_export_s": t_base, f"step_export_fine{FINE}x_s": t_fine}


def benchmarks():
    return [("step_c_loop", _c_loop), ("step_setup", _setup)]
