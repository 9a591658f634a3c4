"""Running a benchmark (through the campaign machinery: local pool or Dask, resumable) and its statistics."""

import json
import os
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError, RunInterrupted
from ..core.interrupts import deferred_interrupts, redeliver
from .plan import BenchmarkPlan
from .judging import Outcome

#: Order of the outcomes in tables (best first).
OUTCOMES = tuple(Outcome)


def run(controllers, out, suite="v1", tasks=None, tiers=None, seeds=None, seed_start=0, jobs=None, client=None,
        progress=True, force_new=False, report=True):
    """Score ``controllers`` on a suite into ``out``; returns the summary (the ``summary.json`` mapping).

    Parameters
    ----------
    controllers : list
        Each a ``--controller`` string (``"bc"``, ``"bstsmc:anti_windup=conditioned"``, a controller
        ``.toml`` file) or a :class:`~tiltquad.benchmark.plan.ControllerEntry` (for a Python controller:
        ``ControllerEntry.python(name, factory)``).
    out : path
        ``runs.parquet`` (a row per run), ``rows.jsonl`` (the resumable log), ``summary.json`` and, with
        ``report``, ``benchmark.html`` / ``benchmark.md`` and ``benchmark-figures/``. The same benchmark
        into the same folder resumes it.
    suite, tasks, tiers, seeds, seed_start
        As :class:`~tiltquad.benchmark.plan.BenchmarkPlan`.
    jobs, client, progress, force_new
        As :func:`tiltquad.campaign.run_campaign` (local worker processes, a Dask client, a progress bar,
        set an old folder's files aside).
    """
    plan = controllers if isinstance(controllers, BenchmarkPlan) else BenchmarkPlan(
        controllers, suite=suite, tasks=tasks, tiers=tiers, seeds=seeds, seed_start=seed_start)
    from ..campaign import run_campaign
    from ..core.numbers import whole_argument
    from ..core.parallel import MAX_JOBS

    if jobs is not None:
        jobs = whole_argument(jobs, "jobs", 1, MAX_JOBS)
    if not isinstance(out, (str, os.PathLike)) or not str(out).strip():
        raise ConfigError(f"out: a folder's path, got {out!r}")
    if client is not None or jobs != 1:  # worker processes receive the Python controllers' factories
        plan.check_sendable()

    rows = run_campaign(plan, out, jobs=jobs, client=client, progress=progress, force_new=force_new).to_pylist()
    summary = summarize(plan, rows)
    from ..core.folders import write_atomic

    write_atomic(Path(out) / "summary.json", lambda p: Path(p).write_text(json.dumps(summary, indent=1)))
    if report:
        from .report import write_benchmark_report

        write_benchmark_report(Path(out), plan, summary, rows)
    return summary


def rerun(plan, run_id, out):
    """Re-run one run of a plan alone: ``out/scenario.toml`` (``tiltquad run`` re-runs it exactly),
    ``out/result.parquet`` (every signal) and ``out/row.json``; returns the row."""
    from ..config import save_scenario
    from ..core.folders import check_places, drop_stale, prepare_dir, save_files
    from .plan import run_and_judge

    out = prepare_dir(out)
    check_places(out, RERUN_FILES, owner="re-run")
    task = plan.task(run_id)
    stopped = None
    try:
        row, result = run_and_judge(task)
    except RunInterrupted as exc:  # Ctrl-C or SIGTERM: the samples before it are saved, then raised again
        stopped, result = exc, exc.result
        row = {"run_id": run_id, **plan.labels(run_id), "outcome": None, "status": str(result.status),
               "message": result.message, "score": None, "reasons": "interrupted: not judged"}
    writers = {"scenario.toml": lambda p: save_scenario(task[2], p),
               "row.json": lambda p: Path(p).write_text(json.dumps(row, indent=1))}
    if result is not None:
        writers["result.parquet"] = result.save_parquet
    drop_stale(out, RERUN_FILES, writers, "it could not run")
    # an earlier `tiltquad run --csv` into this folder: its CSV would read as this re-run's series
    drop_stale(out, ("result.csv",), writers, "a re-run writes no CSV; its series is result.parquet")
    with deferred_interrupts() as late:  # a second signal waits for the files, then stops the command
        save_files(writers, out)
    if stopped is not None:
        raise stopped
    redeliver(late)
    return row


#: The files :func:`rerun` writes (``result.parquet`` only for a run that ran).
RERUN_FILES = ("scenario.toml", "row.json", "result.parquet")


def _stats(values):
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if not v.size:
        return None, None
    return float(np.median(v)), float(np.percentile(v, 95))


