"""The ADRC's observer and its gains (control/adrc.py) tested against the analytic response of its double pole, on
decoupled stand-in plants: its convergence, its lag model, its noise, the discrete map of the ideal actuators' gains,
what "auto" reads and the bandwidth it runs at in free flight and in contact (tests/test_adrc.py flies the law on
the robot)."""

from types import SimpleNamespace

import numpy as np
import pytest

from tiltquad.control import ADRCController
from tiltquad.control.adrc import lag_time_constants
from tiltquad.model.reference import ReferenceSample
from tiltquad.model.robot import Actuators

MASS = np.diag([2.0, 2.0, 2.0, 0.03, 0.03, 0.05, 0.01, 0.004])  # kg, kg m^2: a diagonal stand-in for M


class _Model:
    """A model of constant M and h = 0: the plant is eight decoupled double integrators."""

    robot = None

    def mass_and_bias(self, xi, dxi):
        return MASS, np.zeros(8)


def _hold(n=8):
    return ReferenceSample(np.zeros(n), np.zeros(n), np.zeros(n))


def _fly(law, d, seconds, Ts=1e-3, tau=0.0, ref=None, contact=None):
    """Close ``law`` on ``M dv/dt = F_delivered + d`` (exact for piecewise-constant F), the delivered force a
    first-order lag ``tau`` of the command, ``contact`` (8,) the law's contact input at every sample (as a
    force loop hands it; None: never); returns the times and the observer's estimates (k, 8)."""
    law.reset(Ts)
    xi, v = np.zeros(8), np.zeros(8)
    Minv = np.linalg.inv(MASS)
    f_del, achieved = None, None
    sig = []
    beta = 1.0 if tau == 0 else -np.expm1(-Ts / tau)
    for k in range(int(round(seconds / Ts))):
        out = law.compute(k * Ts, xi, v, ref or _hold(), achieved=achieved, contact=contact)
        f_del = out.f_qm.copy() if f_del is None else f_del + beta * (out.f_qm - f_del)
        a = Minv @ (f_del + d)
        xi, v = xi + Ts * v + 0.5 * Ts * Ts * a, v + Ts * a
        achieved = out.f_qm  # what the commands achieve: the commands themselves (no limits)
        sig.append(law.disturbance.copy())
    return np.arange(1, len(sig) + 1) * Ts, np.array(sig)


def test_the_observer_converges_to_a_constant_force_with_its_double_pole():
    # sigma_hat of a step d, the loop closed: the estimation error is that of (s + w_o)^2, so
    # 1 - sigma_hat/sigma = (1 + w_o t) exp(-w_o t), whatever the PD does meanwhile
    wo = 10.0
    law = ADRCController(_Model(), observer_bandwidth=wo, time_constant=0.0)
    d = np.array([3.0, -2.0, 1.0, 0.05, -0.05, 0.02, 0.01, -0.01])  # N, N m
    t, sig = _fly(law, d, 1.0)
    truth = np.linalg.solve(MASS, d)
    for tt in (0.1, 0.2, 0.5):
        k = int(round(tt * 1000)) - 1
        predicted = (1.0 + wo * tt) * np.exp(-wo * tt)
        np.testing.assert_allclose(1.0 - sig[k] / truth, predicted, atol=0.02)
    np.testing.assert_allclose(sig[-1], truth, rtol=1e-3)


def test_a_faster_observer_converges_faster():
    d = np.full(8, 0.5)
    errors = []
    for wo in (5.0, 10.0, 20.0):
        law = ADRCController(_Model(), observer_bandwidth=wo, time_constant=0.0)
        _, sig = _fly(law, d, 0.3)
        errors.append(np.abs(sig[-1] - np.linalg.solve(MASS, d)).max())
    assert errors[0] > errors[1] > errors[2]


def test_the_lag_model_keeps_the_actuators_lag_out_of_the_disturbance():
    # a lagged plant and no disturbance at all: an observer that models the lag sees (almost) nothing
    # while the PD moves the robot to a new position; one that takes the commands as delivered sees the lag
    ref = ReferenceSample(np.array([0.5, 0, 0, 0.2, 0, 0, 0.1, 0]), np.zeros(8), np.zeros(8))
    tau = 0.05
    modelled = ADRCController(_Model(), time_constant=tau)
    blind = ADRCController(_Model(), time_constant=0.0)
    _, sig_m = _fly(modelled, np.zeros(8), 1.0, tau=tau, ref=ref)
    _, sig_b = _fly(blind, np.zeros(8), 1.0, tau=tau, ref=ref)
    peak_m, peak_b = np.abs(sig_m).max(axis=0), np.abs(sig_b).max(axis=0)
    assert np.all(peak_m[[0, 3, 6]] < 1e-6 * (1.0 + peak_b[[0, 3, 6]]))
    assert np.all(peak_b[[0, 3, 6]] > 0.1)


class _IdealModel(_Model):
    """As _Model, on a robot with the paper's ideal actuators (what "auto" reads)."""

    robot = SimpleNamespace(actuators=Actuators())


