"""Bad rotor definitions and speed grids: one clear error listing every problem."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotorfe import ModelError, RotorSystem, SpeedGridError, UnsupportedRotorError, load_model
from rotorfe import harmonic_response, rotor_from_dict
from rotorbal.cli import main

from conftest import shaft_dict


def _problems(d):
    with pytest.raises(ModelError) as info:
        rotor_from_dict(d, source="bad.toml")
    return info.value.problems, str(info.value)


def test_negative_and_zero_lengths(deepthi_dict):
    deepthi_dict["elements"][0]["length_m"] = -0.018
    deepthi_dict["elements"][1]["length_m"] = 0.0
    problems, msg = _problems(deepthi_dict)
    assert "elements[0].length_m: expected > 0, got -0.018" in problems
    assert "elements[1].length_m: expected > 0, got 0.0" in problems
    assert msg.startswith("bad.toml: 2 problems")


def test_inner_diameter_not_below_outer(deepthi_dict):
    deepthi_dict["elements"][3]["od_m"] = 0.02
    problems, _ = _problems(deepthi_dict)
    assert problems == ["elements[3].od_m: expected > id_m (0.0546), got 0.02"]


def test_unknown_keys_are_rejected_not_dropped(deepthi_dict):
    deepthi_dict["elements"][0]["diameter"] = 0.06
    deepthi_dict["bearings"][1]["kzz_n_m"] = 1.0
    deepthi_dict["colour"] = "red"
    problems, _ = _problems(deepthi_dict)
    assert len(problems) == 3
    assert any(p.startswith("elements[0].diameter: unknown key") for p in problems)
    assert any(p.startswith("bearings[1].kzz_n_m: unknown key") for p in problems)
    assert any(p.startswith("colour: unknown key") for p in problems)


def test_node_outside_the_mesh(deepthi_dict):
    deepthi_dict["discs"][1]["node"] = 13
    deepthi_dict["probes"][0]["node"] = 0
    deepthi_dict["balancing"]["plane_node"] = 40
    problems, _ = _problems(deepthi_dict)
    assert "discs[1].node: expected a node in 1..12, got 13" in problems
    assert "probes[0].node: expected a node in 1..12, got 0" in problems
    assert "balancing.plane_node: expected a node in 1..12, got 40" in problems


def test_nan_and_non_numeric_values(deepthi_dict):
    deepthi_dict["elements"][2]["od_m"] = math.nan
    deepthi_dict["bearings"][0]["kxx_n_m"] = "stiff"
    deepthi_dict["materials"]["steel"]["e_pa"] = math.inf
    problems, _ = _problems(deepthi_dict)
    assert "elements[2].od_m: expected a finite number, got nan" in problems
    assert "bearings[0].kxx_n_m: expected a number, got 'stiff'" in problems
    assert "materials.steel.e_pa: expected a finite number, got inf" in problems


def test_every_problem_reported_at_once(deepthi_dict):
    deepthi_dict["elements"][0]["length_m"] = -1.0
    deepthi_dict["elements"][4]["id_m"] = 0.1
    deepthi_dict["discs"][0]["node"] = 99
    deepthi_dict["schema_version"] = 7
    problems, _ = _problems(deepthi_dict)
    assert len(problems) == 4


def test_rotor_with_no_supports():
    d = shaft_dict(n_el=4)
    d["bearings"] = []
    problems, _ = _problems(d)
    assert problems == ["bearings: the rotor is not supported: expected at least one "
                        "bearing, got none"]


def test_rotor_with_a_single_translational_support_is_not_supported():
    d = shaft_dict(n_el=4, bearings=[{"node": 1, "kxx_n_m": 1e6, "kyy_n_m": 1e6}])
    with pytest.raises(UnsupportedRotorError) as info:
        RotorSystem(rotor_from_dict(d))
    assert "the rotor is not supported" in str(info.value)


def test_bad_toml_file_names_the_file(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("schema_version = 1\nname = \n")
    with pytest.raises(ModelError) as info:
        load_model(f)
    assert "broken.toml" in str(info.value) and "not valid TOML" in str(info.value)


def test_unknown_model_name_lists_the_bundled_ones():
    with pytest.raises(ModelError) as info:
        load_model("no_such_rotor")
    assert "deepthikumar2013" in str(info.value)


@pytest.mark.parametrize("speeds,fragment", [
    ([], "empty grid"),
    ([10.0, 5.0], "strictly increasing"),
    ([1.0, np.nan], "finite"),
])
def test_bad_speed_grids(deepthi, speeds, fragment):
    with pytest.raises(SpeedGridError) as info:
        harmonic_response(deepthi, speeds, np.ones(deepthi.ndof))
    assert fragment in str(info.value)


@pytest.mark.parametrize("grid,fragment", [
    ("200:100:11", "expected STOP > START"),
    ("1:2", "START:STOP:COUNT"),
    ("1:2:0", "COUNT >= 1"),
])
def test_cli_speed_grid_errors(capsys, grid, fragment):
    assert main(["response", "--speeds", grid, "--unbalance", "7:1e-5:0"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_cli_bad_model_file(tmp_path, capsys):
    f = tmp_path / "r.toml"
    f.write_text('schema_version = 1\nname = "r"\n[materials.s]\ne_pa = 2e11\nrho_kg_m3 = 7800\n'
                 'nu = 0.3\n[[elements]]\nlength_m = -1\nod_m = 0.01\nmaterial = "s"\n'
                 '[[bearings]]\nnode = 5\nkxx_n_m = 1e6\n')
    assert main(["modal", str(f)]) == 2
    err = capsys.readouterr().err
    assert "elements[0].length_m: expected > 0, got -1" in err
