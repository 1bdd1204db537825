"""Native FMU benchmarks (issue 9 figures).

* ``native_host_runup``: the run-up of ``rotorbal.bench.fmu`` (5 -> 180 Hz over 35 s, 1 ms
  step, speed set before every step, every output read after every step) in the project's
  C host (tests/c_host/native_host.c, gcc -O2), FMI 2.0 and FMI 3.0 native FMUs of the
  default model.  Figures: simulated seconds per wall second and per CPU second of the
  stepping loop (the CPU figure is insensitive to other load on the machine).
* ``native_glue_overhead``: the same loop on the pedestal FMU (a 2-DOF model whose step
  costs next to nothing): the FMI glue's cost per communication step (us, CPU).
* ``native_fmpy_runup``: the same run-up through fmpy's ``FMU2Slave`` with preallocated
  buffers (``rotorbal.bench.fmu``'s lean master) on the FMI 2.0 native FMU.
* ``native_instance_memory``: ``fmu_instance_memory`` on the FMI 2.0 native FMU (what fmpy's
  own objects leave per instance, beside the pythonfmu FMU's figure).

The FMUs are built once per process into a temporary folder (fmu_src/build/native.py).
"""

from __future__ import annotations

import atexit
import functools
import importlib.util
import math
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from rotorbal.bench import fmu as fmu_bench

ROOT = Path(__file__).resolve().parents[3]
MODEL = "deepthikumar2013"


@functools.lru_cache(maxsize=None)
def _workdir() -> Path:
    d = Path(tempfile.mkdtemp(prefix="rotorbal-bench-native-"))
    atexit.register(shutil.rmtree, d, ignore_errors=True)
    return d


@functools.lru_cache(maxsize=None)
def _native():
    from rotorbal.commands.fmu import build_package
    return importlib.import_module(build_package().__name__ + ".native")


@functools.lru_cache(maxsize=None)
def _fmu(fmi_version: int, model: str = MODEL) -> Path:
    return _native().build_native_fmu(model, fmi_version=fmi_version, platforms=("linux64",),
                                      out=_workdir() / f"{model}{fmi_version}.fmu")


@functools.lru_cache(maxsize=None)
def _host() -> Path:
    exe = _workdir() / "native_host"
    subprocess.run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O2",
                    f"-I{_native().fmi_headers()}", "-o", str(exe),
                    str(ROOT / "tests/c_host/native_host.c"), "-ldl", "-lm"], check=True)
    return exe


def _host_runup(fmi_version: int, model: str = MODEL) -> dict:
    from fmpy import read_model_description
    fmu = _fmu(fmi_version, model)
    d = _workdir() / f"{model}{fmi_version}"
    if not d.exists():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d)
    md = read_model_description(str(fmu))
    vr = {v.name: v for v in md.modelVariables}
    token = md.guid if fmi_version == 2 else md.instantiationToken
    n = int(round(fmu_bench.RUNUP_S / fmu_bench.STEP_S))
    w0 = 2 * math.pi * fmu_bench.F0_HZ
    slope = 2 * math.pi * (fmu_bench.F1_HZ - fmu_bench.F0_HZ) / fmu_bench.RUNUP_S
    args = [str(_host()), str(fmi_version), str(d), md.coSimulation.modelIdentifier, token,
            str(n), repr(fmu_bench.STEP_S), "q"]
    if model == MODEL:
        args.append(f"u{vr['speed'].valueReference}={w0!r},{slope!r}")
        for name, value in fmu_bench.PLANTED.items():
            kind = "i" if isinstance(value, int) else "r"
            args.append(f"{kind}{vr[name].valueReference}={value!r}")
    else:                                         # the pedestal: a force ramp
        args.append(f"u{vr['force_x'].valueReference}=0.0,1000.0")
    for v in md.modelVariables:
        if v.causality == "output":
            args.append(("o" if v.type in ("Real", "Float64") else "n")
                        + str(v.valueReference))
    out = subprocess.run(args, capture_output=True, text=True, check=True).stdout
    info = dict(line.split("=", 1) for line in out.splitlines() if "=" in line
                and not line.startswith("log,"))
    if info.get("step_errors") != "0":
        raise RuntimeError(f"native host run-up: {info.get('step_errors')} step errors")
    return {"wall": float(info["wall_s"]), "cpu": float(info["cpu_s"]), "n": n}


def _host_both() -> dict:
    res = {}
    for v in (2, 3):
        r = _host_runup(v)
        res[f"native_fmi{v}_c_host_sim_s_per_wall_s"] = fmu_bench.RUNUP_S / r["wall"]
        res[f"native_fmi{v}_c_host_sim_s_per_cpu_s"] = fmu_bench.RUNUP_S / r["cpu"]
    return res


def _glue() -> dict:
    res = {}
    for v in (2, 3):
        r = _host_runup(v, "pedestal")
        res[f"native_fmi{v}_glue_us_per_step_cpu"] = r["cpu"] / r["n"] * 1e6
    return res


def _fmpy_runup() -> dict:
    res = fmu_bench._runup(_fmu(2))
    return {"native_fmpy_" + k[len("fmu_"):]: v for k, v in res.items()}


def _instance_memory() -> dict:
    res = fmu_bench._instance_memory(_fmu(2))
    return {"native_" + k[len("fmu_"):]: v for k, v in res.items()}


def benchmarks():
    return [("native_host_runup", _host_both), ("native_fmpy_runup", _fmpy_runup),
            ("native_glue_overhead", _glue), ("native_instance_memory", _instance_memory)]
