"""The benchmark: its criteria on constructed runs, a gravity-only controller against the suite, same seeds
same rows on every executor, a killed benchmark resumes, a user's compiled law is scored, bad input refused."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tiltquad.benchmark import BenchmarkPlan, Outcome, load_suite, run
from tiltquad.benchmark.tasks import TASKS, censored_settling
from tiltquad.core.status import Status

ROOT = Path(__file__).resolve().parents[1]

GRAVITY_LAW = '''
from tiltquad.core.kernel import controller_law


@controller_law
def gravity_only(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """F_QM = h(xi, dxi): gravity (and Coriolis) compensation, no feedback of the error."""
    for i in range(8):
        f_qm[i] = h[i]
        s[i] = 0.0
    return 0
'''


def _result(t, e1, ok=True, **signals):
    """A finished run as the judges read it (arrays in SI units)."""
    n = len(t)
    base = {"xi": np.zeros((n, 8)), "x1d": np.zeros((n, 8)), "xi_e": np.zeros((n, 6)), "xi_ed": np.zeros((n, 6)),
            "f_contact": np.zeros((n, 3))}
    base.update(signals)
    return SimpleNamespace(t=np.asarray(t), e1=np.asarray(e1), ok=ok, samples=n, status=Status.OK if ok else Status.DIVERGED,
                           message="" if ok else "diverged", **base)


@pytest.fixture(scope="module")
def suite():
    return load_suite("v1")


def test_the_shipped_suite_is_versioned_and_has_every_task_and_tier(suite):
    assert suite.version == "v1" and suite.seeds == 20
    assert list(suite.tasks) == ["hover", "step", "turn", "helix", "payload", "push", "slide"]
    assert list(suite.tiers) == ["ideal", "fast", "hardware"]
    hw = suite.tiers["hardware"].actuators
    assert hw["motor_time_constant"] == 0.0942 and hw["servo_time_constant"] == 0.048  # the published platform's
    assert all(suite.tiers[t].sources for t in suite.tiers)


def test_a_step_that_settles_late_fails_and_one_in_time_passes(suite):
    config = suite.tasks["step"].config
    t = np.arange(0.0, 8.0, 0.001)
    for tau, expect in ((0.5, Outcome.PASS), (3.0, Outcome.FAIL)):
        e = np.zeros((t.size, 8))
        e[:, 0] = np.exp(-t / tau)  # 1 m: into 2 cm at tau ln 50 (2.0 s and 11.7 s)
        j = TASKS["step"].judge(config, None, _result(t, e), {})
        assert j.outcome is expect, j.reasons
        assert j.score == pytest.approx(min(tau * np.log(50.0), t[-1]), abs=2e-3)
    e[:, 0] = np.exp(-t / 0.5)
    e[:, 4] = np.radians(12.0) * np.exp(-t)  # the attitude had to move: fails though it settles
    j = TASKS["step"].judge(config, None, _result(t, e), {})
    assert j.outcome is Outcome.FAIL and "roll/pitch" in j.reasons[0]
    j = TASKS["step"].judge(config, None, _result(t[:100], e[:100], ok=False), {})
    assert j.outcome is Outcome.STOPPED and j.score is None


def test_settling_is_the_first_time_after_the_last_sample_outside_one_rule_for_all_three():
    from tiltquad.analysis.metrics import settling_after, settling_time

    t = np.arange(5) * 1.0
    assert censored_settling(t, [3, 2, 0.1, 0.1, 0.1], 0.5) == 2.0
    assert censored_settling(t, [0, 0, 0, 0, 0], 0.5) == 0.0
    assert censored_settling(t, [0, 0, 0, 0, 1], 0.5) == 4.0  # outside at the end: censored at the run's end
    assert censored_settling(t, [3, 3, 0, 0, 0], 0.5, t0=1.0) == 1.0
    assert censored_settling(t, [3, 3, 0, 0, 0], 0.5, t0=9.0) is None  # the run ended before t0
    # "never settled" is inf and "not applicable" NaN in metrics, for a norm's band as for a relative one
    col = lambda v: np.asarray(v, dtype=float)[:, None]  # noqa: E731
    assert settling_after(t, col([3, 2, 0.1, 0.1, 0.1]), 0.0, 0.5) == 2.0
    assert settling_after(t, col([0, 0, 0, 0, 1]), 0.0, 0.5) == np.inf
    assert np.isnan(settling_after(t, col([3, 3, 0, 0, 0]), 9.0, 0.5))
    assert settling_time(t, col([3, 2, 0.01, 0.01, 0.01]))[0] == 2.0
    assert settling_time(t, col([3, 2, 0.01, 0.01, 1]))[0] == np.inf
    assert np.isnan(settling_time(t, col([0, 2, 0.01, 0.01, 0.01]))[0])


def test_a_force_inside_its_band_passes_and_one_outside_or_lost_fails(suite):
    config = suite.tasks["push"].config
    scenario = SimpleNamespace(contact=SimpleNamespace(surfaces=[SimpleNamespace(normal=(-1.0, 0.0, 0.0))]))
    t = np.arange(0.0, 6.0, 0.001)
    f_d = 5.0
    rng = np.random.default_rng(1)

    def judged(fn):
        f = np.zeros((t.size, 3))
        f[:, 0] = -fn  # the wall's outward normal is -x: it pushes the tool back along it
        return TASKS["push"].judge(config, scenario, _result(t, np.zeros((t.size, 8)), f_contact=f), {"setpoint_n": f_d})

    touching = t >= 2.0
    inside = np.where(touching, f_d + rng.normal(0.0, 0.3, t.size), 0.0)  # 6 % RMS
    j = judged(inside)
    assert j.outcome is Outcome.PASS and j.measures["first_contact_s"] == pytest.approx(2.0)
    assert j.score == pytest.approx(0.3, rel=0.05) and j.measures["contact_losses"] == 0
    j = judged(np.where(touching, f_d + 1.0, 0.0))  # 20 % off
    assert j.outcome is Outcome.FAIL and "20 %" in j.reasons[0]
    lost = inside.copy()
    lost[(t > 4.0) & (t < 4.005)] = 0.0  # 5 ms off the wall after the transient
    j = judged(lost)
    assert j.outcome is Outcome.FAIL and j.measures["contact_losses"] == 1 and "contact losses" in j.reasons[-1]
    j = judged(np.zeros(t.size))
    assert j.outcome is Outcome.FAIL and "never touched" in j.reasons[0]


def test_every_controller_and_tier_sees_the_same_draws_and_noise(suite):
    plan = BenchmarkPlan(["bc", "smc"], tasks=["push"], tiers=["ideal", "fast"], seeds=3)
    a, b = plan.scenario_of(plan.run_id(0, 0, 0, 2)), plan.scenario_of(plan.run_id(1, 0, 1, 2))
    assert a.seed == b.seed and a.contact.surfaces == b.contact.surfaces
    assert a.force_control.setpoint == b.force_control.setpoint
    assert a.controller.kind == "bc" and b.controller.kind == "smc"
    assert b.robot.actuators.motor_time_constant == 0.03 and a.robot.actuators.motor_time_constant == 0.0
    others = {plan.scenario_of(plan.run_id(0, 0, 0, i)).contact.surfaces[0].stiffness for i in range(3)}
    assert len(others) == 3 and all(2e3 <= k <= 2e4 for k in others)
    # the drawn wall gets the plant step it needs, or the scenario's own check would refuse it
    assert all(plan.scenario_of(plan.run_id(0, 0, 0, i)).integrator.substeps >= 2 for i in range(3))


@pytest.fixture(scope="module")
def gravity_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gravity")
    (folder / "gravity_law.py").write_text(GRAVITY_LAW)
    (folder / "gravity.toml").write_text('name = "gravity"\n[controller]\nkind = "compiled"\n'
                                         'law = "gravity_law.py:gravity_only"\n')
    return folder / "gravity.toml"


def test_a_gravity_only_controller_fails_every_task_but_hover_in_still_air(gravity_file, tmp_path):
    text = load_suite("v1").text.replace(
        'wind = { kind = "dryden", intensity = "light", altitude = 8.0, mean = [0.0, 0.0, 0.0] }', 'wind = { kind = "none" }')
    assert text != load_suite("v1").text
    still = tmp_path / "still-air.toml"
    still.write_text(text)
    summary = run([str(gravity_file)], tmp_path / "out", suite=str(still), tiers=["ideal"], seeds=1, jobs=1,
                  progress=False, report=False)
    passed = {c["task"]: c["pass"] for c in summary["cells"]}
    assert passed == {"hover": 1, "step": 0, "turn": 0, "helix": 0, "payload": 0, "push": 0, "slide": 0}
    # and in the suite's own gusty hover it fails too
    gusty = run([str(gravity_file)], tmp_path / "gust", tasks=["hover"], tiers=["ideal"], seeds=1, jobs=1,
                progress=False, report=False)
    assert gusty["cells"][0]["pass"] == 0


@pytest.fixture(scope="module")
def small_plan():
    return lambda: BenchmarkPlan(["bc", "bstsmc:anti_windup=conditioned"], tasks=["step", "push"], tiers=["fast"], seeds=2)


@pytest.fixture(scope="module")
def serial_rows(small_plan, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    run(small_plan(), out, jobs=1, progress=False)
    import pyarrow.parquet as pq

    return pq.read_table(out / "runs.parquet").to_pylist(), out


def test_the_same_seeds_give_the_same_rows_on_the_pool_and_on_dask(small_plan, serial_rows, tmp_path):
    import pyarrow.parquet as pq

    rows, _ = serial_rows
    assert len(rows) == 8 and {r["backend"] for r in rows} == {"compiled"}
    run(small_plan(), tmp_path / "pool", jobs=2, progress=False, report=False)
    assert pq.read_table(tmp_path / "pool" / "runs.parquet").to_pylist() == rows
    from tiltquad.campaign.cluster import dask_client

    client = dask_client(local_workers=2)
    try:
        run(small_plan(), tmp_path / "dask", client=client, progress=False, report=False)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert pq.read_table(tmp_path / "dask" / "runs.parquet").to_pylist() == rows


def test_the_report_and_summary_say_what_the_rows_hold(serial_rows):
    rows, out = serial_rows
    summary = json.loads((out / "summary.json").read_text())
    assert summary["suite"] == "v1" and summary["complete"] and len(summary["cells"]) == 4
    for cell in summary["cells"]:
        mine = [r for r in rows if (r["controller"], r["task"], r["tier"]) == (cell["controller"], cell["task"], cell["tier"])]
        assert cell["runs"] == len(mine) == 2
        assert cell["pass"] == sum(r["outcome"] == "pass" for r in mine)
        scores = [r["score"] for r in mine if r["score"] is not None]
        assert cell["score_median"] == (pytest.approx(float(np.median(scores))) if scores else None)
    conditioned = next(c for c in summary["controllers"] if c["name"].startswith("bstsmc"))
    assert conditioned["controller"]["anti_windup"] == "conditioned" and conditioned["force_control"]["kind"] == "hybrid"
    md = (out / "benchmark.md").read_text()
    assert "| 1 |" in md and "benchmark-figures/success.png" in md and (out / "benchmark-figures" / "scores.png").exists()
    for r in rows:
        if r["outcome"] != "pass":
            assert r["reasons"]  # a run that did not pass says why
    html = (out / "benchmark.html").read_text()
    assert "tiltquad benchmark --controller" in html or all(r["outcome"] == "pass" for r in rows)


def test_a_killed_benchmark_resumes_with_every_run_once(serial_rows, tmp_path):
    import pyarrow.parquet as pq

    rows, _ = serial_rows
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "tiltquad", "benchmark", "--controller", "bc", "--controller",
           "bstsmc:anti_windup=conditioned", "--task", "step", "--task", "push", "--tier", "fast", "--seeds", "2",
           "--out", str(out), "--jobs", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = out / "rows.jsonl"
    deadline = time.time() + 600  # a loaded 2-core machine took over 120 s to the second row
    while time.time() < deadline and not (log.exists() and len(log.read_text().splitlines()) >= 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = len(log.read_text().splitlines())
    assert 2 <= before < len(rows)
    again = subprocess.run(cmd, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    ids = [json.loads(line)["run_id"] for line in log.read_text().splitlines()]
    assert sorted(ids) == list(range(len(rows)))
    assert pq.read_table(out / "runs.parquet").to_pylist() == rows


def test_a_users_compiled_law_is_scored_and_a_run_re_runs_alone(tmp_path):
    controller = ROOT / "examples" / "benchmark-controller.toml"
    out = tmp_path / "pd"
    done = subprocess.run([sys.executable, "-m", "tiltquad", "benchmark", "--controller", str(controller), "--task",
                           "step", "--tier", "ideal", "--seeds", "2", "--out", str(out), "--quiet"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controllers"][0]["controller"]["kind"] == "compiled" and summary["cells"][0]["runs"] == 2
    assert summary["cells"][0]["pass"] == 2  # computed-torque PD at 4 rad/s: settles a 1 m step in about 2 s
    from tiltquad.cli import main  # (the rerun and the replay in this process: each new interpreter compiled the law's
    # guard again, some 3 s; the benchmark itself above goes through the real entry point)

    assert main(["benchmark", "--controller", str(controller), "--rerun", "step:ideal:1", "--out",
                 str(tmp_path / "one"), "--quiet"]) == 0
    import pyarrow.parquet as pq

    row = json.loads((tmp_path / "one" / "row.json").read_text())
    table = {r["seed_index"]: r for r in pq.read_table(out / "runs.parquet").to_pylist()}
    assert row["score"] == table[1]["score"] and row["seed"] == table[1]["seed"]
    assert main(["run", str(tmp_path / "one" / "scenario.toml"), "--out", str(tmp_path / "replay"), "--quiet"]) == 0


@pytest.mark.parametrize("args, named", [
    (["--controller", "bcc"], "unknown controller 'bcc'"),
    (["--controller", "bstsmc:anti_windupp=conditioned"], "controller.anti_windupp: unknown key"),
    (["--controller", "bstsmc:rho1=-1"], "controller.rho1"),
    (["--controller", "bc", "--task", "hoverr"], "--task: unknown task 'hoverr'"),
    (["--controller", "bc", "--tier", "fastt"], "--tier: unknown tier 'fastt'"),
    (["--controller", "bc", "--seeds", "0"], "--seeds: must be >= 1"),
    (["--controller", "bc", "--seeds", "-3"], "--seeds: must be >= 1"),
    (["--controller", "nofile.toml"], "no such controller file"),
    (["--controller", str(ROOT / "pyproject.toml")], "neither a controller file"),
    (["--controller", str(ROOT / "tests" / "data" / "broken-law.toml")], "controller.law: no such file"),
    (["--controller", "bc", "--rerun", "push:fast"], "--rerun"),
])
def test_bad_input_is_refused_before_any_run(args, named, tmp_path, capsys):
    # in this process (main() is the command's whole body): a new interpreter per case cost some 2.5 s of CI
    # each; test_a_refusal_through_the_real_entry_point runs one through `python -m tiltquad`
    from promises import refused

    out = tmp_path / "out"
    assert named in refused(capsys, "benchmark", *args, "--out", out)
    assert not out.exists()


def test_a_refusal_through_the_real_entry_point(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "tiltquad", "benchmark", "--controller", "bcc", "--out", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "unknown controller 'bcc'" in lines[0], done.stderr
    assert not out.exists()


def computed_torque_pd(model):
    """A Python-API controller factory (module level, so worker processes could receive it)."""
    sys.path.insert(0, str(ROOT / "examples"))
    from pd_law import pd_law

    from tiltquad.control import CompiledController

    return CompiledController(model, law=pd_law, params=[16.0, 8.0])


def test_a_scenario_files_controller_section_is_what_is_scored():
    from tiltquad.benchmark import parse_controller

    entry = parse_controller(str(ROOT / "examples" / "compiled-controller.toml"))  # a whole scenario file
    assert entry.controller["kind"] == "compiled" and entry.controller["params"] == [16.0, 8.0]
    assert Path(entry.controller["law"].rsplit(":", 1)[0]).is_file() and entry.force_control is None
    forced = parse_controller(str(ROOT / "src" / "tiltquad" / "scenarios" / "contact-push.toml"))
    assert forced.controller["kind"] == "bc" and forced.force_control["kind"] == "hybrid"


def test_a_controller_object_of_the_api_is_scored_like_its_file(tmp_path):
    from tiltquad.benchmark import ControllerEntry

    api = run([ControllerEntry.python("pd-object", computed_torque_pd)], tmp_path / "api", tasks=["step"],
              tiers=["ideal"], seeds=2, jobs=1, progress=False, report=False)
    filed = run([str(ROOT / "examples" / "benchmark-controller.toml")], tmp_path / "file", tasks=["step"],
                tiers=["ideal"], seeds=2, jobs=1, progress=False, report=False)
    assert api["controllers"][0]["python"] and api["cells"][0]["pass"] == 2
    assert api["cells"][0]["score_median"] == filed["cells"][0]["score_median"]
