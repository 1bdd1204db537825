"""Argument parsing shared by subcommands (model selection, speed grids)."""

from __future__ import annotations

import argparse

import numpy as np

from rotorfe import RotorSystem, load_model
from rotorfe.exceptions import SpeedGridError

DEFAULT_MODEL = "deepthikumar2013"


def add_model_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", nargs="?", default=DEFAULT_MODEL,
                        help="bundled model name (a file in models/) or a path to a TOML "
                             f"file (default: {DEFAULT_MODEL})")


def load_system(name: str) -> RotorSystem:
    return RotorSystem(load_model(name))


def parse_speed_grid(text: str, option: str = "--speeds") -> np.ndarray:
    """``START:STOP:COUNT`` in Hz -> increasing array of speeds (Hz)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise SpeedGridError(f"{option}: expected START:STOP:COUNT in Hz, got {text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
        count = int(parts[2])
    except ValueError:
        raise SpeedGridError(f"{option}: expected numbers START:STOP:COUNT, got {text!r}") from None
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise SpeedGridError(f"{option}: expected finite speeds, got {text!r}")
    if count < 1:
        raise SpeedGridError(f"{option}: expected COUNT >= 1, got {count}")
    if count > 1 and stop <= start:
        raise SpeedGridError(f"{option}: expected STOP > START (an increasing grid), got "
                             f"{start:g} to {stop:g}")
    if start < 0:
        raise SpeedGridError(f"{option}: expected START >= 0 Hz, got {start:g}")
    return np.linspace(start, stop, count)
