"""Exports to other tools: the robot as URDF or MJCF (MuJoCo), results as MATLAB ``.mat`` files.

Both read the description or results only.
"""

import re
from xml.sax.saxutils import quoteattr

import numpy as np

from ..core.rotations import matrix_to_euler, rot_z

#: Mass (kg) and inertia (kg m^2) given to each rotor link, so that simulators that refuse
#: massless moving bodies (MuJoCo) load the file; they are not part of tiltquad's dynamics.
ROTOR_PLACEHOLDER_MASS = 1e-6
ROTOR_PLACEHOLDER_INERTIA = 1e-10


def _rpy(R):
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation, also at pitch = +-pi/2."""
    R = np.asarray(R, dtype=float)
    if abs(R[2, 0]) < 1.0 - 1e-12:
        return tuple(matrix_to_euler(R))
    # gimbal lock: only roll - yaw (or roll + yaw) is defined; take yaw = 0, R = Ry(pitch) Rx(roll)
    return (float(np.arctan2(-R[1, 2], R[1, 1])), float(np.arctan2(-R[2, 0], R[0, 0])), 0.0)


def _num(v):
    """A number as 15 significant digits at most (0.831, not 0.8310000000000001; 1e-15 relative of the value)."""
    text = f"{float(v):.15g}"
    return "0" if text == "-0" else text


def _nums(values):
    return " ".join(_num(v) for v in values)


def _origin(xyz, R=None, rpy=None):
    rpy = (0.0, 0.0, 0.0) if R is None and rpy is None else (rpy if rpy is not None else _rpy(R))
    return f'<origin xyz="{_nums(xyz)}" rpy="{_nums(rpy)}"/>'


def _inertial(mass, com, inertia):
    ixx, iyy, izz = inertia
    return (f'<inertial>{_origin(com)}<mass value="{_num(mass)}"/>'
            f'<inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" izz="{_num(izz)}"/></inertial>')


#: Colours of the visual shapes (URDF materials, RGBA).
MATERIALS = {"frame": "0.3 0.3 0.3 1", "rotor": "0.12 0.47 0.71 0.8", "link": "0.17 0.63 0.17 1", "tool": "0.84 0.15 0.16 1"}


def _visual(geometry, material, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return (f'<visual>{_origin(xyz, rpy=rpy)}<geometry>{geometry}</geometry>'
            f'<material name="{material}"/></visual>')


def _cylinder(radius, length):
    return f'<cylinder radius="{_num(radius)}" length="{_num(length)}"/>'


def _box(size):
    return f'<box size="{_nums(size)}"/>'


def robot_to_urdf(robot, name="tiltquad"):
    """URDF text of a :class:`~tiltquad.model.robot.Robot`.

    Every link has a visual shape (a hub and bars for the body, discs for the rotors, cylinders for
    the arm links, a box at the tool) that URDF viewers and Pinocchio's visualizers draw.

    Links: ``body`` (the base, origin at the body centre, axes of F_B), ``link1``,
    ``link2``, ``tool`` (fixed, the tool frame F_e) and ``rotor_i`` on a continuous
    ``tilt_i`` joint about its arm (x of the joint frame, positive as alpha_i).
    Joints ``q1``/``q2`` turn about z of their frames, as in docs/model.md. The base has
    no joint to the world: load it with a free-flyer root (Pinocchio:
    ``buildModelFromXML(text, JointModelFreeFlyer())``). MuJoCo loads the file
    as a fixed base: :func:`robot_to_mjcf` writes the model MuJoCo flies.
    """
    arm, rotors = robot.arm, robot.rotors
    R_B0 = arm.R_B0
    L = rotors.arm_length
    # visual shapes only (tiltquad has no geometry of its own): a hub and one bar per rotor arm, discs
    # of radius 0.3 L on the tilting rotors, cylinders along the arm links, a small box at the tool
    hub = _visual(_cylinder(0.15 * L, 0.04), "frame")
    bars = "".join(_visual(_box((L, 0.02, 0.015)), "frame", xyz=(0.5 * L * np.cos(g), 0.5 * L * np.sin(g), 0.0),
                           rpy=(0.0, 0.0, g)) for g in rotors.azimuth)
    lines = ['<?xml version="1.0"?>', f'<robot name={quoteattr(name)}>']
    lines += [f'<material name="{k}"><color rgba="{v}"/></material>' for k, v in MATERIALS.items()]
    lines.append(f'<link name="body">{_inertial(robot.body.mass, (0, 0, 0), robot.body.inertia)}{hub}{bars}</link>')
    for i, link in enumerate((arm.link1, arm.link2), start=1):
        com = (link.com_fraction * link.length, 0.0, 0.0)
        shape = _visual(_cylinder(0.012, link.length), "link", xyz=(0.5 * link.length, 0, 0), rpy=(0.0, np.pi / 2, 0.0))
        lines.append(f'<link name="link{i}">{_inertial(link.mass, com, link.inertia)}{shape}</link>')
    lines.append('<joint name="q1" type="continuous"><parent link="body"/><child link="link1"/>'
                 f'{_origin(arm.base_position, R_B0)}<axis xyz="0 0 1"/></joint>')
    lines.append('<joint name="q2" type="continuous"><parent link="link1"/><child link="link2"/>'
                 f'{_origin((arm.link1.length, 0, 0))}<axis xyz="0 0 1"/></joint>')
    lines.append(f'<link name="tool">{_visual(_box((0.03, 0.03, 0.03)), "tool")}</link>')
    lines.append('<joint name="tool_joint" type="fixed"><parent link="link2"/><child link="tool"/>'
                 f'{_origin((arm.link2.length, 0, 0), rot_z(-arm.tool_angle) @ R_B0.T)}</joint>')
    for i, g in enumerate(rotors.azimuth, start=1):
        p = L * np.array([np.cos(g), np.sin(g), 0.0])
        m, j = ROTOR_PLACEHOLDER_MASS, ROTOR_PLACEHOLDER_INERTIA
        disc = _visual(_cylinder(0.3 * L, 0.005), "rotor")  # its axis is the joint frame's z: the thrust line untilted
        lines.append(f'<link name="rotor_{i}">{_inertial(m, (0, 0, 0), (j, j, j))}{disc}</link>')
        lines.append(f'<joint name="tilt_{i}" type="continuous"><parent link="body"/><child link="rotor_{i}"/>'
                     f'{_origin(p, rot_z(g))}<axis xyz="1 0 0"/></joint>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


#: The rotation from tiltquad's world (x north, y east, z down) to MuJoCo's (z up): a half turn about x.
R_MW = np.diag([1.0, -1.0, -1.0])
#: MJCF tilt servo: the joint's armature (kg m^2, the servo's reflected inertia; the rotor bodies carry
#: the placeholder mass only) and the shortest time constant (s) given to a position servo whose
#: robot has ideal (instantaneous) tilts: MuJoCo's servo is a spring and damper, not a set angle.
MJCF_TILT_ARMATURE = 1e-4
MJCF_TILT_TIME_MIN = 0.01


def _quat(R):
    """MuJoCo's ``quat`` (w, x, y, z) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
    return (w, x, y, z) if w >= 0 else (-w, -x, -y, -z)


