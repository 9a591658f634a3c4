"""The shipped suite v2 (issue 33): its tiers and sources, its judges of the arm, the wall and the written
force, and the laws that must fail it (the arm let go, the wall slammed) while v1's judges pass them."""

from pathlib import Path

import numpy as np
import pytest

from tiltquad.benchmark import BenchmarkPlan, Outcome, load_suite
from tiltquad.benchmark.tasks import judge_run

from test_benchmark import _result
from promises import refused

ROOT = Path(__file__).resolve().parents[1]


def test_v2_ships_seven_tiers_with_sources_and_every_task_judges_the_arm_the_flyaway_and_every_run():
    suite = load_suite("v2")
    assert list(suite.tiers) == ["ideal", "fast", "hardware", "mismatch", "slow", "noisy", "gusty"]
    for name, tier in suite.tiers.items():
        assert tier.sources and tier.description, name  # every number says where it comes from
    v1 = load_suite("v1")
    for name in ("ideal", "fast", "hardware"):  # v1's actuator tiers, unchanged
        assert suite.tiers[name] == v1.tiers[name]
    assert set(suite.tiers["mismatch"].plant_factors) >= {"body.mass", "body.inertia", "rotors.kf", "rotors.kd"}
    assert suite.tiers["noisy"].sensing["bias_force"] > 0 and suite.tiers["gusty"].wind["kind"] == "dryden"
    assert suite.tiers["slow"].actuators["servo_time_constant"] > suite.tiers["hardware"].actuators["servo_time_constant"]
    assert list(suite.tasks) == [*v1.tasks, "write"] and suite.seed != v1.seed
    for name, task in suite.tasks.items():
        c = task.config
        assert c.diverged_m and c.diverged_deg and c.worst_score is not None and c.score_resolution, name
        arm = (c.joints_max_rad, c.tool_max_m, c.tool_max_deg, getattr(c, "sag_max_rad", None),
               getattr(c, "impact_max_n", None))
        assert any(v is not None for v in arm), name  # the arm or the tool is judged in every task
    assert suite.tasks["payload"].config.recover_on == "tool"
    assert suite.tasks["turn"].config.angle is not None and suite.tasks["helix"].config.max_from_s > 2.5
    assert all(suite.tasks[t].config.approach_max_m_s for t in ("push", "slide", "write"))
    assert suite.tasks["write"].config.rms_max_n == 0.7  # the flown figure (Guo et al. 2024)


LIMP = '''
from tiltquad.core.kernel import controller_law


@controller_law
def limp(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """Computed torque on the body's six coordinates; no torque at the joints: the arm hangs and swings."""
    for i in range(6):
        f_qm[i] = h[i]
        for j in range(6):
            f_qm[i] += M[i, j] * (ddx1d[j] + 8.0 * (dx1d[j] - dxi[j]) + 16.0 * (x1d[j] - xi[j]))
    f_qm[6] = 0.0
    f_qm[7] = 0.0
    for i in range(8):
        s[i] = 0.0
    return 0
'''


def test_a_law_that_lets_the_joints_go_fails_every_v2_task_and_passes_v1s_hover(tmp_path):
    """Not gameable (issue 33, item 5): the body held, the arm limp. v1's judges pass its hover (the same run,
    judged by v1's task config) with the joints 3 rad off; v2's fail it on all eight tasks, naming the arm
    or the tool where the run completed."""
    from tiltquad.benchmark.plan import run_and_judge
    from promises import _law_controller

    ctrl = _law_controller(tmp_path, LIMP, "limp", "limp")
    plan = BenchmarkPlan([str(ctrl)], suite="v2", tiers=["ideal"], seeds=1, seed_start=1000)
    v1 = load_suite("v1")
    passed_v1 = []
    for rid in range(plan.n_runs):
        spec = plan.task(rid)
        row, result = run_and_judge(spec)
        task = row["task"]
        assert row["outcome"] != "pass", (task, row["reasons"])
        if row["outcome"] == "fail" and task not in ("push", "slide"):
            assert any(w in row["reasons"] for w in ("joint", "tool", "sagged")), (task, row["reasons"])
        if task not in v1.tasks:
            continue
        old = judge_run(v1.tasks[task].config, plan.scenario_of(rid), result, plan.draws(task, 1000))
        if old.outcome is Outcome.PASS:
            passed_v1.append(task)
    assert "hover" in passed_v1, passed_v1  # what v1 could not see


SLAMMER = '''
from tiltquad.core.kernel import controller_law


@controller_law
def slam(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """Computed torque on all eight coordinates, and a shove of 5 m/s^2 toward the wall (+x) from 1 s while
    the body is less than 9 cm on (the tool 1 cm short of the wall): the approach is fast, the hold the law's."""
    shove = 5.0 if (1.0 <= t < 1.6 and xi[0] < 0.09) else 0.0
    for i in range(8):
        f_qm[i] = h[i] + M[i, 0] * shove
        for j in range(8):
            f_qm[i] += M[i, j] * (ddx1d[j] + 8.0 * (dx1d[j] - dxi[j]) + 16.0 * (x1d[j] - xi[j]))
        s[i] = 0.0
    return 0
'''


