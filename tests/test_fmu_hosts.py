"""RotorBearing in other masters: libcosimpy (libcosim, C++), a plain C program with nothing
preloaded and an empty environment, a host without Python, and many short processes that
must all exit cleanly (the exit crash, see fmu_src/shim/rotorbearing_shim.c)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor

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


@pytest.fixture(scope="module")
def checks(tmp_path_factory):
    """tests/c_host/fmi_checks.c compiled (FMI headers from fmpy)."""
    import fmpy
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc, "a C compiler is needed to build the C host"
    exe = tmp_path_factory.mktemp("host") / "fmi_checks"
    subprocess.run([gcc, "-O1", "-Wall", "-I", os.path.join(os.path.dirname(fmpy.__file__),
                                                            "c-code"),
                    "-o", str(exe), str(ROOT / "tests/c_host/fmi_checks.c"), "-ldl"],
                   check=True)
    return exe


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("unzipped") / "RotorBearing"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    return d


def run_checks(exe, unzipped, fmu, *extra, env=None, steps=100):
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [str(exe), str(unzipped), md.guid, str(vr["speed"]), str(vr["probe3_x"]),
            str(steps), *extra, f"r{vr['ecc_x_0']}=2e-05"]
    res = subprocess.run(args, capture_output=True, text=True, timeout=120,
                         env={} if env is None else env, cwd=unzipped.parent)
    info = dict(line.split("=", 1) for line in res.stdout.splitlines() if "=" in line
                and not line.startswith("log,"))
    return res, info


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


def test_plain_c_host_with_an_empty_environment(checks, unzipped, fmu):
    """No PYTHONHOME, no LD_PRELOAD, no PATH: the front end finds a python3 by the shell's
    default search, runs the step through it, and the result equals fmpy's."""
    res, info = run_checks(checks, unzipped, fmu, "raw")
    assert res.returncode == 0, res.stdout + res.stderr
    assert info["instantiate"] == "ok" and info["errors"] == "0", res.stdout
    assert info["double_free"] == "ok"
    with Fmu(fmu, params={"ecc_x_0": 2e-5}, speed=600.0) as f:
        for _ in range(100):
            f.step(1e-3, 600.0)
        assert float(info["probe"]) == f.outputs()[column("probe3_x")] != 0.0


@pytest.mark.parametrize("env, words", [
    ({"PATH": "/nonexistent"}, ["no Python found", "ROTORBEARING_LIBPYTHON", "python3"]),
    ({"PATH": "/nonexistent", "ROTORBEARING_LIBPYTHON": "/nonexistent/libpython3.11.so"},
     ["cannot load libpython", "ROTORBEARING_LIBPYTHON=/nonexistent/libpython3.11.so"]),
])
def test_without_python_instantiate_returns_null_and_says_why(checks, unzipped, fmu, env,
                                                               words):
    res, info = run_checks(checks, unzipped, fmu, env=env)
    assert res.returncode == 0, res.stdout + res.stderr       # no crash
    assert info["instantiate"] == "null"
    logs = [line for line in res.stdout.splitlines() if line.startswith("log,3,")]
    assert any(all(w in line for w in words) for line in logs), res.stdout


def test_libpython_named_by_the_environment_variable(checks, unzipped, fmu):
    import sysconfig
    lib = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    res, info = run_checks(checks, unzipped, fmu, env={"PATH": "/nonexistent",
                                                       "ROTORBEARING_LIBPYTHON": lib,
                                                       "PYTHONHOME": sys.base_prefix})
    assert info.get("instantiate") == "ok" and info["errors"] == "0", res.stdout + res.stderr


FMPY_RUN = """
import sys
from fmpy.fmi2 import FMU2Slave
unzipped, guid, speed, ecc = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
s = FMU2Slave(guid=guid, unzipDirectory=unzipped, modelIdentifier="RotorBearing")
s.instantiate()
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.setReal([speed, ecc], [600.0, 2e-5])
s.exitInitializationMode()
for k in range(20):
    s.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
s.terminate()
s.freeInstance()
"""


def test_many_short_processes_all_exit_cleanly(checks, unzipped, fmu, tmp_path):
    """50 C-host processes and 50 fmpy processes (two at a time), each must exit 0: before
    the fix about half of such runs aborted at exit with heap corruption."""
    import sysconfig
    script = tmp_path / "run.py"
    script.write_text(FMPY_RUN)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    env = {"ROTORBEARING_LIBPYTHON": lib, "PYTHONHOME": sys.base_prefix}

    def c_host(_):
        res, info = run_checks(checks, unzipped, fmu, env=env, steps=20)
        return res.returncode, info.get("errors"), res.stderr[-300:]

    def fmpy_proc(_):
        res = subprocess.run([sys.executable, str(script), str(unzipped), md.guid,
                              str(vr["speed"]), str(vr["ecc_x_0"])], capture_output=True,
                             text=True, timeout=120, cwd=tmp_path)
        return res.returncode, "0", res.stderr[-300:]

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(c_host, range(50))) + list(pool.map(fmpy_proc, range(50)))
    bad = [r for r in results if r[:2] != (0, "0")]
    assert not bad, bad[:3]


_MANY_INSTANCES = r"""
import gc, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, n = sys.argv[1], int(sys.argv[2])
d = extract(fmu)
md = read_model_description(d)
vr = {v.name: v.valueReference for v in md.modelVariables}
outs = []
for k in range(n):
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, instanceName=f"i{k}",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["ecc_x_0"]], [2e-5])
    s.exitInitializationMode()
    s.setReal([vr["speed"]], [600.0])
    for j in range(20):
        s.doStep(j * 1e-3, 1e-3)
    outs.append(s.getReal([vr["probe1_x"]])[0])
    s.terminate()
    s.freeInstance()
gc.collect()
classes = sum(1 for o in gc.get_objects() if isinstance(o, type) and o.__name__ == "RotorBearing")
mod = sys.modules["RotorBearing"]
print(classes, mod.RotorBearing.__name__, len(set(outs)), outs[0])
"""


def test_many_instances_in_one_process_share_one_slave_class(fmu, tmp_path):
    """pythonfmu 0.7 re-executes the slave module per instance (fmu_src/RotorBearing.py says
    how this is kept from leaking a class per instance and from freeing the module's dict):
    40 instances one after another in one process, one RotorBearing class alive, the module
    intact, every instance computing the same response."""
    script = tmp_path / "many.py"
    script.write_text(_MANY_INSTANCES)
    res = subprocess.run([sys.executable, str(script), str(fmu), "40"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    classes, name, distinct, first = res.stdout.split()
    assert (int(classes), name, int(distinct)) == (1, "RotorBearing", 1), res.stdout
    assert float(first) != 0.0
