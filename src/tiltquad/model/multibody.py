"""The robot as a Pinocchio model, in the paper's coordinate order.

Pinocchio's chain is prismatic x, y, z, then revolute z (psi), y (theta),
x (phi) carrying the body, then the two arm joints; its configuration is
therefore ``[x, y, z, psi, theta, phi, q1, q2]``. The paper orders the Euler
angles ``[phi, theta, psi]`` (Eq. 2); :data:`PIN_ORDER` converts between the
two (it is its own inverse). With one-degree-of-freedom joints the joint
velocities are the coordinate rates, so Pinocchio's M and h are exactly the
Lagrangian terms of Eq. (1) in these coordinates.
"""

from functools import lru_cache

import numpy as np

from ..core.rotations import rot_z

#: ``xi_pin = xi[PIN_ORDER]`` and ``xi = xi_pin[PIN_ORDER]``.
PIN_ORDER = np.array([0, 1, 2, 5, 4, 3, 6, 7])

NQ = 8
BODY_JOINT = "phi"
TOOL_FRAME = "tool"


class MultibodyModel:
    """Pinocchio model and data of one :class:`~tiltquad.model.robot.Robot`: the model built once per robot
    and shared (as Pinocchio means it: a Model read by every algorithm, a Data per user), so that the
    dynamics and the kinematics of one robot run on one model.

    Parameters
    ----------
    robot : tiltquad.model.robot.Robot
        The description the model is built from.

    Attributes
    ----------
    model : pinocchio.Model
        Shared by every ``MultibodyModel`` of an equal robot; read-only.
    data : pinocchio.Data
        Workspace owned by this object (not thread-safe; make one per thread).
    body_joint, tool_frame : int
        Pinocchio ids of the body's joint and of the tool frame.
    """

    def __init__(self, robot):
        import pinocchio as pin

        self.robot = robot
        self.pin = pin
        try:
            hash(robot)
        except TypeError:  # a description with a mutable field: built for this object alone
            built = _built.__wrapped__(robot)
        else:
            built = _built(robot)
        self.model, self.body_joint, self.tool_frame = built
        self.data = self.model.createData()


@lru_cache(maxsize=64)
def _built(robot):
    """``(pinocchio.Model, body joint id, tool frame id)`` of ``robot`` (a frozen, hashable description),
    built once per robot and process."""
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, robot.gravity])
    parent = 0
    chain = [
        ("x", pin.JointModelPX()),
        ("y", pin.JointModelPY()),
        ("z", pin.JointModelPZ()),
        ("psi", pin.JointModelRZ()),
        ("theta", pin.JointModelRY()),
        (BODY_JOINT, pin.JointModelRX()),
    ]
    for name, joint in chain:
        parent = model.addJoint(parent, joint, pin.SE3.Identity(), name)
    body = robot.body
    model.appendBodyToJoint(parent, pin.Inertia(body.mass, np.zeros(3), np.diag(body.inertia)), pin.SE3.Identity())
    body_joint = parent

    arm = robot.arm
    R_B0 = arm.R_B0
    j1 = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(R_B0, np.array(arm.base_position)), "q1")
    _append_link(pin, model, j1, arm.link1)
    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([arm.link1.length, 0.0, 0.0])), "q2")
    _append_link(pin, model, j2, arm.link2)
    # Tool frame: at the tip of link 2, with R_Be = R_B0 Rz(q1 + q2 - tool_angle) R_B0^T.
    # In joint 2's frame (R_B2 = R_B0 Rz(q1 + q2)) that is Rz(-tool_angle) R_B0^T.
    R_2e = rot_z(-arm.tool_angle) @ R_B0.T
    placement = pin.SE3(R_2e, np.array([arm.link2.length, 0.0, 0.0]))
    tool_frame = model.addFrame(pin.Frame(TOOL_FRAME, j2, 0, placement, pin.FrameType.OP_FRAME))
    return model, body_joint, tool_frame


def _append_link(pin, model, joint, link):
    com = np.array([link.com_fraction * link.length, 0.0, 0.0])
    inertia = pin.Inertia(link.mass, com, np.diag(link.inertia))
    model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
