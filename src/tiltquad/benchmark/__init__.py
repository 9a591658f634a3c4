"""The benchmark: a versioned, seeded suite of aerial-manipulation tasks under actuator tiers, scored per controller.

``tiltquad benchmark --controller bc --controller "bstsmc:anti_windup=conditioned" --out DIR``
(or :func:`run`) flies every controller through every task of the suite (``v1.toml`` beside this
module: hover, step, turn, helix, payload, push, slide) under every actuator tier (ideal, fast,
hardware) for the suite's seeds, through the campaign machinery (local pool or Dask, resumable,
the same rows bit for bit on every executor), and writes ``runs.parquet``, ``summary.json`` and a
ranked report. ``docs/benchmark.md`` states every task, criterion and threshold and why.
"""

from .plan import BenchmarkPlan, ControllerEntry, parse_controller
from .runner import rerun, run, summarize
from .suite import load_suite, shipped_suites
from .judging import Outcome
from .tasks import TASKS

__all__ = ["BenchmarkPlan", "ControllerEntry", "Outcome", "TASKS", "load_suite", "parse_controller", "rerun", "run",
           "shipped_suites", "summarize"]
