"""The campaign file schema (TOML), validated like scenario files."""

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..numbers import Real


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class GridVary(_Strict):
    """A field that takes each of ``values`` in turn (runs cycle through the grid's combinations)."""

    field: str
    values: tuple[Union[Real, str], ...] = Field(min_length=1)


class UniformVary(_Strict):
    """A field drawn uniformly from [low, high] for each run."""

    field: str
    distribution: Literal["uniform"]
    low: Real
    high: Real

    @model_validator(mode="after")
    def _order(self):
        if self.low > self.high:
            raise ValueError(f"low ({self.low}) is above high ({self.high})")
        return self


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


Vary = Union[GridVary, UniformVary, NormalVary, ScaleVary]


class CampaignSpec(_Strict):
    """A campaign: base scenario, what varies, how many runs, the master seed."""

    name: str = "campaign"
    description: str = ""
    base: str
    runs: Annotated[int, Field(ge=1)]
    seed: Annotated[int, Field(ge=0)] = 0
    vary: tuple[Vary, ...] = ()
    #: run ids whose whole time series are kept (as DIR/series/<run_id>.npz)
    keep_series: tuple[Annotated[int, Field(ge=0)], ...] = ()
