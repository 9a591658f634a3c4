"""How a run ends: the statuses, the stop codes of compiled code, their messages and the thresholds.

One table, read by both simulation paths and by everything that reports a run:

- :class:`Status` is what a :class:`~tiltquad.sim.SimResult` carries (a ``str`` enum, so
  ``result.status == "ok"`` and JSON keep working);
- :class:`Stop` is the integer a compiled loop returns (Numba reads ``IntEnum`` members as
  constants); :data:`STOPS` maps each code to its status and the reason printed;
- the thresholds that decide a stop live here and nowhere else.

This module imports nothing from the package: every layer may read it.
"""

from enum import IntEnum, StrEnum


class Status(StrEnum):
    """The status of a finished or stopped run."""

    OK = "ok"
    DIVERGED = "diverged"
    SINGULARITY = "singularity"
    UNREACHABLE_REFERENCE = "unreachable_reference"
    CONTROL_FAILED = "control_failed"
    CRASHED = "crashed"
    INTERRUPTED = "interrupted"
    #: A wind or an allocation of the user's own, in Python, raised or gave an unusable output.
    PART_FAILED = "part_failed"


#: What a campaign's or a benchmark's row may hold as its ``status``: a run's status, or 'error' (it could not run).
ROW_STATUSES = frozenset({str(s) for s in Status} | {"error"})


class Stop(IntEnum):
    """Why a loop stopped at a sample (0: it did not)."""

    NONE = 0
    NOT_FINITE = 1
    TOO_LARGE = 2
    SINGULAR = 3
    REFERENCE_ENDS = 4
    CONTROL_FAILED = 5
    CRASHED = 6
    LAW_RAISED = 7
    INTERRUPTED = 8
    PART_FAILED = 9


#: Stop code -> (status, reason). Reasons with fields are filled by :func:`stop_message`.
STOPS = {
    Stop.NONE: (Status.OK, "completed"),
    Stop.NOT_FINITE: (Status.DIVERGED, "state is not finite (NaN or inf)"),
    Stop.TOO_LARGE: (Status.DIVERGED, "state magnitude exceeds {limit:g}"),
    Stop.SINGULAR: (Status.SINGULARITY, "pitch theta = {theta:.6f} rad reached the Euler singularity +-pi/2"),
    Stop.REFERENCE_ENDS: (Status.UNREACHABLE_REFERENCE, "{reference}"),
    Stop.CONTROL_FAILED: (Status.CONTROL_FAILED, "controller failed: {detail}"),
    Stop.CRASHED: (Status.CRASHED, "{detail}"),
    Stop.LAW_RAISED: (Status.CONTROL_FAILED, "controller failed: its compiled law raised an exception (an index out "
                                             "of bounds, under its bounds checks, or a raise); call the law from "
                                             "Python with this sample's inputs to see the traceback"),
    Stop.INTERRUPTED: (Status.INTERRUPTED, "interrupted (Ctrl-C or SIGTERM){detail}; the samples before are kept"),
    Stop.PART_FAILED: (Status.PART_FAILED, "{detail}; the samples before are kept"),
}


class IKStop(IntEnum):
    """How the inverse kinematics of one reference sample ended."""

    CONVERGED = 0
    OUTSIDE_CHART = 1
    NOT_CONVERGED = 2
    SINGULAR_BODY = 3


#: IK stop code -> reason (filled with the target, residual and steps).
IK_STOPS = {
    IKStop.OUTSIDE_CHART: "tool target at t = {t:.4f} s is {target}, outside the Euler chart (|theta_e| < pi/2)",
    IKStop.NOT_CONVERGED: "tool target at t = {t:.4f} s is unreachable (residual {residual:.3g} after {steps} LM steps)",
    IKStop.SINGULAR_BODY: ("tool target at t = {t:.4f} s is unreachable (the body pitch reaches the Euler "
                           "singularity theta = +-pi/2)"),
}

#: A run stops when any coordinate or rate exceeds this magnitude (m, rad, m/s, rad/s).
DIVERGENCE_LIMIT = 1e6
#: A run stops when ``cos(theta)`` of the body falls below this: the Z-Y-X Euler chart is |theta| < pi/2.
SINGULARITY_COS = 1e-6
#: Stage times are kept this fraction of a step inside the step, so a wind that switches at a
#: sample time (the paper's stops at 12.5 s) is seen from inside the step at both ends whatever
#: the rounding of ``t + h``; for a smooth wind the shift is negligible (1e-12 s at a 1 ms step).
STAGE_INSET = 1e-9
#: A sample at ``t >= t_attach - ATTACH_TOLERANCE`` (s) picks the payload up (sample times are ``k T_s``).
ATTACH_TOLERANCE = 1e-12


def stop_message(code, t, **fields):
    """``(status, message)`` of a stop at time ``t`` (s); ``fields`` fill the reason's placeholders."""
    status, reason = STOPS[Stop(code)]
    values = {"limit": DIVERGENCE_LIMIT, "theta": float("nan"), "reference": "", "detail": "", **fields}
    return status, f"stopped at t = {t:.4f} s: {reason.format(**values)}".rstrip()


def ik_message(code, **fields):
    """The reason an IK reference stops, for an :class:`IKStop` code."""
    return "reference: " + IK_STOPS[IKStop(code)].format(**fields)
