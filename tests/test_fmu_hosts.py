"""RotorBearing in other masters: libcosimpy (libcosim, C++) and a plain C program that
dlopens the binary with nothing preloaded and an empty environment."""

from __future__ import annotations

import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_driver import TWO_PI, Fmu, column
from fmu_fixture import ROOT, fmu_path

PARAMS = {"ecc_x_0": 2e-5, "bow_x_1": 1e-5, "unbalance1_node": 7,
          "unbalance1_mass_radius": 2e-5}
SPEED = TWO_PI * 100.0
N = 200


@pytest.fixture(scope="module")
def fmu():
    return fmu_path()


@pytest.fixture(scope="module")
def fmpy_reference(fmu):
    with Fmu(fmu, params=PARAMS, speed=SPEED) as f:
        return f.run(1e-3, np.full(N, SPEED))


def test_libcosimpy_runs_it_like_fmpy(fmu, fmpy_reference):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    execution = CosimExecution.from_step_size(int(1e6))           # 1 ms in ns
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="rotor"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    for name, value in {**PARAMS, "speed": SPEED}.items():
        if isinstance(value, int):
            assert execution.integer_initial_value(index, vr[name], value)
        else:
            assert execution.real_initial_value(index, vr[name], value)
    names = ["probe3_x", "probe5_y", "bearing1_force_x", "angle"]
    rows = []
    for _ in range(N):
        assert execution.step(1)
        rows.append(observer.last_real_values(index, [vr[n] for n in names]))
    rows = np.array(rows)
    ref = fmpy_reference[1:, [column(n) for n in names]]
    # libcosim keeps time in integer ns: steps equal to 1e-3 s up to rounding.
    assert np.allclose(rows[:, :3], ref[:, :3], rtol=1e-9, atol=1e-15)
    d_angle = np.angle(np.exp(1j * (rows[:, 3] - ref[:, 3])))
    assert np.max(np.abs(d_angle)) < 1e-9
    assert observer.last_integer_values(index, [vr["revolutions"]])[0] == 20


def test_plain_c_host_needs_nothing(fmu, fmpy_reference, tmp_path):
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc, "a C compiler is needed to build the C host"
    exe = tmp_path / "host"
    subprocess.run([gcc, "-O1", "-Wall", "-o", str(exe), str(ROOT / "tests/c_host/host.c"),
                    "-ldl", "-lm"], check=True)
    unzipped = tmp_path / "RotorBearing"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unzipped)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = ["probe1_x", "probe3_x", "probe5_y", "bearing2_force_y", "keyphasor_time"]
    args = [str(exe), str(unzipped), str(N), "0.001", repr(SPEED), f"S{vr['speed']}"]
    for k, v in PARAMS.items():
        args.append(f"{'i' if isinstance(v, int) else 'r'}{vr[k]}={v!r}")
    args += [f"o{vr[n]}" for n in names] + [f"n{vr['revolutions']}"]
    # An empty environment: no PYTHONHOME, no LD_PRELOAD, no PATH to a Python.
    res = subprocess.run(args, capture_output=True, text=True, env={}, cwd=tmp_path,
                         timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    lines = res.stdout.splitlines()
    info = dict(l.split("=", 1) for l in lines if "=" in l and not l.startswith(("step,", "log,")))
    assert info["exit_status"] == "0" and info["step_errors"] == "0"
    steps = np.array([[float(x) for x in l.split(",")[1:]] for l in lines
                      if l.startswith("step,")])
    ref = fmpy_reference[1:, [column(n) for n in names]]
    assert steps.shape == (N, len(names) + 2)
    assert np.allclose(steps[:, 1:-1], ref, rtol=1e-12, atol=1e-15)   # same as under fmpy
    assert steps[-1, -1] == 20                                        # revolutions
    assert float(info["replay_max_diff"]) == 0.0                      # get/set FMU state
    assert info["nan_status"] == "3"                                  # fmi2Error
    assert any(l.startswith("log,") and ",3,logStatusError,speed: expected a finite" in l
               for l in lines)
    assert info["terminate_status"] == "0" and info["freed"] == "1"
