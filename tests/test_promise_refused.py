"""The promise: refused before any work (exit 2, one line naming the file and the field), never an internal error or a traceback.

Each test's name says the promise it checks: ``test_promise_<promise>_<case>`` (the promises: refused_before_work,
refused_not_internal, refused_not_misreported, one_line, no_silent_wrong_number, no_silent_mix,
nothing_lost, no_hang, no_traceback and no_orphans)."""

from promises import *  # noqa: F401,F403


def test_promise_refused_before_work_api_arrays_that_would_reach_compiled_code():
    from tiltquad.control import BacksteppingController
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.model.reference import Setpoint
    from tiltquad.model.robot import Robot
    from tiltquad.sim import Plant, simulate

    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    with pytest.raises(ValueError, match=r"reference.xi: expected shape \(8,\)"):
        Setpoint([0, 0, -9])  # the example: three values read as eight
    with pytest.raises(ValueError, match="reference.xi: values must be finite"):
        Setpoint([0, 0, -9, 0, 0, 0, 1, np.nan])
    run = lambda **kw: simulate(Plant(r), BacksteppingController(Dynamics(r)), Setpoint(xi0 + 0.1),  # noqa: E731
                                **{"xi0": xi0, "duration": 0.05, "sample_time": 1e-3, **kw})
    for kw, match in [({"xi0": xi0[:5]}, "xi0: need 8 values"), ({"xi0": xi0 * np.nan}, "xi0: values must be finite"),
                      ({"dxi0": np.full(8, np.inf)}, "dxi0: values must be finite"),
                      ({"xi0": xi0.astype(complex)}, "xi0: must be real numbers"),
                      ({"duration": 1e9}, "duration: .* samples, .* GiB; this machine has"),
                      ({"substeps": 2.5}, "substeps: must be a whole number")]:
        with pytest.raises(ValueError, match=match):
            run(**kw)
    assert run().ok


def test_promise_refused_before_work_rms_windows_outside_the_run(tmp_path, capsys):
    path = _scenario(tmp_path, duration=0.5, rms_windows=[[2.0, 3.0]])
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert f"{path}: rms_windows.0: [2.0, 3.0) s ends after the run (duration 0.5 s)" in line
    assert not (tmp_path / "o").exists()
    line = refused(capsys, "run", _scenario(tmp_path, "rev.toml", rms_windows=[[3.0, 2.0]]), "--out", tmp_path / "o")
    assert "rms_windows.0: [3.0, 2.0) must satisfy 0 <= start < end" in line


def test_promise_refused_not_misreported_a_csv_wind_with_nan_times(tmp_path, capsys):
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,1,0,0\nnan,1,0,0\n2,0,0,0\n")
    path = _scenario(tmp_path, wind={"kind": "csv", "file": "w.csv"})
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert "wind.file" in line and "finite" in line and str(path) in line


@pytest.mark.parametrize("content, expected", [
    (b"\x00\x01\x02\xff\xfe binary", "not a text (UTF-8) scenario file"),
    ("duration = 1.0 # caf\u00e9\n".encode("latin-1"), "not a text (UTF-8) scenario file"),
    (scenarios.text("paper-stabilization").replace("duration = ", 'duration = "10**400" #', 1).encode(),
     "duration: cannot read '10**400'"),
])
def test_promise_refused_before_work_unreadable_or_overflowing_files(tmp_path, capsys, content, expected):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    assert expected in refused(capsys, "run", path, "--out", tmp_path / "o")
    if expected.startswith("not a text"):
        camp = tmp_path / "bad-campaign.toml"
        camp.write_bytes(content)
        assert f"{camp}: not a text (UTF-8) campaign file" in refused(capsys, "campaign", camp, "--out", tmp_path / "c")


def test_promise_refused_before_work_an_overflowing_campaign_value(tmp_path, capsys):
    camp = tmp_path / "c.toml"
    camp.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\n'
                    '[[vary]]\nfield = "duration"\nvalues = ["10**400"]\n')
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert str(camp) in line and "10**400" in line


def test_promise_refused_before_work_a_plant_with_another_rotor_count(tmp_path, capsys):
    path = _scenario(tmp_path, plant={"rotors": {"positions": [[0.3, 0, 0], [0, 0.3, 0], [-0.3, 0, 0]]}})
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert "plant" in line and str(path) in line


