"""Dryden turbulence (MIL-F-8785C, low altitude) on a mean wind, with an optional discrete 1-cosine
gust (MIL-F-8785C's discrete gust model), turned into a drag force."""

from typing import Annotated, Literal

import numpy as np
from pydantic import BeforeValidator, Field

from ..core.kernel import shipped_wind_law
from ..core.numbers import NonNegativeReal, PositiveReal, parse_number
from .base import CompiledWind, _Strict
from .turbulence import BLOCK

#: The largest air speed component (m/s), three times the speed of sound: a mean of 1e200 overflowed
#: the speed's norm and the shaping filters' design (L/V), and read "internal error".
MAX_AIR_SPEED = 1000.0
AirSpeed = Annotated[float, BeforeValidator(parse_number), Field(ge=-MAX_AIR_SPEED, le=MAX_AIR_SPEED)]
AirVelocity = tuple[AirSpeed, AirSpeed, AirSpeed]


@shipped_wind_law
def dryden_law(t, xi, dxi, params, data, force):
    """Quadratic drag of the air moving at ``mean + gust(t)`` relative to the body's velocity.

    ``params = [mean (3) m/s, 0.5 rho C_D A (kg/m), dt (s), axes (3x3, row c: the direction of
    gust component c in F_W), discrete gust peak (3) m/s F_W, its start (s), its length (s)]``;
    ``data`` (M, 3): gust samples (m/s) of the components u, v, w on the grid ``k dt``, linear in
    between (held at the last sample past the table). The discrete gust adds
    ``peak (1 - cos(2 pi (t - start) / length)) / 2`` to the air's velocity on ``[start, start + length)``.
    """
    pos = max(t, 0.0) / params[4]
    j = int(pos)
    frac = pos - j
    if j > data.shape[0] - 2:
        j, frac = data.shape[0] - 2, 1.0
    v0, v1, v2 = 0.0, 0.0, 0.0
    for c in range(3):
        g = (1.0 - frac) * data[j, c] + frac * data[j + 1, c]
        v0 += g * params[5 + 3 * c]
        v1 += g * params[6 + 3 * c]
        v2 += g * params[7 + 3 * c]
    v0, v1, v2 = params[0] + v0 - dxi[0], params[1] + v1 - dxi[1], params[2] + v2 - dxi[2]
    if (params[14] != 0.0 or params[15] != 0.0 or params[16] != 0.0) and params[17] <= t < params[17] + params[18]:
        c = 0.5 * (1.0 - np.cos(2.0 * np.pi * (t - params[17]) / params[18]))
        v0, v1, v2 = v0 + c * params[14], v1 + c * params[15], v2 + c * params[16]
    s = params[3] * np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    force[0], force[1], force[2] = s * v0, s * v1, s * v2
    return 0


