"""The simulated robot: rigid-body dynamics (Pinocchio) driven by rotors, tilts and joint torques."""

import numpy as np

from ..actuation import Actuation, ActuatorModel
from ..dynamics import Dynamics, generalized_force
from ..kinematics import Kinematics
from ..wind import NoWind


class Plant:
    """The simulated robot: rigid-body dynamics driven by rotors, tilts and joint torques.

    Parameters
    ----------
    robot : tiltquad.robot.Robot
    wind : tiltquad.wind.WindModel, optional
        External force on the translational coordinates (default: none).
    payload : object with ``mass``, ``inertia``, ``t_attach``, optional
        A payload fixed at the tool from the first sample at or after ``t_attach`` (s).
    ground : float or None
        Altitude of the ground above the world origin (m; the plane ``z = -ground`` in the z-down
        world); a run whose body, a rotor, the elbow or the tool reaches it stops as ``crashed``.
        None: no ground. Default 0.
    """

    def __init__(self, robot, wind=None, payload=None, ground=0.0):
        self.robot = robot
        self.payload = payload
        if ground is not None and not np.isfinite(ground):
            raise ValueError(f"ground.altitude: must be finite, got {ground}")
        self.ground = None if ground is None else float(ground)
        self.carrying = False
        self.dynamics = Dynamics(robot)
        self.actuation = Actuation(robot.rotors)
        self.actuators = ActuatorModel(robot.actuators, robot.rotors.count)
        self.kinematics = Kinematics(robot)
        self.wind = wind if wind is not None else NoWind()
        g, L = np.asarray(robot.rotors.azimuth, dtype=float), robot.rotors.arm_length
        #: Rotor centres in F_B (n, 3), m.
        self.rotor_positions = np.ascontiguousarray(np.column_stack([L * np.cos(g), L * np.sin(g), np.zeros_like(g)]))
        self._geometry = None

    @property
    def z_ground(self):
        """The ground's z in F_W (m, z down); inf without a ground."""
        return np.inf if self.ground is None else -self.ground

    @property
    def geometry(self):
        """The compiled kinematics' parameters of the robot (for the ground check; the payload does not move them)."""
        if self._geometry is None:
            from ..fast.manipulator import pack_params
            from ..fast.model import pack

            self._geometry = pack_params(pack(self.robot))
        return self._geometry

    def contact(self, xi, dxi=None):
        """``(code, point (3,) m, speed m/s)`` of the first point at or below the ground at ``xi`` (8,)
        (:func:`~tiltquad.sim.checks.ground_stop`; code 0: none). The speed (of that point, along
        ``dxi``) is for messages."""
        from ..fast.manipulator import frames_into
        from ..multibody import PIN_ORDER
        from .checks import ground_stop

        def at(x):
            q = np.ascontiguousarray(np.asarray(x, dtype=float)[PIN_ORDER])
            fr, point = np.zeros((8, 3)), np.zeros(6)
            frames_into(self.geometry, q, fr)
            return ground_stop(self.geometry, q, fr, self.rotor_positions, self.z_ground, point), point[:3].copy()

        code, point = at(xi)
        speed = np.nan
        if code and dxi is not None:
            h = 1e-6
            moved = np.asarray(xi, dtype=float) + h * np.asarray(dxi, dtype=float)
            q = np.ascontiguousarray(moved[PIN_ORDER])
            fr, p2 = np.zeros((8, 3)), np.zeros(6)
            frames_into(self.geometry, q, fr)
            _point_of(code, self.geometry, q, fr, self.rotor_positions, p2)
            speed = float(np.linalg.norm(p2[:3] - point) / h)
        return code, point, speed

    def reset(self):
        """Back to the state before a run: no payload carried."""
        if self.carrying:
            self.dynamics = Dynamics(self.robot)
        self.carrying = False

    def attach_payload(self):
        """Fix ``payload`` (mass, inertia) at the tool: the dynamics change, the tool frame does not."""
        from ..robot import with_payload

        self.dynamics = Dynamics(with_payload(self.robot, self.payload.mass, self.payload.inertia))
        self.carrying = True

    def contact_message(self, xi, dxi):
        """The reason a run stopped at the ground, or '' if nothing touches it at ``xi``."""
        from .checks import BODY, ELBOW, ROTOR, TOOL

        code, point, speed = self.contact(xi, dxi)
        if not code:
            return ""
        what = {BODY: "the body", ELBOW: "the elbow", TOOL: "the tool"}.get(code, f"rotor {code - ROTOR + 1}")
        return (f"{what} hit the ground (z = {self.z_ground + 0.0:g} m) at [{point[0]:.3f}, {point[1]:.3f}, "
                f"{point[2]:.3f}] m at {speed:.2f} m/s")

    def derivative(self, t, y, wrench_B, tau):
        """``d/dt [xi, dxi]`` (16,) with the body wrench ``wrench_B`` (6,) and joint torques ``tau`` (2,) held."""
        xi, dxi = y[:8], y[8:]
        force = generalized_force(xi, wrench_B, tau)
        force[0:3] += self.wind.force(t, xi, dxi)
        return np.concatenate([dxi, self.dynamics.forward(xi, dxi, force)])


def _point_of(code, par, q, fr, rotors, out):
    """Position of contact point ``code`` at ``q`` into ``out[:3]`` (``out`` (6,))."""
    from ..fast.manipulator import FR_P_W7, FR_R_WB, tool_into
    from .checks import BODY, ELBOW, ROTOR

    if code == BODY:
        out[:3] = q[:3]
    elif code == ELBOW:
        out[:3] = fr[FR_P_W7]
    elif code >= ROTOR:
        out[:3] = q[:3] + fr[FR_R_WB:FR_R_WB + 3] @ rotors[code - ROTOR]
    else:
        tool_into(par, fr, out)
