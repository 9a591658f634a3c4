"""``tiltquad tune``: Optuna searches a controller's gains for its benchmark result on tuning seeds, then the
tuned and the untuned controller are scored side by side on seeds the search never saw.

The objective of a trial (maximised) is the benchmark's own ranking rule (runs passed, ties by the relative
score), made one number, over its ``N`` tuning runs (tasks x tiers x tuning seeds)::

    value = (passed + 0.49 / (1 + r)) / N,   r = mean over cells of (median score / untuned median score)

so one more run passed outweighs any change of score, and among equal passes a lower ``r`` wins (every
task's score is an error: lower is better). A cell is a (task, tier); its medians are taken at the task's
``score_resolution``, as the benchmark's ranking takes them; ``r`` is 1 for the untuned controller, which is
always trial 0, and a cell without a scored run makes ``r`` infinite (the tie-break 0). A trial is pruned after
a block of its tuning seeds once it cannot win (:func:`hopeless`): even passing every run it has left, with the
best scores there are, it would fall below the best trial so far.

Determinism: a trial's parameters are a function of the study's seed and the trials finished before it
(the sampler is seeded afresh for each trial from the seed and that count), and a benchmark run's result is
its seed's on any executor, so the same study gives the same trials, resumed or not: a trial cut short
(Ctrl-C, SIGTERM, a kill) is marked failed and asked again with its parameters before any new one.
"""

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError
from .spec import SECTIONS

from .records import BEST_FILE, FILES, FOLDERS, RECORD_FILE, SCORE_DIR, STUDY_FILE, TRIALS_FILE, quiet_optuna, trial_rows

#: The most the score's tie-break is worth, as a share of one run's pass (below 1/2: never worth a run).
SCORE_WEIGHT = 0.49


#: The benchmark's flags, as a study file calls them (its errors are in the study's words).
_FLAG_FIELDS = {"--controller": "controller", "--task": "tasks", "--tier": "tiers", "--suite": "suite",
                "--seeds": "seeds", "--seed-start": "seed_start"}


@dataclass(frozen=True)
class Searched:
    """One searched field: its ``section`` and ``key``, range and the untuned controller's value."""

    path: str
    section: str
    key: str
    low: float
    high: float
    log: bool
    integer: bool
    untuned: float

    def distribution(self):
        import optuna

        if self.integer:
            return optuna.distributions.IntDistribution(int(self.low), int(self.high), log=self.log)
        return optuna.distributions.FloatDistribution(self.low, self.high, log=self.log)


