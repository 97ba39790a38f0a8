"""User-facing errors: one line naming the file/field/port, never a traceback."""


class HilError(Exception):
    """A problem the user can fix (bad file, bad argument, missing port).

    The CLI prints ``str(err)`` on one line and exits with ``exit_code``.
    """

    exit_code = 2