def test_promise_refused_before_work_bad_out_paths(tmp_path, capsys):
    path = _scenario(tmp_path, duration=0.2)
    (tmp_path / "afile").write_text("x")
    assert "exists and is not a folder" in refused(capsys, "run", path, "--out", tmp_path / "afile")
    assert "cannot write in /proc/tiltquad" in refused(capsys, "run", path, "--out", "/proc/tiltquad")
    assert "--out" in refused(capsys, "campaign", "bc-vs-bstsmc-wind", "--runs", "2", "--out", tmp_path / "afile")
    assert "--out" in refused(capsys, "reproduce", "--out", tmp_path / "afile")
    assert "is a folder" in refused(capsys, "export-urdf", "--out", tmp_path)
    assert "must end in .urdf" in refused(capsys, "export-urdf", "--out", tmp_path / "robot.txt")


def test_promise_refused_before_work_what_cannot_fit_in_memory(tmp_path, capsys):
    start = time.perf_counter()
    line = refused(capsys, "run", _scenario(tmp_path, duration=1e6), "--out", tmp_path / "o")
    assert "duration" in line and "GiB" in line
    assert "--runs: must be in 1 .. 1000000" in refused(capsys, "campaign", "bc-vs-bstsmc-wind", "--runs",
                                                         "1000000000", "--out", tmp_path / "c")
    assert time.perf_counter() - start < 30


def test_promise_refused_before_work_a_corrupt_campaign_record(tmp_path, capsys):
    out = tmp_path / "c"
    out.mkdir()
    (out / "campaign.json").write_text("{not json")
    line = refused(capsys, "campaign", "bc-vs-bstsmc-wind", "--runs", "2", "--out", out)
    assert "campaign.json: not a campaign record" in line


def test_promise_one_line_a_bad_vary_is_named(tmp_path, capsys):
    camp = tmp_path / "c.toml"
    camp.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\n'
                    '[[vary]]\nfield = "wind.amplitude.0"\ndistribution = "uniform"\nlow = 3.0\nhigh = "x"\n')
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert str(camp) in line and "vary.0.high" in line


def test_promise_refused_before_work_a_campaign_whose_base_has_a_bad_field(tmp_path, capsys):
    base = _scenario(tmp_path, "base.toml", rms_windows=[[3.0, 2.0]])
    camp = tmp_path / "c.toml"
    camp.write_text(f'name = "c"\nbase = "{base}"\nruns = 2\n[[vary]]\nfield = "duration"\nvalues = [0.2]\n')
    assert "rms_windows.0" in refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert not (tmp_path / "o" / "rows.jsonl").exists()


@pytest.mark.parametrize("url", ["foo://x", "tcp://", "not a url", "tcp://host:notaport"])
def test_promise_refused_not_internal_a_malformed_scheduler_address(tmp_path, capsys, url):
    camp, _ = _campaign(tmp_path, runs=2)
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o", "--dask-scheduler", url)
    assert "--dask-scheduler" in line and "tcp://HOST:PORT" in line
    assert not (tmp_path / "o").exists()  # refused before any work: no empty output folder left behind
    line = refused(capsys, "benchmark", "--controller", "bc", "--out", tmp_path / "b", "--dask-scheduler", url)
    assert "--dask-scheduler" in line and not (tmp_path / "b").exists()


@pytest.mark.parametrize("changes, named", [
    ({"duration": 1e300}, "duration: 1e+300 s at sample_time 0.001 s"),
    ({"duration": 0.5, "sample_time": 0.2}, "not a whole number of samples"),
])
def test_promise_refused_not_internal_a_run_length_that_overflows_or_is_not_whole(tmp_path, capsys, changes, named):
    assert named in refused(capsys, "run", _scenario(tmp_path, **changes), "--out", tmp_path / "o")


def test_promise_refused_not_internal_waypoints_closer_than_a_sample(tmp_path, capsys):
    data = tomllib.loads(scenarios.text("contact-push"))
    data["reference"]["times"] = [0.0, 1e-300, 4.0]
    import tomli_w

    path = tmp_path / "w.toml"
    path.write_text(tomli_w.dumps(data))
    assert "reference.times.1" in refused(capsys, "run", path, "--out", tmp_path / "o")


