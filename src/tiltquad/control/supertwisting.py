"""Backstepping-based super-twisting sliding mode controller (BSTSMC), Eqs. (21)-(26), and its variants.

The law is ``F_QM = M v + h`` with ``v = K1 e2 + ddx1d + u`` and the super-twisting input ``u``;
with it, each channel of ``S = K1 e1 + e2`` obeys ``dS_i/dt = -u_i - d_i`` (``d`` what the model
does not know: wind, mismatch, payload, the actuators' shortfall). Two discretizations of ``u``
at the sample time ``T`` and three ways to treat the integral when the actuators cannot deliver
(docs/supertwisting.md derives each and says what it does):

``discretization = "explicit"`` (the paper's)
    The vector law sampled with explicit Euler: ``u = rho1 S/|S|^(1/2) + rho2 z``,
    ``z <- z + T S/|S|`` (norms over the 8 channels; both terms 0 at S = 0).

``discretization = "implicit"``
    Per channel, the implicit Euler step of the super-twisting closed loop, predicted with the
    disturbance estimate the integral holds: solve ``s' + T rho1 |s'|^(1/2) sgn(s') + T^2 rho2 w = s``
    with ``w in Sgn(s')`` (``s'`` the predicted next value of ``S_i``; in closed form), then
    ``z_i <- z_i + T w`` and ``u_i = (s - s')/T + rho2 z_i``. Without disturbance ``S`` reaches 0
    exactly in finitely many samples and stays there; under a disturbance of slope at most ``L`` the
    steady ``|S_i|`` is at most ``L T^2``, the best any sampled law can do.

``anti_windup = "none" | "conditioned" | "clamp"``
    From the second sample on the law receives the generalized force the actuators could achieve
    at the previous sample; through its own input map of that sample (``v = M^-1 (F - h)``) it
    becomes the super-twisting input ``u_ach`` that was really applied. ``conditioned`` sets the
    integral to the value that would have produced it (``z += (u_ach - u)/rho2``: the conditioning
    technique of Seeber and Reichhartinger, Automatica 2020, one sample late); ``clamp`` (conditional
    integration) undoes the last integral step of each channel whose demand was not achieved and
    which that step pushed further.
"""

from typing import Literal

import numpy as np

from ..model.dynamics import inverse_dynamics_into
from ..core.kernel import kernel, shipped_controller_law
from ..core.layout import layout
from ..core.linalg import cholesky_solve_into
from ..core.numbers import Gain, PositiveReal
from .base import CompiledController, LawConfig, per_coordinate

#: Codes of the variants in the law's parameters.
DISCRETIZATIONS = {"explicit": 0, "implicit": 1}
ANTI_WINDUPS = {"none": 0, "conditioned": 1, "clamp": 2}

#: The law's parameters: K1 (1/s) per coordinate, rho1, rho2, and the codes of the discretization and
#: the anti-windup (:data:`DISCRETIZATIONS`, :data:`ANTI_WINDUPS`).
PARAMS = layout("SuperTwistingParams", k1=8, rho1=1, rho2=1, discretization=1, anti_windup=1)
#: The law's state: the integral z, then what the anti-windup needs of the previous sample: whether there
#: is one, its demanded super-twisting input u, integral step dz, v - u (p), h and M (row-major).
STATE = layout("SuperTwistingState", z=8, has=1, u=8, dz=8, p=8, h=8, M=64)


@kernel(inline=True)
def implicit_step(s, T, rho1, rho2):
    """The implicit super-twisting step of one channel: ``(s', w)`` with
    ``s' + T rho1 |s'|^(1/2) sgn(s') + T^2 rho2 w = s`` and ``w in Sgn(s')``.

    Inside the band ``|s| <= T^2 rho2``: ``s' = 0``, ``w = s / (T^2 rho2)``; outside, ``w = sgn(s)`` and
    ``s' = sgn(s) r^2`` with ``r`` the positive root of ``r^2 + T rho1 r + T^2 rho2 - |s| = 0``.
    """
    band = T * T * rho2
    if abs(s) <= band:
        return 0.0, s / band
    a = T * rho1
    r = 0.5 * (-a + np.sqrt(a * a + 4.0 * (abs(s) - band)))
    sg = 1.0 if s > 0.0 else -1.0
    return sg * r * r, sg


@kernel(inline=True)
def _windup_correction(params, state, achieved, Ts):
    """Condition or clamp the integral with what the actuators achieved at the previous sample."""
    rho2, mode = params[PARAMS.rho2], params[PARAMS.anti_windup]
    # the achieved force in the previous sample's channels: v_ach = M^-1 (F_ach - h), u_ach = v_ach - p
    M = np.empty((8, 8))
    rhs = np.empty(8)
    for i in range(8):
        rhs[i] = achieved[i] - state[STATE.h + i]
        for j in range(8):
            M[i, j] = state[STATE.M + 8 * i + j]
    v_ach = np.empty(8)
    cholesky_solve_into(M, rhs, np.empty((8, 8)), np.empty(8), v_ach)
    for i in range(8):
        miss = (v_ach[i] - state[STATE.p + i]) - state[STATE.u + i]  # achieved minus demanded input
        if mode == 1:
            state[STATE.z + i] += miss / rho2
        elif abs(miss) > 1e-9 * (1.0 + abs(state[STATE.u + i])) and miss * state[STATE.dz + i] < 0.0:
            state[STATE.z + i] -= state[STATE.dz + i]  # that step pushed the demand further from what was achieved


