"""The paper's decoupling claim, measured: exact model and ideal actuators keep the held coordinates still;
limited tilts make the body tilt to translate; the report says both in numbers."""

import numpy as np
import pytest

from tiltquad.analysis.metrics import held_deviation
from tiltquad.report.decoupling import decoupling_section
from tiltquad.studies.study import DECOUPLING, decoupling


def test_held_deviation_is_the_largest_and_rms_error_of_the_held_coordinates():
    e1 = np.zeros((4, 8))
    e1[:, 3] = [0.0, 0.1, -0.3, 0.2]
    worst, rms = held_deviation(e1, (3, 4))
    assert worst.tolist() == [0.3, 0.0] and rms[0] == pytest.approx(np.sqrt(0.14 / 4))


@pytest.fixture(scope="module")
def paper():
    return decoupling("paper", jobs=1)


def test_with_the_exact_model_the_attitude_stays_put_while_the_vehicle_translates_and_vice_versa(paper):
    by = {(r["case"], r["controller"]): r for r in paper["rows"]}
    assert set(by) == {(case, c) for case in DECOUPLING for c in ("bc", "bstsmc")}
    for c in ("bc", "bstsmc"):
        translate, rotate = by["translate", c], by["rotate", c]
        assert translate["status"] == rotate["status"] == "ok"
        assert max(translate["held_max"]) < 1e-9  # rad: rounding, the coupling terms cancelled exactly
        assert max(rotate["held_max"]) < 1e-3  # m: the zero-order hold's residue while turning 20 deg
        assert translate["moved_settling_s"][0] is not None and None not in rotate["moved_settling_s"]


def test_with_limited_tilts_a_translation_tilts_the_body():
    rows = {(r["case"], r["controller"]): r for r in decoupling("realistic", jobs=1)["rows"]}
    bc = rows["translate", "bc"]
    assert bc["status"] == "ok" and max(bc["held_max"]) > np.radians(2)  # tilts +-0.7 rad: the body must pitch


def test_the_report_section_gives_the_numbers_and_names_runs_that_failed(paper):
    sec = decoupling_section({"set": "paper", "decoupling": paper})
    assert "claim holds" in sec.paragraphs[-1] and len(sec.tables[0].rows) == 2
    failed = {"rows": [dict(r, status="singularity") if r["controller"] == "bc" and r["case"] == "translate" else r
                       for r in paper["rows"]]}
    sec = decoupling_section({"set": "realistic", "decoupling": failed})
    assert "BC (translate: singularity)" in sec.paragraphs[-1] and "singularity at" in sec.tables[0].rows[0][1]
