"""``rotorbal fmu build --kind python``: the FMU as a file.  It validates, mirrors the one
interface definition, its GUID is the hash of what it carries, it holds no build path, any
rotor builds and runs, bad requests fail cleanly, and it runs from a bare CPython."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import uuid
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_driver import Fmu
from fmu_fixture import ROOT, fmu_path
from rotorfe import load_model
from rotorfe.interface import INTERFACE_VERSION, interface_for

TWO_PROBES = """schema_version = 1
name = "user_two_probes"
[materials.steel]
e_pa = 2.1e11
rho_kg_m3 = 7850.0
nu = 0.3
[[elements]]
length_m = 0.05
od_m = 0.03
id_m = 0.0
material = "steel"
count = 12
[[discs]]
node = 7
mass_kg = 3.0
od_m = 0.15
material = "steel"
[[bearings]]
node = 1
kxx_n_m = 2e6
kyy_n_m = 2e6
cxx_n_s_m = 200.0
cyy_n_s_m = 200.0
[[bearings]]
node = 13
kxx_n_m = 2e6
kyy_n_m = 2e6
cxx_n_s_m = 200.0
cyy_n_s_m = 200.0
[[probes]]
node = 4
[[probes]]
node = 10
"""


def rotorbal(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "rotorbal.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A fresh build into a temporary directory (what ./build.sh fmu does)."""
    out = tmp_path_factory.mktemp("fmu") / "RotorBearing.fmu"
    res = rotorbal("fmu", "build", "--out", out, cwd=out.parent)
    assert res.returncode == 0, res.stderr
    return out


@pytest.fixture(scope="module")
def user_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "two_probes.toml"
    path.write_text(TWO_PROBES)
    return path


def test_fresh_build_validates_clean(built):
    assert validate_fmu(str(built)) == []
    assert validate_fmu(str(fmu_path())) == []


def test_model_description_is_the_interface(built):
    """Every variable as rotorfe.interface defines it, plus the FMI facts a host reads."""
    md = read_model_description(str(built))
    iface = interface_for(load_model("deepthikumar2013"))
    got = [(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit,
            v.displayUnit, v.description) for v in md.modelVariables]
    want = [(v.name, v.value_reference, v.type, v.causality, v.variability, v.unit,
             v.display_unit, v.description) for v in iface.variables]
    assert got == want
    var = {v.name: v for v in md.modelVariables}
    units = {u.name: u for u in md.unitDefinitions}
    rpm = next(d for d in units["rad/s"].displayUnits if d.name == "rpm")
    assert rpm.factor == pytest.approx(60 / (2 * np.pi), rel=1e-15)
    assert {d.name for d in units["rad/s"].displayUnits} == {"rpm", "Hz"}
    assert var["probe5_y"].displayUnit == "um" and var["bearing2_base_vx"].unit == "m/s"
    assert var["ecc_x_2"].unit == "m/m2" and units["m/m2"].baseUnit.m == -1
    assert var["unbalance1_node"].max == "12" and var["bearing1_detached"].type == "Boolean"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable.name for u in md.initialUnknowns] == [v.name for v in outputs]
    assert md.coSimulation.canInterpolateInputs is True
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert "'deepthikumar2013'" in md.description and "cutoff_hz = 3000.0" in md.description
    assert float(md.defaultExperiment.stepSize) == pytest.approx(1e-3)
    names = {v.name for v in md.modelVariables}
    assert not names & {"model", "cutoff_frequency", "shaft_damping_ratio", "max_step"}


def test_guid_is_the_hash_of_model_definition_data_interface_and_version(built):
    """Recomputed here from the archive's own bytes with hashlib."""
    with zipfile.ZipFile(built) as z:
        data_sha = hashlib.sha256(z.read("resources/model.rsm")).hexdigest()
        model_sha = hashlib.sha256(z.read("resources/model.json")).hexdigest()
        record = json.loads(z.read("resources/build.json"))
        iface = json.loads(z.read("resources/interface.json"))
        model = json.loads(z.read("resources/model.json"))
    del iface["model_name"]
    iface_sha = hashlib.sha256(json.dumps(iface, sort_keys=True, separators=(",", ":"))
                               .encode()).hexdigest()
    text = f"{model_sha}\n{data_sha}\n{iface_sha}\n{INTERFACE_VERSION}"
    guid = "{" + str(uuid.UUID(bytes=hashlib.sha256(text.encode()).digest()[:16])) + "}"
    assert read_model_description(str(built)).guid == guid == record["guid"]
    assert (record["model_sha256"], record["data_sha256"], record["interface_sha256"]) == (
        model_sha, data_sha, iface_sha)
    assert model["rotor"]["name"] == "deepthikumar2013"
    assert model["options"] == {"cutoff_hz": 3000.0, "n_unbalance": 6,
                                "shaft_damping_ratio": 0.0}


