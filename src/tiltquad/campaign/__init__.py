"""Campaigns: many seeded runs of one base scenario, locally or on a Dask cluster, resumable.

A campaign file names a base scenario, the fields that vary (grids and random
distributions), the number of runs and a master seed. Run ``i`` gets its own
seed from ``numpy.random.SeedSequence(seed).spawn``, so any run can be re-run
alone (``plan.scenario_of(i)``). Results are one row per run, appended as runs
finish to ``DIR/rows.jsonl`` and written to ``DIR/runs.parquet`` and
``DIR/runs.csv``; running the same campaign into the same DIR skips the runs
already done.
"""

from .plan import CampaignPlan, load_campaign
from .runner import run_campaign

__all__ = ["CampaignPlan", "load_campaign", "run_campaign"]
