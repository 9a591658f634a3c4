"""Signals and threads around code that cannot be stopped midway: holding SIGINT and SIGTERM back while
compiled code runs (:func:`deferred_interrupts`, :func:`redeliver`), and a call on a thread of its own that
the caller waits on with a bound (:class:`Background`). The exceptions a stop raises are in
:mod:`tiltquad.core.errors`."""

import signal
import threading
from contextlib import contextmanager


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
