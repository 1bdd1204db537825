"""RotorBearing FMU benchmarks (issue 4 figures).

* ``fmu_runup``: run-up 5 -> 180 Hz over 35 s at a 1 ms communication step through fmpy's
  ``FMU2Slave`` with every output (all Reals and the Integer revolutions) read and recorded after every step,
  a fresh instance each time (its speed tables are built during the run, as in use).
  Figures: simulated seconds per wall second of the stepping loop (and per CPU second of
  the process, all threads: insensitive to other load on the machine), the time of one whole
  communication step (set speed, doStep, get outputs) and of the doStep call alone, and
  instantiation + initialisation time.
* ``fmu_simulate_fmu``: the same run-up through ``fmpy.simulate_fmu`` (its own Python loop,
  input table interpolation and recorder), for comparison.
* ``fmu_memory``: 10 simulated minutes (run-ups and run-downs between 5 and 180 Hz at a 1 ms
  step, outputs read every step into a fixed-size buffer); resident memory after the first
  simulated minute and at the end.  Takes ~15 s per sample: run it with few repeats,
  ``rotorbal bench --only fmu_memory --repeats 1``.
* ``fmu_instance_memory``: resident memory left behind per instance, 400 instances one after
  another in one process (instantiate, initialise, 10 steps, free).
"""

from __future__ import annotations

import os
import time

import numpy as np

from rotorbal.fmu_access import extracted_fmu
from rotorfe.units import TWO_PI

F0_HZ, F1_HZ, RUNUP_S, STEP_S = 5.0, 180.0, 35.0, 1e-3
PLANTED = {"ecc_x_0": 2e-5, "ecc_y_1": 1e-5, "bow_x_1": 1e-5, "unbalance1_node": 7,
           "unbalance1_mass_radius": 2e-5}


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class _Lean:
    """fmpy FMU2Slave with preallocated ctypes buffers (what a lean master does)."""

    def __init__(self, fmu, unzipdir):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2Integer, fmi2Real, fmi2ValueReference
        md = read_model_description(unzipdir)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName="bench")
        real_out = [v.valueReference for v in md.modelVariables
                    if v.causality == "output" and v.type == "Real"]
        int_out = [v.valueReference for v in md.modelVariables
                   if v.causality == "output" and v.type == "Integer"]
        self.n_real, self.n_int = len(real_out), len(int_out)
        self.rvr = (fmi2ValueReference * self.n_real)(*real_out)
        self.rval = (fmi2Real * self.n_real)()
        self.rbuf = np.ctypeslib.as_array(self.rval)
        self.ivr = (fmi2ValueReference * self.n_int)(*int_out)
        self.ival = (fmi2Integer * self.n_int)()
        self.ibuf = np.ctypeslib.as_array(self.ival)
        self.svr = (fmi2ValueReference * 1)(vr["speed"])
        self.sval = (fmi2Real * 1)()
        self.vr = vr

    def start(self, speed):
        s = self.slave
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for k, v in PLANTED.items():
            if isinstance(v, int):
                s.setInteger([self.vr[k]], [v])
            else:
                s.setReal([self.vr[k]], [v])
        s.setReal([self.vr["speed"]], [speed])
        s.exitInitializationMode()

    def steps(self, speeds, out):
        """One communication step per speed; outputs into ``out`` rows (cyclically)."""
        s = self.slave
        c = s.component
        set_r, get_r, get_i, do = s.fmi2SetReal, s.fmi2GetReal, s.fmi2GetInteger, s.fmi2DoStep
        svr, sval, rvr, rval, ivr, ival = self.svr, self.sval, self.rvr, self.rval, self.ivr, self.ival
        rbuf, ibuf, nr, ni = self.rbuf, self.ibuf, self.n_real, self.n_int
        rows = out.shape[0]
        t = self.t
        n0 = self.n
        for i, w in enumerate(speeds):
            sval[0] = w
            set_r(c, svr, 1, sval)
            do(c, t, STEP_S, 1)
            t = (n0 + i + 1) * STEP_S
            get_r(c, rvr, nr, rval)
            get_i(c, ivr, ni, ival)
            row = out[(n0 + i) % rows]
            row[:nr] = rbuf
            row[nr:] = ibuf
        self.t = t
        self.n = n0 + len(speeds)

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def _runup_speeds():
    n = int(round(RUNUP_S / STEP_S))
    t = np.arange(n) * STEP_S
    return (TWO_PI * (F0_HZ + (F1_HZ - F0_HZ) * t / RUNUP_S)).tolist()