def _mj_inertial(mass, com, inertia):
    return f'<inertial pos="{_nums(com)}" mass="{_num(mass)}" diaginertia="{_nums(inertia)}"/>'


def _visual_geom(kind, size, rgba, **attrs):
    extra = "".join(f' {k}="{v}"' for k, v in attrs.items())
    return f'<geom type="{kind}" size="{_nums(size)}" rgba="{rgba}" contype="0" conaffinity="0" group="1"{extra}/>'


def mjcf_pose(xi):
    """MuJoCo's free-joint ``qpos`` (7,) of tiltquad's body pose ``xi[:6]`` (m, rad): the position and
    the quaternion (w, x, y, z) of R_MB = R_MW R_WB, MuJoCo's world being tiltquad's turned z up."""
    from ..core.rotations import euler_matrix

    xi = np.asarray(xi, dtype=float)
    R_WB = np.asarray(euler_matrix(xi[3], xi[4], xi[5]))
    return np.concatenate([R_MW @ xi[:3], _quat(R_MW @ R_WB)])


def mjcf_state(xi, dxi, alpha):
    """MuJoCo's ``(qpos, qvel)`` of the exported model (:func:`robot_to_mjcf`) for tiltquad's state ``xi``,
    ``dxi`` (8,) and the tilts ``alpha`` (n,) rad, at rest: qpos (7 + n + 2,) the free joint, the tilts,
    q1, q2; qvel (6 + n + 2,) the body's velocity in MuJoCo's world, its rates in F_B, 0, dq1, dq2."""
    from ..core.rotations import body_rate_matrix

    xi, dxi, alpha = (np.asarray(v, dtype=float) for v in (xi, dxi, alpha))
    qpos = np.concatenate([mjcf_pose(xi), alpha, xi[6:]])
    qvel = np.concatenate([R_MW @ dxi[:3], body_rate_matrix(xi[3:6]) @ dxi[3:6], np.zeros(alpha.size), dxi[6:]])
    return qpos, qvel


