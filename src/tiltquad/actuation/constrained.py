"""The constrained allocation, compiled: the feasible commands whose wrench is closest to the demand.

Each rotor's command is the vector ``v_i = (s_i, c_i) = w_i^2 (sin alpha_i, cos alpha_i)``
(its column pair of ``F_w``), and the body wrench is ``A_c F_w``. For the next sample, rotor i
may take the ``v_i`` with

- tilt in ``[lo_i, hi_i]``: the tilt range, cut to ``alpha_del +- rate * horizon`` around the tilt
  the servo delivers now (a command farther away moves a rate-limited servo exactly as one at
  that distance does; ``horizon`` defaults to the servo time constant): two half-planes
  through the origin;
- speed at most ``w_max``: the disk ``|v_i| <= w_max^2``, replaced over the arc ``[lo_i, hi_i]`` by
  the inscribed polygon of facets no wider than ``facet_angle`` (a full circle, when the tilt is
  not limited, is cut into :data:`MAX_FACETS` facets);
- speed at least ``w_min``: ``|v_i| >= w_min^2`` is not convex; it becomes the half-plane
  ``d(alpha_p) . v_i >= w_min^2`` with ``d(a) = (sin a, cos a)`` and ``alpha_p`` the delivered
  tilt (the tilt the pseudo-inverse asks for, cut into the arc, at the first sample), which
  implies ``|v_i| >= w_min^2``.

The program ``min |W (A_c F_w - F_Q)|^2 + eps |F_w - pinv(A_c) F_Q|^2`` over that polygon product
is a QP of 2n unknowns, solved by :func:`tiltquad.core.linalg.solve_qp_into` (the small ``eps`` term
makes it strictly convex and puts its unconstrained minimum at the pseudo-inverse solution); when
the pseudo-inverse solution already meets the limits (true disk, true minimum speed, the arc) it
is returned unchanged.

What the polygon costs: each rotor's thrust is capped at ``w_max^2 cos(delta / 2)`` at worst
(``delta`` the widest facet), so ``cos(delta / 2)`` times any exactly feasible command is feasible
here: the weighted wrench error exceeds the exact convex program's by at most
``(1 - cos(delta / 2))`` times the exact program's weighted wrench, 0.125 % for the default
``facet_angle`` of 0.1 rad (``tests/test_constrained.py`` checks it on random demands against
:class:`~tiltquad.actuation.exact.ExactAllocation`, which solves the same program with the true disk).
"""

from typing import Literal, Optional

import numpy as np

from ..core.kernel import kernel, shipped_allocation_law
from ..core.layout import layout
from ..core.linalg import solve_qp_into
from ..core.numbers import NonNegativeReal, PositiveReal
from .actuators import ActuatorModel
from .allocation import CompiledAllocation, _Strict, pinv_pair, speed_and_tilt

#: The law's parameters: the rotor count, the wrench's weights (6,), the regularization eps, the facet
#: angle (rad), the speed range w_lo, w_hi (rad/s), the tilt range a_lo, a_hi (rad), the tilt's step
#: bound delta (rad; inf: none), the QP's tolerance ((rad/s)^2) and the facets per rotor at most.
PARAMS = layout("ConstrainedParams", n=1, weights=6, eps=1, facet_angle=1, w_lo=1, w_hi=1, a_lo=1, a_hi=1, delta=1,
                tol=1, max_facets=1)
#: Facets of one rotor's polygon at most (a full circle of tilt is cut into this many).
MAX_FACETS = 32
#: Iterations of the QP at most (each adds one constraint; a solve takes a handful).
MAX_ITER = 200


@kernel(inline=True)
def rotor_arc(params, alpha_now, alpha_pinv):
    """``(lo, hi, full, alpha_p)``: the tilt arc a rotor may take next, whether it is the whole circle,
    and the tilt the minimum-speed half-plane is linearised about (rad)."""
    lo, hi = params[PARAMS.a_lo], params[PARAMS.a_hi]
    delta = params[PARAMS.delta]
    if np.isfinite(delta) and np.isfinite(alpha_now):
        lo, hi = max(lo, alpha_now - delta), min(hi, alpha_now + delta)
    full = not (np.isfinite(lo) and np.isfinite(hi))
    if full:
        lo, hi = -np.pi, np.pi
    if np.isfinite(alpha_now):
        alpha_p = min(max(alpha_now, lo), hi)
    else:
        alpha_p = min(max(alpha_pinv, lo), hi)
    return lo, hi, full, alpha_p


@kernel(inline=True)
def n_facets(params, lo, hi):
    """Facets of the polygon over the arc ``[lo, hi]`` (at least 1, at most the cap)."""
    m = int(np.ceil((hi - lo) / params[PARAMS.facet_angle] - 1e-12))
    return min(max(m, 1), int(params[PARAMS.max_facets]))


