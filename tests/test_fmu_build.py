"""The RotorBearing FMU as a file: it builds, validates, carries units, display units,
InitialUnknowns and a default experiment, and runs from a copy without the repository."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_fixture import ROOT, fmu_path


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A fresh build into a temporary directory (what ./build.sh fmu does)."""
    out = tmp_path_factory.mktemp("fmu") / "RotorBearing.fmu"
    res = subprocess.run([sys.executable, str(ROOT / "fmu_src" / "build_fmu.py"), "--out",
                          str(out)], capture_output=True, text=True, cwd=out.parent)
    assert res.returncode == 0, res.stderr
    return out


def test_fresh_build_validates_clean(built):
    assert validate_fmu(str(built)) == []
    assert validate_fmu(str(fmu_path())) == []


def test_build_failure_leaves_no_fmu(tmp_path):
    out = tmp_path / "RotorBearing.fmu"
    res = subprocess.run([sys.executable, str(ROOT / "fmu_src" / "build_fmu.py"), "--out",
                          str(out), "--cc", "no-such-compiler"], capture_output=True,
                         text=True)
    assert res.returncode != 0
    assert not out.exists() and not list(tmp_path.iterdir())


def test_model_description_units_and_structure(built):
    md = read_model_description(str(built))
    units = {u.name: u for u in md.unitDefinitions}
    var = {v.name: v for v in md.modelVariables}
    assert var["speed"].causality == "input" and var["speed"].unit == "rad/s"
    assert {d.name for d in units["rad/s"].displayUnits} == {"rpm", "Hz"}
    rpm = next(d for d in units["rad/s"].displayUnits if d.name == "rpm")
    assert rpm.factor == pytest.approx(60 / (2 * 3.141592653589793))
    assert var["probe1_x"].unit == "m" and var["probe1_x"].displayUnit == "um"
    assert "um" in {d.name for d in units["m"].displayUnits}
    assert var["bearing2_force_y"].unit == "N" and var["bearing2_fx"].unit == "N"
    assert var["ecc_x_2"].unit == "m/m2" and units["m/m2"].baseUnit.m == -1
    assert var["unbalance1_mass_radius"].unit == "kg.m"
    assert var["revolutions"].type == "Integer" and var["revolutions"].variability == "discrete"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    names = {v.name for v in outputs}
    assert names == ({f"probe{k}_{a}" for k in range(1, 6) for a in "xy"}
                     | {f"bearing{k}_force_{a}" for k in (1, 2) for a in "xy"}
                     | {"angle", "revolutions", "keyphasor_time"})
    assert [u.variable.name for u in md.initialUnknowns] == [v.name for v in outputs]
    assert all(v.description for v in md.modelVariables)
    assert float(md.defaultExperiment.stepSize) == pytest.approx(1e-3)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert var["model"].start == "deepthikumar2013"


def test_fmu_embeds_core_models_and_front_end(built):
    with zipfile.ZipFile(built) as z:
        names = set(z.namelist())
        env = z.read("resources/python_env.txt").decode()
    core = {p.name for p in (ROOT / "fmu_src" / "rotorfe").glob("*.py")}
    assert {f"resources/rotorfe/{n}" for n in core} <= names
    assert {f"resources/models/{p.name}" for p in (ROOT / "models").glob("*.toml")} <= names
    assert {"binaries/linux64/RotorBearing.so", "binaries/linux64/RotorBearing_pythonfmu.so",
            "resources/RotorBearing.py"} <= names
    assert "libpython=" in env and "site=" in env


def test_runs_from_a_copy_without_the_repository(built, tmp_path):
    """In a fresh process in another directory, the FMU uses its embedded core and models:
    no 'rotorfe' from the repository is imported."""
    copy = tmp_path / "elsewhere" / "rb.fmu"
    copy.parent.mkdir()
    copy.write_bytes(built.read_bytes())
    script = textwrap.dedent(f"""
        import sys
        import numpy as np
        from fmpy import simulate_fmu
        r = simulate_fmu({str(copy)!r}, stop_time=0.05, output_interval=1e-3,
                         start_values={{"speed": 600.0, "ecc_x_0": 2e-5}})
        core = [m for n, m in sys.modules.items() if n.startswith("_rotorbearing_core_")
                and "." not in n]
        assert len(core) == 1, list(sys.modules)
        assert "rotorfe" not in sys.modules, sys.modules["rotorfe"]
        print("CORE", core[0].__file__)
        print("PEAK", float(np.max(np.abs(r["probe3_x"]))))
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path),
                                            "ROTORBAL_MODELS": str(tmp_path / "none")})
    assert res.returncode == 0, res.stderr
    core_file = next(l for l in res.stdout.splitlines() if l.startswith("CORE")).split()[1]
    assert str(Path(ROOT)) not in core_file and "resources/rotorfe/__init__.py" in core_file
    peak = float(next(l for l in res.stdout.splitlines() if l.startswith("PEAK")).split()[1])
    assert 1e-7 < peak < 1e-3
