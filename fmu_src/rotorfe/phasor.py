"""The phasor convention used everywhere in rotorfe and rotorbal.

A synchronous (1X) signal is ``s(t) = A cos(theta(t) - phi)``, where ``theta`` is the rotor
angle (rad) counted from the keyphasor mark in the direction of rotation, ``A`` the 0-peak
amplitude and ``phi`` the phase lag from the keyphasor mark to the positive peak.  As a
complex number ``S = A exp(-i phi)``, so that ``s = Re(S exp(i theta))``.  The harmonic
solver uses the same convention with ``theta = w t``: ``q(t) = Re(Q exp(i w t))``.
"""

from __future__ import annotations

import numpy as np


def from_amp_lag(amplitude, lag_deg):
    """Complex phasor from amplitude and phase lag.

    Parameters
    ----------
    amplitude : array_like
        0-peak amplitude (any unit; the phasor carries the same unit).
    lag_deg : array_like
        Phase lag from the keyphasor mark to the positive peak (deg).

    Returns
    -------
    numpy.ndarray or complex
        ``amplitude * exp(-i * lag)``.
    """
    return np.asarray(amplitude, dtype=float) * np.exp(-1j * np.deg2rad(np.asarray(lag_deg, dtype=float)))


def to_amp_lag(phasor):
    """Amplitude and phase lag of a complex phasor.

    Parameters
    ----------
    phasor : array_like of complex
        ``S = A exp(-i phi)``.

    Returns
    -------
    amplitude : numpy.ndarray
        ``|S|`` (unit of the phasor).
    lag_deg : numpy.ndarray
        ``phi`` in [0, 360) (deg).
    """
    s = np.asarray(phasor, dtype=complex)
    lag = np.mod(-np.rad2deg(np.angle(s)), 360.0)
    lag = np.where(lag >= 360.0, 0.0, lag)
    return np.abs(s), lag
