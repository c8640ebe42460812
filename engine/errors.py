"""The one user-facing error type, and the warnings the library gives.

Every problem with user input (files, ship presets, CLI arguments, coefficient names) raises
InputError with a message naming the file, row, column or field.  The CLI turns it into a one-line
message and exit status 2; the dashboard into a notification.  Advice that does not stop the work
(a track recorded for another ship, a suspicious fit) is a `ShipidWarning` through the standard
`warnings` module: the CLI prints it as one line, notebooks show it, tests can assert it.
"""
import warnings as _warnings


class InputError(ValueError):
    """Bad user input; the message names the file/row/column/field at fault."""


class ShipidWarning(UserWarning):
    """Advice from the library: the work went on, but the user should know."""


def warn(message: str) -> None:
    _warnings.warn(message, ShipidWarning, stacklevel=3)
