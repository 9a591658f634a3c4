"""Exceptions shared by the whole package.

A :class:`UserError` is the user's to fix (a bad value in a file or an
argument); the command-line tool prints its message on one line, without a
traceback, and exits non-zero.
"""


class UserError(ValueError):
    """Bad input from the user: the message names the field and the reason."""


class ConfigError(UserError):
    """A configuration value that fails validation."""


class UnreachableReference(UserError):
    """The inverse kinematics found no joint-space reference for a target.

    Parameters
    ----------
    message : str
        What failed and where.
    index : int
        Index of the first sample that could not be solved.
    """

    def __init__(self, message, index=0):
        super().__init__(message)
        self.index = index
