"""The C time step of the rotor (``rotorstep.h``): ctypes binding and compile helper."""

from .rotorstep import (OPT_FLAGS, Layout, Step, StepError, build_library, default_library,
                        load_library)

__all__ = ["OPT_FLAGS", "Step", "StepError", "Layout", "build_library", "default_library", "load_library"]
