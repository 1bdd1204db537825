"""RotorBearing FMU behaviour as a co-simulation unit: bad values give fmi2Error with a
message naming them, FMU state save/restore, independent instances, reset, inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error

from fmu_driver import PROBES, TWO_PI, Fmu, column
from fmu_fixture import fmu_path

PARAMS = {"ecc_x_0": 2e-5, "unbalance1_node": 7, "unbalance1_mass_radius": 2e-5}


@pytest.fixture(scope="module")
def fmu():
    return fmu_path()


def errors(f):
    return [text for status, text in f.messages if status >= fmi2Error]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_speed_gives_fmi2error_and_is_not_accepted(fmu, value):
    with Fmu(fmu, params=PARAMS, speed=600.0) as f:
        f.step(1e-3)
        before = f.outputs()
        with pytest.raises(FMICallException) as info:
            f.slave.setReal([f.vr["speed"]], [value])
        assert info.value.status == fmi2Error
        assert any(m.startswith("speed: expected a finite number (rad/s)") for m in errors(f))
        assert f.slave.getReal([f.vr["speed"]]) == [600.0]
        f.step(1e-3)                                   # the instance is still usable
        assert np.all(np.isfinite(f.outputs())) and not np.array_equal(f.outputs(), before)


def test_non_finite_force_input_gives_fmi2error(fmu):
    with Fmu(fmu, params=PARAMS, speed=600.0) as f:
        with pytest.raises(FMICallException) as info:
            f.slave.setReal([f.vr["bearing2_fy"]], [math.nan])
        assert info.value.status == fmi2Error
        assert any(m.startswith("bearing2_fy: expected a finite number (N)") for m in errors(f))


@pytest.mark.parametrize("params, names", [
    ({"unbalance3_node": 13, "unbalance3_mass_radius": 1e-5}, ["unbalance3_node", "1..12"]),
    ({"unbalance2_node": 0, "unbalance2_mass_radius": 1e-5}, ["unbalance2_node"]),
    ({"model": "no_such_rotor"}, ["model", "no_such_rotor"]),
    ({"model": "50%s_%n_rotor"}, ["model", "50%s_%n_rotor"]),    # printf-safe messages
    ({"shaft_damping_ratio": -0.01}, ["shaft_damping_ratio", "-0.01"]),
    ({"probe_noise": -1e-6}, ["probe_noise"]),
    ({"max_step": 0.0}, ["max_step"]),
    ({"ecc_y_3": math.nan}, ["ecc_y_3"]),
    ({"noise_seed": -4}, ["noise_seed"]),
])
def test_bad_parameter_gives_fmi2error_at_initialisation(fmu, params, names):
    f = Fmu(fmu, initialise=False)
    try:
        f.slave.setupExperiment(startTime=0.0)
        f.slave.enterInitializationMode()
        for k, v in params.items():
            f.set(k, v)
        with pytest.raises(FMICallException) as info:
            f.slave.exitInitializationMode()
        assert info.value.status == fmi2Error
        assert any(all(n in m for n in names) for m in errors(f)), f.messages
        with pytest.raises(FMICallException) as info:     # and it cannot step
            f.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert info.value.status == fmi2Error
    finally:
        f.close()                                          # terminate and free stay clean


def test_model_with_another_interface_is_rejected(fmu, tmp_path):
    from rotorfe.loader import resolve_model_path
    text = resolve_model_path("deepthikumar2013").read_text()
    cut = text.index("[[probes]]\nnode = 9")            # drop two of the five probes
    end = text.index("[balancing]")
    path = tmp_path / "three_probes.toml"
    path.write_text(text[:cut] + text[end:])
    f = Fmu(fmu, initialise=False)
    try:
        f.slave.setupExperiment(startTime=0.0)
        f.slave.enterInitializationMode()
        f.set("model", str(path))
        with pytest.raises(FMICallException):
            f.slave.exitInitializationMode()
        assert any("model" in m and "3 probes" in m and "5 probes" in m for m in errors(f))
    finally:
        f.close()


def test_model_from_a_toml_path(fmu, tmp_path):
    """A TOML path works like the embedded name; the edit (stiffer bottom bearing) shows."""
    from rotorfe.loader import resolve_model_path
    text = resolve_model_path("deepthikumar2013").read_text()
    path = tmp_path / "stiff.toml"
    path.write_text(text.replace("kxx_n_m = 8000.0", "kxx_n_m = 80000.0"))
    w = TWO_PI * 20.0
    with Fmu(fmu, params={**PARAMS, "model": str(path)}, speed=w) as f:
        stiff = f.run(1e-3, np.full(50, w))
    with Fmu(fmu, params=PARAMS, speed=w) as f:
        base = f.run(1e-3, np.full(50, w))
    assert not errors(f)
    i = column("probe5_x")    # node 12, at the bottom bearing
    assert np.max(np.abs(stiff[:, i])) < 0.5 * np.max(np.abs(base[:, i]))


def test_parameter_cannot_change_after_initialisation(fmu):
    with Fmu(fmu, params=PARAMS, speed=100.0) as f:
        with pytest.raises(FMICallException) as info:
            f.slave.setReal([f.vr["ecc_x_0"]], [1.0])
        assert info.value.status == fmi2Error
        assert any("ecc_x_0" in m and "before the end of initialisation" in m
                   for m in errors(f))


def test_get_set_fmu_state_replays_identically(fmu):
    """Including the integrator's own state and the probe-noise generator."""
    params = {**PARAMS, "probe_noise": 1e-6, "noise_seed": 7}
    w = TWO_PI * np.linspace(100.0, 170.0, 400)
    with Fmu(fmu, params=params, speed=w[0]) as f:
        f.run(1e-3, w[:200])
        state = f.slave.getFMUstate()
        t_saved = f.t
        first = f.run(1e-3, w[200:])
        rev_first = f.revolutions()
        f.slave.setFMUstate(state)
        f.t = t_saved
        again = f.run(1e-3, w[200:])
        assert np.array_equal(first, again)
        assert f.revolutions() == rev_first
        # serialised and restored into a second instance
        blob = f.slave.serializeFMUstate(state)
        f.slave.freeFMUstate(state)
    with Fmu(fmu, params=params, speed=w[0]) as g:
        g.slave.setFMUstate(g.slave.deSerializeFMUstate(blob))
        g.t = t_saved
        assert np.array_equal(g.run(1e-3, w[200:]), first)


