"""A constant force in F_W over a time window."""

from typing import Literal, Optional

import numpy as np

from ..core.kernel import shipped_wind_law
from ..core.numbers import Real, Vec3
from .base import CompiledWind, _Strict


@shipped_wind_law
def constant_law(t, xi, dxi, params, data, force):
    """``params = [F_x, F_y, F_z (N), t_on, t_off (s)]``."""
    if params[3] <= t < params[4]:
        for i in range(3):
            force[i] = params[i]
    else:
        force[0] = force[1] = force[2] = 0.0
    return 0


class ConstantWind(CompiledWind):
    """A constant force ``force`` (3,) N in F_W for ``t_on <= t < t_off`` (s)."""

    law = constant_law

    class Config(_Strict):
        """A constant force (N, F_W) from t_on to t_off (s; no t_off: to the end)."""

        kind: Literal["constant"] = "constant"
        force: Vec3 = (1.0, 0.0, 0.0)
        t_on: Real = 0.0
        t_off: Optional[Real] = None

        def describe(self):
            end = "the end" if self.t_off is None else f"{self.t_off:g} s"
            return f"constant wind force {list(self.force)} N from {self.t_on:g} s to {end}"

    @classmethod
    def from_config(cls, config, base_dir=None):
        return cls(config.force, config.t_on, np.inf if config.t_off is None else config.t_off)

    def __init__(self, force=(1.0, 0.0, 0.0), t_on=0.0, t_off=np.inf):
        self.value = np.array(force, dtype=float)
        self.t_on, self.t_off = float(t_on), float(t_off)
        if self.value.shape != (3,):
            raise ValueError(f"wind.force: need 3 values, got shape {self.value.shape}")
        super().__init__([*self.value, self.t_on, self.t_off])