class DrydenWind(CompiledWind):
    """Dryden turbulence (see :mod:`tiltquad.wind.turbulence`) on a mean wind, turned into a drag force.

    The air moves at ``v = mean + gust(t)`` (m/s, F_W; gust axes: u along the mean wind's
    horizontal direction, or x_W without mean wind; v across it; w along z_W); the force on the
    vehicle is quadratic drag ``0.5 rho CdA |v - v_B| (v - v_B)`` with ``v_B`` the body's velocity.
    The gusts are drawn in :meth:`reset` and sampled ahead in blocks of :data:`BLOCK` samples
    per component, in time order.

    Parameters
    ----------
    intensity : {'light', 'moderate', 'severe'}
    altitude : float
        Height above ground (m) for the low-altitude scales (clamped to 10-1000 ft).
    mean : array_like (3,)
        Mean wind (m/s, F_W).
    drag_area : float
        C_D A (m^2), > 0.
    air_density : float
        rho (kg/m^3), > 0.
    min_speed : float
        Floor of the convection speed (m/s), > 0 (the hover limit).
    dt : float
        Grid of the gust samples (s), > 0.
    gust_peak : array_like (3,)
        Peak air velocity (m/s, F_W) of a discrete 1-cosine gust on top of the turbulence (zeros: none).
    gust_start, gust_length : float
        Its start (s) and length (s, > 0).
    """

    law = dryden_law

    class Config(_Strict):
        """Dryden turbulence (MIL-F-8785C, low altitude) on a mean wind, as quadratic drag (see
        tiltquad.wind.turbulence): intensity, altitude (m), mean wind (m/s, F_W), C_D A (m^2),
        air density (kg/m^3), the convection speed's floor (m/s) and the gust grid (s)."""

        kind: Literal["dryden"] = "dryden"
        intensity: Literal["light", "moderate", "severe"] = "light"
        altitude: PositiveReal = 8.0
        mean: AirVelocity = (0.0, 0.0, 0.0)
        drag_area: PositiveReal = 0.05
        air_density: PositiveReal = 1.225
        #: m/s; at least 0.1 (the shaping filters' time constants L/V grow without bound as V -> 0)
        min_speed: Annotated[float, BeforeValidator(parse_number), Field(ge=0.1)] = 1.0
        #: s; at least 0.1 ms (the turbulence has nothing that fast; 1e-9 s meant 2e8 samples for 0.2 s)
        dt: Annotated[float, BeforeValidator(parse_number), Field(ge=1e-4)] = 0.01
        #: A discrete 1-cosine gust on top (MIL-F-8785C): peak air velocity (m/s, F_W; zeros: none).
        gust_peak: AirVelocity = (0.0, 0.0, 0.0)
        gust_start: NonNegativeReal = 0.0   # s
        gust_length: PositiveReal = 1.0     # s

        def describe(self):
            text = f"Dryden turbulence ({self.intensity}) on a mean wind of {list(self.mean)} m/s"
            if any(self.gust_peak):
                text += (f" and a 1-cosine gust of {[round(v, 3) for v in self.gust_peak]} m/s at "
                         f"{self.gust_start:g}-{self.gust_start + self.gust_length:g} s")
            return text

    @classmethod
    def from_config(cls, config, base_dir=None):
        return cls(config.intensity, config.altitude, config.mean, config.drag_area, config.air_density,
                   config.min_speed, config.dt, config.gust_peak, config.gust_start, config.gust_length)

    def __init__(self, intensity="light", altitude=8.0, mean=(0.0, 0.0, 0.0), drag_area=0.05, air_density=1.225,
                 min_speed=1.0, dt=0.01, gust_peak=(0.0, 0.0, 0.0), gust_start=0.0, gust_length=1.0):
        from .turbulence import low_altitude_parameters

        self.sigma, self.length = low_altitude_parameters(altitude, intensity)
        for name, value in (("mean", mean), ("gust_peak", gust_peak)):  # as the file's fields are checked
            v = np.asarray(value, dtype=float)
            if v.shape != (3,) or not np.all(np.abs(v) <= MAX_AIR_SPEED):
                raise ValueError(f"wind.{name}: need 3 values within +-{MAX_AIR_SPEED:g} m/s, got {value!r}")
        self.mean = np.asarray(mean, dtype=float)
        self.drag_area, self.air_density, self.dt = float(drag_area), float(air_density), float(dt)
        self.speed = max(float(np.linalg.norm(self.mean)), float(min_speed))
        horizontal = np.array([self.mean[0], self.mean[1], 0.0])
        u = horizontal / np.linalg.norm(horizontal) if np.linalg.norm(horizontal) > 1e-9 else np.array([1.0, 0.0, 0.0])
        self.axes = np.array([u, np.cross([0.0, 0.0, 1.0], u), [0.0, 0.0, 1.0]])
        self.components = None
        self.gust_peak = np.asarray(gust_peak, dtype=float)
        self.gust_start, self.gust_length = float(gust_start), float(gust_length)
        if not (np.isfinite(self.gust_length) and self.gust_length > 0):
            raise ValueError(f"wind.gust_length: must be > 0 s, got {gust_length}")
        super().__init__([*self.mean, 0.5 * self.air_density * self.drag_area, self.dt, *self.axes.ravel(),
                          *self.gust_peak, self.gust_start, self.gust_length], np.zeros((2, 3)))

    def reset(self, rng=None):
        from .turbulence import DrydenComponent

        rng = np.random.default_rng() if rng is None else rng
        self.components = [DrydenComponent(s, L, self.speed, order, self.dt, rng)
                           for s, L, order in zip(self.sigma, self.length, (1, 2, 2))]
        self.data = np.zeros((2, 3))

    def cover(self, t):
        """Draw gust samples (component by component, block by block) until the table covers ``t``."""
        if self.components is None:
            raise RuntimeError("DrydenWind: call reset(rng) before use")
        for c in self.components:
            c.at(max(t, 0.0))
        if self.components[0].values.shape[0] != self.data.shape[0]:
            self.data = np.ascontiguousarray(np.column_stack([c.values for c in self.components]))

    def prepare(self, duration):
        # what calls in time order over the run would have drawn, block by block
        block = BLOCK * self.dt
        t = 0.0
        while True:
            self.cover(t)
            if t > duration:
                break
            t = min(t + block, duration + 2.0 * self.dt)

    def gust(self, t):
        """Gust velocity (3,) m/s in F_W at time ``t`` (s)."""
        self.cover(t)
        return sum(c.at(max(t, 0.0)) * axis for c, axis in zip(self.components, self.axes))
