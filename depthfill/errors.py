"""Exceptions raised by depthfill.

Every problem with user input raises :class:`InputError` (a ``ValueError``) whose message names the
argument or file and the problem, so that the CLI can print it and exit non-zero.
"""


class InputError(ValueError):
    """Bad input: wrong shape, units, range, a missing or unreadable file."""


class SolverError(RuntimeError):
    """The linear system could not be solved (e.g. it is singular)."""
