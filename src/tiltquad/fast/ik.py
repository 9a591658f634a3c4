"""Compiled LM inverse kinematics of the Table II tool trajectory (Numba).

Mirrors :class:`tiltquad.reference.InverseKinematicsReference` with a
:class:`tiltquad.reference.HoverHelix`: the same LM steps (Eq. 9) to the same
tolerance, warm-started, and the same exact ``dx1d`` and ``ddx1d``.
"""

import numpy as np
from numba import njit

from ..multibody import PIN_ORDER
from .model import chain_tuple, cholesky_solve_into, fk_into, tool_jacobian, workspace


@njit(cache=True, error_model="numpy")
def _helix(prm, t, pos, vel, acc):
    cx, cy, r, z0, vz, w, a0, a1, a2, wa, t0 = prm
    if t < t0:
        pos[0], pos[1], pos[2] = cx + r, cy, z0
        for i in range(3, 6):
            pos[i] = 0.0
        for i in range(6):
            vel[i] = 0.0
            acc[i] = 0.0
        return
    tau = t - t0
    c, s = np.cos(w * tau), np.sin(w * tau)
    ca, sa = np.cos(wa * tau), np.sin(wa * tau)
    amp = (a0, a1, a2)
    pos[0], pos[1], pos[2] = cx + r * c, cy + r * s, z0 + vz * tau
    vel[0], vel[1], vel[2] = -r * w * s, r * w * c, vz
    acc[0], acc[1], acc[2] = -r * w * w * c, -r * w * w * s, 0.0
    for i in range(3):
        pos[3 + i] = amp[i] * sa
        vel[3 + i] = amp[i] * wa * ca
        acc[3 + i] = -amp[i] * wa * wa * sa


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
    s = -m33[2, 0]
    s = min(1.0, max(-1.0, s))
    phi, theta, psi = np.arctan2(m33[2, 1], m33[2, 2]), np.arcsin(s), np.arctan2(m33[1, 0], m33[0, 0])
    xe[3], xe[4], xe[5] = phi, theta, psi
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    for k in range(8):
        if jtype[k] == 0:
            J[0, k], J[1, k], J[2, k] = a[k, 0], a[k, 1], a[k, 2]
            J[3, k] = J[4, k] = J[5, k] = 0.0
        else:
            r0, r1, r2 = xe[0] - p[k, 0], xe[1] - p[k, 1], xe[2] - p[k, 2]
            J[0, k] = a[k, 1] * r2 - a[k, 2] * r1
            J[1, k] = a[k, 2] * r0 - a[k, 0] * r2
            J[2, k] = a[k, 0] * r1 - a[k, 1] * r0
            # Euler rates of the world angular velocity a_k: E^-1 with
            # E = [[cp ct, -sp, 0], [sp ct, cp, 0], [-st, 0, 1]]
            wx, wy, wz = a[k, 0], a[k, 1], a[k, 2]
            dphi = (cp * wx + sp * wy) / ct
            J[3, k] = dphi
            J[4, k] = -sp * wx + cp * wy
            J[5, k] = wz + st * dphi


@njit(cache=True, error_model="numpy")
def _jjt(J, lam2, out):
    """out = J J^T + lam2 I (6, 6) for J (6, 8)."""
    for i in range(6):
        for j in range(i, 6):
            s = 0.0
            for c in range(8):
                s += J[i, c] * J[j, c]
            out[i, j] = s
            out[j, i] = s
        out[i, i] += lam2


@njit(cache=True, error_model="numpy")
def _solve6(A, b, L, y, x):
    cholesky_solve_into(A, b, L, y, x)


@njit(cache=True, error_model="numpy")
def tabulate_helix(plant, prm, t, xi0, P, damping, tol, max_iter, x1d, dx1d, ddx1d, iters):
    """Fill the reference arrays (paper order); returns ``(valid, code, residual)``.

    Codes: 0 complete, 1 target outside the Euler chart, 2 not converged, 3 body pitch singular.
    """
    jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, R_tool, t_tool = plant
    ws = workspace()
    q = np.zeros(8)
    for i in range(8):
        q[P[i]] = xi0[i]
    pos = np.zeros(6)
    vel = np.zeros(6)
    acc = np.zeros(6)
    xe = np.zeros(6)
    Jc = np.zeros((6, 8))
    A = np.zeros((6, 6))
    L6 = np.zeros((6, 6))
    y6 = np.zeros(6)
    sol = np.zeros(6)
    eps = np.zeros(6)
    lam2 = damping * damping
    for k in range(t.shape[0]):
        _helix(prm, t[k], pos, vel, acc)
        finite = True
        for i in range(6):
            if not np.isfinite(pos[i]):
                finite = False
        if not finite or abs(pos[4]) >= np.pi / 2:
            return k, 1, np.nan
        residual = np.inf
        it = 0
        while True:
            _tool_jacobian_ws(plant, q, ws, xe, Jc)
            residual = 0.0
            for i in range(6):
                e = pos[i] - xe[i]
                if i >= 3:
                    e = (e + np.pi) % (2.0 * np.pi) - np.pi
                eps[i] = e
                residual = max(residual, abs(e))
            if residual < tol or not np.isfinite(residual) or it == max_iter:
                break
            _jjt(Jc, lam2, A)
            _solve6(A, eps, L6, y6, sol)
            for c in range(8):
                d = 0.0
                for i in range(6):
                    d += Jc[i, c] * sol[i]
                q[c] += d
            it += 1
        iters[k] = it
        if not residual < tol:
            return k, 2, residual
        if np.cos(q[4]) < 1e-6:
            return k, 3, residual
        # rates: dx1d = J^+ vel; ddx1d = J^+ (acc - dJ dx1d) + (I - J^+ J) dJ^T A^-1 vel
        _jjt(Jc, 0.0, A)
        Ainv_vel = np.zeros(6)
        _solve6(A, vel, L6, y6, Ainv_vel)
        v1 = Jc.T @ Ainv_vel
        _, _, dJ = tool_jacobian(jtype, axis, R_pl, t_pl, R_tool, t_tool, q, v1, True)
        r6 = acc - dJ @ v1
        u = np.zeros(6)
        _solve6(A, r6, L6, y6, u)
        b = dJ.T @ Ainv_vel
        Jb = Jc @ b
        ub = np.zeros(6)
        _solve6(A, Jb, L6, y6, ub)
        a1 = Jc.T @ u + b - Jc.T @ ub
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
    prm = (float(helix.center[0]), float(helix.center[1]), helix.radius, helix.z0, helix.climb_rate,
           helix.angular_rate, float(helix.attitude_amplitude[0]), float(helix.attitude_amplitude[1]),
           float(helix.attitude_amplitude[2]), helix.attitude_rate, helix.t_start)
    valid, code, residual = tabulate_helix(chain_tuple(pack(robot)), prm, np.asarray(t, float), np.asarray(xi0, float),
                                           PIN_ORDER.astype(np.int64), float(damping), float(tol), int(max_iterations),
                                           x1d, dx1d, ddx1d, iters)
    return x1d, dx1d, ddx1d, iters, valid, code, residual
