"""Wind models: the external force ``F_wind`` (N, in F_W) on the translational coordinates (Eq. 12).

A new model subclasses :class:`WindModel` and implements :meth:`WindModel.force`.
"""

from abc import ABC, abstractmethod

import numpy as np


class WindModel(ABC):
    """Contract for wind models.

    Rules: :meth:`force` is a function of time and state only (the plant
    calls it at every integrator stage, not in time order); randomness, if
    any, is drawn in :meth:`reset` from the ``numpy.random.Generator`` given,
    so the same seed gives the same run.
    """

    def reset(self, rng=None):
        """Prepare for a new run; ``rng`` is a ``numpy.random.Generator`` or None."""

    @abstractmethod
    def force(self, t, xi, dxi):
        """Wind force (3,) in F_W (N) at time ``t`` (s) and state ``xi, dxi`` (8,)."""


class NoWind(WindModel):
    """No wind: zero force."""

    def force(self, t, xi, dxi):
        return np.zeros(3)


class SinusoidalWind(WindModel):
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

    def __init__(self, amplitude=(1.5, 0.8, 0.5), angular_frequency=4 * np.pi, t_on=0.0, t_off=12.5):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.angular_frequency = float(angular_frequency)
        self.t_on = float(t_on)
        self.t_off = float(t_off)

    def force(self, t, xi, dxi):
        if not self.t_on <= t < self.t_off:
            return np.zeros(3)
        wt = self.angular_frequency * t
        return self.amplitude * (np.sin(wt) + np.cos(wt))


class ConstantWind(WindModel):
    """A constant force ``force`` (3,) N in F_W for ``t_on <= t < t_off``."""

    def __init__(self, force=(1.0, 0.0, 0.0), t_on=0.0, t_off=np.inf):
        self.value = np.asarray(force, dtype=float)
        self.t_on, self.t_off = float(t_on), float(t_off)

    def force(self, t, xi, dxi):
        return self.value.copy() if self.t_on <= t < self.t_off else np.zeros(3)


class OneMinusCosineGust(WindModel):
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

    def __init__(self, amplitude=(3.0, 0.0, 0.0), start=1.0, length=1.0):
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.start, self.length = float(start), float(length)
        if not self.length > 0:
            raise ValueError(f"wind.length: must be > 0, got {length}")

    def force(self, t, xi, dxi):
        if not self.start <= t < self.start + self.length:
            return np.zeros(3)
        return 0.5 * self.amplitude * (1.0 - np.cos(2.0 * np.pi * (t - self.start) / self.length))


class TabulatedWind(WindModel):
    """A force time series (N, F_W), linear between samples and zero outside them.

    Parameters
    ----------
    t : array_like (N,)
        Strictly increasing times (s).
    force : array_like (N, 3)
    """

    def __init__(self, t, force):
        self.t = np.asarray(t, dtype=float)
        self.values = np.asarray(force, dtype=float)
        if self.t.ndim != 1 or self.values.shape != (len(self.t), 3) or len(self.t) < 2:
            raise ValueError(f"wind: need N >= 2 times and an (N, 3) force table, got {self.t.shape} and {self.values.shape}")
        if np.any(np.diff(self.t) <= 0) or not np.all(np.isfinite(self.values)):
            raise ValueError("wind: times must increase strictly and forces be finite")

    @classmethod
    def from_csv(cls, path):
        """Read columns ``t, fx, fy, fz`` (s, N) from a CSV file with a header line."""
        try:
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except (OSError, ValueError) as exc:
            raise ValueError(f"wind.file: cannot read {path} as CSV columns t, fx, fy, fz ({exc})") from None
        if data.shape[1] != 4:
            raise ValueError(f"wind.file: {path} has {data.shape[1]} columns, expected 4 (t, fx, fy, fz)")
        return cls(data[:, 0], data[:, 1:])

    def force(self, t, xi, dxi):
        if not self.t[0] <= t <= self.t[-1]:
            return np.zeros(3)
        return np.array([np.interp(t, self.t, self.values[:, i]) for i in range(3)])


class DrydenWind(WindModel):
    """Dryden turbulence (see :mod:`tiltquad.turbulence`) on a mean wind, turned into a drag force.

    The air moves at ``v = mean + gust(t)`` (m/s, F_W; gust axes: u along the mean wind's
    horizontal direction, or x_W without mean wind; v across it; w along z_W); the force on the
    vehicle is quadratic drag ``0.5 rho CdA |v - v_B| (v - v_B)`` with ``v_B`` the body's velocity.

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
    """

    def __init__(self, intensity="light", altitude=8.0, mean=(0.0, 0.0, 0.0), drag_area=0.05, air_density=1.225,
                 min_speed=1.0, dt=0.01):
        from .turbulence import low_altitude_parameters

        self.sigma, self.length = low_altitude_parameters(altitude, intensity)
        self.mean = np.asarray(mean, dtype=float)
        self.drag_area, self.air_density, self.dt = float(drag_area), float(air_density), float(dt)
        self.speed = max(float(np.linalg.norm(self.mean)), float(min_speed))
        horizontal = np.array([self.mean[0], self.mean[1], 0.0])
        u = horizontal / np.linalg.norm(horizontal) if np.linalg.norm(horizontal) > 1e-9 else np.array([1.0, 0.0, 0.0])
        self.axes = np.array([u, np.cross([0.0, 0.0, 1.0], u), [0.0, 0.0, 1.0]])
        self.components = None

    def reset(self, rng=None):
        from .turbulence import DrydenComponent

        rng = np.random.default_rng() if rng is None else rng
        self.components = [DrydenComponent(s, L, self.speed, order, self.dt, rng)
                           for s, L, order in zip(self.sigma, self.length, (1, 2, 2))]

    def gust(self, t):
        """Gust velocity (3,) m/s in F_W at time ``t`` (s)."""
        if self.components is None:
            raise RuntimeError("DrydenWind: call reset(rng) before use")
        return sum(c.at(max(t, 0.0)) * axis for c, axis in zip(self.components, self.axes))

    def force(self, t, xi, dxi):
        v = self.mean + self.gust(t) - (np.zeros(3) if dxi is None else np.asarray(dxi)[:3])
        return 0.5 * self.air_density * self.drag_area * np.linalg.norm(v) * v
