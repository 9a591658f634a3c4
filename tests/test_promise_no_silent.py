"""The promise: no silent wrong number and no silent mix of runs of different inputs.

Each test's name says the promise it checks: ``test_promise_<promise>_<case>`` (the promises: refused_before_work,
refused_not_internal, refused_not_misreported, one_line, no_silent_wrong_number, no_silent_mix,
nothing_lost, no_hang, no_traceback and no_orphans)."""

from promises import *  # noqa: F401,F403


def test_promise_no_silent_mix_resuming_after_the_base_changed(tmp_path, capsys):
    camp, base = _campaign(tmp_path, runs=3)
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 0
    capsys.readouterr()
    import tomli_w

    data = tomllib.loads(base.read_text())
    data["reference"]["xi"][0] += 0.1  # the base edited between two sessions of the campaign
    base.write_text(tomli_w.dumps(data))
    line = refused(capsys, "campaign", camp, "--out", out, "--jobs", "1", "--runs", "6")
    assert "base scenario (or a file it reads, or tiltquad's own code) changed" in line and "--force-new" in line
    assert len((out / "rows.jsonl").read_text().splitlines()) == 3  # nothing added to the old rows
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1", "--force-new"]) == 0
    assert len((out / "rows.jsonl").read_text().splitlines()) == 3
    assert len(list(out.glob("rows.jsonl.old-*"))) == 1


def test_promise_no_silent_mix_a_csv_the_base_reads_is_part_of_its_identity(tmp_path, capsys):
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,1,0,0\n2,0,0,0\n")
    base = _scenario(tmp_path, "base.toml", wind={"kind": "csv", "file": "w.csv"})
    camp = tmp_path / "camp.toml"
    camp.write_text(CAMPAIGN.format(base=base, runs=2, duration=0.2))
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 0
    capsys.readouterr()
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,2,0,0\n2,0,0,0\n")
    assert "changed" in refused(capsys, "campaign", camp, "--out", out, "--jobs", "1")


def test_promise_no_silent_mix_a_second_writer_is_refused_at_once(tmp_path):
    camp, _ = _campaign(tmp_path, runs=400, duration=6.0)
    out = tmp_path / "o"
    first = _start_campaign(camp, out, "--jobs", "1")
    try:
        assert first.poll() is None, "the first campaign ended before the second started"
        start = time.perf_counter()
        second = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(out), "--jobs", "1"],
                                capture_output=True, text=True, timeout=120)
        assert second.returncode == 2 and "in use by a campaign running now" in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1 and time.perf_counter() - start < 60
        assert first.poll() is None  # the refusal came while the first one held the folder
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=60)
    ids = [json.loads(line)["run_id"] for line in (out / "rows.jsonl").read_text().splitlines()]
    assert len(ids) == len(set(ids))  # no run done twice


def test_promise_no_silent_wrong_number_contact_is_measured_on_the_surface_touched():
    """A wall facing +y with the force loop's default normal (-x) left as it is: the measures must see
    the push on the wall touched, not report that the tool never touched."""
    from types import SimpleNamespace

    from tiltquad.analysis.metrics import contact_metrics

    sc = scenarios.load("contact-push").with_changes({"force_control.kind": "none",
                                                      "contact.surfaces.0.normal": [0.0, 1.0, 0.0]})
    assert sc.force_control.normal == (-1.0, 0.0, 0.0)
    t = np.arange(0.0, 3.0, 0.001)
    f = np.zeros((t.size, 3))
    f[t >= 1.0, 1] = 3.2  # the wall pushes the tool along its own outward normal, +y
    run = SimpleNamespace(t=t, f_contact=f, xi_e=np.zeros((t.size, 6)), xi_ed=np.zeros((t.size, 6)),
                          xi=np.zeros((t.size, 8)), x1d=np.zeros((t.size, 8)))
    m = contact_metrics(sc, run)
    assert m["first_contact_s"] == pytest.approx(1.0) and m["peak_force_n"] == pytest.approx(3.2)
    assert m["normal"] == [0.0, 1.0, 0.0] and m["force_mean_n"] == pytest.approx(3.2)


