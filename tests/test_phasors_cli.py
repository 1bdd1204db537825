"""``rotorbal phasors`` command line: round trip through CSV files, options, bad input."""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

from rotorbal.cli import main
from rotorbal.commands import phasors as phasors_command
from rotorbal.phasor_io import read_phasor_csv
from rotorfe.phasor import to_amp_lag

FS = 10_000.0
A_UM, LAG_DEG = (40.0, 25.0), (70.0, 340.0)      # probes n3x, n3y


def write_run(path, *, f=None, unit_scale=1.0, pulse=False):
    """A CSV run: time (s), keyphasor (timestamp s or pulse V), probes n3x/n3y (unit_scale per um).

    Speed profile ``f`` (Hz, piecewise linear): default 20 Hz for 1 s then a 20 Hz/s ramp to 40.
    """
    rng = np.random.default_rng(42)
    t = np.arange(0.0, 2.0, 1.0 / FS)
    f = np.interp(t, [0, 1, 2], [20, 20, 40]) if f is None else f(t)
    theta = 2 * np.pi * np.concatenate(([0], np.cumsum(0.5 * (f[1:] + f[:-1]) / FS)))
    cols = {"time": t}
    if pulse:
        psi = np.mod(theta + np.pi, 2 * np.pi) - np.pi
        cols["kp"] = 2.0 * (np.tanh(psi / 0.1) - np.tanh((psi - 0.8) / 0.1))
    else:
        marks = np.interp(2 * np.pi * np.arange(int(theta[-1] / (2 * np.pi)) + 1), theta, t)
        cols["kp"] = marks[np.searchsorted(marks, t, side="right") - 1]
    for name, a, lag in zip(("n3x", "n3y"), A_UM, LAG_DEG):
        um = a * np.cos(theta - np.deg2rad(lag)) + 0.01 * a * rng.standard_normal(t.size)
        cols[name] = um * unit_scale
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        w.writerows(np.column_stack(list(cols.values())).tolist())
    return path


def read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def check_rows(rows, tol_amp=0.005, tol_deg=0.5):
    for r in rows:
        k = ("n3x", "n3y").index(r["probe"])
        assert float(r["amplitude_um"]) == pytest.approx(A_UM[k], rel=tol_amp)
        assert abs((float(r["phase_deg"]) - LAG_DEG[k] + 180) % 360 - 180) < tol_deg


BASE = ["--time", "time", "--keyphasor", "kp", "--probes", "n3x,n3y", "--probe-unit", "um"]


def test_round_trip_through_the_real_cli(tmp_path, capsys):
    data = write_run(tmp_path / "run.csv")
    out = tmp_path / "phasors.csv"
    code = main(["phasors", str(data), *BASE, "--out", str(out)])
    assert code == 0
    rows = read(out)
    assert list(rows[0]) == ["node", "direction", "speed_hz", "amplitude_um", "phase_deg",
                             "probe", "time_s", "revs", "residual_um"]
    assert {(r["probe"], r["node"], r["direction"]) for r in rows} == {("n3x", "3", "x"),
                                                                     ("n3y", "3", "y")}
    speeds = np.array([float(r["speed_hz"]) for r in rows if r["probe"] == "n3x"])
    times = np.array([float(r["time_s"]) for r in rows if r["probe"] == "n3x"])
    assert speeds.size == 49                               # 50 revs in 2 s; the 50th mark is just past the last sample
    assert np.allclose(speeds, np.interp(times, [0, 1, 2], [20, 20, 40]), atol=0.05)
    check_rows(rows)
    printed = capsys.readouterr().out
    assert "max_amp_um" in printed and "n3x" in printed and str(out) in printed


