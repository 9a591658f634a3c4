import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.batch import run_batch
from tiltquad.config import BCConfig, SetpointConfig, SinusoidWindConfig


def _scenarios():
    base = scenarios.load("paper-stabilization").model_copy(update={"duration": 1.0})
    good = [base.model_copy(update={"wind": SinusoidWindConfig(amplitude=(a, 0.8, 0.5))}) for a in (0.5, 1.5, 3.0)]
    xi = list(base.reference.xi)
    xi[4] = 2.0  # drives the pitch through pi/2
    bad = base.model_copy(update={"controller": BCConfig(), "reference": SetpointConfig(xi=tuple(xi)), "duration": 5.0})
    return good[:2] + [bad] + good[2:]


def test_batch_keeps_order_records_failures_and_matches_serial():
    scs = _scenarios()
    par = run_batch(scs, jobs=2)
    ser = run_batch(scs, jobs=1)
    assert [i.index for i in par] == list(range(len(scs)))
    assert [i.status for i in par] == ["ok", "ok", "singularity", "ok"]
    assert "theta" in par[2].message and par[2].metrics["settling_time_s"]
    for a, b in zip(par, ser):
        assert a.status == b.status
        for key in ("settling_time_s", "final_error", "peak"):
            assert a.metrics.get(key) == b.metrics.get(key)  # same runs, bit for bit
    # more wind, more final error
    assert max(map(abs, par[3].metrics["final_error"].values())) > max(map(abs, par[0].metrics["final_error"].values()))


def test_batch_can_return_whole_results_and_rejects_bad_jobs():
    scs = _scenarios()[:2]
    items = run_batch(scs, jobs=1, keep_results=True)
    assert items[0].result.samples == 1001 and items[0].result.ok
    with pytest.raises(ValueError, match="jobs"):
        run_batch(scs, jobs=0)


def test_one_job_runs_in_this_process(monkeypatch):
    import concurrent.futures

    def no_pool(*args, **kwargs):
        raise AssertionError("jobs=1 must not start a process pool")

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", no_pool)
    items = run_batch(_scenarios()[:2], jobs=1)
    assert [i.status for i in items] == ["ok", "ok"]


def test_a_batch_of_the_wrong_kind_or_with_a_bad_entry_is_refused_before_any_run():
    """Issue 22: run_batch('paper-stabilization') ran each character as a scenario (19 error items)."""
    import pytest

    from tiltquad.core.errors import ConfigError

    with pytest.raises(TypeError, match="scenarios: need a list"):
        run_batch("paper-stabilization")
    with pytest.raises(TypeError, match="scenario"):
        run_batch([_scenarios()[0], None])
    with pytest.raises(ConfigError, match="no-such-scenario"):
        run_batch([_scenarios()[0], "no-such-scenario"])
    from tiltquad import scenarios

    stiff = scenarios.load("contact-push").with_changes({"contact.surfaces.0.stiffness": 1e8})  # the preflight's
    with pytest.raises(ConfigError, match="contact.surfaces.0: stiffness"):
        run_batch([_scenarios()[0], stiff])
