import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tiltquad.campaign import load_campaign, run_campaign
from tiltquad.core.errors import ConfigError

CAMPAIGN = """
name = "small"
base = "paper-stabilization"
runs = 6
seed = 7
keep_series = [1]

[[vary]]
field = "controller.kind"
values = ["bc", "bstsmc"]

[[vary]]
field = "reference.xi.4"
values = [0.2, 0.2, 2.0]

[[vary]]
field = "wind.amplitude.0"
distribution = "uniform"
low = 0.0
high = 3.0

[[vary]]
field = "robot.body.mass"
distribution = "scale"
spread = 0.2

[[vary]]
field = "duration"
values = [1.5]
"""


@pytest.fixture(scope="module")
def campaign_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("campaign") / "small.toml"
    path.write_text(CAMPAIGN)
    return path


@pytest.fixture(scope="module")
def serial_table(campaign_file, tmp_path_factory):
    return run_campaign(load_campaign(campaign_file), tmp_path_factory.mktemp("serial"), jobs=1, progress=False).to_pylist()


@pytest.fixture(scope="module")
def long_file(tmp_path_factory):
    """The same campaign with 40 runs of 6 s: long enough that a kill lands mid-way however fast
    the compiled runs are (they take seconds in all; the kills below wait for the first rows)."""
    path = tmp_path_factory.mktemp("long") / "long.toml"
    path.write_text(CAMPAIGN.replace("runs = 6", "runs = 40").replace("values = [1.5]", "values = [6.0]"))
    return path


@pytest.fixture(scope="module")
def long_serial(long_file, tmp_path_factory):
    return run_campaign(load_campaign(long_file), tmp_path_factory.mktemp("long-serial"), jobs=1,
                        progress=False).to_pylist()


def test_runs_get_their_own_seeds_and_parameters(campaign_file, serial_table):
    plan = load_campaign(campaign_file)
    assert len(set(plan.seeds)) == 6
    assert [r["run_id"] for r in serial_table] == list(range(6))
    assert [r["param:controller.kind"] for r in serial_table] == ["bc"] * 3 + ["bstsmc"] * 3  # grid: last field fastest
    # re-run one alone: the same row
    from tiltquad.campaign.runner import run_row

    again = run_row((3, plan.seeds[3], plan.params_of(3), plan.scenario_of(3), None))
    assert again == serial_table[3]


def test_a_failing_run_is_recorded_and_the_campaign_goes_on(serial_table):
    statuses = [r["status"] for r in serial_table]
    assert "singularity" in statuses and statuses.count("ok") >= 3
    bad = next(r for r in serial_table if r["status"] == "singularity")
    assert bad["param:reference.xi.4"] == 2.0 and "theta" in bad["message"]


def test_process_pool_and_dask_give_identical_tables(campaign_file, serial_table, tmp_path):
    pooled = run_campaign(load_campaign(campaign_file), tmp_path / "pool", jobs=2, progress=False).to_pylist()
    assert pooled == serial_table
    from tiltquad.campaign.cluster import dask_client

    client = dask_client(local_workers=2)
    try:
        dasked = run_campaign(load_campaign(campaign_file), tmp_path / "dask", client=client, progress=False).to_pylist()
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert dasked == serial_table
    assert (tmp_path / "dask" / "series" / "run-1.parquet").exists() and (tmp_path / "dask" / "runs.csv").exists()


def test_a_killed_campaign_resumes_with_every_run_exactly_once(long_file, long_serial, tmp_path):
    n = len(long_serial)
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "tiltquad", "campaign", str(long_file), "--out", str(out),
                             "--jobs", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = out / "rows.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and not (rows.exists() and len(rows.read_text().splitlines()) >= 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_before = len(rows.read_text().splitlines())
    assert 2 <= n_before < n
    again = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(long_file), "--out", str(out),
                            "--jobs", "2"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    ids = [json.loads(line)["run_id"] for line in rows.read_text().splitlines()]
    assert sorted(ids) == list(range(n))  # nothing duplicated, nothing lost
    import pyarrow.parquet as pq

    assert pq.read_table(out / "runs.parquet").to_pylist() == long_serial


