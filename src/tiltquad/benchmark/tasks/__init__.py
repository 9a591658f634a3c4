"""The benchmark's task kinds: what each draws at random, and how a finished run is judged.

A task kind is a class with a ``Config`` (its pydantic model: ``kind``, the ranges it draws
from, the thresholds of its success criterion; units in every field), ``draw(config, rng)``
(the run's random values, a dict of numbers), ``apply(config, data, draws)`` (writes them into
the scenario mapping) and ``judge(config, scenario, result, draws)`` (a
:class:`~tiltquad.benchmark.judging.Judgement`); :func:`judge_run` adds what every task may judge
(:mod:`tiltquad.benchmark.judging`).
The suite file (``v1.toml``) holds each task's base scenario and its ``Config`` values;
``docs/benchmark.md`` gives the reason for every threshold.

Every judge reads a finished run's signals only (arrays in SI units), never the simulator.
"""

from ..judging import censored_settling  # noqa: F401  (the tasks' settling score, by its home's name too)
from .base import TASKS, Range, judge_run
from . import flight  # noqa: F401  (registers hover, step, turn, helix, payload, in the suite's order)
from . import contact  # noqa: F401  (registers push, slide, write)
from .contact import _approach_speed  # noqa: F401

#: A task section of a suite file: one of the registered task kinds.
TaskConfig = TASKS.config_union()

__all__ = ["TASKS", "Range", "TaskConfig", "judge_run"]