def test_dwells_slow_roll_map_and_solver_file(tmp_path, capsys):
    data = write_run(tmp_path / "run.csv")
    out, solver = tmp_path / "dwell.csv", tmp_path / "solver.csv"
    code = main(["phasors", str(data), *BASE, "--map", "n3x=5:y", "--dwells",
                 "--out", str(out), "--solver-out", str(solver)])
    assert code == 0
    rows = read(out)
    assert len(rows) == 2                                  # one dwell (20 Hz), two probes
    assert {(r["probe"], r["node"], r["direction"]) for r in rows} == {("n3x", "5", "y"),
                                                                     ("n3y", "3", "y")}
    assert float(rows[0]["speed_hz"]) == pytest.approx(20.0, abs=1e-3)
    check_rows(rows, tol_amp=0.001, tol_deg=0.1)
    pset = read_phasor_csv(solver)
    assert pset.probes() == ((3, "y"), (5, "y"))
    amp, lag = to_amp_lag(pset.value(5, "y", pset.speeds_hz[0]))
    assert amp == pytest.approx(A_UM[0] * 1e-6, rel=1e-3)
    # slow roll at 20 Hz: the (speed-independent) signal vanishes everywhere
    comp = tmp_path / "comp.csv"
    assert main(["phasors", str(data), *BASE, "--slow-roll", "20", "--slow-roll-band", "0.1",
                 "--out", str(comp)]) == 0
    rows = read(comp)
    assert max(float(r["amplitude_um"]) for r in rows) < 0.01 * max(A_UM)
    assert {r["slow_roll_speed_hz"] for r in rows} == {"20"}
    assert "slow roll at 20 Hz subtracted" in capsys.readouterr().out


def test_volt_probes_with_sensitivity_and_pulse_keyphasor(tmp_path):
    data = write_run(tmp_path / "run.csv", unit_scale=7.87e-3, pulse=True)  # V at 7.87 mV/um
    out = tmp_path / "v.csv"
    args = ["phasors", str(data), "--time", "time", "--keyphasor", "kp", "--keyphasor-kind",
            "pulse", "--threshold", "2.0", "--probes", "n3x,n3y", "--probe-unit", "V",
            "--sensitivity", "7.87", "--revs", "2", "--out", str(out)]
    assert main(args) == 0
    rows = read(out)
    assert {r["revs"] for r in rows} == {"2"}
    check_rows(rows)


def test_volt_probes_without_sensitivity_are_refused(tmp_path, capsys):
    data = write_run(tmp_path / "run.csv")
    out = tmp_path / "v.csv"
    code = main(["phasors", str(data), "--time", "time", "--keyphasor", "kp", "--probes", "n3x",
                 "--probe-unit", "V", "--out", str(out)])
    assert code == 2
    assert "needs the probe sensitivity in mV/um" in capsys.readouterr().err
    assert not out.exists()


def test_bad_input_leaves_an_existing_output_untouched(tmp_path, capsys):
    data = write_run(tmp_path / "run.csv")
    out = tmp_path / "keep.csv"
    out.write_text("old\n")
    code = main(["phasors", str(data), "--time", "time", "--keyphasor", "kp",
                 "--probes", "n3x,n9y", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert "run.csv: column(s) 'n9y' not found" in err
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv", "run.csv"]


def test_too_few_marks_and_bad_options_are_reported(tmp_path, capsys):
    data = write_run(tmp_path / "run.csv", f=lambda t: 0.2 + 0 * t)    # 0.4 rev in 2 s
    out = tmp_path / "x.csv"
    assert main(["phasors", str(data), *BASE, "--out", str(out)]) == 2
    assert "found 1 mark(s); expected at least 2" in capsys.readouterr().err
    assert main(["phasors", str(data), *BASE, "--threshold", "1", "--out", str(out)]) == 2
    assert "apply to --keyphasor-kind pulse only" in capsys.readouterr().err
    assert main(["phasors", str(data), *BASE, "--map", "n3x", "--out", str(out)]) == 2
    assert "expected COL=NODE:DIR" in capsys.readouterr().err
    assert main(["phasors", str(data), *BASE, "--out", str(tmp_path / "no" / "x.csv")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not out.exists()


def test_register_on_a_private_parser(tmp_path):
    parser = argparse.ArgumentParser(prog="t")
    phasors_command.register(parser.add_subparsers(dest="command"))
    data = write_run(tmp_path / "run.csv")
    out = tmp_path / "p.csv"
    args = parser.parse_args(["phasors", str(data), *BASE, "--out", str(out)])
    assert args.func(args) == 0
    check_rows(read(out))
