"""Errors raised by the rotorfe FE core.  All subclass built-in exceptions."""

from __future__ import annotations


class RotorError(Exception):
    """Base class of every error the core raises on purpose."""


class ModelError(RotorError, ValueError):
    """A rotor definition is invalid.

    Carries every problem found, so a user fixes them all in one pass.

    Parameters
    ----------
    problems : list of str
        One line per problem, each naming the key path, the value and what was expected.
    source : str, optional
        File name (or other origin) of the definition.
    """

    def __init__(self, problems, source=None):
        self.problems = list(problems)
        self.source = source
        where = f"{source}: " if source else ""
        if len(self.problems) == 1:
            msg = f"{where}{self.problems[0]}"
        else:
            msg = f"{where}{len(self.problems)} problems:\n  " + "\n  ".join(self.problems)
        super().__init__(msg)


class UnsupportedRotorError(ModelError):
    """The stiffness matrix is singular: the rotor is not supported."""


class SpeedGridError(RotorError, ValueError):
    """A speed grid is empty, reversed, or not finite."""


class ForcingError(RotorError, ValueError):
    """A forcing definition (unbalance, eccentricity, bow) is invalid."""
