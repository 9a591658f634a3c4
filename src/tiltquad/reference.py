"""Joint-space references ``x1d(t), dx1d(t), ddx1d(t)`` for the controllers.

Two kinds ship: a constant set-point (stabilization, Sec. IV-A) and a tool
trajectory turned into joint space by the LM inverse kinematics (tracking,
Sec. IV-B). Both are tabulated on the controller's sample grid before a run
as a :class:`ReferenceTable`; a new kind is a class with a ``tabulate`` method.
"""

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .rotations import wrap_angle


class ReferenceSample(NamedTuple):
    """Joint-space reference at one instant: three arrays of shape (8,) (m, rad; per s; per s^2)."""

    x1d: np.ndarray
    dx1d: np.ndarray
    ddx1d: np.ndarray


@dataclass
class ReferenceTable:
    """A reference tabulated on the sample grid.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    x1d, dx1d, ddx1d : ndarray, shape (N, 8)
        Reference and its first two time derivatives.
    valid : int
        Number of leading samples that hold a solution (``N`` unless the
        inverse kinematics failed at sample ``valid``).
    message : str
        Why the table stops early ('' when complete).
    iterations : ndarray of int, shape (N,) or None
        IK steps per sample, where an IK produced the table.
    """

    t: np.ndarray
    x1d: np.ndarray
    dx1d: np.ndarray
    ddx1d: np.ndarray
    valid: int
    message: str = ""
    iterations: np.ndarray = None

    @property
    def complete(self):
        """Whether every sample holds a solution."""
        return self.valid == len(self.t)

    def sample(self, k):
        """:class:`ReferenceSample` at sample index ``k``."""
        return ReferenceSample(self.x1d[k], self.dx1d[k], self.ddx1d[k])


class JointReference(ABC):
    """Contract for joint-space references.

    Rules: :meth:`tabulate` is called once per run with the sample times and
    the initial coordinates; it returns a :class:`ReferenceTable` and must not
    raise for a target it cannot reach: it stops the table there (``valid``)
    and says why (``message``), so the run can keep what it computed.
    """

    @abstractmethod
    def tabulate(self, t, xi0):
        """Reference on the sample times ``t`` (N,) (s), starting from ``xi0`` (8,)."""


class Setpoint(JointReference):
    """A constant reference ``x1d = xi_d`` with zero derivatives.

    Parameters
    ----------
    xi_d : array_like, shape (8,)
        Desired coordinates (m, rad).
    """

    def __init__(self, xi_d):
        self.xi_d = np.asarray(xi_d, dtype=float)

    def tabulate(self, t, xi0):
        n = len(t)
        zeros = np.zeros((n, 8))
        return ReferenceTable(np.asarray(t), np.tile(self.xi_d, (n, 1)), zeros, zeros.copy(), valid=n)


class ToolTrajectory(ABC):
    """A desired tool trajectory ``xi_e,d(t)`` (6,) with its derivatives."""

    @abstractmethod
    def evaluate(self, t):
        """``(xi_e,d (6,), dxi_e,d (6,), ddxi_e,d (6,))`` at time ``t`` (s)."""


class HoverHelix(ToolTrajectory):
    """Table II: hover, then a climbing helix with a swinging tool attitude.

    For ``t < t_start`` the tool holds ``[c_x + r, c_y, z0, 0, 0, 0]``; after,
    with ``tau = t - t_start`` (MODEL.md: Table II writes t), position
    ``[c_x + r cos(w tau), c_y + r sin(w tau), z0 + v_z tau]`` and Euler angles
    ``a sin(w_a tau)``. Derivatives are one-sided at ``t_start`` (the
    reference velocity jumps there; no impulse is put into the acceleration).

    Parameters
    ----------
    center : (float, float)
        Helix axis (x, y) in F_W (m).
    radius : float
        r (m).
    z0 : float
        Start altitude coordinate (m, z down).
    climb_rate : float
        v_z = dz/dt (m/s; negative climbs).
    angular_rate : float
        w (rad/s).
    attitude_amplitude : (float, float, float)
        a for phi, theta, psi (rad).
    attitude_rate : float
        w_a (rad/s).
    t_start : float
        Hover time before the helix starts (s).
    """

    def __init__(self, center=(0.0, 0.0), radius=0.7, z0=-8.5, climb_rate=-0.2, angular_rate=np.pi / 5,
                 attitude_amplitude=(np.pi / 24, np.pi / 24, np.pi / 5), attitude_rate=np.pi / 5, t_start=2.5):
        self.center = np.asarray(center, dtype=float)
        self.radius = float(radius)
        self.z0 = float(z0)
        self.climb_rate = float(climb_rate)
        self.angular_rate = float(angular_rate)
        self.attitude_amplitude = np.asarray(attitude_amplitude, dtype=float)
        self.attitude_rate = float(attitude_rate)
        self.t_start = float(t_start)

    def evaluate(self, t):
        cx, cy = self.center
        r, w, wa, a = self.radius, self.angular_rate, self.attitude_rate, self.attitude_amplitude
        if t < self.t_start:
            return np.array([cx + r, cy, self.z0, 0.0, 0.0, 0.0]), np.zeros(6), np.zeros(6)
        tau = t - self.t_start
        c, s = np.cos(w * tau), np.sin(w * tau)
        ca, sa = np.cos(wa * tau), np.sin(wa * tau)
        pos = np.concatenate([[cx + r * c, cy + r * s, self.z0 + self.climb_rate * tau], a * sa])
        vel = np.concatenate([[-r * w * s, r * w * c, self.climb_rate], a * wa * ca])
        acc = np.concatenate([[-r * w * w * c, -r * w * w * s, 0.0], -a * wa * wa * sa])
        return pos, vel, acc


