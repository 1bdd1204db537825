"""The pythonfmu slave class of the RotorBearing FMU (resources/rotorbearing_slave.py, imported
by the slave module resources/RotorBearing.py).

The FMU's C front end (binaries/<platform>/RotorBearing.so, fmu_src/shim) owns the C step
instance and every variable value and serves get/set, input derivatives, FMU state and the
FMI state machine.  This slave steps it: pythonfmu's export library calls :meth:`do_step`,
which advances the C step through the front end's ``rotorbearing_step`` (ctypes).  The slave
finds its front-end instance with ``rotorbearing_attach()`` while it is being constructed.

Runs on a bare CPython 3.11: it needs only the standard library and the pure-Python part of
pythonfmu, which the FMU carries in resources/pythonfmu.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from pythonfmu import Fmi2Slave

_BINARY = {"linux": "linux64/RotorBearing.so"}
#: One reference to the slave module's dict per execution of resources/RotorBearing.py (see
#: that module: it balances pythonfmu 0.7's extra release of that dict).
KEPT_GLOBALS: list = []


def _front_end(resources: str) -> ctypes.CDLL:
    """The front-end library of the FMU whose resources folder is ``resources`` (loaded by
    the host already: the same handle).  Found from the instance's resources, not from this
    module's file: a process imports this module once, whichever FMU came first."""
    import sys
    rel = next((v for k, v in _BINARY.items() if sys.platform.startswith(k)), None)
    if rel is None:
        raise RuntimeError(f"RotorBearing: no front end for platform {sys.platform!r}")
    lib = ctypes.CDLL(str(Path(resources).resolve().parent / "binaries" / rel))
    lib.rotorbearing_attach.restype = ctypes.c_void_p
    lib.rotorbearing_attach.argtypes = []
    lib.rotorbearing_step.restype = ctypes.c_int
    lib.rotorbearing_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
    return lib


class RotorBearing(Fmi2Slave):
    """Steps the C rotor-bearing step owned by the FMU's C front end."""

    author = "rotorbal"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        lib = _front_end(self.resources or str(Path(__file__).parent))
        self._handle = lib.rotorbearing_attach()
        if not self._handle:
            raise RuntimeError("RotorBearing: this slave runs only under the FMU's C front "
                               "end (binaries/<platform>/RotorBearing.so)")
        self._step = lib.rotorbearing_step

    def do_step(self, current_time, step_size):
        # The front end logs a failed step (with the step's message) and returns fmi2Error.
        return self._step(self._handle, current_time, step_size) == 0
