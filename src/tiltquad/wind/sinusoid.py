"""The paper's wind, Eq. (37): ``a (sin(w t) + cos(w t))`` for ``t_on <= t < t_off``."""

import math
from typing import Literal

import numpy as np
from pydantic import model_validator

from ..core.kernel import shipped_wind_law
from ..core.numbers import PositiveReal, Real, Vec3
from .base import CompiledWind, _Strict


@shipped_wind_law
def sinusoid_law(t, xi, dxi, params, data, force):
    """``params = [a_x, a_y, a_z (N), w (rad/s), t_on, t_off (s)]``."""
    if params[4] <= t < params[5]:
        s = np.sin(params[3] * t) + np.cos(params[3] * t)
        for i in range(3):
            force[i] = params[i] * s
    else:
        force[0] = force[1] = force[2] = 0.0
    return 0


class SinusoidalWind(CompiledWind):
    """The paper's wind, Eq. (37): ``a (sin(w t) + cos(w t))`` for ``t_on <= t < t_off``.

    Parameters
    ----------
    amplitude : array_like, shape (3,)
        a (N) per world axis; the paper uses [1.5, 0.8, 0.5].
    angular_frequency : float
        w (rad/s); the paper uses 4 pi.
    t_on, t_off : float
        Window in which the wind blows (s); the paper uses 0 and 12.5.
    """

    law = sinusoid_law

    class Config(_Strict):
        """The paper's wind (Eq. 37): amplitude (N, per world axis), angular frequency (rad/s), window (s)."""

        kind: Literal["sinusoid"] = "sinusoid"
        amplitude: Vec3 = (1.5, 0.8, 0.5)
        angular_frequency: PositiveReal = 4 * math.pi
        t_on: Real = 0.0
        t_off: Real = 12.5

        def describe(self):
            return f"sinusoidal wind (Eq. 37) of {list(self.amplitude)} N on {self.t_on:g}-{self.t_off:g} s"

        @model_validator(mode="after")
        def _window(self):
            if self.t_off < self.t_on:
                raise ValueError(f"t_off ({self.t_off}) is before t_on ({self.t_on})")
            return self

    @classmethod
    def from_config(cls, config, base_dir=None):
        return cls(config.amplitude, config.angular_frequency, config.t_on, config.t_off)

    def __init__(self, amplitude=(1.5, 0.8, 0.5), angular_frequency=4 * np.pi, t_on=0.0, t_off=12.5):
        self.amplitude = np.array(amplitude, dtype=float)
        self.angular_frequency = float(angular_frequency)
        self.t_on, self.t_off = float(t_on), float(t_off)
        if self.amplitude.shape != (3,):
            raise ValueError(f"wind.amplitude: need 3 values, got shape {self.amplitude.shape}")
        super().__init__([*self.amplitude, self.angular_frequency, self.t_on, self.t_off])
