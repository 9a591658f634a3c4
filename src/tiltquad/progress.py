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


def bar(total, desc, unit="it", enabled=True):
    """A tqdm bar of ``total`` steps (disabled when not :func:`shown` or not ``enabled``); use
    ``.update(n)`` and ``.close()``."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=not (enabled and shown()), file=sys.stderr, leave=False,
                dynamic_ncols=True, mininterval=0.2)


@contextmanager
def step(desc):
    """A one-line note for a step with no count (``compiling ...``): printed when shown, with its time when done."""
    if not shown():
        yield
        return
    start = time.perf_counter()
    print(f"{desc} ...", end="", file=sys.stderr, flush=True)
    try:
        yield
    finally:
        print(f" {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
