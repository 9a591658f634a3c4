"""`tiltquad reproduce --set realistic`: limits, lags, Dryden wind and a payload, for BC, SMC, BSTSMC and ADRC."""

import json

import pytest

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def realistic(tmp_path_factory):
    from tiltquad.studies.study import reproduce

    out = tmp_path_factory.mktemp("realistic")
    st = reproduce(out, jobs=2, say=lambda m: None, set_name="realistic")
    st.out = out
    return st


def test_results_hold_every_run_with_its_limits_and_saturation(realistic):
    doc = json.loads((realistic.out / "results.json").read_text())
    assert doc["set"] == "realistic" and doc["controllers"] == ["bc", "smc", "bstsmc", "bstsmc-conditioned", "adrc"]
    assert len(doc["runs"]) == 20 and {r["controller"] for r in doc["runs"]} == set(doc["controllers"])
    for r in doc["runs"]:
        assert r["limits"]["w_max"] == 900.0 and r["limits"]["alpha_max"] == 0.7
        assert set(r["saturated_s"]) == {"w", "alpha", "tau"} and len(r["saturated_s"]["w"]) == 4
        assert r["status"] == "ok" or ":" in r["status"]  # a failure is recorded with its reason
    # the BC, the conditioned BSTSMC and the ADRC always complete; the limits are reached somewhere in the set
    assert all(r["status"] == "ok" for r in doc["runs"] if r["controller"] in ("bc", "bstsmc-conditioned", "adrc"))
    assert any(max(r["saturated_s"]["alpha"]) > 0 for r in doc["runs"])
    for r in doc["runs"]:
        if r["kind"] == "bstsmc":
            aw = "conditioned" if r["controller"] == "bstsmc-conditioned" else "none"
            assert r["variant"] == {"discretization": "explicit", "anti_windup": aw}
        assert set(r["shortfall"]) >= {"fraction", "force_N", "torque_Nm"}


def test_the_lag_sweep_is_recorded_and_reported(realistic):
    doc = json.loads((realistic.out / "results.json").read_text())
    rows = doc["lag_sweep"]["rows"]
    assert len(rows) == 4 * len(doc["lag_sweep"]["lags_s"])
    free = {(r["tau_s"], r["discretization"]): r for r in rows if not r["limits"]}
    assert free[(0.0, "implicit")]["w_jitter_rms"] < 0.2 * free[(0.0, "explicit")]["w_jitter_rms"]
    assert all(r["status"] == "ok" for r in rows if r["discretization"] == "explicit")
    md = (realistic.out / "report.md").read_text()
    assert "where the implicit super-twisting law stops paying" in md and "Flying with real actuators" in md


def test_report_shows_the_saturation_timeline(realistic):
    md = (realistic.out / "report.md").read_text()
    assert "saturation-timeline.png" in md and "SMC" in md
    assert (realistic.out / "figures" / "saturation-timeline.png").stat().st_size > 10_000


def test_the_realistic_report_states_what_its_own_results_show(realistic):
    """Issue 23, item 1: no sentence of the paper set's report carried over untrue (its wind, its
    allocation, the orderings, a NO for a law that crashed, NaN percentages)."""
    from report_statements import check_statements

    doc = json.loads((realistic.out / "results.json").read_text())
    md = (realistic.out / "report.md").read_text()
    check_statements(doc, md)
    assert "pinv(A_c)" not in md and "Dryden" in md