class Tuning:
    """A study made ready: its spec, the untuned controller, the searched fields and the two seed sets, all
    checked before any run (:class:`ConfigError` naming the field otherwise)."""

    def __init__(self, spec, where=None):
        try:
            self._prepare(spec)
        except ConfigError as exc:  # in the study's words (its fields), naming its file
            text = str(exc).splitlines()[0]
            for flag, field in _FLAG_FIELDS.items():
                if text.startswith(flag):
                    text = field + text[len(flag):]
            raise ConfigError(f"{where}: {text}" if where else text) from None

    def _prepare(self, spec):
        from ..benchmark import BenchmarkPlan
        from ..benchmark.plan import check_name, parse_controller
        from ..benchmark.runner import _resolved
        from ..benchmark.suite import load_suite

        self.spec = spec
        self.suite = load_suite(spec.suite)
        base = parse_controller(spec.controller)
        self.base = base
        if base.factory is not None:
            raise ConfigError("controller: a Python controller's factory cannot be tuned here; give a kind or a file")
        self.name = check_name(spec.name or f"{base.name}-tuned", "name")
        if self.name == base.name:
            raise ConfigError(f"name: {self.name!r} is the untuned controller's name too; the score's tables show both")
        plan = BenchmarkPlan([base], suite=self.suite, tasks=list(spec.tasks) or None, tiers=list(spec.tiers) or None,
                             seeds=spec.seeds, seed_start=spec.seed_start)
        self.tasks, self.tiers = plan.tasks, plan.tiers
        self.resolution = {t: self.suite.tasks[t].config.score_resolution for t in self.tasks}
        self.score_seeds = spec.score_seeds or self.suite.seeds
        from ..benchmark.suite import MAX_SEED_INDEX

        if spec.score_seed_start + self.score_seeds - 1 > MAX_SEED_INDEX:
            raise ConfigError(f"score_seed_start: {spec.score_seed_start} with {self.score_seeds} seeds runs past the "
                              f"last seed index, {MAX_SEED_INDEX}")
        tune_end, score_end = spec.seed_start + spec.seeds - 1, spec.score_seed_start + self.score_seeds - 1
        if spec.seed_start <= score_end and spec.score_seed_start <= tune_end:
            raise ConfigError(f"seed_start: the tuning seeds {spec.seed_start}-{tune_end} overlap the scored seeds "
                              f"{spec.score_seed_start}-{score_end}; a score on seeds tuned on says nothing about "
                              f"others: tune on other seeds (e.g. seed_start = {max(1000, score_end + 1)})")
        identity = plan.identity()
        self.identity_hash, self.suite_sha256 = identity["base_hash"], identity["suite_sha256"]
        resolved = _resolved(plan, base)
        contact = "force_control" in resolved  # _resolved gives it where a task has a wall, and only there
        self.params = []
        for path, p in spec.params.items():
            section, _, key = path.partition(".")
            if section == "force_control" and not contact:
                raise ConfigError(f"params.{path}: none of the tasks ({', '.join(self.tasks)}) has a force loop; "
                                  "the field would change nothing")
            held = resolved.get(section) or {}
            if key not in held:
                raise ConfigError(f"params.{path}: the controller's [{section}] section has no field {key!r}; it has "
                                  f"{', '.join(sorted(held))}")
            value = held[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"params.{path}: the untuned value is {value!r}, not a number; set a number in "
                                  "the controller to tune it from there")
            if not p.low <= value <= p.high:
                raise ConfigError(f"params.{path}: the untuned value {value:g} is outside [{p.low:g}, {p.high:g}]; "
                                  "the range must hold it (trial 0 is the untuned controller)")
            if p.integer and value != int(value):
                raise ConfigError(f"params.{path}: the untuned value {value:g} is not a whole number")
            self.params.append(Searched(path, section, key, p.low, p.high, p.log, p.integer,
                                        int(value) if p.integer else float(value)))
        for end in ("low", "high"):  # each range's ends make valid controllers on every task and tier
            values = {q.path: getattr(q, end) for q in self.params}
            try:
                BenchmarkPlan([self.entry(values, "check")], suite=self.suite, tasks=self.tasks, tiers=self.tiers,
                              seeds=1, seed_start=spec.seed_start)
            except ConfigError as exc:
                raise ConfigError(f"params: at every field's {end} end the controller is refused: "
                                  f"{str(exc).splitlines()[0]}") from None

    def entry(self, values, name):
        """The controller entry with the searched fields set to ``values`` (path -> number)."""
        from ..benchmark.plan import ControllerEntry

        sections = {s: dict(getattr(self.base, s) or {}) for s in SECTIONS}
        for q in self.params:
            v = values[q.path]
            sections[q.section][q.key] = int(v) if q.integer else float(v)
        return ControllerEntry(name=name, controller=sections["controller"],
                               force_control=sections["force_control"] or None, source=self.base.source)

    def record(self):
        """What ``tune.json`` holds: the study (all but its trial count, which a resume may raise) and the hash of
        the files and code that run it."""
        spec = self.spec.model_dump(mode="json")
        spec.pop("trials")
        return {"tune": spec, "base_hash": self.identity_hash,
                "suite_sha256": self.suite_sha256,
                # the controller as its file says now: an edit to the file is a change, as one to the study is
                "controller": {"controller": self.base.controller, "force_control": self.base.force_control}}

    def blocks(self):
        """The tuning seeds as ``(start, count)`` blocks, one per pruning report."""
        spec = self.spec
        edges = np.linspace(0, spec.seeds, spec.steps + 1).round().astype(int)
        return [(spec.seed_start + int(a), int(b - a)) for a, b in zip(edges[:-1], edges[1:])]


