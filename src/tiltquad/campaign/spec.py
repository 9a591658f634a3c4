"""The campaign file schema (TOML), validated like scenario files."""

from typing import Annotated, Literal, Union

from pydantic import Discriminator, Field, Tag, model_validator

from ..config.schema import MAX_SEED
from ..core.numbers import Real, Whole, Strict as _Strict


class GridVary(_Strict):
    """A field that takes each of ``values`` in turn (runs cycle through the grid's combinations)."""

    field: str
    values: tuple[Union[Real, str], ...] = Field(min_length=1)


class Bounds(_Strict):
    """A range ``[low, high]`` (low <= high), drawn from uniformly (the benchmark's task ranges are these too)."""

    low: Real
    high: Real

    @model_validator(mode="after")
    def _order(self):
        if self.low > self.high:
            raise ValueError(f"low ({self.low}) is above high ({self.high})")
        return self

    def draw(self, rng):
        """A uniform draw from the range with the generator ``rng``."""
        return float(rng.uniform(self.low, self.high))


class UniformVary(Bounds):
    """A field drawn uniformly from [low, high] for each run."""

    field: str
    distribution: Literal["uniform"]


class NormalVary(_Strict):
    """A field drawn from a normal distribution (mean, sigma >= 0) for each run."""

    field: str
    distribution: Literal["normal"]
    mean: Real
    sigma: Annotated[float, Field(ge=0.0)]


class ScaleVary(_Strict):
    """A field multiplied by a factor drawn uniformly from [1 - spread, 1 + spread] (relative error)."""

    field: str
    distribution: Literal["scale"]
    spread: Annotated[float, Field(ge=0.0, lt=1.0)]


def _vary_kind(value):
    """Which kind of [[vary]] entry a mapping is: its ``distribution``, or a grid (``values``)."""
    if isinstance(value, dict):
        return value.get("distribution", "grid")
    return getattr(value, "distribution", "grid")


#: A [[vary]] entry: a grid without ``distribution``, else the named distribution (so that an error
#: names the fields of the kind meant, not those of every kind).
Vary = Annotated[Union[Annotated[GridVary, Tag("grid")], Annotated[UniformVary, Tag("uniform")],
                       Annotated[NormalVary, Tag("normal")], Annotated[ScaleVary, Tag("scale")]],
                 Discriminator(_vary_kind)]

#: Runs a campaign may have at most (each is validated before any runs).
MAX_RUNS = 1_000_000


class CampaignSpec(_Strict):
    """A campaign: base scenario, what varies, how many runs, the master seed."""

    name: str = "campaign"
    description: str = ""
    base: str
    runs: Annotated[Whole, Field(ge=1, le=MAX_RUNS)]
    seed: Annotated[Whole, Field(ge=0, le=MAX_SEED)] = 0
    vary: tuple[Vary, ...] = ()
    #: run ids whose whole time series are kept (as DIR/series/<run_id>.parquet)
    keep_series: tuple[Annotated[Whole, Field(ge=0)], ...] = ()

    @model_validator(mode="after")
    def _consistent(self):
        fields = [v.field for v in self.vary]
        for i, field in enumerate(fields):
            if field in fields[:i]:
                raise ValueError(f"vary.{i}.field: {field!r} is varied twice (vary.{fields.index(field)} already)")
        for i, run_id in enumerate(self.keep_series):
            if run_id >= self.runs:
                raise ValueError(f"keep_series.{i}: run {run_id} is past the last run ({self.runs - 1})")
        return self
