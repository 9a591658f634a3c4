"""The promise: nothing computed is lost (a failed write, an interruption, a killed worker), and the same seed gives the same run.

Each test's name says the promise it checks: ``test_promise_<promise>_<case>`` (the promises: refused_before_work,
refused_not_internal, refused_not_misreported, one_line, no_silent_wrong_number, no_silent_mix,
nothing_lost, no_hang, no_traceback and no_orphans)."""

from promises import *  # noqa: F401,F403


def test_promise_nothing_lost_export_mat_keeps_runs_whose_files_share_a_name(tmp_path, capsys):
    from scipy.io import loadmat

    for folder, xi in (("A", 0.1), ("B", 0.3)):
        path = _scenario(tmp_path, f"{folder}.toml", duration=0.2)
        assert main(["run", str(path), "--out", str(tmp_path / folder)]) == 0
    capsys.readouterr()
    assert main(["export-mat", str(tmp_path / "A" / "result.parquet"), str(tmp_path / "B" / "result.parquet"),
                 "--out", str(tmp_path / "both.mat")]) == 0
    names = sorted(k for k in loadmat(tmp_path / "both.mat") if not k.startswith("__"))
    assert names == ["A_result", "B_result"]


def test_promise_nothing_lost_matlab_names_never_collide():
    from tiltquad.model.export import _matlab_name

    taken = {}
    for name in ("a-b", "a_b", "a b", "1x", "x" * 80, "x" * 81):
        taken[_matlab_name(name, taken)] = name
    assert len(taken) == 6 and all(len(k) <= 63 and k[0].isalpha() for k in taken)


def test_promise_nothing_lost_a_result_that_cannot_be_written_is_saved_elsewhere(tmp_path, capsys):
    path = _scenario(tmp_path, duration=0.2)
    out = tmp_path / "o"
    (out / "result.parquet").mkdir(parents=True)  # the example: the file's place is a folder
    code = main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and f"could not write {out / 'result.parquet'}" in err[0], err
    saved = err[0].split("saved ")[-1]
    from tiltquad.sim import load_result

    assert load_result(saved).ok and load_result(saved).samples == 201


def test_promise_nothing_lost_on_a_full_disk(tmp_path, monkeypatch):
    import errno

    from tiltquad.core.folders import OutputError, save_files

    def full(path):
        raise OSError(errno.ENOSPC, "No space left on device")

    def fine(path):
        path.write_text("kept")

    target = tmp_path / "o"
    target.mkdir()
    calls = {"n": 0}

    def full_only_here(path):
        calls["n"] += 1
        if path.parent == target:
            full(path)
        fine(path)

    with pytest.raises(OutputError) as exc:
        save_files({"a.txt": fine, "b.txt": full_only_here}, target)
    assert (target / "a.txt").read_text() == "kept"
    assert "No space left on device" in str(exc.value)
    assert [p.read_text() for p in exc.value.saved] == ["kept", "kept"]
    assert not list(target.glob(".b.part-*"))  # no half-written temporary left behind


