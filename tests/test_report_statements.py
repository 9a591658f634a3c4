"""Issue 23, item 1: every sentence of a report is computed from, or checked against, the set it describes."""

import copy
import json

import pytest

from report_statements import check_statements

pytestmark = pytest.mark.xdist_group("study")


def _report(doc, tmp_path):
    from tiltquad.report.document import _sections
    from tiltquad.report.render import markdown

    return markdown("report", _sections(doc, {}, tmp_path))


def test_the_paper_set_s_report_states_what_its_results_show(study):
    doc = json.loads((study.out / "results.json").read_text())
    check_statements(doc, (study.out / "report.md").read_text())


def test_a_report_of_a_crashed_law_another_wind_and_allocation_says_so_and_claims_nothing_it_lacks(study, tmp_path):
    """The paper set's results, edited as the realistic set's could be: the BSTSMC's tracking run with wind
    crashed (no RMS), Dryden turbulence for the whole run, the constrained allocation, another law that
    completed. The report must not say the orderings hold, must not print NO for a missing column, must
    not speak of Eq. (37)'s wind on 0-12.5 s or of the pseudo-inverse for these runs."""
    doc = copy.deepcopy(json.loads((study.out / "results.json").read_text()))
    for r in doc["runs"]:
        r["conditions"]["allocation"] = "constrained"
        if r["wind"]:
            r["conditions"].update(wind="dryden", wind_on_s=[0.0, None])
            r["wind_description"] = "Dryden turbulence (moderate) as drag, mean [2, 1, 0] m/s"
        if (r["scenario"], r["controller"], r["wind"]) == ("tracking", "bstsmc", True):
            r["status"] = "diverged: stopped at t = 4.1 s: diverged"
            r.pop("rms_e1")
            r["limit_cycle"]["w_jitter_rms_over_hover"] = [float("nan")] * 4
    other = copy.deepcopy(next(r for r in doc["runs"] if r["id"] == "tracking-bc-wind"))
    other.update(controller="bstsmc-conditioned", id="tracking-bstsmc-conditioned-wind")
    doc["runs"].append(other)
    doc["controllers"] = ["bc", "bstsmc", "bstsmc-conditioned"]
    md = _report(doc, tmp_path)
    check_statements(doc, md)
    assert "Table III, 12.5-22.5 s (with wind)" in md and "wind off" not in md
    assert "n/a: no RMS from BSTSMC (diverged" in md and "bstsmc-conditioned" in md
    assert "pinv(A_c)" not in md and "Eq. (37) on 0-12.5 s" not in md.replace("its Eq. (37) on 0-12.5 s", "")
    assert "Of the paper's two orderings" in md and "n/a (stopped before the window)" in md


def test_every_figure_s_caption_says_what_it_shows_beyond_the_runs_it_draws(study, tmp_path):
    """Issue 23, item 7: captions named the runs but not what to look at."""
    import re

    md = (study.out / "report.md").read_text()
    captions = re.findall(r"!\[([^\]]*)\]\(figures/", md)
    assert len(captions) >= 15
    for caption in captions:
        what = caption.split(" - runs ")[0]
        assert len(what.split()) >= 8, caption