def xi_of_mjcf(qpos):
    """tiltquad's coordinates ``xi`` (8,) (m, rad) of the exported model's ``qpos``: the inverse of
    :func:`mjcf_pose` for the body, and the arm's joints (its last two entries)."""
    from scipy.spatial.transform import Rotation

    qpos = np.asarray(qpos, dtype=float)
    w, x, y, z = qpos[3:7]
    R_MB = Rotation.from_quat([x, y, z, w]).as_matrix()
    return np.concatenate([R_MW.T @ qpos[:3], matrix_to_euler(R_MW.T @ R_MB), qpos[-2:]])


def robot_to_mjcf(robot, name="tiltquad", *, actuators=None, xi=None, surfaces=(), ground=None, timestep=0.001):
    """MJCF text (MuJoCo's model format) of a :class:`~tiltquad.model.robot.Robot` that MuJoCo loads and flies.

    Parameters
    ----------
    robot : tiltquad.model.robot.Robot
    name : str
    actuators : tiltquad.model.robot.Actuators, optional
        Their limits and lags (default: the robot's own).
    xi : (8,) array, optional
        The pose the model starts in (m, rad; default: hovering at the origin, the paper's arm pose).
    surfaces : sequence of tiltquad.model.contact.Surface or SurfaceConfig
        Contact planes, written as planes the tool's sphere collides with (MuJoCo's own soft contact,
        not tiltquad's spring and damper: the geometry, not the contact law).
    ground : float or None
        Altitude (m) of a floor plane; None: none.
    timestep : float
        s, MuJoCo's step (RK4).

    The world is tiltquad's turned z up (:data:`R_MW`: x north, y west, z up), gravity ``-robot.gravity``
    along z; the bodies keep tiltquad's frames (docs/model.md): ``body`` (free joint ``root``),
    ``rotor_i`` on hinge ``tilt_i`` about its arm, ``link1``, ``link2`` on hinges ``q1``, ``q2``, the
    tool's site ``tool`` (frame F_e). Actuators, in this order: ``thrust_i`` (N, ``K_f w_i^2``) at each
    rotor's site along its thrust line with the drag torque ``s_i K_d / K_f`` per newton on the same axis;
    ``tilt_i``, a position servo (rad) of the robot's servo time constant (at least
    :data:`MJCF_TILT_TIME_MIN`); ``tau_1``, ``tau_2`` (N m) on the joints. The motors' and joints' lags
    are MuJoCo's first-order filter on the thrust and torque; the limits are the control ranges.
    Keyframe 0 (``start``) holds ``xi`` and the hover thrusts (MuJoCo's own zero pose has every hinge at 0,
    the arm straight up): ``mujoco.mj_resetDataKeyframe(model, data, 0)``. Rotor bodies carry the URDF's placeholder mass only (:data:`ROTOR_PLACEHOLDER_MASS`).
    """
    from ..core.rotations import rot_z

    act = robot.actuators if actuators is None else actuators
    arm, rotors = robot.arm, robot.rotors
    L = rotors.arm_length
    xi0 = np.array([0, 0, 0, 0, 0, 0, 3 * np.pi / 4, np.pi / 2], dtype=float) if xi is None else np.asarray(xi, float)
    pose = mjcf_pose(xi0)
    lines = [f'<mujoco model={quoteattr(name)}>',
             '<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
             f'<option timestep="{_num(timestep)}" integrator="RK4" gravity="0 0 {_num(-robot.gravity)}"/>',
             '<visual><global offwidth="1280" offheight="960"/></visual>',
             '<worldbody>',
             '<light name="sun" pos="0 0 20" dir="0 0.3 -1" directional="true"/>']
    if ground is not None:
        lines.append(f'<geom name="ground" type="plane" size="0 0 0.1" pos="0 0 {_num(ground)}" '
                     'rgba="0.85 0.85 0.8 1"/>')
    for i, sf in enumerate(surfaces):
        n = np.asarray(sf.normal, dtype=float)
        n_M = R_MW @ (n / np.linalg.norm(n))
        # a plane's normal is its frame's z: any frame with that z
        helper = np.array([1.0, 0, 0]) if abs(n_M[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(helper, n_M)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(n_M, x), n_M])
        lines.append(f'<geom name="surface_{i}" type="plane" size="0.6 0.6 0.05" pos="{_nums(R_MW @ np.asarray(sf.point, float))}" '
                     f'quat="{_nums(_quat(R))}" rgba="0.6 0.6 0.7 0.6"/>')
    lines.append(f'<body name="body" pos="{_nums(pose[:3])}" quat="{_nums(pose[3:])}">')
    lines.append('<freejoint name="root"/>')
    lines.append(_mj_inertial(robot.body.mass, (0, 0, 0), robot.body.inertia))
    lines.append(_visual_geom("cylinder", (0.15 * L, 0.02), MATERIALS["frame"]))
    for g in rotors.azimuth:
        lines.append(_visual_geom("box", (0.5 * L, 0.01, 0.0075), MATERIALS["frame"],
                                  pos=_nums((0.5 * L * np.cos(g), 0.5 * L * np.sin(g), 0.0)),
                                  quat=_nums(_quat(rot_z(g)))))
    tau_tilt = max(float(act.servo_time_constant), MJCF_TILT_TIME_MIN)
    kv = 10.0 * MJCF_TILT_ARMATURE / tau_tilt  # the armature's own pole 10x faster than the servo's 1/tau
    kp = kv / tau_tilt
    for i, g in enumerate(rotors.azimuth, start=1):
        p = L * np.array([np.cos(g), np.sin(g), 0.0])
        m, j = ROTOR_PLACEHOLDER_MASS, ROTOR_PLACEHOLDER_INERTIA
        lines.append(f'<body name="rotor_{i}" pos="{_nums(p)}" quat="{_nums(_quat(rot_z(g)))}">')
        lines.append(f'<joint name="tilt_{i}" type="hinge" axis="1 0 0" armature="{_num(MJCF_TILT_ARMATURE)}" limited="false"/>')
        lines.append(_mj_inertial(m, (0, 0, 0), (j, j, j)))
        lines.append(_visual_geom("cylinder", (0.3 * L, 0.0025), MATERIALS["rotor"]))
        lines.append(f'<site name="rotor_{i}" size="0.01"/>')  # its z: the rotor's axis, the thrust along -z
        lines.append('</body>')
    for i, link in enumerate((arm.link1, arm.link2), start=1):
        if i == 1:
            lines.append(f'<body name="link1" pos="{_nums(arm.base_position)}" quat="{_nums(_quat(arm.R_B0))}">')
        else:
            lines.append(f'<body name="link2" pos="{_nums((arm.link1.length, 0, 0))}">')
        lines.append(f'<joint name="q{i}" type="hinge" axis="0 0 1" limited="false"/>')
        lines.append(_mj_inertial(link.mass, (link.com_fraction * link.length, 0.0, 0.0), link.inertia))
        lines.append(_visual_geom("capsule", (0.012,), MATERIALS["link"], fromto=f"0 0 0 {_num(link.length)} 0 0"))
    R_2e = rot_z(-arm.tool_angle) @ np.asarray(arm.R_B0).T
    lines.append(f'<body name="tool" pos="{_nums((arm.link2.length, 0, 0))}" quat="{_nums(_quat(R_2e))}">')
    lines.append('<site name="tool" size="0.015" rgba="0.84 0.15 0.16 1"/>')
    # the tool's sphere is what touches the surfaces (radius 0: not a shape MuJoCo takes; 5 mm)
    lines.append(f'<geom name="tool_tip" type="sphere" size="0.005" rgba="{MATERIALS["tool"]}"/>')
    lines += ['</body>', '</body>', '</body>', '</body>', '</worldbody>', '<actuator>']

    def motor(attrs, tau):
        """A force actuator, lagged by MuJoCo's first-order filter (a ``general`` one) when ``tau`` > 0."""
        if tau > 0:
            return f'<general {attrs} dyntype="filter" dynprm="{_num(tau)}" gaintype="fixed" gainprm="1" biastype="none"/>'
        return f'<motor {attrs}/>'

    w_hi = act.w_max
    for i, s in enumerate(rotors.spin, start=1):
        span = f' ctrlrange="{_num(rotors.kf * act.w_min ** 2)} {_num(rotors.kf * w_hi ** 2)}"' if w_hi is not None else \
            f' ctrllimited="true" ctrlrange="{_num(rotors.kf * act.w_min ** 2)} 1e9"'
        lines.append(motor(f'name="thrust_{i}" site="rotor_{i}" gear="0 0 -1 0 0 {_num(-s * rotors.kd / rotors.kf)}"{span}',
                           act.motor_time_constant))
    for i in range(1, rotors.count + 1):
        span = (f' ctrlrange="{_num(act.alpha_min)} {_num(act.alpha_max)}"' if act.alpha_min is not None else "")
        lines.append(f'<position name="tilt_{i}" joint="tilt_{i}" kp="{_num(kp)}" kv="{_num(kv)}"{span}/>')
    for i in (1, 2):
        span = f' ctrlrange="{_num(-act.torque_max[i - 1])} {_num(act.torque_max[i - 1])}"' if act.torque_max else ""
        lines.append(motor(f'name="tau_{i}" joint="q{i}"{span}', act.joint_time_constant))
    lines.append('</actuator>')
    # the start: MuJoCo's qpos0 has every hinge at 0 (the arm straight up); mj_resetDataKeyframe(m, d, 0)
    hover = np.array([robot.total_mass * robot.gravity / rotors.count] * rotors.count)
    start = np.concatenate([pose, np.zeros(rotors.count), xi0[6:]])
    ctrl = np.concatenate([hover, np.zeros(rotors.count), [0.0, 0.0]])
    lines += ['<keyframe>', f'<key name="start" qpos="{_nums(start)}" ctrl="{_nums(ctrl)}"/>', '</keyframe>', '</mujoco>']
    return "\n".join(lines) + "\n"


