"""Add your own wind model: subclass WindModel and implement force(t, xi, dxi).

Here: a seeded random gust train (randomness drawn in reset() from a numpy Generator).
Run: python examples/custom_wind.py
"""

import numpy as np

from tiltquad import scenarios
from tiltquad.control import SuperTwistingController
from tiltquad.model.dynamics import Dynamics
from tiltquad.model.reference import Setpoint
from tiltquad.sim import Plant, simulate
from tiltquad.wind import WindModel


class GustTrain(WindModel):
    """Gusts of 1-cosine shape, ``count`` of them at random times in [0, horizon) s, peak ``peak`` N."""

    def __init__(self, peak=3.0, length=0.5, count=4, horizon=4.0):
        self.peak, self.length, self.count, self.horizon = peak, length, count, horizon
        self.starts = np.zeros(0)
        self.directions = np.zeros((0, 3))

    def reset(self, rng=None):
        rng = np.random.default_rng() if rng is None else rng
        self.starts = np.sort(rng.uniform(0, self.horizon, self.count))
        d = rng.normal(size=(self.count, 3))
        self.directions = d / np.linalg.norm(d, axis=1, keepdims=True)

    def force(self, t, xi, dxi):
        f = np.zeros(3)
        for start, direction in zip(self.starts, self.directions):
            if start <= t < start + self.length:
                f += self.peak * 0.5 * (1 - np.cos(2 * np.pi * (t - start) / self.length)) * direction
        return f


sc = scenarios.load("paper-stabilization")
for seed in (1, 1, 2):
    res = simulate(Plant(sc.robot, GustTrain()), SuperTwistingController(Dynamics(sc.robot)), Setpoint(sc.reference.xi),
                   xi0=sc.initial.xi, duration=5.0, sample_time=sc.sample_time, rng=np.random.default_rng(seed))
    print(f"seed {seed}: {res.status}, peak wind {np.abs(res.wind).max():.2f} N, "
          f"final position error {np.abs(res.e1[-1, :3]).max():.2e} m")
