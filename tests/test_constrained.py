"""The constrained allocation (compiled QP) against the limits, the pseudo-inverse and the exact convex program;
what the actuators achieve and deliver; the ground."""

import numpy as np
import pytest
from numba import njit

from tiltquad.actuation import Actuation, ConstrainedAllocation, ExactAllocation
from tiltquad.control import CompiledController, ControlOutput, Controller
from tiltquad.model.dynamics import Dynamics
from tiltquad.core.kernel import controller_law
from tiltquad.model.reference import Setpoint
from tiltquad.model.robot import Actuators, Robot
from tiltquad.sim import Plant, simulate

from conftest import XI0_STAB, XID_STAB

LIMITS = Actuators(w_min=100.0, w_max=600.0, alpha_min=-0.6, alpha_max=0.6, tilt_rate_max=5.0,
                   servo_time_constant=0.02, motor_time_constant=0.03)
ROTORS = Robot().rotors


def _demands(rng, n):
    """Random body wrenches: inside the feasible set, near its edge and far outside it."""
    out = []
    for k in range(n):
        scale = (0.3, 1.0, 3.0)[k % 3]
        out.append(np.concatenate([rng.normal(0, 8 * scale, 3) + [0, 0, -16], rng.normal(0, 0.8 * scale, 3)]))
    return out


def _check_limits(w, alpha, alpha_now, delta, lim):
    assert np.all(w <= lim.w_max * (1 + 1e-9)) and np.all(w >= lim.w_min * (1 - 1e-9))
    assert np.all(alpha <= lim.alpha_max + 1e-9) and np.all(alpha >= lim.alpha_min - 1e-9)
    if alpha_now is not None:
        assert np.all(np.abs(alpha - alpha_now) <= delta + 1e-9)


def test_the_compiled_allocation_meets_every_limit_and_loses_at_most_the_documented_amount():
    act = Actuation(ROTORS)
    alloc, exact = ConstrainedAllocation(act, LIMITS), ExactAllocation(act, LIMITS)
    bound = 1.0 - np.cos(0.5 * 0.1)  # the module's statement for facet_angle = 0.1 rad
    rng = np.random.default_rng(11)
    W = alloc.weights
    n_pinv = n_qp = 0
    worst = 0.0
    for k, F in enumerate(_demands(rng, 1000)):
        w_p, a_p = act.allocate(F)
        if k % 10 == 0:
            alpha_now = None  # no wedge: a first sample
        elif k % 3 == 0:  # the small demands: servos near where the pseudo-inverse wants them
            alpha_now = np.clip(a_p + rng.normal(0, 0.05, 4), -0.6, 0.6)
        else:
            alpha_now = rng.uniform(-0.6, 0.6, 4)
        w_now = None if alpha_now is None else np.full(4, 400.0)
        w, a = alloc.allocate(F, w_now, alpha_now)
        assert alloc.status == 0
        _check_limits(w, a, alpha_now, alloc.delta, LIMITS)
        feasible = (np.all(w_p <= 600.0) and np.all(w_p >= 100.0) and np.all(np.abs(a_p) <= 0.6)
                    and (alpha_now is None or np.all(np.abs(a_p - alpha_now) <= alloc.delta)))
        if feasible:
            assert np.array_equal(w, w_p) and np.array_equal(a, a_p)  # the pseudo-inverse, unchanged
            n_pinv += 1
            continue
        n_qp += 1
        if k % 5 == 0:  # the exact program (a Clarabel solve each) on a fifth of them
            w_e, a_e = exact.allocate(F, w_now, alpha_now)
            err = np.linalg.norm(W * (act.wrench(w, a) - F))
            err_e = np.linalg.norm(W * (act.wrench(w_e, a_e) - F))
            loss = (err - err_e) / np.linalg.norm(W * act.wrench(w_e, a_e))
            worst = max(worst, loss)
            assert loss <= bound + 1e-7, (k, loss, bound)
    assert n_pinv > 100 and n_qp > 500, (n_pinv, n_qp)  # both branches were exercised
    assert worst > 0.1 * bound  # the bound is the polygon's, and it is nearly reached


def test_without_tilt_limits_the_polygon_covers_the_whole_circle():
    lim = Actuators(w_max=600.0)
    alloc = ConstrainedAllocation(Actuation(ROTORS), lim)
    rng = np.random.default_rng(3)
    for F in _demands(rng, 200):
        w, a = alloc.allocate(F)
        assert alloc.status == 0 and np.all(w <= 600.0 * (1 + 1e-9))


@njit
def _through_a_pointer(pack, wrench, w_now, alpha_now, w, alpha):
    return pack.law(wrench, w_now, alpha_now, pack.params, pack.data, w, alpha)


def test_the_allocation_is_bit_identical_on_both_paths():
    alloc = ConstrainedAllocation(Actuation(ROTORS), LIMITS)
    rng = np.random.default_rng(5)
    for F in _demands(rng, 30):
        alpha_now = rng.uniform(-0.6, 0.6, 4)
        w_py, a_py = alloc.allocate(F, np.full(4, 400.0), alpha_now)
        w_c, a_c = np.empty(4), np.empty(4)
        assert _through_a_pointer(alloc.pack(), F, np.full(4, 400.0), alpha_now, w_c, a_c) == alloc.status
        assert np.array_equal(w_py, w_c) and np.array_equal(a_py, a_c)


def test_bad_allocation_settings_are_refused():
    act = Actuation(ROTORS)
    with pytest.raises(ValueError, match="narrower than pi"):
        ConstrainedAllocation(act, Actuators(alpha_min=-2.0, alpha_max=2.0))
    ConstrainedAllocation(act, Actuators(alpha_min=-np.pi, alpha_max=np.pi))  # the whole circle: no limit
    with pytest.raises(ValueError, match="facet_angle"):
        ConstrainedAllocation(act, LIMITS, facet_angle=0.0)
    with pytest.raises(ValueError, match="too close"):
        ConstrainedAllocation(act, Actuators(w_min=599.0, w_max=600.0))


