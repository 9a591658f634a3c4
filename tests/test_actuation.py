import numpy as np

from tiltquad.actuation import Actuation, allocation_matrix
from tiltquad.model.dynamics import body_wrench, generalized_force
from tiltquad.model.robot import Robot, Rotors

from conftest import XI0_STAB


def paper_eq5(L, kf, kd):
    s1, s2, s3 = np.sqrt(2) * L * kf / 2, np.sqrt(2) * kf / 2, np.sqrt(2) * kd / 2
    return np.array([
        [-s2, 0, -s2, 0, s2, 0, s2, 0],
        [s2, 0, -s2, 0, -s2, 0, s2, 0],
        [0, -kf, 0, -kf, 0, -kf, 0, -kf],
        [-s3, -s1, s3, -s1, s3, s1, -s3, s1],
        [s3, s1, s3, -s1, -s3, -s1, -s3, s1],
        [L * kf, -kd, L * kf, kd, L * kf, -kd, L * kf, kd],
    ])


def test_allocation_matrix_equals_eq5_entry_by_entry():
    r = Rotors()
    A = allocation_matrix(r)
    np.testing.assert_allclose(A, paper_eq5(r.arm_length, r.kf, r.kd), rtol=0, atol=1e-18)


def test_allocation_matrix_follows_other_parameters():
    r = Rotors(arm_length=0.4, kf=2e-5, kd=1e-6)
    np.testing.assert_allclose(allocation_matrix(r), paper_eq5(0.4, 2e-5, 1e-6), rtol=0, atol=1e-18)


def test_A_pinv_A_is_identity():
    act = Actuation(Rotors())
    np.testing.assert_allclose(act.A_c @ act.A_c_pinv, np.eye(6), atol=1e-10)


def test_allocation_round_trip_random_wrenches():
    act = Actuation(Rotors())
    rng = np.random.default_rng(1)
    for _ in range(200):
        wrench = np.concatenate([rng.normal(scale=10, size=3), rng.normal(scale=1, size=3)])
        w, alpha = act.allocate(wrench)
        assert np.all(w >= 0) and np.all(np.abs(alpha) <= np.pi)
        np.testing.assert_allclose(act.wrench(w, alpha), wrench, rtol=1e-9, atol=1e-9)


def test_allocation_of_a_feasible_input_reproduces_its_wrench():
    act = Actuation(Rotors())
    rng = np.random.default_rng(2)
    w, alpha = rng.uniform(300, 600, 4), rng.uniform(-0.5, 0.5, 4)
    wrench = act.wrench(w, alpha)
    w2, a2 = act.allocate(wrench)
    np.testing.assert_allclose(act.wrench(w2, a2), wrench, rtol=1e-10, atol=1e-10)


def test_untilted_hover_of_the_bare_symmetric_case():
    act = Actuation(Rotors())
    weight = 16.0
    w, alpha = act.allocate(np.array([0, 0, -weight, 0, 0, 0]))
    np.testing.assert_allclose(alpha, 0, atol=1e-12)
    np.testing.assert_allclose(w, np.sqrt(weight / 4 / Rotors().kf), rtol=1e-12)


def test_allocated_hover_inputs_hold_the_robot_still(dynamics):
    robot = dynamics.robot
    act = Actuation(robot.rotors)
    for xi in (XI0_STAB, np.array([0.3, -0.2, -5, 0.1, -0.2, 0.7, 2.0, 1.2])):
        zero = np.zeros(8)
        f_qm = dynamics.bias(xi, zero)  # = G(xi): what the actuators must supply
        wrench, tau = body_wrench(xi, f_qm)
        w, alpha = act.allocate(wrench)
        delivered = generalized_force(xi, act.wrench(w, alpha), tau)
        acc = dynamics.forward(xi, zero, delivered)
        assert np.max(np.abs(acc)) < 1e-9


def test_hover_rotor_speed_of_table_i():
    assert abs(Robot().hover_rotor_speed - np.sqrt(1.665 * 9.81 / (4 * 1.788e-5))) < 1e-9