def test_two_instances_in_one_process_are_independent(fmu):
    w = TWO_PI * np.linspace(60.0, 120.0, 300)
    alone_a = Fmu(fmu, params=PARAMS, speed=w[0], name="a")
    ra = alone_a.run(1e-3, w)
    alone_a.close()
    other = {"unbalance1_node": 4, "unbalance1_mass_radius": 1e-5, "bow_x_1": 2e-5,
             "speed_extrapolation": False}
    alone_b = Fmu(fmu, params=other, speed=w[0], name="b")
    rb = alone_b.run(1e-3, w[::-1])
    alone_b.close()
    with Fmu(fmu, params=PARAMS, speed=w[0], name="a") as a, \
            Fmu(fmu, params=other, speed=w[0], name="b") as b:
        rows_a, rows_b = [a.outputs()], [b.outputs()]
        for wa, wb in zip(w, w[::-1]):
            a.step(1e-3, wa)
            b.step(1e-3, wb)
            rows_a.append(a.outputs())
            rows_b.append(b.outputs())
    assert np.array_equal(np.array(rows_a), ra)
    assert np.array_equal(np.array(rows_b), rb)
    assert not np.allclose(ra, rb)


def test_reset_gives_a_fresh_instance(fmu):
    w = TWO_PI * np.linspace(30.0, 40.0, 100)
    with Fmu(fmu, params=PARAMS, speed=w[0]) as f:
        first = f.run(1e-3, w)
        f.slave.terminate()
        f.slave.reset()
        # straight after the reset: the new instance's values, not the old outputs
        assert f.slave.getReal([f.vr[n] for n in PROBES]) == [0.0] * len(PROBES)
        assert f.revolutions() == 0
        f.initialise(PARAMS, w[0])
        assert np.array_equal(f.run(1e-3, w), first)
        assert not errors(f)


