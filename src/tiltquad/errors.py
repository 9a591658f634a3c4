"""Exceptions shared by the whole package.

A :class:`UserError` is the user's to fix (a bad value in a file or an
argument); the command-line tool prints its message on one line, without a
traceback, and exits non-zero.
"""

import signal
import threading
from contextlib import contextmanager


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


@contextmanager
def deferred_interrupts():
    """A context that holds SIGINT and SIGTERM back while compiled code runs.

    Compiled code cannot be stopped midway, and a signal raised as it returns would discard what it
    returned. Inside the context a signal is only noted in the list it yields; the caller keeps its
    results, then calls :func:`redeliver` with that list after the context, which hands the first
    signal to the handler that was there before (a Ctrl-C's KeyboardInterrupt, a campaign's stop).
    Outside the main thread, where handlers cannot be set, it holds nothing.
    """
    came, previous = [], {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda number, frame: came.append(number))
    try:
        yield came
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def redeliver(came):
    """Raise again the first signal :func:`deferred_interrupts` held (nothing if none came)."""
    if came:
        signal.raise_signal(came[0])


class Background:
    """``fn()`` started at once on a daemon thread of its own (named ``name``), for a call that may
    never return (a compiled law stuck in a loop, a server that never answers): the caller waits on
    it with a bound (:meth:`wait`) instead of being held by it, and a call it gives up on is left
    behind, never joined."""

    def __init__(self, fn, name):
        self._box = {}

        def target():
            try:
                self._box["value"] = fn()
            except BaseException as exc:  # noqa: BLE001 - the caller's to raise again or to classify
                self._box["error"] = exc

        self.thread = threading.Thread(target=target, name=name, daemon=True)
        self.thread.start()

    def wait(self, timeout):
        """Whether the call has returned (or raised), waiting up to ``timeout`` s for it."""
        self.thread.join(timeout)
        return not self.thread.is_alive()

    @property
    def error(self):
        """What the call raised (None if it returned, or is still running)."""
        return self._box.get("error")

    def result(self):
        """What the call returned, or what it raised raised again (call once it has returned)."""
        if "error" in self._box:
            raise self._box["error"]
        return self._box["value"]
