"""The promise, refused before any work, for the output folders and the benchmark's and the study's inputs: an empty
``--out`` or scheduler, outputs in the way, controller options, seed bounds (test_promise_refused.py has the rest).

Each test's name says the promise it checks: ``test_promise_<promise>_<case>`` (tests/promises.py)."""

from promises import *  # noqa: F401,F403


@pytest.mark.parametrize("command", [["run", "paper-stabilization"], ["reproduce"], ["campaign", "bc-vs-bstsmc-wind"]])
def test_promise_refused_before_work_an_empty_out_is_not_the_default_folder(tmp_path, capsys, monkeypatch, command):
    """``--out ''`` ran into out/NAME, the folder of no --out, without a word."""
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, *command, "--out", "")
    assert "--out: must name a file or folder, got an empty string" in line
    assert not any(tmp_path.iterdir())


def test_promise_refused_in_one_line_a_field_left_out_says_so_in_our_words(tmp_path, capsys):
    """A required field left out read "Field required" (pydantic's words), beside "must be ..." everywhere else."""
    path = _scenario(tmp_path, controller={"kind": "compiled"})
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert path.name in line and line.endswith(": controller.law: must be given (it has no default)"), line


def test_promise_refused_not_internal_a_dryden_wind_faster_than_any_air(tmp_path, capsys):
    """The adversarial rerun: a Dryden mean wind of 1e200 m/s overflowed its norm and the filters' design
    (exit 3, "internal error"). An air speed component is now within +-1000 m/s, in a file and in the API."""
    from tiltquad.wind import DrydenWind

    path = _scenario(tmp_path, wind={"kind": "dryden", "mean": [1e200, 0.0, 0.0]})
    assert refused(capsys, "run", path, "--out", tmp_path / "o").endswith(
        "wind.mean.0: must be less than or equal to 1000")
    for key, value in (("mean", (0.0, -1e4, 0.0)), ("gust_peak", (float("nan"), 0.0, 0.0)), ("mean", (1.0, 2.0))):
        with pytest.raises(ValueError, match=f"wind.{key}: need 3 values within"):
            DrydenWind(**{key: value})
    assert DrydenWind(mean=(999.0, 0.0, 0.0)).speed == 999.0


@pytest.mark.parametrize("command", [["campaign", "bc-vs-bstsmc-wind"], ["benchmark", "--controller", "bc"]])
def test_promise_refused_before_work_an_empty_dask_scheduler_is_not_the_local_pool(tmp_path, capsys, monkeypatch,
                                                                                   command):
    """The adversarial rerun: ``--dask-scheduler ''`` ran the campaign on the local pool (exit 0)."""
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, *command, "--dask-scheduler", "", "--out", tmp_path / "o")
    assert "--dask-scheduler: must name a scheduler's address (tcp://host:port), got an empty string" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", ["summary.json", "benchmark.html", "benchmark.md", "benchmark-figures/scores.png"])
def test_promise_refused_before_work_a_benchmark_output_that_is_a_folder(tmp_path, capsys, name):
    """Issue 37: summary.json or benchmark.html being a folder was found only after every run."""
    out = tmp_path / "out"
    (out / name).mkdir(parents=True)
    line = refused(capsys, "benchmark", "--controller", "bc", "--task", "hover", "--tier", "ideal", "--seeds", "1",
                   "--out", out, "--quiet")
    assert f"{out / name} is a folder where the benchmark keeps a file" in line
    assert not (out / "rows.jsonl").exists()


def test_promise_refused_before_work_a_foreign_table_in_out_is_not_overwritten(tmp_path, capsys):
    """Issue 37: a runs.parquet that no campaign record vouches for was overwritten without a word."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.parquet").write_bytes(b"someone else's table")
    args = ["benchmark", "--controller", "bc", "--task", "hover", "--tier", "ideal", "--seeds", "1", "--out", out,
            "--quiet"]
    line = refused(capsys, *args)
    assert "holds runs.parquet but no campaign.json" in line and "--force-new" in line
    assert (out / "runs.parquet").read_bytes() == b"someone else's table" and not (out / "rows.jsonl").exists()
    assert main([str(a) for a in args + ["--force-new"]]) == 0
    kept = list(out.glob("runs.parquet.old-*"))
    assert len(kept) == 1 and kept[0].read_bytes() == b"someone else's table"


@pytest.mark.parametrize("option, named", [
    ("adrc:kp=[1, 1, 1, -1, 1, 1, 1, 1]", "controller.kp.3: must be greater than 0"),
    ("adrc:kp=[1, 1]", "controller.kp: too few values"),
    ("bc\nk1", "cannot hold a control character"),
])
def test_promise_refused_in_one_line_benchmark_controller_options_with_their_own_reason(tmp_path, capsys, option,
                                                                                        named):
    """Issue 37: a gain vector with one negative entry was refused as "must be 'auto'", its own reason lost;
    a controller name with a line break split benchmark.md's tables."""
    line = refused(capsys, "benchmark", "--controller", option, "--task", "hover", "--tier", "ideal", "--out",
                   tmp_path / "out")
    assert named in line and "must be 'auto'" not in line


