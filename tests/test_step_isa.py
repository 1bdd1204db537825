"""The C step's two instruction sets (fmu_src/step/rotorstep_avx2.c): the AVX2+FMA copy runs
where the CPU has both, the x86-64 baseline elsewhere or when ROTORSTEP_ISA=baseline forces
it; the two are different machine code (FMA rounds differently) and give the same
trajectories to rounding.  Each runs in its own process: the choice is made once per
process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from test_step_core import library, model_file, system  # noqa: F401

CHILD = r"""
import json, math, sys
from step import Step, isa
lib, model = sys.argv[1], sys.argv[2]
s = Step(model, library=lib)
s.set_param(27, 7)          # unbalance 1 at node 7, 2e-5 kg m
s.set_param(28, 2e-5)
s.set_param(12, 2e-5)       # bow, x, constant term
n_in = s.layout.n_in
u, du = [0.0] * n_in, [0.0] * n_in
w0, acc, h = 2 * math.pi * 60.0, 2 * math.pi * 60.0, 1e-3
u[0], du[0] = w0, acc
s.init(0.0, u, du)
out = [s.outputs]
for k in range(2000):       # 60 -> 180 Hz: series steps, then solved ones through the critical
    u[0] = w0 + acc * k * h
    s.step(k * h, h, u, du)
    out.append(s.outputs)
print(json.dumps({"isa": isa(lib), "series": s.sweep_series_steps, "out": out}))
"""


def cpu_has_avx2_and_fma() -> bool:
    flags = set()
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            flags.update(line.split(":", 1)[1].split())
    return "avx2" in flags and "fma" in flags


def run_child(library, model_file, **env) -> dict:
    full = {k: v for k, v in os.environ.items() if k != "ROTORSTEP_ISA"}
    full.update(PYTHONPATH=os.pathsep.join(p for p in sys.path if p), **env)
    res = subprocess.run([sys.executable, "-c", CHILD, str(library), str(model_file)],
                         env=full, capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def test_the_cpu_picks_the_code_and_both_give_the_same_trajectory(library, model_file):
    by_cpu = run_child(library, model_file)
    base = run_child(library, model_file, ROTORSTEP_ISA="baseline")
    assert base["isa"] == "baseline"
    assert by_cpu["isa"] == ("avx2+fma" if cpu_has_avx2_and_fma() else "baseline")
    assert by_cpu["series"] == base["series"] > 0
    a, b = np.array(by_cpu["out"]), np.array(base["out"])
    peak = np.max(np.abs(b[:, :-3]), axis=0)
    live = peak > 0
    err = np.max(np.abs(a - b)[:, :-3][:, live] / peak[live])
    assert err < 1e-9
    if by_cpu["isa"] != base["isa"]:
        assert err > 0          # two machine codes really ran


def _rsbench(cmd, model, base_env, **env) -> tuple[str, float, float]:
    """(isa, checksum, checksum_abs) of rsbench on the model: 200 steps per figure, one
    repeat; base_env without ROTORSTEP_ISA, plus env."""
    full = {k: v for k, v in base_env.items() if k != "ROTORSTEP_ISA"}
    full.update(env)
    res = subprocess.run([*cmd, str(model), "200", "1"], env=full, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    info = dict(line.split(" ", 1) for line in res.stderr.replace("\r", "").splitlines()
                if line.startswith(("isa ", "checksum ", "checksum_abs ")))
    return info["isa"], float(info["checksum"]), float(info["checksum_abs"])


def test_win64_under_wine_runs_the_same_two_codes(model_file, tmp_path):
    """The win64 build (mingw-w64, step.WIN64_FLAGS) under Wine picks the AVX2 copy where the
    CPU has AVX2 and FMA, and each of its two codes gives what the same code gives on Linux
    to rounding (another libm, and in the AVX2 copy another compiler's choice of which
    products to fuse into FMAs): the checksum, a sum of signed outputs that largely cancel,
    within 1e-12 of the sum of their magnitudes (measured 0 for both codes on the current
    step, 1.2e-16 at aa8dafb; 7.9e-14 for the AVX2 copy at 639ead5)."""
    import shutil

    import native_support as ns
    from step import OPT_FLAGS, SOURCES, WIN64_FLAGS
    from step.rotorstep import HERE
    srcs = [str(HERE / "rsbench.c"), *(str(HERE / s) for s in SOURCES)]
    lin, win = tmp_path / "rsbench", tmp_path / "rsbench.exe"
    subprocess.run(["gcc", "-std=c99", *OPT_FLAGS, "-o", str(lin), *srcs, "-lm"], check=True)
    subprocess.run([ns.native().compiler("win64"), "-std=c99", *OPT_FLAGS, "-static-libgcc",
                    *WIN64_FLAGS, "-o", str(win), *srcs, "-lm"], check=True)
    wine = shutil.which("wine") or shutil.which("wine64")
    assert wine, "wine is needed for the win64 tests (./build.sh setup installs it)"
    expect = "avx2+fma" if cpu_has_avx2_and_fma() else "baseline"
    results = {}
    for tag, cmd, base_env in (("linux", [str(lin)], os.environ),
                               ("win64", [wine, str(win)], ns.wine_env())):
        results[tag] = (_rsbench(cmd, model_file, base_env),
                        _rsbench(cmd, model_file, base_env, ROTORSTEP_ISA="baseline"))
    for tag, ((isa_cpu, _, _), (isa_base, _, _)) in results.items():
        assert (isa_cpu, isa_base) == (expect, "baseline"), tag
    for k in (0, 1):
        (_, a, scale), (_, b, _) = results["linux"][k], results["win64"][k]
        assert abs(a - b) <= 1e-12 * scale, (k, a, b, scale)
    if expect != "baseline":
        assert results["linux"][0][1] != results["linux"][1][1]
