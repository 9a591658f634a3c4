"""Many independent runs in one call, on all cores: the base of campaigns.

``run_batch(scenarios, jobs=2)`` simulates each scenario in a worker process
and returns, in input order, one :class:`BatchItem` per scenario with its
status and metrics (and, on request, the full result). A run that fails is
reported, not raised.
"""

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np


@dataclass
class BatchItem:
    """One run of a batch.

    Attributes
    ----------
    index : int
        Position in the input.
    status, message : str
        As in :class:`~tiltquad.sim.SimResult`; 'error' if the run raised.
    metrics : dict
        ``settling_time_s`` (8,), ``rms_e1`` per window, ``peak_w``, ``peak_alpha``, ``peak_tau``,
        ``final_error`` (8,), ``wall_s``.
    result : SimResult or None
        The whole run, when ``keep_results`` was set.
    """

    index: int
    status: str
    message: str
    metrics: dict = field(default_factory=dict)
    result: object = None


def summary_metrics(scenario, result):
    """The light metrics of one run (no spectra): see :class:`BatchItem`."""
    from .metrics import rms, settling_time

    out = {}
    if result.samples < 2:
        return out
    out["settling_time_s"] = settling_time(result.t, result.e1).tolist()
    out["final_error"] = result.e1[-1].tolist()
    if result.ok:
        out["rms_e1"] = {f"{a:g}-{b:g}": rms(result.t, result.e1, a, b).tolist() for a, b in scenario.rms_windows}
    for name in ("w", "alpha", "tau"):
        out[f"peak_{name}"] = np.max(np.abs(getattr(result, name)), axis=0).tolist()
    return out


def _one(args):
    import time

    from .assemble import run_scenario

    index, scenario, reference, keep = args
    start = time.perf_counter()
    try:
        result = run_scenario(scenario, reference=reference)
    except Exception as exc:  # a run that raises is recorded, the batch goes on
        return BatchItem(index, "error", f"{type(exc).__name__}: {exc}")
    metrics = summary_metrics(scenario, result)
    metrics["wall_s"] = time.perf_counter() - start
    return BatchItem(index, result.status, result.message, metrics, result if keep else None)


def run_batch(scenarios, jobs=None, reference=None, keep_results=False, chunksize=None):
    """Simulate every scenario; returns a list of :class:`BatchItem` in input order.

    Parameters
    ----------
    scenarios : sequence of tiltquad.config.Scenario
    jobs : int, optional
        Worker processes (default: all cores); 1 runs in this process.
    reference : ReferenceTable, optional
        A tabulated reference shared by all runs (same grid and target), e.g. the helix's.
    keep_results : bool
        Also return each run's full signals (memory: about 15 MB per 25 s run).
    chunksize : int, optional
        Runs sent to a worker at a time (default: a few per worker).
    """
    scenarios = list(scenarios)
    jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs: must be >= 1, got {jobs}")
    tasks = [(i, sc, reference, keep_results) for i, sc in enumerate(scenarios)]
    if jobs == 1 or len(tasks) <= 1:
        return [_one(t) for t in tasks]
    chunksize = chunksize or max(1, len(tasks) // (8 * jobs))
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(_one, tasks, chunksize=chunksize))