def test_an_edited_model_is_told_apart(built, tmp_path):
    """The same model with one bearing stiffer: the harness names the model data."""
    from rotorbal.exceptions import ModelMismatchError
    from rotorbal.fmu_info import check_model, read_fmu_info
    from rotorfe.loader import resolve_model_path
    text = resolve_model_path("deepthikumar2013").read_text()
    path = tmp_path / "stiff.toml"
    path.write_text(text.replace("kxx_n_m = 8000.0", "kxx_n_m = 80000.0", 1))
    info = read_fmu_info(built)
    check_model(info, load_model("deepthikumar2013"))            # its own model passes
    with pytest.raises(ModelMismatchError, match="the model data differ") as exc:
        check_model(info, load_model(str(path)))
    assert "interface" not in str(exc.value)


def test_no_build_machine_path_inside(built):
    prefixes = {str(ROOT), sys.prefix, sys.base_prefix, os.path.realpath(sys.prefix)}
    with zipfile.ZipFile(built) as z:
        for name in z.namelist():
            data = z.read(name)
            for p in prefixes:
                assert p.encode() not in data, (name, p)


def test_build_failures_name_the_problem_and_leave_nothing(tmp_path, user_model):
    out = tmp_path / "x.fmu"
    cases = [
        (["no_such_rotor"], "no_such_rotor"),
        (["--platform", "linux64,macos"], "macos"),
        (["--fmi", "3"], "--fmi 3"),
        (["--unbalance-slots", "0"], "unbalance"),
        (["--cutoff-hz", "-5"], "cutoff_hz"),
    ]
    for args, word in cases:
        res = rotorbal("fmu", "build", *args, "--out", out)
        assert res.returncode == 2 and word in res.stderr, (args, res.stderr)
    res = subprocess.run([sys.executable, str(ROOT / "fmu_src" / "build_fmu.py"), "--out",
                          str(out)], capture_output=True, text=True,
                         env={**os.environ, "PATH": "/nonexistent"})
    assert res.returncode == 2 and "'gcc'" in res.stderr, res.stderr   # no compiler
    assert list(tmp_path.iterdir()) == []


def test_too_many_probes_is_refused(tmp_path):
    text = (TWO_PROBES.replace("count = 12", "count = 80").replace("node = 13", "node = 81")
            + "".join(f"[[probes]]\nnode = {k}\n" for k in range(11, 81)))
    path = tmp_path / "many.toml"
    path.write_text(text)
    res = rotorbal("fmu", "build", path, "--out", tmp_path / "m.fmu")
    assert res.returncode == 2 and "72 probes (expected 1 .. 64)" in res.stderr, res.stderr
    assert not (tmp_path / "m.fmu").exists()


def test_build_says_the_cutoff_and_how_many_modes_it_keeps(tmp_path):
    """The build line names the cutoff and the modes below it (the step's cost grows with
    them); the count checked against the undamped non-rotating natural frequencies of the
    rotor (K at rest with the bearings, M) from scipy's generalised eigensolver."""
    import re

    import scipy.linalg
    from rotorfe import RotorSystem, load_model
    stiff = ROOT / "tests" / "models" / "deepthikumar2013_k5e6.toml"
    for model, args, auto in (("deepthikumar2013", ["--cutoff-hz", "1000"], False),
                              (stiff, [], True)):
        res = rotorbal("fmu", "build", model, *args, "--out", tmp_path / "c.fmu")
        assert res.returncode == 0, res.stderr
        m = re.search(r"cutoff ([0-9.e+]+) Hz( \(automatic\))?, (\d+) modes below it",
                      res.stdout)
        assert m and bool(m.group(2)) == auto, res.stdout
        system = RotorSystem(load_model(str(model)))
        w2 = scipy.linalg.eigh(system.K(0.0), system.M, eigvals_only=True)
        below = int(np.sum(np.sqrt(np.abs(w2)) / (2 * np.pi) < float(m.group(1))))
        assert int(m.group(3)) == below, (res.stdout, below)


