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