def test_promise_no_silent_wrong_number_a_run_without_a_force_loop_says_whose_set_point_it_is_held_to():
    """``run`` printed "overshoot 77 %" and "(set-point 5)" for a push with no force loop, as if the run
    had been commanded to hold 5 N; the line now says that nothing commanded it."""
    from types import SimpleNamespace

    from tiltquad.cli.runs import _contact_line

    t = np.arange(0.0, 3.0, 0.001)
    f = np.zeros((t.size, 3))
    f[t >= 1.0, 0] = -2.0  # on contact-push's wall (outward normal -x)
    run = SimpleNamespace(t=t, f_contact=f, xi_e=np.zeros((t.size, 6)), xi_ed=np.zeros((t.size, 6)),
                          xi=np.zeros((t.size, 8)), x1d=np.zeros((t.size, 8)), signals={})
    pushed = scenarios.load("contact-push")
    alone = pushed.with_changes({"force_control.kind": "none"})
    assert _contact_line(pushed, run).startswith("contact: first at 1.000 s, peak 2.00 N (overshoot -60 %)")
    assert _contact_line(alone, run).startswith(
        "contact (no force loop: overshoot and errors against [force_control]'s 5 N, for comparison): first at")


@pytest.mark.parametrize("normal", [[-1e200, 0.0, 0.0], [-1e-300, 0.0, 0.0], [-3e307, 0.0, 3e307]])
def test_promise_no_silent_wrong_number_a_huge_or_tiny_normal_keeps_its_direction(normal):
    from tiltquad.model.contact import SurfaceConfig, pack_surfaces
    from tiltquad.control.force import ForceControlConfig
    from tiltquad.core.numbers import unit_vector

    expected = np.array(normal) / np.max(np.abs(normal))
    expected /= np.linalg.norm(expected)
    surface = SurfaceConfig(point=[0.5, 0.0, -8.0], normal=normal, stiffness=5000.0)
    packed = pack_surfaces([SimpleSurface(surface)])
    np.testing.assert_allclose(packed[0, 3:6], expected, rtol=1e-15)
    np.testing.assert_allclose(ForceControlConfig(normal=normal).unit_normal, expected, rtol=1e-15)
    with pytest.raises(ValueError, match="zero"):
        unit_vector([0.0, 0.0, 0.0])


def test_promise_no_silent_wrong_number_rms_of_a_window_not_inside_the_run_is_refused():
    from tiltquad.analysis.metrics import rms

    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    e = np.column_stack([np.sin(t), np.ones_like(t)])
    np.testing.assert_allclose(rms(t, e, 0.0, 10.0)[1], 1.0)
    for a, b in ((11.0, 12.0), (5.0, 12.0), (-1.0, 2.0), (3.0, 3.0)):
        with pytest.raises(ValueError, match="not inside this run"):
            rms(t, e, a, b)
    # the adversarial rerun: a signal of another length was numpy's IndexError, a NaN time a silent answer
    with pytest.raises(ValueError, match=r"t \(N,\) and signal \(N, m\)"):
        rms(t, e[:10], 0.0, 5.0)
    t_nan = t.copy()
    t_nan[5] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        rms(t_nan, e, 0.0, 5.0)


def test_promise_no_silent_mix_a_law_s_helper_module_is_in_the_campaign_s_hash(tmp_path):
    """The adversarial rerun: a law module importing a helper of its folder; the helper edited, then a
    resume mixed rows of two laws. The hash now covers the modules of its folder a law imports."""
    from tiltquad.campaign import load_campaign

    (tmp_path / "helper.py").write_text("GAIN = 1.0\n")
    (tmp_path / "mylaw.py").write_text("import numpy\nfrom helper import GAIN\n")
    (tmp_path / "camp.toml").write_text('name = "h"\nbase = "paper-stabilization"\nruns = 2\nseed = 1\n')
    from tiltquad.config import module_sources as _module_sources

    assert [p.name for p in _module_sources(tmp_path / "mylaw.py")] == ["mylaw.py", "helper.py"]
    plan = load_campaign(tmp_path / "camp.toml")
    plan._base_dict = dict(plan._base_dict, controller={"kind": "compiled", "law": f"{tmp_path / 'mylaw.py'}:law"})
    before = plan.content_hash()
    (tmp_path / "helper.py").write_text("GAIN = 2.0\n")
    assert plan.content_hash() != before  # a resume is refused on a changed hash (tested with the CSV wind)