def summarize(plan, rows):
    """``summary.json``: the suite and tiltquad versions, each controller's resolved configuration and
    every cell's (controller, task, tier) counts, success rate and score statistics, plus the ranking."""
    import tiltquad

    cells = []
    by_cell = {}
    for r in rows:
        by_cell.setdefault((r["controller"], r["task"], r["tier"]), []).append(r)
    for entry in plan.controllers:
        for task in plan.tasks:
            for tier in plan.tiers:
                group = by_cell.get((entry.name, task, tier), [])
                counts = {str(o): sum(r["outcome"] == str(o) for r in group) for o in OUTCOMES}
                median, p95 = _stats(r.get("score") for r in group)
                cells.append({"controller": entry.name, "task": task, "tier": tier, "runs": len(group), **counts,
                              "success_rate": counts["pass"] / len(group) if group else None,
                              "score_median": median, "score_p95": p95,
                              "scored": sum(r.get("score") is not None for r in group)})
    return {"suite": plan.suite.version, "tiltquad": tiltquad.__version__, "seeds": plan.seeds,
            "seed_start": plan.seed_start, "tasks": plan.tasks, "tiers": plan.tiers,
            "scores": {t: score_text(plan.suite.tasks[t]) for t in plan.tasks},
            "controllers": [_resolved(plan, e) for e in plan.controllers],
            "ranking": ranking(plan, cells), "cells": cells, "complete": len(rows) == plan.n_runs}


def score_text(task):
    """The score of a task in words (its unit included): the first line of its kind's docstring's 'Score:'."""
    doc = task.kind.__doc__ or ""
    for part in doc.split("\n\n"):
        part = " ".join(part.split())
        if part.startswith("Score:"):
            return part[len("Score: "):].split(". Pass:")[0].rstrip(".")
    return ""


def _resolved(plan, entry):
    """A controller's full configuration as the runs used it: the validated ``[controller]`` section (every
    default written out) and the ``[force_control]`` of the first contact task (if any)."""
    c = [e.name for e in plan.controllers].index(entry.name)
    first = plan.scenario_of(plan.run_id(c, 0, 0, 0))
    out = {"name": entry.name, "source": entry.source, "python": entry.factory is not None,
           "controller": first.controller.model_dump(mode="json")}
    for k, task in enumerate(plan.tasks):
        sc = plan.scenario_of(plan.run_id(c, k, 0, 0))
        if sc.contact.surfaces:
            fc = sc.force_control.model_dump(mode="json")
            for key in ("setpoint", "normal", "transient", "profile_amplitude", "profile_period",
                        "profile_start"):  # the task's, drawn per run
                fc.pop(key, None)
            out["force_control"] = fc
            break
    return out


def score_level(value, resolution):
    """A median score at its task's stated ``resolution`` (None: as it is): below one step, scores are equal,
    so a ratio of two never divides by a rounding error."""
    return value if resolution is None or value is None else resolution * max(1.0, round(value / resolution))


def ranking(plan, cells):
    """Controllers best first: by the share of all their runs that passed, ties by the mean over cells of
    the median score over the best median of that cell (1: the best everywhere), medians taken at their
    task's ``score_resolution`` where it states one (below it, scores are equal)."""
    def level(cell):
        return score_level(cell["score_median"], plan.suite.tasks[cell["task"]].config.score_resolution)

    best = {}
    for cell in cells:
        if cell["score_median"] is not None:
            key = (cell["task"], cell["tier"])
            best[key] = min(best.get(key, np.inf), level(cell))
    out = []
    for entry in plan.controllers:
        mine = [c for c in cells if c["controller"] == entry.name]
        runs = sum(c["runs"] for c in mine)
        passed = sum(c["pass"] for c in mine)
        ratios = [level(c) / best[(c["task"], c["tier"])] for c in mine
                  if c["score_median"] is not None and best[(c["task"], c["tier"])] > 0]
        by_tier = {}
        for c in mine:
            done = by_tier.setdefault(c["tier"], [0, 0])
            done[0] += c["pass"]
            done[1] += c["runs"]
        rates = {tier: p / n for tier, (p, n) in by_tier.items() if n}
        out.append({"controller": entry.name, "runs": runs, "passed": passed,
                    "success_rate": passed / runs if runs else None,
                    # the tier it passes least of (the first of equals, in the suite's order)
                    "worst_tier": min(rates, key=rates.get) if rates else None,
                    "worst_tier_success_rate": min(rates.values()) if rates else None,
                    "relative_score": float(np.mean(ratios)) if ratios else None})
    out.sort(key=lambda r: (-(r["success_rate"] or 0.0), r["relative_score"] if r["relative_score"] is not None else np.inf))
    for i, r in enumerate(out):
        r["rank"] = i + 1
    return out