def cell_medians(rows, resolution=None):
    """``"task:tier" -> median score`` (None where no run was scored), at each task's ``resolution`` (task ->
    its ``score_resolution``; :func:`tiltquad.benchmark.runner.score_level`)."""
    from ..benchmark.runner import score_level

    cells = {}
    for r in rows:
        cells.setdefault((r["task"], r["tier"]), []).append(r.get("score"))
    out = {}
    for (task, tier), scores in cells.items():
        v = [s for s in scores if s is not None]
        out[f"{task}:{tier}"] = score_level(float(np.median(v)), (resolution or {}).get(task)) if v else None
    return out


def objective(rows, untuned, resolution=None):
    """``(value, passed, r)`` of a trial's rows against the untuned controller's cell medians (see the module);
    ``resolution``: task -> its score resolution."""
    passed = sum(r["outcome"] == "pass" for r in rows)
    ratios = []
    for key, med in cell_medians(rows, resolution).items():
        ref = (untuned or {}).get(key)
        if ref is None or ref <= 0:
            continue  # the untuned controller scored no run there (or scored 0 with no resolution stated)
        ratios.append(np.inf if med is None else med / ref)
    ratio = float(np.mean(ratios)) if ratios else 1.0
    return (passed + SCORE_WEIGHT / (1.0 + ratio)) / len(rows), passed, ratio


def _sampler(spec, done):
    """The TPE sampler for the trial after ``done`` finished ones: seeded from the study's seed and ``done``."""
    import optuna

    seed = int(np.random.SeedSequence([spec.seed, done]).generate_state(1)[0])
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=spec.startup_trials, multivariate=True)


def _finished(study):
    from optuna.trial import TrialState

    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))


def _open_study(tuning, out, force_new):
    """The study in ``out`` (created, or resumed after checking that it is this one); a trial left running by
    a stopped process is marked failed and queued again with its parameters."""
    import optuna
    from optuna.trial import TrialState

    record = tuning.record()
    held_path = out / RECORD_FILE
    foreign = [name for name in ("campaign.json", "rows.jsonl", "runs.parquet") if (out / name).exists()]
    if foreign:  # a campaign's or a benchmark's folder: their files would stand beside the study's
        raise ConfigError(f"--out: {out} holds a campaign's or a benchmark's files ({', '.join(foreign)}); give the study "
                          "a folder of its own")
    if held_path.exists() or (out / STUDY_FILE).exists():
        try:
            held = json.loads(held_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            held = None
        if held != record:
            if not force_new:
                if not held_path.exists():
                    what = f"its {STUDY_FILE} has no {RECORD_FILE} beside it (tiltquad tune writes both): not this study's"
                elif held is None:
                    what = f"its {RECORD_FILE} cannot be read as the record tiltquad tune writes"
                elif held.get("tune") == record["tune"]:
                    what = "tiltquad's code, the suite or a file the controller reads changed since"
                else:
                    what = "it holds another study"
                raise ConfigError(f"--out: {out}: {what}; resuming would mix two studies: give a new folder, or "
                                  "--force-new to set the old one aside")
            stamp = time.strftime("%Y%m%d-%H%M%S")
            for name in FILES + FOLDERS:
                if (out / name).exists():
                    (out / name).rename(out / f"{name}.old-{stamp}")
    from ..core.folders import write_atomic

    try:
        storage = optuna.storages.RDBStorage(f"sqlite:///{(out / STUDY_FILE).resolve()}")
        study = optuna.create_study(study_name="tune", storage=storage, direction="maximize", load_if_exists=True,
                                    pruner=optuna.pruners.NopPruner())  # the rule is hopeless(), asked by the trial
        trials = study.get_trials(deepcopy=False)
    except Exception as exc:  # a file that is not Optuna's SQLite database (SQLAlchemy's errors, Optuna's own)
        from ..core.errors import interrupted

        if interrupted(exc):
            raise
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"--out: {out / STUDY_FILE}: not a tuning study's database ({first[:160]}); --force-new "
                          "sets it aside") from None
    write_atomic(held_path, lambda p: Path(p).write_text(json.dumps(record, indent=1)))
    for t in trials:
        if t.state == TrialState.RUNNING:  # we hold the folder: no other process runs it
            storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
            again = {"retry_of": t.number}
            if t.user_attrs.get("untuned"):  # trial 0 cut short: its retry is the untuned reference still
                again["untuned"] = True
            study.enqueue_trial(t.params, user_attrs=again)
    if not trials:
        study.enqueue_trial({q.path: q.untuned for q in tuning.params}, user_attrs={"untuned": True})
    return study