@pytest.mark.parametrize("change, named", [
    ({"contact": {"surfaces": []}}, "force_control.kind: a 'hybrid' force loop needs a surface"),
    ({"force_control": {"normal": [1.0, 0.0, 0.0]}}, "force_control.normal: [1.0, 0.0, 0.0] points against"),
])
def test_promise_refused_before_work_an_inconsistent_force_task(tmp_path, capsys, change, named):
    import tomli_w

    data = tomllib.loads(scenarios.text("contact-push"))
    for key, value in change.items():
        data[key] = {**data.get(key, {}), **value}
    path = tmp_path / "f.toml"
    path.write_text(tomli_w.dumps(data))
    assert named in refused(capsys, "run", path, "--out", tmp_path / "o")


def test_promise_no_traceback_a_closed_output_pipe():
    proc = subprocess.Popen([sys.executable, "-m", "tiltquad", "scenario", "show", "paper-tracking"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away at once, as `| head -0` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141) and "Traceback" not in err and "internal error" not in err, err


def test_promise_one_line_a_law_module_that_exits_or_is_mistyped(tmp_path, capsys):
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(0)\n")
    (tmp_path / "exits_hard.py").write_text("import os\nos._exit(0)\n")  # would end the process: exit 0, no word
    (tmp_path / "mistyped.py").write_text(
        "from tiltquad.core.kernel import controller_law\n\n@controller_law\ndef law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, "
        "achieved, contact, params, state, f_qm, s):\n    f_qm[0] = xi  # an array into a float\n    return 0\n")
    for module, named in (("exits.py", "sys.exit(0) on import"), ("exits_hard.py", "os._exit(0) on import"),
                          ("mistyped.py", "TypingError")):
        path = _scenario(tmp_path, f"{module}.toml", controller={"kind": "compiled", "law": f"{module}:law"})
        line = refused(capsys, "run", path, "--out", tmp_path / "o")
        assert named in line and "controller.law" in line and not (tmp_path / "o").exists()


def test_promise_refused_not_internal_a_utf8_bom_and_absurd_contact_numbers(tmp_path, capsys):
    text = scenarios.text("paper-stabilization").replace("duration = 25.0", "duration = 0.01")
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())  # as Windows' Notepad writes it
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    for field, value in (("stiffness", 1e300), ("friction", 1e300), ("dissipation", 1e300)):
        data = tomllib.loads(scenarios.text("contact-push"))
        data["contact"]["surfaces"][0][field] = value
        import tomli_w

        bad = tmp_path / f"{field}.toml"
        bad.write_text(tomli_w.dumps(data))
        assert f"contact.surfaces.0.{field}: must be less than or equal to" in refused(capsys, "run", bad, "--out",
                                                                                       tmp_path / "c")


def test_promise_refused_not_internal_run_scenario_takes_a_name_and_names_what_it_cannot_take():
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.core.errors import ConfigError

    with pytest.raises(TypeError, match="need a tiltquad.config.Scenario.*got NoneType"):
        run_scenario(None)
    with pytest.raises(ConfigError, match="no such scenario file, nor a shipped scenario"):
        run_scenario("paper-stabilisation")


