"""The benchmark's runs: controllers x tasks x tiers x seeds, each a validated scenario and its row.

Run ids enumerate ``(controller, task, tier, seed index)`` in that order (the seed index
fastest). Run ``i`` of a task draws the same values (and the same turbulence and sensor noise)
for every controller and tier: controllers are compared on the same gusts, walls and payloads.
"""

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..config import files_named, resolve_paths, scenario_from_dict, thaw
from ..core.errors import ConfigError
from ..core.status import ROW_STATUSES
from .suite import MAX_SEED_INDEX, MAX_SEEDS, load_suite
from .judging import Outcome
from .tasks import judge_run

#: Keys a controller file may hold.
CONTROLLER_FILE_KEYS = ("name", "description", "controller", "force_control")


@dataclass(frozen=True)
class ControllerEntry:
    """A controller to score: its ``name`` (the table's row), its ``[controller]`` section, its
    ``[force_control]`` table for the contact tasks (None: the task's default hybrid loop), what the user
    gave (``source``) and, for a Python controller of the API, ``factory(model) -> Controller`` (a
    module-level callable, so worker processes can receive it) and a ``kind`` it is built beside."""

    name: str
    controller: dict
    force_control: Optional[dict] = None
    source: str = ""
    factory: Optional[Callable] = field(default=None, compare=False)

    @classmethod
    def python(cls, name, factory, force_control=None):
        """A Python controller (any :class:`tiltquad.control.Controller`): ``factory(model)`` builds it for a
        run's robot model (:class:`tiltquad.model.dynamics.Dynamics`). Runs on the Python path (about 70x slower)
        unless the controller is compiled."""
        return cls(name=name, controller={"kind": "bc"}, force_control=force_control, source=f"python:{name}",
                   factory=factory)


