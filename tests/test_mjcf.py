"""The MJCF export in MuJoCo, an engine independent of ours: its mass matrix and bias are ours (in MuJoCo's
coordinates: a free joint's world velocity and body rates), and a recorded run's delivered commands
replayed in MuJoCo fly the run again."""

import numpy as np
import pytest

from tiltquad.model.export import R_MW, ROTOR_PLACEHOLDER_MASS, mjcf_state, robot_to_mjcf, xi_of_mjcf
from tiltquad.model.robot import Robot
from tiltquad.core.rotations import body_rate_matrix

from conftest import random_states
from test_chain import OTHER

mujoco = pytest.importorskip("mujoco")

#: MuJoCo's degrees of freedom: the free joint (v_M, w_B), the tilts, then q1 and q2.
ROOT, TILTS, ARM = slice(0, 6), slice(6, 10), slice(10, 12)


def _load(robot, **options):
    model = mujoco.MjModel.from_xml_string(robot_to_mjcf(robot, **options))
    return model, mujoco.MjData(model)


def _set(model, data, xi, dxi, alpha=np.zeros(4)):
    data.qpos[:], data.qvel[:] = mjcf_state(xi, dxi, alpha)


def _velocity_map(xi):
    """J (12, 8): MuJoCo's qvel = J dxi (the tilts at rest)."""
    J = np.zeros((12, 8))
    J[0:3, 0:3] = R_MW
    J[3:6, 3:6] = body_rate_matrix(xi[3:6])
    J[10, 6] = J[11, 7] = 1.0
    return J


def _weightless_rotors(model):
    """The rotors' placeholder masses (1e-6 kg) taken to 1e-12 kg: tiltquad's rotors are massless."""
    for i in range(1, 5):
        model.body_mass[model.body(f"rotor_{i}").id] = 1e-12
        model.body_inertia[model.body(f"rotor_{i}").id] = 1e-16


def _full_mass(model, data):
    """MuJoCo's mass matrix (nv, nv), dense (mj_fullM's arguments differ between MuJoCo 3 and 4)."""
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)
    return M


def _state(data):
    return xi_of_mjcf(data.qpos)


def test_the_exported_model_loads_with_its_joints_actuators_and_sites():
    model, data = _load(Robot(), ground=0.0)
    joints = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    actuators = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in range(model.nu)]
    assert joints == ["root", "tilt_1", "tilt_2", "tilt_3", "tilt_4", "q1", "q2"]
    assert actuators == [f"thrust_{i}" for i in range(1, 5)] + [f"tilt_{i}" for i in range(1, 5)] + ["tau_1", "tau_2"]
    assert model.nq == 13 and model.nv == 12
    assert abs(model.body_mass.sum() - Robot().total_mass - 4 * ROTOR_PLACEHOLDER_MASS) < 1e-12
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)  # the paper's start pose: the tool 0.2828 m below the body, z up
    tool = data.site("tool").xpos
    assert np.allclose(tool, [0.0, 0.0, -0.2828], atol=1e-4), tool


@pytest.mark.parametrize("robot", [Robot(), OTHER], ids=["table-i", "other"])
def test_mass_matrix_and_bias_are_ours_at_random_states(robot):
    """J^T M_mj J = M and J^T (c_mj + M_mj dJ dxi) = h (Lagrange's equations in our coordinates): to the
    rotors' placeholder masses with the exported file (4e-6 kg of 1.665: measured 2.4e-6 of the largest
    entry), to 1e-10 with those masses taken to 1e-12 kg."""
    from tiltquad.model.dynamics import Dynamics

    dyn = Dynamics(robot)
    exported, _ = _load(robot)
    weightless, _ = _load(robot)
    _weightless_rotors(weightless)
    for model, tol in ((exported, 1e-5), (weightless, 1e-10)):
        data = mujoco.MjData(model)
        for xi, dxi in random_states(np.random.default_rng(3), 10):
            _set(model, data, xi, dxi)
            mujoco.mj_forward(model, data)
            M_mj = _full_mass(model, data)
            J = _velocity_map(xi)
            eps = 1e-5  # dJ by central differences: an error of eps^2
            dJ_dxi = (_velocity_map(xi + eps * dxi) - _velocity_map(xi - eps * dxi)) / (2 * eps) @ dxi
            M = dyn.mass_matrix(xi)
            h = dyn.bias(xi, dxi)
            np.testing.assert_allclose(J.T @ M_mj @ J, M, rtol=0, atol=tol * np.abs(M).max())
            np.testing.assert_allclose(J.T @ (data.qfrc_bias + M_mj @ dJ_dxi), h, rtol=0, atol=tol * np.abs(h).max())