def test_auto_reads_the_actuators_ideal_ones_get_the_sample_limited_gains():
    from tiltquad.control.adrc import DEFAULT_KD, DEFAULT_KP, ideal_actuators, sample_limited

    assert ideal_actuators(_IdealModel()) and not ideal_actuators(_Model())
    for lagged in ({"motor_time_constant": 0.03}, {"joint_time_constant": 0.01}, {"w_max": 900.0},
                   {"alpha_min": -0.7, "alpha_max": 0.7}, {"torque_max": (1.5, 1.5)}):
        model = SimpleNamespace(robot=SimpleNamespace(actuators=Actuators(**lagged)))
        assert not ideal_actuators(model), lagged
        law = ADRCController(model)
        law.reset(1e-3)
        np.testing.assert_array_equal(law.kp, DEFAULT_KP)
        assert (law.a_max, law.v_max) == (5.5, 1.0)
    law = ADRCController(_IdealModel())
    for Ts in (1e-3, 2e-3):
        law.reset(Ts)
        kp, kd, wo = sample_limited(Ts)
        np.testing.assert_allclose(wo, 0.5 / Ts)
        np.testing.assert_allclose(kp, (0.1 / Ts) ** 2)
        np.testing.assert_allclose(kd, 2 * 0.1 / Ts)
        np.testing.assert_array_equal(law.kp, kp)
        np.testing.assert_array_equal(law.observer_bandwidth, wo)
    assert (law.a_max, law.v_max) == (0.0, 0.0)
    # what is given is kept
    law = ADRCController(_IdealModel(), kp=4.0, observer_bandwidth=20.0)
    law.reset(1e-3)
    np.testing.assert_array_equal(law.kp, 4.0)
    np.testing.assert_array_equal(law.observer_bandwidth, 20.0)
    np.testing.assert_array_equal(law.kd, sample_limited(1e-3)[1])
    assert DEFAULT_KD[0] == 16.0


def test_the_ideal_actuators_observer_is_the_discrete_map_with_eigenvalues_three_quarters_and_zero():
    # omega_o T = 0.5: the predictor-corrector error map [[1 - 2x, (1 - 2x) T], [-x^2 / T, 1 - x^2]] has
    # trace 3/4 and determinant 0. On a plant that integrates as the observer predicts, the estimate's
    # error falls by exactly 3/4 a sample after the first two
    d = np.array([1.0, -2.0, 0.5, 0.01, -0.02, 0.03, 0.004, -0.002])
    law = ADRCController(_IdealModel(), time_constant=0.0)
    Ts = 1e-3
    law.reset(Ts)
    xi, v = np.zeros(8), np.zeros(8)
    achieved, errors = None, []
    Minv = np.linalg.inv(MASS)
    for k in range(40):
        out = law.compute(k * Ts, xi, v, _hold(), achieved=achieved)
        a = Minv @ (out.f_qm + d)
        xi, v = xi + Ts * v + 0.5 * Ts * Ts * a, v + Ts * a
        achieved = out.f_qm
        errors.append(Minv @ d - law.disturbance)
    errors = np.array(errors)
    ratio = errors[5:30] / errors[4:29]
    np.testing.assert_allclose(ratio, 0.75, rtol=1e-6)


def test_the_translational_demand_is_bounded_and_keeps_its_direction():
    law = ADRCController(_Model(), time_constant=0.0, a_max=2.0, v_max=0.5)
    law.reset(1e-3)
    far = ReferenceSample(np.array([30.0, -40.0, 0, 0, 0, 0, 0, 0]), np.zeros(8), np.zeros(8))
    out = law.compute(0.0, np.zeros(8), np.zeros(8), far)
    a = np.linalg.solve(MASS, out.f_qm)[:3]  # h = 0 and no disturbance known yet: F = M nu
    assert np.linalg.norm(a) == pytest.approx(2.0)
    np.testing.assert_allclose(a / np.linalg.norm(a), [0.6, -0.8, 0.0], atol=1e-12)
    # near the target the bound is inactive: the demand is the PD's
    near = ReferenceSample(np.array([0.01, 0, 0, 0, 0, 0, 0, 0]), np.zeros(8), np.zeros(8))
    out = law.compute(1e-3, np.zeros(8), np.zeros(8), near)
    assert np.linalg.solve(MASS, out.f_qm)[0] == pytest.approx(law.kp[0] * 0.01)


def test_auto_time_constants_are_the_slower_actuator_of_the_body_and_the_joints_own():
    acts = SimpleNamespace(motor_time_constant=0.094, servo_time_constant=0.048, joint_time_constant=0.02)
    np.testing.assert_array_equal(lag_time_constants(acts), [0.094] * 6 + [0.02] * 2)


def test_bad_parameters_are_refused_naming_the_field():
    with pytest.raises(ValueError, match="controller.time_constant"):
        ADRCController(_Model(), time_constant=-1.0)
    with pytest.raises(ValueError, match="controller.a_max"):
        ADRCController(_Model(), time_constant=0.0, a_max=float("nan"))
    with pytest.raises(ValueError, match="controller.kp"):
        ADRCController(_Model(), time_constant=0.0, kp=[1.0] * 7)
