"""The benchmark's v2 machinery (issue 33): tiers that carry a plant unlike the model, wind and factors
drawn per seed; the tool and the joints judged; a flyaway 'diverged'; every run scored; v1 untouched."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tiltquad.benchmark import BenchmarkPlan, Outcome, load_suite
from tiltquad.benchmark.runner import ranking
from tiltquad.benchmark.tasks import TASKS, judge_run
from tiltquad.core.errors import ConfigError

from test_benchmark import _result
from promises import refused

ROOT = Path(__file__).resolve().parents[1]

#: The v1 runs' scenarios and rows' labels and draws (bc and adrc, every task and tier, seed indices 0-2),
#: hashed on the code before the v2 machinery: a change to any of them changes v1's numbers.
V1_DIGEST = "1936145feb225d8e7d24bbbd8a6e40abee615a928a480dc676f44b9760795471"


#: Scenario fields added since the digest was taken, at the value every v1 run has (their default): a v1 run
#: that set one would change its numbers, and the digest.
ADDED_SINCE = {("sensing", "bias_force"): 0.0, ("force_control", "profile_amplitude"): 0.0,
               ("force_control", "profile_period"): 2.0, ("force_control", "profile_start"): 1.0,
               ("force_control", "latch_samples"): 1, ("force_control", "tare"): False,
               ("force_control", "tare_time"): 0.5, ("force_control", "reaction_lead"): 0.0,
               ("controller", "lateral_margin"): "auto", ("controller", "tilt_time"): "auto",
               ("controller", "tilt_max"): 0.35, ("controller", "contact_observer_bandwidth"): "auto",
               ("controller", "attitude_margin"): "auto", ("controller", "period"): None}


def _digest(plan):
    h = hashlib.sha256()
    for rid in range(plan.n_runs):
        data = plan.scenario_of(rid).model_dump(mode="json")
        for (section, key), value in ADDED_SINCE.items():
            if data[section].get(key) == value:
                del data[section][key]
        h.update(json.dumps(data, sort_keys=True).encode())
        h.update(json.dumps(plan.expected_row(rid), sort_keys=True).encode())
    return h.hexdigest()


def test_v1_runs_are_what_they_were_before_v2():
    """v1 is frozen: every run's scenario, labels and draws as before the tiers could carry a plant."""
    plan = BenchmarkPlan(["bc", "adrc"], suite="v1", seeds=3)
    assert plan.n_runs == 126 and _digest(plan) == V1_DIGEST
    assert not any(k.startswith("tier:") for k in plan.expected_row(0))


def test_v1_judges_add_nothing():
    """A v1 task states no arm bound, divergence or worst score: judge_run is its kind's judge."""
    suite = load_suite("v1")
    t = np.arange(0.0, 8.0, 0.001)
    e = np.zeros((t.size, 8))
    e[:, 0] = 0.01 * np.exp(-t)
    e[:, 6] = 3.0  # the elbow 3 rad off: v1 does not look
    for name in ("hover", "turn"):
        config = suite.tasks[name].config
        a = TASKS[config.kind].judge(config, None, _result(t, e), {})
        b = judge_run(config, None, _result(t, e), {})
        assert (a.outcome, a.score, a.measures, a.reasons) == (b.outcome, b.score, b.measures, b.reasons)