def _replay(model, robot, s):
    """The run's delivered thrusts and joint torques held over each sample, its tilts set, in MuJoCo: the
    largest position (m) and angle (rad) differences from the recorded states."""
    model.actuator_gainprm[4:8, 0] = 0.0  # the tilts are set, not servoed: tiltquad's tilts are massless
    model.actuator_biasprm[4:8, :] = 0.0
    data = mujoco.MjData(model)
    _set(model, data, s["xi"][0], s["dxi"][0], s["alpha_act"][0])
    worst_p = worst_a = 0.0
    for k in range(len(s["t"]) - 1):
        data.qpos[7:11] = s["alpha_act"][k]
        data.qvel[TILTS] = 0.0
        data.ctrl[:4] = robot.rotors.kf * s["w_act"][k] ** 2
        data.ctrl[8:10] = s["tau_act"][k]
        mujoco.mj_step(model, data)
        e = _state(data) - s["xi"][k + 1]
        worst_p, worst_a = max(worst_p, np.abs(e[:3]).max()), max(worst_a, np.abs(e[3:]).max())
    return worst_p, worst_a


def test_a_recorded_runs_delivered_commands_replayed_in_mujoco_fly_the_run_again():
    """The paper's stabilization (no wind) flown by tiltquad for 2 s; MuJoCo (RK4 at the same 1 ms step),
    given the run's delivered thrusts and joint torques and its tilts, follows the recorded state open loop:
    to 1 mm and 1 mrad with the exported file (measured 3.3e-4 m: the rotors' placeholder masses, the
    same at a 4x finer step), to 1e-8 with those masses taken to 1e-12 kg (measured 3e-10: the two
    engines integrate the same equations)."""
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario

    sc = scenarios.load("paper-stabilization").with_changes({"duration": 2.0, "wind": {"kind": "none"},
                                                            "rms_windows": []})
    s = run_scenario(sc, backend="compiled").signals
    assert np.abs(s["xi"][-1] - s["xi"][0]).max() > 0.1  # a flight, not a rest
    robot = sc.plant_robot
    model, _ = _load(robot, timestep=sc.sample_time / sc.integrator.substeps)
    worst_p, worst_a = _replay(model, robot, s)
    assert worst_p < 1e-3 and worst_a < 1e-3, (worst_p, worst_a)
    model, _ = _load(robot, timestep=sc.sample_time / sc.integrator.substeps)
    _weightless_rotors(model)
    worst_p, worst_a = _replay(model, robot, s)
    assert worst_p < 1e-8 and worst_a < 1e-8, (worst_p, worst_a)


