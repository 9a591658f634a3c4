"""Rotor geometry, the allocation matrix A_c (Eq. 5) and the rotor wrench.

Rotor i sits at ``p_i = L [cos g_i, sin g_i, 0]`` in F_B and tilts by alpha_i
about its arm; its thrust direction is ``n_i = sin(alpha_i) t_i - cos(alpha_i) e_z``
with ``t_i = [-sin g_i, cos g_i, 0]``. The body wrench is ``F_Q = A_c F_w`` with
``F_w = [w_1^2 sin a_1, w_1^2 cos a_1, ...]`` (Eq. 7).
"""

import numpy as np

from ..core.kernel import kernel


def allocation_matrix(rotors):
    """Allocation matrix A_c, shape (6, 2n), built from the rotor geometry.

    Parameters
    ----------
    rotors : tiltquad.model.robot.Rotors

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


@kernel(inline=True)
def rotor_wrench_into(A_c, w, alpha, fw, out):
    """Body wrench ``F_Q = A_c F_w(w, alpha)`` (6,) into ``out``; ``fw`` (2n,) receives F_w.

    ``A_c`` (6, 2n); rotor speeds ``w`` (n,) rad/s; tilts ``alpha`` (n,) rad.
    """
    n = w.shape[0]
    for i in range(n):
        w2 = w[i] * w[i]
        fw[2 * i] = w2 * np.sin(alpha[i])
        fw[2 * i + 1] = w2 * np.cos(alpha[i])
    for r in range(6):
        s = 0.0
        for c in range(2 * n):
            s += A_c[r, c] * fw[c]
        out[r] = s


class Actuation:
    """Maps between rotor inputs ``(w, alpha)`` and the body wrench F_Q.

    Parameters
    ----------
    rotors : tiltquad.model.robot.Rotors
    """

    def __init__(self, rotors):
        self.rotors = rotors
        self.A_c = np.ascontiguousarray(allocation_matrix(rotors))
        self.A_c_pinv = np.ascontiguousarray(np.linalg.pinv(self.A_c))
        self._pinv = None

    def wrench(self, w, alpha):
        """Body wrench ``F_Q = A_c F_w`` (6,) of rotor speeds ``w`` (n,) (rad/s) and tilts ``alpha`` (n,) (rad)."""
        n = self.rotors.count
        w = np.ascontiguousarray(w, dtype=float)
        alpha = np.ascontiguousarray(alpha, dtype=float)
        if w.shape != (n,) or alpha.shape != (n,):
            raise ValueError(f"rotor inputs: need {n} speeds and {n} tilts, got {w.shape} and {alpha.shape}")
        out = np.empty(6)
        rotor_wrench_into(self.A_c, w, alpha, np.empty(2 * n), out)
        return out

    def allocate(self, wrench_B):
        """Pseudo-inverse allocation (Eqs. 34-36): ``(w (n,) rad/s, alpha (n,) rad)`` for ``F_Q`` (6,).

        See :class:`~tiltquad.actuation.allocation.PseudoInverse`, whose kernel this calls.
        """
        if self._pinv is None:
            from .allocation import PseudoInverse

            self._pinv = PseudoInverse(self)
        return self._pinv.allocate(wrench_B)
