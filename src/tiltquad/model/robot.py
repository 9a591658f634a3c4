"""Robot description: frozen, validated dataclasses in SI units.

The defaults are the paper's Table I with the geometry of docs/model.md. Every value
can be changed, in code or in a scenario file (section ``[robot]``); nothing
else in the package depends on these numbers being these numbers.

Frames (Drake-style monogram notation): ``W`` world (z down), ``B`` body,
``0`` arm base, ``1``/``2`` link ends, ``e`` tool.
"""

from dataclasses import field
from math import pi, sqrt
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import BeforeValidator, ConfigDict, Field, field_validator, model_validator
from pydantic.dataclasses import dataclass

from ..core.numbers import PositiveReal as Positive
from ..core.numbers import PrincipalInertia, Real, Vec3, parse_number

_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)

#: Default R_B0 of docs/model.md: x0 = -z_B, y0 = +x_B, z0 = -y_B (rows of the matrix).
DEFAULT_R_B0 = ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0))


@dataclass(frozen=True, config=_CONFIG)
class Body:
    """The quadrotor's central body.

    Attributes
    ----------
    mass : float
        Mass m_B (kg), > 0.
    inertia : tuple of 3 floats
        Principal moments (I_xx, I_yy, I_zz) about the centre of mass in F_B
        axes (kg m^2), each > 0 and at most the sum of the other two (as every body's are).
    """

    mass: Positive = 1.2
    inertia: PrincipalInertia = (0.0177, 0.0177, 0.0181)


@dataclass(frozen=True, config=_CONFIG)
class Rotors:
    """Tilting rotors in the body x-y plane (docs/model.md, "Rotors").

    Attributes
    ----------
    arm_length : float
        Distance L from the body centre to each rotor (m), > 0.
    kf : float
        Lift coefficient K_f (N s^2/rad^2), > 0.
    kd : float
        Drag-torque coefficient K_d (N m s^2/rad^2), > 0.
    azimuth : tuple of n floats
        Angle gamma_i of rotor i about z_B from x_B (rad), n >= 3.
    spin : tuple of n ints (+1 or -1)
        Sign s_i of the reaction torque s_i K_d w_i^2 n_i.
    """

    arm_length: Positive = 0.25
    kf: Positive = 1.788e-5
    kd: Positive = 4.136e-7
    azimuth: tuple[Real, ...] = (pi / 4, 3 * pi / 4, 5 * pi / 4, 7 * pi / 4)
    spin: tuple[Literal[-1, 1], ...] = (1, -1, 1, -1)

    @model_validator(mode="after")
    def _same_count(self):
        if len(self.azimuth) < 3:
            raise ValueError(f"azimuth: need at least 3 rotors for a full wrench, got {len(self.azimuth)}")
        if len(self.spin) != len(self.azimuth):
            raise ValueError(f"spin: {len(self.spin)} entries for {len(self.azimuth)} rotors in azimuth")
        return self

    @property
    def count(self):
        """Number of rotors n."""
        return len(self.azimuth)


@dataclass(frozen=True, config=_CONFIG)
class Link:
    """One arm link, from its joint to the next frame F_i along x_i.

    Attributes
    ----------
    length : float
        Joint-to-tip length L_i (m), > 0.
    mass : float
        Mass m_i (kg), > 0.
    inertia : tuple of 3 floats
        Principal moments about the link's centre of mass in F_i axes, x along
        the link (kg m^2), each > 0 and at most the sum of the other two (as every body's are).
    com_fraction : float
        Centre of mass at ``com_fraction * length`` from the joint, in [0, 1]
        (0.5: the middle, i.e. (-L_i/2, 0, 0) in F_i).
    """

    length: Positive
    mass: Positive
    inertia: PrincipalInertia
    com_fraction: Annotated[float, BeforeValidator(parse_number), Field(ge=0.0, le=1.0)] = 0.5


def _link1():
    return Link(length=0.2, mass=0.210, inertia=(1.430e-5, 1.505e-3, 1.505e-3))


def _link2():
    return Link(length=0.2, mass=0.255, inertia=(4.745e-5, 2.150e-3, 2.150e-3))


@dataclass(frozen=True, config=_CONFIG)
class Arm:
    """The planar two-link arm (docs/model.md, "Manipulator").

    Attributes
    ----------
    base_position : tuple of 3 floats
        Origin of F_0 in F_B (m).
    base_rotation : 3x3 nested tuple
        R_B0, the axes of F_0 in F_B (rows of a proper rotation matrix).
    link1, link2 : Link
        The two links; both joints turn about z of their frame.
    tool_angle : float
        Value of q1 + q2 (rad) at which the tool frame F_e is aligned with F_B.
    """

    base_position: Vec3 = (0.0, 0.0, 0.0)
    base_rotation: tuple[Vec3, Vec3, Vec3] = DEFAULT_R_B0
    link1: Link = field(default_factory=_link1)
    link2: Link = field(default_factory=_link2)
    tool_angle: Real = 5 * pi / 4

    @field_validator("base_rotation")
    @classmethod
    def _proper_rotation(cls, value):
        R = np.array(value, dtype=float)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ValueError("must be a proper rotation matrix (R R^T = I, det R = +1)")
        return value

    @property
    def R_B0(self):
        """R_B0 as an array (3, 3)."""
        return np.array(self.base_rotation, dtype=float)


