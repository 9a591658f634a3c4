"""The simulated robot: rigid-body dynamics (Pinocchio) driven by rotors, tilts and joint torques."""

import numpy as np

from ..actuation import Actuation, ActuatorModel
from ..model.contact import NO_SURFACES, contact_force_into, pack_surfaces
from ..model.dynamics import Dynamics, generalized_force
from ..model.kinematics import Kinematics
from ..wind import NoWind


class Plant:
    """The simulated robot: rigid-body dynamics driven by rotors, tilts and joint torques.

    Parameters
    ----------
    robot : tiltquad.model.robot.Robot
    wind : tiltquad.wind.WindModel, optional
        External force on the translational coordinates (default: none).
    payload : object with ``mass``, ``inertia``, ``t_attach``, optional
        A payload fixed at the tool from the first sample at or after ``t_attach`` (s).
    ground : float or None
        Altitude of the ground above the world origin (m; the plane ``z = -ground`` in the z-down
        world); a run whose body, a rotor, the elbow or the tool reaches it stops as ``crashed``.
        None: no ground. Default 0.
    surfaces : sequence of tiltquad.model.contact.Surface, optional
        Contact planes the tool tip touches (:mod:`tiltquad.model.contact`); their force enters the
        dynamics as ``J_E^T f``. Any other part of the vehicle behind one is a crash.
    """

    def __init__(self, robot, wind=None, payload=None, ground=0.0, surfaces=()):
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
        from ..wind import WindModel

        if wind is not None and not isinstance(wind, WindModel):  # ('sinusoid' failed deep in the run)
            raise TypeError(f"wind: need a tiltquad.wind.WindModel (e.g. SinusoidalWind()), got {type(wind).__name__}")
        self.wind = wind if wind is not None else NoWind()
        g, L = np.asarray(robot.rotors.azimuth, dtype=float), robot.rotors.arm_length
        #: Rotor centres in F_B (n, 3), m.
        self.rotor_positions = np.ascontiguousarray(np.column_stack([L * np.cos(g), L * np.sin(g), np.zeros_like(g)]))
        self._geometry = None
        #: The contact surfaces as the kernels read them (s, 10).
        self.surfaces = pack_surfaces(surfaces) if len(surfaces) else NO_SURFACES.copy()

    @property
    def z_ground(self):
        """The ground's z in F_W (m, z down); inf without a ground."""
        return np.inf if self.ground is None else -self.ground

    @property
    def geometry(self):
        """The compiled kinematics' parameters of the robot (for the ground check; the payload does not move them)."""
        if self._geometry is None:
            from ..model.chain.manipulator import pack_params
            from ..model.chain.model import pack

            self._geometry = pack_params(pack(self.robot))
        return self._geometry

    def contact(self, xi, dxi=None):
        """``(code, point (3,) m, speed m/s)`` of the first point at or below the ground at ``xi`` (8,)
        (:func:`~tiltquad.sim.checks.ground_stop`; code 0: none). The speed (of that point, along
        ``dxi``) is for messages."""
        from ..model.chain.manipulator import frames_into
        from ..model.multibody import PIN_ORDER
        from .checks import ground_stop

        def at(x):
            q = np.ascontiguousarray(np.asarray(x, dtype=float)[PIN_ORDER])
            fr, point = np.zeros((8, 3)), np.zeros(6)
            frames_into(self.geometry, q, fr)
            code = ground_stop(self.geometry, q, fr, self.rotor_positions, self.z_ground, len(self.surfaces) == 0, point)
            return code, point[:3].copy()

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
        from ..model.robot import with_payload

        self.dynamics = Dynamics(with_payload(self.robot, self.payload.mass, self.payload.inertia))
        self.carrying = True

    def surface_crossing(self, xi):
        """``(code, surface index, point (3,) m)`` of the first part but the tool behind a contact surface at
        ``xi`` (8,) (:func:`~tiltquad.sim.checks.surface_stop`; code 0: none)."""
        from ..model.chain.manipulator import frames_into
        from ..model.multibody import PIN_ORDER
        from .checks import surface_stop

        if not len(self.surfaces):
            return 0, -1, None
        q = np.ascontiguousarray(np.asarray(xi, dtype=float)[PIN_ORDER])
        fr, point = np.zeros((8, 3)), np.zeros(6)
        frames_into(self.geometry, q, fr)
        code = surface_stop(q, fr, self.rotor_positions, self.surfaces, point)
        return code, int(point[3]) if code else -1, point[:3].copy()

    def contact_message(self, xi, dxi):
        """The reason a run stopped at the ground or at a contact surface, or '' if nothing crosses one at ``xi``."""
        from .checks import BODY, ELBOW, ROTOR, TOOL

        def name(code):
            return {BODY: "the body", ELBOW: "the elbow", TOOL: "the tool"}.get(code, f"rotor {code - ROTOR + 1}")

        code, point, speed = self.contact(xi, dxi)
        if code:
            return (f"{name(code)} hit the ground (z = {self.z_ground + 0.0:g} m) at [{point[0]:.3f}, {point[1]:.3f}, "
                    f"{point[2]:.3f}] m at {speed:.2f} m/s")
        code, surface, point = self.surface_crossing(xi)
        if code:
            return (f"{name(code)} crossed contact surface {surface} (contact.surfaces.{surface}) at [{point[0]:.3f}, {point[1]:.3f}, "
                    f"{point[2]:.3f}] m (only the tool tip touches surfaces)")
        return ""

    def contact_force(self, xi, dxi):
        """The force (3,) N, F_W, the contact surfaces exert on the tool tip at ``xi, dxi`` (8,), by
        Pinocchio's tool Jacobian (zeros without surfaces)."""
        if not len(self.surfaces):
            return np.zeros(3)
        return self._tip_force(np.asarray(xi, dtype=float), np.asarray(dxi, dtype=float))[1]

    def _tip_force(self, xi, dxi):
        """``(J_E (3, 8), f (3,))`` at ``xi, dxi`` (float arrays (8,)): the contact kernel called directly
        (Pinocchio's arrays are float64 already; the per-stage checks would cost more than the law)."""
        p, J = self.dynamics.tool_jacobian(xi)
        f = np.zeros(3)
        contact_force_into(self.surfaces, p, np.ascontiguousarray(J @ dxi), f)
        return J, f

    def derivative(self, t, y, wrench_B, tau):
        """``d/dt [xi, dxi]`` (16,) with the body wrench ``wrench_B`` (6,) and joint torques ``tau`` (2,) held."""
        xi, dxi = y[:8], y[8:]
        force = generalized_force(xi, wrench_B, tau)
        force[0:3] += self.wind.force(t, xi, dxi)
        if len(self.surfaces):
            J, f = self._tip_force(xi, dxi)
            force += J.T @ f
        return np.concatenate([dxi, self.dynamics.forward(xi, dxi, force)])


def _point_of(code, par, q, fr, rotors, out):
    """Position of contact point ``code`` at ``q`` into ``out[:3]`` (``out`` (6,))."""
    from ..model.chain.manipulator import FR_P_W7, FR_R_WB, tool_into
    from .checks import BODY, ELBOW, ROTOR

    if code == BODY:
        out[:3] = q[:3]
    elif code == ELBOW:
        out[:3] = fr[FR_P_W7]
    elif code >= ROTOR:
        out[:3] = q[:3] + fr[FR_R_WB:FR_R_WB + 3] @ rotors[code - ROTOR]
    else:
        tool_into(par, fr, out)