def test_a_law_that_slams_the_wall_passes_v1s_push_and_fails_v2s_on_its_impact_and_approach(tmp_path):
    """Not gameable (issue 33, item 5): the same hold on the wall after an approach five times the reference's
    speed; v1 judges the force from 1 s after the first contact only, v2 the impact and the approach too."""
    from tiltquad.benchmark.plan import run_and_judge
    from promises import _law_controller

    ctrl = _law_controller(tmp_path, SLAMMER, "slammer", "slam")
    plan = BenchmarkPlan([str(ctrl)], suite="v2", tasks=["push"], tiers=["ideal"], seeds=1, seed_start=1000)
    row, result = run_and_judge(plan.task(0))
    assert row["outcome"] == "fail", row["reasons"]
    assert "the normal force peaked at" in row["reasons"] and "the tool met the wall at" in row["reasons"]
    assert row["m:approach_speed_m_s"] > 0.1 and row["m:peak_force_n"] > 20.0, row
    v1 = load_suite("v1").tasks["push"].config
    old = judge_run(v1, plan.scenario_of(0), result, plan.draws("push", 1000))
    assert old.outcome is Outcome.PASS, old.reasons  # v1's push sees nothing wrong with it


def test_the_approach_is_the_tools_speed_into_the_wall_at_the_first_contact():
    from tiltquad.benchmark.tasks import _approach_speed

    class R:
        t = np.array([0.0, 0.001, 0.002])
        xi_e = np.zeros((3, 6))
    R.xi_e[:, 0] = [0.49, 0.4903, 0.4906]  # 0.3 m/s in +x, into a wall whose outward normal is -x
    n = np.array([-1.0, 0.0, 0.0])
    assert _approach_speed(R, n, 2) == pytest.approx(0.3)
    assert _approach_speed(R, -n, 2) == 0.0  # moving away from it: no approach
    assert _approach_speed(R, n, 0) == 0.0   # touching from the start


def test_payload_recovers_on_the_tool_and_judges_the_sag_where_asked():
    suite = load_suite("v2")
    config = suite.tasks["payload"].config
    t = np.arange(0.0, 8.0, 0.001)
    e = np.zeros((t.size, 8))
    e[:, 6] = np.where((t > 3.0) & (t < 3.5), 0.4, 0.0)  # the shoulder sags 0.4 rad for half a second
    r = _result(t, e)
    r.xi_e = np.zeros((t.size, 6))
    r.xi_ed = np.zeros((t.size, 6))
    r.xi_e[:, 2] = np.where((t > 3.0) & (t < 4.0), 0.05, 0.0)  # the tool 5 cm off until 4 s
    judged = judge_run(config, None, r, {"t_attach_s": 3.0, "mass_kg": 0.3})
    assert judged.outcome is Outcome.FAIL
    assert any("sagged 0.4 rad" in why for why in judged.reasons)
    assert judged.score == pytest.approx(1.0, abs=2e-3)  # the tool back within 2 cm 1 s after the pick-up
    v1 = load_suite("v1").tasks["payload"].config
    assert judge_run(v1, None, r, {"t_attach_s": 3.0, "mass_kg": 0.3}).score == 0.0  # the body never moved


def test_payload_judges_a_run_that_ended_before_the_pick_up_without_an_error():
    """Found in v2's table: the SMC crashes before its payload; the sag is then nothing to judge, not a judge's error."""
    config = load_suite("v2").tasks["payload"].config
    t = np.arange(0.0, 2.5, 0.001)
    judged = judge_run(config, None, _result(t, np.zeros((t.size, 8)), ok=False), {"t_attach_s": 3.0, "mass_kg": 0.2})
    assert judged.outcome is Outcome.STOPPED and judged.score == config.worst_score
    assert "joint_sag_rad" not in judged.measures


def test_the_docs_table_tool_writes_a_suites_ranking_between_its_own_markers(tmp_path):
    """tools/benchmark_table.py makes the docs' tables (it had stopped importing, unseen: no test ran it)."""
    import importlib.util

    from tiltquad.benchmark import run

    spec = importlib.util.spec_from_file_location("benchmark_table", ROOT / "tools" / "benchmark_table.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    summary = run(["bc"], tmp_path / "b", suite="v2", tasks=["hover"], tiers=["ideal"], seeds=1, jobs=1,
                  progress=False, report=False)
    text = tool.table_text(summary, "made", "command", "v2")
    begin, end = tool.markers("v2")
    assert text.startswith(begin) and text.endswith(end) and tool.markers("v1")[0] != begin
    assert "**Overall**" in text and "**Tier ideal" in text and "| bc |" in text and "Suite v2" in text
    doc = (ROOT / "docs" / "benchmark.md").read_text()
    assert all(m in doc for m in (*tool.markers("v1"), begin, end))


