"""A controller written in Python on the compiled plant: the compiled loop's own samples, the law called between them.

The compiled loop (:func:`~tiltquad.sim.compiled.run_samples`) runs a slice of samples with a command
given from outside and stops after the measurement of the next sample; here the command is the
Python law's output at that measurement, and the slice is the law's period. Everything else (the
sensor, the allocation, the actuators, the wind, the payload, the logs, the checks) is the compiled
loop's: nothing of it is written here again, as the learning environments (:mod:`tiltquad.envs`) do.

A call into compiled code unboxes its arguments: the run's records and its
:class:`~tiltquad.sim.workspace.Work`, some hundred arrays, about 0.5 ms through Numba's dispatcher.
They are put once into a typed list of one (:func:`hold`), which passes as a single pointer.
"""

from typing import NamedTuple

import numpy as np
from numba import objmode
from numba.typed import List

from ..control.base import Output
from ..core.kernel import CONTROLLER_SIGNATURE, controller_law, first_class, kernel, shipped_controller_law
from .compiled import ACTUATORS, WRENCH, run_samples
from .python import call_law


@controller_law
def held_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """The law in a stepped run's records: never called (the command comes from outside), there
    because the records always hold one."""
    for i in range(8):
        f_qm[i] = np.nan
    return 0


def held_pack(every=1):
    """The controller pack of a stepped run (:class:`~tiltquad.control.base.ControllerPack`)."""
    from ..control.base import ControllerPack

    return ControllerPack(first_class(held_law, CONTROLLER_SIGNATURE), np.zeros(1), np.zeros(1), 0, int(every))


_LOOPS = {}  # the argument types -> run_samples for them, as a first-class function


def loop_pointer(run, log, work, command):
    """:func:`~tiltquad.sim.compiled.run_samples` for the types of these records (``command`` (c,) the
    command array the caller passes), compiled or loaded from the cache, as a first-class function a
    compiled caller holds and calls through. A kernel that calls ``run_samples`` by name links the
    whole loop into its own code, which LLVM then optimises again: a three-line caller took 50 s to
    compile, 2 s through the pointer (measured cold, this 2-core machine); the stepped path and the
    environments' steps are such callers."""
    from numba import typeof
    from numba.core import types
    from numba.core.types.function_type import CompileResultWAP

    sig = (typeof(run), typeof(log), typeof(work), types.int64, types.int64, types.boolean, types.int64,
           typeof(command))
    if sig not in _LOOPS:
        run_samples.compile(sig)
        _LOOPS[sig] = CompileResultWAP(run_samples.overloads[sig])
    return _LOOPS[sig]


class Held(NamedTuple):
    """A run's records, log table and work, and its loop (:func:`loop_pointer`), as one item of a typed list."""

    run: tuple
    log: np.ndarray
    work: tuple
    loop: object


@kernel
def hold(run, log, work, loop):
    """A typed list holding ``Held(run, log, work, loop)`` (made in compiled code: its methods compile once,
    cached)."""
    held = List()
    held.append(Held(run, log, work, loop))
    return held


@kernel
def advance(held, k_begin, k_end, sense_last, mode, command):
    """:func:`~tiltquad.sim.compiled.run_samples` on the run ``held[0]``, through its loop's pointer."""
    h = held[0]
    return h.loop(h.run, h.log, h.work, k_begin, k_end, sense_last, mode, command)


def _fill(command, out, direct, n_rot, width):
    """Write a law's output, vetted (:func:`~tiltquad.sim.python.call_law`), into ``command``: its entries,
    then its own signal (NaN: none)."""
    if direct:
        command[:n_rot], command[n_rot:2 * n_rot], command[2 * n_rot:width] = out.w, out.alpha, out.tau
    else:
        command[:8] = out.f_qm
    command[width:] = np.nan if out.s is None else out.s


class Stepped(NamedTuple):
    """How a stepped run ended: the loop's stop code (:class:`~tiltquad.core.status.Stop`; 0: none), the
    samples logged, and the reason a law's output was refused ('' when none was)."""

    code: int
    done: int
    refused: str