def _runup(fmu) -> dict:
    d = str(extracted_fmu(fmu))
    speeds = _runup_speeds()
    t0 = time.perf_counter()
    lean = _Lean(fmu, d)
    lean.start(speeds[0])
    lean.t, lean.n = 0.0, 0
    t_init = time.perf_counter() - t0
    out = np.empty((len(speeds), lean.n_real + lean.n_int))
    c0 = time.process_time()
    t0 = time.perf_counter()
    lean.steps(speeds, out)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    # doStep alone (each call timed), continuing as a run-down
    s, c = lean.slave, lean.slave.component
    n_do = 5000
    t = lean.t
    do_s = 0.0
    clock = time.perf_counter
    for i, w in enumerate(speeds[::-1][:n_do]):
        lean.sval[0] = w
        s.fmi2SetReal(c, lean.svr, 1, lean.sval)
        a = clock()
        s.fmi2DoStep(c, t + i * STEP_S, STEP_S, 1)
        do_s += clock() - a
    do_us = do_s / n_do * 1e6
    lean.close()
    return {"fmu_runup_sim_s_per_wall_s": RUNUP_S / wall,
            "fmu_runup_sim_s_per_cpu_s": RUNUP_S / cpu,
            "fmu_comm_step_us": wall / len(speeds) * 1e6,
            "fmu_dostep_us": do_us,
            "fmu_instantiate_init_s": t_init}


def _simulate_fmu(fmu) -> dict:
    from fmpy import simulate_fmu

    from rotorbal.fmu_info import read_fmu_info
    forces = read_fmu_info(fmu).interface.names(causality="input")[1:]   # all but speed
    zero = (0.0,) * len(forces)
    sig = np.array([(0.0, TWO_PI * F0_HZ, *zero), (RUNUP_S, TWO_PI * F1_HZ, *zero)],
                   dtype=[("time", float), ("speed", float)] + [(n, float) for n in forces])
    t0 = time.perf_counter()
    simulate_fmu(str(extracted_fmu(fmu)), stop_time=RUNUP_S, output_interval=STEP_S, input=sig,
                 start_values=dict(PLANTED))
    wall = time.perf_counter() - t0
    return {"fmu_simulate_fmu_sim_s_per_wall_s": RUNUP_S / wall}


def _memory(fmu, minutes: float = 10.0) -> dict:
    d = str(extracted_fmu(fmu))
    up = _runup_speeds()
    cycle = up + up[::-1]                       # 70 s: up and down
    n_total = int(round(minutes * 60.0 / STEP_S))
    lean = _Lean(fmu, d)
    lean.start(cycle[0])
    lean.t, lean.n = 0.0, 0
    out = np.empty((1000, lean.n_real + lean.n_int))
    chunk = int(round(10.0 / STEP_S))           # sample memory every 10 s simulated
    rss = []
    t0 = time.perf_counter()
    while lean.n < n_total:
        k = lean.n % len(cycle)
        part = cycle[k:k + chunk]
        lean.steps(part, out)
        rss.append((lean.n * STEP_S, _rss_mb()))
    wall = time.perf_counter() - t0
    lean.close()
    after_1min = next(m for t, m in rss if t >= 60.0)
    return {"fmu_rss_after_1min_mb": after_1min, "fmu_rss_after_10min_mb": rss[-1][1],
            "fmu_rss_growth_1_to_10min_mb": rss[-1][1] - after_1min,
            "fmu_rss_peak_mb": max(m for _, m in rss),
            "fmu_10min_sim_s_per_wall_s": n_total * STEP_S / wall}


def _instance_memory(fmu, n: int = 400, warm: int = 5) -> dict:
    """Resident memory left behind per instance: ``n`` instances one after another in this
    process (instantiate, initialise, 10 steps, free), after ``warm`` first ones."""
    d = str(extracted_fmu(fmu))

    def once():
        lean = _Lean(fmu, d)
        lean.start(TWO_PI * 100.0)
        lean.t, lean.n = 0.0, 0
        lean.steps([TWO_PI * 100.0] * 10, np.empty((10, lean.n_real + lean.n_int)))
        lean.close()

    for _ in range(warm):
        once()
    r0 = _rss_mb()
    for _ in range(n):
        once()
    return {"fmu_rss_kb_per_instance": (_rss_mb() - r0) * 1024.0 / n}


def benchmarks():
    from rotorbal.fmu_access import default_fmu, read_fmu_info
    fmu = default_fmu()

    def on(job):
        def run():
            read_fmu_info(fmu)   # a missing FMU: SimulationError saying how to build it
            return job(fmu)
        return run

    return [("fmu_runup", on(_runup)), ("fmu_simulate_fmu", on(_simulate_fmu)),
            ("fmu_memory", on(_memory)), ("fmu_instance_memory", on(_instance_memory))]
