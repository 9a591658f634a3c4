"""The paper's claims, as behaviour of the reproduced runs (the session's `study` fixture)."""

import json

import numpy as np
import pytest

from tiltquad.sim import load_result
from tiltquad.studies.study import RunSpec, run_study

pytestmark = pytest.mark.xdist_group("study")  # one worker builds the study fixture

COORDS = ["x", "y", "z", "phi", "theta", "psi", "q1", "q2"]
WINDOWS = ["2.5-12.5", "12.5-22.5"]


def _runs(study):
    return {(r["scenario"], r["controller"], r["wind"]): r for r in study.doc["runs"]}


def _paper_runs(doc):
    """The paper's eight runs (the study adds the implicit BSTSMC beside them)."""
    return [r for r in doc["runs"] if r["controller"] in ("bc", "bstsmc")]


def test_every_run_completes(study):
    assert len(_paper_runs(study.doc)) == 8 and len(study.doc["runs"]) == 12
    assert all(r["status"] == "ok" for r in study.doc["runs"]), [r["message"] for r in study.doc["runs"]]
    assert study.doc["controllers"] == ["bc", "bstsmc"] and study.doc["variants"] == ["bstsmc-implicit"]
    for r in study.doc["runs"]:
        if r["kind"] == "bstsmc":
            expected = "implicit" if r["controller"] == "bstsmc-implicit" else "explicit"
            assert r["variant"] == {"discretization": expected, "anti_windup": "none"}


def test_results_json_has_the_promised_shape(study):
    doc = json.loads((study.out / "results.json").read_text())
    assert set(doc) >= {"runs"}
    seen = set()
    for r in _paper_runs(doc):
        assert r["scenario"] in ("stabilization", "tracking") and r["controller"] in ("bc", "bstsmc")
        assert isinstance(r["wind"], bool) and r["status"] == "ok"
        seen.add((r["scenario"], r["controller"], r["wind"]))
        if r["scenario"] == "stabilization":
            assert list(r["settling_time_s"]) == COORDS
            assert all(isinstance(v, float) for v in r["settling_time_s"].values())
        else:
            assert list(r["rms_e1"]) == WINDOWS and all(len(r["rms_e1"][w]) == 8 for w in WINDOWS)
        for name, n in (("w", 4), ("alpha", 4), ("tau", 2)):
            m = r["inputs"][name]
            assert {"peak", "tv_per_s", "hf_share"} <= set(m)
            assert all(len(m[k]) == n for k in ("peak", "tv_per_s", "hf_share"))
            assert all(0 <= v <= 1 for v in m["hf_share"])
    assert len(seen) == 8


def test_every_signal_is_saved_compactly_and_measured_in_float64(study):
    total = 0
    for r in study.doc["runs"]:
        path = study.out / "runs" / f"{r['id']}.parquet"
        total += path.stat().st_size
        res = load_result(path)
        assert res.ok and res.samples == r["samples"] and res.meta["stored_precision"] == "float32"
        for name in ("t", "xi", "dxi", "x1d", "dx1d", "ddx1d", "e1", "s", "f_qm", "f_q", "w", "alpha", "tau", "wind"):
            assert np.all(np.isfinite(getattr(res, name))), name
        # the measures come from the float64 run; the float32 file gives them back to float32 rounding
        final = np.array([r["final_error"][c] for c in ("x", "y", "z", "phi", "theta", "psi", "q1", "q2")])
        np.testing.assert_allclose(res.e1[-1], final, rtol=1e-6, atol=1e-12)
    assert not list((study.out / "runs").glob("*.csv"))  # CSV only on request (--csv)
    size = sum(p.stat().st_size for p in study.out.rglob("*") if p.is_file())
    assert size < 90e6, f"the study wrote {size / 1e6:.0f} MB"  # 73 MB measured: Parquet in float32