def stepped_samples(controller, run, log_table, work, table, progress=None):
    """Run every sample of ``run`` (its records: :class:`~tiltquad.sim.records.Run`; its ``work``
    fresh) with ``controller`` called in Python at each of its updates; returns :class:`Stepped`.

    Per update at sample ``k``: the law on what the compiled loop measured at ``k``
    (:class:`~tiltquad.control.base.ControlInput`), then the loop over samples ``k .. k + m - 1``
    with its output held (``m`` the law's samples per update) and the measurement of ``k + m``.
    A law's F_QM goes through the loop's allocation (mode :data:`~tiltquad.sim.records.WRENCH`), an
    actuator command to the actuators (:data:`~tiltquad.sim.records.ACTUATORS`); the law's own signal
    rides after the command, to be logged. A KeyboardInterrupt propagates with every sample before it
    logged (``work.logged``).
    """
    step = run.step
    n_steps, Ts = int(step.n_steps), float(step.Ts)
    n_rot = run.plant.A_c.shape[1] // 2
    every = int(controller.every)
    direct = controller.output == Output.ACTUATORS
    mode = np.int64(ACTUATORS if direct else WRENCH)
    width = 2 * n_rot + 2 if direct else 8
    command = np.zeros(width + 8)
    from ..core.compile_cache import compile_note

    with compile_note(advance, "the stepped loop (a Python controller on the compiled plant)"):
        held = hold(run, log_table, work, loop_pointer(run, log_table, work, command))
        code, done = advance(held, np.int64(0), np.int64(0), np.bool_(True), mode, command)
    k, reported = 0, 0
    while code == 0:
        out, stop, detail = call_law(controller, k * Ts, work.xm, work.dxm, table.sample(k),
                                     work.achieved if k > 0 else None, work.f_m, table, direct, n_rot,
                                     contact=work.contact_in)  # (no force loop on this path: zeros)
        if stop is not None:
            return Stepped(int(stop), k, detail)
        _fill(command, out, direct, n_rot, width)
        last = k + every
        if last > n_steps:  # the last update: through the last sample, which is logged and not integrated past
            code, done = advance(held, k, n_steps, False, mode, command)
            break
        code, done = advance(held, k, last, True, mode, command)  # (Python ints and bools: typed as int64 and
        # bool, the overload of the first call, without a NumPy scalar's construction)
        k = last
        if progress is not None and k - reported >= 1000:
            progress(k, n_steps + 1)
            reported = k
    return Stepped(int(code), int(done), "")


class LawCall:
    """What a Python law called back from the compiled loop needs besides its arguments: the controller,
    the run's reference table (its preview), the sample time (s) and the run's
    :class:`~tiltquad.sim.workspace.Work` (the measured contact force; set once the run's work is made)."""

    __slots__ = ("controller", "table", "sample_time", "work")

    def __init__(self, controller, table, sample_time):
        self.controller, self.table, self.sample_time, self.work = controller, table, float(sample_time), None


def _update_into(key, t, xi, dxi, x1d, dx1d, ddx1d, achieved, contact, f_qm, s):
    """The bridged law's update at sample time ``t`` (s) on what the compiled loop measured and the
    reference it shaped, vetted as every Python law is (:func:`~tiltquad.sim.python.call_law`): its F_QM
    (8,) and signal into ``f_qm``, ``s``; 0, or 1 with NaN written (the problem kept for the run's end)."""
    from ..core.bridge import active
    from ..model.reference import ReferenceSample

    record = active(key)
    if record is None:
        f_qm[:] = np.nan
        return 1
    call = record.part
    k = int(round(t / call.sample_time))
    ref = ReferenceSample(x1d.copy(), dx1d.copy(), ddx1d.copy())
    f_m = call.work.f_m if call.work is not None else np.zeros(3)
    out, stop, detail = call_law(call.controller, t, xi, dxi, ref, achieved if k > 0 else None, f_m, call.table,
                                 False, 0, contact=contact)
    if stop is not None:
        record.fail(detail)
        record.stop = int(stop)
        f_qm[:] = np.nan
        return 1
    f_qm[:] = out.f_qm
    s[:] = np.nan if out.s is None else out.s
    return 0


@shipped_controller_law
def bridged_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """The law of a Python controller inside the compiled loop: its update in Python (``params[0]``: its key)."""
    with objmode(code="int64"):
        code = _update_into(params[0], t, xi, dxi, x1d, dx1d, ddx1d, achieved, contact, f_qm, s)
    return code


def bridged_pack(controller, table, sample_time):
    """``(ControllerPack, bridged)``: a Python ``controller`` (of output F_QM) as a law the compiled loop
    calls back at each of its updates (inside a force loop, whose shaping and push run around it there),
    and the :class:`~tiltquad.core.bridge.Bridged` record the run's records must hold."""
    from ..control.base import ControllerPack
    from ..core.bridge import bridge

    record = bridge(LawCall(controller, table, sample_time), "controller")
    return ControllerPack(first_class(bridged_law, CONTROLLER_SIGNATURE), np.array([float(record.key)]),
                          np.zeros(1), int("contact" in controller.reads), int(controller.every)), record
