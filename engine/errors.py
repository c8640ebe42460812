"""The one user-facing error type.

Every problem with user input (files, ship presets, CLI arguments, coefficient names) raises
InputError with a message naming the file, row, column or field.  The CLI turns it into a one-line
message and exit status 2; the dashboard into a notification.
"""


class InputError(ValueError):
    """Bad user input; the message names the file/row/column/field at fault."""
