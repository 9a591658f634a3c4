"""Compiled kinematics of the robot's kinematic chain (Numba).

The robot is a chain of eight one-degree-of-freedom joints in Pinocchio's
order ``[x, y, z, psi, theta, phi, q1, q2]`` (see :mod:`tiltquad.model.multibody`),
described by plain arrays (:class:`ChainModel`) packed from a
:class:`~tiltquad.model.robot.Robot`, so any parameters read from a file run on
the compiled path without code generation. Kernels here: joint frames,
the analytical tool Jacobian and its rate (for the compiled IK). The dynamics (M, h) of the compiled loop are in
:mod:`tiltquad.model.chain.manipulator`, specialised to this chain's structure.
Pinocchio stays the oracle: the tests compare every kernel with it.

All kernels take and return chain order; :data:`~tiltquad.model.multibody.PIN_ORDER`
converts to the paper's order.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from ...core.rotations import euler_of, rot_z, world_rate, world_rate_dot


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
    """The :class:`ChainModel` of a :class:`~tiltquad.model.robot.Robot` (same chain as :class:`~tiltquad.model.multibody.MultibodyModel`)."""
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
    """Scratch arrays for the chain kernels, allocated once per run.

    ``(R (8,3,3), p (8,3), a (8,3), tmp (4,3), m33 (3,3))``: joint frames (rotation,
    origin, axis in F_W), scratch rows and a 3x3 scratch.
    """
    return np.zeros((8, 3, 3)), np.zeros((8, 3)), np.zeros((8, 3)), np.zeros((4, 3)), np.zeros((3, 3))


@njit(cache=True, error_model="numpy", inline="always")
def fk_into(jtype, axis, R_pl, t_pl, q, ws):
    """Joint frames (R, p, a) of every joint in F_W, into ``ws``."""
    R, p, a, tmp, m33 = ws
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


@njit(cache=True, error_model="numpy")
def forward_kinematics(jtype, axis, R_pl, t_pl, q):
    """World rotation (8, 3, 3), origin (8, 3) and axis (8, 3) of every joint frame at ``q`` (8,)."""
    ws = workspace()
    fk_into(jtype, axis, R_pl, t_pl, q, ws)
    return ws[0], ws[1], ws[2]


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
    eta = np.array(euler_of(Re[0, 0], Re[1, 0], Re[2, 0], Re[2, 1], Re[2, 2]))
    J = np.zeros((6, 8))
    for k in range(8):
        if jtype[k] == 0:
            J[0:3, k] = a[k]
        else:
            J[0:3, k] = cross(a[k], pe - p[k])
            J[3:6, k] = a[k]
    dJ = np.zeros((6, 8))
    Jw = J[3:6].copy()
    E = np.array(world_rate(eta[1], eta[2]))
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
        dE = np.array(world_rate_dot(eta[1], eta[2], deta[1], deta[2]))
        dJ[3:6] = Einv @ (dJ[3:6] - dE @ J[3:6])
    xe = np.empty(6)
    xe[0:3] = pe
    xe[3:6] = eta
    return xe, J, dJ


def chain_tuple(model):
    """The arrays of a :class:`ChainModel` as the tuple the kernels take (contiguous)."""
    return tuple(np.ascontiguousarray(a) for a in model)
