"""Many independent runs in one call, on all cores: the base of campaigns.

``run_batch(scenarios, jobs=2)`` simulates each scenario in a worker process
(:class:`tiltquad.core.parallel.TaskRunner`) and returns, in input order, one
:class:`BatchItem` per scenario with its status and measures (and, on request, the full
result). A run that fails is reported, not raised.
"""

from dataclasses import dataclass, field

from ..core.errors import interrupted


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
        :func:`tiltquad.scenarios.measures.measure_run` of the run, with ``wall_s``.
    result : SimResult or None
        The whole run, when ``keep_results`` was set.
    """

    index: int
    status: str
    message: str
    metrics: dict = field(default_factory=dict)
    result: object = None


def _one(index, scenario, reference, keep):
    import time

    from .assemble import run_scenario
    from .measures import measure_run

    start = time.perf_counter()
    try:
        result = run_scenario(scenario, reference=reference)
    except Exception as exc:  # a run that raises is recorded, the batch goes on
        if interrupted(exc):  # Ctrl-C or SIGTERM: the campaign stops; this run is not a failed one
            raise KeyboardInterrupt from None
        return BatchItem(index, "error", f"{type(exc).__name__}: {exc}")
    metrics = measure_run(scenario, result)
    metrics["wall_s"] = time.perf_counter() - start
    return BatchItem(index, str(result.status), result.message, metrics, result if keep else None)


def run_batch(scenarios, jobs=None, reference=None, keep_results=False):
    """Simulate every scenario; returns a list of :class:`BatchItem` in input order.

    Parameters
    ----------
    scenarios : sequence of tiltquad.config.Scenario (or scenario files, or shipped scenarios' names)
        Each is read and checked (its schema and :func:`~tiltquad.config.preflight`) before any run: a bad
        one raises (TypeError, ConfigError) and nothing runs.
    jobs : int, optional
        Worker processes (default: all cores); 1 runs in this process.
    reference : ReferenceTable, optional
        A tabulated reference shared by all runs (same grid and target), e.g. the helix's.
    keep_results : bool
        Also return each run's full signals (memory: about 15 MB per 25 s run).
    """
    from ..core.parallel import run_all

    if isinstance(scenarios, (str, bytes)) or not hasattr(scenarios, "__iter__"):
        raise TypeError(f"scenarios: need a list of scenarios (or of files or names), got "
                        f"{type(scenarios).__name__} {scenarios!r:.60}; wrap one in a list")
    from .. import scenarios as shipped
    from ..config import preflight

    scenarios = [preflight(shipped.load(sc, checked=False)) for sc in scenarios]  # every one refused or read before any run
    if jobs is not None and int(jobs) < 1:
        raise ValueError(f"jobs: must be >= 1, got {jobs}")
    return run_all(_one, [(i, sc, reference, keep_results) for i, sc in enumerate(scenarios)], jobs=jobs)