def test_report_shows_every_figure_and_the_paper_numbers(study):
    html = (study.out / "report.html").read_text()
    md = (study.out / "report.md").read_text()
    import re

    images = re.findall(r'<img src="([^"]+)"', html)
    assert len(images) >= 13
    for src in images:
        assert (study.out / src).stat().st_size > 10_000
    for text in (html, md):
        assert "1.223e-02" in text and "2.441e-03" in text  # Table III's first row, beside ours
        assert "2.3" in text and "1.7" in text
        assert "limit cycle" in text and "RK4" in text
        assert "The implicit discretization of the super-twisting law" in text and "BSTSMC implicit" in text


def test_bstsmc_position_settles_faster_than_bc(study):
    runs = _runs(study)
    for wind in (True, False):
        bc = runs[("stabilization", "bc", wind)]["settling_time_s"]
        st = runs[("stabilization", "bstsmc", wind)]["settling_time_s"]
        assert max(st[k] for k in "xyz") < max(bc[k] for k in "xyz")
        assert all(st[k] < bc[k] for k in COORDS)


def test_stabilization_reaches_the_setpoint(study):
    for ctrl in ("bc", "bstsmc"):
        res = study.results[f"stabilization-{ctrl}-wind"]
        assert np.max(np.abs(res.e1[-1])) < 1e-4


def test_bstsmc_rms_is_below_bc_in_every_component_and_window(study):
    runs = _runs(study)
    for wind in (True, False):
        bc = runs[("tracking", "bc", wind)]["rms_e1"]
        st = runs[("tracking", "bstsmc", wind)]["rms_e1"]
        for w in WINDOWS:
            assert all(s < b for s, b in zip(st[w], bc[w])), (wind, w, st[w], bc[w])


def test_wind_raises_the_bc_rms_far_more_than_the_bstsmc_rms(study):
    runs = _runs(study)
    rise = {}
    for c in ("bc", "bstsmc"):
        with_wind = np.array(runs[("tracking", c, True)]["rms_e1"]["2.5-12.5"])
        without = np.array(runs[("tracking", c, False)]["rms_e1"]["2.5-12.5"])
        rise[c] = with_wind - without
    # The wind adds at least 10 times more RMS error to the BC than to the BSTSMC, in every component.
    assert np.all(rise["bc"] > 10 * np.abs(rise["bstsmc"])), rise
    # Once the wind stops, both errors fall.
    for c in ("bc", "bstsmc"):
        r = runs[("tracking", c, True)]["rms_e1"]
        assert np.all(np.array(r["12.5-22.5"]) < np.array(r["2.5-12.5"]))


def test_inputs_show_no_chattering_at_the_scale_of_the_plots(study):
    """The BSTSMC's sampled limit cycle is measured and small against each input's plotted range."""
    for r in _paper_runs(study.doc):
        for name in ("w", "alpha", "tau"):
            m = r["inputs"][name]
            share = np.array(m["limit_cycle_pp"]) / np.array(m["range"])
            assert np.all(share < 0.05), (r["id"], name, share)
        lc = np.array(r["limit_cycle"]["w_jitter_rms_over_hover"])
        if r["controller"] == "bstsmc":
            assert np.all((lc > 1e-4) & (lc < 1e-2)), (r["id"], lc)  # present, and about 0.1-0.3 % of hover speed
        else:
            assert np.all(lc < 1e-4), (r["id"], lc)


def test_halving_the_plant_step_changes_the_rms_table_by_far_less_than_1_percent(study):
    specs = [RunSpec("tracking", c, True) for c in ("bc", "bstsmc")]
    entries, _, _ = run_study(specs, jobs=2, substeps=2, reference_table=study.reference_table, say=lambda m: None)
    runs = _runs(study)
    for spec, fine in zip(specs, entries):
        coarse = runs[("tracking", spec.controller, True)]["rms_e1"]
        for w in WINDOWS:
            change = np.abs(np.array(fine["rms_e1"][w]) / np.array(coarse[w]) - 1)
            assert np.all(change < 0.01), (spec, w, change)
            assert np.all(change < 1e-6), (spec, w, change)  # measured: a few 1e-9