def _matlab_name(name, taken=()):
    """A MATLAB variable name for ``name`` (word characters, a letter first, at most 63 long), not in ``taken``."""
    clean = re.sub(r"\W", "_", str(name))
    clean = clean if clean[:1].isalpha() else f"run_{clean}"
    base, k = clean[:63], 2
    while clean[:63] in taken:
        suffix = f"_{k}"
        clean, k = base[:63 - len(suffix)] + suffix, k + 1
    return clean[:63]


def result_names(paths):
    """A name per result file: its stem, or (where stems repeat, as every ``tiltquad run``'s
    ``result.parquet`` does) its folder and stem."""
    from collections import Counter
    from pathlib import Path

    paths = [Path(p) for p in paths]
    stems = Counter(p.stem for p in paths)
    return [p.stem if stems[p.stem] == 1 else f"{p.resolve().parent.name}_{p.stem}" for p in paths]


def results_to_mat(results, path):
    """Write runs to a ``.mat`` file: one struct per run, fields named as the logged signals.

    Parameters
    ----------
    results : dict of str to SimResult
        Runs by name; names become struct names (non-word characters -> '_'; a name that would
        repeat another gets ``_2``, ``_3`` ...: no run overwrites another).
    path : path
        The file to write (MATLAB 5 format, compressed): ``load('file.mat')`` in MATLAB,
        ``scipy.io.loadmat`` in Python.
    """
    from scipy.io import savemat

    structs = {}
    for name, res in results.items():
        fields = {k: np.asarray(v) for k, v in res.signals.items()}
        fields.update(status=str(res.status), message=res.message)
        structs[_matlab_name(name, structs)] = fields
    savemat(path, structs, do_compression=True, oned_as="column")
    return list(structs)
