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


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C or SIGTERM, with what it had computed: ``result``, a
    :class:`~tiltquad.sim.SimResult` of status ``interrupted`` (the samples before the signal).

    A :class:`KeyboardInterrupt`, so that whatever stops on an interruption (a campaign) still does;
    a caller that can save the partial run (``tiltquad run``) catches this one.
    """

    def __init__(self, result):
        super().__init__(result.message)
        self.result = result


def interrupted(exc):
    """Whether ``exc`` is, or was raised because of, a Ctrl-C (:class:`KeyboardInterrupt`).

    A signal that arrives while compiled code runs is raised when that code returns, and CPython
    then reports it as a ``SystemError`` ("returned a result with an exception set") caused by the
    ``KeyboardInterrupt``: such an error is an interruption, never a run's failure.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