SUITE = """
suite = "test-v2"
seed = 7
seeds = 3

[tiers.ideal]
allocation = {{ method = "pinv" }}

[tiers.mismatch]
description = "heavier, weaker"
sources = ["the test's choice"]
allocation = {{ method = "pinv" }}
plant = {{ rotors = {{ kd = 2.0e-7 }} }}
plant_factors = {{ "body.mass" = {{ low = 1.1, high = 1.3 }}, "body.inertia" = {{ low = 0.9, high = 1.1 }}, "rotors.kf" = {{ low = 0.8, high = 0.95 }} }}

[tiers.gusty]
allocation = {{ method = "pinv" }}
wind = {{ intensity = "moderate" }}
wind_factor = 2.0
{extra}
[tasks.hover]
kind = "hover"
joints_max_rad = 0.1
tool_max_m = 0.1
arm_from_s = 1.0
diverged_m = 1.0
diverged_deg = 45.0
worst_score = 1.0
score_resolution = 1e-4

[tasks.hover.scenario]
name = "t-hover"
duration = 1.0
sample_time = 0.001
controller = {{ kind = "bc" }}
wind = {{ kind = "dryden", intensity = "light", altitude = 8.0, mean = [0.0, 0.0, 0.0] }}
reference = {{ kind = "setpoint", xi = [0.0, 0.0, -8.0, 0.0, 0.0, 0.0, "3*pi/4", "pi/2"] }}
initial = {{ xi = [0.0, 0.0, -8.0, 0.0, 0.0, 0.0, "3*pi/4", "pi/2"] }}
"""


@pytest.fixture
def suite_file(tmp_path):
    path = tmp_path / "v2test.toml"
    path.write_text(SUITE.format(extra=""))
    return path


def test_a_tier_draws_a_plant_unlike_the_model_per_seed(suite_file):
    from tiltquad.model.robot import Robot

    plan = BenchmarkPlan(["bc", "adrc"], suite=suite_file, tiers=["ideal", "mismatch"])
    model = Robot()
    seen = set()
    for i in range(3):
        mine = [plan.scenario_of(plan.run_id(c, 0, 1, i)) for c in range(2)]
        a, b = (s.plant_robot for s in mine)
        assert a == b  # every controller flies the same plant
        row = plan.expected_row(plan.run_id(0, 0, 1, i))
        f = row["tier:body.mass"]
        assert 1.1 <= f <= 1.3 and a.body.mass == pytest.approx(f * model.body.mass)
        g = row["tier:body.inertia"]
        assert np.allclose(a.body.inertia, np.multiply(g, model.body.inertia))  # a vector scaled whole
        assert a.rotors.kf == pytest.approx(row["tier:rotors.kf"] * model.rotors.kf) and a.rotors.kd == 2.0e-7
        assert mine[0].robot.body.mass == model.body.mass  # the controller keeps the model
        seen.add(f)
        # the ideal tier's runs of the same seed: no plant, no tier draws, the task's own draws the same
        ideal = plan.expected_row(plan.run_id(0, 0, 0, i))
        assert not any(k.startswith("tier:") for k in ideal)
        assert {k: v for k, v in ideal.items() if k.startswith("draw:")} == \
            {k: v for k, v in row.items() if k.startswith("draw:")}
        assert plan.scenario_of(plan.run_id(0, 0, 0, i)).plant_robot.body.mass == model.body.mass
    assert len(seen) == 3  # drawn per seed
    again = BenchmarkPlan(["bc"], suite=suite_file, tiers=["mismatch"])
    assert again.expected_row(again.run_id(0, 0, 0, 1))["tier:body.mass"] == \
        plan.expected_row(plan.run_id(0, 0, 1, 1))["tier:body.mass"]  # not of the plan's other tiers or controllers


def test_a_tier_makes_the_wind_stronger_after_the_tasks_draws(suite_file):
    plan = BenchmarkPlan(["bc"], suite=suite_file, tiers=["ideal", "gusty"])
    for i in range(3):
        calm, gusty = (plan.scenario_of(plan.run_id(0, 0, r, i)).wind for r in (0, 1))
        assert calm.intensity == "light" and gusty.intensity == "moderate"
        assert np.allclose(np.asarray(gusty.gust_peak), 2.0 * np.asarray(calm.gust_peak))
        assert np.linalg.norm(calm.gust_peak) > 0


def _series(e1, tool=0.0, n=2000):
    t = np.arange(n) * 1e-3
    e = np.tile(np.asarray(e1, dtype=float), (n, 1))
    xi_e = np.zeros((n, 6))
    xi_e[:, 0] = tool
    return _result(t, e, xi_e=xi_e)


