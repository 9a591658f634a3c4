"""Z-Y-X Euler angles and rotation matrices (docs/model.md, "Frames and coordinates").

Angles are ``eta = [phi, theta, psi]`` (rad), ``R_WB = Rz(psi) Ry(theta) Rx(phi)``;
``w_WB_B = T(eta) deta/dt`` and ``w_WB_W = E(eta) deta/dt``.

Each map is one kernel (compiled, tuples in and out, so compiled callers keep the values in
registers); the functions without a leading underscore are the numpy-facing forms of the same
kernels. ``rot_x``/``rot_y``/``rot_z`` build fixed geometry (arm mounts, the tool frame).
"""

import numpy as np

from .kernel import kernel


@kernel(inline=True)
def euler_matrix(phi, theta, psi):
    """``R = Rz(psi) Ry(theta) Rx(phi)`` as three row tuples."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return ((cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
            (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
            (-st, ct * sf, ct * cf))


@kernel(inline=True)
def euler_of(r00, r10, r20, r21, r22):
    """``(phi, theta, psi)`` of a rotation matrix from the five entries the Z-Y-X angles need.

    ``theta`` is in [-pi/2, pi/2] (``r20`` is clipped to [-1, 1] against rounding); at
    ``|theta| = pi/2`` the split between ``phi`` and ``psi`` is not unique.
    """
    s = -r20
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    return np.arctan2(r21, r22), np.arcsin(s), np.arctan2(r10, r00)


@kernel(inline=True)
def body_rate_inverse(phi, theta):
    """``T(eta)^-1`` (rows), with ``deta/dt = T^-1 w_WB_B``; singular at cos(theta) = 0."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    tt = st / ct
    return ((1.0, sf * tt, cf * tt), (0.0, cf, -sf), (0.0, sf / ct, cf / ct))


@kernel(inline=True)
def euler_rates_of_world(theta, psi, wx, wy, wz):
    """``deta/dt = E(eta)^-1 w`` for a world angular velocity ``w`` (rad/s): ``(dphi, dtheta, dpsi)``."""
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    dphi = (cp * wx + sp * wy) / ct
    return dphi, -sp * wx + cp * wy, wz + st * dphi


@kernel(inline=True)
def world_rate(theta, psi):
    """``E(eta)`` (rows) with ``w_WB_W = E deta/dt``."""
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return ((cp * ct, -sp, 0.0), (sp * ct, cp, 0.0), (-st, 0.0, 1.0))


@kernel(inline=True)
def world_rate_dot(theta, psi, dtheta, dpsi):
    """Time derivative of :func:`world_rate` along ``(dtheta, dpsi)`` (rad/s), rows."""
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return ((-sp * ct * dpsi - cp * st * dtheta, -cp * dpsi, 0.0),
            (cp * ct * dpsi - sp * st * dtheta, -sp * dpsi, 0.0),
            (-ct * dtheta, 0.0, 0.0))


@kernel(inline=True)
def body_rate(phi, theta):
    """``T(eta)`` (rows) with ``w_WB_B = T deta/dt``."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return ((1.0, 0.0, -st), (0.0, cf, sf * ct), (0.0, -sf, cf * ct))


# --- numpy-facing forms ----------------------------------------------------------------------------

def _angles(eta):
    phi, theta, psi = (float(v) for v in eta)
    return phi, theta, psi


def euler_to_matrix(eta):
    """Rotation matrix ``Rz(psi) Ry(theta) Rx(phi)`` (3, 3) of ``eta = [phi, theta, psi]`` (rad)."""
    return np.array(euler_matrix(*_angles(eta)))


def matrix_to_euler(R):
    """Z-Y-X Euler angles ``[phi, theta, psi]`` (rad) of a rotation matrix (3, 3); see :func:`euler_of`."""
    R = np.asarray(R, dtype=float)
    return np.array(euler_of(R[0, 0], R[1, 0], R[2, 0], R[2, 1], R[2, 2]))


def body_rate_matrix(eta):
    """``T(eta)`` with ``w_WB_B = T(eta) d(eta)/dt``, shape (3, 3)."""
    phi, theta, _ = _angles(eta)
    return np.array(body_rate(phi, theta))


def world_rate_matrix(eta):
    """``E(eta) = R(eta) T(eta)`` with ``w_WB_W = E(eta) d(eta)/dt``, shape (3, 3)."""
    _, theta, psi = _angles(eta)
    return np.array(world_rate(theta, psi))


def world_rate_matrix_dot(eta, deta):
    """Time derivative of :func:`world_rate_matrix` along ``deta`` (rad/s), shape (3, 3)."""
    _, theta, psi = _angles(eta)
    _, dtheta, dpsi = _angles(deta)
    return np.array(world_rate_dot(theta, psi, dtheta, dpsi))


def rot_x(a):
    """Rotation about x by ``a`` rad, shape (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    """Rotation about y by ``a`` rad, shape (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    """Rotation about z by ``a`` rad, shape (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_angle(a):
    """Angles wrapped to [-pi, pi) (rad), any shape."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