def test_promise_no_traceback_unless_debug_which_keeps_the_internal_errors_code(tmp_path, monkeypatch, capsys):
    import tiltquad.cli as cli

    def broken(args):
        raise ZeroDivisionError("a bug of ours")

    monkeypatch.setattr(cli, "cmd_scenario", broken)
    monkeypatch.setattr(cli, "build_parser", _parser_with(cli, broken))
    assert main(["scenario", "list", "--debug"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError: a bug of ours" in err


@pytest.mark.parametrize("changes, named", [
    ({"duration": True}, "duration: expected a number, got the boolean true"),
    ({"controller": {"kind": "bstsmc", "k1": True}}, "controller.k1: expected a number, got the boolean true"),
    ({"integrator": {"method": "rk4", "substeps": True}}, "integrator.substeps: expected a whole number"),
    ({"controller": {"kind": "bstsmc", "k1": -1.0}}, "controller.k1: must be greater than 0"),  # one line, not two
    ({"controller": {"kind": "bstsmc", "k1": [1.0, 2.0, 3.0]}}, "controller.k1: too few values (no item 3)"),
    ({"name": "../../escape"}, "name: '../../escape' cannot name an output folder"),
    ({"name": ""}, "cannot name an output folder"),
    ({"name": "a\nb"}, "cannot name an output folder"),  # a newline made a folder "a<newline>b"
    ({"sensing": {"delay": 10 ** 9}}, "sensing.delay: 1000000000 samples is longer than the run"),
])
def test_promise_refused_before_work_values_of_the_wrong_type_or_beyond_the_run(tmp_path, capsys, changes, named):
    import tomli_w

    path = _scenario(tmp_path)
    data = tomllib.loads(path.read_text())
    data.update(changes)  # (``name`` too, which _scenario takes as the file's name)
    path.write_text(tomli_w.dumps(data))
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert named in line and not (tmp_path / "o").exists()


def test_promise_one_line_argument_errors_and_a_law_that_is_not_one(tmp_path):
    for argv, named in ((["campaign", "x", "--runs", "abc"], "argument --runs: invalid int value"),
                        ([], "the following arguments are required"), (["frobnicate"], "invalid choice")):
        out = subprocess.run([sys.executable, "-m", "tiltquad", *argv], capture_output=True, text=True, timeout=120)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], lines
    (tmp_path / "plain.py").write_text("def law(*args):\n    return 0\n")
    path = _scenario(tmp_path, controller={"kind": "compiled", "law": "plain.py:law"})
    out = subprocess.run([sys.executable, "-m", "tiltquad", "run", str(path), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=300)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and str(path) in lines[0], lines
    assert "is not a compiled law of this kind" in lines[0] and len(lines[0]) < 300, lines


def test_promise_refused_not_internal_a_full_standard_output():
    with open("/dev/full", "w") as full:
        out = subprocess.run([sys.executable, "-m", "tiltquad", "scenario", "show", "paper-tracking"], stdout=full,
                             stderr=subprocess.PIPE, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 3 and len(lines) == 1 and "No space left on device" in lines[0], lines
    assert "internal error" not in lines[0]


def test_promise_refused_not_internal_absurd_jobs_long_paths_and_folders_where_files_go(tmp_path, capsys):
    camp, base = _campaign(tmp_path, runs=2)
    assert "--jobs: must be in 1 .. 1024" in refused(capsys, "reproduce", "--out", tmp_path / "r", "--jobs", str(10**30))
    line = refused(capsys, "run", base, "--out", tmp_path / ("d" * 5000))
    assert "--out: " in line and "File name too long" in line
    for name, make in ((".lock", "mkdir"), ("rows.jsonl", "mkdir"), ("runs.parquet", "mkdir")):
        out = tmp_path / f"camp-{name}"
        getattr(out / name, make)(parents=True)
        line = refused(capsys, "campaign", camp, "--out", out, "--jobs", "1")
        assert f"{out / name} is a folder where the campaign keeps a file" in line
    bench = tmp_path / "foreign"
    bench.mkdir()
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"controller": ["bc"], "score": [1.0]}), bench / "runs.parquet")
    assert "is not a campaign table (no run_id, status column)" in refused(capsys, "campaign-report", bench)


def test_promise_refused_not_internal_results_animate_cannot_draw(tmp_path, capsys):
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.sim import SimResult, load_result
    from tiltquad.sim.store import save

    run = run_scenario(scenarios.load("paper-stabilization").with_changes(duration=0.05))
    bare = tmp_path / "bare.parquet"
    save(bare, {"t": run.t}, "ok", "m", {})
    assert "holds no xi, xi_e" in refused(capsys, "animate", bare, "--out", tmp_path / "a.gif")
    signals = {k: v.copy() for k, v in run.signals.items()}
    signals["xi"][20:] = np.nan
    broken = tmp_path / "nan.parquet"
    SimResult("diverged", "m", signals, {}).save_parquet(broken)
    line = refused(capsys, "animate", broken, "--out", tmp_path / "b.gif")
    assert "not finite from t = 0.02 s (sample 20)" in line and "--end 0.019" in line
    assert "xi_x, xi_y, xi_z" in line, line  # the columns named (issue 37: an inf in one column said none)
    signals["xi"][20:] = 0.0
    signals["xi_e"][30, 1] = np.inf
    SimResult("ok", "m", signals, {}).save_parquet(broken)
    line = refused(capsys, "animate", broken, "--out", tmp_path / "b.gif")
    assert ": xi_e_y not finite from t = 0.03 s" in line, line
    odd = tmp_path / "odd.parquet"
    save(odd, run.signals, "ok", "m", ["a", "list"])
    with pytest.raises(ValueError, match="odd.parquet: not a tiltquad result"):
        load_result(odd)