NonNegative = Annotated[float, BeforeValidator(parse_number), Field(ge=0.0)]


@dataclass(frozen=True, config=_CONFIG)
class Actuators:
    """Actuator limits and lags; the defaults are the paper's ideal actuators.

    Attributes
    ----------
    w_min, w_max : float
        Rotor speed range (rad/s); ``w_max`` None: unlimited.
    motor_time_constant : float
        First-order lag of the rotor speed (s), 0: instantaneous.
    alpha_min, alpha_max : float
        Tilt range (rad); None: unlimited.
    tilt_rate_max : float
        Largest tilt rate (rad/s), None: unlimited; needs ``servo_time_constant`` > 0.
    servo_time_constant : float
        First-order lag of the tilt (s), 0: instantaneous.
    torque_max : (float, float)
        Joint torque limits |tau_i| (N m); None: unlimited.
    joint_time_constant : float
        First-order lag of the joint torques (s): the arm's joints as servos that deliver the torque
        commanded after a lag, not ideal torque sources; 0: instantaneous.
    """

    w_min: NonNegative = 0.0
    w_max: Optional[Positive] = None
    motor_time_constant: NonNegative = 0.0
    alpha_min: Optional[Real] = None
    alpha_max: Optional[Real] = None
    tilt_rate_max: Optional[Positive] = None
    servo_time_constant: NonNegative = 0.0
    torque_max: Optional[tuple[Positive, Positive]] = None
    joint_time_constant: NonNegative = 0.0

    @model_validator(mode="after")
    def _consistent(self):
        if self.w_max is not None and self.w_min >= self.w_max:
            raise ValueError(f"w_min ({self.w_min}) must be below w_max ({self.w_max})")
        if (self.alpha_min is None) != (self.alpha_max is None):
            raise ValueError("alpha_min and alpha_max: give both or neither")
        if self.alpha_min is not None:
            if not -pi <= self.alpha_min < self.alpha_max <= pi:
                raise ValueError(f"alpha_min, alpha_max: need -pi <= alpha_min < alpha_max <= pi, got "
                                 f"{self.alpha_min}, {self.alpha_max}")
        if self.tilt_rate_max is not None and self.servo_time_constant == 0.0:
            raise ValueError("tilt_rate_max: a tilt rate limit needs servo_time_constant > 0")
        return self

    @property
    def ideal(self):
        """Whether these are the paper's actuators: no limits, no lags."""
        return self == Actuators()


@dataclass(frozen=True, config=_CONFIG)
class Robot:
    """The whole robot: body, rotors, arm and gravity.

    Attributes
    ----------
    body : Body
    rotors : Rotors
    arm : Arm
    gravity : float
        Gravitational acceleration g (m/s^2) along +z_W, >= 0.
    actuators : Actuators
        Limits and lags (default: ideal).
    """

    body: Body = field(default_factory=Body)
    rotors: Rotors = field(default_factory=Rotors)
    arm: Arm = field(default_factory=Arm)
    gravity: Annotated[float, BeforeValidator(parse_number), Field(ge=0.0)] = 9.81
    actuators: Actuators = field(default_factory=Actuators)

    @model_validator(mode="after")
    def _can_hover(self):
        w_max = self.actuators.w_max
        if w_max is not None:
            thrust = self.rotors.count * self.rotors.kf * w_max**2
            weight = self.total_mass * self.gravity
            if thrust < weight:
                raise ValueError(f"actuators.w_max: {self.rotors.count} rotors at {w_max:g} rad/s give {thrust:.3g} N, "
                                 f"less than the weight {weight:.3g} N")
        return self

    @property
    def total_mass(self):
        """Mass of body and both links (kg)."""
        return self.body.mass + self.arm.link1.mass + self.arm.link2.mass

    @property
    def hover_rotor_speed(self):
        """Rotor speed (rad/s) at which n untilted rotors carry the weight."""
        return sqrt(self.total_mass * self.gravity / (self.rotors.count * self.rotors.kf))


def with_payload(robot, mass, inertia=(0.0, 0.0, 0.0)):
    """The robot with a payload fixed at the tool origin (the tip of link 2).

    The payload is a body of ``mass`` (kg) and principal ``inertia`` (kg m^2, in link-2 axes)
    centred on the tip; link 2 and the payload become one link with the combined mass, centre of
    mass and inertia (parallel-axis theorem along the link).
    """
    import dataclasses

    l2 = robot.arm.link2
    m2, mp, L = l2.mass, float(mass), l2.length
    c2 = l2.com_fraction * L
    m = m2 + mp
    c = (m2 * c2 + mp * L) / m
    d2, dp = c - c2, L - c
    ixx = l2.inertia[0] + inertia[0]
    iyy = l2.inertia[1] + m2 * d2**2 + inertia[1] + mp * dp**2
    izz = l2.inertia[2] + m2 * d2**2 + inertia[2] + mp * dp**2
    link2 = Link(length=L, mass=m, inertia=(ixx, iyy, izz), com_fraction=c / L)
    return dataclasses.replace(robot, arm=dataclasses.replace(robot.arm, link2=link2))
