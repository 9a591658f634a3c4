"""Joint-space references ``x1d(t), dx1d(t), ddx1d(t)`` for the controllers.

Two kinds ship: a constant set-point (stabilization, Sec. IV-A) and a tool
trajectory turned into joint space by the LM inverse kinematics (tracking,
Sec. IV-B). Both are tabulated on the controller's sample grid before a run
as a :class:`ReferenceTable`; a new kind is a class with a ``tabulate`` method.
"""

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Annotated, Literal, NamedTuple

import numpy as np
from pydantic import Field, model_validator

from ..core.kernel import contiguous
from .kinematics import min_norm_acceleration, min_norm_velocity
from ..core.numbers import NonNegativeReal, PositiveReal, Real, Vec3, Vec8, Whole
from ..core.status import SINGULARITY_COS, IKStop, ik_message
from .trajectories import HoverHelix, ToolTrajectory, helix_into  # noqa: F401 (re-exported: part of this API)
from ..core.numbers import Strict as _Strict
from ..core.registry import Registry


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

    def check(self, n):
        """Make the arrays C-contiguous float64 and check them for a run of ``n`` samples.

        Raises
        ------
        ValueError
            If a table has not 8 columns or fewer than ``n`` rows, or a valid row is not finite.
        """
        rows = len(self.t)
        if rows < n:
            raise ValueError(f"reference: the table has {rows} samples, the run needs {n}")
        valid = min(int(self.valid), n)
        if not 0 <= int(self.valid) <= rows:
            raise ValueError(f"reference: valid = {self.valid} is outside 0 .. {rows}")
        for name in ("x1d", "dx1d", "ddx1d"):
            arr = contiguous(getattr(self, name), (rows, 8), f"reference.{name}", finite=None)
            if not np.all(np.isfinite(arr[:valid])):
                raise ValueError(f"reference.{name}: values must be finite (in the {valid} valid samples)")
            setattr(self, name, arr)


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

    @classmethod
    def from_config(cls, config, robot=None):
        """The reference a ``[reference] kind = "setpoint"`` section describes."""
        return cls(config.xi)

    def __init__(self, xi_d):
        self.xi_d = contiguous(xi_d, (8,), "reference.xi")

    def tabulate(self, t, xi0):
        n = len(t)
        zeros = np.zeros((n, 8))
        return ReferenceTable(np.asarray(t), np.tile(self.xi_d, (n, 1)), zeros, zeros.copy(), valid=n)


