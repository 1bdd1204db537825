"""ctypes binding of the C time step (``rotorstep.h``) and its compile helper.

API (stable; the FMU builds and the reference tests are written against it)::

    from rotorfe.export import export_model
    from step import Step, build_library

    path = export_model("deepthikumar2013", "rotor.rsm", cutoff_hz=3000.0,
                        shaft_damping_ratio=0.0, n_unbalance=6)   # -> Path
    lib = build_library(out_dir, cc="gcc", target="linux64")     # -> Path of the .so/.dll

    s = Step(path)                 # library=None: build (once, when stale) and load the default
    s.layout                       # Layout(n_probes, n_bearings, n_unbalance, n_nodes,
                                   #        n_in, n_out, n_par)
    s.set_param(i, v); s.get_param(i)   # indices as in rotorstep.h (PAR_* helpers below)
    s.init(t0, inputs, dinputs=None)    # inputs: n_in floats (index layout in rotorstep.h)
    s.step(t, h, inputs, dinputs=None)  # advance t -> t + h
    s.outputs                      # tuple of n_out floats at the current time
    s.time                         # current time (s)
    blob = s.get_state(); s.set_state(blob)   # bytes: a complete copy of the state
    s.close()                      # also on garbage collection; Step is a context manager

Errors of the C library raise :class:`StepError` (a ValueError) with the library's one-line
message naming the input/parameter/value.  Index helpers: ``in_speed()``, ``in_force(k, axis)``,
``in_base_disp(k, axis)``, ``in_base_vel(k, axis)``, ``out_probe(p, axis)``,
``out_bearing_force(k, axis)``, ``out_journal(k, axis)``, ``out_journal_vel(k, axis)``,
``out_angle()``, ``out_keyphasor_time()``, ``out_revolutions()`` and ``par_*`` (k, p 0-based;
axis 0 = x, 1 = y).  No numpy is needed by the binding.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from collections import namedtuple
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: The step's sources: rotorstep_avx2.c compiles rotorstep.c once more for AVX2 and FMA,
#: run in its place where the CPU has both (x86-64 builds; ``isa``).
SOURCES = ("rotorstep.c", "rotorstep_avx2.c")
#: Optimisation flags of every build of the C step (the pythonfmu FMU's library, the native
#: FMUs, the benchmarks): -O3 vectorises its elementwise table interpolation (SSE2, the x86-64
#: baseline); -fno-math-errno lets sqrt/sincos inline (the step never reads errno);
#: -fcx-limited-range multiplies and divides complex numbers by the textbook formulas, without
#: C99 Annex G's recovery of infinite results from NaN parts (a branch and a library call per
#: product; the step's numbers are finite: its inputs are checked, and its complex divisors,
#: the band LU's pivots, lie far inside 1e-150 .. 1e150).  Counted with callgrind, 9 % fewer
#: instructions per run-up step and 14 % per constant-speed step; the accuracy tests pass
#: unchanged.
OPT_FLAGS = ("-O3", "-fno-math-errno", "-fcx-limited-range")
#: Extra flags of every win64 build of the step: mingw-w64's gcc does not keep the stack
#: 32-byte aligned for AVX spills (gcc bug 54412), so the AVX2 copy (rotorstep_avx2.c) is
#: assembled with every vector move unaligned (GNU as >= 2.38; Debian bookworm's 2.40).
WIN64_FLAGS = ("-Wa,-muse-unaligned-vector-move",)
HEADER = "rotorstep.h"
_TARGETS = {"linux64": "librotorstep.so", "win64": "rotorstep.dll"}

Layout = namedtuple("Layout", "n_probes n_bearings n_unbalance n_nodes n_in n_out n_par")


class StepError(ValueError):
    """The C step refused a call (bad input, parameter, state or model file)."""


class _LayoutT(ctypes.Structure):
    _fields_ = [(name, ctypes.c_int) for name in Layout._fields]


def build_library(out_dir, *, cc: str = "gcc", target: str = "linux64") -> Path:
    """Compile the C step as a shared library into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Directory for the library (created if missing).
    cc : str
        C compiler (``gcc`` for linux64, ``x86_64-w64-mingw32-gcc`` for win64).
    target : {"linux64", "win64"}

    Returns
    -------
    pathlib.Path
        The library (``librotorstep.so`` or ``rotorstep.dll``), written atomically.
    """
    if target not in _TARGETS:
        raise StepError(f"target: expected one of {sorted(_TARGETS)}, got {target!r}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / _TARGETS[target]
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=out.name + ".", suffix=".tmp")
    os.close(fd)
    cmd = [cc, "-std=c99", *OPT_FLAGS, "-shared", "-Wall", "-Wextra", "-o", tmp]
    if target == "linux64":
        cmd += ["-fPIC", "-fvisibility=hidden"]
    else:
        cmd += ["-static-libgcc", *WIN64_FLAGS]
    cmd += [str(HERE / s) for s in SOURCES] + ["-lm"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise StepError(f"{cc} failed ({' '.join(cmd)}):\n{res.stderr}")
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def default_library() -> Path:
    """The linux64 library in ``fmu_src/step/_build`` (rebuilt when a source is newer)."""
    out = HERE / "_build" / _TARGETS["linux64"]
    srcs = [HERE / s for s in SOURCES + (HEADER,)]
    if not out.exists() or any(s.stat().st_mtime > out.stat().st_mtime for s in srcs):
        build_library(out.parent)
    return out


_LIBS: dict[str, ctypes.CDLL] = {}


def load_library(path=None) -> ctypes.CDLL:
    """Load (once per path) the C step library with its prototypes declared."""
    path = str(default_library() if path is None else Path(path).resolve())
    lib = _LIBS.get(path)
    if lib is not None:
        return lib
    lib = ctypes.CDLL(path)
    vp, dp, cp, sz = ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_char_p, ctypes.c_size_t
    i = ctypes.c_int
    protos = {
        "rs_model_load": (vp, [cp, ctypes.c_char_p, sz]),
        "rs_model_free": (None, [vp]),
        "rs_layout": (_LayoutT, [vp]),
        "rs_model_hash": (cp, [vp]),
        "rs_new": (vp, [vp, ctypes.c_char_p, sz]),
        "rs_free": (None, [vp]),
        "rs_error": (cp, [vp]),
        "rs_set_param": (i, [vp, i, ctypes.c_double]),
        "rs_get_param": (i, [vp, i, dp]),
        "rs_init": (i, [vp, ctypes.c_double, dp, dp]),
        "rs_step": (i, [vp, ctypes.c_double, ctypes.c_double, dp, dp]),
        "rs_outputs": (dp, [vp]),
        "rs_table_entries": (i, [vp]),
        "rs_set_sweep_series": (i, [vp, i]),
        "rs_sweep_series_steps": (ctypes.c_long, [vp]),
        "rs_set_propagator_fill": (i, [vp, i]),
        "rs_propagator_exps": (ctypes.c_long, [vp]),
        "rs_propagator_fill": (i, [vp, ctypes.c_double]),
        "rs_isa": (cp, []),
        "rs_time": (ctypes.c_double, [vp]),
        "rs_state_size": (sz, [vp]),
        "rs_get_state": (i, [vp, vp, sz]),
        "rs_set_state": (i, [vp, vp, sz]),
    }
    for name, (res, args) in protos.items():
        f = getattr(lib, name)
        f.restype = res
        f.argtypes = args
    _LIBS[path] = lib
    return lib


def isa(library=None) -> str:
    """The instruction set the library's step runs with in this process (``rs_isa``):
    ``"avx2+fma"`` or ``"baseline"`` (``ROTORSTEP_ISA=baseline`` forces the baseline)."""
    return load_library(library).rs_isa().decode()


class Step:
    """One instance of the C time step on a model file (see the module docstring).

    Parameters
    ----------
    model_file : path-like
        Written by :func:`rotorfe.export.export_model`.
    library : path-like, optional
        The shared library; default :func:`default_library`.
    """

    def __init__(self, model_file, *, library=None):
        self._lib = lib = load_library(library)
        err = ctypes.create_string_buffer(512)
        self._model = lib.rs_model_load(os.fsencode(str(model_file)), err, len(err))
        if not self._model:
            raise StepError(err.value.decode(errors="replace"))
        self._inst = lib.rs_new(self._model, err, len(err))
        if not self._inst:
            lib.rs_model_free(self._model)
            self._model = None
            raise StepError(err.value.decode(errors="replace"))
        lt = lib.rs_layout(self._model)
        self.layout = Layout(*(getattr(lt, f) for f in Layout._fields))
        self.model_hash = lib.rs_model_hash(self._model).decode()
        n = self.layout.n_in
        self._in = (ctypes.c_double * n)()
        self._din = (ctypes.c_double * n)()

    # -------------------------------------------------------------- lifetime
    def close(self) -> None:
        lib = getattr(self, "_lib", None)
        if lib is None:
            return
        if getattr(self, "_inst", None):
            lib.rs_free(self._inst)
            self._inst = None
        if getattr(self, "_model", None):
            lib.rs_model_free(self._model)
            self._model = None

    __del__ = close

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -------------------------------------------------------------- calls
    def _check(self, rc: int) -> None:
        if rc != 0:
            raise StepError(self._lib.rs_error(self._inst).decode(errors="replace"))

    def _fill(self, buf, values, what: str):
        n = self.layout.n_in
        vals = list(values)
        if len(vals) != n:
            raise StepError(f"{what}: expected {n} values, got {len(vals)}")
        for k, v in enumerate(vals):
            buf[k] = float(v)
        return buf

    def set_param(self, index: int, value: float) -> None:
        self._check(self._lib.rs_set_param(self._inst, int(index), float(value)))

    def get_param(self, index: int) -> float:
        v = ctypes.c_double()
        self._check(self._lib.rs_get_param(self._inst, int(index), ctypes.byref(v)))
        return v.value

    def init(self, t0: float, inputs, dinputs=None) -> None:
        din = None if dinputs is None else self._fill(self._din, dinputs, "dinputs")
        self._check(self._lib.rs_init(self._inst, float(t0), self._fill(self._in, inputs, "inputs"),
                                      din))

    def step(self, t: float, h: float, inputs, dinputs=None) -> None:
        din = None if dinputs is None else self._fill(self._din, dinputs, "dinputs")
        self._check(self._lib.rs_step(self._inst, float(t), float(h),
                                      self._fill(self._in, inputs, "inputs"), din))

    @property
    def outputs(self) -> tuple:
        p = self._lib.rs_outputs(self._inst)
        return tuple(p[k] for k in range(self.layout.n_out))

    @property
    def table_entries(self) -> int:
        """Speed-table entries built so far (diagnostics; built lazily as the speed moves)."""
        return self._lib.rs_table_entries(self._inst)

    @property
    def sweep_series_steps(self) -> int:
        """Steps since init that took the sweep series (diagnostics; README "The C time step")."""
        return self._lib.rs_sweep_series_steps(self._inst)

    def set_sweep_series(self, on: bool) -> None:
        """Allow (default) or forbid the sweep series; forbidden, every speed change solves."""
        self._check(self._lib.rs_set_sweep_series(self._inst, 1 if on else 0))

    @property
    def propagator_exps(self) -> int:
        """Matrix exponentials the instance has taken for its propagators (diagnostics)."""
        return self._lib.rs_propagator_exps(self._inst)

    def propagator_fill(self, h: float) -> int:
        """Propagator grid points per exponential for step ``h`` (s): 1, 2, 4 or 8 (after init)."""
        return self._lib.rs_propagator_fill(self._inst, h)

    def set_propagator_fill(self, on: bool) -> None:
        """Fill the propagator grid between exponentials (default) or take one at every point."""
        self._check(self._lib.rs_set_propagator_fill(self._inst, 1 if on else 0))

    @property
    def time(self) -> float:
        return self._lib.rs_time(self._inst)

    def get_state(self) -> bytes:
        n = self._lib.rs_state_size(self._inst)
        buf = ctypes.create_string_buffer(n)
        self._check(self._lib.rs_get_state(self._inst, buf, n))
        return buf.raw

    def set_state(self, state: bytes) -> None:
        buf = ctypes.create_string_buffer(bytes(state), len(state))
        self._check(self._lib.rs_set_state(self._inst, buf, len(state)))

    # -------------------------------------------------------------- index helpers
    @staticmethod
    def in_speed() -> int:
        return 0

    @staticmethod
    def in_force(k: int, axis: int) -> int:
        return 1 + 6 * k + axis

    @staticmethod
    def in_base_disp(k: int, axis: int) -> int:
        return 1 + 6 * k + 2 + axis

    @staticmethod
    def in_base_vel(k: int, axis: int) -> int:
        return 1 + 6 * k + 4 + axis

    @staticmethod
    def out_probe(p: int, axis: int) -> int:
        return 2 * p + axis

    def _bearing_out(self, k: int) -> int:
        return 2 * self.layout.n_probes + 6 * k

    def out_bearing_force(self, k: int, axis: int) -> int:
        return self._bearing_out(k) + axis

    def out_journal(self, k: int, axis: int) -> int:
        return self._bearing_out(k) + 2 + axis

    def out_journal_vel(self, k: int, axis: int) -> int:
        return self._bearing_out(k) + 4 + axis

    def out_angle(self) -> int:
        return 2 * self.layout.n_probes + 6 * self.layout.n_bearings

    def out_keyphasor_time(self) -> int:
        return self.out_angle() + 1

    def out_revolutions(self) -> int:
        return self.out_angle() + 2

    @staticmethod
    def par_ecc(axis: int, i: int) -> int:
        return 6 * axis + i

    @staticmethod
    def par_bow(axis: int, i: int) -> int:
        return 12 + 6 * axis + i

    PAR_PROBE_NOISE = 24
    PAR_NOISE_SEED = 25
    PAR_START_STEADY = 26

    @staticmethod
    def par_unbalance(j: int, field: int) -> int:
        """field 0: node (1-based, 0 none), 1: mass x radius (kg m), 2: angle (rad)."""
        return 27 + 3 * j + field

    def par_detach(self, k: int) -> int:
        return 27 + 3 * self.layout.n_unbalance + k


def compiler_available(cc: str = "gcc") -> bool:
    return shutil.which(cc) is not None