def test_a_scenarios_start_ground_and_surfaces_are_where_tiltquads_are(tmp_path):
    """`tiltquad export-mjcf --scenario contact-push`: the start pose, the ground and the wall (their normal
    and a point on them) in MuJoCo's z-up world; the tool's sphere touches the wall, nothing else collides."""
    from tiltquad import scenarios
    from tiltquad.cli import main
    from tiltquad.model.kinematics import Kinematics

    assert main(["export-mjcf", "--scenario", "contact-push", "--out", str(tmp_path / "push.xml")]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "push.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    sc = scenarios.load("contact-push")
    xi0 = np.array(sc.initial.xi)
    np.testing.assert_allclose(_state(data), xi0, atol=1e-12)
    p_tool, R_tool = Kinematics(sc.plant_robot).tool_pose(xi0)
    np.testing.assert_allclose(data.site("tool").xpos, R_MW @ p_tool, atol=1e-12)
    np.testing.assert_allclose(data.site("tool").xmat.reshape(3, 3), R_MW @ R_tool, atol=1e-12)
    wall = sc.contact.surfaces[0]
    geom = data.geom("surface_0")
    normal = np.asarray(wall.normal, float) / np.linalg.norm(wall.normal)
    np.testing.assert_allclose(geom.xmat.reshape(3, 3)[:, 2], R_MW @ normal, atol=1e-12)
    assert abs((geom.xpos - R_MW @ np.asarray(wall.point, float)) @ (R_MW @ normal)) < 1e-12
    assert data.geom("ground").xpos[2] == sc.ground.altitude
    colliding = [model.geom(i).name for i in range(model.ngeom) if model.geom_contype[i] or model.geom_conaffinity[i]]
    assert colliding == ["ground", "surface_0", "tool_tip"]


def test_export_mjcf_is_refused_in_one_line(tmp_path, capsys):
    from promises import refused

    assert "no such scenario file" in refused(capsys, "export-mjcf", "--scenario", "nope", "--out", tmp_path / "r.xml")
    assert ".xml" in refused(capsys, "export-mjcf", "--out", tmp_path / "r.urdf")
    assert not list(tmp_path.iterdir())


def test_lagged_limited_actuators_are_mujocos_filters_servos_and_ranges(tmp_path):
    """realistic-tracking's actuators: the thrust (and a lagged joint's torque) lags by MuJoCo's first-order
    filter of the motor's (the joint's) time constant; the tilt servo answers as a lag of the servo's time
    constant (kv / kp); the ranges are the limits; held at hover thrust from its start it flies (no
    blow-up of the stiff servo) for 0.5 s."""
    from tiltquad import scenarios
    from tiltquad.cli import main

    assert main(["export-mjcf", "--scenario", "realistic-tracking", "--out", str(tmp_path / "r.xml")]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "r.xml"))
    act = scenarios.load("realistic-tracking").plant_robot.actuators
    kf = scenarios.load("realistic-tracking").plant_robot.rotors.kf
    filt = int(mujoco.mjtDyn.mjDYN_FILTER)
    assert act.motor_time_constant > 0 and list(model.actuator_dyntype[:4]) == [filt] * 4
    np.testing.assert_allclose(model.actuator_dynprm[:4, 0], act.motor_time_constant)
    joints = filt if act.joint_time_constant > 0 else int(mujoco.mjtDyn.mjDYN_NONE)  # no lag: a plain motor
    assert list(model.actuator_dyntype[8:]) == [joints] * 2
    from tiltquad.model.robot import Actuators

    lagged = mujoco.MjModel.from_xml_string(robot_to_mjcf(Robot(), actuators=Actuators(joint_time_constant=0.048)))
    assert list(lagged.actuator_dyntype[8:]) == [filt] * 2 and np.allclose(lagged.actuator_dynprm[8:, 0], 0.048)
    kp, kv = model.actuator_gainprm[4, 0], -model.actuator_biasprm[4, 2]
    assert kv / kp == pytest.approx(max(act.servo_time_constant, 0.01))
    np.testing.assert_allclose(model.actuator_ctrlrange[0], [kf * act.w_min ** 2, kf * act.w_max ** 2])
    np.testing.assert_allclose(model.actuator_ctrlrange[4], [act.alpha_min, act.alpha_max])
    np.testing.assert_allclose(model.actuator_ctrlrange[8], [-act.torque_max[0], act.torque_max[0]])
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.act[:] = data.ctrl[np.flatnonzero(model.actuator_dyntype == filt)]  # the filters start at hover
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.abs(data.qpos[7:11]).max() < 0.1
