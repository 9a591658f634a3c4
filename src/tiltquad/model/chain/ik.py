"""Compiled LM inverse kinematics of the Table II tool trajectory (Numba).

The same kernels as :class:`tiltquad.model.reference.InverseKinematicsReference`'s Python path
(the helix, the LM error and step, the minimum-norm rates), composed around the compiled
chain kinematics of :mod:`tiltquad.model.chain.model` instead of Pinocchio's.
"""

import numpy as np
from numba import njit

from ..kinematics import lm_error_into, lm_step_into, min_norm_acceleration, min_norm_velocity
from ..multibody import PIN_ORDER
from ..trajectories import helix_into
from ...core.rotations import euler_of, euler_rates_of_world
from ...core.status import SINGULARITY_COS, IKStop
from .model import chain_tuple, fk_into, tool_jacobian, workspace

_OUTSIDE, _NOT_CONVERGED, _SINGULAR = int(IKStop.OUTSIDE_CHART), int(IKStop.NOT_CONVERGED), int(IKStop.SINGULAR_BODY)


@njit(cache=True, error_model="numpy")
def _tool_jacobian_ws(plant, q, ws, xe, J):
    """Tool coordinates (6,) and analytical Jacobian (6, 8), chain-order columns, into ``xe`` and ``J``."""
    jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, R_tool, t_tool = plant
    fk_into(jtype, axis, R_pl, t_pl, q, ws)
    R, p, a, _, m33 = ws
    for i in range(3):
        xe[i] = p[7, i] + R[7, i, 0] * t_tool[0] + R[7, i, 1] * t_tool[1] + R[7, i, 2] * t_tool[2]
        for k in range(3):
            m33[i, k] = R[7, i, 0] * R_tool[0, k] + R[7, i, 1] * R_tool[1, k] + R[7, i, 2] * R_tool[2, k]
    phi, theta, psi = euler_of(m33[0, 0], m33[1, 0], m33[2, 0], m33[2, 1], m33[2, 2])
    xe[3], xe[4], xe[5] = phi, theta, psi
    for k in range(8):
        if jtype[k] == 0:
            J[0, k], J[1, k], J[2, k] = a[k, 0], a[k, 1], a[k, 2]
            J[3, k] = J[4, k] = J[5, k] = 0.0
        else:
            r0, r1, r2 = xe[0] - p[k, 0], xe[1] - p[k, 1], xe[2] - p[k, 2]
            J[0, k] = a[k, 1] * r2 - a[k, 2] * r1
            J[1, k] = a[k, 2] * r0 - a[k, 0] * r2
            J[2, k] = a[k, 0] * r1 - a[k, 1] * r0
            # the Euler rates of the world angular velocity a_k
            J[3, k], J[4, k], J[5, k] = euler_rates_of_world(theta, psi, a[k, 0], a[k, 1], a[k, 2])


@njit(cache=True, error_model="numpy")
def tabulate_helix(plant, prm, t, xi0, P, damping, tol, max_iter, x1d, dx1d, ddx1d, iters):
    """Fill the reference arrays (paper order); returns ``(valid, code, residual)`` (:class:`~tiltquad.core.status.IKStop`)."""
    jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, R_tool, t_tool = plant
    ws = workspace()
    q = np.zeros(8)
    for i in range(8):
        q[P[i]] = xi0[i]
    pos, vel, acc = np.zeros(6), np.zeros(6), np.zeros(6)
    xe, Jc = np.zeros(6), np.zeros((6, 8))
    A, L6, y6, sol, eps, dq = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(8)
    lam2 = damping * damping
    for k in range(t.shape[0]):
        helix_into(prm, t[k], pos, vel, acc)
        finite = True
        for i in range(6):
            if not np.isfinite(pos[i]):
                finite = False
        if not finite or abs(pos[4]) >= np.pi / 2:
            return k, _OUTSIDE, np.nan
        residual = np.inf
        it = 0
        while True:
            _tool_jacobian_ws(plant, q, ws, xe, Jc)
            residual = lm_error_into(pos, xe, eps)
            if residual < tol or not np.isfinite(residual) or it == max_iter:
                break
            lm_step_into(Jc, eps, lam2, A, L6, y6, sol, dq)
            for c in range(8):
                q[c] += dq[c]
            it += 1
        iters[k] = it
        if not residual < tol:
            return k, _NOT_CONVERGED, residual
        if np.cos(q[4]) < SINGULARITY_COS:
            return k, _SINGULAR, residual
        a_inv_vel, v1 = min_norm_velocity(Jc, vel, A, L6, y6)
        _, _, dJ = tool_jacobian(jtype, axis, R_pl, t_pl, R_tool, t_tool, q, v1, True)
        a1 = min_norm_acceleration(Jc, dJ, A, L6, y6, a_inv_vel, v1, acc)
        for i in range(8):
            x1d[k, i] = q[P[i]]
            dx1d[k, i] = v1[P[i]]
            ddx1d[k, i] = a1[P[i]]
    return t.shape[0], 0, 0.0


def tabulate(robot, helix, t, xi0, damping, tol, max_iterations):
    """Compiled IK reference of ``helix`` (a HoverHelix) on times ``t``: ``(x1d, dx1d, ddx1d, iterations, valid, code, residual)``."""
    from .model import pack

    n = len(t)
    x1d, dx1d, ddx1d = (np.full((n, 8), np.nan) for _ in range(3))
    iters = np.zeros(n, dtype=np.int64)
    from ...core.compile_cache import compile_note

    with compile_note(tabulate_helix, "the inverse kinematics"):
        valid, code, residual = tabulate_helix(chain_tuple(pack(robot)), helix.params, np.asarray(t, float),
                                               np.asarray(xi0, float), PIN_ORDER.astype(np.int64), float(damping),
                                               float(tol), int(max_iterations), x1d, dx1d, ddx1d, iters)
    return x1d, dx1d, ddx1d, iters, valid, code, residual
