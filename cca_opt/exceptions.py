"""Exception hierarchy of cca_opt.

Every error the package raises on purpose derives from :class:`CCAError`, so a
caller can catch the package's failures without catching unrelated ones.
"""

from __future__ import annotations


class CCAError(Exception):
    """Base class of every exception raised by cca_opt."""


class ProblemError(CCAError, ValueError):
    """Bad input: a field of an encounter, an option or a scenario is invalid.

    The message names the field, the value received and what is allowed.
    """


class BackendNotFound(CCAError, LookupError):
    """An unknown method or backend, or a backend whose package is not installed.

    The message lists what is available and the ``pip install`` extra that installs
    a missing backend.
    """


class SolverError(CCAError):
    """A solver failed, or returned a point that fails the feasibility check.

    Attributes
    ----------
    status : str or None
        The package status of the failed solve, when known.
    extras : dict
        Backend details (solver status, residuals, per-start reports).
    """

    def __init__(self, message: str, status: str | None = None, extras: dict | None = None):
        super().__init__(message)
        self.status = status
        self.extras = dict(extras or {})