# --- achieved and delivered, fed back ------------------------------------------------------------

@controller_law
def _bc_recording(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """A stiff PD law that keeps the ``achieved`` force it was given in its state."""
    v = np.empty(8)
    for i in range(8):
        v[i] = 40.0 * (x1d[i] - xi[i]) + 12.0 * (dx1d[i] - dxi[i])
        state[i] = achieved[i]
    for i in range(8):
        acc = h[i]
        for j in range(8):
            acc += M[i, j] * v[j]
        f_qm[i] = acc
    return 0


class _Recording(Controller):
    reads = ("achieved",)

    def __init__(self, model):
        super().__init__(model)
        self.seen = []

    def compute(self, t, xi, dxi, ref, achieved=None):
        self.seen.append(None if achieved is None else np.array(achieved))
        M, h = self.model.mass_and_bias(xi, dxi)
        return ControlOutput(M @ (40.0 * (ref.x1d - xi) + 12.0 * (ref.dx1d - dxi)) + h)


@pytest.mark.parametrize("limited", [False, True])
def test_the_controller_gets_what_was_achieved_at_the_previous_sample(limited):
    robot = Robot(actuators=LIMITS) if limited else Robot()
    runs = {}
    for backend in ("compiled", "python"):
        ctrl = CompiledController(Dynamics(robot), law=_bc_recording, state=np.zeros(8))
        res = simulate(Plant(robot), ctrl, Setpoint(XID_STAB), xi0=XI0_STAB, duration=0.3, sample_time=1e-3,
                       backend=backend, allocator=ConstrainedAllocation(Actuation(robot.rotors), robot.actuators))
        assert res.ok and res.meta["backend"] == backend
        assert np.array_equal(ctrl.state, res.f_qm_achieved[-2])  # the last call saw the sample before
        runs[backend] = res
    if not limited:  # nothing saturates: achieved and delivered are the demand
        for res in runs.values():
            np.testing.assert_allclose(res.f_qm_achieved, res.f_qm, rtol=0, atol=1e-9)
            np.testing.assert_allclose(res.f_qm_delivered, res.f_qm, rtol=0, atol=1e-9)
            assert not res.sat_w.any() and not res.sat_alpha.any() and not res.sat_tau.any()
    else:  # the stiff law saturates: the achieved force falls short and the flags say where
        res = runs["compiled"]
        short = np.linalg.norm(res.f_qm_achieved - res.f_qm, axis=1)
        assert short.max() > 1.0 and res.sat_w.any() and res.sat_alpha.any()
        from tiltquad.analysis.metrics import shortfall

        s = shortfall(res.f_qm, res.f_qm_achieved)
        assert 0 < s["fraction"] <= 1 and s["force_N"] > 0.5
    # a Python controller that asks for it gets the same, None at the first sample, on both of its paths
    for backend in ("stepped", "python"):
        rec = _Recording(Dynamics(robot))
        res = simulate(Plant(robot), rec, Setpoint(XID_STAB), xi0=XI0_STAB, duration=0.05, sample_time=1e-3,
                       allocator=ConstrainedAllocation(Actuation(robot.rotors), robot.actuators),
                       backend="auto" if backend == "stepped" else backend)
        assert res.meta["backend"] == backend and rec.seen[0] is None
        for k in range(1, len(rec.seen)):
            assert np.array_equal(rec.seen[k], res.f_qm_achieved[k - 1])


# --- the ground ------------------------------------------------------------------------------------

@controller_law
def _no_thrust(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):  # rotors off, joints free: the whole vehicle falls freely, without turning
        f_qm[i] = 0.0
    return 0


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_vehicle_that_cannot_hold_itself_up_crashes_on_time(backend):
    robot = Robot()
    xi0 = XI0_STAB.copy()
    res = simulate(Plant(robot), CompiledController(Dynamics(robot), law=_no_thrust), Setpoint(xi0), xi0=xi0,
                   duration=3.0, sample_time=1e-3, backend=backend)
    # free fall from 8 m: the tool, 0.2828 m below the body, reaches z = 0 first
    t_hit = np.sqrt(2 * (8.0 - 0.2 * np.sqrt(2)) / robot.gravity)
    assert res.status == "crashed" and "the tool hit the ground" in res.message, res.message
    assert abs(res.t[-1] + 1e-3 - t_hit) < 2e-3
    assert f"{robot.gravity * t_hit:.1f}" in res.message or "m/s" in res.message
    # with the ground disabled the run goes on, identical up to the crash
    free = simulate(Plant(robot, ground=None), CompiledController(Dynamics(robot), law=_no_thrust), Setpoint(xi0),
                    xi0=xi0, duration=1.5, sample_time=1e-3, backend=backend)
    assert free.ok and free.xi[-1, 2] > 0.5
    assert np.array_equal(free.xi[:res.samples], res.xi)


def test_the_ground_can_be_raised_and_the_crash_names_the_point():
    robot = Robot()
    res = simulate(Plant(robot, ground=7.5), CompiledController(Dynamics(robot), law=_no_thrust), Setpoint(XI0_STAB),
                   xi0=XI0_STAB, duration=2.0, sample_time=1e-3)
    assert res.status == "crashed" and "z = -7.5 m" in res.message
    t_hit = np.sqrt(2 * (0.5 - 0.2 * np.sqrt(2)) / robot.gravity)
    assert abs(res.t[-1] + 1e-3 - t_hit) < 2e-3
