"""Expanding a campaign into runs: each run's seed, parameter values and scenario."""

import json
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from ..config import format_validation_error, get_field, parse_path, read_toml, resolve_paths, \
    scenario_from_dict, set_field, thaw
from ..core.errors import ConfigError
from ..core.status import ROW_STATUSES
from .spec import GridVary, NormalVary, ScaleVary, UniformVary, CampaignSpec


def _load_base(base, relative_to):
    from .. import scenarios

    path = Path(base)
    if not path.is_absolute() and relative_to is not None:
        path = Path(relative_to).parent / path
    if path.suffix == ".toml" and path.is_file():
        return scenarios.load(path)
    if base in scenarios.names():
        return scenarios.load(base)
    raise ConfigError(f"base: {base!r} is neither a scenario file nor a shipped scenario "
                      f"({', '.join(scenarios.names())})")


class RunSeeds(Sequence):
    """Run ``i``'s seed: the i-th child of ``numpy.random.SeedSequence(seed)`` (as ``spawn`` gives it),
    computed when asked, so a campaign of many runs holds no list of them."""

    def __init__(self, seed, n):
        self.seed, self.n = int(seed), int(n)

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        if not -self.n <= i < self.n:
            raise IndexError(i)
        child = np.random.SeedSequence(self.seed, spawn_key=(int(i) % self.n,))
        return int(child.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def _files_named(data):
    """The files a scenario mapping reads (a CSV wind, a compiled law's module file): config's one list."""
    from ..config import files_named

    return [path for _, _, path in files_named(data)]


def progress_line(label, total, every):
    """A callable ``say(done)`` printing ``label: done/total`` on stderr every ``every`` items (for long checks)."""
    import sys

    if total < every:
        return lambda done: None

    def say(done):
        if done % every == 0 or done == total:
            print(f"\r{label}: {done}/{total}", end="\n" if done == total else "", file=sys.stderr, flush=True)

    return say


@dataclass(frozen=True)
class RunPlan:
    """One run of a campaign: its id, seed and the values of the varied fields."""

    run_id: int
    seed: int
    params: dict


class CampaignPlan:
    """A validated campaign: the base scenario and every run's parameters (a
    :class:`~tiltquad.campaign.runner.RunsPlan`).

    Parameters
    ----------
    spec : CampaignSpec
    source : str, optional
        The file it came from (for messages and relative base paths).
    """

    #: A campaign writes the campaign's files only (a benchmark adds its own).
    output_files = ()
    output_folders = ()

    @staticmethod
    def not_ok(row):
        """A row that counts as failed in the progress and the summary: any status but ok."""
        return row["status"] != "ok"

    def __init__(self, spec, source=None, check=True):
        self.spec = spec
        self.declared_runs = spec.runs  # load_campaign sets the file's when --runs cuts it
        self.source = source
        self.origin = source
        self.base = _load_base(spec.base, source)
        self._base_dict = thaw(self.base.model_dump(mode="json"))
        for v in spec.vary:
            try:
                current = get_field(self._base_dict, parse_path(v.field))
            except (KeyError, IndexError, TypeError):
                raise ConfigError(f"vary: field {v.field!r} does not exist in the base scenario {spec.base!r}") from None
            if not isinstance(v, GridVary) and not isinstance(current, (int, float)):
                raise ConfigError(f"vary: field {v.field!r} is not a number; only grids can set it")
        grids = [v for v in spec.vary if isinstance(v, GridVary)]
        self._grid = list(product(*[v.values for v in grids])) if grids else [()]
        self._grid_fields = [v.field for v in grids]
        self.seeds = RunSeeds(spec.seed, spec.runs)
        #: How many of the first runs are checked (all, once :meth:`check_runs` ran).
        self.checked = 0
        if check:
            self.check_runs()

    def check_runs(self, start=0):
        """Validate the scenario of every run from ``start`` on (the schema and the preflight of
        :mod:`tiltquad.config.preflight`), and the files the grid names: a bad
        combination is refused before any run starts. A campaign folder records the runs checked for
        its campaign (:func:`~tiltquad.campaign.runner.runs_checked`), so a resume checks only new ones."""
        spec = self.spec
        say = progress_line(f"checking the {spec.runs - start} runs of {spec.name}", spec.runs - start, every=20000)
        from ..config import preflight

        for i in range(start, spec.runs):
            preflight(self.scenario_of(i), f"{self.source or spec.name} run {i}")
            say(i + 1 - start)
        self._check_grid_files()
        self.checked = spec.runs

    def _check_grid_files(self):
        """Read now the files each grid combination names (a CSV wind, a compiled law's module): a bad
        one is refused as bad input naming the file, not later as every run an 'error'."""
        from ..config import check_files
        from ..control.userlaw import load_law

        laws = set()
        for i in range(min(self.spec.runs, len(self._grid))):
            scenario = self.scenario_of(i)
            where = f"{self.source or self.spec.name} run {i}"
            check_files(scenario, where)
            law = getattr(scenario.controller, "law", None)
            if isinstance(law, str) and law not in laws:
                laws.add(law)
                try:
                    load_law(law)
                except ValueError as exc:
                    raise ConfigError(f"{where}: {exc}") from None

    def content_hash(self):
        """A hash of everything the runs read: the resolved base scenario, any file it names (a CSV wind, a
        compiled law's module) and tiltquad's own code (:func:`tiltquad.config.code_digest`). A campaign folder
        keeps it, so that resuming after an edit is refused."""
        import hashlib

        digest = hashlib.sha256(json.dumps(self._base_dict, sort_keys=True).encode())
        files = list(_files_named(self._base_dict))
        for i in range(min(self.spec.runs, len(self._grid))):  # and those a grid's values name
            for path in _files_named(thaw(self.scenario_of(i).model_dump(mode="json"))):
                if path not in files:
                    files.append(path)
        from ..config import files as config_files

        config_files.files_digest(files, digest, "base")
        digest.update(config_files.code_digest().encode())  # and the code that runs them
        return digest.hexdigest()

    @property
    def n_runs(self):
        return self.spec.runs

    # --- what run_campaign reads of a plan -----------------------------------------------------

    @property
    def name(self):
        return self.spec.name

    @property
    def keep_series(self):
        return self.spec.keep_series

    def identity(self):
        """What a results folder records of this campaign (all but its number of runs) and the content hash."""
        ident = self.spec.model_dump(mode="json")
        ident.pop("runs")
        ident["base_hash"] = self.content_hash()
        return ident

    def task(self, run_id, series_dir=None):
        """The argument of :attr:`row_function` for run ``run_id``."""
        return (run_id, self.seeds[run_id], self.params_of(run_id), self.scenario_of(run_id), series_dir)

    @staticmethod
    def row_function(task):
        from .runner import run_row

        return run_row(task)

    def params_of(self, run_id, seed=None):
        """The varied fields' values of run ``run_id`` (grid first, then draws from its seed: ``seed``,
        or the run's own)."""
        spec = self.spec
        params = dict(zip(self._grid_fields, self._grid[run_id % len(self._grid)]))
        rng = np.random.default_rng(self.seeds[run_id] if seed is None else seed)
        for v in spec.vary:
            if isinstance(v, UniformVary):
                params[v.field] = float(rng.uniform(v.low, v.high))
            elif isinstance(v, NormalVary):
                params[v.field] = float(rng.normal(v.mean, v.sigma))
            elif isinstance(v, ScaleVary):
                base = get_field(self._base_dict, parse_path(v.field))
                params[v.field] = float(base * rng.uniform(1 - v.spread, 1 + v.spread))
        return params

    #: A row's keys of these prefixes are exactly those :meth:`expected_row` names (no varied field more or less).
    row_prefixes = ("param:",)

    def expected_row(self, run_id):
        """What a logged row of run ``run_id`` must hold to be this campaign's (the runner's one check,
        :func:`tiltquad.campaign.rows.accepts_row`): the seed that run id gets and its varied fields
        (``param:<field>``) with their values; None for a run id that is not the campaign file's (0 up
        to its runs: one past ``--runs`` is kept in the file, not in the table). A status or measure
        edited by hand is told by the row's seal (:data:`tiltquad.campaign.rows.SEAL`)."""
        from .spec import MAX_RUNS

        if not 0 <= run_id < max(self.spec.runs, self.declared_runs) or run_id >= MAX_RUNS:
            return None
        seed = RunSeeds(self.spec.seed, run_id + 1)[run_id]
        return {"seed": seed, **{f"param:{field}": value for field, value in self.params_of(run_id, seed).items()}}

    #: The columns every row of a campaign holds, and what each may be (a row edited into anything else is
    #: set aside and its run done again).
    row_columns = {"status": lambda v: v in ROW_STATUSES, "message": lambda v: isinstance(v, str)}

    def run_plan(self, run_id):
        return RunPlan(run_id, self.seeds[run_id], self.params_of(run_id))

    def scenario_of(self, run_id):
        """The validated scenario of run ``run_id`` (re-run it alone with ``run_scenario``)."""
        data = thaw(self.base.model_dump(mode="json"))
        # a section's kind first: it replaces the section, and the run's other values go into the new one
        params = sorted(self.params_of(run_id).items(), key=lambda fv: parse_path(fv[0]) not in (["controller", "kind"],
                                                                                                  ["wind", "kind"]))
        for field, value in params:
            path = parse_path(field)
            if path == ["controller", "kind"]:
                data["controller"] = {"kind": value}
            elif path == ["wind", "kind"]:
                data["wind"] = {"kind": value}
            else:
                set_field(data, path, value)
        if self.source is not None and Path(self.source).is_file():
            # files a grid's values name are read from the campaign file's folder (the base's are absolute)
            data = resolve_paths(data, Path(self.source).resolve().parent)
        data["name"] = f"{self.spec.name}-{run_id}"
        try:
            return scenario_from_dict(data, f"{self.source or self.spec.name} run {run_id}")
        except ConfigError:
            raise


def load_campaign(path, runs=None, check=True):
    """Read and validate a campaign file; ``runs`` overrides its number of runs (the first N).

    ``check=False`` leaves the runs' scenarios to :meth:`CampaignPlan.check_runs` (the file, its
    fields and its base are checked either way)."""
    from . import shipped as campaigns

    p = Path(path)
    origin = str(path)
    if not p.exists() and str(path) in campaigns.names():
        p = campaigns.path(str(path))
        data = tomllib.loads(p.read_text())
    elif not p.exists() and p.suffix != ".toml":
        raise ConfigError(f"campaign: {str(path)!r} is neither a campaign file nor a shipped campaign "
                          f"({', '.join(campaigns.names())})")
    else:
        origin = str(p.resolve())
        data = read_toml(p, "campaign")
    try:
        spec = CampaignSpec.model_validate(data)  # as the file says (its keep_series against its own runs)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, str(path))) from None
    if runs is not None:
        from .spec import MAX_RUNS

        if not 1 <= runs <= MAX_RUNS:
            raise ConfigError(f"--runs: must be in 1 .. {MAX_RUNS}, got {runs}")
        declared = spec.runs
        spec = spec.model_copy(update={"runs": int(runs)})  # the first N (series kept of those among them)
    else:
        declared = spec.runs
    try:
        plan = CampaignPlan(spec, str(p), check=check)
    except ConfigError as exc:
        raise _naming(exc, p, path) from None
    plan.origin = origin
    plan.declared_runs = declared  # the file's runs (a --runs cut keeps the rows past it in the file)
    plan.check_runs = _named_refusals(plan.check_runs, p, path)  # what to name in a command that re-runs it: the shipped name or the file
    return plan


def _naming(exc, p, path):
    """``exc`` with every line naming the campaign file (as each refusal must)."""
    text = str(exc)
    if str(p) in text or str(path) in text:
        return exc
    return ConfigError("\n".join(f"{path}: {line}" for line in text.splitlines()))


def _named_refusals(check, p, path):
    def checked(start=0):
        try:
            return check(start)
        except ConfigError as exc:
            raise _naming(exc, p, path) from None

    return checked
