"""The engineer's experience (issue 13): no silent wrong answers, commands that feed each
other, files others can read, process behaviour (exit codes, broken pipes, Ctrl-C)."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_fixture import fmu_path
from rotorbal.atomic import write_json_atomic, write_text_atomic
from rotorbal.cli import join_number_lists, main
from rotorbal.exceptions import FMUVariableError, SimulationError
from rotorbal.phasors import probe_units, unit_from_column
from rotorbal.fmu_access import (FMUInfo, coerce_start_values, default_fmu, excites_rotor,
                                 parse_set_options, read_fmu_info)
from rotorfe.jsonio import dumps, number_or_nan

ROOT = Path(__file__).resolve().parents[1]
ROTORBAL = [sys.executable, "-c", "import sys; from rotorbal.cli import main; sys.exit(main())"]


@pytest.fixture(scope="module")
def fmu():
    return str(fmu_path())


# ------------------------------------------------------------------ probe units and ranges
def _write_run(path, columns, scale, amp_um=20.0, lag_deg=30.0, f_hz=25.0):
    """25 Hz, 1 s, keyphasor timestamps; every probe column A cos(theta - lag) in um x scale."""
    t = np.arange(0.0, 1.0, 1e-4)
    theta = 2 * np.pi * f_hz * t
    kp = np.floor(t * f_hz) / f_hz
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "kp_s", *columns])
        sig = amp_um * np.cos(theta - np.deg2rad(lag_deg)) * scale
        w.writerows(np.column_stack([t, kp] + [sig] * len(columns)).tolist())
    return path


def _amplitudes(path):
    with open(path, newline="") as fh:
        return np.array([float(r["amplitude_um"]) for r in csv.DictReader(fh)])


def test_unit_suffixes():
    assert [unit_from_column(c) for c in ("node7_x_um", "n3x_MM", "p_m", "a_mil", "b_mV",
                                          "c_V", "probe3_x", "n7x")] == [
        "um", "mm", "m", "mil", "mV", "V", None, None]
    assert probe_units(["n1x_um", "n1y"]) == {"n1x_um": ("um", "suffix"), "n1y": ("m", "default")}


def test_um_columns_are_read_as_um_without_the_option(tmp_path, capsys):
    data = _write_run(tmp_path / "run.csv", ["n3x_um", "n3y_um"], 1.0)
    out = tmp_path / "ph.csv"
    assert main(["phasors", str(data), "--time", "time_s", "--keyphasor", "kp_s",
                 "--probes", "n3x_um,n3y_um", "--out", str(out)]) == 0
    assert _amplitudes(out) == pytest.approx(20.0, rel=1e-3)        # not 20e6 um (20 m)
    assert "warning" not in capsys.readouterr().err


def test_suffix_against_option_is_an_error(tmp_path, capsys):
    data = _write_run(tmp_path / "run.csv", ["n3x_um"], 1.0)
    out = tmp_path / "ph.csv"
    assert main(["phasors", str(data), "--time", "time_s", "--keyphasor", "kp_s",
                 "--probes", "n3x_um", "--probe-unit", "m", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--probe-unit m" in err and "n3x_um (suffix um)" in err
    assert not out.exists()


def test_implausible_amplitudes_warn(tmp_path, capsys):
    # um samples in unnamed columns read as metres: 20 m; metres read as um: 2e-5 um
    for scale, unit, word in ((1.0, "m", "above"), (1e-6, "um", "below")):
        data = _write_run(tmp_path / f"run{unit}.csv", ["n3x"], scale)
        out = tmp_path / f"ph{unit}.csv"
        assert main(["phasors", str(data), "--time", "time_s", "--keyphasor", "kp_s",
                     "--probes", "n3x", "--probe-unit", unit, "--out", str(out)]) == 0
        err = capsys.readouterr().err
        assert f"warning: {data}: largest 1X amplitude" in err and word in err, err


def test_identify_warns_on_metres_and_radians(tmp_path, capsys):
    # a clean synthetic measurement, then the same readings in metres, then phases in radians
    good = tmp_path / "m.csv"
    assert main(["response", "--speeds", "100:100:1", "--ecc-x=2e-5,-1e-4,2e-4,-1e-4",
                 "--csv", str(good)]) == 0
    rows = list(csv.DictReader(good.open()))
    for name, edit, expect in (
            ("metres.csv", lambda r: {**r, "amplitude_um": str(float(r["amplitude_um"]) * 1e-6)},
             "below 0.001 um"),
            ("radians.csv", lambda r: {**r, "phase_deg": str(math.radians(float(r["phase_deg"])))},
             "radians would give")):
        bad = tmp_path / name
        with bad.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(edit(r) for r in rows)
        capsys.readouterr()
        assert main(["identify", "--phasors", str(bad), "--speed", "100"]) == 0
        assert expect in capsys.readouterr().err
    capsys.readouterr()
    assert main(["identify", "--phasors", str(good), "--speed", "100"]) == 0
    assert "warning" not in capsys.readouterr().err


# ------------------------------------------------------------------ options
def test_balanced_rotor_warning(capsys):
    assert main(["response", "--speeds", "50:60:2"]) == 0
    assert "no unbalance or bow set" in capsys.readouterr().err
    assert main(["response", "--speeds", "50:60:2", "--unbalance", "7:1e-5:0"]) == 0
    assert "no unbalance or bow set" not in capsys.readouterr().err
    assert not excites_rotor({"probe_noise": "1e-6", "ecc_x_0": "0"})
    assert not excites_rotor({"unbalance1_mass_radius": "1e-5"})          # node 0: none
    assert excites_rotor({"unbalance1_node": "7", "unbalance1_mass_radius": "1e-5"})
    assert excites_rotor({"bow_y_2": "-4e-5"})


def test_number_list_after_a_space_is_a_value(capsys):
    assert join_number_lists(["--ecc-x", "-4e-4,1e-3", "--speeds", "1:2:2"]) == [
        "--ecc-x=-4e-4,1e-3", "--speeds", "1:2:2"]
    assert join_number_lists(["--ecc-x", "--bow-x"]) == ["--ecc-x", "--bow-x"]
    assert main(["response", "--speeds", "100:100:1", "--ecc-x", "-4e-4,1e-3"]) == 0
    spaced = capsys.readouterr().out
    assert main(["response", "--speeds", "100:100:1", "--ecc-x=-4e-4,1e-3"]) == 0
    assert capsys.readouterr().out == spaced


def test_repeated_options_are_errors(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["response", "--speeds", "100:100:1", "--ecc-x=1e-5", "--ecc-x=2e-5"])
    assert exc.value.code == 2
    assert "--ecc-x given twice" in capsys.readouterr().err
    with pytest.raises(FMUVariableError, match="ecc_x_0 given twice"):
        parse_set_options(["ecc_x_0=1e-5", "ecc_x_0=2e-5"])


def test_speed_is_not_a_start_value():
    info = FMUInfo(path="x.fmu", guid="", version="", generation_tool="", probes=(),
                   n_bearings=0, variables={"speed": ("input", "Real", "0"),
                                            "ecc_x_0": ("parameter", "Real", "0"),
                                            "bearing1_fx": ("input", "Real", "0")},
                   interface=None, record={})
    with pytest.raises(FMUVariableError, match="'speed': an input of the FMU, driven by the "
                                               "speed profile"):
        coerce_start_values(info, {"speed": "100"})
    assert coerce_start_values(info, {"ecc_x_0": "1e-5", "bearing1_fx": "3"}) == {
        "ecc_x_0": 1e-5, "bearing1_fx": 3.0}


def test_default_fmu_is_the_projects(tmp_path, monkeypatch):
    assert default_fmu() == ROOT / "dist" / "RotorBearing.fmu"
    monkeypatch.chdir(tmp_path)                      # any working directory
    assert default_fmu() == ROOT / "dist" / "RotorBearing.fmu"
    with pytest.raises(SimulationError, match="pass --fmu PATH"):
        read_fmu_info(tmp_path / "none.fmu")


def test_bench_only_unknown_lists_the_names(capsys):
    assert main(["bench", "--only", "nosuch", "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert "--only nosuch: no such benchmark" in err and "harmonic" in err and "fmu_runup" in err


def test_bench_without_the_fmu_says_how_to_build_it(tmp_path, monkeypatch, capsys):
    """The FMU benchmarks on a checkout that has not built dist/RotorBearing.fmu: exit 2 and
    one line naming the file and the build command (it was a FileNotFoundError traceback)."""
    import rotorbal.fmu_access as access
    missing = tmp_path / "dist" / "RotorBearing.fmu"
    monkeypatch.setattr(access, "default_fmu", lambda: missing)
    assert main(["bench", "--only", "fmu_runup", "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert f"FMU {missing}: no such file" in err and "./build.sh fmu" in err
    assert "Traceback" not in err


def test_correct_without_slow_roll_names_the_option(tmp_path, capsys):
    m = tmp_path / "m.csv"
    ident = tmp_path / "id.json"
    assert main(["response", "--speeds", "100:100:1", "--ecc-x=2e-5,-1e-4,2e-4,-1e-4",
                 "--csv", str(m)]) == 0
    assert main(["identify", "--phasors", str(m), "--speed", "100", "--out", str(ident)]) == 0
    capsys.readouterr()
    assert main(["correct", "--identified", str(ident), "--plane", "1",
                 "--control-node", "7"]) == 2
    err = capsys.readouterr().err
    assert "--slow-roll-um" in err and "(um, 0-peak)" in err
    assert main(["correct", "--identified", str(ident), "--plane", "1", "--control-node", "7",
                 "--slow-roll-um", "10"]) == 0


# ------------------------------------------------------------------ run-up -> identify -> correct
def test_runup_identify_correct_in_three_commands(fmu, tmp_path, capsys):
    planted = {"ecc_x_0": 2e-5, "ecc_x_1": -1e-4, "ecc_x_2": 2e-4, "ecc_x_3": -1e-4,
               "ecc_y_0": 1e-5, "ecc_y_1": -5e-5, "ecc_y_2": 1e-4, "ecc_y_3": -5e-5,
               "bow_x_1": 5e-5, "bow_x_2": -4e-5}
    run = tmp_path / "run"
    ident = tmp_path / "identified.json"
    sets = [a for k, v in planted.items() for a in ("--set", f"{k}={v}")]
    assert main(["runup", "--fmu", fmu, "--dwell", "20:1,100:1", *sets, "--out", str(run),
                 "--no-progress", "--plot-direction", "both"]) == 0
    assert all((run / f).read_bytes()[:4] == b"\x89PNG"
               for f in ("bode.png", "polar.png", "timeseries.png"))
    captured = capsys.readouterr()
    assert f"rotorbal identify --phasors {run / 'dwell_phasors.csv'}" in captured.out
    # any library warning is one line naming the command, no file:line source dump
    assert all(ln.startswith("rotorbal runup: ") for ln in captured.err.splitlines()), \
        captured.err
    assert main(["identify", "--phasors", str(run / "dwell_phasors.csv"),
                 "--slow-roll-speed", "20", "--method", "joint", "--out", str(ident)]) == 0
    doc = json.loads(ident.read_text())
    for axis in "xy":
        got = np.array(doc[f"{axis}_coeffs"])
        want = np.array([planted[f"ecc_{axis}_{i}"] for i in range(4)])
        assert np.abs(got - want).max() < 1e-3 * np.abs(want).max(), (axis, got)
    capsys.readouterr()
    assert main(["correct", "--identified", str(ident), "--plane", "1", "--control-node", "7",
                 "--method", "optimal", "--json"]) == 0
    corr = json.loads(capsys.readouterr().out)
    # the model's first_critical limit at node 7 is 200 um; the planted rotor peaks above it
    assert corr["peak_before_um"] > 200 > corr["peak_after_um"]


# ------------------------------------------------------------------ files and JSON
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_follow_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        p = write_text_atomic(tmp_path / "a.txt", "x\n")
        q = write_json_atomic(tmp_path / "b.json", {"a": 1})
    finally:
        os.umask(old)
    assert (p.stat().st_mode & 0o777, q.stat().st_mode & 0o777) == (mode, mode)


def test_one_nan_rule():
    text = dumps({"a": float("nan"), "b": [np.float64("inf"), np.int64(3)], "c": np.arange(2)},
                 indent=None)
    assert json.loads(text) == {"a": None, "b": [None, 3], "c": [0, 1]}
    assert dumps(99.99999999999997, digits=6) == "100.0"
    assert math.isnan(number_or_nan(None)) and number_or_nan(2) == 2.0


def test_identification_json_nan_round_trip(tmp_path, capsys):
    from rotorbal.balancing import Identification
    m = tmp_path / "m.csv"
    assert main(["response", "--speeds", "100:100:1", "--ecc-x=2e-5,-1e-4", "--csv", str(m)]) == 0
    capsys.readouterr()
    assert main(["identify", "--phasors", str(m), "--speed", "100", "--degree", "1",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    doc["residual"] = float("nan")
    text = dumps(doc)
    assert '"residual": null' in text and "NaN" not in text and '"nan"' not in text
    back = Identification.from_dict(json.loads(text))
    assert math.isnan(back.residual) and back.x_coeffs == tuple(doc["x_coeffs"])


def test_campbell_json_counts_modes_from_one(capsys):
    assert main(["campbell", "--max-speed", "200", "--count", "41", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    speeds = np.array(doc["speeds_hz"])
    freq = np.array(doc["frequency_hz"])
    for c in doc["critical_speeds_1x"]:
        assert c["mode"] >= 1
        # mode k is column k - 1: its frequency equals the speed at the crossing
        f = np.interp(c["speed_hz"], speeds, freq[:, c["mode"] - 1])
        assert f == pytest.approx(c["speed_hz"], rel=0.02)


def test_degenerate_pairs_at_standstill(capsys):
    """At standstill every pair is degenerate: any combination of its two modes is a mode, so
    the solver's (planar) pick says nothing about whirl.  Each pair is reported as its
    backward and forward circular whirl."""
    from rotorfe import RotorSystem, campbell, load_model, modes
    from rotorfe.whirl import whirl_components
    system = RotorSystem(load_model("deepthikumar2013"))
    m = modes(system, 0.0, n_modes=8)
    assert list(m.whirl) == ["backward", "forward"] * 4
    w = whirl_components(m.shapes[0::4], m.shapes[1::4])      # u, v rows of every node
    for j in range(8):
        wrong = w.forward[:, j] if j % 2 == 0 else w.backward[:, j]
        assert wrong.max() < 1e-6 * (w.forward[:, j] + w.backward[:, j]).max()   # circular
    assert np.allclose(m.frequency_hz[0::2], m.frequency_hz[1::2], rtol=1e-6)
    assert main(["modal"]) == 0
    rows = [ln.split() for ln in capsys.readouterr().out.splitlines()[2:10]]
    assert [r[4] for r in rows] == ["backward", "forward"] * 4
    cb = campbell(system, 2 * np.pi * np.linspace(0.0, 200.0, 5), n_modes=6)
    # each rigid-body pair crosses 1X once forward and once backward, even on a coarse grid
    low = [c["whirl"] for c in cb.critical_speeds() if c["speed_hz"] < 20]
    assert sorted(low) == ["backward", "backward", "forward", "forward"]


def test_the_core_imports_nothing_of_the_harness():
    import ast
    for path in sorted((ROOT / "fmu_src" / "rotorfe").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.split(".")[0] in ("rotorbal", "matplotlib", "fmpy")
                           for n in names), (path.name, names)


# ------------------------------------------------------------------ the process
def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "harness"), str(ROOT / "fmu_src")])
    return env


def test_broken_pipe_ends_quietly():
    p = subprocess.run(" ".join(f"'{a}'" for a in ROTORBAL)
                       + " response --speeds 10:200:400 --unbalance 7:1e-5:0 | head -n 2",
                       shell=True, capture_output=True, text=True, env=_env(), timeout=120)
    assert len(p.stdout.splitlines()) == 2
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr, p.stderr


def test_ctrl_c_one_line_exit_130(tmp_path):
    out = tmp_path / "never.csv"
    proc = subprocess.Popen(ROTORBAL + ["noise-study", "--bow", "--seeds", "2000",
                                        "--progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(),
                            cwd=tmp_path)
    assert os.read(proc.stderr.fileno(), 1) == b"\r"   # the progress bar: identifying
    proc.send_signal(signal.SIGINT)
    stdout, stderr = (b.decode() for b in proc.communicate(timeout=60))
    assert proc.returncode == 130
    lines = stderr.strip().split("\n")
    assert "noise study [" in lines[0] and "Traceback" not in stderr
    assert lines[1:] == ["rotorbal: interrupted (nothing half-written)"]
    assert stdout == "" and not out.exists()


def test_progress_bar_on_a_terminal_only():
    import io

    from rotorbal.progress import Progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = Progress(10, "noise study", stream=stream)
        for k in range(11):
            bar.update(k, f"{k}/10  ")
        bar.done()
    assert pipe.getvalue() == ""
    frames = tty.getvalue().split("\r")[1:]
    assert len(frames) == 11 and "noise study [" in frames[0] and " 100%  10/10" in frames[-1]


def test_names_moved_out_of_runup_still_import_from_it():
    """The run-up module was split by job (profiles, FMU access, results, simulation); the
    other branches' ``from rotorbal.runup import ...`` keep working, with the same objects."""
    import rotorbal.runup as old
    from rotorbal import fmu_access, profiles, runup_result
    moved = {profiles: ("SpeedProfile", "build_profile", "coast_down", "dwell_profile",
                        "linear_ramp", "parse_dwells", "profile_from_csv"),
             fmu_access: ("FMUInfo", "check_model", "coerce_start_values", "default_fmu",
                          "excites_rotor", "extracted_fmu", "parse_set_options",
                          "read_fmu_info"),
             runup_result: ("RunupResult",)}
    for module, names in moved.items():
        for name in names:
            assert getattr(old, name) is getattr(module, name), name
    assert set(old.__all__) == {n for names in moved.values() for n in names} | {"run_runup"}