def test_promise_nothing_lost_a_torn_last_row_is_cut_and_the_run_redone(tmp_path):
    from tiltquad.campaign import load_campaign, run_campaign

    camp, _ = _campaign(tmp_path, runs=4)
    out = tmp_path / "o"
    whole = run_campaign(load_campaign(camp), tmp_path / "whole", jobs=1, progress=False).to_pylist()
    run_campaign(load_campaign(camp, runs=2), out, jobs=1, progress=False)
    rows = out / "rows.jsonl"
    lines = rows.read_text().splitlines(keepends=True)
    rows.write_text(lines[0] + lines[1][: len(lines[1]) // 2])  # a crash in the middle of row 1
    again = run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist()
    assert again == whole
    ids = [json.loads(line)["run_id"] for line in rows.read_text().splitlines()]
    assert sorted(ids) == [0, 1, 2, 3]


@pytest.mark.parametrize("sig, jobs", [(signal.SIGTERM, 2), (signal.SIGKILL, 2), (signal.SIGINT, 1), (signal.SIGTERM, 1)])
def test_promise_no_orphans_workers_die_with_the_campaign_and_no_run_is_lost(tmp_path, sig, jobs):
    camp, _ = _campaign(tmp_path, runs=400, duration=6.0)
    out = tmp_path / "o"
    proc = _start_campaign(camp, out, "--jobs", str(jobs))
    time.sleep(0.5)  # let it be inside a run (a signal mid compiled loop must not be taken for a failure)
    workers = _children(proc.pid)
    assert proc.poll() is None, "the campaign ended before it could be signalled"
    assert jobs == 1 or workers, "no worker processes"
    proc.send_signal(sig)
    proc.wait(timeout=60)
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "orphan workers left running"
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert rows and all(r["status"] == "ok" for r in rows), [r for r in rows if r["status"] != "ok"][:1]
    if sig != signal.SIGKILL:
        assert proc.returncode == 130 and proc.stderr.read().strip().endswith("interrupted")
        import pyarrow.parquet as pq

        assert pq.read_table(out / "runs.parquet").num_rows == len(rows)


def test_promise_nothing_lost_a_corrupt_row_mid_log_is_set_aside_and_the_rest_kept(tmp_path, capsys):
    from tiltquad.campaign import load_campaign, run_campaign

    camp, _ = _campaign(tmp_path, runs=4)
    whole = run_campaign(load_campaign(camp), tmp_path / "whole", jobs=1, progress=False).to_pylist()
    out = tmp_path / "o"
    run_campaign(load_campaign(camp), out, jobs=1, progress=False)
    rows = out / "rows.jsonl"
    lines = rows.read_text().splitlines(keepends=True)
    rows.write_text(lines[0] + "{not json at all\n" + "".join(lines[2:]))  # row 1 corrupted, rows 2, 3 after it
    capsys.readouterr()
    again = run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist()
    err = capsys.readouterr().err
    assert again == whole and "set aside 1 unreadable row" in err
    (aside,) = out.glob("rows.jsonl.bad-*")
    assert aside.read_text() == "{not json at all\n"
    ids = [json.loads(line)["run_id"] for line in rows.read_text().splitlines()]
    assert sorted(ids) == [0, 1, 2, 3]  # rows 2 and 3 kept (not run again), row 1 run again
    # valid JSON of the wrong shape (a number for the status) is set aside too, not an internal error
    lines = rows.read_text().splitlines(keepends=True)
    bad = json.loads(lines[2])
    bad["status"] = 123
    rows.write_text(lines[0] + lines[1] + json.dumps(bad) + "\n" + "".join(lines[3:]))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 1 unreadable row" in capsys.readouterr().err
    # ... and so is one whose varied field's name was garbled (valid JSON, the right types)
    lines = rows.read_text().splitlines(keepends=True)
    bad = json.loads(lines[1])
    key = next(k for k in bad if k.startswith("param:"))
    bad[key.replace("param:", "param:x#")] = bad.pop(key)
    rows.write_text(lines[0] + json.dumps(bad) + "\n" + "".join(lines[2:]))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 1 unreadable row" in capsys.readouterr().err
    # ... and rows no run of this campaign can have written: a run id out of the file's range, a seed
    # that is not its run id's (the adversarial rerun: they were kept, and an edited seed was an internal error)
    lines = rows.read_text().splitlines(keepends=True)
    extra = []
    for run_id, seed in ((-1, None), (10**9, None), (2, 10**30)):
        row = json.loads(lines[0])
        row["run_id"] = run_id
        if seed is not None:
            row["seed"] = seed
        extra.append(json.dumps(row) + "\n")
    rows.write_text(extra[2] + "".join(lines[:2]) + extra[0] + extra[1] + "".join(line for line in lines[2:]
                                                                                  if json.loads(line)["run_id"] != 2))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 3 unreadable row" in capsys.readouterr().err
    assert sorted(json.loads(line)["run_id"] for line in rows.read_text().splitlines()) == [0, 1, 2, 3]
    # ... and one whose varied value was edited (the adversarial rerun: the table then said it flew so)
    lines = rows.read_text().splitlines(keepends=True)
    bad = json.loads(lines[1])
    key = next(k for k in bad if k.startswith("param:"))
    bad[key] = 9.99 if isinstance(bad[key], float) else "bstsmc" if bad[key] == "bc" else "bc"
    rows.write_text(lines[0] + json.dumps(bad) + "\n" + "".join(lines[2:]))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 1 unreadable row" in capsys.readouterr().err


def test_promise_nothing_lost_an_interrupted_run_keeps_its_samples_on_both_paths(monkeypatch):
    from tiltquad.control import BacksteppingController, Controller
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.core.errors import RunInterrupted
    from tiltquad.model.reference import Setpoint
    from tiltquad.model.robot import Robot
    from tiltquad.sim import Plant, compiled, simulate

    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    inner = BacksteppingController(Dynamics(r))

    class Stopped(Controller):  # a Python controller: Ctrl-C lands at 0.05 s
        def reset(self, sample_time):
            super().reset(sample_time)
            inner.reset(sample_time)

        def compute(self, t, xi, dxi, ref):
            if t >= 0.05:
                raise KeyboardInterrupt
            return inner.compute(t, xi, dxi, ref)

    args = {"xi0": xi0, "duration": 0.2, "sample_time": 1e-3}
    with pytest.raises(RunInterrupted) as caught:
        simulate(Plant(r), Stopped(Dynamics(r)), Setpoint(xi0 + 0.1), **args)
    result = caught.value.result
    assert result.status == "interrupted" and result.samples == 50 and np.all(np.isfinite(result.xi))
    assert "stopped at t = 0.0500 s: interrupted" in result.message

    # The compiled loop runs in slices; a SIGINT that comes during one (sent here from the progress
    # call after the first slice, as a Ctrl-C would come at any time) stops the run after the next slice.
    slices = []

    def progress(k, n):
        slices.append(k)
        if len(slices) == 1:
            signal.raise_signal(signal.SIGINT)

    long = dict(args, duration=200.0, sample_time=1e-2)
    with pytest.raises(RunInterrupted) as caught:
        simulate(Plant(r), BacksteppingController(Dynamics(r)), Setpoint(xi0 + 0.1), progress=progress, **long)
    result = caught.value.result
    assert result.status == "interrupted" and "the samples before are kept" in result.message
    assert len(slices) == 1 and slices[0] < result.samples < 20001 and np.all(np.isfinite(result.xi))
    assert result.meta["backend"] == "compiled"


def test_promise_same_seed_same_result_the_compiled_loop_s_slices_do_not_change_a_run(monkeypatch):
    """Where the compiled loop's slices fall (sized by wall time, so by the machine's load) changes
    no bit of a run: contact, lags, sensing noise and delay, a payload, a force loop and Dryden wind."""
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.sim import slices

    real = scenarios.load("realistic-tracking")
    scenario = scenarios.load("contact-push").with_changes(
        duration=1.5, seed=5, robot={"actuators": real.robot.actuators}, wind=real.wind,
        payload={"mass": 0.1, "inertia": [1e-5] * 3, "t_attach": 0.7},
        sensing={"noise_xi": 1e-4, "noise_dxi": 1e-3, "delay": 3, "noise_force": 0.05})
    runs = []
    for wall in (1e-9, 1e9):  # slices of 64 samples, then one slice of all the rest
        monkeypatch.setattr(slices, "SLICE_WALL", wall)
        runs.append(run_scenario(scenario, backend="compiled"))
    a, b = runs
    assert a.status == b.status and a.samples == b.samples == 1501
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name


def test_promise_nothing_lost_run_saves_an_interrupted_run_and_sigterm_is_an_interrupt(tmp_path, monkeypatch, capsys):
    import tiltquad.scenarios.assemble as assemble
    import tiltquad.cli as cli
    from tiltquad.core.errors import RunInterrupted

    real = assemble.run_scenario

    def interrupted_run(scenario, **kw):
        result = real(scenario, **kw)
        result.status = "interrupted"
        raise RunInterrupted(result)

    monkeypatch.setattr(assemble, "run_scenario", interrupted_run)
    path = _scenario(tmp_path, duration=0.05)
    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 130
    assert "is saved" in capsys.readouterr().err and (tmp_path / "o" / "result.parquet").exists()
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers  # given back
    # a second Ctrl-C while it saves (an impatient user) still ends in 130 with the run saved
    script = tmp_path / "twice.py"
    script.write_text("import os, signal, sys\n"
                      "import tiltquad.scenarios.assemble as a, tiltquad.cli as cli\n"
                      "from tiltquad.core.errors import RunInterrupted\n"
                      "real = a.run_scenario\n"
                      "def run(scenario, **kw):\n"
                      "    result = real(scenario, **kw); result.status = 'interrupted'\n"
                      "    raise RunInterrupted(result)\n"
                      "a.run_scenario = run\n"
                      "from tiltquad.sim import SimResult\n"
                      "real_save = SimResult.save_parquet\n"
                      "def again(self, path, **kw):\n"
                      "    os.kill(os.getpid(), signal.SIGINT)\n"
                      "    return real_save(self, path, **kw)\n"
                      "SimResult.save_parquet = again\n"
                      "sys.exit(cli.main(sys.argv[1:]))\n")
    out = subprocess.run([sys.executable, str(script), "run", str(path), "--out", str(tmp_path / "o2")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 130 and (tmp_path / "o2" / "result.parquet").exists(), out.stderr

    def terminated(args):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
        return 0

    monkeypatch.setattr(cli, "build_parser", _parser_with(cli, terminated))
    before = signal.getsignal(signal.SIGTERM)
    assert main(["scenario", "list"]) == 130 and "interrupted" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before  # the test process's own handler is back


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_promise_nothing_lost_a_signal_after_the_run_ended_keeps_the_whole_run(tmp_path, monkeypatch, capsys, sig):
    """The adversarial rerun: a SIGTERM after a 600 s run's loop had ended, while its measures and its
    file were written (10 s of it), ended the command with 130 and an empty folder. The signal is now
    noted until the files are written."""
    from tiltquad.sim import SimResult, load_result

    real_save = SimResult.save_parquet

    def signalled(self, path, **kw):
        os.kill(os.getpid(), sig)
        return real_save(self, path, **kw)

    monkeypatch.setattr(SimResult, "save_parquet", signalled)
    path = _scenario(tmp_path, duration=0.05)
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--csv"]) == 130
    said = capsys.readouterr()
    assert "interrupted after the run ended: the whole run (51 samples) is saved" in said.err
    assert "settling time" in said.out and (tmp_path / "o" / "result.csv").exists()
    assert load_result(tmp_path / "o" / "result.parquet").status == "ok"


def test_promise_nothing_lost_no_earlier_run_s_csv_is_left_beside_a_new_result(tmp_path, capsys):
    """The adversarial rerun: a run with --csv, then one without into the same folder, left the first
    run's result.csv beside the second's result.parquet, as if it were the second's."""
    path = _scenario(tmp_path, duration=0.05)
    out = tmp_path / "o"
    assert main(["run", str(path), "--out", str(out), "--csv"]) == 0 and (out / "result.csv").exists()
    assert main(["run", str(path), "--out", str(out)]) == 0
    assert not (out / "result.csv").exists() and "removed" in capsys.readouterr().err


def test_promise_nothing_lost_a_single_file_that_cannot_be_written_is_saved_in_a_named_folder(tmp_path, capsys,
                                                                                              monkeypatch):
    import errno
    from pathlib import Path

    real = Path.write_text

    def full(self, *a, **k):  # the disk of --out is full; the system's temporary folder is not
        if self.suffix == ".urdf" and str(self).startswith(str(tmp_path)):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    code = main(["export-urdf", "--out", str(tmp_path / "robot.urdf")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and f"could not write {tmp_path / 'robot.urdf'}" in err[0], err
    assert "No space left on device" in err[0]
    saved = Path(err[0].split("saved ")[-1].split(";")[0].split()[0].rstrip(",."))
    assert saved.name == "robot.urdf" and saved.exists() and "<robot" in saved.read_text()  # named, and whole


def test_promise_nothing_lost_a_campaign_into_a_full_disk_says_where_it_could_not_write(tmp_path, monkeypatch, capsys):
    """Issue 22: on a disk full from the start a campaign said "the files it saved are where it said" and
    had saved nothing: it now names the folder and says that no run was started."""
    import errno
    from pathlib import Path

    from tiltquad.campaign.runner import CHECKED

    camp, _ = _campaign(tmp_path, runs=2)
    real = Path.write_text

    def full(self, *args, **kwargs):
        if self.name == CHECKED:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full)
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out) in err[0] and "No space left on device" in err[0], err
    assert "no run was started" in err[0] and not (out / "rows.jsonl").exists()


def test_promise_nothing_lost_a_controller_that_never_scored_still_gets_its_report(tmp_path, capsys):
    """Issue 37: a controller with no scored run (every run stopped) made the report fail with an internal
    error after every run: no benchmark.html, no benchmark.md. It reads as such in every table now."""
    controller = _law_controller(tmp_path, FAILING_LAW, name="fails", function="fails")
    out = tmp_path / "out"
    assert main(["benchmark", "--controller", str(controller), "--controller", "bc", "--task", "hover", "--tier",
                 "ideal", "--seeds", "1", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    cell = next(c for c in summary["cells"] if c["controller"] == "fails")
    assert cell["stopped"] == 1 and cell["score_median"] is None
    md = (out / "benchmark.md").read_text()
    assert "| fails |" in md and (out / "benchmark.html").is_file()
    assert (out / "benchmark-figures" / "scores.png").is_file()
    alone = tmp_path / "alone"
    assert main(["benchmark", "--controller", str(controller), "--task", "hover", "--tier", "ideal", "--seeds", "1",
                 "--out", str(alone), "--quiet"]) == 0
    assert "| fails |" in (alone / "benchmark.md").read_text()


def _raising_factory(model):
    raise RuntimeError("this controller cannot be built")


def test_promise_nothing_lost_a_rerun_leaves_no_earlier_run_s_result_beside_its_own(tmp_path, capsys):
    """Issue 37: --rerun into a folder holding another run's result.parquet left it beside the new row.json
    when the new run wrote none, and the command said it had written result.parquet."""
    from tiltquad.benchmark import BenchmarkPlan, ControllerEntry
    from tiltquad.benchmark import rerun

    out = tmp_path / "one"
    plan = BenchmarkPlan(["bc"], tasks=["hover"], tiers=["ideal"], seeds=1)
    rerun(plan, 0, out)
    assert (out / "result.parquet").is_file()
    broken = BenchmarkPlan([ControllerEntry.python("broken", _raising_factory)], tasks=["hover"], tiers=["ideal"],
                           seeds=1)
    row = rerun(broken, 0, out)
    assert row["outcome"] == "error" and not (out / "result.parquet").exists()
    assert f"removed {out / 'result.parquet'}" in capsys.readouterr().err
    # an earlier `tiltquad run --csv`'s series (the adversarial set's rerun-stale-result-csv)
    (out / "result.csv").write_text("t,xi_x\n0,0\n")
    rerun(plan, 0, out)
    assert not (out / "result.csv").exists() and f"removed {out / 'result.csv'}" in capsys.readouterr().err


def test_promise_nothing_lost_a_rerun_that_stops_early_exits_1_with_its_files(tmp_path, capsys):
    """Issue 37 (the adversarial set's rerun-stopped-run-exit-1): --rerun of a run that stops early exited 0;
    `tiltquad run` of the same scenario exits 1 (stopped early, its results saved)."""
    ctrl = _law_controller(tmp_path, FAILING_LAW, "fails_rerun", "fails")  # (one module name a process)
    out = tmp_path / "one"
    code = main(["benchmark", "--controller", str(ctrl), "--rerun", "hover:ideal:0", "--out", str(out)])
    printed = capsys.readouterr()
    assert code == 1 and "stopped" in printed.out, printed.err
    assert all((out / name).is_file() for name in ("row.json", "scenario.toml", "result.parquet"))
    assert main(["run", str(out / "scenario.toml"), "--out", str(tmp_path / "again"), "--quiet"]) == 1
