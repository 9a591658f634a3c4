"""The Pinocchio dynamics against an independent Lagrangian, analytic cases and invariants."""

import dataclasses

import numpy as np
import pytest

from tiltquad.model.dynamics import Dynamics, body_wrench, generalized_force
from tiltquad.model.multibody import PIN_ORDER
from tiltquad.model.robot import Robot
from tiltquad.sim.integrators import rk4_step

from conftest import random_states


# --- An independent formulation: positions and rotations of the three bodies written out in numpy,
# --- Jacobians by complex step (exact to rounding), M = sum J_v^T m J_v + J_w^T I J_w.

def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def bodies(robot, xi):
    """[(mass, inertia (3,3) in body axes, com in W (3,), R_W_body (3,3))] for body, link 1, link 2."""
    x, y, z, phi, theta, psi, q1, q2 = xi
    R_WB = _rz(psi) @ _ry(theta) @ _rx(phi)
    p_B = np.array([x, y, z])
    arm = robot.arm
    R_B0 = arm.R_B0
    R_B1 = R_B0 @ _rz(q1)
    R_B2 = R_B0 @ _rz(q1 + q2)
    l1, l2 = arm.link1, arm.link2
    base = np.array(arm.base_position)
    com1 = base + R_B1 @ np.array([l1.com_fraction * l1.length, 0, 0])
    end1 = base + R_B1 @ np.array([l1.length, 0, 0])
    com2 = end1 + R_B2 @ np.array([l2.com_fraction * l2.length, 0, 0])
    return [
        (robot.body.mass, np.diag(robot.body.inertia), p_B, R_WB),
        (l1.mass, np.diag(l1.inertia), p_B + R_WB @ com1, R_WB @ R_B1),
        (l2.mass, np.diag(l2.inertia), p_B + R_WB @ com2, R_WB @ R_B2),
    ]


def independent_mass_matrix(robot, xi):
    h = 1e-30
    n_b = 3
    Jv = np.zeros((n_b, 3, 8))
    Jw = np.zeros((n_b, 3, 8))
    base = bodies(robot, xi)
    for k in range(8):
        d = np.zeros(8, dtype=complex)
        d[k] = 1j * h
        moved = bodies(robot, xi + d)
        for b in range(n_b):
            Jv[b, :, k] = moved[b][2].imag / h
            dR = moved[b][3].imag / h
            W = base[b][3].T @ dR  # skew matrix of the body-frame angular velocity per unit rate
            Jw[b, :, k] = [W[2, 1], W[0, 2], W[1, 0]]
    M = np.zeros((8, 8))
    for b, (m, inertia, _, _) in enumerate(base):
        M += m * Jv[b].T @ Jv[b] + Jw[b].T @ inertia @ Jw[b]
    return M, Jv


def independent_bias(robot, xi, dxi):
    """V dxi + G from the Lagrangian: Christoffel terms with dM/dxi by central differences."""
    h = 1e-6
    dM = np.zeros((8, 8, 8))
    for k in range(8):
        e = np.zeros(8)
        e[k] = h
        dM[k] = (independent_mass_matrix(robot, xi + e)[0] - independent_mass_matrix(robot, xi - e)[0]) / (2 * h)
    # c_i = sum_jk (dM_ij/dxi_k - 1/2 dM_jk/dxi_i) dxi_j dxi_k
    c = np.einsum("kij,j,k->i", dM, dxi, dxi) - 0.5 * np.einsum("ijk,j,k->i", dM, dxi, dxi)
    _, Jv = independent_mass_matrix(robot, xi)
    masses = [b[0] for b in bodies(robot, xi)]
    G = -robot.gravity * sum(m * Jv[b, 2, :] for b, m in enumerate(masses))
    return c + G, G


