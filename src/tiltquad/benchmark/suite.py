"""A benchmark suite file: its version, seeds, actuator tiers and tasks (TOML, validated like scenarios).

The shipped suite is ``v1.toml`` beside this module (``tiltquad benchmark --show-suite`` prints
it). A tier is a set of scenario sections applied to every task (``robot.actuators``,
``allocation``, ``sensing``, ``plant`` overrides and ``wind``), and factors on the plant's
nominal values drawn per seed (``plant_factors``: a robot unlike its model); a task is a base
scenario (a full scenario table) and its kind's draws and criterion (:mod:`tiltquad.benchmark.tasks`).
"""

import zlib
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
from pydantic import Field, TypeAdapter, ValidationError, field_validator

from ..config import format_validation_error, scenario_from_dict, thaw
from ..config.schema import MAX_SEED
from ..core.errors import ConfigError
from ..core.numbers import PositiveReal, Strict as _Strict
from .tasks import TASKS, Range, TaskConfig


class Factor(Range):
    """A factor on a nominal value drawn uniformly from ``[low, high]`` (1: the model's value), low > 0."""

    @field_validator("low")
    @classmethod
    def _positive(cls, v):
        if not v > 0:
            raise ValueError(f"a factor must be greater than 0 (a mass, an inertia or a coefficient of the "
                             f"model times {v} is not a robot), got {v}")
        return v


def _robot_value(robot, path):
    """The value of the field ``path`` ('body.mass') of a robot's plain mapping (a scenario's ``robot``): a
    number, or a list of numbers (a vector); None where the path names no such field."""
    value = robot
    for part in path.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                          for v in value):
        return [float(v) for v in value]
    return None

#: Seeds per task and tier by default, and the most a run may ask for.
MAX_SEEDS = 100_000
#: The last seed index a benchmark may run (``--seed-start`` plus its seeds, and ``--rerun``'s).
MAX_SEED_INDEX = 10**9
SUITES_DIR = Path(__file__).resolve().parent


class TierConfig(_Strict):
    """A tier: what it applies to every task's scenario (its actuators, allocation, sensing, plant and wind), and
    where each number comes from."""

    description: str = ""
    #: The published source of each number (free text, one entry per source).
    sources: tuple[str, ...] = ()
    #: ``[robot.actuators]`` of every task (the whole section; empty: the paper's ideal actuators).
    actuators: dict = Field(default_factory=dict)
    #: ``[allocation]`` of every task (None: the scenario's default for its actuators).
    allocation: Optional[dict] = None
    #: ``[sensing]`` of every task (empty: exact, undelayed measurements).
    sensing: dict = Field(default_factory=dict)
    #: ``[plant]`` of every task: fields of ``[robot]`` the simulated robot has instead of the model's (the
    #: controller and the allocation keep the model), SI units, e.g. ``{ rotors = { kf = 8.8e-6 } }``.
    plant: dict = Field(default_factory=dict)
    #: Factors on the model's values that the plant has instead, drawn per seed and tier: a robot field's
    #: path -> its range, e.g. ``"body.mass" = { low = 1.0, high = 1.25 }`` (a vector field, such as
    #: ``body.inertia``, is scaled whole by one factor). Applied after ``plant``, to the model's value.
    plant_factors: dict[str, Factor] = Field(default_factory=dict)
    #: ``[wind]`` fields of every task: merged into a task's own wind (``{ intensity = "moderate" }``), or,
    #: with a ``kind``, the wind of a task in still air too (empty: the task's wind).
    wind: dict = Field(default_factory=dict)
    #: Times the task's mean wind and gust speeds (m/s), after its draws (1: the task's own).
    wind_factor: PositiveReal = 1.0

    @field_validator("plant_factors")
    @classmethod
    def _paths(cls, v):
        import dataclasses

        from ..model.robot import Robot

        robot = dataclasses.asdict(Robot())
        for path in v:
            if path.split(".")[0] == "actuators" or _robot_value(robot, path) is None:
                raise ValueError(f"{path!r} is not a number or vector of numbers of the robot (body.mass, "
                                 "body.inertia, rotors.kf, rotors.kd, arm.link1.mass, arm.link2.com_fraction, ...)")
        return v

    def draw(self, rng):
        """This tier's random values of one run: ``{path: factor}`` of its ``plant_factors`` (file order)."""
        return {path: r.draw(rng) for path, r in self.plant_factors.items()}

    def apply(self, data, draws):
        """Write this tier's plant and drawn factors into the scenario mapping ``data`` (a factor multiplies the
        model's value, ``data['robot']``, not the plant's)."""
        from ..config import parse_path, set_field
        from ..config.schema import _deep_merge

        if self.plant:
            data["plant"] = _deep_merge(data.get("plant") or {}, self.plant)
        for path, factor in draws.items():
            nominal = _robot_value(data["robot"], path)
            value = [factor * v for v in nominal] if isinstance(nominal, list) else factor * nominal
            set_field(data, ["plant", *parse_path(path)], value)

    def apply_wind(self, data):
        """Write this tier's wind into ``data``, after the task's draws (its factor scales what they drew)."""
        wind = data.get("wind")
        if self.wind and (wind or "kind" in self.wind):
            if wind and self.wind.get("kind", wind.get("kind")) != wind.get("kind"):
                wind = {}
            data["wind"] = wind = {**(wind or {}), **self.wind}
        if wind and self.wind_factor != 1.0:
            for key in ("mean", "gust_peak"):
                if key in wind:
                    wind[key] = [self.wind_factor * float(v) for v in wind[key]]