def test_a_dask_worker_killed_mid_campaign_loses_nothing(long_file, long_serial):
    from dask.distributed import wait

    from tiltquad.campaign.cluster import dask_client
    from tiltquad.campaign.runner import run_row

    client = dask_client(local_workers=2)
    try:
        plan = load_campaign(long_file)
        pids = client.run(os.getpid)
        futures = [client.submit(run_row, (i, plan.seeds[i], plan.params_of(i), plan.scenario_of(i), None), pure=False,
                                 retries=5) for i in range(plan.n_runs)]
        deadline = time.time() + 120
        while time.time() < deadline and sum(f.done() for f in futures) < 2:
            time.sleep(0.02)
        busy = [addr for addr, keys in client.processing().items() if keys]
        assert busy and sum(f.done() for f in futures) < len(futures), "the kill must land mid-campaign"
        os.kill(pids[busy[0]], signal.SIGKILL)  # the nanny restarts it; its tasks are rescheduled
        wait(futures, timeout=300)
        rows = sorted((f.result() for f in futures), key=lambda r: r["run_id"])
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert [r["run_id"] for r in rows] == list(range(len(long_serial)))
    assert rows == long_serial


@pytest.mark.parametrize("edit, expected", [
    (lambda t: t.replace("runs = 6", "runs = 0"), "runs: must be greater than or equal to 1"),
    (lambda t: t.replace("low = 0.0\nhigh = 3.0", "low = 3.0\nhigh = 0.0"), "low (3.0) is above high (0.0)"),
    (lambda t: t.replace('field = "robot.body.mass"', 'field = "robot.body.weight"'), "field 'robot.body.weight' does not exist"),
    (lambda t: t.replace('distribution = "scale"\nspread = 0.2', 'distribution = "normal"\nmean = 1.0\nsigma = -0.1'), "sigma: must be greater than or equal to 0"),
    (lambda t: t.replace("values = [1.5]", "values = [-1.0]"), "duration: must be greater than 0"),
])
def test_bad_campaigns_are_refused_before_any_run(tmp_path, edit, expected, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(edit(CAMPAIGN))
    with pytest.raises(ConfigError) as info:
        load_campaign(path)
    assert expected in str(info.value), str(info.value)
    # the command in this process (a new interpreter per case cost some 2 s of CI each);
    # test_unreachable_scheduler_is_refused_before_any_run goes through `python -m tiltquad`
    from promises import refused

    assert expected in refused(capsys, "campaign", path, "--out", tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_is_refused_before_any_run(campaign_file, tmp_path):
    out = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(campaign_file), "--out", str(tmp_path / "o"),
                          "--dask-scheduler", "tcp://127.0.0.1:9", "--dask-wait", "2"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "cannot reach tcp://127.0.0.1:9" in out.stderr
    assert not (tmp_path / "o" / "rows.jsonl").exists()


def test_shipped_campaign_list_show_and_runs_override(tmp_path):
    listing = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", "list"], capture_output=True, text=True)
    assert listing.returncode == 0 and "bc-vs-bstsmc-wind" in listing.stdout
    shown = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", "show", "bc-vs-bstsmc-wind"], capture_output=True, text=True)
    assert "runs = 1000" in shown.stdout
    plan = load_campaign("bc-vs-bstsmc-wind", runs=4)
    full = load_campaign("bc-vs-bstsmc-wind")
    assert plan.n_runs == 4 and full.n_runs == 1000
    assert [plan.params_of(i) for i in range(4)] == [full.params_of(i) for i in range(4)]  # the first N of the same sequence


def test_campaign_report_and_rerun_of_one_run(campaign_file, tmp_path):
    out = tmp_path / "rep"
    run_campaign(load_campaign(campaign_file), out, jobs=1, progress=False)
    rep = subprocess.run([sys.executable, "-m", "tiltquad", "campaign-report", str(out)], capture_output=True, text=True)
    assert rep.returncode == 0, rep.stderr
    md = (out / "campaign-report.md").read_text()
    assert "| BC | 3 |" in md and "| BSTSMC | 3 |" in md and "--run-id" in md
    assert "completed, not settled" in md and "by the RMS of the tool's position error" in md
    worst = [line.split(" | ") for line in md.split("## Worst runs")[1].splitlines() if line.startswith("| ") and "`" in line]
    status = [w[1] for w in worst]
    assert status == sorted(status, key=lambda s: s == "ok")  # the failed runs first
    tool = [float(w[2]) for w in worst if w[1] == "ok"]
    assert tool == sorted(tool, reverse=True) and tool  # then the largest tool error first
    from tiltquad.report.campaign import field_label

    assert field_label("param:robot.body.mass") == "robot.body.mass [kg]"
    assert field_label("param:wind.amplitude.0") == "wind.amplitude.0 [N]"
    figures = list((out / "campaign-figures").glob("*.png"))
    assert any(f.name.startswith("success-") for f in figures) and (out / "campaign-figures" / "settling.png").exists()
    # the worst run's command re-runs it alone, with its series
    cmd = md.split("`tiltquad ")[1].split("`")[0].split()
    again = subprocess.run([sys.executable, "-m", "tiltquad", *cmd], capture_output=True, text=True)
    run_id = int(cmd[cmd.index("--run-id") + 1])
    assert f"run {run_id}" in again.stdout and (tmp_path / "rep" / "rerun" / f"run-{run_id}.parquet").exists()
    assert not (tmp_path / "rep" / "rerun" / f"run-{run_id}.csv").exists()  # a 43 MB CSV only with --csv
    assert f"signals: {tmp_path / 'rep' / 'rerun' / f'run-{run_id}.parquet'}" in again.stdout


def test_a_campaign_can_vary_the_plant_only(tmp_path):
    path = tmp_path / "mismatch.toml"
    path.write_text('name = "mm"\nbase = "paper-stabilization"\nruns = 3\n[[vary]]\nfield = "plant.body.mass"\n'
                    'distribution = "scale"\nspread = 0.3\n[[vary]]\nfield = "plant.rotors.kf"\ndistribution = "scale"\nspread = 0.1\n')
    plan = load_campaign(path)
    for i in range(3):
        sc = plan.scenario_of(i)
        assert sc.robot.body.mass == 1.2 and sc.plant_robot.body.mass == pytest.approx(plan.params_of(i)["plant.body.mass"])
        assert 0.84 <= sc.plant_robot.body.mass <= 1.56 and sc.plant_robot.rotors.kf != sc.robot.rotors.kf


def test_a_payload_can_be_varied_from_a_base_without_one(tmp_path):
    path = tmp_path / "payload.toml"
    path.write_text('name = "pl"\nbase = "paper-stabilization"\nruns = 2\n[[vary]]\nfield = "payload.mass"\n'
                    'distribution = "uniform"\nlow = 0.1\nhigh = 0.2\n[[vary]]\nfield = "payload.t_attach"\n'
                    'values = [3.0]\n[[vary]]\nfield = "duration"\nvalues = [4.0]\n')
    plan = load_campaign(path)
    sc = plan.scenario_of(1)
    assert sc.payload.t_attach == 3.0 and sc.payload.mass == pytest.approx(plan.params_of(1)["payload.mass"])
    assert 0.1 <= sc.payload.mass <= 0.2 and plan.base.payload is None
    rows = run_campaign(plan, tmp_path / "out", jobs=1, progress=False).to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"]
    shipped = load_campaign("bc-vs-bstsmc-wind", runs=2).scenario_of(0)
    assert shipped.payload.t_attach == 12.5 and 0.02 <= shipped.payload.mass <= 0.3


def test_a_campaign_on_a_full_disk_keeps_its_rows_writes_its_table_elsewhere_and_resumes(campaign_file, serial_table,
                                                                                          tmp_path, monkeypatch,
                                                                                          capsys):
    import errno

    import tiltquad.core.folders as outputs
    from tiltquad.cli import main
    from tiltquad.campaign import runner

    out = tmp_path / "full"
    real_fsync, real_write = os.fsync, outputs.write_atomic
    rows_synced = []

    def fsync(fd):  # the disk fills after the third row
        if len(rows_synced) >= 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        rows_synced.append(fd)
        real_fsync(fd)

    def write_atomic(path, write):  # nor does the table fit there any more
        if os.path.dirname(path) == str(out):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(path, write)

    monkeypatch.setattr(runner.os, "fsync", fsync)
    monkeypatch.setattr(outputs, "write_atomic", write_atomic)
    code = main(["campaign", str(campaign_file), "--out", str(out), "--jobs", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "No space left on device" in err[0], err
    kept = len(runner.read_rows(out / "rows.jsonl"))  # the rows written before the disk was full, at least 3
    assert kept >= 3 and f"so it stopped; the {kept} runs done are kept in it" in err[0], err
    assert "tiltquad-saved-" in err[0] and "runs.parquet" in err[0], err  # the table, elsewhere
    monkeypatch.undo()  # room again: the same command resumes and completes, rows as a run without a fault
    assert main(["campaign", str(campaign_file), "--out", str(out), "--jobs", "1"]) == 0
    import pyarrow.parquet as pq

    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["run_id"] for r in rows] == list(range(6))
    assert [r["status"] for r in rows] == [r["status"] for r in serial_table]


def test_a_resume_checks_only_the_runs_not_checked_before(campaign_file, tmp_path, monkeypatch):
    from tiltquad.campaign.plan import CampaignPlan
    from tiltquad.cli import main

    starts = []
    real = CampaignPlan.check_runs

    def spy(self, start=0):
        starts.append(start)
        return real(self, start)

    monkeypatch.setattr(CampaignPlan, "check_runs", spy)
    out = tmp_path / "c"
    argv = ["campaign", str(campaign_file), "--out", str(out), "--jobs", "1"]
    assert main(argv + ["--runs", "4"]) == 0 and starts == [0]  # a new folder: every run checked
    assert main(argv + ["--runs", "4"]) == 0 and starts[-1] == 4  # resumed: none again
    assert main(argv) == 0 and starts[-1] == 4  # two more runs: only those
    edited = tmp_path / "edited.toml"  # another campaign in that folder: refused after a full check
    edited.write_text(campaign_file.read_text().replace("seed = 7", "seed = 8"))
    assert main(["campaign", str(edited), "--out", str(out), "--jobs", "1"]) == 2 and starts[-1] == 0


def test_the_campaign_report_s_figures_keep_their_axis_labels_inside_the_figure(tmp_path, monkeypatch):
    """Issue 23: the success figure's y label was cut at the figure's top ("[0-1")."""
    import matplotlib.pyplot as plt

    from tiltquad.report import campaign as report

    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    rows = [{"status": "ok" if i % 3 else "diverged", "param:controller.kind": c, "param:wind.amplitude.0": 0.1 * i,
             **{f"settling_s:{k}": 1.0 for k in "xyz"}} for i in range(20) for c in ("bc", "bstsmc")]
    report._success(rows, "param:wind.amplitude.0", tmp_path / "s.png")
    (fig,) = kept
    fig.canvas.draw()
    box = fig.bbox
    for ax in fig.axes:
        for label in (ax.yaxis.label, ax.xaxis.label):
            extent = label.get_window_extent(fig.canvas.get_renderer())
            assert box.x0 <= extent.x0 and extent.x1 <= box.x1 and box.y0 <= extent.y0 and extent.y1 <= box.y1, \
                (label.get_text(), extent, box)


def test_a_controller_whose_runs_all_never_settle_gets_a_sentence_saying_why():
    """Issue 23: the shipped campaign's report showed the BC 'not settled' in 20 of 20 runs with no word."""
    from tiltquad.report.campaign import _unsettled_notes

    settled = {f"settling_s:{k}": 1.0 for k in "xyz"}
    never = {f"settling_s:{k}": None for k in "xyz"}
    rows = ([{"status": "ok", "param:controller.kind": "bc", "final_abs_error_max": 0.1 * (i + 1), **never}
             for i in range(20)]
            + [{"status": "ok", "param:controller.kind": "bstsmc", "final_abs_error_max": 1e-4, **settled}
               for _ in range(20)])
    notes = _unsettled_notes(rows)
    assert len(notes) == 1 and notes[0].startswith("BC: 20 of its 20 completed runs never settled")
    assert "0.1 to 2" in notes[0] and "median 1.05" in notes[0]


def test_a_coordinate_that_starts_on_its_reference_is_not_counted_as_never_settled(tmp_path):
    """The adversarial rerun's C152: on decoupling-rotate the held position (already on its reference)
    stored null, read as "never settled", and the report called both runs "completed, not settled"."""
    from tiltquad.report.campaign import _not_settled, _position_settling

    camp = tmp_path / "rot.toml"
    camp.write_text('name = "rot"\nbase = "decoupling-rotate"\nruns = 2\nseed = 1\n\n[[vary]]\n'
                    'field = "controller.kind"\nvalues = ["bc", "bstsmc"]\n\n[[vary]]\nfield = "duration"\n'
                    'values = [3.0]\n')
    table = run_campaign(load_campaign(camp), tmp_path / "o", jobs=1, progress=False).to_pylist()
    assert all(r["status"] == "ok" for r in table)
    assert all(r.get(f"settling_na:{c}") for r in table for c in "xyz")  # the position starts on its reference
    assert all(np.isfinite(_position_settling(r)) for r in table) and _not_settled(table) == 0
