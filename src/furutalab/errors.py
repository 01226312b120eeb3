"""Exception hierarchy of furutalab.

Every exception subclasses :class:`FurutalabError` and a built-in, so that callers can catch
either the package's own base class or the usual Python category.
"""

from __future__ import annotations

__all__ = [
    "FurutalabError",
    "ParameterError",
    "DimensionError",
    "DesignError",
    "SimulationError",
    "MissingDependencyError",
    "UsageError",
]


class FurutalabError(Exception):
    """Base class of every error raised by furutalab."""


class ParameterError(FurutalabError, ValueError):
    """A parameter has the wrong type, is not finite, or breaks a rule (e.g. a non-positive mass)."""


class DimensionError(FurutalabError, ValueError):
    """An array has the wrong shape: ``"x0 must have shape (4,), got (3,)"``."""


class DesignError(FurutalabError, RuntimeError):
    """A controller or observer cannot be designed: an assumption of the method fails."""


class SimulationError(FurutalabError, RuntimeError):
    """A simulation cannot be run or produced a non-finite state."""


class MissingDependencyError(FurutalabError, ImportError):
    """An optional dependency is needed; the message says how to install it."""


class UsageError(FurutalabError, ValueError):
    """Bad command-line usage: a flag's value or a combination of flags (the command line exits with 2)."""