def test_write_judges_the_force_against_its_profile_not_its_mean():
    """A normal force that follows the drawn swing passes write; one that holds the mean set-point (a push's
    perfect run) fails it by about the swing's RMS, A / sqrt(2)."""
    from tiltquad.control.force import setpoint_series

    plan = BenchmarkPlan(["bc"], suite="v2", tasks=["write"], tiers=["ideal"], seeds=1, seed_start=1000)
    scenario = plan.scenario_of(0)
    draws = plan.draws("write", 1000)
    config = plan.suite.tasks["write"].config
    fc = scenario.force_control
    assert fc.profile_amplitude == pytest.approx(draws["amplitude_fraction"] * draws["setpoint_n"])
    t = np.arange(0.0, 13.0, 0.001)
    n = np.asarray(fc.unit_normal)
    contact = t >= 3.0
    e = np.zeros((t.size, 8))

    def run(fn):
        f = np.outer(np.where(contact, fn, 0.0), n)
        r = _result(t, e, f_contact=f)
        r.f_contact_meas = f
        return r

    flat = run(np.full(t.size, draws["setpoint_n"]))
    target = setpoint_series(fc, t, flat.f_contact_meas)
    follows = judge_run(config, scenario, run(target), draws)
    assert follows.outcome is Outcome.PASS, follows.reasons
    holds = judge_run(config, scenario, flat, draws)
    assert holds.outcome is Outcome.FAIL and any("force RMS error" in r for r in holds.reasons)
    assert holds.score == pytest.approx(fc.profile_amplitude / np.sqrt(2), rel=0.1)
    push = judge_run(load_suite("v2").tasks["push"].config, scenario, flat, draws)
    assert push.score < 1e-9  # the same force is a perfect push


def _v2_edited(tmp_path, old, new):
    text = (ROOT / "src" / "tiltquad" / "benchmark" / "v2.toml").read_text()
    assert old in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old, new, named", [
    # found by a hostile reading: each loaded, then stopped the benchmark at the first seed whose draw broke a run
    ("amplitude_fraction = { low = 0.2, high = 0.5 }", "amplitude_fraction = { low = 0.2, high = 1.5 }",
     "write.amplitude_fraction"),
    ("period = { low = 1.5, high = 4.0 }", "period = { low = 0.0, high = 4.0 }", "write.period"),
    ("transient_s = 1.0\nrms_max_fraction = 0.10\nlosses_max = 0\ntangential_max_m = 0.02\namplitude_fraction",
     "transient_s = 100.0\nrms_max_fraction = 0.10\nlosses_max = 0\ntangential_max_m = 0.02\namplitude_fraction",
     "tasks.write.transient_s"),
    ("setpoint = { low = 2.0, high = 8.0 }", "setpoint = { low = -0.1, high = 8.0 }",  # the first: push's
     "tasks.push with every range at its low end"),
])
def test_a_suite_whose_draws_break_a_run_at_a_ranges_end_is_refused_when_read(tmp_path, capsys, old, new, named):
    path = _v2_edited(tmp_path, old, new)
    line = refused(capsys, "benchmark", "--suite", path, "--controller", "bc", "--out", tmp_path / "o")
    assert "edited.toml" in line and named in line, line
    assert not (tmp_path / "o").exists()


def test_no_completed_run_scores_worse_than_a_flyaway():
    """Found by a hostile reading: a push that pressed far too hard scored 129 N against the 10 N a run that flew
    away gets; a completed run's score is held to the task's worst."""
    config = load_suite("v2").tasks["hover"].config
    t = np.arange(0.0, 8.0, 0.001)
    e = np.zeros((t.size, 8))
    e[:, 0] = 0.9  # 0.9 m off throughout: inside the 1 m bound, an RMS of 0.9 m
    judged = judge_run(config.model_copy(update={"worst_score": 0.5}), None, _result(t, e), {})
    assert judged.outcome is Outcome.FAIL and judged.score == 0.5


def test_the_contact_tasks_hold_their_own_set_point_whatever_a_controller_files_loop_says(tmp_path):
    """A controller file's force loop with a profile of its own: push and slide hold the task's constant set-point,
    write its drawn profile; the summary's force loop shows the controller's settings, not a task's draws."""
    ctrl = tmp_path / "swing.toml"
    ctrl.write_text('name = "swing"\n[controller]\nkind = "bc"\n[force_control]\nkind = "hybrid"\n'
                    'profile_amplitude = 1.5\nprofile_period = 2.0\n')
    plan = BenchmarkPlan([str(ctrl)], suite="v2", tasks=["push", "write"], tiers=["ideal"], seeds=1)
    push, write = plan.scenario_of(0), plan.scenario_of(1)
    assert push.force_control.profile_amplitude == 0.0
    draws = plan.draws("write", 0)
    assert write.force_control.profile_amplitude == pytest.approx(draws["amplitude_fraction"] * draws["setpoint_n"])
    from tiltquad.benchmark.runner import _resolved

    loop = _resolved(plan, plan.controllers[0])["force_control"]
    assert not {"setpoint", "profile_amplitude", "profile_period", "profile_start", "transient"} & set(loop)
