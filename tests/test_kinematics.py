import numpy as np
import pytest

from tiltquad.model.kinematics import LevenbergMarquardtIK
from tiltquad.model.reference import HoverHelix, InverseKinematicsReference
from tiltquad.core.rotations import euler_to_matrix, matrix_to_euler, rot_z

from conftest import XI0_STAB, random_states


def test_tip_hangs_0_2828_m_below_the_body_at_the_initial_pose(kinematics):
    p, R = kinematics.tool_pose(XI0_STAB)
    np.testing.assert_allclose(p, [0, 0, -8 + 0.4 / np.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(R, np.eye(3), atol=1e-12)  # ready pose q1 + q2 = 5pi/4: tool aligned with F_B


def test_tool_orientation_follows_model_md(kinematics, robot):
    rng = np.random.default_rng(0)
    R_B0 = robot.arm.R_B0
    for xi, _ in random_states(rng, 10):
        _, R_We = kinematics.tool_pose(xi)
        R_Be = R_B0 @ rot_z(xi[6] + xi[7] - 5 * np.pi / 4) @ R_B0.T
        np.testing.assert_allclose(R_We, euler_to_matrix(xi[3:6]) @ R_Be, atol=1e-12)


def test_link_directions_of_model_md(kinematics):
    """Link 1 forward-down and link 2 back-down at (3pi/4, pi/2): tip moves forward with q2 -> 0."""
    xi = XI0_STAB.copy()
    xi[7] = 0.0
    p, _ = kinematics.tool_pose(xi)
    np.testing.assert_allclose(p, [0.4 / np.sqrt(2), 0, -8 + 0.4 / np.sqrt(2)], atol=1e-12)


def test_jacobian_matches_finite_differences(kinematics):
    rng = np.random.default_rng(1)
    h = 1e-6
    for xi, _ in random_states(rng, 8, spread=0.6):
        J = kinematics.jacobian(xi)
        fd = np.zeros((6, 8))
        for k in range(8):
            e = np.zeros(8)
            e[k] = h
            fd[:, k] = (kinematics.tool_coordinates(xi + e) - kinematics.tool_coordinates(xi - e)) / (2 * h)
        np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8)


def test_jacobian_rate_matches_finite_differences(kinematics):
    rng = np.random.default_rng(2)
    h = 1e-6
    for xi, dxi in random_states(rng, 8, spread=0.6):
        J, dJ = kinematics.jacobian_and_rate(xi, dxi)
        fd = (kinematics.jacobian(xi + h * dxi) - kinematics.jacobian(xi - h * dxi)) / (2 * h)
        np.testing.assert_allclose(dJ, fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(J, kinematics.jacobian(xi), atol=1e-14)


def test_euler_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(50):
        eta = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        np.testing.assert_allclose(matrix_to_euler(euler_to_matrix(eta)), eta, atol=1e-12)


def test_ik_converges_from_a_distant_start(kinematics):
    ik = LevenbergMarquardtIK(kinematics)
    target = np.array([1.0, -0.5, -9.0, 0.1, -0.2, 0.4])
    sol = ik.solve(target, XI0_STAB)
    assert sol.converged and sol.residual < 1e-12
    np.testing.assert_allclose(kinematics.tool_coordinates(sol.xi), target, atol=1e-12)


def test_ik_reports_non_convergence(kinematics):
    ik = LevenbergMarquardtIK(kinematics, max_iterations=3)
    sol = ik.solve(np.array([5.0, 5.0, -20.0, 0.5, 0.5, 0.5]), XI0_STAB)
    assert not sol.converged and sol.iterations == 3


def test_ik_reference_stops_where_the_tool_pitch_leaves_the_euler_chart(kinematics):
    helix = HoverHelix(attitude_amplitude=(0.0, 1.7, 0.0), t_start=0.0, attitude_rate=50.0)
    ref = InverseKinematicsReference(helix, LevenbergMarquardtIK(kinematics))
    t = np.arange(100) * 1e-3
    table = ref.tabulate(t, np.array([0.7, 0, -8.7, 0, 0, 0, 3 * np.pi / 4, np.pi / 2]))
    assert not table.complete and 0 < table.valid < 100
    assert abs(1.7 * np.sin(50 * t[table.valid])) >= np.pi / 2 > abs(1.7 * np.sin(50 * t[table.valid - 1]))
    assert "Euler chart" in table.message and f"t = {t[table.valid]:.4f} s" in table.message
    assert np.all(np.isfinite(table.x1d[: table.valid]))


def test_ik_reference_stops_where_the_solver_does_not_converge(kinematics):
    ref = InverseKinematicsReference(HoverHelix(t_start=0.0, angular_rate=40.0), LevenbergMarquardtIK(kinematics, max_iterations=20))
    table = ref.tabulate(np.arange(50) * 1e-3, np.array([0.7, 0, -8.7, 0, 0, 0, 3 * np.pi / 4, np.pi / 2]))
    assert table.valid == 0 and "unreachable" in table.message and "20 LM steps" in table.message


@pytest.mark.xdist_group("study")
def test_ik_reaches_every_table_ii_sample(study, kinematics):
    """FK of the tabulated x1d equals Table II at each of the 22,501 samples to 1e-9."""
    table = study.reference_table
    assert table.complete and len(table.t) == 22501
    helix = HoverHelix()
    worst = 0.0
    for k in range(len(table.t)):
        target = helix.evaluate(table.t[k])[0]
        worst = max(worst, np.max(np.abs(kinematics.tool_coordinates(table.x1d[k]) - target)))
    assert worst < 1e-9


@pytest.mark.xdist_group("study")
def test_reference_rates_are_the_derivatives_of_the_reference(study, kinematics):
    table = study.reference_table
    Ts = table.t[1] - table.t[0]
    k = np.arange(2600, 22400)  # away from the velocity jump at 2.5 s
    fd_v = (table.x1d[k + 1] - table.x1d[k - 1]) / (2 * Ts)
    fd_a = (table.dx1d[k + 1] - table.dx1d[k - 1]) / (2 * Ts)
    scale_v = np.max(np.abs(table.dx1d[k]))
    scale_a = np.max(np.abs(table.ddx1d[k]))
    assert np.max(np.abs(fd_v - table.dx1d[k])) < 1e-3 * scale_v
    assert np.max(np.abs(fd_a - table.ddx1d[k])) < 1e-3 * scale_a
    # The task-space velocity of the reference is the helix's: J dx1d = dxi_e,d.
    helix = HoverHelix()
    for kk in k[::997]:
        J = kinematics.jacobian(table.x1d[kk])
        np.testing.assert_allclose(J @ table.dx1d[kk], helix.evaluate(table.t[kk])[1], atol=1e-10)
