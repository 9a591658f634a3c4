"""What a judged benchmark run is (its :class:`Outcome` and :class:`Judgement`), the measures every task
kind's judge shares, and what any task may judge besides its own criterion (:class:`JudgeConfig`: the
arm's bounds, divergence, a censored worst score; suite v2's, none of them in v1's tasks).

Every judge reads a finished run's signals only (arrays in SI units), never the simulator.
"""

import enum
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..core.numbers import NonNegativeReal, PositiveReal, Strict as _Strict


class Outcome(enum.Enum):
    """How a benchmark run ended (one table: the value is what ``runs.parquet`` holds)."""

    PASS = "pass"          # completed and met the task's criterion
    FAIL = "fail"          # completed, criterion not met (the reasons say which part)
    STOPPED = "stopped"    # stopped early: diverged, Euler singularity, crashed, ... (status says which)
    DIVERGED = "diverged"  # left the task's stated bound (``diverged_m``, ``diverged_deg``): a flyaway, not a miss
    ERROR = "error"        # could not run (an exception; the message says why)

    def __str__(self):
        return self.value


@dataclass
class Judgement:
    """A judged run: its outcome, its score (the task's one number, lower is better; None where the
    run did not complete), the task's measures (JSON numbers, SI units) and, for a fail, why."""

    outcome: Outcome
    score: float = None
    measures: dict = field(default_factory=dict)
    reasons: list = field(default_factory=list)


def _verdict(result, score, measures, checks):
    """A :class:`Judgement` from ``checks``: (passed, reason if not) pairs, for a completed run."""
    if not result.ok:
        return Judgement(Outcome.STOPPED, None, measures, [f"{result.status}: {result.message}"])
    reasons = [why for ok, why in checks if not ok]
    if score is None:  # a window of the score the run does not reach (a suite's own settings)
        return Judgement(Outcome.FAIL, None, measures, reasons + ["no samples in the score's window"])
    return Judgement(Outcome.FAIL if reasons else Outcome.PASS, float(score), measures, reasons)


def censored_settling(t, error_norm, band, t0=0.0):
    """A task's settling score (s): :func:`tiltquad.analysis.metrics.settling_after` of ``error_norm`` (N,) from ``t0``,
    censored at the run's end (a run never settled scores the time it had, ``t[-1] - t0``, so that a longer
    wait always scores worse); None for a run that ends before ``t0``."""
    from ..analysis.metrics import settling_after

    t = np.asarray(t)
    if t[-1] < t0:
        return None
    settled = settling_after(t, np.asarray(error_norm, dtype=float)[:, None], t0, band)
    return float(min(settled, t[-1] - t0))


def _tilt_deviation_deg(result, held=(3, 4)):
    """Largest deviation of roll and pitch from their reference (deg)."""
    e = result.e1[:, list(held)]
    return float(np.degrees(np.max(np.abs(e)))) if e.size else 0.0


def _stop_time(result):
    return float(result.t[-1]) if result.samples else 0.0


class JudgeConfig(_Strict):
    """What every task kind may judge besides its own criterion (suite v2; each None: not judged, as in v1).

    The arm: an aerial manipulator is flown for its tool, so a law that holds the body and lets the
    joints go must fail. The bounds: a run that leaves them is ``diverged`` (a flyaway is not a near
    miss). The score: ``worst_score`` is the censored score of every run that has none of its own
    (stopped, diverged, could not run, or short of the score's window), so that a cell's median and
    95th percentile count every run; ``score_resolution`` is the score's resolution, below which two
    medians are one in the ranking.
    """

    joints_max_rad: Optional[PositiveReal] = None      # rad: largest |joint error| from arm_from_s on
    tool_max_m: Optional[PositiveReal] = None          # m: largest tool position error from arm_from_s on
    tool_max_deg: Optional[PositiveReal] = None        # deg: largest tool orientation error from arm_from_s on
    arm_from_s: NonNegativeReal = 0.0                  # s: the arm's bounds hold from here on
    diverged_m: Optional[PositiveReal] = None          # m: body position error that makes the run diverged
    diverged_deg: Optional[PositiveReal] = None        # deg: roll or pitch error that makes the run diverged
    worst_score: Optional[NonNegativeReal] = None      # the score's unit: of a run with no score of its own
    score_resolution: Optional[PositiveReal] = None    # the score's unit: medians this close rank equal


def arm_measures(config, result):
    """The arm's measures a task's config asks for (none for v1's tasks): the joints' and the tool's
    largest errors from ``arm_from_s`` on, and the checks of their bounds."""
    from ..analysis.metrics import tool_error

    m, checks = {}, []
    window = result.t >= config.arm_from_s
    if not window.any():
        return m, checks
    if config.joints_max_rad is not None:
        m["joints_max_rad"] = float(np.max(np.abs(result.e1[window, 6:8])))
        checks.append((m["joints_max_rad"] <= config.joints_max_rad,
                       f"joint error reached {m['joints_max_rad']:.3g} rad after {config.arm_from_s:g} s "
                       f"(> {config.joints_max_rad:g} rad)"))
    if config.tool_max_m is not None or config.tool_max_deg is not None:
        pos, ang = tool_error(result.xi_e[window], result.xi_ed[window])
        m["tool_max_m"], m["tool_max_deg"] = float(pos.max()), float(np.degrees(ang.max()))
        if config.tool_max_m is not None:
            checks.append((m["tool_max_m"] <= config.tool_max_m,
                           f"tool position error reached {m['tool_max_m']:.3g} m after {config.arm_from_s:g} s "
                           f"(> {config.tool_max_m:g} m)"))
        if config.tool_max_deg is not None:
            checks.append((m["tool_max_deg"] <= config.tool_max_deg,
                           f"tool orientation error reached {m['tool_max_deg']:.3g} deg after {config.arm_from_s:g} s "
                           f"(> {config.tool_max_deg:g} deg)"))
    return m, checks


def divergence(config, result):
    """Why a run left the task's bounds (``diverged_m``, ``diverged_deg``), or None."""
    if result.samples == 0:
        return None
    if config.diverged_m is not None:
        pos = float(np.max(np.linalg.norm(result.e1[:, :3], axis=1)))
        if not pos <= config.diverged_m:
            return f"the body went {pos:.3g} m from its reference (diverged: > {config.diverged_m:g} m)"
    if config.diverged_deg is not None:
        tilt = _tilt_deviation_deg(result)
        if not tilt <= config.diverged_deg:
            return f"roll/pitch reached {tilt:.3g} deg from the reference (diverged: > {config.diverged_deg:g} deg)"
    return None


def censored(config, judged):
    """``judged`` with the task's worst score where it has none of its own (a stopped, diverged or
    unscored run) and where its own is worse (a completed run never ranks below one that flew away);
    nothing changes where the task states no ``worst_score``."""
    if config.worst_score is not None and (judged.score is None or judged.outcome is Outcome.DIVERGED
                                           or judged.score > config.worst_score):
        judged.score = float(config.worst_score)
    return judged
