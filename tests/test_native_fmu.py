"""Native FMUs (fmu_src/fmi glue + fmu_src/build/native.py): the pedestal against its
closed form, the rotor against the C step it wraps (step.Step), FMI 2.0 and 3.0, the C host
on Linux and the win64 binaries under Wine, fmpy validate/simulate, conformance (state
machine, token, FMU state, errors naming the variable), dependencies and build errors."""

from __future__ import annotations

import math
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from native_support import built_fmu, native, run_host, unzipped, variables

MASS, STIFF = 50.0, 1e7
W_N = math.sqrt(STIFF / MASS)
F0, SLOPE = 1000.0, 1e5           # force ramp F0 + SLOPE t (N, N/s)
N_STEPS, H = 40, 1e-3


def pedestal_closed_form(t):
    """Undamped mass-spring from rest under F0 + SLOPE t: x and v."""
    wt = W_N * t
    x = F0 / STIFF * (1 - np.cos(wt)) + SLOPE / STIFF * (t - np.sin(wt) / W_N)
    v = F0 / STIFF * W_N * np.sin(wt) + SLOPE / STIFF * (1 - np.cos(wt))
    return x, v


def pedestal_settings(fmu, fmi_version):
    vr = variables(fmu)
    s = [f"r{vr['mass']}={MASS!r}", f"r{vr['stiffness']}={STIFF!r}", f"r{vr['damping']}=0",
         f"u{vr['force_x']}={F0!r},{SLOPE!r}", f"o{vr['x']}", f"o{vr['vx']}", f"o{vr['y']}"]
    # the ramp's slope as input derivative (FMI 2 call, FMI 3 der() input)
    s.append(f"d{vr['force_x']}={vr.get('der(force_x)', 0)}")
    return s


def check_conformance(info, logs, fmi_version, n_steps, h):
    assert info["bad_token"] == "null"                       # wrong GUID refused
    assert info["init_status"] == "0" and info["step_errors"] == "0"
    assert float(info["last_ok_after_run"]) == pytest.approx(n_steps * h, rel=1e-12)
    assert float(info["replay_max_diff"]) == 0.0             # get/set FMU state
    assert float(info["serial_max_diff"]) == 0.0             # serialize/deserialize
    assert info["bad_step_status"] == "3"                    # h = -1
    if fmi_version == 3:                                     # reported by fmi3DoStep
        assert float(info["last_successful"]) == pytest.approx(n_steps * h, rel=1e-12)
    assert info["nan_status"] == "3" and info["step_after_error"] == "3"
    assert info["recover_status"] == "0" and info["step_after_recover"] == "0"
    assert info["terminate_status"] == "0" and info["step_after_term"] == "3"
    assert info["double_free"] == "ok"
    text = "\n".join(logs)
    assert "communicationStepSize = -1: expected a finite value > 0" in text
    assert f"fmi{fmi_version}DoStep is not allowed in state" in text
    assert "GUID {00000000" in text or "instantiationToken {00000000" in text


# ------------------------------------------------------------------------- pedestal
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_pedestal_in_the_c_host_matches_the_closed_form(fmi_version):
    fmu = built_fmu("pedestal", fmi_version)
    steps, info, logs = run_host(fmu, fmi_version, N_STEPS, H,
                                 pedestal_settings(fmu, fmi_version))
    steps = np.array(steps)
    x, v = pedestal_closed_form(steps[:, 0])
    assert np.max(np.abs(steps[:, 1] - x)) < 1e-10 * np.max(np.abs(x))
    assert np.max(np.abs(steps[:, 2] - v)) < 1e-10 * np.max(np.abs(v))
    assert np.all(steps[:, 3] == 0.0)                        # no y force, no y motion
    check_conformance(info, logs, fmi_version, N_STEPS, H)
    assert any("force_x: expected a finite value, got nan" in line for line in logs)