def test_promise_no_silent_mix_files_a_grid_names_are_read_from_its_folder_hashed_and_checked(tmp_path, capsys,
                                                                                             monkeypatch):
    folder = tmp_path / "camp"
    folder.mkdir()
    for name in ("a.csv", "b.csv"):
        (folder / name).write_text("t,fx,fy,fz\n0,1,0,0\n2,0,0,0\n")
    base = _scenario(folder, "base.toml", duration=0.2, wind={"kind": "csv", "file": "a.csv"})
    camp = folder / "camp.toml"
    camp.write_text(GRID_CAMPAIGN.format(base=base))
    monkeypatch.chdir(tmp_path)  # not the campaign's folder: its grid's files are still found
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 0
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    capsys.readouterr()
    (folder / "b.csv").write_text("t,fx,fy,fz\n0,5,0,0\n2,0,0,0\n")  # a file only the grid names
    assert "changed" in refused(capsys, "campaign", camp, "--out", out, "--jobs", "1")
    (folder / "b.csv").write_text("t,fx,fy,fz\n0,1,0,0\nnan,0,0,0\n")
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o2", "--jobs", "1")
    assert "run 1" in line and "wind.file" in line and not (tmp_path / "o2" / "rows.jsonl").exists()


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_promise_no_silent_wrong_number_a_user_law_that_raises_or_writes_out_of_bounds_stops(tmp_path, backend):
    from tiltquad.scenarios.assemble import make_controller, run_scenario
    from tiltquad.scenarios import load as load_scenario
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.model.robot import Robot

    module = f"raising_{backend}"  # one module name per test: a name is imported once per process
    (tmp_path / f"{module}.py").write_text(_RAISING_LAW)
    for params, ends in (([1.0, 0.0], "raised"), ([2.0, 1e6], "raised"), ([0.0, 0.0], "ok")):
        path = _scenario(tmp_path, "law.toml", duration=0.05,
                         controller={"kind": "compiled", "law": f"{module}.py:law", "params": params})
        result = run_scenario(load_scenario(path), backend=backend)
        if ends == "ok":
            assert result.status == "ok", result.message
        else:  # stopped at the first sample at or after 0.02 s, and saying why
            assert result.status == "control_failed" and "law raised an exception" in result.message, result.message
            assert result.message.startswith("stopped at t = 0.0200 s")
    # a trusted law, unchecked: compiled without bounds checks, still guarded (a raise still stops it)
    data = tomllib.loads(path.read_text())
    data["controller"]["checked"] = False
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    scenario = load_scenario(path)
    controller = make_controller(scenario.controller, Dynamics(Robot()), base_dir=tmp_path)
    assert hasattr(controller.law, "guarded_law") and run_scenario(scenario, backend=backend).ok
    data["controller"]["params"] = [1.0, 0.0]
    path.write_text(tomli_w.dumps(data))
    result = run_scenario(load_scenario(path), backend=backend)
    assert result.status == "control_failed" and "law raised an exception" in result.message


