"""The C time step of the rotor (``rotorstep.h``): ctypes binding and compile helper."""

from .rotorstep import (OPT_FLAGS, SOURCES, WIN64_FLAGS, Layout, Step, StepError,
                        build_library, default_library, isa, load_library)

__all__ = ["OPT_FLAGS", "SOURCES", "WIN64_FLAGS", "Step", "StepError", "Layout",
           "build_library", "default_library", "isa", "load_library"]
