"""Equations of motion, Eq. (1): ``M(xi) ddxi + V(xi, dxi) dxi + G(xi) = F_QM + F_ext``.

All vectors use the paper's coordinates ``xi = [x, y, z, phi, theta, psi, q1, q2]``
(m, rad) and rates (m/s, rad/s). M and ``h = V dxi + G`` come from Pinocchio.
"""

import numpy as np

from ..core.kernel import kernel
from .multibody import PIN_ORDER, MultibodyModel
from ..core.rotations import body_rate_inverse, euler_matrix


class Dynamics:
    """Rigid-body dynamics of the robot in the paper's coordinates.

    Parameters
    ----------
    robot : tiltquad.model.robot.Robot
    """

    def __init__(self, robot):
        self.robot = robot
        self.multibody = MultibodyModel(robot)
        self._pin = self.multibody.pin
        self._model = self.multibody.model
        self._data = self.multibody.data
        self._reorder = np.ix_(PIN_ORDER, PIN_ORDER)
        self._lower = np.tril_indices(len(PIN_ORDER), -1)

    def mass_matrix(self, xi):
        """Inertia matrix M(xi), shape (8, 8), symmetric positive definite (kg, kg m, kg m^2)."""
        M = self._pin.crba(self._model, self._data, xi[PIN_ORDER])  # its upper triangle; the lower copied from it
        M[self._lower] = M.T[self._lower]
        return M[self._reorder]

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

    def tool_jacobian(self, xi):
        """``(p_WE (3,) m, J (3, 8))``: the tool tip's position and translational Jacobian (``v_WE = J dxi``,
        paper order) at ``xi``, by Pinocchio (the oracle of the compiled
        :func:`~tiltquad.model.chain.manipulator.tool_jacobian_into`)."""
        pin, p = self._pin, PIN_ORDER
        q = np.ascontiguousarray(xi[p], dtype=float)
        frame = self.multibody.tool_frame
        pin.computeJointJacobians(self._model, self._data, q)
        pin.updateFramePlacements(self._model, self._data)
        J = pin.getFrameJacobian(self._model, self._data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        return self._data.oMf[frame].translation.copy(), J[:, p]

    def kinetic_energy(self, xi, dxi):
        """Kinetic energy ``dxi^T M dxi / 2`` (J)."""
        return 0.5 * dxi @ self.mass_matrix(xi) @ dxi

    def potential_energy(self, xi):
        """Gravitational potential energy relative to z = 0 (J); z points down."""
        p = PIN_ORDER
        return self._pin.computePotentialEnergy(self._model, self._data, xi[p])


@kernel(inline=True)
def generalized_force_into(R, a4, wrench_B, tau_link, out):
    """``F_QM = [R_WB f_B, T(eta)^T tau_B, tau_link]`` (8,) into ``out``: Eq. (3) made exact.

    ``R`` is R_WB (row tuples) and ``a4 = (-sin psi, cos psi, 0)`` the theta axis in F_W: the body
    torque is turned to F_W and projected on each Euler joint's world axis (z_W for psi, a4 for
    theta, x_B for phi), which is ``T^T tau_B``. ``wrench_B = [f_B (N), tau_B (N m)]`` (6,) in F_B.
    """
    f = (R[0][0] * wrench_B[0] + R[0][1] * wrench_B[1] + R[0][2] * wrench_B[2],
         R[1][0] * wrench_B[0] + R[1][1] * wrench_B[1] + R[1][2] * wrench_B[2],
         R[2][0] * wrench_B[0] + R[2][1] * wrench_B[1] + R[2][2] * wrench_B[2])
    m = (R[0][0] * wrench_B[3] + R[0][1] * wrench_B[4] + R[0][2] * wrench_B[5],
         R[1][0] * wrench_B[3] + R[1][1] * wrench_B[4] + R[1][2] * wrench_B[5],
         R[2][0] * wrench_B[3] + R[2][1] * wrench_B[4] + R[2][2] * wrench_B[5])
    out[0], out[1], out[2] = f[0], f[1], f[2]
    out[3] = R[0][0] * m[0] + R[1][0] * m[1] + R[2][0] * m[2]
    out[4] = a4[0] * m[0] + a4[1] * m[1] + a4[2] * m[2]
    out[5] = m[2]
    out[6], out[7] = tau_link[0], tau_link[1]


@kernel(inline=True)
def body_wrench_into(R, Tinv, f_qm, wrench_B, tau_link):
    """Inverse of :func:`generalized_force_into`: ``F_Q = [R_WB^T f, T^-T tau]`` (6,) and ``tau_link`` (2,).

    ``R`` is R_WB and ``Tinv`` is ``T(eta)^-1`` (row tuples, see :mod:`tiltquad.core.rotations`); at the
    Euler singularity ``cos(theta) = 0`` the torques are not finite.
    """
    for i in range(3):
        wrench_B[i] = R[0][i] * f_qm[0] + R[1][i] * f_qm[1] + R[2][i] * f_qm[2]
        wrench_B[3 + i] = Tinv[0][i] * f_qm[3] + Tinv[1][i] * f_qm[4] + Tinv[2][i] * f_qm[5]
    tau_link[0], tau_link[1] = f_qm[6], f_qm[7]


@kernel(inline=True)
def inverse_dynamics_into(M, h, v, out):
    """``F_QM = M v + h`` (8,) into ``out`` for an acceleration ``v`` (8,); ``M`` (8, 8) and ``h`` (8,) paper order.

    Each row is summed in the dynamics' own joint order (:data:`~tiltquad.model.multibody.PIN_ORDER`),
    so the compiled path gives the same digits whether it holds M in that order or in the paper's.
    """
    for i in range(8):
        acc = h[i]
        for jj in range(8):
            j = CHAIN[jj]
            acc += M[i, j] * v[j]
        out[i] = acc


#: Paper index of each position of the dynamics' joint order (as a tuple: a compile-time constant).
CHAIN = tuple(int(i) for i in PIN_ORDER)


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
        ``F_QM = [R_WB f_B, T(eta)^T tau_B, tau_link]`` (:func:`generalized_force_into`).
    """
    phi, theta, psi = float(xi[3]), float(xi[4]), float(xi[5])
    out = np.empty(8)
    generalized_force_into(euler_matrix(phi, theta, psi), (-np.sin(psi), np.cos(psi), 0.0),
                           np.ascontiguousarray(wrench_B, dtype=float), np.ascontiguousarray(tau_link, dtype=float),
                           out)
    return out


def body_wrench(xi, f_qm):
    """Inverse of :func:`generalized_force`: ``(F_Q (6,), tau_link (2,))`` from ``F_QM (8,)``.

    At the Euler singularity ``cos(theta) = 0`` the torques are not finite.
    """
    phi, theta, psi = float(xi[3]), float(xi[4]), float(xi[5])
    wrench, tau = np.empty(6), np.empty(2)
    body_wrench_into(euler_matrix(phi, theta, psi), body_rate_inverse(phi, theta),
                     np.ascontiguousarray(f_qm, dtype=float), wrench, tau)
    return wrench, tau
