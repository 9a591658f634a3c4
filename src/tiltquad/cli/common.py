"""What the commands share: the extras they need, a run's progress bar, the bounds on workers, and
holding a second interrupt while a stopped run is saved."""

import os

from ..core.errors import UserError


def require(module, extra, what):
    """Refuse (exit 2, before any work) a command that needs an optional extra that is not installed."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise UserError(f"{what} needs the '{extra}' extra: pip install -e '.[{extra}]' (or: pip install "
                        f"'tiltquad[{extra}]'); tools/reproduce.sh installs it")


class _RunProgress:
    """``progress(k, n)`` for a run: a bar of samples (nothing when not at a terminal)."""

    def __init__(self, label):
        self.label, self.bar = label, None

    def __call__(self, k, n):
        from ..core.progress import bar

        if self.bar is None:
            self.bar = bar(n, self.label, unit="sample")
        self.bar.update(k - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


#: The longest --dask-wait (s): past it a wrong address would look like a hang.
DASK_WAIT_MAX_S = 600.0


def _check_dask_wait(args):
    """``--dask-wait SECONDS``: finite, in (0, DASK_WAIT_MAX_S], and only beside --dask-scheduler."""
    wait = args.dask_wait
    if wait is None:
        return
    if not 0 < wait <= DASK_WAIT_MAX_S:  # NaN fails both
        raise UserError(f"--dask-wait: must be in (0, {DASK_WAIT_MAX_S:g}] s, got {wait}")
    if not args.dask_scheduler:
        raise UserError("--dask-wait: only with --dask-scheduler (the scheduler it waits for)")


def _check_dask_local(workers):
    """``--dask-local N``: N worker processes on this machine, at most 4 per core (100,000 of them took
    the machine down before a run started; more than the cores only adds overhead)."""
    if workers is None:
        return
    most = 4 * (os.cpu_count() or 1)
    if not 1 <= workers <= most:
        raise UserError(f"--dask-local: must be in 1 .. {most} (4 worker processes per core of this machine), "
                        f"got {workers}")


def _hold_further_interrupts():
    """After a Ctrl-C or SIGTERM stopped a run: ignore the next ones while what was computed is saved (an
    impatient second Ctrl-C killed the process by its signal instead of the documented exit 130)."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


