"""Tool-frame kinematics: pose, analytical Jacobian J_eta (Eq. 8) and LM inverse kinematics (Eq. 9).

Task coordinates are ``xi_e = [p_We (m, in F_W), Z-Y-X Euler angles of R_We (rad)]``.
"""

from dataclasses import dataclass

import numpy as np

from ..core.kernel import kernel
from ..core.linalg import cholesky_solve_into, gram_into
from .multibody import PIN_ORDER, MultibodyModel
from ..core.rotations import matrix_to_euler, world_rate_matrix, world_rate_matrix_dot


@kernel(inline=True)
def lm_error_into(target, xe, eps):
    """``eps = target - xe`` (6,) with the angles wrapped to [-pi, pi); returns ``max |eps|`` (NaN if any is)."""
    residual = 0.0
    for i in range(6):
        e = target[i] - xe[i]
        if i >= 3:
            e = (e + np.pi) % (2.0 * np.pi) - np.pi
        eps[i] = e
        if abs(e) > residual or e != e:
            residual = abs(e)
    return residual


@kernel(inline=True)
def lm_step_into(J, eps, lam2, A, L, y, sol, dq):
    """One Levenberg-Marquardt step (Eq. 9): ``dq = J^T (J J^T + lam2 I)^-1 eps`` (n,) into ``dq``.

    ``J`` (6, n), ``eps`` (6,); ``A``, ``L`` (6, 6), ``y``, ``sol`` (6,) are scratch.
    """
    gram_into(J, lam2, A)
    cholesky_solve_into(A, eps, L, y, sol)
    for c in range(J.shape[1]):
        d = 0.0
        for i in range(6):
            d += J[i, c] * sol[i]
        dq[c] = d


@kernel
def min_norm_velocity(J, vel, A, L, y):
    """``(A^-1 vel, dx1d = J^T A^-1 vel)`` with ``A = J J^T`` (left in ``A``): the minimum-norm rates of ``vel`` (6,)."""
    gram_into(J, 0.0, A)
    a_inv_vel = np.zeros(6)
    cholesky_solve_into(A, vel, L, y, a_inv_vel)
    return a_inv_vel, J.T @ a_inv_vel


@kernel
def min_norm_acceleration(J, dJ, A, L, y, a_inv_vel, v1, acc):
    """``ddx1d = J^+ (acc - dJ v1) + (I - J^+ J) dJ^T A^-1 vel``, the exact time derivative of ``J^+ vel``.

    ``A = J J^T`` as left by :func:`min_norm_velocity`, ``dJ`` (6, n) the Jacobian's rate along ``v1``.
    """
    r6 = acc - dJ @ v1
    u = np.zeros(6)
    cholesky_solve_into(A, r6, L, y, u)
    b = dJ.T @ a_inv_vel
    jb = J @ b
    ub = np.zeros(6)
    cholesky_solve_into(A, jb, L, y, ub)
    return J.T @ u + b - J.T @ ub


@dataclass(frozen=True)
class IKSolution:
    """Result of one inverse-kinematics solve.

    Attributes
    ----------
    xi : ndarray, shape (8,)
        Coordinates found (m, rad).
    iterations : int
        LM steps taken.
    residual : float
        Largest absolute component of ``eps = xi_e,d - xi_e(xi)`` at the end (m or rad).
    converged : bool
        Whether ``residual < tol``.
    """

    xi: np.ndarray
    iterations: int
    residual: float
    converged: bool


