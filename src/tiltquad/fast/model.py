"""Compiled rigid-body model of the robot's kinematic chain (Numba).

The robot is a chain of eight one-degree-of-freedom joints in Pinocchio's
order ``[x, y, z, psi, theta, phi, q1, q2]`` (see :mod:`tiltquad.multibody`),
described by plain arrays (:class:`ChainModel`) packed from a
:class:`~tiltquad.robot.Robot`, so any parameters read from a file run on
the compiled path without code generation. Kernels use world-frame
spatial algebra (composite inertias for M, Newton-Euler for ``h = V dxi + G``),
Cholesky for the accelerations, and the geometric tool Jacobian and its rate. Pinocchio stays the oracle: the tests
compare every kernel with it.

All kernels take and return chain order; :data:`~tiltquad.multibody.PIN_ORDER`
converts to the paper's order.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from ..multibody import PIN_ORDER
from ..rotations import rot_z

PRISMATIC, REVOLUTE = 0, 1


class ChainModel(NamedTuple):
    """The robot as arrays for the compiled kernels (chain order, SI units).

    Attributes
    ----------
    jtype : int64 (8,)
        0 prismatic, 1 revolute.
    axis : (8, 3)
        Joint axis in the joint frame (unit).
    R_pl, t_pl : (8, 3, 3), (8, 3)
        Placement of each joint frame in its parent's frame (before the joint moves).
    mass, com, inertia : (8,), (8, 3), (8, 3, 3)
        Body carried by each joint: mass (kg), centre of mass in the joint frame (m),
        inertia about the centre of mass in joint axes (kg m^2); zero for massless joints.
    gravity : (3,)
        Gravitational acceleration in F_W (m/s^2).
    R_tool, t_tool : (3, 3), (3,)
        Tool frame in the last joint's frame.
    """

    jtype: np.ndarray
    axis: np.ndarray
    R_pl: np.ndarray
    t_pl: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    R_tool: np.ndarray
    t_tool: np.ndarray


def pack(robot):
    """The :class:`ChainModel` of a :class:`~tiltquad.robot.Robot` (same chain as :class:`~tiltquad.multibody.MultibodyModel`)."""
    e = np.eye(3)
    jtype = np.array([0, 0, 0, 1, 1, 1, 1, 1], dtype=np.int64)
    axis = np.array([e[0], e[1], e[2], e[2], e[1], e[0], e[2], e[2]])
    R_pl = np.tile(np.eye(3), (8, 1, 1))
    t_pl = np.zeros((8, 3))
    mass = np.zeros(8)
    com = np.zeros((8, 3))
    inertia = np.zeros((8, 3, 3))
    arm = robot.arm
    R_pl[6] = arm.R_B0
    t_pl[6] = arm.base_position
    t_pl[7] = [arm.link1.length, 0.0, 0.0]
    mass[5], inertia[5] = robot.body.mass, np.diag(robot.body.inertia)
    for j, link in ((6, arm.link1), (7, arm.link2)):
        mass[j] = link.mass
        com[j] = [link.com_fraction * link.length, 0.0, 0.0]
        inertia[j] = np.diag(link.inertia)
    R_tool = rot_z(-arm.tool_angle) @ arm.R_B0.T
    t_tool = np.array([arm.link2.length, 0.0, 0.0])
    return ChainModel(jtype, axis, R_pl, t_pl, mass, com, inertia, np.array([0.0, 0.0, robot.gravity]),
                      R_tool, t_tool)


def to_chain(xi):
    """Paper order -> chain order (a copy)."""
    return np.ascontiguousarray(np.asarray(xi, dtype=float)[PIN_ORDER])


# Small fixed-size helpers written out: Numba's ``@`` calls BLAS, far too slow for 3x3.

@njit(cache=True, error_model="numpy", inline="always")
def cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True, error_model="numpy", inline="always")
def mat3(A, B, C):
    """C = A B for 3x3 arrays (C must not alias A or B)."""
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@njit(cache=True, error_model="numpy", inline="always")
def vec3(A, v, out):
    """out = A v for a 3x3 A."""
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]


@njit(cache=True, error_model="numpy")
def axis_rotation(u, angle, out):
    """out = rotation by ``angle`` about the unit axis ``u`` (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    x, y, z = u[0], u[1], u[2]
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * C, x * y * C - z * s, x * z * C + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * C + z * s, c + y * y * C, y * z * C - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * C - y * s, z * y * C + x * s, c + z * z * C


@njit(cache=True, error_model="numpy")
def workspace():
    """Scratch arrays for the kernels, allocated once per run.

    ``(R (8,3,3), p (8,3), a (8,3), I_w (8,3,3), tmp (8,3), M (8,8), h (8,), L (8,8), y (8,), m33 (3,3))``:
    joint frames (rotation, origin, axis in F_W), world inertias of the bodies, scratch rows,
    mass matrix, bias, Cholesky factor and vector, a 3x3 scratch.
    """
    return (np.zeros((8, 3, 3)), np.zeros((8, 3)), np.zeros((8, 3)), np.zeros((8, 3, 3)), np.zeros((8, 3)),
            np.zeros((8, 8)), np.zeros(8), np.zeros((8, 8)), np.zeros(8), np.zeros((3, 3)))


@njit(cache=True, error_model="numpy", inline="always")
def fk_into(jtype, axis, R_pl, t_pl, mass, inertia, q, ws):
    """Joint frames (R, p, a) and world inertias I_w of every massive body, into ``ws``."""
    R, p, a, I_w, tmp, m33 = ws[0], ws[1], ws[2], ws[3], ws[4], ws[9]
    Rb = tmp[0:3]  # a 3x3 view of scratch rows
    for j in range(8):
        if j == 0:
            for i in range(3):
                for k in range(3):
                    Rb[i, k] = R_pl[0, i, k]
                tmp[3, i] = t_pl[0, i]
        else:
            for i in range(3):
                for k in range(3):
                    Rb[i, k] = R[j - 1, i, 0] * R_pl[j, 0, k] + R[j - 1, i, 1] * R_pl[j, 1, k] + R[j - 1, i, 2] * R_pl[j, 2, k]
                tmp[3, i] = p[j - 1, i] + R[j - 1, i, 0] * t_pl[j, 0] + R[j - 1, i, 1] * t_pl[j, 1] + R[j - 1, i, 2] * t_pl[j, 2]
        for i in range(3):
            a[j, i] = Rb[i, 0] * axis[j, 0] + Rb[i, 1] * axis[j, 1] + Rb[i, 2] * axis[j, 2]
        if jtype[j] == 0:
            for i in range(3):
                p[j, i] = tmp[3, i] + a[j, i] * q[j]
                for k in range(3):
                    R[j, i, k] = Rb[i, k]
        else:
            for i in range(3):
                p[j, i] = tmp[3, i]
            ax = -1
            for k in range(3):
                if axis[j, k] == 1.0:
                    ax = k
            if ax >= 0 and axis[j, 0] + axis[j, 1] + axis[j, 2] == 1.0:
                # about a basis axis: only the two other columns turn
                c, s = np.cos(q[j]), np.sin(q[j])
                k1, k2 = (ax + 1) % 3, (ax + 2) % 3
                for i in range(3):
                    R[j, i, ax] = Rb[i, ax]
                    R[j, i, k1] = c * Rb[i, k1] + s * Rb[i, k2]
                    R[j, i, k2] = -s * Rb[i, k1] + c * Rb[i, k2]
            else:
                axis_rotation(axis[j], q[j], m33)
                for i in range(3):
                    for k in range(3):
                        R[j, i, k] = Rb[i, 0] * m33[0, k] + Rb[i, 1] * m33[1, k] + Rb[i, 2] * m33[2, k]
        if mass[j] != 0.0:
            for i in range(3):
                for k in range(3):
                    m33[i, k] = R[j, i, 0] * inertia[j, 0, k] + R[j, i, 1] * inertia[j, 1, k] + R[j, i, 2] * inertia[j, 2, k]
            for i in range(3):
                for k in range(3):
                    I_w[j, i, k] = m33[i, 0] * R[j, k, 0] + m33[i, 1] * R[j, k, 1] + m33[i, 2] * R[j, k, 2]


@njit(cache=True, error_model="numpy", inline="always")
def cholesky_solve_into(M, b, L, y, x):
    """Solve ``M x = b`` for symmetric positive definite M (n, n); L and y are scratch.

    L's diagonal holds the reciprocals of the Cholesky factor's diagonal.
    """
    n = M.shape[0]
    for i in range(n):
        for j in range(i + 1):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = 1.0 / np.sqrt(s)
            else:
                L[i, j] = s * L[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s * L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s * L[i, i]


@njit(cache=True, error_model="numpy")
def forward_kinematics(jtype, axis, R_pl, t_pl, q):
    """World rotation (8, 3, 3), origin (8, 3) and axis (8, 3) of every joint frame at ``q`` (8,)."""
    ws = workspace()
    fk_into(jtype, axis, R_pl, t_pl, np.zeros(8), ws[3], q, ws)
    return ws[0], ws[1], ws[2]


@njit(cache=True, error_model="numpy", inline="always")
def matrix_to_euler(R):
    s = -R[2, 0]
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    return np.array([np.arctan2(R[2, 1], R[2, 2]), np.arcsin(s), np.arctan2(R[1, 0], R[0, 0])])


@njit(cache=True, error_model="numpy")
def world_rate_matrix(eta):
    ct, st = np.cos(eta[1]), np.sin(eta[1])
    cp, sp = np.cos(eta[2]), np.sin(eta[2])
    return np.array([[cp * ct, -sp, 0.0], [sp * ct, cp, 0.0], [-st, 0.0, 1.0]])


@njit(cache=True, error_model="numpy")
def world_rate_matrix_dot(eta, deta):
    ct, st = np.cos(eta[1]), np.sin(eta[1])
    cp, sp = np.cos(eta[2]), np.sin(eta[2])
    dth, dps = deta[1], deta[2]
    return np.array([[-sp * ct * dps - cp * st * dth, -cp * dps, 0.0],
                     [cp * ct * dps - sp * st * dth, -sp * dps, 0.0],
                     [-ct * dth, 0.0, 0.0]])


@njit(cache=True, error_model="numpy")
def tool_jacobian(jtype, axis, R_pl, t_pl, R_tool, t_tool, q, qd, with_rate):
    """``(xi_e (6,), J (6, 8), dJ/dt (6, 8))`` of the analytical tool Jacobian, chain-order columns.

    ``dJ/dt`` is along ``qd`` and only computed when ``with_rate``.
    """
    R, p, a = forward_kinematics(jtype, axis, R_pl, t_pl, q)
    pe = np.empty(3)
    vec3(R[7], t_tool, pe)
    pe += p[7]
    Re = np.empty((3, 3))
    mat3(R[7], R_tool, Re)
    eta = matrix_to_euler(Re)
    J = np.zeros((6, 8))
    for k in range(8):
        if jtype[k] == 0:
            J[0:3, k] = a[k]
        else:
            J[0:3, k] = cross(a[k], pe - p[k])
            J[3:6, k] = a[k]
    dJ = np.zeros((6, 8))
    Jw = J[3:6].copy()
    E = world_rate_matrix(eta)
    Einv = np.linalg.inv(E)
    J[3:6] = Einv @ Jw
    if with_rate:
        # velocities of the joint origins and frames
        w = np.zeros((8, 3))
        v = np.zeros((8, 3))
        w_prev = np.zeros(3)
        v_prev = np.zeros(3)
        p_prev = np.zeros(3)
        for j in range(8):
            vj = v_prev + cross(w_prev, p[j] - p_prev)
            if jtype[j] == 0:
                vj = vj + a[j] * qd[j]
                w[j] = w_prev
            else:
                w[j] = w_prev + a[j] * qd[j]
            v[j] = vj
            w_prev, v_prev, p_prev = w[j], v[j], p[j]
        ve = v[7] + cross(w[7], pe - p[7])
        for k in range(8):
            wp = w[k - 1] if k > 0 else np.zeros(3)
            da = cross(wp, a[k])
            if jtype[k] == 0:
                dJ[0:3, k] = da
            else:
                dJ[0:3, k] = cross(da, pe - p[k]) + cross(a[k], ve - v[k])
                dJ[3:6, k] = da
        deta = J[3:6] @ qd
        dE = world_rate_matrix_dot(eta, deta)
        dJ[3:6] = Einv @ (dJ[3:6] - dE @ J[3:6])
    xe = np.empty(6)
    xe[0:3] = pe
    xe[3:6] = eta
    return xe, J, dJ


@njit(cache=True, error_model="numpy")
def tool_from_frames(ws, R_tool, t_tool, out):
    """Tool coordinates (6,) into ``out`` from the joint frames already in ``ws``."""
    R, p, m33 = ws[0], ws[1], ws[9]
    for i in range(3):
        out[i] = p[7, i] + R[7, i, 0] * t_tool[0] + R[7, i, 1] * t_tool[1] + R[7, i, 2] * t_tool[2]
        for k in range(3):
            m33[i, k] = R[7, i, 0] * R_tool[0, k] + R[7, i, 1] * R_tool[1, k] + R[7, i, 2] * R_tool[2, k]
    eta = matrix_to_euler(m33)
    out[3], out[4], out[5] = eta[0], eta[1], eta[2]


@njit(cache=True, error_model="numpy")
def tool_coordinates_ws(jtype, axis, R_pl, t_pl, mass, inertia, R_tool, t_tool, q, ws, out):
    """Tool coordinates (6,) into ``out`` at ``q`` (recomputes the joint frames in ``ws``)."""
    fk_into(jtype, axis, R_pl, t_pl, mass, inertia, q, ws)
    tool_from_frames(ws, R_tool, t_tool, out)


@njit(cache=True, error_model="numpy")
def spatial_workspace():
    """Scratch for :func:`dynamics_into`: ``(S (8,6), I_b (8,6,6), C (6,6), F (8,6), V (8,6), A (8,6), f (8,6), u (4,6))``."""
    return (np.zeros((8, 6)), np.zeros((8, 6, 6)), np.zeros((6, 6)), np.zeros((8, 6)), np.zeros((8, 6)),
            np.zeros((8, 6)), np.zeros((8, 6)), np.zeros((4, 6)))


@njit(cache=True, error_model="numpy", inline="always")
def _mcross(V, U, out):
    """Spatial motion cross product ``out = V x_m U`` for 6-vectors [w; v]."""
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    u0, u1, u2, u3, u4, u5 = U[0], U[1], U[2], U[3], U[4], U[5]
    out[0] = w1 * u2 - w2 * u1
    out[1] = w2 * u0 - w0 * u2
    out[2] = w0 * u1 - w1 * u0
    out[3] = w1 * u5 - w2 * u4 + v1 * u2 - v2 * u1
    out[4] = w2 * u3 - w0 * u5 + v2 * u0 - v0 * u2
    out[5] = w0 * u4 - w1 * u3 + v0 * u1 - v1 * u0


@njit(cache=True, error_model="numpy", inline="always")
def dynamics_into(jtype, mass, com, gravity, qd, ws, sws):
    """M (ws[5]) and h = V qd + G (ws[6]) by world-frame spatial algebra (after :func:`fk_into`).

    Spatial vectors are Plucker coordinates at the world origin: motion [w; v_O],
    force [n_O; f]. Joint j has motion subspace ``S_j = [a_j; p_j x a_j]``
    (revolute) or ``[0; a_j]`` (prismatic). ``M_ij = S_i . (C_j S_j)`` for
    ``i <= j`` with ``C_j`` the composite inertia of the bodies at or after
    joint j; ``h`` from Newton-Euler with the base accelerating at ``-g``.
    """
    R, p, a, I_w, M, h = ws[0], ws[1], ws[2], ws[3], ws[5], ws[6]
    S, Ib, C, F, V, A, f, u = sws
    for j in range(8):
        if jtype[j] == 0:
            S[j, 0] = S[j, 1] = S[j, 2] = 0.0
            S[j, 3], S[j, 4], S[j, 5] = a[j, 0], a[j, 1], a[j, 2]
        else:
            S[j, 0], S[j, 1], S[j, 2] = a[j, 0], a[j, 1], a[j, 2]
            S[j, 3] = p[j, 1] * a[j, 2] - p[j, 2] * a[j, 1]
            S[j, 4] = p[j, 2] * a[j, 0] - p[j, 0] * a[j, 2]
            S[j, 5] = p[j, 0] * a[j, 1] - p[j, 1] * a[j, 0]
        m = mass[j]
        if m != 0.0:
            c0 = p[j, 0] + R[j, 0, 0] * com[j, 0] + R[j, 0, 1] * com[j, 1] + R[j, 0, 2] * com[j, 2]
            c1 = p[j, 1] + R[j, 1, 0] * com[j, 0] + R[j, 1, 1] * com[j, 1] + R[j, 1, 2] * com[j, 2]
            c2 = p[j, 2] + R[j, 2, 0] * com[j, 0] + R[j, 2, 1] * com[j, 1] + R[j, 2, 2] * com[j, 2]
            # I_c + m [c]x [c]x^T = I_c + m (|c|^2 1 - c c^T)
            cc = c0 * c0 + c1 * c1 + c2 * c2
            cv = (c0, c1, c2)
            for r in range(3):
                for k in range(3):
                    Ib[j, r, k] = I_w[j, r, k] - m * cv[r] * cv[k]
                Ib[j, r, r] += m * cc
            # m [c]x (top right) and its transpose (bottom left)
            Ib[j, 0, 3], Ib[j, 0, 4], Ib[j, 0, 5] = 0.0, -m * c2, m * c1
            Ib[j, 1, 3], Ib[j, 1, 4], Ib[j, 1, 5] = m * c2, 0.0, -m * c0
            Ib[j, 2, 3], Ib[j, 2, 4], Ib[j, 2, 5] = -m * c1, m * c0, 0.0
            for r in range(3):
                for k in range(3):
                    Ib[j, 3 + r, k] = Ib[j, k, 3 + r]
                    Ib[j, 3 + r, 3 + k] = 0.0
                Ib[j, 3 + r, 3 + r] = m
    # M: composite inertias from the tip down
    C[:, :] = 0.0
    for j in range(7, -1, -1):
        if mass[j] != 0.0:
            for r in range(6):
                for k in range(6):
                    C[r, k] += Ib[j, r, k]
        for r in range(6):
            s = 0.0
            for k in range(6):
                s += C[r, k] * S[j, k]
            F[j, r] = s
        for i in range(j + 1):
            s = 0.0
            for r in range(6):
                s += S[i, r] * F[j, r]
            M[i, j] = s
            M[j, i] = s
    # h: velocities and bias accelerations from the base up
    Vp = u[0]
    Ap = u[1]
    tmp = u[2]
    for r in range(6):
        Vp[r] = 0.0
        Ap[r] = 0.0
    Ap[3], Ap[4], Ap[5] = -gravity[0], -gravity[1], -gravity[2]
    for j in range(8):
        for r in range(6):
            tmp[r] = S[j, r] * qd[j]
        _mcross(Vp, tmp, u[3])
        for r in range(6):
            V[j, r] = Vp[r] + tmp[r]
            A[j, r] = Ap[r] + u[3, r]
        Vp = V[j]
        Ap = A[j]
    # body forces f = I A + V x_f (I V), summed from the tip down and projected on each joint
    for r in range(6):
        tmp[r] = 0.0  # running sum of body forces
    for j in range(7, -1, -1):
        if mass[j] != 0.0:
            IV = u[3]
            for r in range(6):
                s1 = 0.0
                s2 = 0.0
                for k in range(6):
                    s1 += Ib[j, r, k] * A[j, k]
                    s2 += Ib[j, r, k] * V[j, k]
                f[j, r] = s1
                IV[r] = s2
            w0, w1, w2, v0, v1, v2 = V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5]
            n0, n1, n2, g0, g1, g2 = IV[0], IV[1], IV[2], IV[3], IV[4], IV[5]
            f[j, 0] += w1 * n2 - w2 * n1 + v1 * g2 - v2 * g1
            f[j, 1] += w2 * n0 - w0 * n2 + v2 * g0 - v0 * g2
            f[j, 2] += w0 * n1 - w1 * n0 + v0 * g1 - v1 * g0
            f[j, 3] += w1 * g2 - w2 * g1
            f[j, 4] += w2 * g0 - w0 * g2
            f[j, 5] += w0 * g1 - w1 * g0
            for r in range(6):
                tmp[r] += f[j, r]
        s = 0.0
        for r in range(6):
            s += S[j, r] * tmp[r]
        h[j] = s


@njit(cache=True, error_model="numpy")
def model_terms(jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, q, qd, ws, sws):
    """Joint frames, M (ws[5]) and h (ws[6]) at ``q, qd`` (chain order), one compiled unit."""
    fk_into(jtype, axis, R_pl, t_pl, mass, inertia, q, ws)
    dynamics_into(jtype, mass, com, gravity, qd, ws, sws)


@njit(cache=True, error_model="numpy")
def mass_and_bias(jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, q, qd):
    """``(M (8, 8), h (8,))`` at ``q, qd`` in chain order (the kernels of the compiled loop)."""
    ws = workspace()
    model_terms(jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, q, qd, ws, spatial_workspace())
    return ws[5].copy(), ws[6].copy()


@njit(cache=True, error_model="numpy")
def forward_dynamics(jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, q, qd, tau):
    """Accelerations ``M^-1 (tau - h)`` (8,) in chain order (the kernels of the compiled loop)."""
    ws = workspace()
    model_terms(jtype, axis, R_pl, t_pl, mass, com, inertia, gravity, q, qd, ws, spatial_workspace())
    rhs = tau - ws[6]
    out = np.zeros(8)
    cholesky_solve_into(ws[5], rhs, ws[7], ws[8], out)
    return out