def _run_rows(runner, tuning, entry, start, count):
    """The benchmark rows of ``entry`` on tuning seeds ``start`` .. ``start + count - 1`` (every task and tier)."""
    from ..benchmark import BenchmarkPlan

    plan = BenchmarkPlan([entry], suite=tuning.suite, tasks=tuning.tasks, tiers=tuning.tiers, seeds=count,
                         seed_start=start)
    runner.submit_from((i, plan.row_function, (plan.task(i),)) for i in range(plan.n_runs))
    rows = dict(runner.results())
    return [rows[i] for i in sorted(rows)]


def hopeless(passed, done, total, best_value):
    """Whether a trial with ``passed`` of its first ``done`` runs (of ``total``) passed cannot beat ``best_value``
    even if every run left passes with the best scores there are (the tie-break at its most): the pruning rule. It never prunes a trial that
    could have won (a median rule pruned trials that had passed every run so far, for their scores)."""
    return (passed + (total - done) + SCORE_WEIGHT) / total < best_value


def untuned_medians(study):
    """The untuned controller's (trial 0's) cell medians, once it has finished."""
    for t in _finished(study):
        if t.user_attrs.get("untuned"):
            return t.user_attrs["cells"]
    return None


def _run_trial(study, tuning, runner, trial):
    """Run one trial's blocks, reporting after each; tells the study its value (or that it was pruned)."""
    import optuna

    values = {q.path: trial.params[q.path] for q in tuning.params}
    entry = tuning.entry(values, f"trial-{trial.number}")
    untuned = untuned_medians(study)
    best = _best(study)
    total = len(tuning.tasks) * len(tuning.tiers) * tuning.spec.seeds
    rows, began = [], time.perf_counter()
    for step, (start, count) in enumerate(tuning.blocks()):
        rows += _run_rows(runner, tuning, entry, start, count)
        value, passed, ratio = objective(rows, untuned or cell_medians(rows, tuning.resolution), tuning.resolution)
        trial.set_user_attr("passed", passed)
        trial.set_user_attr("runs", len(rows))
        trial.set_user_attr("ratio", ratio)
        trial.set_user_attr("seconds", time.perf_counter() - began)
        if step + 1 < len(tuning.blocks()):
            trial.report(value, step)
            if best is not None and hopeless(passed, len(rows), total, best.value):
                study.tell(trial, state=optuna.trial.TrialState.PRUNED)
                return
    trial.set_user_attr("cells", cell_medians(rows, tuning.resolution))
    study.tell(trial, value)


