"""A part written in Python (a wind, an allocation, a controller inside a force loop) inside the compiled loop.

The compiled loop calls its wind and its allocation as compiled laws of fixed signatures
(:mod:`tiltquad.core.kernel`). A part of the user's own in Python is handed to it as one such law
whose body calls back into Python (Numba's ``objmode``) to the part's own method: the loop, the
plant, the sensor and the logs are the compiled ones, and only the part runs in Python (some
8 µs a call on top of the part's own cost, against the Python loop's Pinocchio plant).

A law cannot hold a Python object, so the law's first parameter is a key into :data:`_ACTIVE`,
where the part's :class:`Bridged` record lives for as long as the run's records hold it. Compiled
code does not see an exception raised in the callback; the callback keeps its first one in the
record (:attr:`Bridged.problem`), hands the loop NaN, and the run's end names it.
"""

import itertools
import traceback
import weakref


class Bridged:
    """A Python part in a compiled run: the part, its key, what kind it is ('wind', 'allocation',
    'controller'), and the first problem it had (its exception or its unusable output, in words; '' while
    none) with its place among every part's problems (``failed``: 1 for the first in this process)."""

    __slots__ = ("part", "key", "kind", "problem", "failed", "stop", "__weakref__")

    def __init__(self, part, key, kind):
        self.part, self.key, self.kind = part, key, kind
        self.problem, self.failed = "", 0
        self.stop = 0  # a controller's: the Stop its problem ends the run with

    def fail(self, problem):
        """Keep the first problem (later calls are told to stop at once: :func:`active` gives None)."""
        if not self.problem:
            self.problem, self.failed = problem, next(_FAILURES)


#: key -> :class:`Bridged`, for as long as a run's records hold it (a weak map: nothing to release).
_ACTIVE = weakref.WeakValueDictionary()
_KEYS = itertools.count(1)
_FAILURES = itertools.count(1)  # the order problems came in: a part fed the NaN of another fails after it


def bridge(part, kind):
    """A new :class:`Bridged` for ``part``, registered under a fresh key (a float64 in the law's
    parameters: keys stay far below 2**53)."""
    record = Bridged(part, next(_KEYS), kind)
    _ACTIVE[record.key] = record
    return record


def active(key):
    """The :class:`Bridged` of ``key`` while it has had no problem, else None (the callback then hands
    the loop NaN at once)."""
    record = _ACTIVE.get(int(key))
    return None if record is None or record.problem else record


def raised(exc):
    """An exception and where it was raised (its innermost frame), in words: 'ZeroDivisionError:
    division by zero at gusts.py:31'."""
    where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ is not None else None
    at = f" at {where.filename}:{where.lineno}" if where is not None else ""
    return f"{type(exc).__name__}: {exc}{at}"


def first_problem(records):
    """The one of ``records`` (:class:`Bridged`) whose problem came first (the cause: the others may only
    have been handed its NaN), or None."""
    failed = [r for r in records if r.problem]
    return min(failed, key=lambda r: r.failed) if failed else None