def test_promise_refused_not_misreported_a_gain_vector_is_one_option_and_names_are_escaped(tmp_path):
    """Issue 37: an 8-value gain could not be given as a --controller option (its commas split it), though
    each option is a [controller] field; a '|' in a name broke benchmark.md's tables."""
    from tiltquad.benchmark import BenchmarkPlan, parse_controller
    from tiltquad.report.render import md_cell

    entry = parse_controller("bc:k1=[1, 2, 3, 4, 5, 6, 7, 8],k2=3")
    assert entry.controller == {"kind": "bc", "k1": [1, 2, 3, 4, 5, 6, 7, 8], "k2": 3}
    plan = BenchmarkPlan([entry], tasks=["hover"], tiers=["ideal"], seeds=1)
    assert list(plan.scenario_of(0).controller.k1) == [1, 2, 3, 4, 5, 6, 7, 8]
    assert md_cell("a|b\nc") == "a\\|b c"


def test_promise_refused_not_misreported_the_last_seed_index_is_one_bound(tmp_path, capsys):
    """Issue 37: --seed-start 1000000000 --seeds 2 flew seed index 1000000001, which --rerun then refused as
    past the last one. The last seed index is one bound for both."""
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.benchmark.suite import MAX_SEED_INDEX
    from tiltquad.core.errors import ConfigError

    with pytest.raises(ConfigError, match=f"runs past the last seed index, {MAX_SEED_INDEX}"):
        BenchmarkPlan(["bc"], tasks=["hover"], tiers=["ideal"], seeds=2, seed_start=MAX_SEED_INDEX)
    plan = BenchmarkPlan(["bc"], tasks=["hover"], tiers=["ideal"], seeds=2, seed_start=MAX_SEED_INDEX - 1)
    assert plan.labels(1)["seed_index"] == MAX_SEED_INDEX
    line = refused(capsys, "benchmark", "--controller", "bc", "--rerun", f"hover:ideal:{MAX_SEED_INDEX + 1}", "--out",
                   tmp_path / "r")
    assert f"past the last one, {MAX_SEED_INDEX}" in line


def test_promise_refused_not_misreported_a_lambda_factory_runs_with_one_job(tmp_path):
    """Issue 37: a lambda factory with jobs=1 was refused with a message that said "or run with jobs=1"."""
    from tiltquad.benchmark import ControllerEntry, run
    from tiltquad.control import BacksteppingController
    from tiltquad.core.errors import ConfigError

    entry = ControllerEntry.python("lam", lambda model: BacksteppingController(model))
    summary = run([entry], tmp_path / "one", tasks=["hover"], tiers=["ideal"], seeds=1, jobs=1, progress=False,
                  report=False)
    assert summary["cells"][0]["runs"] == 1
    with pytest.raises(ConfigError, match="cannot be sent to worker processes"):
        run([entry], tmp_path / "two", tasks=["hover"], tiers=["ideal"], seeds=1, jobs=2, progress=False)
    assert not (tmp_path / "two" / "rows.jsonl").exists()


@pytest.mark.parametrize("name, kind", [("report.html", "folder"), ("results.json", "folder"), ("figures", "file")])
def test_promise_refused_before_work_a_study_output_in_the_way(tmp_path, capsys, name, kind):
    """Issue 37 (every output path checked before the first run): reproduce found a folder where its report
    goes only after every run of the study."""
    out = tmp_path / "out"
    out.mkdir()
    (out / name).mkdir() if kind == "folder" else (out / name).write_text("")
    line = refused(capsys, "reproduce", "--out", out, "--quiet")
    assert str(out / name) in line and "the study keeps" in line
    assert not (out / "runs").exists()


def test_promise_refused_before_work_a_seed_past_64_bits_and_a_plant_field_by_its_path(tmp_path, capsys):
    """Issue 37 (the adversarial set's scen-seed-huge, scen-plant-mass-negative): seed = 2**70 was taken and
    run (TOML promises 64-bit integers; a Parquet seed column holds int64); a plant's bad mass was named
    'plant: body.mass', not by its path in the file."""
    line = refused(capsys, "run", _scenario(tmp_path, seed=2**70), "--out", tmp_path / "o")
    assert "seed: must be less than or equal to 9223372036854775807" in line
    line = refused(capsys, "run", _scenario(tmp_path, plant={"body": {"mass": -1.0}}), "--out", tmp_path / "o")
    assert "plant.body.mass: must be greater than 0" in line
    assert not (tmp_path / "o").exists()