@kernel(inline=True)
def _within(params, s, c, lo, hi, full, alpha_p):
    """Whether ``v = (s, c)`` meets the true limits: the arc, ``|v| <= w_max^2``, ``|v| >= w_min^2``
    (as its half-plane) -- to the QP's tolerance."""
    tol = params[PARAMS.tol]
    whi2 = params[PARAMS.w_hi] * params[PARAMS.w_hi]
    wlo2 = params[PARAMS.w_lo] * params[PARAMS.w_lo]
    if np.isfinite(whi2) and s * s + c * c > whi2 * whi2 * (1.0 + 1e-12):
        return False
    if wlo2 > 0.0 and np.sin(alpha_p) * s + np.cos(alpha_p) * c < wlo2 - tol:
        return False
    if not full:
        if np.cos(lo) * s - np.sin(lo) * c < -tol or -np.cos(hi) * s + np.sin(hi) * c < -tol:
            return False
    return True


@shipped_allocation_law
def constrained_law(wrench, w_now, alpha_now, params, data, w, alpha):
    """The constrained allocation (see the module); returns 0, or 1 when the QP failed and each rotor's
    pseudo-inverse command was cut into its own polygon instead (feasible, not optimal).

    ``data`` rows (2n columns): ``A_c`` (6), ``pinv(A_c)^T`` (6), ``H^-1`` (2n), ``G^T`` (6) with the
    program's linear term ``g = -G F_Q``.
    """
    n = int(params[PARAMS.n])
    n2 = 2 * n
    fw = np.empty(n2)
    for i in range(n):
        fw[2 * i], fw[2 * i + 1] = pinv_pair(data, 6, wrench, i)
        w[i], alpha[i] = speed_and_tilt(fw[2 * i], fw[2 * i + 1])
    lo = np.empty(n)
    hi = np.empty(n)
    ap = np.empty(n)
    full = np.empty(n, np.bool_)
    ok = True
    for i in range(n):
        lo[i], hi[i], full[i], ap[i] = rotor_arc(params, alpha_now[i], alpha[i])
        if not _within(params, fw[2 * i], fw[2 * i + 1], lo[i], hi[i], full[i], ap[i]):
            ok = False
    if ok:
        return 0
    # the QP: constraint rows c . F_w <= d, each acting on one rotor's pair of unknowns
    m_max = n * (int(params[PARAMS.max_facets]) + 3)
    C = np.zeros((m_max, n2))
    d = np.zeros(m_max)
    m = 0
    whi2 = params[PARAMS.w_hi] * params[PARAMS.w_hi]
    wlo2 = params[PARAMS.w_lo] * params[PARAMS.w_lo]
    for i in range(n):
        s, c = 2 * i, 2 * i + 1
        if not full[i]:
            C[m, s], C[m, c], d[m] = -np.cos(lo[i]), np.sin(lo[i]), 0.0  # tilt >= lo
            C[m + 1, s], C[m + 1, c], d[m + 1] = np.cos(hi[i]), -np.sin(hi[i]), 0.0  # tilt <= hi
            m += 2
        if np.isfinite(whi2):
            nf = n_facets(params, lo[i], hi[i])
            step = (hi[i] - lo[i]) / nf
            for j in range(nf):
                phi = lo[i] + (j + 0.5) * step
                C[m, s], C[m, c], d[m] = np.sin(phi), np.cos(phi), whi2 * np.cos(0.5 * step)
                m += 1
        if wlo2 > 0.0:
            C[m, s], C[m, c], d[m] = -np.sin(ap[i]), -np.cos(ap[i]), -wlo2
            m += 1
    g = np.zeros(n2)
    for col in range(n2):
        acc = 0.0
        for r in range(6):
            acc += data[12 + n2 + r, col] * wrench[r]
        g[col] = -acc
    x = np.empty(n2)
    code = solve_qp_into(data[12:12 + n2], g, C, d, m, params[PARAMS.tol], MAX_ITER, x)
    status = 0
    if code < 0:  # fall back: each rotor's pinv command, scaled into its own polygon (feasible)
        status = 1
        for i in range(n):
            x[2 * i], x[2 * i + 1] = fw[2 * i], fw[2 * i + 1]
        for r in range(m):
            i = 0
            while C[r, 2 * i] == 0.0 and C[r, 2 * i + 1] == 0.0:
                i += 1
            v = C[r, 2 * i] * x[2 * i] + C[r, 2 * i + 1] * x[2 * i + 1]
            if v > d[r]:  # move onto the violated facet along its normal
                nn = C[r, 2 * i] ** 2 + C[r, 2 * i + 1] ** 2
                x[2 * i] -= (v - d[r]) * C[r, 2 * i] / nn
                x[2 * i + 1] -= (v - d[r]) * C[r, 2 * i + 1] / nn
    for i in range(n):
        w[i], alpha[i] = speed_and_tilt(x[2 * i], x[2 * i + 1])
    return status


