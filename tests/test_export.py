import subprocess
import sys

import numpy as np
import pytest

from tiltquad.model.dynamics import Dynamics
from tiltquad.model.export import ROTOR_PLACEHOLDER_MASS, results_to_mat, robot_to_urdf
from tiltquad.model.kinematics import Kinematics
from tiltquad.model.robot import Robot

from test_chain import OTHER


@pytest.mark.parametrize("robot", [Robot(), OTHER], ids=["table-i", "other"])
def test_urdf_loads_in_pinocchio_with_our_arm_inertia_and_tool(robot):
    import pinocchio as pin

    model = pin.buildModelFromXML(robot_to_urdf(robot), pin.JointModelFreeFlyer())
    data = model.createData()
    names = [model.names[i] for i in range(model.njoints)]
    assert names[:4] == ["universe", "root_joint", "q1", "q2"] and names[4:] == [f"tilt_{i}" for i in range(1, 5)]
    assert abs(sum(I.mass for I in model.inertias) - robot.total_mass - 4 * ROTOR_PLACEHOLDER_MASS) < 1e-12
    dyn, kin = Dynamics(robot), Kinematics(robot)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q1, q2 = rng.uniform(-3, 3, 2)
        q = pin.neutral(model)
        for name, ang in (("q1", q1), ("q2", q2)):
            iq = model.joints[model.getJointId(name)].idx_q
            q[iq], q[iq + 1] = np.cos(ang), np.sin(ang)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        iv = [model.joints[model.getJointId(n)].idx_v for n in ("q1", "q2")]
        xi = np.array([0, 0, 0, 0, 0, 0, q1, q2])
        np.testing.assert_allclose(M[np.ix_(iv, iv)], dyn.mass_matrix(xi)[6:, 6:], rtol=1e-12, atol=1e-15)
        pin.framesForwardKinematics(model, data, q)
        tool = data.oMf[model.getFrameId("tool")]
        p, R = kin.tool_pose(xi)
        np.testing.assert_allclose(tool.translation, p, atol=1e-12)
        np.testing.assert_allclose(tool.rotation, R, atol=1e-12)


def test_urdf_tilt_joint_turns_thrust_as_model_md(robot=Robot()):
    import pinocchio as pin

    model = pin.buildModelFromXML(robot_to_urdf(robot), pin.JointModelFreeFlyer())
    data = model.createData()
    alpha = 0.3
    q = pin.neutral(model)
    iq = model.joints[model.getJointId("tilt_1")].idx_q
    q[iq], q[iq + 1] = np.cos(alpha), np.sin(alpha)
    pin.framesForwardKinematics(model, data, q)
    rotor = data.oMf[model.getFrameId("rotor_1")]
    g = robot.rotors.azimuth[0]
    t1 = np.array([-np.sin(g), np.cos(g), 0.0])
    n1 = np.sin(alpha) * t1 - np.cos(alpha) * np.array([0, 0, 1.0])
    np.testing.assert_allclose(rotor.rotation @ [0, 0, -1.0], n1, atol=1e-12)
    np.testing.assert_allclose(rotor.translation, robot.rotors.arm_length * np.array([np.cos(g), np.sin(g), 0]), atol=1e-12)


def test_mat_round_trip(tmp_path):
    from scipy.io import loadmat

    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario

    res = run_scenario(scenarios.load("paper-stabilization").model_copy(update={"duration": 0.2}))
    names = results_to_mat({"stabilization-bc-wind": res}, tmp_path / "r.mat")
    assert names == ["stabilization_bc_wind"]
    back = loadmat(tmp_path / "r.mat", squeeze_me=False)["stabilization_bc_wind"][0, 0]
    for name, arr in res.signals.items():
        got = back[name]
        np.testing.assert_array_equal(got.reshape(arr.shape), arr)
    assert str(back["status"][0]) == "ok"


def test_export_commands(tmp_path):
    out = subprocess.run([sys.executable, "-m", "tiltquad", "export-urdf", "--out", str(tmp_path / "r.urdf")],
                         capture_output=True, text=True)
    assert out.returncode == 0 and (tmp_path / "r.urdf").read_text().startswith("<?xml")
    bad = subprocess.run([sys.executable, "-m", "tiltquad", "export-mat", str(tmp_path / "nope.parquet"), "--out",
                          str(tmp_path / "x.mat")], capture_output=True, text=True)
    assert bad.returncode == 2 and "no such result file" in bad.stderr and "Traceback" not in bad.stderr


def test_urdf_has_visual_shapes_and_short_numbers(robot):
    import re

    import pinocchio as pin

    from tiltquad.model.export import robot_to_urdf

    text = robot_to_urdf(robot)
    model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    visual = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
    owners = {model.frames[g.parentFrame].name for g in visual.geometryObjects}
    assert {"body", "link1", "link2", "tool", "rotor_1", "rotor_2", "rotor_3", "rotor_4"} <= owners
    numbers = re.findall(r"-?\d+\.\d+(?:e-?\d+)?", text)
    significant = [re.sub(r"\D", "", n.split("e")[0]).lstrip("0") for n in numbers]
    assert numbers and max(len(d) for d in significant) <= 15
    assert "0.8310000000000001" not in text and "00000000000" not in text
