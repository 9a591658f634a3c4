"""Exports to other tools: the robot as URDF, results as MATLAB ``.mat`` files.

Both read the description or results only.
"""

import re
from xml.sax.saxutils import quoteattr

import numpy as np

from .rotations import matrix_to_euler, rot_z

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
    """URDF text of a :class:`~tiltquad.robot.Robot`.

    Every link has a visual shape (a hub and bars for the body, discs for the rotors, cylinders for
    the arm links, a box at the tool) that URDF viewers and Pinocchio's visualizers draw.

    Links: ``body`` (the base, origin at the body centre, axes of F_B), ``link1``,
    ``link2``, ``tool`` (fixed, the tool frame F_e) and ``rotor_i`` on a continuous
    ``tilt_i`` joint about its arm (x of the joint frame, positive as alpha_i).
    Joints ``q1``/``q2`` turn about z of their frames, as in docs/model.md. The base has
    no joint to the world: load it with a free-flyer root (Pinocchio:
    ``buildModelFromXML(text, JointModelFreeFlyer())``). MuJoCo 3 loads the file
    as a fixed base (checked by hand with mujoco 3; add a free joint to fly it).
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