@pytest.mark.parametrize("checked", [True, False])
def test_promise_no_silent_wrong_number_a_law_that_returns_a_fraction_is_refused(tmp_path, capsys, checked):
    """The adversarial rerun: a law returning 0.5 was cast to 0 by its declared int64 signature, and
    the run read as one whose law succeeded at every sample. Its own return type is now checked."""
    module = f"fraction_{checked}"
    (tmp_path / f"{module}.py").write_text(_FRACTION_LAW)
    path = _scenario(tmp_path, "law.toml", duration=0.05,
                     controller={"kind": "compiled", "law": f"{module}.py:law", "checked": checked})
    line = refused(capsys, "run", path, "--out", tmp_path / "out")
    assert "law.toml" in line and "controller.law" in line and "returns float64" in line, line
    assert not (tmp_path / "out").exists()
    module = f"narrow_{checked}"  # an integer of another width is a code all the same
    (tmp_path / f"{module}.py").write_text(_FRACTION_LAW.replace("return 0.5", "return np.int32(0)"))
    path = _scenario(tmp_path, "law.toml", duration=0.05,
                     controller={"kind": "compiled", "law": f"{module}.py:law", "checked": checked})
    assert main(["run", str(path), "--out", str(tmp_path / "out2")]) == 0


def test_promise_no_silent_wrong_number_files_are_read_beside_the_scenario_not_in_the_working_folder(
        tmp_path, monkeypatch):
    from tiltquad.scenarios import load as load_scenario

    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    (tmp_path / "there" / "w.csv").write_text("t,fx,fy,fz\n0,0,0,0\n1,0,0,0\n")  # beside the scenario: no wind
    (tmp_path / "here" / "w.csv").write_text("t,fx,fy,fz\n0,30,0,0\n1,30,0,0\n")  # the working folder's: 30 N
    path = _scenario(tmp_path / "there", wind={"kind": "csv", "file": "w.csv"})
    monkeypatch.chdir(tmp_path / "here")
    assert load_scenario(path).wind.file == str(tmp_path / "there" / "w.csv")


def test_promise_no_silent_wrong_number_a_campaign_kind_grid_keeps_the_values_varied_before_it(tmp_path):
    from tiltquad.campaign import load_campaign

    path = tmp_path / "c.toml"
    path.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\n[[vary]]\nfield = "controller.k1"\n'
                    'values = [3.0]\n[[vary]]\nfield = "controller.kind"\nvalues = ["bstsmc"]\n')
    plan = load_campaign(path)
    assert plan.params_of(0)["controller.k1"] == 3.0 and plan.scenario_of(0).controller.k1 == 3.0


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_promise_no_silent_wrong_number_a_law_that_writes_to_its_inputs_changes_nothing(tmp_path, backend):
    """The adversarial rerun: a law that wrote to xi or x1d after computing f_qm changed the logged run
    (the loop's own arrays); a user's law now gets copies of what it reads."""
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.scenarios import load as load_scenario

    module = f"writing_{backend}"
    (tmp_path / f"{module}.py").write_text(_WRITING_LAW)
    runs = []
    for params in ([0.0, 0.0], [1.0, 0.0]):
        path = _scenario(tmp_path, "law.toml", duration=0.3,
                         controller={"kind": "compiled", "law": f"{module}.py:law", "params": params})
        runs.append(run_scenario(load_scenario(path), backend=backend))
    clean, writing = runs
    assert clean.ok and writing.ok
    for name in clean.signals:
        assert np.array_equal(clean.signals[name], writing.signals[name], equal_nan=True), name


def test_promise_no_silent_wrong_number_the_api_refuses_what_the_files_refuse():
    """The adversarial rerun's API cases: a band of -1 read "never settled" and NaN "settled at once";
    simulate ran 0.6 s for a duration of 0.55 s at 0.1 s samples; changing a section's kind by its dotted
    path failed on the old kind's keys; changes that are not a mapping were a TypeError deep inside."""
    from tiltquad.control import BacksteppingController
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.core.errors import ConfigError
    from tiltquad.analysis.metrics import settling_time
    from tiltquad.model.reference import Setpoint
    from tiltquad.model.robot import Robot
    from tiltquad.sim import Plant, simulate

    t = np.linspace(0.0, 1.0, 11)
    for band in (-1.0, float("nan"), 0.0, 1.5):
        with pytest.raises(ValueError, match="band: must be in"):
            settling_time(t, np.ones((11, 2)), band=band)
    for e in (np.ones(11), np.ones((10, 2)), np.zeros((0, 2))):
        with pytest.raises(ValueError, match="t \\(N,\\) and error \\(N, m\\)"):
            settling_time(t if len(e) else t[:0], e)
    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    with pytest.raises(ValueError, match="not a whole number of 0.1 s samples"):
        simulate(Plant(r), BacksteppingController(Dynamics(r)), Setpoint(xi0), xi0=xi0, duration=0.55, sample_time=0.1)
    sc = scenarios.load("paper-stabilization")
    assert sc.with_changes({"controller.kind": "smc"}).controller.kind == "smc"
    assert sc.with_changes({"controller.k1": 5.0, "controller.kind": "bc"}).controller.k1 == 5.0
    with pytest.raises(ConfigError, match="changes must map dotted fields to values"):
        sc.with_changes(5)
    for key in (3, None, ("robot", "body")):  # the adversarial rerun: 3 was an AttributeError
        with pytest.raises(ConfigError, match="a field is a dotted path as a string"):
            sc.with_changes({key: 1.0})



