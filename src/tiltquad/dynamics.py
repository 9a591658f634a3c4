"""Equations of motion, Eq. (1): ``M(xi) ddxi + V(xi, dxi) dxi + G(xi) = F_QM + F_ext``.

All vectors use the paper's coordinates ``xi = [x, y, z, phi, theta, psi, q1, q2]``
(m, rad) and rates (m/s, rad/s). M and ``h = V dxi + G`` come from Pinocchio.
"""

import numpy as np

from .multibody import PIN_ORDER, MultibodyModel
from .rotations import body_rate_matrix, euler_to_matrix


class Dynamics:
    """Rigid-body dynamics of the robot in the paper's coordinates.

    Parameters
    ----------
    robot : tiltquad.robot.Robot
    """

    def __init__(self, robot):
        self.robot = robot
        self.multibody = MultibodyModel(robot)
        self._pin = self.multibody.pin
        self._model = self.multibody.model
        self._data = self.multibody.data

    def mass_matrix(self, xi):
        """Inertia matrix M(xi), shape (8, 8), symmetric positive definite (kg, kg m, kg m^2)."""
        p = PIN_ORDER
        M = self._pin.crba(self._model, self._data, xi[p])
        M = np.triu(M) + np.triu(M, 1).T
        return M[np.ix_(p, p)]

    def bias(self, xi, dxi):
        """``h = V(xi, dxi) dxi + G(xi)``, shape (8,) (N, N m)."""
        p = PIN_ORDER
        return self._pin.nonLinearEffects(self._model, self._data, xi[p], dxi[p])[p]

    def gravity(self, xi):
        """Gravity term G(xi), shape (8,) (N, N m)."""
        p = PIN_ORDER
        return self._pin.computeGeneralizedGravity(self._model, self._data, xi[p])[p]

    def mass_and_bias(self, xi, dxi):
        """``(M(xi), h(xi, dxi))`` in one call; see :meth:`mass_matrix` and :meth:`bias`."""
        return self.mass_matrix(xi), self.bias(xi, dxi)

    def forward(self, xi, dxi, force):
        """Generalized accelerations ``ddxi = M^-1 (force - h)``, shape (8,).

        Parameters
        ----------
        xi, dxi : ndarray, shape (8,)
            Coordinates (m, rad) and rates (m/s, rad/s).
        force : ndarray, shape (8,)
            Total generalized force ``F_QM + F_ext`` (N, N m).
        """
        p = PIN_ORDER
        return self._pin.aba(self._model, self._data, xi[p], dxi[p], force[p])[p]

    def kinetic_energy(self, xi, dxi):
        """Kinetic energy ``dxi^T M dxi / 2`` (J)."""
        return 0.5 * dxi @ self.mass_matrix(xi) @ dxi

    def potential_energy(self, xi):
        """Gravitational potential energy relative to z = 0 (J); z points down."""
        p = PIN_ORDER
        return self._pin.computePotentialEnergy(self._model, self._data, xi[p])


def generalized_force(xi, wrench_B, tau_link):
    """Map a body wrench and joint torques to generalized forces, Eq. (3) made exact.

    Parameters
    ----------
    xi : ndarray, shape (8,)
        Coordinates; only the Euler angles are used.
    wrench_B : ndarray, shape (6,)
        ``F_Q = [f_B, tau_B]``: force (N) and torque about the body origin (N m) in F_B.
    tau_link : ndarray, shape (2,)
        Joint torques (N m).

    Returns
    -------
    ndarray, shape (8,)
        ``F_QM = [R_WB f_B, T(eta)^T tau_B, tau_link]``.
    """
    eta = xi[3:6]
    out = np.empty(8)
    out[0:3] = euler_to_matrix(eta) @ wrench_B[0:3]
    out[3:6] = body_rate_matrix(eta).T @ wrench_B[3:6]
    out[6:8] = tau_link
    return out


def body_wrench(xi, f_qm):
    """Inverse of :func:`generalized_force`: ``(F_Q (6,), tau_link (2,))`` from ``F_QM (8,)``.

    Raises
    ------
    numpy.linalg.LinAlgError
        At the Euler singularity ``cos(theta) = 0``.
    """
    eta = xi[3:6]
    wrench = np.empty(6)
    wrench[0:3] = euler_to_matrix(eta).T @ f_qm[0:3]
    wrench[3:6] = np.linalg.solve(body_rate_matrix(eta).T, f_qm[3:6])
    return wrench, np.array(f_qm[6:8], dtype=float)