@pytest.mark.parametrize("seed", range(4))
def test_mass_matrix_matches_independent_lagrangian(dynamics, seed):
    rng = np.random.default_rng(seed)
    for xi, _ in random_states(rng, 3):
        M_ref, _ = independent_mass_matrix(dynamics.robot, xi)
        M = dynamics.mass_matrix(xi)
        np.testing.assert_allclose(M, M_ref, rtol=1e-10, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("seed", range(3))
def test_bias_matches_independent_lagrangian(dynamics, seed):
    rng = np.random.default_rng(10 + seed)
    for xi, dxi in random_states(rng, 2):
        h_ref, G_ref = independent_bias(dynamics.robot, xi, dxi)
        np.testing.assert_allclose(dynamics.gravity(xi), G_ref, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(dynamics.bias(xi, dxi), h_ref, rtol=1e-6, atol=1e-7)


def test_other_robot_parameters_match_too():
    robot = Robot(body={"mass": 2.0, "inertia": (0.03, 0.02, 0.04)},
                  arm={"base_position": (0.05, 0.0, 0.1), "tool_angle": 1.0,
                       "link1": {"length": 0.3, "mass": 0.3, "inertia": (1e-5, 2e-3, 2e-3), "com_fraction": 0.3},
                       "link2": {"length": 0.25, "mass": 0.2, "inertia": (2e-5, 1e-3, 1e-3)}})
    dyn = Dynamics(robot)
    rng = np.random.default_rng(5)
    for xi, dxi in random_states(rng, 2):
        np.testing.assert_allclose(dyn.mass_matrix(xi), independent_mass_matrix(robot, xi)[0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(dyn.bias(xi, dxi), independent_bias(robot, xi, dxi)[0], rtol=1e-6, atol=1e-7)


def test_free_fall_accelerates_every_body_at_g(dynamics):
    rng = np.random.default_rng(3)
    for xi, _ in random_states(rng, 5):
        acc = dynamics.forward(xi, np.zeros(8), np.zeros(8))
        np.testing.assert_allclose(acc, [0, 0, 9.81, 0, 0, 0, 0, 0], atol=1e-12)


def test_forward_dynamics_solves_the_equation_of_motion(dynamics):
    rng = np.random.default_rng(4)
    for xi, dxi in random_states(rng, 5):
        f = rng.normal(size=8)
        acc = dynamics.forward(xi, dxi, f)
        M, h = dynamics.mass_and_bias(xi, dxi)
        np.testing.assert_allclose(M @ acc + h, f, rtol=1e-10, atol=1e-10)


def test_generalized_force_map_is_the_body_jacobian_transpose(dynamics):
    """F_QM = [R f, T^T tau, tau_link] equals Pinocchio's J_B^T [f; tau] for a wrench on the body."""
    pin = dynamics.multibody.pin
    model, data = dynamics.multibody.model, dynamics.multibody.data
    rng = np.random.default_rng(6)
    for xi, _ in random_states(rng, 5):
        wrench = rng.normal(size=6)
        tau = rng.normal(size=2)
        pin.computeJointJacobians(model, data, xi[PIN_ORDER])
        J = pin.getJointJacobian(model, data, dynamics.multibody.body_joint, pin.ReferenceFrame.LOCAL)
        expected = (J.T @ wrench)[PIN_ORDER]
        expected[6:] += tau
        got = generalized_force(xi, wrench, tau)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
        w2, t2 = body_wrench(xi, got)
        np.testing.assert_allclose(w2, wrench, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(t2, tau)


def _energy_drift(dyn, xi, dxi, step, duration):
    zero = np.zeros(8)
    y = np.concatenate([xi, dxi])
    f = lambda t, y: np.concatenate([y[8:], dyn.forward(y[:8], y[8:], zero)])  # noqa: E731
    e0 = dyn.kinetic_energy(xi, dxi) + dyn.potential_energy(xi)
    for k in range(int(round(duration / step))):
        y = rk4_step(f, k * step, y, step)
    e1 = dyn.kinetic_energy(y[:8], y[8:]) + dyn.potential_energy(y[:8])
    return abs(e1 - e0) / abs(dyn.kinetic_energy(xi, dxi)), y


def test_free_flight_without_gravity_conserves_energy_over_10_s():
    dyn = Dynamics(Robot(gravity=0.0))
    xi = np.array([0, 0, -8, 0.1, -0.2, 0.3, 2.2, 1.4])
    dxi = np.array([0.2, -0.1, 0.3, 0.8, -0.5, 0.6, 2.0, -3.0])
    drift, y = _energy_drift(dyn, xi, dxi, 1e-3, 10.0)
    assert drift < 1e-8
    assert np.all(np.abs(np.cos(y[4])) > 1e-3)


def test_free_fall_with_gravity_conserves_total_energy(dynamics):
    xi = np.array([0, 0, -8, 0.1, -0.2, 0.3, 2.2, 1.4])
    dxi = np.array([0.2, -0.1, 0.3, 0.8, -0.5, 0.6, 2.0, -3.0])
    drift, _ = _energy_drift(dynamics, xi, dxi, 1e-3, 2.0)
    assert drift < 1e-8


def test_rk4_error_shrinks_at_fourth_order():
    dyn = Dynamics(Robot(gravity=0.0))
    xi = np.array([0, 0, -8, 0.1, -0.2, 0.3, 2.2, 1.4])
    dxi = np.array([0.2, -0.1, 0.3, 2.8, -1.5, 1.6, 6.0, -8.0])
    finals = [_energy_drift(dyn, xi, dxi, h, 1.0)[1] for h in (4e-3, 2e-3, 1e-3, 2.5e-4)]
    err = [np.max(np.abs(f - finals[-1])) for f in finals[:3]]
    ratios = [err[0] / err[1], err[1] / err[2]]
    assert all(10 < r < 22 for r in ratios), ratios


def test_the_dynamics_and_the_kinematics_of_one_robot_share_one_pinocchio_model():
    from tiltquad.model.kinematics import Kinematics

    robot = Robot()
    dyn, kin, other = Dynamics(robot), Kinematics(robot), Dynamics(Robot())
    assert dyn.multibody.model is kin.multibody.model is other.multibody.model  # equal robots, one model
    assert dyn.multibody.data is not kin.multibody.data  # each its own workspace (Pinocchio's Model and Data)
    heavier = Dynamics(dataclasses.replace(robot, body=dataclasses.replace(robot.body, mass=robot.body.mass + 1.0)))
    assert heavier.multibody.model is not dyn.multibody.model
    xi = np.array([0.1, -0.2, -1.0, 0.1, -0.2, 0.3, 0.5, -0.4])
    assert heavier.mass_matrix(xi)[0, 0] == pytest.approx(dyn.mass_matrix(xi)[0, 0] + 1.0)
    kin.tool_pose(xi)  # a kinematics call between two dynamics calls leaves them as they were
    np.testing.assert_array_equal(dyn.mass_matrix(xi), Dynamics(robot).mass_matrix(xi))
