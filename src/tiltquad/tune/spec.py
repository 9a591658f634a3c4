"""A tuning study's file: the controller, the gains searched and their ranges, the benchmark's tasks and tiers,
and two sets of seeds that never meet (the ones tuned on, the ones scored on).

A study file (TOML, validated like scenarios; an unknown key is refused)::

    controller = "adrc-benchmark.toml"   # what --controller takes; a file is read beside this one
    suite = "v2"
    tasks = ["push"]
    trials = 40

    [params]
    "force_control.kv" = { low = 5.0, high = 80.0 }
    "force_control.ki" = { low = 0.5, high = 50.0, log = true }

Every command-line flag of ``tiltquad tune`` sets the field of the same name (``--param`` adds to
``[params]``).
"""

from pathlib import Path
from typing import Optional

from pydantic import Field, StrictBool, ValidationError, field_validator, model_validator

from ..benchmark.suite import MAX_SEED_INDEX
from ..core.errors import ConfigError
from ..core.numbers import Real, Strict, Whole

#: The sections of a controller entry a parameter may name (``force_control.kv``, ``controller.omega_c``).
SECTIONS = ("controller", "force_control")
#: The most trials a study may ask for (each is a benchmark of its tuning runs).
MAX_TRIALS = 10_000


class Param(Strict):
    """One searched field: a number in ``[low, high]`` (its unit the field's own), drawn on a log scale with
    ``log`` (then low > 0), a whole number with ``integer``."""

    low: Real
    high: Real
    log: StrictBool = False
    integer: StrictBool = False

    @model_validator(mode="after")
    def _range(self):
        if not self.low < self.high:
            raise ValueError(f"low must be below high, got [{self.low}, {self.high}]")
        if self.log and not self.low > 0:
            raise ValueError(f"a log range needs low > 0, got low = {self.low}")
        if self.integer and (self.low != int(self.low) or self.high != int(self.high)):
            raise ValueError(f"an integer range has whole ends, got [{self.low}, {self.high}]")
        return self


class TuneSpec(Strict):
    """What ``tiltquad tune`` searches and how it judges (see the module)."""

    #: The controller tuned: a built-in kind with options (``"adrc:omega_o=40"``) or a controller file's path.
    controller: str
    #: The tuned controller's name in the tables and in ``best.toml`` (default: the controller's name + "-tuned").
    name: Optional[str] = None
    #: A shipped suite's name or a suite file's path.
    suite: str = "v1"
    #: The suite's tasks and tiers the controller is judged on (empty: all the suite's).
    tasks: tuple[str, ...] = ()
    tiers: tuple[str, ...] = ()
    #: Trials of the study in all (a resumed study runs the ones missing).
    trials: Whole = Field(40, ge=1, le=MAX_TRIALS)
    #: The sampler's seed: one seed, one sequence of trials (and the same after a resume).
    seed: Whole = Field(0, ge=0, le=2**31 - 1)
    #: The tuning seeds: seed indices ``seed_start`` .. ``seed_start + seeds - 1`` of every task and tier.
    seed_start: Whole = Field(1000, ge=0, le=MAX_SEED_INDEX)
    seeds: Whole = Field(10, ge=1, le=10_000)
    #: The scored seeds (default: the suite's own, from 0), never a tuning seed.
    score_seed_start: Whole = Field(0, ge=0, le=MAX_SEED_INDEX)
    score_seeds: Optional[Whole] = Field(None, ge=1, le=100_000)
    #: Trials drawn at random before the TPE sampler models the results.
    startup_trials: Whole = Field(10, ge=1, le=MAX_TRIALS)
    #: Reports per trial for pruning (the tuning seeds split into this many blocks); 1: no pruning.
    steps: Whole = Field(4, ge=1, le=100)
    #: The searched fields, ``"section.key"`` -> range (``section`` one of :data:`SECTIONS`).
    params: dict[str, Param] = Field(default_factory=dict, validate_default=True)

    @field_validator("params")
    @classmethod
    def _params(cls, params):
        if not params:
            raise ValueError("give at least one field to search (e.g. \"force_control.kv\" = { low = 5, high = 80 })")
        for path in params:
            section, dot, key = path.partition(".")
            if not dot or section not in SECTIONS or not key or "." in key:
                raise ValueError(f"{path!r}: a field is 'section.key' with section one of {', '.join(SECTIONS)} "
                                 "(e.g. 'force_control.kv', 'controller.omega_c')")
        return params

    @model_validator(mode="after")
    def _steps(self):
        if self.steps > self.seeds:
            raise ValueError(f"steps: {self.steps} reports need at least as many tuning seeds, got seeds = {self.seeds}")
        return self


def load_spec(data, where):
    """A validated :class:`TuneSpec` from a mapping; :class:`ConfigError` naming ``where`` and the field."""
    from ..core.validation import format_validation_error

    try:
        return TuneSpec.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, where)) from None


def read_spec(path=None, overrides=None):
    """The study of a file (None: none) with ``overrides`` (field -> value; ``params`` merged into the
    file's). A controller file named in the study file is read beside it."""
    data, where = {}, "tune"
    if path is not None:
        from ..config import read_toml

        data = dict(read_toml(path, "tuning study"))
        where = str(path)
        for key in ("controller", "suite"):  # files the study names are read beside it
            given = data.get(key)
            if isinstance(given, str) and given.strip().endswith(".toml") and not Path(given.strip()).is_absolute():
                data[key] = str(Path(path).resolve().parent / given.strip())
    for key, value in (overrides or {}).items():
        data[key] = {**(data.get("params") or {}), **value} if key == "params" else value
    return load_spec(data, where)


def parse_param(text):
    """``--param section.key=LOW:HIGH[:log][:int]`` as ``(path, {low, high, ...})``; :class:`ConfigError` if not."""
    path, eq, rng = text.partition("=")
    parts = rng.split(":")
    if not eq or len(parts) < 2:
        raise ConfigError(f"--param {text!r}: not section.key=LOW:HIGH[:log][:int] (e.g. force_control.kv=5:80)")
    out = {}
    for name, value in zip(("low", "high"), parts[:2]):
        try:
            out[name] = float(value)
        except ValueError:
            raise ConfigError(f"--param {text!r}: {name} {value!r} is not a number") from None
    for flag in parts[2:]:
        if flag not in ("log", "int"):
            raise ConfigError(f"--param {text!r}: {flag!r} is not 'log' or 'int'")
        out["log" if flag == "log" else "integer"] = True
    return path.strip(), out
