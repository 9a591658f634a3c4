"""``tiltquad tune``: its objective, its refusals before any work, a study end to end, and a study stopped
partway and resumed giving the trials of one that was not."""

import json
import tomllib

import pytest

pytest.importorskip("optuna")

from tiltquad.cli import main  # noqa: E402
from tiltquad.core.errors import ConfigError  # noqa: E402
from tiltquad.tune import Tuning, objective, read_spec, tune  # noqa: E402
from tiltquad.tune import search  # noqa: E402

#: The smallest study that exercises everything: BC's two gains on v1's hover under the hardware tier (a few runs
#: fail there), 2 tuning seeds in 2 pruning blocks, 1 scored seed.
SMALL = {"controller": "bc", "suite": "v1", "tasks": ["hover"], "tiers": ["hardware"], "seeds": 2, "steps": 2,
         "score_seeds": 1, "startup_trials": 2, "trials": 3,
         "params": {"controller.k1": {"low": 4.0, "high": 12.0}, "controller.k2": {"low": 1.0, "high": 4.0, "log": True}}}


def _row(task, tier, outcome, score):
    return {"task": task, "tier": tier, "outcome": outcome, "score": score}


def test_one_more_pass_outweighs_any_score():
    untuned = {"a:x": 1.0, "b:x": 2.0}
    # every run passed, the scores as bad as can count, against one failure with perfect scores
    all_pass = [_row("a", "x", "pass", 100.0), _row("b", "x", "pass", 100.0)]
    one_fail = [_row("a", "x", "pass", 0.0), _row("b", "x", "fail", 0.0)]
    assert objective(all_pass, untuned)[0] > objective(one_fail, untuned)[0]
    # among equal passes the lower scores win; the untuned controller's own rows have ratio 1
    same = [_row("a", "x", "pass", 1.0), _row("b", "x", "pass", 2.0)]
    better = [_row("a", "x", "pass", 0.5), _row("b", "x", "pass", 1.0)]
    assert objective(same, untuned)[2] == 1.0
    assert objective(better, untuned)[2] == pytest.approx(0.5)
    assert objective(better, untuned)[0] > objective(same, untuned)[0]
    # a cell with no scored run leaves no tie-break; one the untuned controller never scored is left out
    none = [_row("a", "x", "stopped", None), _row("c", "x", "pass", 5.0)]
    assert objective(none, untuned)[2] == float("inf") and objective(none, untuned)[0] == 0.5
    # medians are compared at the task's score resolution, as the benchmark's ranking compares them
    fine = [_row("a", "x", "pass", 0.0009), _row("b", "x", "pass", 2.0)]
    coarse = [_row("a", "x", "pass", 0.0004), _row("b", "x", "pass", 2.0)]
    res = {"a": 1e-3, "b": None}
    assert objective(fine, {"a:x": 1e-3, "b:x": 2.0}, res)[2] == objective(coarse, {"a:x": 1e-3, "b:x": 2.0}, res)[2] == 1.0
    # the value stays within one run's pass of the share passed
    for rows in (all_pass, one_fail, same, better, none):
        value, passed, _ = objective(rows, untuned)
        assert passed / len(rows) <= value < (passed + 0.5) / len(rows)