def test_probe_noise_is_seeded_and_only_on_probes(fmu):
    w = TWO_PI * 50.0
    runs = []
    for seed in (1, 1, 2):
        with Fmu(fmu, params={**PARAMS, "probe_noise": 2e-6, "noise_seed": seed},
                 speed=w) as f:
            runs.append(f.run(1e-3, np.full(400, w)))
    with Fmu(fmu, params=PARAMS, speed=w) as f:
        clean = f.run(1e-3, np.full(400, w))
    n = len(PROBES)
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0][:, :n], runs[2][:, :n])
    noise = runs[0][:, :n] - clean[:, :n]
    assert np.std(noise) == pytest.approx(2e-6, rel=0.05)
    assert np.array_equal(runs[0][:, n:], clean[:, n:])    # forces, angle: no noise


def test_external_bearing_force_input(fmu):
    """A static force at bearing 1 comes back as bearing reactions summing to it."""
    with Fmu(fmu, params={"start_steady": False}, speed=0.0) as f:
        rows = f.run(1e-3, np.zeros(2000), forces=np.tile([5.0, -3.0, 1.0, 0.0], (2000, 1)))
    last = rows[-500:].mean(axis=0)           # the step at t = 0 still rings a little
    fx = last[column("bearing1_force_x")] + last[column("bearing2_force_x")]
    fy = last[column("bearing1_force_y")] + last[column("bearing2_force_y")]
    assert fx == pytest.approx(6.0, rel=1e-4)
    assert fy == pytest.approx(-3.0, rel=1e-4)


def test_zero_and_reverse_speed(fmu):
    with Fmu(fmu, params=PARAMS, speed=0.0) as f:
        rows = f.run(1e-3, np.zeros(10))
        assert np.all(rows[:, column("angle")] == 0.0) and f.revolutions() == 0
    w = -TWO_PI * 25.0
    with Fmu(fmu, params=PARAMS, speed=w) as f:
        rows = f.run(1e-3, np.full(1000, w))
        assert f.revolutions() == -25
        assert np.all((rows[:, column("angle")] >= 0) & (rows[:, column("angle")] < TWO_PI))
        assert rows[-1, column("keyphasor_time")] == pytest.approx(24 / 25, abs=1e-9)


def test_variable_communication_steps(fmu):
    """Steps of any size, also longer than max_step (sub-steps), keep the exact steady state."""
    from fmu_driver import FULL_EXCITATION as EXC, FULL_PARAMS as FULL
    from rotorfe import RotorSystem, forcing_vectors, harmonic_response, load_model

    system = RotorSystem(load_model("deepthikumar2013"))
    w = TWO_PI * 161.4
    fv = forcing_vectors(system, EXC)
    q = harmonic_response(system, [w], fv.phasor([w]))[0]
    q = np.array([q[system.dof(p.node, a)] for p in system.rotor.probes for a in "uv"])
    steps = [7e-4, 1.3e-3, 3.1e-3, 2e-5, 1e-3, 5e-3] * 20
    with Fmu(fmu, params=FULL, speed=w) as f:
        for h in steps:
            f.step(h, w)
            expected = np.real(q * np.exp(1j * w * f.t))
            got = f.outputs()[:len(PROBES)]
            assert np.max(np.abs(got - expected)) < 1e-4 * np.max(np.abs(q))
        assert f.outputs()[column("angle")] == pytest.approx(np.mod(w * f.t, TWO_PI), abs=1e-8)