def test_speed_dependent_bearings_are_refused_by_name(tmp_path):
    """The C step takes constant bearing coefficients: a rotor with a bearing table over speed
    (fluid-film coefficients) is refused with one message naming the bearing, for both kinds."""
    text = (ROOT / "models" / "deepthikumar2013.toml").read_text()
    old = 'name = "top"\nkxx_n_m = 1500.0\n'
    assert old in text
    path = tmp_path / "table.toml"
    path.write_text(text.replace(old, 'name = "top"\nspeed_hz = [0.0, 100.0]\n'
                                      'kxx_n_m = [1500.0, 3000.0]\n'))
    for kind in ("python", "native"):
        res = rotorbal("fmu", "build", path, "--kind", kind, "--out", tmp_path / "t.fmu")
        assert res.returncode == 2, res.stderr
        assert "['top']" in res.stderr and "speed-dependent" in res.stderr, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.toml"]


@pytest.mark.parametrize("which", ["uniform_shaft", "user"])
def test_any_rotor_builds_and_runs(tmp_path, user_model, which):
    """The interface follows the model; the run equals the C step driven directly."""
    from rotorfe.interface import export_model_data
    from step import Step
    model = user_model if which == "user" else which
    out = tmp_path / f"{which}.fmu"
    res = rotorbal("fmu", "build", model, "--out", out)
    assert res.returncode == 0, res.stderr
    rotor = load_model(str(model))
    iface = interface_for(rotor)
    md = read_model_description(str(out))
    assert [v.name for v in md.modelVariables] == list(iface.names())
    assert len(iface.probe_outputs) == 2 * len(rotor.probes)
    w, params = 2 * np.pi * 30.0, {"ecc_x_0": 1e-5, "unbalance1_node": 2,
                                  "unbalance1_mass_radius": 1e-5}
    outs = list(iface.names(causality="output"))[:-1]     # Reals (revolutions is Integer)
    with Fmu(out, params=params, speed=w) as f:
        vrs = [f.vr[n] for n in outs]
        rows = [f.slave.getReal(vrs)]
        for _ in range(50):
            f.step(1e-3, w)
            rows.append(f.slave.getReal(vrs))
    # the default cutoff follows the model (the user rotor's 2e6 N/m bearings raise it); the
    # build records the number used, and the description names it
    from rotorfe.export import choose_cutoff
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # uniform_shaft's journals
        cutoff = choose_cutoff(rotor).cutoff_hz
    with zipfile.ZipFile(out) as z:
        assert json.loads(z.read("resources/build.json"))["options"]["cutoff_hz"] == cutoff
    assert f"cutoff_hz = {cutoff!r}" in md.description
    export_model_data(rotor, tmp_path / "m.rsm", cutoff_hz="auto", shaft_damping_ratio=0.0,
                      n_unbalance=6)
    s = Step(tmp_path / "m.rsm")
    for k, v in params.items():
        s.set_param(iface[k].index, float(v))
    s.set_param(iface["start_steady"].index, 1.0)
    inputs = [0.0] * s.layout.n_in
    inputs[iface["speed"].index] = w
    s.init(0.0, inputs)
    idx = [iface[n].index for n in outs]
    ref = [[s.outputs[i] for i in idx]]
    for k in range(50):
        s.step(k * 1e-3, 1e-3, inputs)
        ref.append([s.outputs[i] for i in idx])
    assert np.array_equal(np.array(rows), np.array(ref))
    assert np.max(np.abs(np.array(rows)[:, :2])) > 0
    # the harness runs it when told this model, and refuses it for another
    from rotorbal.exceptions import ModelMismatchError
    from rotorbal.runup import linear_ramp, run_runup
    r = run_runup(out, profile=linear_ramp(20, 21, 10), output_interval=1e-3, model=str(model),
                  start_values={"ecc_x_0": 1e-5}, progress=False)
    assert sorted(r.locations.values()) == sorted(
        (p.node, d) for p in rotor.probes for d in "xy")
    with pytest.raises(ModelMismatchError, match="the model data differ"):
        run_runup(out, profile=linear_ramp(20, 21, 10), output_interval=1e-3,
                  model="deepthikumar2013", progress=False)


def test_interface_matches_the_step_layout():
    from step import Step
    for name in ("deepthikumar2013", "uniform_shaft", "friswell2010_ex5_9_1"):
        rotor = load_model(name)
        iface = interface_for(rotor)
        import tempfile

        from rotorfe.interface import export_model_data
        with tempfile.TemporaryDirectory() as d:
            f = export_model_data(rotor, Path(d) / "m.rsm", cutoff_hz=3000.0,
                                  shaft_damping_ratio=0.0, n_unbalance=6)
            assert Step(f).layout._asdict() == iface.layout()