@pytest.mark.parametrize("kb", [0.0, 5e6])
def test_pedestal_without_derivatives_takes_the_force_through_three_samples(kb):
    """Force samples of a parabola, no derivatives (a libcosim master): each step is re-done
    with the quadratic through its end sample and the two before it, the latest one
    predicted: with bearing_stiffness kb = 0 the force continued along the secant of the last
    two samples, with kb > 0 at the bearing's rate r = kb (vj - v) from the journal velocity
    sample vj and the pedestal's own velocity v, with the second derivative (r - r_prev) / h
    from the rate at the sample before (README, "Coupling example").  The
    outputs against an independent integration (scipy DOP853) of that force history: on
    [0, h] linear through the first two samples, then the parabola itself, on the last step
    the prediction (with the former linear correction the outputs differ by 1.2e-3 of the
    peak)."""
    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                           fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from scipy.integrate import solve_ivp
    fmu = built_fmu("pedestal", 2)
    md = read_model_description(str(fmu))
    vr = variables(fmu)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped(fmu, "parabola")),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="p")
    cb = fmi2CallbackFunctions()       # own logger (see discard_check)
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, st, cat, msg: None)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave.instantiate(callbacks=cb)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([vr["mass"], vr["stiffness"], vr["damping"], vr["bearing_stiffness"]],
                  [MASS, STIFF, 30.0, kb])
    slave.exitInitializationMode()

    def force(t):
        return F0 + SLOPE * t - 4e7 * t * t

    def journal_v(t):                  # a journal velocity sample (m/s)
        return 2e-4 * math.sin(2 * math.pi * 50.0 * t)

    got = []
    for k in range(N_STEPS):
        slave.setReal([vr["force_x"], vr["journal_vx"]], [force(k * H), journal_v(k * H)])
        slave.doStep(k * H, H)
        got.append(slave.getReal([vr["x"], vr["vx"]]))
    slave.terminate()
    slave.freeInstance()
    got = np.array(got)

    def integrate(f, t0, t1, y0):
        r = solve_ivp(lambda t, y: [y[1], (f(t) - 30.0 * y[1] - STIFF * y[0]) / MASS],
                      (t0, t1), y0, method="DOP853", rtol=1e-12, atol=1e-20)
        return r.y[:, -1]

    f_first = lambda t: F0 + (force(H) - F0) / H * t         # noqa: E731
    state = integrate(f_first, 0.0, H, [0.0, 0.0])
    expected = []
    rate_before = kb * journal_v(0.0)       # the bearing's rate at t = 0 (pedestal at rest)
    for k in range(1, N_STEPS):             # output after step k + 1: state at kH + prediction
        tk = k * H
        if kb > 0:                          # the rate and its backward difference
            rate = kb * (journal_v(tk) - state[1])
            curvature, rate_before = (rate - rate_before) / H, rate
        else:                               # the secant
            rate, curvature = (force(tk) - force(tk - H)) / H, 0.0
        expected.append(integrate(
            lambda t: force(tk) + rate * (t - tk) + 0.5 * curvature * (t - tk) ** 2,
            tk, tk + H, state))
        state = integrate(force, tk, tk + H, state)
    expected = np.array(expected)
    scale = np.max(np.abs(expected), axis=0)
    assert np.max(np.abs(got[1:] - expected) / scale) < 1e-9


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_pedestal_win64_under_wine_matches_linux(fmi_version):
    fmu = built_fmu("pedestal", fmi_version)
    settings = pedestal_settings(fmu, fmi_version)
    lin, info_l, _ = run_host(fmu, fmi_version, N_STEPS, H, settings)
    win, info_w, logs_w = run_host(fmu, fmi_version, N_STEPS, H, settings, platform="win64")
    assert np.array_equal(np.array(win), np.array(lin))
    check_conformance(info_w, logs_w, fmi_version, N_STEPS, H)
    assert info_w["version"] == info_l["version"] == f"{fmi_version}.0"


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_pedestal_validates_and_simulates_in_fmpy(fmi_version):
    fmu = built_fmu("pedestal", fmi_version)
    assert validate_fmu(str(fmu)) == []
    res = simulate_fmu(str(fmu), stop_time=0.05, output_interval=1e-3,
                       start_values={"force_y": F0, "mass": MASS, "stiffness": STIFF},
                       output=["y", "vy"])
    wt = W_N * res["time"]
    assert np.allclose(res["y"], F0 / STIFF * (1 - np.cos(wt)), rtol=0, atol=1e-12 * F0 / STIFF)
    assert np.allclose(res["vy"], F0 / STIFF * W_N * np.sin(wt), rtol=0,
                       atol=1e-12 * F0 / STIFF * W_N)


