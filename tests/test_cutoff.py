"""The export's automatic cutoff (rotorfe.export.choose_cutoff, ``cutoff_hz="auto"``): the
high-mode share against a closed form and a second method, the choice it makes for the
bundled and stiff-bearing rotors, its warning, and explicit cutoffs honoured."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.linalg

from conftest import shaft_dict
from reference_integrator import deepthikumar_with_bearings
from rotorfe import RotorSystem, load_model, rotor_from_dict
from rotorfe.export import (HIGH_MODE_SHARE, MAX_AUTO_CUTOFF_HZ, ExportError, choose_cutoff,
                            criterion_loads, decode, export_model, high_mode_share,
                            output_rows, reduced_basis)

TWO_PI = 2.0 * math.pi


def dropped_mode_share(system, n_keep, loads=None, rows=None):
    """Second method: the residual flexibility as the sum over the modes left out,
    ``sum_{k > n} phi_k phi_k^T / omega_k^2`` (every mode of the dense eigenproblem), against
    the static response as the sum over all modes; no K^-1."""
    k0 = system.K(0.0)
    w2, phi = scipy.linalg.eigh(0.5 * (k0 + k0.T), system.M)
    f = criterion_loads(system) if loads is None else loads
    rows = output_rows(system)[0] if rows is None else rows
    contrib = phi[rows][:, :, None] * ((phi.T @ f) / w2[:, None])[None, :, :]
    static = contrib.sum(axis=1)
    resid = contrib[:, n_keep:].sum(axis=1)
    return np.linalg.norm(resid, axis=1) / np.linalg.norm(static, axis=1)


def stiff(k):
    return deepthikumar_with_bearings(k)


def test_share_matches_the_pinned_beam_closed_form():
    """A uniform pinned-pinned shaft (1e12 N/m supports, 80 elements), a unit force at midspan
    seen at midspan: mode n carries 2 L^3 / (EI pi^4 n^4) of the deflection L^3 / (48 EI)
    (odd n; rotary inertia changes the frequencies, not the modes' static parts), so keeping
    the modes up to n leaves 1 - 96 / pi^4 sum_{odd m <= n} m^-4.  (The FE modes converge
    as h^4: 20 elements give 7e-4 relative at n = 3, 80 elements 2e-6.)"""
    d = shaft_dict(n_el=80)
    d["probes"] = [{"node": 41}]
    system = RotorSystem(rotor_from_dict(d))
    mid = system.dof(41, "u")
    load = np.zeros((system.ndof, 1))
    load[mid, 0] = 1.0
    for cutoff_hz, n_top in ((100.0, 1), (500.0, 3), (1200.0, 5)):
        phi, omega = reduced_basis(system, cutoff_hz)
        assert phi.shape[1] == 2 * n_top          # x and y of modes 1..n_top
        share = high_mode_share(system, phi, omega, load, [mid])[0]
        want = 1.0 - 96.0 / math.pi ** 4 * sum(m ** -4.0 for m in range(1, n_top + 1, 2))
        assert share == pytest.approx(want, rel=5e-5), (cutoff_hz, share, want)


@pytest.mark.parametrize("stiffness, cutoff_hz", [(5e8, 3000.0), (5e8, 12000.0),
                                                   (5e7, 3000.0), (None, 3000.0)])
def test_share_equals_the_sum_over_the_dropped_modes(stiffness, cutoff_hz):
    system = RotorSystem(load_model("deepthikumar2013")) if stiffness is None else stiff(stiffness)
    phi, omega = reduced_basis(system, cutoff_hz)
    got = high_mode_share(system, phi, omega)
    want = dropped_mode_share(system, phi.shape[1])
    # the bundled rotor's shares are at its rounding floor, ~1e-7 to 1e-6 by either method:
    # K couples a 1e8 N/m shaft with 1.5e3 N/m bearings (cond K); 1e-6 is 1/2000 of the bound
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)


def fine_mesh():
    from rotorbal.bench.step import _fine_system
    return _fine_system()


@pytest.mark.parametrize("model", ["deepthikumar2013", "friswell2010_ex5_9_1", "fine"])
def test_the_bundled_rotors_keep_their_3_khz_modes(tmp_path, model):
    """deepthikumar2013 (also meshed 10x finer) and friswell2010: the default export is the
    explicit 3 kHz export, byte for byte (the same modes, so no figure of the default FMU
    moves; the 444-DOF mesh's sparse eigensolver starts from a random vector, so there the
    frequencies agree to its rounding, ~1e-6), and the share there is within the bound by
    the second method."""
    system = fine_mesh() if model == "fine" else RotorSystem(load_model(model))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # friswell: the half-width warning
        auto = export_model(system, tmp_path / "auto.rsm")
        fixed = export_model(system, tmp_path / "fixed.rsm", cutoff_hz=3000.0)
    arrays, want = decode(auto.read_bytes()), decode(fixed.read_bytes())
    if model == "fine":
        np.testing.assert_allclose(arrays["omega"], want["omega"], rtol=1e-5)
    else:
        assert auto.read_bytes() == fixed.read_bytes()
    n3 = reduced_basis(system, 3000.0)[0].shape[1]
    assert arrays["phi"].shape[1] == n3 and arrays["options"][0] == 3000.0
    if system.ndof <= 200:
        assert dropped_mode_share(system, n3).max() <= HIGH_MODE_SHARE


@pytest.mark.parametrize("stiffness", [5e6, 5e7, 5e8])
def test_stiff_bearings_get_the_lowest_cutoff_that_meets_the_share(tmp_path, stiffness):
    """The choice meets the criterion by the second method, one distinct frequency fewer
    does not (or it is 3 kHz), and the exported file holds that cutoff and those modes."""
    system = stiff(stiffness)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        c = choose_cutoff(system)
    assert not [w for w in rec if "no cutoff below" in str(w.message)]
    assert c.met and c.cutoff_hz >= 3000.0
    k0 = system.K(0.0)
    w2 = scipy.linalg.eigh(0.5 * (k0 + k0.T), system.M, eigvals_only=True)
    freq = np.sqrt(w2) / TWO_PI
    assert c.n_modes == int(np.sum(freq < c.cutoff_hz))
    assert dropped_mode_share(system, c.n_modes).max() <= HIGH_MODE_SHARE
    if c.cutoff_hz > 3000.0:
        fewer = int(np.sum(freq < freq[c.n_modes - 1] * (1 - 1e-6)))
        assert dropped_mode_share(system, fewer).max() > HIGH_MODE_SHARE
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # the half-width warning
        arrays = decode(export_model(system, tmp_path / "k.rsm").read_bytes())
    assert arrays["options"][0] == c.cutoff_hz
    assert arrays["phi"].shape[1] == c.n_modes


def test_stiffer_bearings_need_more_modes():
    counts = [choose_cutoff(stiff(k)).n_modes for k in (5e6, 5e7, 5e8)]
    assert counts == sorted(counts) and counts[-1] > counts[0]


def test_near_rigid_supports_warn_and_keep_the_lowest_cutoff():
    """uniform_shaft's journals sit on 1e12 N/m: their static response lives in bearing modes
    far above 30 kHz, so no cutoff meets the share; raising it does not help, so the export
    keeps 3 kHz (the modes of an explicit 3 kHz) and says so.  The rotor is isotropic: the x
    and y rows share the worst share to rounding, so the warning may name either."""
    system = RotorSystem(load_model("uniform_shaft"))
    with pytest.warns(RuntimeWarning, match="no cutoff below 30000 Hz.*bearing1_[xy]") as rec:
        c = choose_cutoff(system)
    assert len(rec) == 1
    assert not c.met and c.cutoff_hz == 3000.0
    assert c.n_modes == reduced_basis(system, 3000.0)[0].shape[1]
    k0 = system.K(0.0)
    w2 = scipy.linalg.eigh(0.5 * (k0 + k0.T), system.M, eigvals_only=True)
    at_max = int(np.sum(np.sqrt(w2) / TWO_PI < MAX_AUTO_CUTOFF_HZ))
    best = dropped_mode_share(system, at_max).max()
    assert best > HIGH_MODE_SHARE
    assert c.share == pytest.approx(dropped_mode_share(system, c.n_modes).max(), rel=1e-6)
    assert c.share <= 2.0 * best


def test_an_explicit_cutoff_is_honoured_and_a_bad_one_refused(tmp_path):
    system = stiff(5e8)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        arrays = decode(export_model(system, tmp_path / "k.rsm", cutoff_hz=3000.0).read_bytes())
    assert not [w for w in rec if "no cutoff below" in str(w.message)]
    assert arrays["options"][0] == 3000.0
    assert arrays["phi"].shape[1] == reduced_basis(system, 3000.0)[0].shape[1]
    assert arrays["phi"].shape[1] < choose_cutoff(system).n_modes
    for bad in ("automatic", float("inf"), 0.0, True):
        with pytest.raises(ExportError, match="cutoff_hz: expected 'auto' or a finite"):
            export_model(system, tmp_path / "bad.rsm", cutoff_hz=bad)
    assert not (tmp_path / "bad.rsm").exists()
