"""README's headline figures are recomputed here, so README and code cannot drift.

Each figure is read from README.md (the sentence or table as written) and compared with the
library's result to the precision printed.  The balancing-demo table, the reproduction and
the benchmarks are checked elsewhere (test_balance_workflow, test_reproduce) or are machine
dependent (bench).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from rotorbal.balancing.study import noise_study, paper_size_truth
from rotorfe import RotorSystem, load_model, modes
from rotorfe.forcing import Excitation

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def _find(pattern):
    """Numbers of the first match of ``pattern``; a space in it matches any whitespace (README
    lines wrap)."""
    m = re.search(pattern.replace(" ", r"\s+"), README)
    assert m, f"README no longer says {pattern!r}: update the sentence and this test together"
    return [float(g) for g in m.groups()]


@pytest.fixture(scope="module")
def system():
    return RotorSystem(load_model("deepthikumar2013"))


def test_modal_table(system):
    rows = re.findall(r"^\| (cylindrical|conical|first bending|second bending) \| ([\d.]+) \| "
                      r"([\d.]+) \| ([\d.]+) \| ([+-][\d.]+) % \|$", README, re.M)
    assert [r[0] for r in rows] == ["cylindrical", "conical", "first bending", "second bending"]
    m = modes(system, 0.0, n_modes=8)
    for (name, published, damped, undamped, diff), k in zip(rows, (0, 2, 4, 6)):
        assert float(damped) == pytest.approx(m.frequency_hz[k], abs=0.005), name
        assert float(undamped) == pytest.approx(m.natural_frequency_hz[k], abs=0.005), name
        got = 100 * (m.natural_frequency_hz[k] / float(published) - 1)
        assert float(diff) == pytest.approx(got, abs=0.05), name


def test_noise_study_figures(system):
    mean, worst, mean_rel, worst_rel = _find(
        r"the resultant Norm error is ([\d.]+) % mean, ([\d.]+) % worst \(([\d.]+) / ([\d.]+) % "
        r"with relative weights\)")
    bias, = _find(r"slow-roll subtraction is biased by ([\d.]+) % on the Norm")
    round_trip, = _find(r"Round trip without noise: the coefficients come back to within "
                        r"([\d.e-]+) \(rounding")
    truth = paper_size_truth(system.rotor.length)
    ecc = Excitation(ecc_x=truth.ecc_x, ecc_y=truth.ecc_y)
    for weighting, (m_pct, w_pct) in (("uniform", (mean, worst)),
                                      ("relative", (mean_rel, worst_rel))):
        clean, noisy = noise_study(system, truth=ecc, levels=((0.0, 0.0), (0.02, 2.0)),
                                   seeds=range(50), weighting=weighting).rows
        assert 100 * noisy.norm_error_mean == pytest.approx(m_pct, abs=0.05), weighting
        assert 100 * noisy.norm_error_max == pytest.approx(w_pct, abs=0.05), weighting
        assert clean.coeff_error_max < round_trip
    sub, joint = noise_study(system, truth=truth, levels=((0.0, 0.0),), slow_roll_hz=20.0,
                             methods=("subtract", "joint"), seeds=range(1)).rows
    assert 100 * sub.norm_error_mean == pytest.approx(bias, abs=0.5)
    assert joint.norm_error_max < 1e-9                   # "the joint fit is exact"
    assert np.isfinite(joint.condition_number_scaled)
