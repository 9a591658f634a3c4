"""The wind contract and compiled winds.

A wind is the external force ``F_wind`` (N, in F_W) on the translational coordinates (Eq. 12).
A Python wind subclasses :class:`WindModel` and implements :meth:`WindModel.force` (the compiled
loop calls it back: :mod:`tiltquad.wind.bridge`). A compiled wind subclasses :class:`CompiledWind`: its law is a kernel of
:data:`tiltquad.core.kernel.WIND_SIGNATURE`, which ``force`` calls and the compiled loop calls too.
"""

from abc import ABC, abstractmethod
from typing import Literal, NamedTuple

import numpy as np

from ..core.kernel import WIND_SIGNATURE, contiguous, first_class, shipped_wind_law
from ..core.numbers import Strict


class _Strict(Strict):
    """A wind section: the schema's strict base, with the words a plot title gives it."""

    def describe(self):
        """The wind in a few words, for plot titles and captions."""
        return f"{self.kind} wind"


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


class WindPack(NamedTuple):
    """A compiled wind as the compiled loop holds it: the law and its arrays."""

    law: object
    params: np.ndarray
    data: np.ndarray


class CompiledWind(WindModel):
    """A wind whose force is a kernel ``law(t, xi, dxi, params, data, force) -> 0``.

    ``params`` (p,) and ``data`` (r, c) are the law's arrays (float64); both simulation paths
    hand them to the same kernel. A subclass sets ``law`` and fills the arrays; one that draws
    random numbers or tabulates ahead does it in :meth:`reset` and :meth:`prepare`.
    """

    law = None

    def __init__(self, params=(0.0,), data=None):
        self.params = contiguous(np.atleast_1d(np.asarray(params, dtype=float)), name="wind.params", finite=False)
        self.data = contiguous(np.zeros((1, 1)) if data is None else data, name="wind.data", finite=False)

    def prepare(self, duration):
        """Make the arrays cover ``[0, duration]`` s (after :meth:`reset`); nothing for most winds."""

    def cover(self, t):
        """Make the arrays cover time ``t`` (s) before :meth:`force` reads them; nothing for most winds."""

    def pack(self, duration):
        """The :class:`WindPack` of a run of ``duration`` s (after :meth:`reset`)."""
        self.prepare(duration)
        return WindPack(first_class(type(self).law, WIND_SIGNATURE), self.params, self.data)

    def force(self, t, xi, dxi):
        xi = np.zeros(8) if xi is None else np.ascontiguousarray(xi, dtype=float)
        dxi = np.zeros(8) if dxi is None else np.ascontiguousarray(dxi, dtype=float)
        if xi.shape != (8,) or dxi.shape != (8,):
            raise ValueError(f"wind: xi and dxi need 8 values, got {xi.shape} and {dxi.shape}")
        self.cover(t)
        out = np.zeros(3)
        type(self).law(float(t), xi, dxi, self.params, self.data, out)
        return out


@shipped_wind_law
def no_wind_law(t, xi, dxi, params, data, force):
    """No wind: zero force."""
    force[0] = force[1] = force[2] = 0.0
    return 0


class NoWind(CompiledWind):
    """No wind: zero force."""

    law = no_wind_law

    class Config(_Strict):
        """No wind."""

        kind: Literal["none"] = "none"

        def describe(self):
            return "no wind"

    @classmethod
    def from_config(cls, config, base_dir=None):
        return cls()