def test_pedestal_rejects_bad_parameters_naming_them():
    fmu = built_fmu("pedestal", 2)
    vr = variables(fmu)
    _, info, logs = run_host(fmu, 2, 2, H, [f"r{vr['mass']}=-1", f"u{vr['force_x']}=0"])
    assert info["init_status"] == "3"
    assert any("mass = -1: expected a value in [1e-12, inf]" in line for line in logs)


# ---------------------------------------------------------------------------- rotor
ROTOR = "deepthikumar2013"
SPEED0, ACCEL = 2 * math.pi * 20.0, 2 * math.pi * 50.0          # rad/s, rad/s^2


def rotor_params(vr):
    return {"r": {vr["ecc_x_0"]: 2e-5, vr["bow_x_1"]: 1e-5, vr["unbalance1_mass_radius"]: 2e-5,
                  vr["unbalance1_angle"]: 0.4},
            "i": {vr["unbalance1_node"]: 7}, "b": {vr["start_steady"]: 1}}


def rotor_outputs(vr):
    return [n for n in vr if n.startswith(("probe", "bearing")) and
            not n.endswith(("_fx", "_fy", "detached")) and "_base_" not in n] + ["angle"]


@pytest.fixture(scope="module")
def step_reference():
    """The C step itself (ctypes), driven like the host drives the FMU: speed ramp given
    with its derivative, outputs after every step."""
    from step import Step
    fmu = built_fmu(ROTOR, 2)
    model_file = unzipped(fmu) / "resources" / "model.rsm"
    iface = read_model_description(str(fmu))
    vr = variables(fmu)
    by_vr = {v.valueReference: v for v in iface.modelVariables}
    idx = {}
    import json
    meta = json.loads((unzipped(fmu) / "resources" / "interface.json").read_text())
    for v in meta["variables"]:
        idx[v["name"]] = (v["kind"], v["index"])
    with Step(model_file) as s:
        for kind, values in rotor_params(vr).items():
            for ref, value in values.items():
                s.set_param(idx[by_vr[ref].name][1], float(value))
        n_in = s.layout.n_in
        u = [0.0] * n_in
        du = [0.0] * n_in
        u[0] = SPEED0
        s.init(0.0, u)
        rows = []
        names = rotor_outputs(vr)
        for k in range(N_STEPS):
            t = k * H
            u[0] = SPEED0 + ACCEL * t
            du[0] = ACCEL
            s.step(t, H, u, du)
            out = s.outputs
            rows.append([t + H] + [out[idx[n][1]] for n in names])
    return np.array(rows)


