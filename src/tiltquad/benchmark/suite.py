"""A benchmark suite file: its version, seeds, actuator tiers and tasks (TOML, validated like scenarios).

The shipped suite is ``v1.toml`` beside this module (``tiltquad benchmark --show-suite`` prints
it). A tier is a set of scenario sections applied to every task (``robot.actuators``,
``allocation``, ``sensing``, and ``plant`` overrides); a task is a base scenario (a full
scenario table) and its kind's draws and criterion (:mod:`tiltquad.benchmark.tasks`).
"""

import zlib
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
from pydantic import Field, TypeAdapter, ValidationError

from ..config import format_validation_error, scenario_from_dict, thaw
from ..config.schema import MAX_SEED
from ..errors import ConfigError
from ..numbers import Strict as _Strict
from .tasks import TASKS, TaskConfig

#: Seeds per task and tier by default, and the most a run may ask for.
MAX_SEEDS = 100_000
#: The last seed index a benchmark may run (``--seed-start`` plus its seeds, and ``--rerun``'s).
MAX_SEED_INDEX = 10**9
SUITES_DIR = Path(__file__).resolve().parent


class TierConfig(_Strict):
    """An actuator tier: what it applies to every task's scenario, and where each number comes from."""

    description: str = ""
    #: The published source of each number (free text, one entry per source).
    sources: tuple[str, ...] = ()
    #: ``[robot.actuators]`` of every task (the whole section; empty: the paper's ideal actuators).
    actuators: dict = Field(default_factory=dict)
    #: ``[allocation]`` of every task (None: the scenario's default for its actuators).
    allocation: Optional[dict] = None
    #: ``[sensing]`` of every task (empty: exact, undelayed measurements).
    sensing: dict = Field(default_factory=dict)


class Task:
    """One task of a suite: its name, its kind's config and its validated base scenario."""

    def __init__(self, name, config, base):
        self.name, self.config, self.base = name, config, base
        self.kind = TASKS[config.kind]
        self._base_dict = thaw(base.model_dump(mode="json"))
        #: A stable number of the task's name (its runs' seeds are spawned from it, not from its position).
        self.key = zlib.crc32(name.encode())

    def scenario_data(self, tier, draws=None):
        """The scenario mapping of this task under ``tier`` (a :class:`TierConfig`), with ``draws`` applied if given."""
        data = thaw(self._base_dict)
        data["robot"]["actuators"] = dict(tier.actuators)
        if tier.allocation is not None:
            data["allocation"] = dict(tier.allocation)
        else:
            data.pop("allocation", None)
        if tier.sensing:
            data["sensing"] = {**(data.get("sensing") or {}), **tier.sensing}
        if draws is not None:
            self.kind.apply(self.config, data, draws)
        return data


class Suite:
    """A validated suite: ``version``, ``seed``, ``seeds``, ``tiers`` (name -> TierConfig) and ``tasks``
    (name -> :class:`Task`), both in file order; ``text`` is the file's TOML."""

    def __init__(self, version, description, seed, seeds, tiers, tasks, text, source):
        self.version, self.description, self.seed, self.seeds = version, description, seed, seeds
        self.tiers, self.tasks, self.text, self.source = tiers, tasks, text, source

    def seed_of(self, task, index):
        """The seeds ``(draws, simulation)`` of run ``index`` of ``task``: children of
        ``SeedSequence(seed, spawn_key=(crc32(task name), index))``; the same for every controller and tier."""
        parent = np.random.SeedSequence(self.seed, spawn_key=(self.tasks[task].key, int(index)))
        a, b = parent.spawn(2)
        return (int(a.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)),
                int(b.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)))


class _SuiteFile(_Strict):
    suite: str = Field(min_length=1)
    description: str = ""
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)]
    seeds: Annotated[int, Field(ge=1, le=MAX_SEEDS)] = 20
    tiers: dict[str, TierConfig] = Field(min_length=1)
    tasks: dict[str, dict] = Field(min_length=1)


def shipped_suites():
    """Names of the suites shipped with tiltquad ('v1', ...)."""
    return sorted(p.stem for p in SUITES_DIR.glob("v*.toml"))


def load_suite(name_or_path="v1"):
    """The validated :class:`Suite` of a shipped suite's name or a suite file; :class:`ConfigError` names the
    file and field of any problem. Every task's base scenario is validated under every tier."""
    import tomllib

    path = Path(str(name_or_path))
    if str(name_or_path) in shipped_suites():
        path = SUITES_DIR / f"{name_or_path}.toml"
    elif not path.is_file():
        raise ConfigError(f"--suite: {name_or_path!r} is neither a suite file nor a shipped suite "
                          f"({', '.join(shipped_suites())})")
    source = path.name if path.parent == SUITES_DIR else str(path)
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{source}: cannot read the suite ({exc})") from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise ConfigError(f"{source}: cannot read the suite (its arrays or tables nest too deeply)") from None
    try:
        head = _SuiteFile.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source)) from None
    adapter = TypeAdapter(TaskConfig)
    tasks = {}
    for name, table in head.tasks.items():
        table = dict(table)
        scenario = table.pop("scenario", None)
        if not isinstance(scenario, dict):
            raise ConfigError(f"{source}: tasks.{name}.scenario: missing (the task's base scenario, a table)")
        try:
            config = adapter.validate_python(table)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, f"{source}: tasks.{name}")) from None
        base = scenario_from_dict(scenario, f"{source}: tasks.{name}.scenario")
        tasks[name] = Task(name, config, base)
    suite = Suite(head.suite, head.description, head.seed, head.seeds, dict(head.tiers), tasks, text, source)
    rng = np.random.default_rng(0)
    for tname, task in tasks.items():  # every tier applies to every task (draws of one seed)
        draws = task.kind.draw(task.config, rng)
        for tier_name, tier in suite.tiers.items():
            scenario_from_dict(task.scenario_data(tier, draws), f"{source}: tiers.{tier_name} on tasks.{tname}")
    return suite
