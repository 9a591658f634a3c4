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
    """

    def __init__(self, robot, wind=None, payload=None):
        self.robot = robot
        self.payload = payload
        self.carrying = False
        self.dynamics = Dynamics(robot)
        self.actuation = Actuation(robot.rotors)
        self.actuators = ActuatorModel(robot.actuators, robot.rotors.count)
        self.kinematics = Kinematics(robot)
        self.wind = wind if wind is not None else NoWind()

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

    def derivative(self, t, y, wrench_B, tau):
        """``d/dt [xi, dxi]`` (16,) with the body wrench ``wrench_B`` (6,) and joint torques ``tau`` (2,) held."""
        xi, dxi = y[:8], y[8:]
        force = generalized_force(xi, wrench_B, tau)
        force[0:3] += self.wind.force(t, xi, dxi)
        return np.concatenate([dxi, self.dynamics.forward(xi, dxi, force)])