@pytest.mark.parametrize("change, words", [
    ({"seed_start": 0}, "overlap the scored seeds"),
    ({"score_seed_start": 1001, "score_seeds": 5}, "overlap the scored seeds"),
    ({"params": {"controller.k1": {"low": 10.0, "high": 12.0}}}, "outside [10, 12]"),
    ({"params": {"controller.k9": {"low": 1.0, "high": 2.0}}}, "has no field 'k9'"),
    ({"params": {"force_control.kv": {"low": 1.0, "high": 2.0}}}, "has a force loop"),
    ({"params": {"k1": {"low": 1.0, "high": 2.0}}}, "section.key"),
    ({"params": {"controller.k1": {"low": 2.0, "high": 1.0}}}, "low must be below high"),
    ({"params": {"controller.k1": {"low": 0.0, "high": 9.0, "log": True}}}, "log range needs low > 0"),
    ({"params": {}}, "at least one field"),
    ({"steps": 3}, "at least as many tuning seeds"),
    ({"name": "bc"}, "untuned controller's name"),
    ({"trials": 0}, "trials"),
    ({"color": 1}, "unknown key"),
    ({"trials": True}, "boolean"),
    ({"params": {"controller.k1": {"low": 4.0, "high": 12.0, "log": "yes"}}}, "valid boolean"),
    ({"score_seed_start": 10**9, "score_seeds": 2}, "score_seed_start: .* runs past the last seed index"),
    ({"score_seed_start": 10**9 - 5, "score_seeds": None}, "score_seed_start: .* runs past the last seed index"),
    ({"tasks": ["hovr"]}, "tasks: unknown task 'hovr'"),
])
def test_a_bad_study_is_refused_naming_the_field(change, words):
    pattern = words if ".*" in words else words.replace("[", r"\[").replace("(", r"\(")
    with pytest.raises(ConfigError, match=pattern):
        Tuning(read_spec(None, {**SMALL, **change}))


def test_refusals_from_the_command_line_are_one_line_and_exit_2(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text('controller = "bc"\nsuite = "v1"\ntasks = ["hover"]\n[params]\n"controller.k1" = { low = 4, high = 12 }\n')
    cases = [
        ([str(study), "--seed-start", "5", "--out", str(tmp_path / "a")], "overlap the scored seeds"),
        ([str(study), "--param", "controller.k2=1", "--out", str(tmp_path / "a")], "not section.key=LOW:HIGH"),
        ([str(study), "--param", "controller.k2=1:x", "--out", str(tmp_path / "a")], "is not a number"),
        (["--controller", "bc", "--out", str(tmp_path / "a")], "at least one field"),
        ([str(tmp_path / "missing.toml"), "--out", str(tmp_path / "a")], "missing.toml"),
        ([str(study)], "--out DIR is required"),
    ]
    excluding = tmp_path / "excluding.toml"
    excluding.write_text(study.read_text().replace("low = 4, high = 12", "low = 9, high = 12"))
    cases.append(([str(excluding), "--out", str(tmp_path / "a")], f"{excluding}: params.controller.k1: the untuned"))
    for argv, words in cases:
        assert main(["tune", *argv]) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], (argv, err)
    assert not (tmp_path / "a").exists()  # refused before the folder was made


def _finished(out):
    import optuna

    study = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / search.STUDY_FILE}")
    return [(t.number, t.state.name, t.params, t.value) for t in study.get_trials()
            if t.state.name in ("COMPLETE", "PRUNED")]


