"""The bundled models against published figures; harmonic response two ways; options."""

from __future__ import annotations

import numpy as np
import pytest

from rotorfe import (Excitation, PointUnbalance, RotorSystem, campbell, forcing_vectors,
                     harmonic_response, harmonic_response_block, list_models, load_model,
                     modes)
from rotorfe.harmonic import dynamic_stiffness

from conftest import build, shaft_dict


def test_every_bundled_model_loads_and_assembles():
    names = list_models()
    assert {"deepthikumar2013", "friswell2010_ex5_9_1", "uniform_shaft"} <= set(names)
    for name in names:
        system = RotorSystem(load_model(name))
        assert system.M.shape == (system.ndof, system.ndof)
        np.testing.assert_allclose(system.M, system.M.T, atol=1e-15)
        np.testing.assert_allclose(system.K_shaft, system.K_shaft.T, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(system.G, -system.G.T, atol=1e-15)


def test_deepthikumar_table1_geometry(deepthi):
    rotor = deepthi.rotor
    assert rotor.n_nodes == 12 and len(rotor.elements) == 11
    assert rotor.length == pytest.approx(1.198, abs=1e-12)
    assert [p.node for p in rotor.probes] == [1, 4, 7, 9, 12]
    assert sorted(b.node for b in rotor.bearings) == [1, 12]
    assert rotor.balancing.plane_node == 1
    assert rotor.balancing.operating_speed_hz == 180.0
    lim = {(l.node, l.condition): l.allowable for l in rotor.balancing.limits}
    assert lim[(7, "first_critical")] == pytest.approx(200e-6)
    assert lim[(1, "slow_roll")] == pytest.approx(400e-6)
    # A steel tube of these sections weighs about 2.07 kg (the paper says 3.16 kg).
    assert rotor.shaft_mass == pytest.approx(2.07, abs=0.01)


def test_deepthikumar_table2_bending_modes(deepthi):
    ref = deepthi.rotor.reference.modes[0]
    m = modes(deepthi, 0.0)
    f = np.unique(np.round(m.frequency_hz, 6))
    bending = f[m.shaft_energy_fraction[np.searchsorted(np.round(m.frequency_hz, 6), f)] > 0.5]
    first, second = bending[:2]
    assert abs(first - ref.frequency_hz[2]) / ref.frequency_hz[2] < 0.03
    assert abs(second - ref.frequency_hz[3]) / ref.frequency_hz[3] < 0.08
    # The rigid-body modes do not match the printed support data, and we say so.
    rigid = f[:2]
    assert np.all(np.abs(rigid - np.array(ref.frequency_hz[:2])) / np.array(ref.frequency_hz[:2]) > 0.1)
    assert "do not tune" in deepthi.rotor.reference.notes.lower() or \
        "not tune" in deepthi.rotor.reference.notes.lower()


@pytest.mark.parametrize("which", [0, 1])
def test_friswell_example_5_9_1_matches_the_book(which):
    system = RotorSystem(load_model("friswell2010_ex5_9_1"))
    ref = system.rotor.reference.modes[which]
    m = modes(system, 2 * np.pi * ref.speed_hz, n_modes=len(ref.frequency_hz))
    np.testing.assert_allclose(m.frequency_hz, ref.frequency_hz, rtol=2e-3)


def test_timoshenko_lowers_frequencies_of_a_stubby_shaft():
    eb = modes(build(shaft_dict(n_el=20, od=0.1)), 0.0).frequency_hz
    ti = modes(build(shaft_dict(n_el=20, od=0.1, timoshenko=True)), 0.0).frequency_hz
    assert np.all(ti[:6] < eb[:6])
    # Slender shaft: shear is negligible.
    eb = modes(build(shaft_dict(n_el=20, od=0.005)), 0.0).frequency_hz
    ti = modes(build(shaft_dict(n_el=20, od=0.005, timoshenko=True)), 0.0).frequency_hz
    np.testing.assert_allclose(ti[:4], eb[:4], rtol=1e-4)


def test_harmonic_response_two_ways_agree(deepthi):
    exc = Excitation(ecc_x=(1e-5, -2e-5, 1e-5), ecc_y=(-3e-6, 0.0, 4e-6),
                     bow_x=(0.0, 1e-4, -1e-4), points=(PointUnbalance(7, 2e-5, 1.0),))
    fv = forcing_vectors(deepthi, exc)
    speeds = 2 * np.pi * np.linspace(1.0, 200.0, 41)
    q1 = harmonic_response(deepthi, speeds, fv)
    q2 = harmonic_response_block(deepthi, speeds, fv)
    rel = np.abs(q1 - q2).max(axis=1) / np.abs(q1).max(axis=1)
    d = dynamic_stiffness(deepthi, speeds)
    cond = np.linalg.cond(d)
    # Everywhere the agreement is within the forward-error bound of a backward-stable solve,
    # eps * cond(D) (cond(D) reaches 1e9-1e10 near the soft-support rigid-body modes, ~5.6 Hz,
    # and the first bending critical, ~165 Hz).  Where D(w) is reasonably conditioned (cond <
    # 1e9: most of the grid) the two paths agree far better than that bound: measured 1.06e-9
    # with numpy 2.4.6 / scipy 1.17.1 (below 1e-9 with earlier releases), where the bound
    # allows 2.2e-7.
    good = cond < 1e9
    assert good.sum() >= 25
    assert rel[good].max() < 1e-8, rel[good].max()
    assert np.all(rel <= np.finfo(float).eps * cond), (rel, cond)
    # And the complex solution satisfies D(w) Q = F.
    # Backward error of the complex solve: |D Q - F| / (|D| |Q|) at machine-precision level.
    res = np.einsum("kij,kj->ki", d, q1) - fv.phasor(speeds)
    scale = np.linalg.norm(d, 2, axis=(1, 2)) * np.linalg.norm(q1, axis=1)
    assert (np.linalg.norm(res, axis=1) / scale).max() < 1e-13
    # The bow-shifted load gives the same response as the plain phasor load.
    q3 = harmonic_response(deepthi, speeds, fv.phasor)
    assert (np.abs(q3 - q1).max(axis=1) / np.abs(q1).max(axis=1)).max() < 1e-7


def test_speed_dependent_bearing_table_is_interpolated():
    d = shaft_dict(n_el=6, bearings=[
        {"node": 1, "speed_hz": [0.0, 100.0], "kxx_n_m": [1e6, 3e6], "kyy_n_m": 2e6},
        {"node": 7, "kxx_n_m": 1e6, "kyy_n_m": 1e6}])
    system = build(d)
    k50, _ = system.rotor.bearings[0].coefficients(2 * np.pi * 50)
    assert k50[0, 0] == pytest.approx(2e6) and k50[1, 1] == pytest.approx(2e6)
    k200, _ = system.rotor.bearings[0].coefficients(2 * np.pi * 200)
    assert k200[0, 0] == pytest.approx(3e6)  # held outside the table
    assert system.K(2 * np.pi * 50)[0, 0] - system.K_shaft[0, 0] == pytest.approx(2e6)
    q = harmonic_response(system, 2 * np.pi * np.array([10.0, 50.0]), np.ones(system.ndof))
    q2 = harmonic_response_block(system, 2 * np.pi * np.array([10.0, 50.0]), np.ones(system.ndof))
    np.testing.assert_allclose(q, q2, rtol=1e-9)


def test_rayleigh_damping_gives_beta_w_over_2():
    beta = 1e-5
    system = build(shaft_dict(n_el=20, damping={"rayleigh_beta_s": beta}))
    m = modes(system, 0.0, n_modes=4)
    wn = np.abs(m.eigenvalues)
    np.testing.assert_allclose(m.damping_ratio, beta * wn / 2, rtol=1e-3)


def test_modal_damping_ratio_on_free_shaft_modes():
    # Soft supports: the bending modes are close to the free-free shaft modes, which carry
    # the requested modal damping.
    d = shaft_dict(n_el=20, bearings=[{"node": 1, "kxx_n_m": 1.0, "kyy_n_m": 1.0},
                                      {"node": 21, "kxx_n_m": 1.0, "kyy_n_m": 1.0}],
                   damping={"modal_ratio": 0.02})
    m = modes(build(d), 0.0)
    bending = m.shaft_energy_fraction > 0.99
    np.testing.assert_allclose(m.damping_ratio[bending][:4], 0.02, rtol=1e-3)


def test_whirl_directions_and_critical_speeds(deepthi):
    cb = campbell(deepthi, 2 * np.pi * np.linspace(0, 200, 81), n_modes=6)
    crit = cb.critical_speeds()
    fwd = [c for c in crit if c["whirl"] == "forward" and c["speed_hz"] > 100]
    assert fwd, crit
    c = fwd[0]["speed_hz"]
    # At a 1X critical speed the tracked mode's frequency equals the speed.
    m = modes(deepthi, 2 * np.pi * c)
    assert np.min(np.abs(m.frequency_hz - c)) / c < 5e-3
    # Gyroscopic stiffening: forward branch above backward at speed for the bending pair.
    m = modes(deepthi, 2 * np.pi * 150)
    bend = (m.shaft_energy_fraction > 0.5)
    f = m.frequency_hz[bend][:2]
    w = m.whirl[bend][:2]
    assert set(w) == {"forward", "backward"}
    assert f[list(w).index("forward")] > f[list(w).index("backward")]


def test_chain_solve_matches_dense_solve(deepthi):
    exc = Excitation(ecc_x=(1e-5, 2e-5), bow_y=(0.0, 5e-5), points=(PointUnbalance(4, 1e-5, 2.0),))
    fv = forcing_vectors(deepthi, exc)
    speeds = 2 * np.pi * np.linspace(2.0, 200.0, 57)
    chain = harmonic_response(deepthi, speeds, fv, method="chain")
    dense = harmonic_response(deepthi, speeds, fv, method="dense")
    cond = np.linalg.cond(dynamic_stiffness(deepthi, speeds))
    rel = np.abs(chain - dense).max(axis=1) / np.abs(dense).max(axis=1)
    assert np.all(rel <= np.finfo(float).eps * cond)
    assert np.median(rel) < 1e-8


def test_modal_damping_falls_back_to_the_dense_solve():
    # Modal damping couples every node: not a chain, so "chain" is refused and "auto" is dense.
    system = build(shaft_dict(n_el=6, damping={"modal_ratio": 0.01}))
    speeds = 2 * np.pi * np.array([10.0, 20.0])
    f = np.zeros(system.ndof, dtype=complex)
    f[system.dof(4, "u")] = 1.0
    with pytest.raises(ValueError, match="not block-tridiagonal"):
        harmonic_response(system, speeds, f, method="chain")
    q1 = harmonic_response(system, speeds, f)
    q2 = harmonic_response_block(system, speeds, f)
    assert (np.abs(q1 - q2).max(axis=1) / np.abs(q1).max(axis=1)).max() < 1e-9
