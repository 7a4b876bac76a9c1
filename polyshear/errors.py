"""The one exception type for bad input.

`InputError` is a `ValueError`, so Python callers can catch either; the command line
turns it into a one-line message and exit status 2 (see `polyshear.cli`).
"""


class InputError(ValueError):
    """A parameter, option or file that polyshear refuses, with a one-line reason."""


class RunLocked(InputError):
    """Another process (or thread) holds the partial run of this output: it is writing it."""