def test_promise_no_silent_mix_a_benchmark_resumed_after_its_law_s_helper_changed_is_refused(tmp_path):
    """Issue 37: a benchmark resumed after an edit to a module its compiled law imports kept the old law's
    rows (its hash covered the law's file only); it is the campaign's one hash now."""
    from tiltquad.core.errors import ConfigError

    controller = _law_controller(tmp_path, HELPED_LAW, helper="GAIN = 1.0\n")
    out = tmp_path / "out"
    _small_benchmark(out, [str(controller)], seeds=1, report=False)
    (tmp_path / "helper.py").write_text("GAIN = 0.5\n")
    with pytest.raises(ConfigError, match="changed since"):
        _small_benchmark(out, [str(controller)], seeds=1, report=False)


def test_promise_no_silent_mix_runs_that_other_tiltquad_code_made_are_not_resumed_as_this_codes(tmp_path, monkeypatch):
    """Found at this stop: a benchmark folder resumed after an edit to tiltquad's own force loop kept every row
    the old loop made (only a compiled law's files were hashed). Its code is part of the one hash now, for a
    benchmark and a campaign alike; --force-new sets the old rows aside."""
    from tiltquad.campaign import load_campaign, run_campaign
    from tiltquad.config import files as config_files
    from tiltquad.core.errors import ConfigError

    bench, camp = tmp_path / "bench", tmp_path / "camp"
    _small_benchmark(bench, seeds=1, report=False)
    spec = load_campaign(_campaign(tmp_path, runs=1)[0])
    run_campaign(spec, camp, jobs=1, progress=False)
    monkeypatch.setattr(config_files, "code_digest", lambda: "another tiltquad")
    with pytest.raises(ConfigError, match="tiltquad's own code\\) changed since"):
        _small_benchmark(bench, seeds=1, report=False)
    with pytest.raises(ConfigError, match="tiltquad's own code\\) changed since"):
        run_campaign(spec, camp, jobs=1, progress=False)
    _small_benchmark(bench, seeds=1, report=False, force_new=True)
    assert list(bench.glob("rows.jsonl.old-*"))


@pytest.fixture(scope="module")
def hover_rows(tmp_path_factory):
    """A small benchmark's folder and its rows (two controllers, two seeds of the hover task)."""
    import pyarrow.parquet as pq

    out = tmp_path_factory.mktemp("bench") / "done"
    _small_benchmark(out, ["bc", "smc"], report=False)
    return out, pq.read_table(out / "runs.parquet").to_pylist()


def _edit_row(row, edit):
    key, value = edit
    if value is KeyError:
        row.pop(key)
    else:
        row[key] = value(row[key]) if callable(value) else value
    return row


@pytest.mark.parametrize("edit", [("controller", "smc"), ("tier", "fast"), ("task", "step"), ("seed", lambda s: s + 1),
                                  ("seed_index", 1), ("draw:gust_speed_m_s", lambda v: v + 1.0), ("outcome", "maybe"),
                                  ("outcome", KeyError), ("score", "low"), ("status", "great"), ("reasons", KeyError),
                                  ("draw:extra", 1.0), ("run_id", 99)],
                         ids=lambda e: f"{e[0]}-{'removed' if e[1] is KeyError else 'edited'}")
