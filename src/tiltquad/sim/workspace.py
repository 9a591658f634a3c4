"""What a compiled run carries from one sample to the next, and its scratch arrays: :class:`Work`,
declared once as a table of arrays and their sizes (:data:`WORK_ARRAYS`) and made by one factory,
:func:`new_work`, from a run's records (as Pinocchio's ``Data`` is made from its ``Model``).

The loop (:mod:`tiltquad.sim.compiled`) reads the arrays by name. The array that
:data:`~tiltquad.sim.signals.SIGNALS` names as a signal's ``source`` is a view of ``Work.log_row``,
a sample's row of the log table, at that signal's columns: the loop logs a sample with one copy of
the row. Nothing here is compiled and
the loop does not import this module: an edit here recompiles nothing.
"""

from collections import namedtuple

import numpy as np

from ..actuation.actuators import n_states
from .records import FLAG_SHARED_AFTER, FLAG_SHARED_BEFORE, FLAG_SHARED_TERMS, N_FLAGS, P
from .result import LOG_NAMES, log_columns
from .signals import SIGNALS

#: Every array of :class:`Work`: its name, its shape in the run's sizes (``n`` rotors, ``ny`` plant
#: states = 16 + actuator states, ``d`` sensor delay line rows = delay + 1, ``s`` Runge-Kutta
#: stages; numbers as they are) and what it holds (paper order unless chain order is said; SI units;
#: float64 unless it says int64).
WORK_ARRAYS = (
    # --- carried from one sample to the next ---
    ("y", ("ny",), "the plant's state [q, qd, actuator states], chain order"),
    ("par", (78,), "the plant's dynamics parameters now (the carrying ones from the pick-up on)"),
    ("flags", (N_FLAGS,), "int64: carrying, and when the controller may reuse the plant's terms (FLAG_*)"),
    ("ring", ("d", 16), "the sensor's delay line of [xi, dxi]"),
    ("achieved", (8,), "F_QM the last commands achieve (N, N m): the law's input at the next sample"),
    ("w_cmd", ("n",), "rotor speeds held (rad/s)"),
    ("a_cmd", ("n",), "tilts held (rad)"),
    ("tau_cmd", (2,), "joint torques held (N m)"),
    ("held", (6,), "the body wrench of the commands held (N, N m)"),
    ("fring", ("d", 3), "the force sensor's delay line (N)"),
    ("f_range", (2,), "least and largest contact force magnitude at the steps since the last sample (N)"),
    ("logged", (1,), "int64: the samples logged so far (what a slice left running had done: sim.slices._off_main)"),
    ("f_law", (8,), "the law's last F_QM (N, N m), held between its updates"),
    ("s_law", (8,), "the law's last own signal, held with it"),
    ("contact_in", (8,), "the contact the force loop balances (N, N m): the law's input when it reads it (zeros else)"),
    # --- a sample's values, valid after its measurement and control (most are logged: SIGNALS' source) ---
    ("xi", (8,), "the true coordinates (m, rad)"),
    ("dxi", (8,), "the true rates (m/s, rad/s)"),
    ("xm", (8,), "the measured coordinates"),
    ("dxm", (8,), "the measured rates"),
    ("r_x", (8,), "the reference x1d, as the force loop shaped it"),
    ("r_dx", (8,), "its velocity"),
    ("r_ddx", (8,), "its acceleration"),
    ("e1", (8,), "the tracking error x1d - xi"),
    ("r_tool", (6,), "the reference's tool coordinates"),
    ("s_log", (8,), "the law's own signal (NaN: none)"),
    ("f_qm", (8,), "the F_QM demanded (N, N m)"),
    ("pushed", (8,), "what the force loop added to the law's F_QM"),
    ("total", (8,), "the F_QM the commands achieve, by the controller's model"),
    ("f_del", (8,), "the F_QM the actuators deliver, by the plant"),
    ("wrench", (6,), "the body wrench demanded"),
    ("tau", (2,), "the joint torques demanded"),
    ("w", ("n",), "rotor speeds commanded"),
    ("alpha", ("n",), "tilts commanded"),
    ("w_now", ("n",), "rotor speeds delivered before the sample's commands (NaN at the first)"),
    ("a_now", ("n",), "tilts delivered before them"),
    ("w_del", ("n",), "rotor speeds delivered"),
    ("a_del", ("n",), "tilts delivered"),
    ("tau_del", (2,), "joint torques delivered (the lag states' where lagged)"),
    ("sat_w", ("n",), "1 where a speed command is at its limit"),
    ("sat_a", ("n",), "1 where a tilt command is at its limit or its rate limit"),
    ("sat_t", (2,), "1 where a joint torque command is at its limit"),
    ("alloc_log", (1,), "the allocation's return code"),
    ("wind_log", (3,), "the wind's force (N)"),
    ("tool_log", (6,), "the tool's coordinates"),
    ("f_c", (3,), "the true contact force (N)"),
    ("f_m", (3,), "the measured contact force (N)"),
    ("range_log", (2,), "f_range as logged"),
    ("updated", (1,), "1 where the law ran at the sample (or a command came from outside), 0 where it was held"),
    ("law_code", (1,), "the law's return code at the sample (0: it succeeded; what a control_failed stop names)"),
    # --- scratch ---
    ("qm", (8,), "measured coordinates, chain order"),
    ("qdm", (8,), "measured rates, chain order"),
    ("Mp", (8, 8), "the controller's M"),
    ("hp", (8,), "the controller's h"),
    ("fw", ("2n",), "rotor forces"),
    ("wrench_ach", (6,), "the wrench achieved"),
    ("wrench_del", (6,), "the wrench delivered"),
    ("contact", (6,), "the contact checks' scratch"),
    ("M", (8, 8), "the plant's M at y, chain order"),
    ("hb", (8,), "the plant's h there"),
    ("fr", (8, 3), "the plant's frames there"),
    ("K", (5, 5), "the solve's scratch"),
    ("cM", (8, 8), "the controller's M, chain order"),
    ("ch", (8,), "the controller's h, chain order"),
    ("cfr", (8, 3), "the controller's frames"),
    ("xi_p", (8,), "a stage's coordinates"),
    ("dxi_p", (8,), "a stage's rates"),
    ("wv", (3,), "the wind's force at a stage"),
    ("gen", (8,), "a stage's generalized force"),
    ("F", (8,), "a stage's right-hand side"),
    ("acc", (8,), "a stage's accelerations"),
    ("kbuf", ("s", "ny"), "the Runge-Kutta stages"),
    ("tmp", ("ny",), "a stage's input"),
    ("pE", (3,), "the tool tip's position"),
    ("JE", (3, 8), "the tool tip's Jacobian, chain order"),
    ("vE", (3,), "the tool tip's velocity"),
    ("JP", (3, 8), "the tool tip's Jacobian, paper order"),
    ("JL", (3, 8), "the tool tip's Jacobian at the force loop's lead state, paper order"),
)