def _option_value(text):
    """A ``key=value`` option's value: a TOML literal (number, boolean, list, quoted string) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _split_options(text):
    """``key=value`` options split at the commas outside brackets and quotes (a gain of 8 values,
    ``k1=[1, 2, 3, 4, 5, 6, 7, 8]``, is one option)."""
    items, depth, quote, start = [], 0, None, 0
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth = max(0, depth - 1)
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return [item.strip() for item in items if item.strip()]


def check_name(name, where):
    """A controller's name as the tables show it: text without control characters (a line break splits a
    table's row and a terminal's line), at most :data:`MAX_NAME` characters; :class:`ConfigError` naming ``where``."""
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{where}: a controller's name must be non-empty text")
    if _has_control(name):
        raise ConfigError(f"{where}: a controller's name cannot hold a control character (a line break, a tab): "
                          f"{name!r}")
    if len(name) > MAX_NAME:
        raise ConfigError(f"{where}: a controller's name is at most {MAX_NAME} characters, got {len(name)}")
    return name


def _has_control(text):
    """Whether ``text`` holds a control character (a line break, a tab, a NUL, DEL)."""
    return any(ord(ch) < 32 or ord(ch) == 127 for ch in text)


#: The longest controller name (a table's row label).
MAX_NAME = 200


def parse_controller(text):
    """A :class:`ControllerEntry` from a command line's ``--controller``: a built-in kind or a named variant
    with options (``bstsmc:anti_windup=conditioned,k1=6``), or a TOML file with ``[controller]`` (and
    ``[force_control]``) tables: a controller file, or a whole scenario file whose other sections the
    benchmark does not use. :class:`ConfigError` names it and the reason."""
    from ..control import CONTROLLERS
    from ..core.variants import VARIANTS, section

    if isinstance(text, ControllerEntry):
        check_name(text.name, f"controller {text.name!r}")
        if text.factory is not None and not callable(text.factory):  # else every run an 'error', exit 0
            raise ConfigError(f"controller {text.name!r}: factory: must be callable (factory(model) builds the "
                              f"controller), got {type(text.factory).__name__}")
        return text
    if not isinstance(text, (str, Path)):
        raise ConfigError(f"controllers: each is a --controller string, a controller file's path or a ControllerEntry, "
                          f"got {type(text).__name__}")
    text = str(text).strip()
    if _has_control(text):  # refused before the path checks (a NUL would make them raise)
        check_name(text, "--controller")
    if text.endswith(".toml") or _is_file(text):
        from ..config import read_toml

        path = Path(text)
        if not _is_file(text):
            raise ConfigError(f"--controller {text}: no such controller file")
        data = read_toml(path, "controller")
        unknown = sorted(set(data) - set(CONTROLLER_FILE_KEYS))
        if unknown:
            # a whole scenario file: valid as one, its [controller] and [force_control] are what is scored
            from .. import scenarios

            try:
                scenarios.load(path)
            except ConfigError as exc:
                raise ConfigError(f"{text}: neither a controller file ({unknown[0]}: unknown key; it holds "
                                  f"{', '.join(CONTROLLER_FILE_KEYS)}) nor a valid scenario file "
                                  f"({str(exc).splitlines()[0]})") from None
            data = {k: data[k] for k in CONTROLLER_FILE_KEYS if k in data}
            if (data.get("force_control") or {}).get("kind", "none") == "none":
                data.pop("force_control", None)  # a scenario without a force loop: the task's default one
        if not isinstance(data.get("controller"), dict):
            raise ConfigError(f"{text}: controller: missing (a [controller] table, as in a scenario file)")
        data = resolve_paths(data, path.resolve().parent)  # a compiled law's file, beside the controller file
        fc = data.get("force_control")
        if fc is not None and not isinstance(fc, dict):
            raise ConfigError(f"{text}: force_control: must be a table")
        name = data.get("name") or path.stem
        if not isinstance(name, str):
            raise ConfigError(f"{text}: name: must be text")
        check_name(name, f"{text}: name")
        return ControllerEntry(name=name, controller=dict(data["controller"]),
                               force_control=dict(fc) if fc else None, source=text)
    check_name(text, "--controller")
    name, _, options = text.partition(":")
    name = name.strip()
    if name in VARIANTS:
        controller = section(name)
    elif name in CONTROLLERS.names():
        controller = {"kind": name}
    else:
        raise ConfigError(f"--controller {text!r}: unknown controller {name!r}; expected one of "
                          f"{sorted(set(CONTROLLERS.names()) | set(VARIANTS))} (with options 'kind:key=value,...') "
                          "or a controller .toml file")
    given = set()
    for item in _split_options(options):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ConfigError(f"--controller {text!r}: option {item!r} is not key=value")
        if key in given:  # the last would win without a word
            raise ConfigError(f"--controller {text!r}: {key}: given twice")
        given.add(key)
        controller[key] = _option_value(value.strip())
    return ControllerEntry(name=text, controller=controller, source=text)


def _is_file(text):
    """Whether ``text`` names a file (False for a name too long to be a path, which ``Path.is_file`` raises for)."""
    try:
        return Path(text).is_file()
    except OSError:
        return False


def _file_digest(entry):
    """A hash of the files a controller reads: a compiled law's module and the modules of its folder it
    imports (the campaign's one hash: :func:`tiltquad.config.files_digest`)."""
    from ..config import files_digest

    paths = [path for _, _, path in files_named({"controller": entry.controller})]
    return files_digest(paths, hashlib.sha256(), f"--controller {entry.source or entry.name}").hexdigest()


def _names(chosen, known, flag, version):
    """The tasks or tiers chosen (None or empty: all the suite's, in its order); one name alone is a list of one."""
    if not chosen:
        return list(known)
    if isinstance(chosen, str):
        chosen = [chosen]
    if not isinstance(chosen, (list, tuple)) or not all(isinstance(n, str) for n in chosen):
        raise ConfigError(f"{flag}: a list of names, got {chosen!r}")
    for name in chosen:
        if name not in known:
            raise ConfigError(f"{flag}: unknown {flag[2:]} {name!r} in suite {version}; expected one of "
                              f"{', '.join(known)}")
    if len(set(chosen)) != len(chosen):
        raise ConfigError(f"{flag}: a {flag[2:]} is given twice")
    return list(chosen)


class BenchmarkPlan:
    """Every run of a benchmark: which controller, task, tier and seed, its scenario and its row.

    Parameters
    ----------
    controllers : list of str or ControllerEntry
        What :func:`parse_controller` reads (two of one name are refused).
    suite : str or Suite
        A shipped suite's name ('v1') or a suite file (or a loaded :class:`~tiltquad.benchmark.suite.Suite`).
    tasks, tiers : list of str, optional
        A subset of the suite's (default: all, in the suite's order).
    seeds : int, optional
        Runs per task and tier (default: the suite's).
    seed_start : int
        The first seed index (0: the scored seeds; tune on others, e.g. 1000 and up).
    """

    def __init__(self, controllers, suite="v1", tasks=None, tiers=None, seeds=None, seed_start=0):
        from ..core.numbers import whole_argument
        from .suite import Suite

        if not isinstance(suite, (Suite, str, Path)):
            raise ConfigError(f"suite: a shipped suite's name, a suite file's path or a Suite, got {type(suite).__name__}")
        self.suite = suite if isinstance(suite, Suite) else load_suite(suite)
        s = self.suite
        if isinstance(controllers, (str, Path, ControllerEntry)):  # one controller, not its characters
            controllers = [controllers]
        if not isinstance(controllers, (list, tuple)):
            raise ConfigError(f"controllers: a list of --controller strings or ControllerEntry, got "
                              f"{type(controllers).__name__}")
        if not controllers:
            raise ConfigError("--controller: give at least one controller to score")
        self.controllers = [parse_controller(c) for c in controllers]
        names = [c.name for c in self.controllers]
        for n in names:
            if names.count(n) > 1:
                raise ConfigError(f"--controller: {n!r} is given twice")
        self.tasks = _names(tasks, s.tasks, "--task", s.version)
        self.tiers = _names(tiers, s.tiers, "--tier", s.version)
        self.seeds = s.seeds if seeds is None else whole_argument(seeds, "seeds (--seeds)", 1, MAX_SEEDS)
        self.seed_start = whole_argument(seed_start, "seed_start (--seed-start)", 0, MAX_SEED_INDEX)
        if self.seed_start + self.seeds - 1 > MAX_SEED_INDEX:  # the last seed index, as --rerun takes it
            raise ConfigError(f"--seed-start: {self.seed_start} with {self.seeds} seeds runs past the last seed "
                              f"index, {MAX_SEED_INDEX}")
        self.origin = None
        self.keep_series = ()
        self.name = f"benchmark {s.version}"
        self._draws = {}
        # every controller under every task and tier is validated now: a bad option is refused before any run
        from ..config import check_files

        for c in range(len(self.controllers)):
            for k in range(len(self.tasks)):
                for r in range(len(self.tiers)):
                    self.scenario_of(self.run_id(c, k, r, 0))
            # a compiled law that does not import or compile is refused now, not as every run an 'error'
            check_files(self.scenario_of(self.run_id(c, 0, 0, 0)), f"--controller {self.controllers[c].source}")

    def check_sendable(self):
        """Refuse (:class:`ConfigError`) a Python controller whose factory cannot be sent to worker processes
        (a lambda, a closure): asked before runs on worker processes or Dask, not for ``jobs=1``."""
        import pickle

        for entry in self.controllers:
            if entry.factory is not None:
                try:
                    pickle.dumps(entry.factory)
                except Exception as exc:
                    raise ConfigError(f"controller {entry.name!r}: its factory cannot be sent to worker processes "
                                      f"({type(exc).__name__}: {exc}); define it at a module's top level, or run "
                                      "with jobs=1") from None

    # --- indices -----------------------------------------------------------------------------------

    @property
    def n_runs(self):
        return len(self.controllers) * len(self.tasks) * len(self.tiers) * self.seeds

    def run_id(self, c, k, r, i):
        return ((c * len(self.tasks) + k) * len(self.tiers) + r) * self.seeds + i

    def indices(self, run_id):
        """``(controller, task, tier, seed offset)`` indices of a run id."""
        if not 0 <= run_id < self.n_runs:
            raise ConfigError(f"run id {run_id} is not in 0 .. {self.n_runs - 1}")
        rest, i = divmod(run_id, self.seeds)
        rest, r = divmod(rest, len(self.tiers))
        c, k = divmod(rest, len(self.tasks))
        return c, k, r, i

    def find(self, controller, task, tier, seed_index):
        """The run id of a controller name, task, tier and seed index (:class:`ConfigError` if not in the plan)."""
        names = [e.name for e in self.controllers]
        for what, value, known in (("controller", controller, names), ("task", task, self.tasks),
                                   ("tier", tier, self.tiers)):
            if value not in known:
                raise ConfigError(f"--rerun: unknown {what} {value!r}; expected one of {', '.join(known)}")
        i = int(seed_index) - self.seed_start
        if not 0 <= i < self.seeds:
            raise ConfigError(f"--rerun: seed index {seed_index} is not in {self.seed_start} .. "
                              f"{self.seed_start + self.seeds - 1}")
        return self.run_id(names.index(controller), self.tasks.index(task), self.tiers.index(tier), i)

    # --- scenarios ---------------------------------------------------------------------------------

    def draws(self, task, seed_index):
        """The task's random values of seed index ``seed_index`` (the same for every controller and tier)."""
        key = (task, seed_index)
        if key not in self._draws:
            t = self.suite.tasks[task]
            draw_seed, _ = self.suite.seed_of(task, seed_index)
            if len(self._draws) > 4096:
                self._draws.clear()
            self._draws[key] = t.kind.draw(t.config, np.random.default_rng(draw_seed))
        return self._draws[key]

    def labels(self, run_id):
        c, k, r, i = self.indices(run_id)
        task, index = self.tasks[k], self.seed_start + i
        return {"controller": self.controllers[c].name, "task": task, "tier": self.tiers[r], "seed_index": index,
                "seed": self.suite.seed_of(task, index)[1],
                **{f"tier:{path}": v for path, v in self.suite.tier_draws(self.tiers[r], task, index).items()}}

    def scenario_of(self, run_id):
        """The validated scenario of a run (its ``seed`` the run's simulation seed: ``tiltquad run`` of the
        scenario written out re-runs it exactly)."""
        c, k, r, i = self.indices(run_id)
        entry, task_name, tier_name = self.controllers[c], self.tasks[k], self.tiers[r]
        task, tier = self.suite.tasks[task_name], self.suite.tiers[tier_name]
        index = self.seed_start + i
        draws = self.draws(task_name, index)
        # the tier first (its drawn factors with it); the controller next; the draws, then the tier's wind, last
        data = thaw(task.scenario_data(tier, tier_draws=self.suite.tier_draws(tier_name, task_name, index)))
        data["controller"] = dict(entry.controller)
        if entry.force_control is not None and (data.get("force_control") or {}).get("kind", "none") != "none":
            data["force_control"] = {**data["force_control"], **entry.force_control}
        task.kind.apply(task.config, data, draws)
        task.finish(tier, data)
        data["name"] = f"{task_name}-{tier_name}-{index}"
        data["seed"] = self.suite.seed_of(task_name, index)[1]
        where = f"--controller {entry.source or entry.name} on task {task_name}, tier {tier_name}"
        return scenario_from_dict(data, where)

    # --- what run_campaign reads ---------------------------------------------------------------------

    def identity(self):
        """What a results folder records (it refuses to mix two benchmarks): the suite's text, the runs
        chosen and each controller's resolved sections; ``base_hash`` (the campaign's key for it) a hash of
        the files the controllers read (:func:`_file_digest`) and of tiltquad's own code, so that a resume after
        an edit to either is refused as "changed since", as a campaign's is."""
        from ..config import files as config_files

        files = hashlib.sha256()
        for e in self.controllers:
            files.update(_file_digest(e).encode())
        files.update(config_files.code_digest().encode())  # and the code that runs them
        return {"benchmark": self.suite.version,
                "suite_sha256": hashlib.sha256(self.suite.text.encode()).hexdigest(),
                "tasks": self.tasks, "tiers": self.tiers, "seeds": self.seeds, "seed_start": self.seed_start,
                "controllers": [{"name": e.name, "controller": e.controller, "force_control": e.force_control,
                                 "python": e.factory is not None} for e in self.controllers],
                "base_hash": files.hexdigest()}

    def task(self, run_id, series_dir=None):
        c, k, r, i = self.indices(run_id)
        task_name = self.tasks[k]
        return (run_id, self.labels(run_id), self.scenario_of(run_id), self.suite.tasks[task_name].config,
                self.draws(task_name, self.seed_start + i), self.controllers[c].factory)

    @staticmethod
    def row_function(task):
        return benchmark_row(task)

    #: What the benchmark writes into its folder besides the campaign's files, checked before the first run.
    output_files = ("summary.json", "benchmark.html", "benchmark.md", "benchmark-figures/success.png",
                    "benchmark-figures/scores.png")
    output_folders = ("benchmark-figures",)

    #: A row's keys of these prefixes are exactly those :meth:`expected_row` names (the task's draws, the
    #: tier's drawn factors).
    row_prefixes = ("draw:", "tier:")

    def expected_row(self, run_id):
        """What a logged row of run ``run_id`` holds if this benchmark wrote it (the runner's one check,
        :func:`tiltquad.campaign.rows.accepts_row`): its controller, task, tier, seed index and seed and
        the task's draws; None for a run id this benchmark does not have."""
        if not isinstance(run_id, int) or not 0 <= run_id < self.n_runs:
            return None
        c, k, r, i = self.indices(run_id)
        return {**self.labels(run_id),
                **{f"draw:{key}": v for key, v in self.draws(self.tasks[k], self.seed_start + i).items()}}

    #: The columns every benchmark row holds and what each may be: a row edited into anything else (an
    #: outcome no run has, a score that is not a number) is set aside and its run done again.
    row_columns = {"outcome": lambda v: v in {str(o) for o in Outcome},
                   "status": lambda v: v in ROW_STATUSES,
                   "message": lambda v: isinstance(v, str),
                   "reasons": lambda v: isinstance(v, str),
                   "score": lambda v: v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)
                                                    and np.isfinite(v))}

    #: RunsPlan's None: a benchmark does not check its runs one by one before the first, as a campaign does
    #: (its controllers and their files are checked when the plan is made).
    checked = None

    @staticmethod
    def not_ok(row):
        return row["outcome"] != str(Outcome.PASS)

    def rerun_command(self, row, out="DIR/rerun"):
        """The command that re-runs one row alone (with its series), for a report."""
        entry = self.controllers[[e.name for e in self.controllers].index(row["controller"])]
        if entry.factory is not None:
            return f"tiltquad.benchmark.rerun(plan, {row['run_id']})  # a Python controller: from the API"
        ctrl = entry.source if entry.source else entry.name
        suite = "" if self.suite.source == f"{self.suite.version}.toml" else f" --suite {self.suite.source}"
        return (f"tiltquad benchmark{suite} --controller '{ctrl}' --rerun {row['task']}:{row['tier']}:{row['seed_index']} "
                f"--out {out}")


