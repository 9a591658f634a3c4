"""Backstepping-based super-twisting sliding mode controller (BSTSMC), Eqs. (21)-(26)."""

from typing import Literal

import numpy as np

from ..dynamics import inverse_dynamics_into
from ..kernel import controller_law
from ..numbers import Gain, PositiveReal
from .base import CompiledController, _Strict, gain_vector


@controller_law
def bstsmc_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, params, state, f_qm, s):
    """The paper's law sampled at ``Ts`` (explicit Euler of the integral).

    ``params = [K1 (8), rho1, rho2]``; ``state = z`` (8,), the integral of ``S/||S||``:
    ``v = K1 e2 + ddx1d + rho1 S/||S||^(1/2) + rho2 z``, ``F_QM = M v + h``, then
    ``z += Ts S/||S||`` (both terms 0 at S = 0).
    """
    norm2 = 0.0
    for i in range(8):
        s[i] = params[i] * (x1d[i] - xi[i]) + (dx1d[i] - dxi[i])
        norm2 += s[i] * s[i]
    norm = np.sqrt(norm2)
    root = np.sqrt(norm)
    rho1, rho2 = params[8], params[9]
    v = np.empty(8)
    for i in range(8):
        v[i] = params[i] * (dx1d[i] - dxi[i]) + ddx1d[i] + rho2 * state[i]
        if norm > 0.0:
            v[i] += rho1 * s[i] / root
    inverse_dynamics_into(M, h, v, f_qm)
    if norm > 0.0:
        for i in range(8):
            state[i] += Ts * s[i] / norm
    return 0


class SuperTwistingController(CompiledController):
    """``F_QM = g^-1 (K1 e2 + ddx1d - f) + g^-1 (rho1 S/||S||^(1/2) + rho2 z)``.

    ``S = K1 e1 + e2``; ``z`` is the super-twisting integral of ``S/||S||``, a
    controller state updated at the samples: ``z_{k+1} = z_k + T_s S_k/||S_k||``
    (``z_0 = 0``; ``S/||S||`` and ``S/||S||^(1/2)`` are 0 at ``S = 0``); :func:`bstsmc_law`.

    Parameters
    ----------
    model : tiltquad.dynamics.Dynamics
    k1 : float or array_like (8,)
        Diagonal gain K1 (1/s), > 0; the paper uses 8.
    rho1, rho2 : float
        Super-twisting gains, > 0; the paper uses 14.5 and 100.
    """

    law = bstsmc_law

    class Config(_Strict):
        """Super-twisting controller (Eqs. 21-26): K1 (1/s), rho1, rho2."""

        kind: Literal["bstsmc"] = "bstsmc"
        k1: Gain = 8.0
        rho1: PositiveReal = 14.5
        rho2: PositiveReal = 100.0

    @classmethod
    def from_config(cls, config, model, base_dir=None):
        return cls(model, k1=config.k1, rho1=config.rho1, rho2=config.rho2)

    def __init__(self, model, k1=8.0, rho1=14.5, rho2=100.0):
        self.k1 = gain_vector(k1, "controller.k1")
        for name, value in (("rho1", rho1), ("rho2", rho2)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"controller.{name}: must be finite and > 0, got {value}")
        self.rho1 = float(rho1)
        self.rho2 = float(rho2)
        super().__init__(model, params=np.concatenate([self.k1, [self.rho1, self.rho2]]), state=np.zeros(8))

    @property
    def z(self):
        """The super-twisting integral (8,) (the controller's state)."""
        return self.state

    def gain_conditions(self, disturbance_bound):
        """Which of the paper's sufficient conditions the gains meet for ``||Xi|| < d``.

        Eq. (27): ``rho1 > sqrt(2 rho2)`` and ``rho2 > 4 d``; Eq. (33), the relaxed one:
        ``rho1 > sqrt(2 rho2)`` and ``rho2 > d``. The paper's gains (14.5, 100) with its
        estimate d = 80 meet (33) only.

        Returns
        -------
        dict
            ``{"eq27": bool, "eq33": bool, "rho1_min": sqrt(2 rho2), "d": d}``.
        """
        d = float(disturbance_bound)
        if not (np.isfinite(d) and d >= 0):
            raise ValueError(f"disturbance_bound: must be finite and >= 0, got {disturbance_bound}")
        rho1_ok = self.rho1 > np.sqrt(2.0 * self.rho2)
        return {"eq27": bool(rho1_ok and self.rho2 > 4.0 * d), "eq33": bool(rho1_ok and self.rho2 > d),
                "rho1_min": float(np.sqrt(2.0 * self.rho2)), "d": d}