class ConstrainedAllocation(CompiledAllocation):
    """The constrained allocation on both paths (see the module for the program and its cost).

    Parameters
    ----------
    actuation : tiltquad.actuation.Actuation
        The controller side's rotor model.
    actuators : tiltquad.model.robot.Actuators
        The limits it allocates within.
    weights : array_like (6,)
        Weight of each wrench component ``[fx, fy, fz, mx, my, mz]`` (1/N, 1/(N m)): the program
        gives up the low-weight components first (default: forces 1, torques 10).
    facet_angle : float
        Widest facet of the polygon that replaces the speed disk (rad), in (0, 0.5].
    tilt_horizon : float or None
        The rate wedge's half-width is ``tilt_rate_max * tilt_horizon`` (s); None: the servo
        time constant.
    sample_time : float
        The controller period (s), the shortest horizon allowed.
    """

    class Config(_Strict):
        """The feasible commands whose wrench is closest to the demand (weighted), a compiled QP:
        weights of [fx, fy, fz, mx, my, mz], the polygon's widest facet (rad) and the tilt-rate
        wedge's horizon (s; default: the servo time constant)."""

        method: Literal["constrained"] = "constrained"
        weights: tuple[PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal] = (
            1.0, 1.0, 1.0, 10.0, 10.0, 10.0)
        facet_angle: PositiveReal = 0.1
        tilt_horizon: Optional[NonNegativeReal] = None

    @classmethod
    def from_config(cls, config, actuation, actuators, sample_time=1e-3):
        return cls(actuation, actuators, config.weights, config.facet_angle, config.tilt_horizon, sample_time)

    def __init__(self, actuation, actuators, weights=(1.0, 1.0, 1.0, 10.0, 10.0, 10.0), facet_angle=0.1,
                 tilt_horizon=None, sample_time=1e-3):
        self.actuation, self.actuators = actuation, actuators
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.shape != (6,) or not np.all(np.isfinite(self.weights)) or np.any(self.weights <= 0):
            raise ValueError(f"allocation.weights: need 6 finite positive weights, got {weights}")
        if not 0 < facet_angle <= 0.5:
            raise ValueError(f"allocation.facet_angle: must be in (0, 0.5] rad, got {facet_angle}")
        model = ActuatorModel(actuators, actuation.rotors.count)
        a_lo, a_hi = model.a_lo, model.a_hi
        if np.isfinite(a_lo) and a_hi - a_lo >= 2 * np.pi - 1e-9:
            a_lo, a_hi = -np.inf, np.inf  # the whole circle: no tilt limit
        if np.isfinite(a_lo) and a_hi - a_lo >= np.pi:
            raise ValueError("the constrained allocation needs a tilt range narrower than pi (or the whole circle): "
                             "narrow robot.actuators.alpha_min/alpha_max, or set [allocation] method = \"pinv\"")
        widest = facet_angle if np.isfinite(a_lo) else max(facet_angle, 2 * np.pi / MAX_FACETS)
        if np.isfinite(model.w_hi) and model.w_lo >= model.w_hi * np.sqrt(np.cos(0.5 * widest)):
            raise ValueError(f"allocation: w_min is too close to w_max for the polygon's facets of {widest:.3g} rad: "
                             "need w_min < w_max sqrt(cos(facet / 2))")
        #: The widest facet of the polygon (rad): the weighted wrench lost is at most 1 - cos(widest / 2).
        self.widest_facet = widest
        horizon = model.ts if tilt_horizon is None else max(float(tilt_horizon), float(sample_time))
        delta = model.rate * horizon if np.isfinite(model.rate) and model.ts > 0 else np.inf
        self.delta = delta
        A = actuation.A_c
        n2 = A.shape[1]
        W2 = np.diag(self.weights**2)
        Q = 2.0 * A.T @ W2 @ A
        # The regularization eps |F_w - pinv(A_c) F_Q|^2 makes the program strictly convex (A_c has a
        # null space) with its unconstrained minimum at the pseudo-inverse solution; eps is 1e-4 of
        # the weighted wrench's weakest curvature, which keeps H well conditioned for the solver.
        curvature = np.linalg.eigvalsh(Q)
        eps = 1e-4 * curvature[curvature > 1e-12 * curvature.max()].min()
        H = Q + 2.0 * eps * np.eye(n2)
        scale = model.w_hi**2 if np.isfinite(model.w_hi) else 1e6  # constraint units: (rad/s)^2
        params = PARAMS.pack(n=actuation.rotors.count, weights=self.weights, eps=eps, facet_angle=facet_angle,
                             w_lo=model.w_lo, w_hi=model.w_hi, a_lo=a_lo, a_hi=a_hi, delta=delta, tol=1e-12 * scale,
                             max_facets=MAX_FACETS)
        # the program's linear term is g = -G F_Q with G = 2 A^T W^2 + 2 eps pinv(A_c): its rows are stored
        data = np.vstack([A, actuation.A_c_pinv.T, np.linalg.inv(H), (2.0 * A.T @ W2 + 2.0 * eps * actuation.A_c_pinv).T])
        super().__init__(constrained_law, actuation.rotors.count, params=params, data=data)