def test_promise_no_silent_mix_a_benchmark_keeps_no_row_that_no_run_of_it_wrote(hover_rows, tmp_path, capsys, edit):
    """Issue 37: rows edited by hand were kept on resume (a cell then lacked a run while the summary said
    complete; an outcome no run has ended every later command in an internal error). Such a row is set
    aside, as the campaign's are, and its run done again: the table comes out as a fresh benchmark's."""
    import shutil

    import pyarrow.parquet as pq

    done, rows = hover_rows
    out = tmp_path / "out"
    shutil.copytree(done, out)
    lines = (out / "rows.jsonl").read_text().splitlines()
    lines[0] = json.dumps(_edit_row(json.loads(lines[0]), edit))
    (out / "rows.jsonl").write_text("\n".join(lines) + "\n")
    summary = _small_benchmark(out, ["bc", "smc"], report=False)
    assert "set aside 1 unreadable row(s) or rows not as this campaign wrote them" in capsys.readouterr().err
    assert pq.read_table(out / "runs.parquet").to_pylist() == rows
    assert summary["complete"] and all(c["runs"] == 2 for c in summary["cells"])


@pytest.mark.parametrize("option, named", [
    ("bc:k1=6,k1=7", "k1: given twice"),
    ("bc:k1 = 6, k1=6", "k1: given twice"),
])
def test_promise_no_silent_wrong_number_a_controller_option_given_twice_is_refused(option, named):
    """Issue 37: 'bc:k1=6,k1=7' ran with k1 = 7 without a word (a campaign refuses a field given twice)."""
    from tiltquad.benchmark import parse_controller
    from tiltquad.core.errors import ConfigError

    with pytest.raises(ConfigError, match=named):
        parse_controller(option)


@pytest.mark.parametrize("kwargs, named", [
    ({"seeds": 1.7}, "seeds (--seeds): must be a whole number, got 1.7"),
    ({"seeds": True}, "seeds (--seeds): must be a whole number, got True"),
    ({"seed_start": 2.9}, "seed_start (--seed-start): must be a whole number, got 2.9"),
    ({"seeds": "2"}, "seeds (--seeds): must be a whole number"),
    ({"tasks": 3}, "--task: a list of names"),
    ({"controllers": 7}, "controllers: a list of --controller strings"),
    ({"controllers": [3.5]}, "controllers: each is a --controller string"),
    ({"suite": 1}, "suite: a shipped suite's name"),
    ({"controllers": "a factory of 42"}, "controller 'x': factory: must be callable"),
])
def test_promise_no_silent_wrong_number_benchmark_api_arguments_are_taken_as_given_or_refused(kwargs, named):
    """Issue 37: seeds=1.7, seeds=True and seed_start=2.9 became 1, 1 and 2 without a word; arguments of
    the wrong type failed from inside, naming nothing."""
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.core.errors import ConfigError

    import re

    args = {"controllers": ["bc"], "tasks": ["hover"], "tiers": ["ideal"], **kwargs}
    if args["controllers"] == "a factory of 42":  # (an adversarial case: every run was an 'error', exit 0)
        from tiltquad.benchmark import ControllerEntry

        args["controllers"] = [ControllerEntry.python("x", 42)]
    with pytest.raises(ConfigError, match=re.escape(named)):
        BenchmarkPlan(args.pop("controllers"), **args)


def test_promise_no_silent_wrong_number_one_controller_or_task_given_alone_is_one_not_its_letters():
    """Issue 37: run("bc", ...) iterated the string ("unknown controller 'b'")."""
    from tiltquad.benchmark import BenchmarkPlan

    plan = BenchmarkPlan("bc", tasks="hover", tiers="ideal", seeds=np.int64(2))
    assert [c.name for c in plan.controllers] == ["bc"] and plan.tasks == ["hover"] and plan.seeds == 2
    assert plan.n_runs == 2