def rotor_settings(fmu):
    vr = variables(fmu)
    s = [f"{k}{ref}={val!r}" for k, d in rotor_params(vr).items() for ref, val in d.items()]
    s.append(f"u{vr['speed']}={SPEED0!r},{ACCEL!r}")
    s.append(f"d{vr['speed']}={vr.get('der(speed)', 0)}")
    s += [f"o{vr[n]}" for n in rotor_outputs(vr)]
    return s


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_rotor_in_the_c_host_steps_exactly_like_the_c_step(fmi_version, step_reference):
    fmu = built_fmu(ROTOR, fmi_version)
    steps, info, logs = run_host(fmu, fmi_version, N_STEPS, H, rotor_settings(fmu))
    steps = np.array(steps)
    assert steps.shape == step_reference.shape
    peak = np.max(np.abs(step_reference), axis=0)
    assert np.all(np.abs(steps - step_reference) <= 1e-12 * peak)
    check_conformance(info, logs, fmi_version, N_STEPS, H)
    assert any("speed: expected a finite value, got nan" in line for line in logs)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_rotor_win64_under_wine_matches_linux(fmi_version, step_reference):
    fmu = built_fmu(ROTOR, fmi_version)
    win, info, logs = run_host(fmu, fmi_version, N_STEPS, H, rotor_settings(fmu),
                               platform="win64")
    win = np.array(win)
    peak = np.max(np.abs(step_reference), axis=0)
    # another C library (msvcrt's libm): equal to rounding
    assert np.all(np.abs(win - step_reference) <= 1e-11 * peak)
    check_conformance(info, logs, fmi_version, N_STEPS, H)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_rotor_validates_and_simulates_in_fmpy(fmi_version, step_reference):
    fmu = built_fmu(ROTOR, fmi_version)
    assert validate_fmu(str(fmu)) == []
    vr = variables(fmu)
    names = rotor_outputs(vr)
    # constant speed, no derivatives: compare FMI 2 with FMI 3 and with the C host
    start = {"speed": SPEED0, "ecc_x_0": 2e-5, "unbalance1_node": 7,
             "unbalance1_mass_radius": 2e-5, "start_steady": True}
    res = simulate_fmu(str(fmu), stop_time=N_STEPS * H, output_interval=H,
                       start_values=start, output=names[:4])
    other = simulate_fmu(str(built_fmu(ROTOR, 5 - fmi_version)), stop_time=N_STEPS * H,
                         output_interval=H, start_values=start, output=names[:4])
    assert len(res) == N_STEPS + 1
    for n in names[:4]:
        assert np.max(np.abs(res[n])) > 0
        assert np.array_equal(res[n], other[n])


def test_binaries_need_only_the_c_library():
    readelf = shutil.which("readelf")
    assert readelf, "readelf (binutils) is needed"
    for model in ("pedestal", ROTOR):
        for fmi_version in (2, 3):
            fmu = built_fmu(model, fmi_version)
            with zipfile.ZipFile(fmu) as z:
                so = [n for n in z.namelist() if n.endswith(".so")]
            assert len(so) == 1
            out = subprocess.run([readelf, "-d", str(unzipped(fmu) / so[0])],
                                 capture_output=True, text=True, check=True).stdout
            needed = {line.split("[")[1].split("]")[0] for line in out.splitlines()
                      if "(NEEDED)" in line}
            assert needed <= {"libc.so.6", "libm.so.6"}, needed
            # only the FMI functions are exported: the C step inside cannot be interposed
            # by (or interpose on) another copy loaded globally, e.g. by libcosim's loader
            syms = subprocess.run(["nm", "-D", "--defined-only", str(unzipped(fmu) / so[0])],
                                  capture_output=True, text=True, check=True).stdout.split()
            names = syms[2::3]
            assert names and all(n.startswith(f"fmi{fmi_version}") for n in names), names


def test_model_descriptions_follow_the_interface_and_the_standard():
    from rotorfe import load_model
    from rotorfe.interface import interface_for
    iface = interface_for(load_model(ROTOR))
    md2 = read_model_description(str(built_fmu(ROTOR, 2)))
    md3 = read_model_description(str(built_fmu(ROTOR, 3)))
    assert md2.coSimulation.canInterpolateInputs and md2.coSimulation.canGetAndSetFMUstate
    assert md2.coSimulation.canSerializeFMUstate and not md2.coSimulation.needsExecutionTool
    assert ROTOR in md2.description and ROTOR in md3.description
    assert float(md2.defaultExperiment.stepSize) == 1e-3
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    for v in iface.variables:                     # every interface variable, same vr/unit
        assert v2[v.name].valueReference == v3[v.name].valueReference == v.value_reference
        assert v2[v.name].causality == v3[v.name].causality == v.causality
        assert (v2[v.name].unit or None) == (v3[v.name].unit or None) == v.unit
    assert v2["speed"].displayUnit == v3["speed"].displayUnit == "rpm"
    units = {u.name: u for u in md2.unitDefinitions}
    rpm = {d.name: d.factor for d in units["rad/s"].displayUnits}["rpm"]
    assert rpm == pytest.approx(60 / (2 * math.pi))
    # FMI 3: derivative inputs and the independent variable
    der = v3["der(speed)"]
    assert der.causality == "input" and der.derivative is v3["speed"]
    assert v3["time"].causality == "independent"
    assert v3["revolutions"].type == "Int32" and v3["start_steady"].type == "Boolean"
    with zipfile.ZipFile(built_fmu(ROTOR, 3)) as z:
        names = set(z.namelist())
    assert {"binaries/x86_64-linux/RotorBearing.so", "binaries/x86_64-windows/RotorBearing.dll",
            "resources/model.rsm"} <= names


