"""Independent tasks on worker processes, in this process or on a Dask cluster: the one runner.

The study, the batch API and the campaigns all run their simulations through
:class:`TaskRunner`: tasks are submitted with a key, at most ``window`` of them are in
flight at a time (the rest wait here, so memory stays bounded and a stop loses only those
in flight), and :meth:`TaskRunner.results` yields ``(key, result)`` as each finishes. A task
may submit more tasks from the results it gets (the study's tracking runs wait for the IK).

Worker processes die with their parent: on Linux each asks the kernel to kill it when its
parent exits (``PR_SET_PDEATHSIG``), and every worker also watches its parent's pid, so a
killed command leaves no orphan behind.
"""

import os
import signal
import threading
from collections import deque

#: The most worker processes a command starts (far more than any machine's cores; a bound before work).
MAX_JOBS = 1024


#: How often (s) a worker checks that its parent still lives (where the kernel cannot tell it).
PARENT_CHECK_S = 1.0


def _init_worker(parent, setup=None, setup_args=()):
    """Worker initializer: die with ``parent``, then run the caller's ``setup(*setup_args)``."""
    _die_with_parent(parent)
    if setup is not None:
        setup(*setup_args)


def _die_with_parent(parent):
    """End this process when ``parent`` ends."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the call above took effect
        os._exit(1)

    def watch():
        import time

        while True:
            time.sleep(PARENT_CHECK_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def default_jobs():
    """Worker processes to use by default: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return os.cpu_count() or 1


class TaskRunner:
    """Run ``fn(*args)`` tasks serially (``jobs=1``), on ``jobs`` worker processes, or on a Dask ``client``.

    Parameters
    ----------
    jobs : int, optional
        Worker processes (default: the cores available); 1 runs every task in this process,
        in submission order. Ignored with ``client``.
    client : distributed.Client, optional
        Run the tasks on this Dask cluster (each retried up to ``retries`` times if a worker dies).
    window : int, optional
        Tasks in flight at most (default: 4 per worker).
    retries : int
        Dask retries of a task whose worker died.
    setup : callable, optional
        Run once in each local worker process (and here when serial) before its first task, with
        ``setup_args``: what every task needs (an animation's figure) is built once per worker.

    Use it as a context manager; the pool is shut down on exit (tasks not started are dropped). An exit
    by an exception (a Ctrl-C, SIGTERM) kills the workers: their tasks in flight are dropped, not waited for.
    """

    def __init__(self, jobs=None, client=None, window=None, retries=5, setup=None, setup_args=()):
        jobs = default_jobs() if jobs is None else int(jobs)
        if jobs < 1:
            raise ValueError(f"jobs: must be >= 1, got {jobs}")
        self.jobs, self.client, self.retries = jobs, client, int(retries)
        workers = jobs if client is None else max(1, len(client.scheduler_info().get("workers", {})) or 1)
        self.window = max(1, int(window) if window is not None else 4 * workers)
        self._setup, self._setup_args = setup, tuple(setup_args)
        if setup is not None and client is not None:
            raise ValueError("setup: runs in local workers only, not on a Dask cluster")
        self._backlog = deque()
        self._source = None
        self._running = {}
        self._pool = None

    @property
    def serial(self):
        return self.client is None and self.jobs == 1

    def __enter__(self):
        if self.client is None and self.jobs > 1:
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=self.jobs, initializer=_init_worker,
                                             initargs=(os.getpid(), self._setup, self._setup_args))
        elif self.serial and self._setup is not None:
            self._setup(*self._setup_args)
        return self

    def __exit__(self, *exc):
        self._backlog.clear()
        self._source = None
        if self._pool is not None:
            for fut in self._running:
                fut.cancel()
            if exc[0] is None:
                self._pool.shutdown(wait=True, cancel_futures=True)
            else:  # stopped (a signal, an error): the tasks in flight are dropped, so not waited for either:
                # one may never end (a compiled law that never returns holds its worker)
                workers = list((getattr(self._pool, "_processes", None) or {}).values())
                calls = getattr(self._pool, "_call_queue", None)
                if calls is not None:  # its feeder may be stuck writing a task's arguments to a worker killed
                    calls.cancel_join_thread()  # below: the interpreter's exit would wait on it for good
                self._pool.shutdown(wait=False, cancel_futures=True)
                for worker in workers:
                    worker.kill()
                for worker in workers:
                    worker.join(10)
            self._pool = None
        elif self.client is not None:
            for fut in self._running:
                fut.cancel()
        self._running.clear()
        return False

    def submit(self, key, fn, *args):
        """Queue ``fn(*args)``; its result comes back from :meth:`results` with ``key``."""
        self._backlog.append((key, fn, args))
        self._fill()

    def submit_from(self, tasks):
        """Queue the ``(key, fn, args)`` of an iterable (``args`` a tuple), drawn only as the window has room (a campaign's
        million tasks are never all in memory)."""
        self._source = iter(tasks)
        self._fill()

    def _next(self):
        if self._backlog:
            return self._backlog.popleft()
        if self._source is not None:
            for key, fn, args in self._source:
                return key, fn, tuple(args)
            self._source = None
        return None

    def _fill(self):
        if self.serial:
            return
        while len(self._running) < self.window:
            task = self._next()
            if task is None:
                return
            key, fn, args = task
            if self.client is not None:
                fut = self.client.submit(fn, *args, pure=False, retries=self.retries)
            else:
                fut = self._pool.submit(fn, *args)
            self._running[fut] = key

    def results(self):
        """Yield ``(key, result)`` as tasks finish (in submission order when serial); a task's
        exception is raised here. Tasks submitted while iterating are run too."""
        if self.serial:
            while True:
                task = self._next()
                if task is None:
                    return
                key, fn, args = task
                yield key, fn(*args)
        while self._running:
            for fut in self._wait():
                key = self._running.pop(fut)
                result = fut.result()
                self._fill()
                yield key, result
            self._fill()

    def _wait(self):
        """The futures that are done (at least one), waiting for them."""
        if self.client is not None:
            from distributed import wait

            done, _ = wait(list(self._running), return_when="FIRST_COMPLETED")
        else:
            from concurrent.futures import FIRST_COMPLETED, wait

            done, _ = wait(list(self._running), return_when=FIRST_COMPLETED)
        return list(done)


def run_all(fn, tasks, jobs=None, client=None, label=None):
    """``[fn(*task) for task in tasks]`` in input order, on a :class:`TaskRunner`; with ``label``, a
    progress bar of the tasks done (:func:`tiltquad.core.progress.bar`)."""
    from .progress import bar

    tasks = list(tasks)
    out = [None] * len(tasks)
    done = bar(len(tasks), label or "", unit="run", enabled=label is not None)
    try:
        with TaskRunner(jobs=jobs if len(tasks) > 1 else 1, client=client) as runner:
            for i, task in enumerate(tasks):
                runner.submit(i, fn, *task)
            for i, result in runner.results():
                out[i] = result
                done.update(1)
    finally:
        done.close()
    return out