_FIELDS = tuple(name for name, _, _ in WORK_ARRAYS)


class Work(namedtuple("_Work", (*_FIELDS, "log_row"))):
    """One run's :data:`WORK_ARRAYS` by name, made once per run by :func:`new_work`, so that a run can
    be stepped a few samples at a time and resumed (:mod:`tiltquad.envs` does), and ``log_row``: a
    sample's row of the log table (:func:`~tiltquad.sim.result.log_columns`), of which each logged
    signal's source array is a view, so that the loop logs a sample with one copy of it."""

    __slots__ = ()


def sizes(run):
    """The sizes :data:`WORK_ARRAYS`' shapes are written in, for a :class:`~tiltquad.sim.records.Run`."""
    n = run.plant.A_c.shape[1] // 2
    ny = 16 + int(n_states(run.plant.limits, n))
    return {"n": n, "2n": 2 * n, "ny": ny, "d": int(run.sense.delay) + 1, "s": run.step.tableau.c.shape[0]}


def new_work(run):
    """The :class:`Work` of ``run`` (a :class:`~tiltquad.sim.records.Run`) at its start: the plant at
    ``run.step.xi0, dxi0``, nothing carried."""
    size = sizes(run)
    columns, width = log_columns(size["n"])
    log_row = np.zeros(width)
    sources = {SIGNALS[name].source: columns[name] for name in LOG_NAMES}
    arrays = {}
    for name, shape, holds in WORK_ARRAYS:
        shape = tuple(size[d] if isinstance(d, str) else d for d in shape)
        if name in sources:
            arrays[name] = log_row[sources[name]]
            if arrays[name].shape != shape:  # a table out of step with SIGNALS: a bug, not an input
                raise RuntimeError(f"work array {name}: shape {shape}, its signal's columns {arrays[name].shape}")
        else:
            arrays[name] = np.zeros(shape, dtype=np.int64 if holds.startswith("int64:") else float)
    plant, step, sense = run.plant, run.step, run.sense
    for i in range(8):
        arrays["y"][P[i]] = step.xi0[i]
        arrays["y"][8 + P[i]] = step.dxi0[i]
    arrays["par"][:] = plant.par
    flags = arrays["flags"]
    flags[FLAG_SHARED_BEFORE] = (not sense.on) and np.all(plant.par == plant.ctrl_par)
    flags[FLAG_SHARED_AFTER] = (not sense.on) and np.all(plant.par_carrying == plant.ctrl_par)
    flags[FLAG_SHARED_TERMS] = flags[FLAG_SHARED_BEFORE]
    arrays["f_range"][:] = np.inf, 0.0
    return Work(**arrays, log_row=log_row)