#: This process's tabulated references (the helix's IK is shared by every run of a robot).
_REFERENCES = None


def benchmark_row(task):
    """Simulate one benchmark run and judge it; returns its row (JSON values). Never raises for a run's failure."""
    return run_and_judge(task)[0]


def run_and_judge(task):
    """``(row, result)`` of one benchmark run (:func:`benchmark_row`; ``result`` None where it could not run)."""
    from ..scenarios.assemble import ReferenceCache, run_scenario
    from ..core.errors import interrupted

    global _REFERENCES
    if _REFERENCES is None:
        _REFERENCES = ReferenceCache()
    run_id, labels, scenario, config, draws, factory = task
    row = {"run_id": run_id, **labels, **{f"draw:{k}": v for k, v in draws.items()}}
    try:
        controller = None
        if factory is not None:
            from ..model.dynamics import Dynamics

            controller = factory(Dynamics(scenario.robot))
        result = run_scenario(scenario, reference=_REFERENCES.get(scenario), controller=controller)
    except Exception as exc:
        if interrupted(exc):
            raise KeyboardInterrupt from None
        row.update(outcome=str(Outcome.ERROR), status="error", message=f"{type(exc).__name__}: {exc}",
                   score=config.worst_score,
                   reasons="could not run")
        return row, None
    try:
        judged = judge_run(config, scenario, result, draws)
    except Exception as exc:  # a bug of ours in a judge: this row says so, the benchmark goes on
        if interrupted(exc):
            raise KeyboardInterrupt from None
        row.update(outcome=str(Outcome.ERROR), status=str(result.status), message=result.message,
                   score=config.worst_score,
                   reasons=f"internal error judging the run ({type(exc).__name__}: {exc}); please report it",
                   backend=result.meta.get("backend", ""))
        return row, result
    row.update(outcome=str(judged.outcome), status=str(result.status), message=result.message,
               score=None if judged.score is None else float(judged.score), reasons="; ".join(judged.reasons),
               backend=result.meta.get("backend", ""))
    for k, v in judged.measures.items():
        row[f"m:{k}"] = None if v is None or (isinstance(v, float) and not np.isfinite(v)) else v
    return row, result