class InverseKinematicsReference(JointReference):
    """Joint-space reference of a tool trajectory through LM inverse kinematics.

    At each sample the IK (Eq. 9) is iterated to convergence, warm-started from
    the previous sample's solution (the first from ``xi0``). The rates follow
    the minimum-norm motion of the LM path: ``dx1d = J^+ dxi_e,d`` and
    ``ddx1d = J^+ (ddxi_e,d - dJ dx1d) + (I - J^+ J) dJ^T (J J^T)^-1 dxi_e,d``,
    the exact time derivative of ``J^+ dxi_e,d``.

    Parameters
    ----------
    trajectory : ToolTrajectory
    solver : tiltquad.kinematics.LevenbergMarquardtIK
    """

    def __init__(self, trajectory, solver):
        self.trajectory = trajectory
        self.solver = solver
        self.kinematics = solver.kinematics

    def tabulate(self, t, xi0, progress=None, backend="auto"):
        """See :meth:`JointReference.tabulate`; ``progress(k, n)`` is called now and then (Python path).

        ``backend``: 'compiled' solves a :class:`HoverHelix` in compiled code (Numba),
        'python' step by step with Pinocchio, 'auto' (default) compiled where it can.
        """
        t = np.asarray(t, dtype=float)
        if backend not in ("auto", "compiled", "python"):
            raise ValueError(f"backend: must be 'auto', 'compiled' or 'python', got {backend!r}")
        can_compile = type(self.trajectory) is HoverHelix and _numba_available()
        if backend == "compiled" and not can_compile:
            raise ValueError("backend: the compiled IK handles HoverHelix trajectories only")
        if backend != "python" and can_compile:
            return self._tabulate_compiled(t, xi0)
        return self._tabulate_python(t, xi0, progress)

    def _tabulate_compiled(self, t, xi0):
        from .fast import ik

        s = self.solver
        x1d, dx1d, ddx1d, iters, valid, code, residual = ik.tabulate(
            self.kinematics.robot, self.trajectory, t, xi0, s.damping, s.tol, s.max_iterations)
        message = ""
        if code:
            tk = t[valid]
            target = self.trajectory.evaluate(tk)[0]
            if code == 1:
                message = f"reference: tool target at t = {tk:.4f} s is {target.tolist()}, outside the Euler chart (|theta_e| < pi/2)"
            else:
                why = (f"residual {residual:.3g} after {iters[valid]} LM steps" if code == 2
                       else "the body pitch reaches the Euler singularity theta = +-pi/2")
                message = f"reference: tool target at t = {tk:.4f} s is unreachable ({why})"
            x1d[valid:] = dx1d[valid:] = ddx1d[valid:] = np.nan
        return ReferenceTable(t, x1d, dx1d, ddx1d, valid=valid, message=message, iterations=iters)

    def _tabulate_python(self, t, xi0, progress):
        n = len(t)
        x1d, dx1d, ddx1d = (np.full((n, 8), np.nan) for _ in range(3))
        iterations = np.zeros(n, dtype=int)
        xi = np.asarray(xi0, dtype=float)
        for k, tk in enumerate(t):
            target, vel, acc = self.trajectory.evaluate(tk)
            if not (np.all(np.isfinite(target)) and abs(target[4]) < np.pi / 2):
                msg = f"reference: tool target at t = {tk:.4f} s is {target.tolist()}, outside the Euler chart (|theta_e| < pi/2)"
                return ReferenceTable(t, x1d, dx1d, ddx1d, valid=k, message=msg, iterations=iterations)
            sol = self.solver.solve(target, xi)
            iterations[k] = sol.iterations
            if not sol.converged or abs(np.cos(sol.xi[4])) < 1e-6:
                why = (f"residual {sol.residual:.3g} after {sol.iterations} LM steps" if not sol.converged
                       else "the body pitch reaches the Euler singularity theta = +-pi/2")
                msg = f"reference: tool target at t = {tk:.4f} s is unreachable ({why})"
                return ReferenceTable(t, x1d, dx1d, ddx1d, valid=k, message=msg, iterations=iterations)
            xi = sol.xi
            J = self.kinematics.jacobian(xi)
            A_inv_v = np.linalg.solve(J @ J.T, vel)
            v1 = J.T @ A_inv_v
            _, dJ = self.kinematics.jacobian_and_rate(xi, v1)
            J_pinv = J.T @ np.linalg.inv(J @ J.T)
            a1 = J_pinv @ (acc - dJ @ v1) + (np.eye(8) - J_pinv @ J) @ (dJ.T @ A_inv_v)
            x1d[k], dx1d[k], ddx1d[k] = xi, v1, a1
            if progress is not None and k % 500 == 0:
                progress(k, n)
        return ReferenceTable(t, x1d, dx1d, ddx1d, valid=n, iterations=iterations)


def _numba_available():
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def tool_error(kinematics, xi, target):
    """``target - xi_e(xi)`` (6,), angles wrapped; a helper for checks and reports."""
    eps = np.asarray(target, dtype=float) - kinematics.tool_coordinates(xi)
    eps[3:6] = wrap_angle(eps[3:6])
    return eps