@shipped_controller_law
def bstsmc_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """The BSTSMC in the variant its parameters name (see the module).

    ``params`` in :data:`PARAMS`, ``state`` in :data:`STATE`.
    """
    rho1, rho2 = params[PARAMS.rho1], params[PARAMS.rho2]
    disc, mode = int(params[PARAMS.discretization]), int(params[PARAMS.anti_windup])
    if mode != 0 and state[STATE.has] > 0.0:
        _windup_correction(params, state, achieved, Ts)
    norm2 = 0.0
    for i in range(8):
        s[i] = params[PARAMS.k1 + i] * (x1d[i] - xi[i]) + (dx1d[i] - dxi[i])
        norm2 += s[i] * s[i]
    v = np.empty(8)
    dz = np.empty(8)
    if disc == 0:
        norm = np.sqrt(norm2)
        root = np.sqrt(norm)
        for i in range(8):
            v[i] = params[PARAMS.k1 + i] * (dx1d[i] - dxi[i]) + ddx1d[i] + rho2 * state[STATE.z + i]
            if norm > 0.0:
                v[i] += rho1 * s[i] / root
        inverse_dynamics_into(M, h, v, f_qm)
        for i in range(8):
            dz[i] = Ts * s[i] / norm if norm > 0.0 else 0.0
            if norm > 0.0:
                state[STATE.z + i] += dz[i]
    else:
        for i in range(8):
            s_next, w = implicit_step(s[i], Ts, rho1, rho2)
            dz[i] = Ts * w
            state[STATE.z + i] += dz[i]
            v[i] = params[PARAMS.k1 + i] * (dx1d[i] - dxi[i]) + ddx1d[i] + (s[i] - s_next) / Ts + rho2 * state[STATE.z + i]
        inverse_dynamics_into(M, h, v, f_qm)
    if mode != 0:  # what the next sample's correction needs of this one
        state[STATE.has] = 1.0
        for i in range(8):
            p = params[PARAMS.k1 + i] * (dx1d[i] - dxi[i]) + ddx1d[i]
            state[STATE.u + i] = v[i] - p
            state[STATE.p + i] = p
            state[STATE.dz + i] = dz[i]
            state[STATE.h + i] = h[i]
            for j in range(8):
                state[STATE.M + 8 * i + j] = M[i, j]
    return 0


class SuperTwistingController(CompiledController):
    """``F_QM = g^-1 (K1 e2 + ddx1d - f) + g^-1 (rho1 S/||S||^(1/2) + rho2 z)``, and its variants.

    ``S = K1 e1 + e2``; ``z`` is the super-twisting integral of ``S/||S||``, a
    controller state updated at the samples: ``z_{k+1} = z_k + T_s S_k/||S_k||``
    (``z_0 = 0``; ``S/||S||`` and ``S/||S||^(1/2)`` are 0 at ``S = 0``); :func:`bstsmc_law`.

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
    k1 : float or array_like (8,)
        Diagonal gain K1 (1/s), > 0; the paper uses 8.
    rho1, rho2 : float
        Super-twisting gains, > 0; the paper uses 14.5 and 100.
    discretization : {'explicit', 'implicit'}
        The paper's explicit vector law, or the implicit per-channel law (see the module).
    anti_windup : {'none', 'conditioned', 'clamp'}
        What the integral does when the actuators could not deliver (see the module).
    """

    law = bstsmc_law

    class Config(LawConfig):
        """Super-twisting controller (Eqs. 21-26): K1 (1/s), rho1 (m^(1/2)/s^(3/2), rad^(1/2)/s^(3/2)),
        rho2 (m/s^2, rad/s^2); the discretization ('explicit': the paper's; 'implicit') and the
        anti-windup ('none': the paper's; 'conditioned'; 'clamp') (docs/supertwisting.md)."""

        kind: Literal["bstsmc"] = "bstsmc"
        k1: Gain = 8.0
        rho1: PositiveReal = 14.5
        rho2: PositiveReal = 100.0
        discretization: Literal["explicit", "implicit"] = "explicit"
        anti_windup: Literal["none", "conditioned", "clamp"] = "none"

    def __init__(self, model, **gains):
        c = self.configured(gains)
        self.k1 = per_coordinate(c.k1)
        self.rho1, self.rho2 = float(c.rho1), float(c.rho2)
        self.discretization, self.anti_windup = c.discretization, c.anti_windup
        params = PARAMS.pack(k1=self.k1, rho1=self.rho1, rho2=self.rho2, discretization=DISCRETIZATIONS[c.discretization],
                             anti_windup=ANTI_WINDUPS[c.anti_windup])
        super().__init__(model, params=params, state=np.zeros(STATE.size))

    @property
    def variant(self):
        """``{"discretization": ..., "anti_windup": ...}``."""
        return {"discretization": self.discretization, "anti_windup": self.anti_windup}

    @property
    def z(self):
        """The super-twisting integral (8,)."""
        return self.state[STATE.slice("z")]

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
