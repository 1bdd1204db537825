"""Modal balancing solver after Deepthikumar et al. (2013) §3, and beyond it.

- :func:`identify`: distributed eccentricity (and bow, disc unbalance) from 1X phasors;
- :func:`quantify`: the Norm (eq. 32) and sampled eccentricity curves;
- :func:`paper_correction`: the paper's single-plane modal correction (eq. 33-35);
- :func:`optimal_correction`: correction masses on 1..N planes minimising the predicted peak
  at control nodes over a band around the critical;
- :func:`predict`: response, peaks and forward/backward whirl (eq. 36-42).

Conventions are those of ``rotorfe``: phasor ``S = A e^{-i lag}`` with the lag from the
keyphasor mark to the positive peak (0..360 deg); angles in the rotor frame from the
keyphasor mark in the direction of rotation; z along the axis from node 1 (m); SI inside.
"""

from .correct import Correction, paper_correction
from .identify import Identification, identify
from .mode import TargetMode, target_mode
from .optimal import optimal_correction
from .predict import Prediction, predict
from .quantify import Quantification, quantify

__all__ = ["identify", "Identification", "quantify", "Quantification", "paper_correction",
           "optimal_correction", "Correction", "predict", "Prediction", "target_mode",
           "TargetMode"]