def test_runs_from_a_bare_cpython_without_the_checkout(built, tmp_path):
    """The FMU alone in a fresh folder, run by a clean venv's python (nothing installed) in
    a ctypes-only master: no fmpy, numpy, scipy or rotorfe needed, the checkout out of reach."""
    alone = tmp_path / "fresh" / "RotorBearing.fmu"
    alone.parent.mkdir()
    shutil.copy(built, alone)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    script = tmp_path / "fresh" / "master.py"
    script.write_text(BARE_MASTER)
    md = read_model_description(str(built))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    res = subprocess.run(
        [str(venv / "bin" / "python"), "-I", str(script), str(alone), md.guid,
         str(vr["speed"]), str(vr["ecc_x_0"]), str(vr["probe3_x"]), str(vr["angle"])],
        capture_output=True, text=True, cwd=alone.parent, timeout=120,
        env={"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)})
    assert res.returncode == 0, res.stdout + res.stderr
    out = dict(line.split("=", 1) for line in res.stdout.split() if "=" in line)
    assert out["modules"] == "none", out             # numpy, scipy, fmpy, rotorfe not loaded
    with Fmu(built, params={"ecc_x_0": 2e-5}, speed=600.0) as f:
        for _ in range(100):
            f.step(1e-3, 600.0)
        ref = f.slave.getReal([vr["probe3_x"], vr["angle"]])
    assert [float(out["probe3_x"]), float(out["angle"])] == ref


BARE_MASTER = r'''
import ctypes, sys, tempfile, zipfile
from pathlib import Path
fmu, guid, vr_speed, vr_ecc, vr_probe, vr_angle = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:])
d = Path(tempfile.mkdtemp())
zipfile.ZipFile(fmu).extractall(d)
lib = ctypes.CDLL(str(d / "binaries/linux64/RotorBearing.so"))
LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                       ctypes.c_char_p)
log = LOG(lambda e, n, s, c, m: print("log", s, m.decode(), file=sys.stderr))
class CB(ctypes.Structure):
    _fields_ = [("logger", LOG), ("alloc", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step", ctypes.c_void_p), ("env", ctypes.c_void_p)]
cb = CB(log, None, None, None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(CB), ctypes.c_int, ctypes.c_int]
c = lib.fmi2Instantiate(b"bare", 1, guid.encode(), (d / "resources").as_uri().encode(),
                        ctypes.byref(cb), 0, 0)
assert c, "instantiate failed"
c = ctypes.c_void_p(c)
R = ctypes.c_double
def set_r(vr, v):
    assert lib.fmi2SetReal(c, (ctypes.c_uint * 1)(vr), 1, (R * 1)(v)) == 0
assert lib.fmi2SetupExperiment(c, 0, R(0), R(0), 0, R(0)) == 0
assert lib.fmi2EnterInitializationMode(c) == 0
set_r(vr_ecc, 2e-5)
set_r(vr_speed, 600.0)
assert lib.fmi2ExitInitializationMode(c) == 0
for k in range(100):
    set_r(vr_speed, 600.0)
    assert lib.fmi2DoStep(c, R(k * 1e-3), R(1e-3), 1) == 0
vals = (R * 2)()
assert lib.fmi2GetReal(c, (ctypes.c_uint * 2)(vr_probe, vr_angle), 2, vals) == 0
print(f"probe3_x={vals[0]!r} angle={vals[1]!r}")
loaded = [m for m in ("numpy", "scipy", "fmpy", "rotorfe") if m in sys.modules]
print("modules=" + (",".join(loaded) or "none"))
assert lib.fmi2Terminate(c) == 0
lib.fmi2FreeInstance(c)
'''


def test_readme_variable_table_is_the_generated_one():
    from rotorfe.interface import markdown_table
    text = (ROOT / "README.md").read_text()
    assert markdown_table(interface_for(load_model("deepthikumar2013"))) in text


def test_readme_fmu2slave_example_runs(tmp_path):
    """The ten-line example of README, run as written (on the built FMU)."""
    text = (ROOT / "README.md").read_text()
    start = text.index("  ```python\n  from fmpy import extract") + len("  ```python\n")
    code = "\n".join(line[2:] for line in text[start:text.index("  ```", start)].splitlines())
    code = code.replace('"dist/RotorBearing.fmu"', repr(str(fmu_path())))
    scope = {}
    exec(compile(code, "README", "exec"), scope)
    rows = np.array(scope["rows"])
    n_real = len(interface_for(load_model("deepthikumar2013")).names(causality="output")) - 1
    assert rows.shape == (1000, n_real) and np.all(np.isfinite(rows)) and np.max(np.abs(rows)) > 0
