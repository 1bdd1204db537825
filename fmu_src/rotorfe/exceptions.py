"""Errors raised by the rotorfe FE core.  All subclass built-in exceptions."""

from __future__ import annotations


class RotorError(Exception):
    """Base class of every error the core raises on purpose."""


class ProblemsMixin:
    """Gives an exception the full list of problems found, each naming field, value and
    expectation, and a message that lists them all (``source: N problems: ...``).

    Parameters
    ----------
    problems : list of str or str
        One line per problem.
    source : str, optional
        File name (or other origin) of the data.
    """

    def __init__(self, problems, source=None):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        self.source = source
        where = f"{source}: " if source else ""
        if len(self.problems) == 1:
            msg = f"{where}{self.problems[0]}"
        else:
            msg = f"{where}{len(self.problems)} problems:\n  " + "\n  ".join(self.problems)
        super().__init__(msg)


class ModelError(ProblemsMixin, RotorError, ValueError):
    """A rotor definition is invalid; carries every problem found (see :class:`ProblemsMixin`),
    so a user fixes them all in one pass."""


class UnsupportedRotorError(ModelError):
    """The stiffness matrix is singular: the rotor is not supported."""


class SpeedGridError(RotorError, ValueError):
    """A speed grid is empty, reversed, or not finite."""


class ForcingError(RotorError, ValueError):
    """A forcing definition (unbalance, eccentricity, bow) is invalid."""


class ExportError(RotorError, ValueError):
    """A model or an export option the C step cannot take (rotorfe.export)."""


class NearCriticalWarning(UserWarning):
    """A synchronous response was solved where the dynamic stiffness is nearly singular
    (condition number beyond :data:`rotorfe.harmonic.COND_WARN`): at or next to an undamped
    critical speed, or on a very fine mesh; the relative accuracy is about eps x cond."""