def tune(spec, out, jobs=None, progress=True, force_new=False, report=True):
    """Run (or resume) the study of ``spec`` into ``out`` and score its best trial; returns the summary
    (the best trial, its values and objective, the trials done, the score's summary). See the module for the
    objective. ``report`` False leaves out ``tune.html``/``.md`` and their figures (the score's report too)."""
    from ..campaign.runner import FolderLock
    from ..core.folders import check_places, prepare_dir
    from ..core.parallel import TaskRunner
    from ..core.progress import bar

    quiet_optuna()
    tuning = spec if isinstance(spec, Tuning) else Tuning(spec)
    spec = tuning.spec
    out = prepare_dir(out)
    check_places(out, FILES, FOLDERS, owner="study")
    with FolderLock(out, owner="tuning study"):
        study = _open_study(tuning, out, force_new)
        done = len(_finished(study))
        shown = bar(spec.trials, "tune", unit="trial", enabled=progress)
        shown.update(min(done, spec.trials))
        try:
            if done < spec.trials:
                if jobs != 1:
                    from ..scenarios.assemble import compile_loop

                    compile_loop()  # once here, not in every worker at once
                with TaskRunner(jobs=jobs) as runner:
                    while done < spec.trials:
                        study.sampler = _sampler(spec, done)
                        trial = study.ask({q.path: q.distribution() for q in tuning.params})
                        _run_trial(study, tuning, runner, trial)
                        done += 1
                        shown.update(1)
                        best = _best(study)
                        if best is not None:
                            shown.set_postfix_str(f"best: trial {best.number}, {best.user_attrs['passed']}/"
                                                  f"{best.user_attrs['runs']} passed", refresh=False)
        finally:
            shown.close()
            _write_trials(study, tuning, out)  # what was done, however it ended
        best = _best(study)
        _write_best(tuning, best, out)
        summary = score(tuning, best, out, jobs=jobs, progress=progress, report=report)
        if report:
            from .report import write_tune_report

            write_tune_report(out, tuning, study, best, summary)
    return {"best_trial": best.number, "best_params": dict(best.params), "best_value": best.value,
            "trials": done, "score": summary}


def _best(study):
    """The finished trial of the highest value (the first of equals); None before any."""
    from optuna.trial import TrialState

    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    return max(complete, key=lambda t: (t.value, -t.number)) if complete else None


def best_values(tuning, best):
    return {q.path: best.params[q.path] for q in tuning.params}


def _write_best(tuning, best, out):
    """``best.toml``: the tuned controller as a controller file (``tiltquad benchmark --controller`` takes it)."""
    import tomli_w

    from ..core.folders import write_atomic

    entry = tuning.entry(best_values(tuning, best), tuning.name)
    values = ", ".join(f"{q.path} = {best.params[q.path]:.6g}" for q in tuning.params)
    data = {"name": tuning.name,
            "description": (f"{tuning.base.name} tuned by tiltquad tune: trial {best.number} of the study, "
                            f"{values}; on seeds {tuning.spec.seed_start}-"
                            f"{tuning.spec.seed_start + tuning.spec.seeds - 1} of suite {tuning.suite.version}"),
            "controller": entry.controller}
    if entry.force_control:
        data["force_control"] = entry.force_control
    write_atomic(out / BEST_FILE, lambda p: Path(p).write_text(tomli_w.dumps(data)))


def score(tuning, best, out, jobs=None, progress=True, report=True):
    """The untuned and the tuned controller on the scored seeds: a benchmark into ``out/score`` (resumable);
    returns its summary. A study continued with more trials may find another best: the score of the one before
    is set aside there (``*.old-TIME``), not mixed with the new one's."""
    from ..benchmark import run as run_benchmark

    tuned = tuning.entry(best_values(tuning, best), tuning.name)
    return run_benchmark([tuning.base, tuned], out / SCORE_DIR, suite=tuning.suite, tasks=tuning.tasks,
                         tiers=tuning.tiers, seeds=tuning.score_seeds, seed_start=tuning.spec.score_seed_start,
                         jobs=jobs, progress=progress, force_new=True, report=report)


def _write_trials(study, tuning, out):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..core.folders import write_atomic

    rows = trial_rows(study, tuning)
    if rows:
        table = pa.Table.from_pylist(rows)
        write_atomic(out / TRIALS_FILE, lambda p: pq.write_table(table, p))