class Waypoints(JointReference):
    """Joint-space waypoints joined by minimum-jerk segments.

    ``xi_k`` (8,) at ``t_k``; before ``t_0`` the first is held, after the last the last; between
    ``t_k`` and ``t_k+1`` the quintic ``xi_k + (xi_k+1 - xi_k) (10 s^3 - 15 s^4 + 6 s^5)``,
    ``s = (t - t_k) / (t_k+1 - t_k)``, which starts and ends at rest (zero rate and acceleration),
    with its exact derivatives.

    Parameters
    ----------
    times : array_like (K,)
        Increasing times (s).
    xi : array_like (K, 8)
        The waypoints (m, rad).
    """

    @classmethod
    def from_config(cls, config, robot=None):
        """The reference a ``[reference] kind = "waypoints"`` section describes."""
        return cls(config.times, config.xi)

    def __init__(self, times, xi):
        self.times = contiguous(times, (-1,), "reference.times")
        self.xi = contiguous(xi, (self.times.shape[0], 8), "reference.xi")
        if self.times.shape[0] < 1 or np.any(np.diff(self.times) <= 0):
            raise ValueError("reference.times: need at least one time, increasing strictly")

    def tabulate(self, t, xi0):
        t = np.asarray(t, dtype=float)
        n = len(t)
        x, dx, ddx = np.tile(self.xi[0], (n, 1)), np.zeros((n, 8)), np.zeros((n, 8))
        x[t >= self.times[-1]] = self.xi[-1]
        for k in range(self.times.shape[0] - 1):
            t0, t1 = self.times[k], self.times[k + 1]
            inside = (t >= t0) & (t < t1)
            T = t1 - t0
            s = (t[inside] - t0) / T
            shape = s**3 * (10 - 15 * s + 6 * s**2)
            rate = 30 * s**2 * (1 - s) ** 2 / T
            accel = 60 * s * (1 - s) * (1 - 2 * s) / T**2
            step = self.xi[k + 1] - self.xi[k]
            x[inside] = self.xi[k] + np.outer(shape, step)
            dx[inside] = np.outer(rate, step)
            ddx[inside] = np.outer(accel, step)
        return ReferenceTable(t, x, dx, ddx, valid=n)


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
    solver : tiltquad.model.kinematics.LevenbergMarquardtIK
    """

    @classmethod
    def from_config(cls, config, robot):
        """The reference a ``[reference] kind = "helix"`` section describes: Table II's tool trajectory
        through the LM inverse kinematics of ``robot`` (a :class:`tiltquad.model.robot.Robot`)."""
        from .kinematics import Kinematics, LevenbergMarquardtIK

        trajectory = HoverHelix(center=config.center, radius=config.radius, z0=config.z0,
                                climb_rate=config.climb_rate, angular_rate=config.angular_rate,
                                attitude_amplitude=config.attitude_amplitude,
                                attitude_rate=config.attitude_rate, t_start=config.t_start)
        solver = LevenbergMarquardtIK(Kinematics(robot), damping=config.ik.damping, tol=config.ik.tol,
                                      max_iterations=config.ik.max_iterations)
        return cls(trajectory, solver)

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
        can_compile = type(self.trajectory) is HoverHelix  # Numba is a dependency: always there
        if backend == "compiled" and not can_compile:
            raise ValueError("backend: the compiled IK handles HoverHelix trajectories only")
        if backend != "python" and can_compile:
            return self._tabulate_compiled(t, xi0)
        return self._tabulate_python(t, xi0, progress)

    def _tabulate_compiled(self, t, xi0):
        from .chain import ik

        s = self.solver
        x1d, dx1d, ddx1d, iters, valid, code, residual = ik.tabulate(
            self.kinematics.robot, self.trajectory, t, xi0, s.damping, s.tol, s.max_iterations)
        message = ""
        if code:
            tk = float(t[valid])
            target = self.trajectory.evaluate(tk)[0]
            message = ik_message(code, t=tk, target=target.tolist(), residual=residual, steps=int(iters[valid]))
            x1d[valid:] = dx1d[valid:] = ddx1d[valid:] = np.nan
        return ReferenceTable(t, x1d, dx1d, ddx1d, valid=valid, message=message, iterations=iters)

    def _tabulate_python(self, t, xi0, progress):
        n = len(t)
        x1d, dx1d, ddx1d = (np.full((n, 8), np.nan) for _ in range(3))
        iterations = np.zeros(n, dtype=int)
        xi = np.asarray(xi0, dtype=float)
        A, L, y = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(6)
        for k, tk in enumerate(t):
            target, vel, acc = self.trajectory.evaluate(tk)
            code, sol = IKStop.CONVERGED, None
            if not (np.all(np.isfinite(target)) and abs(target[4]) < np.pi / 2):
                code = IKStop.OUTSIDE_CHART
            else:
                sol = self.solver.solve(target, xi)
                iterations[k] = sol.iterations
                if not sol.converged:
                    code = IKStop.NOT_CONVERGED
                elif np.cos(sol.xi[4]) < SINGULARITY_COS:
                    code = IKStop.SINGULAR_BODY
            if code != IKStop.CONVERGED:
                msg = ik_message(code, t=float(tk), target=target.tolist(),
                                 residual=sol.residual if sol else np.nan, steps=sol.iterations if sol else 0)
                return ReferenceTable(t, x1d, dx1d, ddx1d, valid=k, message=msg, iterations=iterations)
            xi = sol.xi
            J = np.ascontiguousarray(self.kinematics.jacobian(xi))
            a_inv_vel, v1 = min_norm_velocity(J, np.ascontiguousarray(vel), A, L, y)
            _, dJ = self.kinematics.jacobian_and_rate(xi, v1)
            a1 = min_norm_acceleration(J, np.ascontiguousarray(dJ), A, L, y, a_inv_vel, v1, np.ascontiguousarray(acc))
            x1d[k], dx1d[k], ddx1d[k] = xi, v1, a1
            if progress is not None and k % 500 == 0:
                progress(k, n)
        return ReferenceTable(t, x1d, dx1d, ddx1d, valid=n, iterations=iterations)


# --- the scenario's [reference] section: one config per kind (tiltquad.scenarios.assemble builds them) ------


class SetpointConfig(_Strict):
    """A constant joint-space reference xi_d (8 values: m, rad)."""

    kind: Literal["setpoint"] = "setpoint"
    xi: Vec8


class IKConfig(_Strict):
    """Levenberg-Marquardt inverse kinematics (Eq. 9)."""

    damping: PositiveReal = 1.0
    tol: PositiveReal = 1e-12
    # bounded so that a reference that never converges (tol below round-off) ends in seconds
    max_iterations: Annotated[Whole, Field(ge=1, le=100_000)] = 2000


class HelixConfig(_Strict):
    """Table II's tool trajectory: hover, then a climbing helix (see tiltquad.model.reference.HoverHelix)."""

    kind: Literal["helix"] = "helix"
    center: tuple[Real, Real] = (0.0, 0.0)
    radius: NonNegativeReal = 0.7
    z0: Real = -8.5
    climb_rate: Real = -0.2
    angular_rate: Real = math.pi / 5
    attitude_amplitude: Vec3 = (math.pi / 24, math.pi / 24, math.pi / 5)
    attitude_rate: Real = math.pi / 5
    t_start: NonNegativeReal = 2.5
    ik: IKConfig = IKConfig()


class WaypointsConfig(_Strict):
    """Joint-space waypoints ``xi`` (8 values each: m, rad) at ``times`` (s, increasing): held before the
    first and after the last, joined by minimum-jerk (quintic) segments that start and end at rest."""

    kind: Literal["waypoints"] = "waypoints"
    times: tuple[NonNegativeReal, ...]
    xi: tuple[Vec8, ...]

    @model_validator(mode="after")
    def _matched(self):
        if len(self.times) < 1:
            raise ValueError("times: give at least one waypoint")
        if len(self.times) != len(self.xi):
            raise ValueError(f"xi: {len(self.xi)} waypoints for {len(self.times)} times")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError(f"times: must increase strictly, got {list(self.times)}")
        return self


Setpoint.Config, InverseKinematicsReference.Config, Waypoints.Config = SetpointConfig, HelixConfig, WaypointsConfig

#: The references a scenario can name: one entry each, as the controllers, winds and allocations.
REFERENCES = Registry("reference")
for _cls in (Setpoint, InverseKinematicsReference, Waypoints):
    REFERENCES.add(_cls)

#: A reference section: one of the registered references (the tagged union on ``kind``).
ReferenceConfig = REFERENCES.config_union()
