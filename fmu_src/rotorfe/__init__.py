"""rotorfe: finite-element model of a flexible rotor on bearings (pure numpy/scipy).

No FMI knowledge lives here: the FMU slave and the harness are both thin users of it.
SI units throughout; nodes are 1-based in every user-facing place.
"""

from .assembly import RotorSystem
from .exceptions import (ForcingError, ModelError, RotorError, SpeedGridError,
                         UnsupportedRotorError)
from .forcing import Excitation, ForcingVectors, PointUnbalance, forcing_vectors
from .harmonic import harmonic_response, harmonic_response_block
from .loader import list_models, load_model, models_dir, rotor_from_dict
from .modal import Campbell, Modes, campbell, modes
from .model import Rotor

__all__ = [
    "RotorSystem", "Rotor", "load_model", "list_models", "models_dir", "rotor_from_dict",
    "modes", "Modes", "campbell", "Campbell", "harmonic_response", "harmonic_response_block",
    "Excitation", "PointUnbalance", "ForcingVectors", "forcing_vectors",
    "RotorError", "ModelError", "UnsupportedRotorError", "SpeedGridError", "ForcingError",
]