def test_the_joints_and_the_tool_are_judged_where_a_task_asks(suite_file):
    config = load_suite(suite_file).tasks["hover"].config
    ok = judge_run(config, None, _series([0.001] * 3 + [0.0] * 5), {})
    assert ok.outcome is Outcome.PASS and ok.measures["joints_max_rad"] == 0.0
    loose = judge_run(config, None, _series([0.001] * 3 + [0.0] * 3 + [0.5, 0.0]), {})
    assert loose.outcome is Outcome.FAIL and "joint error reached 0.5 rad" in loose.reasons[0]
    off = judge_run(config, None, _series([0.001] * 3 + [0.0] * 5, tool=0.2), {})
    assert off.outcome is Outcome.FAIL and "tool position error reached 0.2 m" in off.reasons[0]
    assert off.score == pytest.approx(0.001 * math.sqrt(3))  # a fail keeps its own score


def test_a_flyaway_is_diverged_with_the_worst_score_and_a_stop_is_scored_too(suite_file):
    config = load_suite(suite_file).tasks["hover"].config
    away = judge_run(config, None, _series([2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), {})
    assert away.outcome is Outcome.DIVERGED and away.score == 1.0 and "diverged: > 1 m" in away.reasons[0]
    rolled = judge_run(config, None, _series([0.0, 0.0, 0.0, 0.9, 0.0, 0.0, 0.0, 0.0]), {})
    assert rolled.outcome is Outcome.DIVERGED and "51.6 deg" in rolled.reasons[0]
    r = _series([0.001] * 3 + [0.0] * 5)
    r.ok = False
    stopped = judge_run(config, None, r, {})
    assert stopped.outcome is Outcome.STOPPED and stopped.score == 1.0


def test_the_ranking_does_not_tell_medians_apart_below_the_resolution(suite_file):
    plan = BenchmarkPlan(["bc", "adrc"], suite=suite_file, tiers=["ideal"])

    def cells(a, b):
        return [{"controller": n, "task": "hover", "tier": "ideal", "runs": 3, "pass": 3, "score_median": m}
                for n, m in (("bc", a), ("adrc", b))]

    tie = ranking(plan, cells(2.4e-7, 1.7e-7))
    assert [r["relative_score"] for r in tie] == [1.0, 1.0] and [r["controller"] for r in tie] == ["bc", "adrc"]
    apart = ranking(plan, cells(3e-3, 1e-3))
    assert [r["controller"] for r in apart] == ["adrc", "bc"] and apart[1]["relative_score"] == pytest.approx(3.0)


@pytest.mark.parametrize("extra, named", [
    ('[tiers.odd]\nmotors = { tau = 1.0 }\n', "tiers.odd.motors"),
    ('[tiers.odd]\nplant_factors = { "body.mass" = { low = 1.3, high = 1.1 } }\n', "low (1.3) is above high (1.1)"),
    ('[tiers.odd]\nplant_factors = { "body.mass" = { low = 0.0, high = 1.1 } }\n', "must be greater than 0"),
    ('[tiers.odd]\nplant_factors = { "body.mass" = { low = -1.0, high = 1.1 } }\n', "tiers.odd.plant_factors"),
    ('[tiers.odd]\nplant_factors = { "body.colour" = { low = 1.0, high = 1.1 } }\n', "'body.colour' is not a number"),
    ('[tiers.odd]\nplant_factors = { "actuators.w_max" = { low = 1.0, high = 1.1 } }\n', "'actuators.w_max'"),
    ('[tiers.odd]\nplant = { body = { mass = -1.0 } }\n', "tiers.odd on tasks.hover"),
    ('[tiers.odd]\nplant_factors = { "arm.link1.com_fraction" = { low = 1.0, high = 3.0 } }\n', "tiers.odd on tasks.hover"),
    ('[tiers.odd]\nwind_factor = 0\n', "tiers.odd.wind_factor"),
    ('[tiers.odd]\nwind = { kind = "gale" }\n', "tiers.odd on tasks.hover"),
])
def test_a_bad_tier_is_refused_naming_the_file_and_field(tmp_path, capsys, extra, named):
    path = tmp_path / "bad.toml"
    path.write_text(SUITE.format(extra=extra))
    with pytest.raises(ConfigError) as info:
        load_suite(path)
    assert "bad.toml" in str(info.value) and named in str(info.value), str(info.value)
    line = refused(capsys, "benchmark", "--suite", path, "--controller", "bc", "--out", tmp_path / "o")
    assert "bad.toml" in line and named in line
    assert not (tmp_path / "o").exists()


HOLD_BODY_ONLY = '''
from tiltquad.core.kernel import controller_law


@controller_law
def body_only(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """Computed torque on the body's six coordinates; the joints get their gravity and Coriolis terms only."""
    for i in range(8):
        f_qm[i] = h[i]
        for j in range(6):
            f_qm[i] += M[i, j] * (ddx1d[j] + 8.0 * (dx1d[j] - dxi[j]) + 16.0 * (x1d[j] - xi[j]))
        s[i] = 0.0
    return 0
'''


def test_a_law_that_lets_the_joints_go_passes_v1_hover_and_fails_when_the_arm_is_judged(tmp_path):
    """Not gameable (issue 33): the body held in the gust, the arm left to swing, passes v1's hover; the same
    run judged with the arm's bounds fails, naming the joints and the tool."""
    from tiltquad.benchmark.plan import run_and_judge
    from promises import _law_controller

    ctrl = _law_controller(tmp_path, HOLD_BODY_ONLY, "loose", "body_only")
    plan = BenchmarkPlan([str(ctrl)], suite="v1", tasks=["hover"], tiers=["ideal"], seeds=1, seed_start=1000)
    row, result = run_and_judge(plan.task(0))
    assert row["outcome"] == "pass", row["reasons"]  # v1: the body is all it sees
    joints = float(np.max(np.abs(result.e1[:, 6:8])))
    assert joints > 0.5  # the arm swung by more than half a radian
    v2 = plan.suite.tasks["hover"].config.model_copy(update={"joints_max_rad": 0.1, "tool_max_m": 0.05,
                                                             "arm_from_s": 1.0})
    judged = judge_run(v2, plan.scenario_of(0), result, plan.draws("hover", 1000))
    assert judged.outcome is Outcome.FAIL
    assert any("joint error" in r for r in judged.reasons) and any("tool position" in r for r in judged.reasons)


def test_a_benchmark_on_a_drawn_plant_logs_its_factors_resumes_and_reports_every_run(suite_file, tmp_path):
    import pyarrow.parquet as pq

    from tiltquad.benchmark import run

    out = tmp_path / "b"
    summary = run(["bc"], out, suite=suite_file, tiers=["mismatch"], seeds=2, jobs=1, progress=False)
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert len(table) == 2 and all(1.1 <= r["tier:body.mass"] <= 1.3 for r in table)
    assert all(r["score"] is not None for r in table)  # every run scored (the worst where it has none)
    cell = summary["cells"][0]
    assert cell["scored"] == cell["runs"] == 2 and "diverged" in cell
    before = (out / "rows.jsonl").read_text()
    run(["bc"], out, suite=suite_file, tiers=["mismatch"], seeds=2, jobs=1, progress=False)
    assert (out / "rows.jsonl").read_text() == before  # the rows it wrote are its own: kept, nothing re-run
    md = (out / "benchmark.md").read_text()
    assert "over every run: a run with no score of its own" in md and "is diverged" in md


def test_turn_draws_continuous_axes_and_sizes_where_asked_and_v1_its_four_sign_pairs(tmp_path):
    from tiltquad.benchmark.tasks import Range

    v1 = load_suite("v1").tasks["turn"].config
    rng = np.random.default_rng(0)
    pairs = {tuple(TASKS["turn"].draw(v1, rng).values()) for _ in range(50)}
    assert pairs <= {(a, b) for a in (-1.0, 1.0) for b in (-1.0, 1.0)}
    v2 = v1.model_copy(update={"angle": Range(low=10.0, high=25.0)})
    for _ in range(20):
        d = TASKS["turn"].draw(v2, rng)
        data = {"reference": {"xi": [0.0] * 8}}
        TASKS["turn"].apply(v2, data, d)
        roll, pitch = data["reference"]["xi"][3:5]
        assert 10.0 <= d["angle_deg"] <= 25.0
        assert math.degrees(math.hypot(roll, pitch)) == pytest.approx(d["angle_deg"])
        assert math.atan2(pitch, roll) % (2 * math.pi) == pytest.approx(d["axis_azimuth_rad"])


def test_a_start_up_sag_fails_v1s_turn_and_not_a_turn_whose_bound_starts_later():
    config = load_suite("v1").tasks["turn"].config
    t = np.arange(0.0, 8.0, 0.001)
    e = np.zeros((t.size, 8))
    e[:, 2] = 0.08 * np.exp(-t / 0.1)  # an 8 cm sag at the start, gone in half a second
    e[:, 3] = np.radians(20.0) * np.exp(-t / 0.3)
    assert judge_run(config, None, _result(t, e), {}).outcome is Outcome.FAIL
    later = config.model_copy(update={"position_from_s": 1.0})
    assert judge_run(later, None, _result(t, e), {}).outcome is Outcome.PASS


def test_helix_judges_the_largest_error_after_the_references_start_where_asked():
    config = load_suite("v1").tasks["helix"].config
    t = np.arange(0.0, 12.5, 0.001)
    xi_e = np.zeros((t.size, 6))
    xi_e[:, 0] = np.where(t < 3.0, 0.06, 0.004)  # the start's transient: 6 cm for half a second, then 4 mm
    r = _result(t, np.zeros((t.size, 8)), xi_e=xi_e)
    v1 = judge_run(config, None, r, {})
    assert v1.outcome is Outcome.FAIL and v1.measures["tool_position_max_m"] == pytest.approx(0.06)
    later = judge_run(config.model_copy(update={"max_from_s": 4.0}), None, r, {})
    assert later.outcome is Outcome.PASS and later.measures["tool_position_max_m"] == pytest.approx(0.004)
    assert later.score == v1.score  # the RMS's window is the same


def test_the_ranking_names_each_controllers_worst_tier(suite_file):
    plan = BenchmarkPlan(["bc", "adrc"], suite=suite_file, tiers=["ideal", "mismatch", "gusty"])
    rates = {("bc", "ideal"): 3, ("bc", "mismatch"): 1, ("bc", "gusty"): 2,
             ("adrc", "ideal"): 3, ("adrc", "mismatch"): 3, ("adrc", "gusty"): 3}
    cells = [{"controller": c, "task": "hover", "tier": t, "runs": 3, "pass": p, "score_median": 0.01}
             for (c, t), p in rates.items()]
    ranked = {r["controller"]: r for r in ranking(plan, cells)}
    assert ranked["bc"]["worst_tier"] == "mismatch" and ranked["bc"]["worst_tier_success_rate"] == pytest.approx(1 / 3)
    assert ranked["adrc"]["worst_tier"] == "ideal" and ranked["adrc"]["worst_tier_success_rate"] == 1.0


def test_the_report_gives_each_cells_impact_peaks_from_its_rows():
    from tiltquad.benchmark.report import impact_table

    summary = {"tasks": ["hover", "push"], "tiers": ["ideal", "noisy"], "ranking": [{"controller": "bc"}]}
    rows = [{"controller": "bc", "task": "push", "tier": "ideal", "m:peak_force_n": p, "draw:setpoint_n": 2.0}
            for p in (4.0, 6.0, 40.0)]
    rows.append({"controller": "bc", "task": "hover", "tier": "ideal"})
    rows.append({"controller": "bc", "task": "push", "tier": "noisy", "m:peak_force_n": None, "draw:setpoint_n": 5.0})
    table = impact_table(summary, rows)
    assert table.header == ["controller", "tier", "push"]  # the tasks that touched, only
    assert table.rows[0] == ["bc", "ideal", "6 N, 40 N (3x, 20x; 3 runs)"]
    assert table.rows[1] == ["bc", "noisy", "no contact"]
    assert impact_table(summary, rows[3:4]) is None  # no wall touched: no table
