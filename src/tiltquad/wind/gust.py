"""The discrete 1-cosine gust."""

from typing import Literal

import numpy as np

from ..core.kernel import shipped_wind_law
from ..core.numbers import PositiveReal, Real, Vec3
from .base import CompiledWind, _Strict


@shipped_wind_law
def gust_law(t, xi, dxi, params, data, force):
    """``params = [A_x, A_y, A_z (N), t0, T (s)]``: ``A (1 - cos(2 pi (t - t0) / T)) / 2`` on ``[t0, t0 + T)``."""
    if params[3] <= t < params[3] + params[4]:
        c = 1.0 - np.cos(2.0 * np.pi * (t - params[3]) / params[4])
        for i in range(3):
            force[i] = (0.5 * params[i]) * c
    else:
        force[0] = force[1] = force[2] = 0.0
    return 0


class OneMinusCosineGust(CompiledWind):
    """The discrete 1-cosine gust: ``F = A (1 - cos(2 pi (t - t0) / T)) / 2`` for ``t0 <= t < t0 + T``.

    Parameters
    ----------
    amplitude : array_like (3,)
        Peak force A (N) in F_W, reached at ``t0 + T/2``.
    start : float
        t0 (s).
    length : float
        Duration T (s), > 0.
    """

    law = gust_law

    class Config(_Strict):
        """The discrete 1-cosine gust: peak force amplitude (N, F_W), start (s) and length (s, > 0)."""

        kind: Literal["gust"] = "gust"
        amplitude: Vec3 = (3.0, 0.0, 0.0)
        start: Real = 1.0
        length: PositiveReal = 1.0

        def describe(self):
            return f"1-cosine gust of {list(self.amplitude)} N at {self.start:g}-{self.start + self.length:g} s"

    @classmethod
    def from_config(cls, config, base_dir=None):
        return cls(config.amplitude, config.start, config.length)

    def __init__(self, amplitude=(3.0, 0.0, 0.0), start=1.0, length=1.0):
        self.amplitude = np.array(amplitude, dtype=float)
        self.start, self.length = float(start), float(length)
        if not self.length > 0:
            raise ValueError(f"wind.length: must be > 0, got {length}")
        if self.amplitude.shape != (3,):
            raise ValueError(f"wind.amplitude: need 3 values, got shape {self.amplitude.shape}")
        super().__init__([*self.amplitude, self.start, self.length])
