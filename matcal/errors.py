"""Error types whose message is one clear line for the user.

Library code raises :class:`MatcalError` (or a subclass) for anything a user
can fix: bad input, unreadable media, a solve that does not converge. The CLI
prints ``matcal: error: <message>`` on stderr and exits non-zero; it never
shows a traceback for these.
"""

__all__ = ["MatcalError", "InputError", "ConvergenceError", "MeasurementError"]


class MatcalError(Exception):
    """Base class: ``str(err)`` is a single line meant for the user."""

    exit_code = 2


class InputError(MatcalError):
    """Bad user input: missing file, bad specimen value, wrong kind of media."""


class MeasurementError(MatcalError):
    """The media could not be measured: no grid found, strip not found, ..."""

    exit_code = 3


class ConvergenceError(MatcalError):
    """A solve or a fit did not converge."""

    exit_code = 4
