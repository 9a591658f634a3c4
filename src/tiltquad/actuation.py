"""Rotor geometry, the allocation matrix A_c (Eq. 5) and pseudo-inverse allocation.

Rotor i sits at ``p_i = L [cos g_i, sin g_i, 0]`` in F_B and tilts by alpha_i
about its arm; its thrust direction is ``n_i = sin(alpha_i) t_i - cos(alpha_i) e_z``
with ``t_i = [-sin g_i, cos g_i, 0]``. The body wrench is ``F_Q = A_c F_w`` with
``F_w = [w_1^2 sin a_1, w_1^2 cos a_1, ...]`` (Eq. 7).
"""

import numpy as np


def allocation_matrix(rotors):
    """Allocation matrix A_c, shape (6, 2n), built from the rotor geometry.

    Parameters
    ----------
    rotors : tiltquad.robot.Rotors

    Returns
    -------
    ndarray, shape (6, 2n)
        Column ``2i`` maps ``w_i^2 sin(alpha_i)`` and column ``2i + 1`` maps
        ``w_i^2 cos(alpha_i)`` to ``[f_B (N), tau_B (N m)]``.
    """
    L, kf, kd = rotors.arm_length, rotors.kf, rotors.kd
    cols = []
    for g, s in zip(rotors.azimuth, rotors.spin):
        p = L * np.array([np.cos(g), np.sin(g), 0.0])
        t = np.array([-np.sin(g), np.cos(g), 0.0])
        for direction in (t, np.array([0.0, 0.0, -1.0])):
            force = kf * direction
            torque = np.cross(p, force) + s * kd * direction
            cols.append(np.concatenate([force, torque]))
    return np.array(cols).T


class Actuation:
    """Maps between rotor inputs ``(w, alpha)`` and the body wrench F_Q.

    Parameters
    ----------
    rotors : tiltquad.robot.Rotors
    """

    def __init__(self, rotors):
        self.rotors = rotors
        self.A_c = allocation_matrix(rotors)
        self.A_c_pinv = np.linalg.pinv(self.A_c)

    def wrench(self, w, alpha):
        """Body wrench ``F_Q = A_c F_w`` (6,) of rotor speeds ``w`` (n,) (rad/s) and tilts ``alpha`` (n,) (rad)."""
        w2 = np.asarray(w) ** 2
        f_w = np.empty(2 * len(w2))
        f_w[0::2] = w2 * np.sin(alpha)
        f_w[1::2] = w2 * np.cos(alpha)
        return self.A_c @ f_w

    def allocate(self, wrench_B):
        """Pseudo-inverse allocation (Eqs. 34-36): ``(w (n,) rad/s, alpha (n,) rad)`` for ``F_Q`` (6,).

        ``F_w = pinv(A_c) F_Q``; ``w_i^2 = hypot(F_w[2i], F_w[2i+1])`` and
        ``alpha_i = atan2(F_w[2i], F_w[2i+1])`` (0-based indices), so that
        ``A_c F_w(w, alpha) = F_Q`` exactly.
        """
        f_w = self.A_c_pinv @ wrench_B
        s, c = f_w[0::2], f_w[1::2]
        return np.sqrt(np.hypot(s, c)), np.arctan2(s, c)