def test_the_observer_takes_the_known_normal_force_as_known_and_a_blind_one_as_a_disturbance():
    # a force loop pushes with 5 N along x against a contact of 5 N: the body is at rest. The loop tells
    # the law of both (the push in achieved, the contact as its input contact): nothing to estimate.
    # Hidden from it, the observer takes the push for a disturbance of -5 N / m, which the law would cancel
    Ts, push = 1e-3, np.array([5.0, 0, 0, 0, 0, 0, 0, 0])
    for told, expected in ((True, 0.0), (False, -5.0 / MASS[0, 0])):
        law = ADRCController(_Model(), time_constant=0.0)
        law.reset(Ts)
        for k in range(3000):
            contact = -push if told else None  # the contact's generalized force, as the loop gives it
            law.compute(k * Ts, np.zeros(8), np.zeros(8), _hold(), achieved=push, contact=contact)
        np.testing.assert_allclose(law.disturbance[0], expected, atol=1e-3 * 5.0 / MASS[0, 0])


def test_the_observers_estimate_noise_is_the_analytic_one_of_its_double_pole():
    # white rate noise sigma_n at T through sigma_hat = omega_o^2 s / (s + omega_o)^2 of the measured rate:
    # variance sigma_n^2 T omega_o^3 / 4 (docs/adrc.md, "The joints' observer"); the robot at rest, nothing
    # commanded reaches it (achieved stays zero)
    Ts, wo, sn = 1e-3, 50.0, 0.03
    law = ADRCController(_Model(), observer_bandwidth=wo, time_constant=0.0)
    law.reset(Ts)
    rng = np.random.default_rng(7)
    sig = []
    for k in range(20000):
        law.compute(k * Ts, np.zeros(8), sn * rng.standard_normal(8), _hold(), achieved=np.zeros(8))
        sig.append(law.disturbance.copy())
    std = np.array(sig)[1000:].std(axis=0)  # 8 channels of 19 s, each some 500 correlation times
    np.testing.assert_allclose(std, sn * np.sqrt(Ts * wo ** 3 / 4.0), rtol=0.1)


def test_auto_runs_each_observer_at_gaos_ratio_over_its_loop_and_the_body_slower_in_contact():
    from tiltquad.control.adrc import DEFAULT_CONTACT_BANDWIDTH, DEFAULT_KP, OBSERVER_RATIO, sample_limited

    law = ADRCController(_Model(), time_constant=0.0)
    law.reset(1e-3)
    np.testing.assert_allclose(law.observer_bandwidth, OBSERVER_RATIO * np.sqrt(DEFAULT_KP))
    np.testing.assert_allclose(law.observer_bandwidth, [40, 40, 40, 30, 30, 30, 50, 50])
    np.testing.assert_allclose(law.contact_observer_bandwidth, [DEFAULT_CONTACT_BANDWIDTH] * 6 + [50, 50])
    # Gao's ratio follows the loop's own gains where they are given
    law = ADRCController(_Model(), time_constant=0.0, kp=[16.0] * 8)
    law.reset(1e-3)
    np.testing.assert_allclose(law.observer_bandwidth, 20.0)
    # a bandwidth given is used in contact too, unless that is given as well
    law = ADRCController(_Model(), time_constant=0.0, observer_bandwidth=25.0)
    law.reset(1e-3)
    np.testing.assert_array_equal(law.contact_observer_bandwidth, 25.0)
    law = ADRCController(_Model(), time_constant=0.0, observer_bandwidth=25.0,
                         contact_observer_bandwidth=7.0)
    law.reset(1e-3)
    np.testing.assert_array_equal(law.observer_bandwidth, 25.0)
    np.testing.assert_array_equal(law.contact_observer_bandwidth, 7.0)
    # ideal actuators: one bandwidth, the sample-limited one
    law = ADRCController(_IdealModel())
    law.reset(1e-3)
    np.testing.assert_array_equal(law.contact_observer_bandwidth, sample_limited(1e-3)[2])


def test_while_a_contact_is_handed_to_it_the_observer_runs_at_its_contact_bandwidth():
    # the double pole's step response (first test) at the free-flight bandwidth, and at the contact one on
    # the samples where the force loop hands the law a contact (here a negligible 1e-12 N along x)
    d = np.array([3.0, -2.0, 1.0, 0.05, -0.05, 0.02, 0.01, -0.01])  # N, N m
    truth = np.linalg.solve(MASS, d)
    for contact, wo in ((None, 40.0), ([1e-12] + [0.0] * 7, 8.0)):
        law = ADRCController(_Model(), observer_bandwidth=40.0, contact_observer_bandwidth=8.0, time_constant=0.0)
        _, sig = _fly(law, d, 0.6, contact=contact)
        for tt in (0.05, 0.1, 0.3):
            k = int(round(tt * 1000)) - 1
            np.testing.assert_allclose(1.0 - sig[k] / truth, (1.0 + wo * tt) * np.exp(-wo * tt), atol=0.02)
