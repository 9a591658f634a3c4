"""Progress bars for long work (tqdm), on stderr, shown only to a person watching.

Every step that can take more than a couple of seconds (compiling, the inverse kinematics, runs,
figures, animations, exports, campaigns) reports through :func:`bar` or :func:`step`. Nothing is
shown when stderr is not a terminal (a log file, CI) or when :func:`set_quiet` was called (the
command line's ``--quiet``).
"""

import sys
import time
from contextlib import contextmanager

_QUIET = False


def set_quiet(quiet=True):
    """Silence (or restore) every progress display of this process."""
    global _QUIET
    _QUIET = bool(quiet)


def shown():
    """Whether progress is displayed: not quiet, and stderr is a terminal."""
    return not _QUIET and hasattr(sys.stderr, "isatty") and sys.stderr.isatty()


#: How often (s) a shown note or bar redraws itself with its elapsed time, so that no wait on a
#: terminal is longer than this without something moving.
TICK_S = 1.0


class _Ticker:
    """A daemon thread that calls ``draw()`` every :data:`TICK_S` until stopped."""

    def __init__(self, draw):
        import threading

        self._stop = threading.Event()
        self._draw = draw
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.wait(TICK_S):
            try:
                self._draw()
            except Exception:  # noqa: BLE001 - a display that cannot redraw must not stop the work
                return

    def stop(self):
        self._stop.set()
        self._thread.join()


def bar(total, desc, unit="it", enabled=True):
    """A tqdm bar of ``total`` steps (disabled when not :func:`shown` or not ``enabled``); use
    ``.update(n)`` and ``.close()``. A shown bar redraws every :data:`TICK_S` (its elapsed time moves
    while a long step runs)."""
    from tqdm import tqdm

    class _Bar(tqdm):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._ticker = None if self.disable else _Ticker(self.refresh)

        def close(self):
            ticker, self._ticker = getattr(self, "_ticker", None), None
            if ticker is not None:
                ticker.stop()
            super().close()

    return _Bar(total=total, desc=desc, unit=unit, disable=not (enabled and shown()), file=sys.stderr, leave=False,
                dynamic_ncols=True, mininterval=0.2)


@contextmanager
def step(desc):
    """A one-line note for a step with no count (``compiling ...``): printed when shown, its elapsed time
    redrawn every :data:`TICK_S`, and its time when done."""
    if not shown():
        yield
        return
    start = time.perf_counter()
    print(f"{desc} ...", end="", file=sys.stderr, flush=True)

    def draw():
        print(f"\r{desc} ... {time.perf_counter() - start:.0f} s", end="", file=sys.stderr, flush=True)

    ticker = _Ticker(draw)
    try:
        yield
    finally:
        ticker.stop()
        print(f"\r{desc} ... {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