class Task:
    """One task of a suite: its name, its kind's config and its validated base scenario."""

    def __init__(self, name, config, base):
        self.name, self.config, self.base = name, config, base
        self.kind = TASKS[config.kind]
        self._base_dict = thaw(base.model_dump(mode="json"))
        #: A stable number of the task's name (its runs' seeds are spawned from it, not from its position).
        self.key = zlib.crc32(name.encode())

    def scenario_data(self, tier, draws=None, tier_draws=None):
        """The scenario mapping of this task under ``tier`` (a :class:`TierConfig`) and its drawn factors
        ``tier_draws`` (:meth:`TierConfig.draw`), with the task's ``draws`` applied if given (then the tier's
        wind: :meth:`finish`, which a caller that applies the draws itself calls after them)."""
        data = thaw(self._base_dict)
        data["robot"]["actuators"] = dict(tier.actuators)
        if tier.allocation is not None:
            data["allocation"] = dict(tier.allocation)
        else:
            data.pop("allocation", None)
        if tier.sensing:
            data["sensing"] = {**(data.get("sensing") or {}), **tier.sensing}
        tier.apply(data, tier_draws or {})
        if draws is not None:
            self.kind.apply(self.config, data, draws)
            self.finish(tier, data)
        return data

    @staticmethod
    def finish(tier, data):
        """What a tier applies after the task's draws: its wind."""
        tier.apply_wind(data)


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

    def tier_draws(self, tier, task, index):
        """The drawn factors of ``tier`` for run ``index`` of ``task`` (:meth:`TierConfig.draw`), from
        ``SeedSequence(seed, spawn_key=(crc32(task name), index, crc32(tier name)))``: the same for every
        controller, apart from the task's own draws (a tier with no factors draws nothing)."""
        t = self.tiers[tier]
        if not t.plant_factors:
            return {}
        ss = np.random.SeedSequence(self.seed, spawn_key=(self.tasks[task].key, int(index), zlib.crc32(tier.encode())))
        return t.draw(np.random.default_rng(ss))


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
        transient = getattr(config, "transient_s", None)
        if transient is not None and transient >= base.duration:
            raise ConfigError(f"{source}: tasks.{name}.transient_s: {transient:g} s after the first contact leaves none "
                              f"of the task's {base.duration:g} s run to judge")
        tasks[name] = Task(name, config, base)
    suite = Suite(head.suite, head.description, head.seed, head.seeds, dict(head.tiers), tasks, text, source)
    rng = np.random.default_rng(0)
    first = next(iter(suite.tiers))
    for tname, task in tasks.items():  # every tier applies to every task (draws of one seed)
        draws = task.kind.draw(task.config, rng)
        for tier_name, tier in suite.tiers.items():
            for factors in _extreme_factors(tier):  # the ranges' ends: a factor that breaks the robot is found now
                scenario_from_dict(task.scenario_data(tier, draws, factors), f"{source}: tiers.{tier_name} on tasks.{tname}")
        for end in ("low", "high"):  # and the task's own ranges at their ends: a draw no scenario takes, found now
            scenario_from_dict(task.scenario_data(suite.tiers[first], task.kind.draw(task.config, _Ends(end))),
                               f"{source}: tasks.{tname} with every range at its {end} end")
    return suite


class _Ends:
    """A generator for a task's ``draw`` that gives every range its low (or high) end, and the first (or last)
    of every choice: the extreme draws a suite's ranges allow, validated when the suite is read."""

    def __init__(self, end):
        self.high = end == "high"

    def uniform(self, low=0.0, high=1.0):
        return float(high if self.high else low)

    def choice(self, values):
        return values[-1] if self.high else values[0]


def _extreme_factors(tier):
    """A tier's factors at the low and the high ends of their ranges ({} for a tier with none)."""
    if not tier.plant_factors:
        return [{}]
    return [{p: r.low for p, r in tier.plant_factors.items()}, {p: r.high for p, r in tier.plant_factors.items()}]