@pytest.mark.xdist_group("tune")
def test_a_study_end_to_end_and_resumed_after_a_stop(tmp_path, monkeypatch):
    spec = read_spec(None, SMALL)
    whole = tmp_path / "whole"
    result = tune(spec, whole, jobs=1, progress=False)
    for name in search.FILES:
        assert (whole / name).is_file(), name
    trials = _finished(whole)
    assert len(trials) == 3
    # trial 0 is the untuned controller
    assert trials[0][2] == {"controller.k1": 8.0, "controller.k2": 2.0}
    # best.toml is a controller file the benchmark takes, with the best trial's values
    best = tomllib.loads((whole / search.BEST_FILE).read_text())
    assert best["name"] == "bc-tuned" and best["controller"]["kind"] == "bc"
    assert best["controller"]["k1"] == pytest.approx(result["best_params"]["controller.k1"])
    from tiltquad.benchmark import BenchmarkPlan

    BenchmarkPlan([str(whole / search.BEST_FILE)], suite="v1", tasks=["hover"], seeds=1)
    # the report's sentence is the score's numbers
    summary = json.loads((whole / search.SCORE_DIR / "summary.json").read_text())
    passed = {r["controller"]: (r["passed"], r["runs"]) for r in summary["ranking"]}
    assert summary["seed_start"] == 0 and summary["seeds"] == 1
    text = (whole / "tune.md").read_text()
    p, n = passed["bc-tuned"]
    assert f"the tuned controller bc-tuned passed {p}/{n}" in text
    import pyarrow.parquet as pq

    assert pq.read_table(whole / search.TRIALS_FILE).num_rows == 3

    # the same study stopped in its first trial (the untuned one) and in its third (as Ctrl-C or a kill leaves
    # it), then resumed: the trials of the study that ran through
    real = search._run_trial
    for stop in (0, 2):
        cut = tmp_path / f"cut{stop}"

        def stop_there(study, tuning, runner, trial, stop=stop):
            if trial.number == stop:
                raise KeyboardInterrupt
            return real(study, tuning, runner, trial)

        monkeypatch.setattr(search, "_run_trial", stop_there)
        with pytest.raises(KeyboardInterrupt):
            tune(spec, cut, jobs=1, progress=False, report=False)
        table = pq.read_table(cut / search.TRIALS_FILE).to_pylist()
        assert len(table) == stop + 1 and table[-1]["state"] == "stopped"  # the trials so far are written
        monkeypatch.setattr(search, "_run_trial", real)
        tune(spec, cut, jobs=1, progress=False, report=False)
        resumed = _finished(cut)
        assert [(s, p, v) for _, s, p, v in resumed] == [(s, p, v) for _, s, p, v in trials], stop
        # the same tuned controller (its description names the trial, which a retry numbers one on)
        got, want = (tomllib.loads((d / search.BEST_FILE).read_text()) for d in (cut, whole))
        assert {k: v for k, v in got.items() if k != "description"} == {k: v for k, v in want.items()
                                                                           if k != "description"}

    # more trials continue it; another study into the same folder is refused
    more = read_spec(None, {**SMALL, "trials": 4})
    tune(more, cut, jobs=1, progress=False, report=False)
    assert len(_finished(cut)) == 4
    other = read_spec(None, {**SMALL, "seed": 7})
    with pytest.raises(ConfigError, match="another study"):
        tune(other, cut, jobs=1, progress=False)
    # a study and a benchmark do not share a folder, either way round
    from tiltquad.benchmark import run as run_benchmark

    with pytest.raises(ConfigError, match="holds a tuning study"):
        run_benchmark(["bc"], cut, tasks=["hover"], tiers=["ideal"], seeds=1, progress=False, report=False)
    with pytest.raises(ConfigError, match="a campaign's or a benchmark's files"):
        tune(spec, whole / search.SCORE_DIR, jobs=1, progress=False)
    # a study file is not a database: refused in one line, --force-new sets it aside
    (cut / search.STUDY_FILE).write_bytes(b"garbage")
    with pytest.raises(ConfigError, match="not a tuning study's database"):
        tune(more, cut, jobs=1, progress=False)


def test_an_edited_controller_file_is_a_changed_study(tmp_path):
    controller = tmp_path / "ctl.toml"
    controller.write_text('[controller]\nkind = "bc"\nk1 = 9.0\n')
    study = {**SMALL, "controller": str(controller), "trials": 1}
    out = tmp_path / "study"
    tune(read_spec(None, study), out, jobs=1, progress=False, report=False)
    controller.write_text('[controller]\nkind = "bc"\nk1 = 10.0\n')
    with pytest.raises(ConfigError, match="changed since"):
        tune(read_spec(None, {**study, "trials": 2}), out, jobs=1, progress=False)


def test_a_trial_is_pruned_only_when_it_cannot_win():
    # the best so far passed 69 of 70 with the untuned scores
    best = objective([_row("a", "x", "pass", 1.0)] * 69 + [_row("a", "x", "fail", 1.0)], {"a:x": 1.0})[0]
    assert not search.hopeless(14, 14, 70, best)  # every run so far passed
    assert not search.hopeless(13, 14, 70, best)  # one failure: it can still tie on passes and win on scores
    assert search.hopeless(12, 14, 70, best)  # two: even all the rest passing is one run short
    assert not search.hopeless(0, 0, 70, 1.0 + search.SCORE_WEIGHT / 70)  # nothing run: anything can win
