"""Closed-form checks of the FE core: beams, Jeffcott rotor, gyroscopic splitting."""

from __future__ import annotations

import numpy as np
import pytest

from rotorfe import RotorSystem, modes, rotor_from_dict

from conftest import build, shaft_dict

E, RHO = 2.1e11, 7850.0


def _bending_hz(system, count):
    """Lowest distinct bending frequencies (one per degenerate x/y pair) at rest."""
    f = modes(system, 0.0).frequency_hz
    f = f[f > 1.0]
    distinct = [f[0]]
    for x in f[1:]:
        if x > distinct[-1] * (1 + 1e-6):
            distinct.append(x)
    return np.array(distinct[:count])


def _section(od):
    area = np.pi * od**2 / 4
    inertia = np.pi * od**4 / 64
    return area, inertia


def pinned_pinned_rayleigh_hz(n, length, od):
    """Pinned-pinned beam with rotary inertia (Rayleigh beam), exact closed form (Hz)."""
    area, inertia = _section(od)
    k = n * np.pi / length
    w2 = E * inertia * k**4 / (RHO * area * (1 + inertia / area * k**2))
    return np.sqrt(w2) / (2 * np.pi)


FREE_FREE_BETA_L = np.array([4.730040745, 7.853204624, 10.995607838])


def free_free_hz(length, od):
    area, inertia = _section(od)
    return FREE_FREE_BETA_L**2 / length**2 * np.sqrt(E * inertia / (RHO * area)) / (2 * np.pi)


@pytest.mark.parametrize("n_el", [20])
def test_pinned_pinned_first_three_within_0p1_percent(n_el):
    system = build(shaft_dict(n_el=n_el))
    fe = _bending_hz(system, 3)
    exact = np.array([pinned_pinned_rayleigh_hz(n, 1.0, 0.02) for n in (1, 2, 3)])
    err = np.abs(fe - exact) / exact
    assert err.max() < 1e-3, (fe, exact, err)


def test_pinned_pinned_converges_with_mesh():
    exact = np.array([pinned_pinned_rayleigh_hz(n, 1.0, 0.02) for n in (1, 2, 3)])
    errors = [np.abs(_bending_hz(build(shaft_dict(n_el=n)), 3) - exact) / exact
              for n in (4, 8, 16)]
    for coarse, fine in zip(errors, errors[1:]):
        assert np.all(fine < coarse)
    # Cubic Hermite elements: eigenvalue error falls by about 2^4 per halving of h.
    assert errors[1][2] / errors[2][2] > 8


def _free_free(n_el):
    # No supports: a single bearing of negligible stiffness keeps the model valid, and
    # require_support=False admits the rigid-body modes.  Slender (10 mm on 1 m) so that
    # rotary inertia, which the Euler-Bernoulli closed form omits, stays below 0.04 %.
    d = {**shaft_dict(n_el=n_el, od=0.01),
         "bearings": [{"node": 1, "kxx_n_m": 1e-30, "kyy_n_m": 1e-30}]}
    return _bending_hz(RotorSystem(rotor_from_dict(d), require_support=False), 3)


def test_free_free_first_three_within_0p1_percent():
    fe = _free_free(20)
    exact = free_free_hz(1.0, 0.01)
    err = np.abs(fe - exact) / exact
    assert err.max() < 1e-3, (fe, exact, err)


def test_free_free_converges_with_mesh():
    # Discretisation error against a very fine mesh (the closed form differs from the FE
    # limit by the rotary-inertia term, so convergence is measured against the FE limit).
    limit = _free_free(80)
    errors = [np.abs(_free_free(n) - limit) / limit for n in (5, 10, 20)]
    for coarse, fine in zip(errors, errors[1:]):
        assert np.all(fine < coarse)
    assert errors[1][2] / errors[2][2] > 8


def test_jeffcott_first_critical_within_0p5_percent():
    # Nearly massless slender shaft (rho 1 kg/m^3), central 10 kg disc, rigid pinned supports:
    # w = sqrt(48 E I / (m L^3)); the critical equals the natural frequency (no gyroscopic
    # coupling at the centre of a symmetric rotor).
    length, od, mass = 0.8, 0.025, 10.0
    d = shaft_dict(n_el=8, length=length, od=od, rho=1.0,
                   discs=[{"node": 5, "mass_kg": mass, "polar_inertia_kg_m2": 0.05,
                           "diametral_inertia_kg_m2": 0.025}])
    system = build(d)
    _, inertia = _section(od)
    exact = np.sqrt(48 * E * inertia / (mass * length**3)) / (2 * np.pi)
    from rotorfe import campbell
    cb = campbell(system, 2 * np.pi * np.linspace(0, 1.5 * exact, 61), n_modes=4)
    crit = [c["speed_hz"] for c in cb.critical_speeds() if c["whirl"] == "forward"]
    assert crit, cb.critical_speeds()
    assert abs(crit[0] - exact) / exact < 5e-3, (crit, exact)


def _overhang_analytic(a, b, od, mass, ip, idiam, speed):
    """Disc on a massless pinned-pinned shaft at distance a (b to the other end).

    Flexibility of the disc station (force and moment): 1/(3 E I L) [[a^2 b^2, a b (b - a)],
    [a b (b - a), L^2 - 3 a b]].  Whirl at frequency w with spin W: forward
    (k11 - m w^2)(k22 - Id w^2 + Ip W w) = k12^2; backward with -Ip W w.
    """
    _, inertia = _section(od)
    length = a + b
    flex = np.array([[a * a * b * b, a * b * (b - a)], [a * b * (b - a), length**2 - 3 * a * b]])
    k = np.linalg.inv(flex / (3 * E * inertia * length))
    k11, k12, k22 = k[0, 0], k[0, 1], k[1, 1]
    out = {}
    for name, sgn in (("forward", 1.0), ("backward", -1.0)):
        # (k11 - m w^2)(k22 - Id w^2 + s Ip W w) - k12^2 = 0, a quartic in w.
        p1 = np.array([-mass, 0.0, k11])
        p2 = np.array([-idiam, sgn * ip * speed, k22])
        poly = np.polymul(p1, p2)
        poly[-1] -= k12**2
        r = np.roots(poly)
        r = np.sort(r[(np.abs(r.imag) < 1e-6 * np.abs(r)) & (r.real > 0)].real)
        out[name] = r / (2 * np.pi)
    return out


def test_gyroscopic_splitting_matches_analytic_disc_on_massless_shaft():
    length, od = 1.0, 0.03
    a = 0.25
    mass, ip, idiam = 20.0, 0.4, 0.2
    speed = 2 * np.pi * 50.0
    d = shaft_dict(n_el=8, length=length, od=od, rho=1e-3,
                   discs=[{"node": 3, "mass_kg": mass, "polar_inertia_kg_m2": ip,
                           "diametral_inertia_kg_m2": idiam}])
    system = build(d)
    m = modes(system, speed, n_modes=4)
    exact = _overhang_analytic(a, length - a, od, mass, ip, idiam, speed)
    fwd = np.sort(m.frequency_hz[m.whirl == "forward"])[:2]
    bwd = np.sort(m.frequency_hz[m.whirl == "backward"])[:2]
    assert len(fwd) == 2 and len(bwd) == 2, m.whirl
    np.testing.assert_allclose(fwd, exact["forward"][:2], rtol=1e-3)
    np.testing.assert_allclose(bwd, exact["backward"][:2], rtol=1e-3)
    # The split is real: the conical pair separates by far more than the tolerance.
    assert fwd[1] - bwd[1] > 0.05 * bwd[1]
