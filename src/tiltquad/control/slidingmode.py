"""Conventional first-order sliding mode controller (SMC): the chattering the paper argues against."""

from typing import Literal

import numpy as np

from ..model.dynamics import inverse_dynamics_into
from ..core.kernel import shipped_controller_law
from ..core.layout import layout
from ..core.numbers import Gain, NonNegativeReal
from .base import CompiledController, LawConfig, per_coordinate

#: The law's parameters: K1 (1/s) and K (m/s^2, rad/s^2) per coordinate, the boundary layer phi.
PARAMS = layout("SlidingModeParams", k1=8, k=8, boundary_layer=1)


@shipped_controller_law
def smc_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """``F_QM = M (K1 e2 + ddx1d + K sat(S/phi)) + h``; ``params`` in :data:`PARAMS`; no state."""
    phi = params[PARAMS.boundary_layer]
    v = np.empty(8)
    for i in range(8):
        e1 = x1d[i] - xi[i]
        e2 = dx1d[i] - dxi[i]
        s[i] = params[PARAMS.k1 + i] * e1 + e2
        if phi == 0.0:
            sw = 1.0 if s[i] > 0.0 else (-1.0 if s[i] < 0.0 else 0.0)
        else:
            sw = min(1.0, max(-1.0, s[i] / phi))
        v[i] = params[PARAMS.k1 + i] * e2 + ddx1d[i] + params[PARAMS.k + i] * sw
    inverse_dynamics_into(M, h, v, f_qm)
    return 0


class SlidingModeController(CompiledController):
    """``F_QM = g^-1 (K1 e2 + ddx1d - f) + g^-1 K sat(S / phi)`` with ``S = K1 e1 + e2``.

    ``sat`` is the sign function when ``boundary_layer`` (phi) is 0, and the
    saturation ``clip(S/phi, -1, 1)`` inside a boundary layer of width phi > 0,
    the usual cure for chattering at the price of a small steady error (:func:`smc_law`).

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
    k1 : float or array_like (8,)
        Diagonal gain K1 (1/s), > 0.
    k : float or array_like (8,)
        Switching gain K (m/s^2, rad/s^2), > 0; it must exceed the disturbance's bound.
    boundary_layer : float
        phi (m/s, rad/s), >= 0; 0 is the pure sign law.
    """

    law = smc_law

    class Config(LawConfig):
        """First-order sliding mode controller: K1 (1/s), switching gain K (m/s^2, rad/s^2), boundary
        layer phi (m/s, rad/s; 0: the sign law)."""

        kind: Literal["smc"] = "smc"
        k1: Gain = 8.0
        k: Gain = 5.0
        boundary_layer: NonNegativeReal = 0.0

    def __init__(self, model, **gains):
        c = self.configured(gains)
        self.k1, self.k = per_coordinate(c.k1), per_coordinate(c.k)
        self.boundary_layer = float(c.boundary_layer)
        super().__init__(model, params=PARAMS.pack(k1=self.k1, k=self.k, boundary_layer=self.boundary_layer))
