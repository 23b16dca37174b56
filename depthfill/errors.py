"""Exceptions raised by depthfill.

Every problem with user input raises :class:`InputError` (a ``ValueError``) whose message names the
argument or file and the problem, so that the CLI can print it and exit non-zero.
"""


class InputError(ValueError):
    """Bad input: wrong shape, units, range, a missing or unreadable file."""


class MissingDependency(InputError, ImportError):
    """An optional dependency is not installed: the message names the extra that installs it (the CLI prints it
    on one line, as any InputError)."""


class SolverError(RuntimeError):
    """The linear system could not be solved (e.g. it is singular)."""


class InputWarning(UserWarning):
    """Input that is used as given but is probably a mistake (intrinsics of another resolution, millimetres given
    as metres, a solve whose weights clamp most pixels): the message names what looks wrong and the likely fix."""


def warn_input(message: str) -> None:
    """Issue an :class:`InputWarning` attributed to the caller's code: the first frame outside the depthfill
    package (so Python shows it once per call site of the user's, whichever entry point led here)."""
    import os
    import sys
    import warnings

    package = os.path.dirname(os.path.abspath(__file__))
    level, frame = 2, sys._getframe(1)  # stacklevel 2: warn_input's caller
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package + os.sep):
        level, frame = level + 1, frame.f_back
    warnings.warn(message, InputWarning, stacklevel=level)
