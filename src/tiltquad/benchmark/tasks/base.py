"""What every task kind shares: the registry they are added to, a drawn range, and :func:`judge_run`, the
one judge of a finished run (its kind's, then what :class:`~tiltquad.benchmark.judging.JudgeConfig` asks)."""

from ...campaign.spec import Bounds
from ...core.registry import Registry
from ..judging import Judgement, Outcome, _stop_time, arm_measures, censored, divergence


class Range(Bounds):
    """A value drawn uniformly from ``[low, high]`` (the field's units)."""


TASKS = Registry("task")


def judge_run(config, scenario, result, draws):
    """The :class:`Judgement` of a finished run: its task kind's judge, then what :class:`JudgeConfig`
    asks for (the arm's bounds, divergence, the censored score); v1's tasks ask for none of it. A run
    stopped at its first sample is ``stopped`` here: it has nothing a kind's measures can reduce."""
    if not result.ok and result.samples < 2:
        return censored(config, Judgement(Outcome.STOPPED, None, {"stopped_at_s": _stop_time(result)},
                                          [f"{result.status}: {result.message}"]))
    judged = TASKS[config.kind].judge(config, scenario, result, draws)
    if judged.outcome in (Outcome.PASS, Outcome.FAIL):
        m, checks = arm_measures(config, result)
        judged.measures.update(m)
        judged.reasons += [why for ok, why in checks if not ok]
        if judged.reasons and judged.outcome is Outcome.PASS:
            judged.outcome = Outcome.FAIL
    why = divergence(config, result)
    if why is not None:
        judged.outcome, judged.score = Outcome.DIVERGED, None
        judged.reasons = [why] + judged.reasons
    return censored(config, judged)