@pytest.mark.parametrize("top, named", [
    ({"robot": {"actuators": {"motor_time_constant": 2e-4}}},
     "robot.actuators.motor_time_constant: 0.0002 s is too short for the plant's step of 0.001 s"),
    ({"plant": {"actuators": {"servo_time_constant": 1e-4}}}, "set integrator.substeps >= 6"),
    ({"wind": {"kind": "dryden", "dt": 1e-9}}, "wind.dt: must be greater than or equal to 0.0001"),
    ({"wind": {"kind": "dryden", "min_speed": 1e-300}}, "wind.min_speed: must be greater than or equal to 0.1"),
    ({"name": "n" * 300}, "name: 300 bytes is too long to name an output folder"),
    ({"ground": {"enabled": 1}}, "ground.enabled: must be a valid boolean"),
])
def test_promise_refused_before_work_what_made_the_integrator_diverge_hang_or_misname(tmp_path, capsys, top, named):
    """The adversarial rerun: a lag shorter than the step diverged the integrator (not the vehicle), a
    gust grid of 1e-9 s hung, a floor of 1e-300 m/s was an internal error, a 300-character name was
    refused as an --out problem, a number was read as a boolean."""
    import tomli_w

    top = dict(top)
    run_name = top.pop("name", None)  # (the helper's own parameter is the file's name)
    path = _scenario(tmp_path, **top)
    if run_name is not None:
        path.write_text(tomli_w.dumps(dict(tomllib.loads(path.read_text()), name=run_name)))
    assert named in refused(capsys, "run", path, "--out", tmp_path / "o")


def test_promise_refused_in_one_line_a_grid_value_of_neither_kind(tmp_path, capsys):
    camp = tmp_path / "camp.toml"
    camp.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\nseed = 1\n\n[[vary]]\n'
                    'field = "robot.body.mass"\nvalues = [{ a = 1 }]\n')
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert line.endswith("vary.0.values.0: must be a valid number or a valid string"), line


def test_promise_refused_before_work_a_campaign_report_into_a_folder_it_cannot_write(tmp_path, capsys):
    from tiltquad.campaign import load_campaign, run_campaign

    if os.geteuid() == 0:  # root writes anywhere: a read-only folder is simulated by a file in the way
        camp, _ = _campaign(tmp_path, runs=2)
        run_campaign(load_campaign(camp), tmp_path / "o", jobs=1, progress=False)
        (tmp_path / "o" / "campaign-figures").write_text("not a folder")
        code = main(["campaign-report", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "is a file where the report keeps its campaign-figures folder" in err[0], err
        return
    camp, _ = _campaign(tmp_path, runs=2)
    run_campaign(load_campaign(camp), tmp_path / "o", jobs=1, progress=False)
    (tmp_path / "o").chmod(0o555)
    try:
        assert "campaign-report: cannot write in" in refused(capsys, "campaign-report", tmp_path / "o")
    finally:
        (tmp_path / "o").chmod(0o755)


def test_promise_refused_not_internal_api_arguments_of_the_wrong_type_are_named():
    """The adversarial rerun's A006-A008, A052, A053, A063-A065: an AttributeError from deep inside
    named neither the argument nor what it needs."""
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.control import BacksteppingController
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.scenarios.measures import measure_run
    from tiltquad.model.reference import Setpoint
    from tiltquad.model.robot import Robot
    from tiltquad.sim import Plant, simulate

    sc = scenarios.load("paper-stabilization").with_changes(duration=0.01)
    for kwargs, named in (({"rng": "seed"}, "rng: need a numpy.random.Generator or None, got str"),
                          ({"controller": "bc"}, "controller: need a tiltquad.control.Controller or None, got str"),
                          ({"reference": 5}, "reference: need a ReferenceTable or None, got int")):
        with pytest.raises(TypeError, match=named):
            run_scenario(sc, **kwargs)
    result = run_scenario(sc)
    with pytest.raises(TypeError, match="result: need a tiltquad.sim.SimResult, got str"):
        measure_run(sc, "not a result")
    with pytest.raises(TypeError, match="scenario: need a tiltquad.config.Scenario, got NoneType"):
        measure_run(None, result)
    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    args = {"xi0": xi0, "duration": 0.01, "sample_time": 1e-3}
    with pytest.raises(TypeError, match="controller: need a tiltquad.control.Controller"):
        simulate(Plant(r), "bc", Setpoint(xi0), **args)
    with pytest.raises(TypeError, match="reference: need a tiltquad.model.reference.JointReference"):
        simulate(Plant(r), BacksteppingController(Dynamics(r)), None, **args)
    with pytest.raises(TypeError, match="wind: need a tiltquad.wind.WindModel"):
        Plant(r, wind="sinusoid")
