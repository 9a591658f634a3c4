"""Z-Y-X Euler angles and rotation matrices (MODEL.md, "Frames and coordinates").

Angles are ``eta = [phi, theta, psi]`` (rad), ``R_WB = Rz(psi) Ry(theta) Rx(phi)``.
"""

import numpy as np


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


def euler_to_matrix(eta):
    """Rotation matrix ``Rz(psi) Ry(theta) Rx(phi)`` of ``eta = [phi, theta, psi]``."""
    phi, theta, psi = eta
    return rot_z(psi) @ rot_y(theta) @ rot_x(phi)


def matrix_to_euler(R):
    """Z-Y-X Euler angles ``[phi, theta, psi]`` (rad) of a rotation matrix (3, 3).

    ``theta`` is in [-pi/2, pi/2]; at ``|theta| = pi/2`` the split between
    ``phi`` and ``psi`` is not unique.
    """
    theta = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    phi = np.arctan2(R[2, 1], R[2, 2])
    psi = np.arctan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def body_rate_matrix(eta):
    """``T(eta)`` with ``w_WB_B = T(eta) d(eta)/dt``, shape (3, 3)."""
    phi, theta, _ = eta
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def world_rate_matrix(eta):
    """``E(eta) = R(eta) T(eta)`` with ``w_WB_W = E(eta) d(eta)/dt``, shape (3, 3)."""
    _, theta, psi = eta
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array([[cp * ct, -sp, 0.0], [sp * ct, cp, 0.0], [-st, 0.0, 1.0]])


def world_rate_matrix_dot(eta, deta):
    """Time derivative of :func:`world_rate_matrix` along ``deta`` (rad/s), shape (3, 3)."""
    _, theta, psi = eta
    _, dtheta, dpsi = deta
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [-sp * ct * dpsi - cp * st * dtheta, -cp * dpsi, 0.0],
            [cp * ct * dpsi - sp * st * dtheta, -sp * dpsi, 0.0],
            [-ct * dtheta, 0.0, 0.0],
        ]
    )


def wrap_angle(a):
    """Angles wrapped to [-pi, pi) (rad), any shape."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
