"""Running a packed run's compiled code and saying how it ended: the compiled loop a slice at a time, off the
main thread so that a Ctrl-C or SIGTERM reaches its handler (:func:`run_compiled`), a Python law on the compiled
plant (:func:`run_stepped`), and the status and message of either (:func:`ending`). :mod:`tiltquad.sim.loop`
chooses the path and packs the run; this module runs it.
"""

from contextlib import nullcontext

import numpy as np

from ..core.interrupts import Background, deferred_interrupts
from ..core.bridge import first_problem
from ..core.status import Status, Stop, stop_message
from .checks import carrying_at


#: The compiled loop runs in slices of about this much wall time (s): between slices it hands an
#: interruption on (compiled code cannot be stopped midway) and reports its progress.
SLICE_WALL = 0.2

#: After a Ctrl-C or SIGTERM, how long (s) the main thread waits for a slice to return before it
#: leaves it running (a compiled law that never returns) and stops the run with what came before.
SLICE_GRACE = 2.0

#: Slices left running past :data:`SLICE_GRACE` in this process (their threads; each holds a core
#: until the process ends: compiled code cannot be stopped from outside).
ABANDONED = []


def _off_main(call, came):
    """``call()`` (a slice of compiled samples) on a thread of its own while the main thread waits, so
    that a signal reaches its handler (:func:`~tiltquad.core.interrupts.deferred_interrupts` notes it in
    ``came``) even while compiled code runs; ``(True, value)``, or ``(False, None)`` when a signal
    came and ``call`` had not returned :data:`SLICE_GRACE` s later (it runs on: :data:`ABANDONED`).

    Off the main thread (a threaded executor's worker), where no handler runs, it is ``call()``.
    The compiled loop releases the interpreter (``nogil``); a thread's start costs some 0.1 ms a
    slice, and the samples are the same wherever they run.
    """
    import threading
    from time import perf_counter

    if threading.current_thread() is not threading.main_thread():
        return True, call()
    slice_ = Background(call, "tiltquad-compiled-slice")
    since = None
    while not slice_.wait(0.05):  # returns at once when the slice ends; wakes to look at ``came`` otherwise
        if came and since is None:
            since = perf_counter()
        if since is not None and perf_counter() - since >= SLICE_GRACE:
            ABANDONED.append(slice_.thread)
            return False, None
    return True, slice_.result()


def run_compiled(plant, packed, log_table, progress=None):
    """Run :func:`tiltquad.sim.compiled.run_samples` on ``packed`` (a
    :class:`~tiltquad.sim.records.CompiledRun`), a slice of samples at a time,
    and say how it ended.

    A slice is sized to take about :data:`SLICE_WALL` s of wall time; a Ctrl-C or SIGTERM that comes
    during one stops the run after it (status ``interrupted``, every sample done kept), and
    ``progress(k, n)`` is called after each. The samples do not depend on where the slices fall: a
    run resumes from what :class:`~tiltquad.sim.workspace.Work` carries.
    """
    from time import perf_counter

    from ..core.compile_cache import compile_note
    from . import compiled as loop
    from .workspace import new_work

    run = packed.run
    n_steps = run.step.n_steps
    no_command = np.zeros(1)
    work = new_work(run)
    for record in packed.bridged:  # a Python law called back reads the measured contact force there
        if record.kind == "controller":
            record.part.work = work
    code, done, first, size, stuck = 0, 0, 0, 64, False
    with deferred_interrupts() as came:
        while True:
            last = min(first + size - 1, n_steps)
            began = perf_counter()
            note = compile_note(loop.run_samples, "the simulation loop") if first == 0 else nullcontext()
            with note:
                returned, value = _off_main(
                    lambda: loop.run_samples(run, log_table, work, np.int64(first), np.int64(last), np.bool_(False),
                                             np.int64(loop.CONTROLLER), no_command), came)
            if not returned:  # the slice runs on in its thread: keep the rows it had logged (it writes no
                # row before the one it is at)
                code, done, stuck = int(Stop.INTERRUPTED), int(work.logged[0]), True
                break
            code, done = value
            if code != 0 or last == n_steps:
                break
            if came:
                code = int(Stop.INTERRUPTED)
                break
            if progress is not None:
                progress(done, n_steps + 1)
            took = perf_counter() - began
            if first > 0:  # the first slice may include the compile: not a measure of the speed
                size = int(min(max(size * SLICE_WALL / max(took, 1e-6), 64), 1 << 20))
            else:
                size = 1024
            first = last + 1
    status, message = ending(plant, packed, work, code, done, stuck=stuck)
    return status, message, done, came


def run_stepped(plant, controller, packed, table, log_table, progress=None):
    """Run a stepped run (:func:`tiltquad.sim.stepped.stepped_samples`) and say how it ended:
    ``(status, message, samples done)``; a Ctrl-C keeps every sample logged before it."""
    from .stepped import stepped_samples
    from .workspace import new_work

    work = new_work(packed.run)
    try:
        code, done, refused = stepped_samples(controller, packed.run, log_table, work, table, progress)
    except KeyboardInterrupt:
        code, done, refused = int(Stop.INTERRUPTED), int(work.logged[0]), ""
    status, message = ending(plant, packed, work, code, done, refused=refused)
    return status, message, done


def ending(plant, packed, work, code, done, stuck=False, refused=""):
    """``(status, message)`` of a compiled or stepped run that returned the stop ``code`` after ``done``
    samples (``stuck``: its slice runs on; ``refused``: why a Python law's output was refused), and the
    plant left as the Python loop leaves it."""
    sample_time, n_steps = packed.run.step.Ts, packed.run.step.n_steps
    y = work.y
    # Leave the plant as the Python loop would: carrying, if a sample at or past t_attach got as far
    # as the pick-up (the last such sample is the one that failed its control, or the last one logged).
    last = done if code in (Stop.CONTROL_FAILED, Stop.LAW_RAISED) else done - 1
    if plant.payload is not None and last >= 0 and carrying_at(last * sample_time, float(plant.payload.t_attach)):
        plant.attach_payload()
    failed = first_problem(packed.bridged)
    if failed is not None and code != Stop.INTERRUPTED:  # a part in Python failed: its NaN stopped the run
        if failed.kind == "controller":  # (as the other paths say it: a Python law's output refused)
            return stop_message(failed.stop, done * sample_time, detail=failed.problem)
        return stop_message(Stop.PART_FAILED, done * sample_time, detail=f"the {failed.kind} failed: {failed.problem}")
    if code == Stop.NONE:
        return Status.OK, f"completed {n_steps * sample_time:g} s ({done} samples)"
    t_stop = done * sample_time
    detail = ""
    if code == Stop.CRASHED:
        from ..model.multibody import PIN_ORDER

        detail = plant.contact_message(y[:8][PIN_ORDER], y[8:16][PIN_ORDER])
    elif refused:
        detail = refused
    elif code == Stop.CONTROL_FAILED:
        from .python import control_failure

        detail = control_failure(int(work.law_code[0]), work.f_qm)
    elif stuck:
        detail = (f", and the compiled loop had not returned {SLICE_GRACE:g} s later (a compiled law that never "
                  f"returns?): it runs on, on one core, until the process ends")
    return stop_message(code, t_stop, theta=float(y[4]), reference=packed.reference_message, detail=detail)
