"""Backstepping controller (BC), Eq. (38) with ddx1d where the paper prints dx1d."""

from typing import Literal

import numpy as np

from ..model.dynamics import inverse_dynamics_into
from ..core.kernel import shipped_controller_law
from ..core.layout import layout
from ..core.numbers import Gain
from .base import CompiledController, LawConfig, per_coordinate

#: The law's parameters: K1, K2 (1/s) per coordinate.
PARAMS = layout("BacksteppingParams", k1=8, k2=8)


@shipped_controller_law
def bc_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """``F_QM = M (e1 + K1 e2 + K2 S + ddx1d) + h``; ``params`` in :data:`PARAMS`; no state."""
    v = np.empty(8)
    for i in range(8):
        e1 = x1d[i] - xi[i]
        e2 = dx1d[i] - dxi[i]
        k1 = params[PARAMS.k1 + i]
        s[i] = k1 * e1 + e2
        v[i] = e1 + k1 * e2 + params[PARAMS.k2 + i] * s[i] + ddx1d[i]
    inverse_dynamics_into(M, h, v, f_qm)
    return 0


class BacksteppingController(CompiledController):
    """``F_QM = g^-1 (e1 + K1 e2 + K2 S + ddx1d - f)`` with ``S = K1 e1 + e2``.

    With ``g^-1 = M`` and ``g^-1 f = -(V dxi + G)`` this is
    ``F_QM = M (e1 + K1 e2 + K2 S + ddx1d) + h`` (:func:`bc_law`).

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
    k1, k2 : float or array_like (8,)
        Diagonal gains (1/s), > 0; the paper uses 8 and 2.
    """

    law = bc_law

    class Config(LawConfig):
        """Backstepping controller (Eq. 38): gains K1, K2 (1/s), scalars or 8 values."""

        kind: Literal["bc"] = "bc"
        k1: Gain = 8.0
        k2: Gain = 2.0

    def __init__(self, model, **gains):
        c = self.configured(gains)
        self.k1, self.k2 = per_coordinate(c.k1), per_coordinate(c.k2)
        super().__init__(model, params=PARAMS.pack(k1=self.k1, k2=self.k2))