# ------------------------------------------------------------------------ bad builds
@pytest.mark.parametrize("kwargs, message", [
    ({"model": "no_such_rotor"}, "model 'no_such_rotor'"),
    ({"fmi_version": 4}, "fmi_version: expected 2 or 3, got 4"),
    ({"platforms": ("mac64",)}, "platforms: expected some of ['linux64', 'win64'], got "
                                "['mac64']"),
    ({"n_unbalance": 0}, "n_unbalance: expected a whole number >= 1, got 0"),
])
def test_bad_builds_fail_clearly_and_write_nothing(tmp_path, kwargs, message):
    out = tmp_path / "x.fmu"
    args = {"model": "pedestal" if "n_unbalance" not in kwargs and "model" not in kwargs
            else ROTOR, **kwargs}
    with pytest.raises(native().NativeBuildError) as e:
        native().build_native_fmu(args.pop("model"), out=out, **args)
    assert message in str(e.value)
    assert list(tmp_path.iterdir()) == []


def test_a_missing_cross_compiler_is_named_with_its_package(tmp_path, monkeypatch):
    mod = native()
    monkeypatch.setitem(mod.PLATFORMS, "win64", ("no-such-mingw-gcc", ".dll", []))
    monkeypatch.setitem(mod._PACKAGES, "no-such-mingw-gcc", "gcc-mingw-w64-x86-64")
    with pytest.raises(mod.NativeBuildError) as e:
        mod.build_native_fmu("pedestal", platforms=("linux64", "win64"),
                             out=tmp_path / "p.fmu")
    assert "compiler no-such-mingw-gcc not found" in str(e.value)
    assert "gcc-mingw-w64-x86-64" in str(e.value)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_a_step_the_model_refuses_is_discarded_and_time_stays(fmi_version):
    """Beyond the exported max_speed the C step refuses: Discard (FMI 2 StepFailed, FMI 3
    StepDiscarded), lastSuccessfulTime = t, the outputs of t still readable, as the
    pythonfmu FMU does."""
    fmu = built_fmu(ROTOR, fmi_version)
    discard_check(str(fmu), str(unzipped(fmu, f"discard{fmi_version}")), fmi_version)


def discard_check(fmu, unzipdir, fmi_version):
    """Raw calls for the statuses fmpy would raise on (their argtypes set here)."""
    import ctypes
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls, tok = (FMU2Slave, {"guid": md.guid}) if fmi_version == 2 else (
        FMU3Slave, {"guid": md.instantiationToken})
    slave = cls(**tok, unzipDirectory=unzipdir,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="d")
    # own logger, kept alive here: fmpy's default FMI 2 logger goes through a native proxy
    # that keeps ONE Python logger per process, the last one any test installed (a freed
    # one after that test: the call crashed the suite)
    messages = []
    if fmi_version == 2:
        from fmpy.fmi1 import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, st, cat, msg:
                                           messages.append((st, msg.decode())))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        slave.instantiate(callbacks=cb)
    else:
        slave.instantiate(logMessage=lambda env, st, cat, msg:
                          messages.append((st, msg.decode())))
    if fmi_version == 2:
        slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    set_ = slave.setReal if fmi_version == 2 else slave.setFloat64
    get = slave.getReal if fmi_version == 2 else slave.getFloat64
    set_([vr["speed"]], [100.0])
    slave.exitInitializationMode()
    slave.doStep(0.0, 1e-3)
    before = get([vr["probe1_x"]])[0]
    set_([vr["speed"]], [1e5])
    comp = slave.component
    dll, c = slave.dll, comp if isinstance(comp, ctypes.c_void_p) else ctypes.c_void_p(comp)
    last = ctypes.c_double()
    if fmi_version == 2:
        step = dll.fmi2DoStep
        step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        status = step(c, 1e-3, 1e-3, 1)
        query = dll.fmi2GetRealStatus
        query.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
        assert query(c, 2, ctypes.byref(last)) == 0                  # fmi2LastSuccessfulTime
    else:
        flags = [ctypes.c_bool() for _ in range(3)]
        step = dll.fmi3DoStep
        step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                         *[ctypes.POINTER(ctypes.c_bool)] * 3, ctypes.POINTER(ctypes.c_double)]
        status = step(c, 1e-3, 1e-3, True, *[ctypes.byref(f) for f in flags],
                      ctypes.byref(last))
    assert status == 2                                                 # Discard
    assert abs(last.value - 1e-3) < 1e-15
    assert get([vr["probe1_x"]])[0] == before
    assert any(st == 2 and "speed: expected |W| <= max_speed" in m and
               "the step was not taken" in m for st, m in messages), messages
    slave.terminate()
    slave.freeInstance()