class Kinematics:
    """Tool pose and Jacobians of one robot.

    Parameters
    ----------
    robot : tiltquad.model.robot.Robot
    """

    def __init__(self, robot):
        self.robot = robot
        self.multibody = mb = MultibodyModel(robot)  # the robot's one Pinocchio model (its own Data)
        self._pin, self._model, self._data, self._frame = mb.pin, mb.model, mb.data, mb.tool_frame
        self._lwa = mb.pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def tool_pose(self, xi):
        """``(p_We (3,) m, R_We (3, 3))`` of the tool frame at ``xi`` (8,)."""
        pin = self._pin
        pin.framesForwardKinematics(self._model, self._data, xi[PIN_ORDER])
        oMf = self._data.oMf[self._frame]
        return oMf.translation.copy(), oMf.rotation.copy()

    def tool_coordinates(self, xi):
        """Task coordinates ``xi_e`` (6,) at ``xi`` (8,)."""
        p, R = self.tool_pose(xi)
        return np.concatenate([p, matrix_to_euler(R)])

    def coordinates_and_jacobian(self, xi):
        """``(xi_e (6,), J_eta (6, 8))`` at ``xi`` (8,), sharing one kinematics pass."""
        pin, model, data = self._pin, self._model, self._data
        pin.computeJointJacobians(model, data, xi[PIN_ORDER])
        pin.updateFramePlacement(model, data, self._frame)
        oMf = data.oMf[self._frame]
        eta_e = matrix_to_euler(oMf.rotation)
        J = pin.getFrameJacobian(model, data, self._frame, self._lwa)[:, PIN_ORDER]
        J[3:6] = np.linalg.solve(world_rate_matrix(eta_e), J[3:6])
        return np.concatenate([oMf.translation, eta_e]), J

    def jacobian(self, xi):
        """Analytical Jacobian ``J_eta`` (6, 8) with ``dxi_e = J_eta dxi``."""
        return self.coordinates_and_jacobian(xi)[1]

    def jacobian_and_rate(self, xi, dxi):
        """``(J_eta (6, 8), dJ_eta/dt (6, 8))`` at ``xi`` (8,) moving with ``dxi`` (8,).

        The rate is exact: Pinocchio's Jacobian time variation for the world
        velocity rows, and the derivative of the Euler-rate map for the angles.
        """
        pin, model, data = self._pin, self._model, self._data
        p = PIN_ORDER
        pin.computeJointJacobiansTimeVariation(model, data, xi[p], dxi[p])
        pin.updateFramePlacement(model, data, self._frame)
        eta_e = matrix_to_euler(data.oMf[self._frame].rotation)
        J0 = pin.getFrameJacobian(model, data, self._frame, self._lwa)[:, p]
        dJ0 = pin.getFrameJacobianTimeVariation(model, data, self._frame, self._lwa)[:, p]
        E = world_rate_matrix(eta_e)
        J, dJ = J0.copy(), dJ0.copy()
        J[3:6] = np.linalg.solve(E, J0[3:6])
        deta_e = J[3:6] @ dxi
        dE = world_rate_matrix_dot(eta_e, deta_e)
        dJ[3:6] = np.linalg.solve(E, dJ0[3:6] - dE @ J[3:6])
        return J, dJ


class LevenbergMarquardtIK:
    """Damped least-squares inverse kinematics, Eq. (9), iterated to convergence.

    Each step is ``dxi = J^T (J J^T + lam^2 I)^-1 eps`` with
    ``eps = xi_e,d - xi_e(xi)`` (angles wrapped to [-pi, pi)).

    Parameters
    ----------
    kinematics : Kinematics
    damping : float
        lambda, > 0 (the paper uses 1).
    tol : float
        Convergence when ``max |eps| < tol`` (m, rad).
    max_iterations : int
        Steps allowed per solve before it is declared unconverged.
    """

    def __init__(self, kinematics, damping=1.0, tol=1e-12, max_iterations=2000):
        if not damping > 0:
            raise ValueError(f"damping: must be > 0, got {damping}")
        self.kinematics = kinematics
        self.damping = float(damping)
        self.tol = float(tol)
        self.max_iterations = int(max_iterations)

    def solve(self, target, xi_init):
        """Solve for ``xi`` (8,) whose tool coordinates equal ``target`` (6,), from ``xi_init`` (8,)."""
        xi = np.array(xi_init, dtype=float)
        target = np.ascontiguousarray(target, dtype=float)
        lam2 = self.damping**2
        A, L, y, sol, eps, dq = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(8)
        residual = np.inf
        for it in range(self.max_iterations + 1):
            xi_e, J = self.kinematics.coordinates_and_jacobian(xi)
            residual = float(lm_error_into(target, xi_e, eps))
            if residual < self.tol or not np.isfinite(residual) or it == self.max_iterations:
                break
            lm_step_into(np.ascontiguousarray(J), eps, lam2, A, L, y, sol, dq)
            xi += dq
        return IKSolution(xi=xi, iterations=it, residual=residual, converged=residual < self.tol)