def test_native_and_pythonfmu_fmus_step_identically():
    """The same C step behind both kinds: the same inputs (a sampled speed ramp, planted
    unbalance, bow and eccentricity) give the same trajectories through fmpy."""
    from fmpy.simulation import instantiate_fmu

    from fmu_fixture import fmu_path
    from rotorbal.runup import extracted_fmu

    params = {"ecc_x_0": 2e-5, "bow_x_1": 1e-5, "unbalance1_node": 7,
              "unbalance1_mass_radius": 2e-5, "unbalance1_angle": 0.4}
    runs = []
    for fmu, unzip in ((built_fmu(ROTOR, 2), unzipped(built_fmu(ROTOR, 2), "vs-python")),
                       (fmu_path(), extracted_fmu(fmu_path()))):
        md = read_model_description(str(unzip))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        outs = [vr[n] for n in rotor_outputs(vr)]
        slave = instantiate_fmu(str(unzip), md, fmi_type="CoSimulation")
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        for k, v in params.items():
            (slave.setInteger if isinstance(v, int) else slave.setReal)([vr[k]], [v])
        slave.setReal([vr["speed"]], [SPEED0])
        slave.exitInitializationMode()
        rows = []
        for k in range(N_STEPS):
            slave.setReal([vr["speed"]], [SPEED0 + ACCEL * k * H])
            slave.doStep(k * H, H)
            rows.append(slave.getReal(outs))
        slave.terminate()
        slave.freeInstance()
        runs.append(np.array(rows))
    native_run, python_run = runs
    peak = np.max(np.abs(python_run), axis=0)
    assert np.all(np.abs(native_run - python_run) <= 1e-12 * peak)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fifty_c_host_processes_exit_cleanly(fmi_version):
    """Load, run, free twice and exit: 50 processes in a row, each exit status 0."""
    fmu = built_fmu(ROTOR, fmi_version)
    vr = variables(fmu)
    settings = [f"u{vr['speed']}=100.0,0.0", f"o{vr['probe3_x']}", "q"]
    for _ in range(50):
        _, info, _ = run_host(fmu, fmi_version, 5, H, settings)
        assert info["double_free"] == "ok" and info["step_errors"] == "0"


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_the_c_host_run_is_clean_under_valgrind(fmi_version):
    """No invalid read/write, no use after free, no definite leak in the whole host run
    (instantiate with a bad token, steps, FMU states, errors, recovery, double free)."""
    valgrind = shutil.which("valgrind")
    assert valgrind, "valgrind is needed"
    fmu = built_fmu(ROTOR, fmi_version)
    vr = variables(fmu)
    _, info, _ = run_host(fmu, fmi_version, 6, H, [f"u{vr['speed']}=100.0,50.0",
                                                   f"o{vr['probe3_x']}", "q"],
                          wrapper=(valgrind, "-q", "--error-exitcode=9", "--leak-check=full",
                                   "--errors-for-leak-kinds=definite"))
    assert info["double_free"] == "ok" and info["replay_max_diff"] == "0"
