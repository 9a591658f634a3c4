import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.actuation import Actuation, ActuatorModel, ExactAllocation
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import scenario_from_dict
from tiltquad.core.errors import ConfigError
from tiltquad.analysis.metrics import saturation_time
from tiltquad.model.robot import Actuators, Robot
from tiltquad.sim.integrators import rk4_step


def _scenario(actuators=None, allocation=None, **extra):
    import tomllib

    data = tomllib.loads(scenarios.text("paper-stabilization"))
    data.update({"duration": 2.0, **extra})
    if actuators is not None:
        data["robot"] = {"actuators": actuators}
    if allocation is not None:
        data["allocation"] = allocation
    return scenario_from_dict(data)


def test_wide_limits_and_no_lags_equal_the_ideal_run():
    from tiltquad.scenarios.assemble import make_controller, make_wind, tabulate_reference
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.sim import Plant, simulate

    ideal = _scenario(duration=0.5)  # (sample by sample the same: half a second shows it on the Python loop)
    wide = _scenario({"w_max": 1e6, "alpha_min": -np.pi, "alpha_max": np.pi, "torque_max": [1e6, 1e6]}, duration=0.5)
    runs = []
    for sc in (ideal, wide):
        runs.append(simulate(Plant(sc.robot, make_wind(sc.wind)), make_controller(sc.controller, Dynamics(sc.robot)),
                             tabulate_reference(sc), xi0=sc.initial.xi, duration=sc.duration, sample_time=sc.sample_time,
                             backend="python"))
    assert runs[1].meta["backend"] == "python"
    for name in ("xi", "dxi", "w", "alpha", "tau", "w_act"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name))
    fast = run_scenario(ideal)  # the compiled path of the ideal run agrees too
    np.testing.assert_allclose(fast.xi, runs[0].xi, atol=1e-9)
    fast_wide = run_scenario(wide)  # and with the wide limits, on the compiled path, equals it bit for bit
    assert fast_wide.meta["backend"] == "compiled"
    for name in ("xi", "w", "w_act", "alpha_act", "tau_act"):
        np.testing.assert_array_equal(getattr(fast_wide, name), getattr(fast, name))


def test_first_order_lags_and_the_rate_limit():
    model = ActuatorModel(Actuators(motor_time_constant=0.05, servo_time_constant=0.02, tilt_rate_max=1.0), 4)
    w0, a0 = np.full(4, 400.0), np.zeros(4)
    w_c, a_c = np.full(4, 500.0), np.array([0.01, -0.01, 0.5, -0.5])
    state = model.initial_state(w0, a0)
    h = 1e-4
    f = lambda t, s: model.derivative(s, w_c, a_c)  # noqa: E731
    for k in range(1000):
        state = rk4_step(f, k * h, state, h)
    w, a = model.outputs(state, w_c, a_c)
    np.testing.assert_allclose(w, 500 + (400 - 500) * np.exp(-0.1 / 0.05), rtol=1e-9)
    np.testing.assert_allclose(a[:2], a_c[:2] * (1 - np.exp(-0.1 / 0.02)), rtol=1e-6)  # small steps: below the rate limit
    np.testing.assert_allclose(np.abs(a[2:]), 0.1, rtol=1e-9)  # large steps: at 1 rad/s for 0.1 s


def test_the_joint_torque_lag_follows_its_first_order_law():
    model = ActuatorModel(Actuators(joint_time_constant=0.04, motor_time_constant=0.03), 4)
    w0, tau0, tau_c = np.full(4, 400.0), np.array([0.2, -0.1]), np.array([1.0, 0.5])
    state = model.initial_state(w0, np.zeros(4), tau0)
    assert model.n_states == 6 and np.array_equal(model.torque(state, tau_c), tau0)
    h = 1e-4
    f = lambda t, s: model.derivative(s, w0, np.zeros(4), tau_c)  # noqa: E731
    for k in range(1000):
        state = rk4_step(f, k * h, state, h)
    np.testing.assert_allclose(model.torque(state, tau_c), tau_c + (tau0 - tau_c) * np.exp(-0.1 / 0.04), rtol=1e-9)
    np.testing.assert_allclose(model.outputs(state, w0, np.zeros(4))[0], w0)  # the rotors' states untouched
    instant = ActuatorModel(Actuators(), 4)
    assert instant.n_states == 0 and np.array_equal(instant.torque(np.zeros(0), tau_c), tau_c)


@pytest.mark.parametrize("method, backend", [("constrained", "compiled"), ("exact", "compiled")])
def test_a_run_with_limits_and_lags_keeps_every_delivered_input_within_them(method, backend):
    lim = {"w_max": 700.0, "alpha_min": -0.6, "alpha_max": 0.6, "tilt_rate_max": 3.0, "servo_time_constant": 0.02,
           "motor_time_constant": 0.03, "torque_max": [1.0, 1.0]}
    sc = _scenario(lim, {"method": method}, wind={"kind": "none"}, duration=0.6 if method == "exact" else 2.0)
    res = run_scenario(sc)
    assert res.meta["backend"] == backend and res.samples > 100
    assert np.all(res.w_act <= 700 + 1e-9) and np.all(np.abs(res.alpha_act) <= 0.6 + 1e-9)
    assert np.all(np.abs(res.tau_act) <= 1.0 + 1e-12)
    rate = np.abs(np.diff(res.alpha_act, axis=0)) / sc.sample_time
    assert rate.max() <= 3.0 * (1 + 1e-6)
    sat = saturation_time(res.t, res.w, res.alpha, res.tau, sc.robot.actuators)
    assert max(sat["w"]) > 0  # this aggressive manoeuvre does saturate the rotors


def test_constrained_allocation_against_clipping_on_random_demands():
    acts = Actuators(w_max=600.0, alpha_min=-0.6, alpha_max=0.6)
    act = Actuation(Robot().rotors)
    alloc = ExactAllocation(act, acts)
    model = ActuatorModel(acts, 4)
    rng = np.random.default_rng(0)
    for _ in range(300):
        F = np.concatenate([rng.normal(0, 8, 3) + [0, 0, -16], rng.normal(0, 1.0, 3)])
        w, a = alloc.allocate(F)
        assert np.all(w <= 600 * (1 + 1e-9)) and np.all(np.abs(a) <= 0.6 + 1e-7)
        wc, ac, _ = model.limit(*act.allocate(F), np.zeros(2))
        err = np.linalg.norm(alloc.weights * (act.wrench(w, a) - F))
        err_clip = np.linalg.norm(alloc.weights * (act.wrench(wc, ac) - F))
        assert err <= err_clip * (1 + 1e-6) + 1e-6
        w_p, a_p = act.allocate(F)
        if np.all(w_p <= 600.0) and np.all(np.abs(a_p) <= 0.6):
            np.testing.assert_array_equal(w, w_p)
            np.testing.assert_array_equal(a, a_p)


@pytest.mark.parametrize("actuators, expected", [
    ({"w_min": 800.0, "w_max": 700.0}, "w_min (800.0) must be below w_max (700.0)"),
    ({"motor_time_constant": -0.1}, "actuators.motor_time_constant: must be greater than or equal to 0"),
    ({"alpha_min": 0.5, "alpha_max": -0.5}, "alpha_min, alpha_max"),
    ({"w_max": 200.0}, "less than the weight"),
    ({"tilt_rate_max": 2.0}, "needs servo_time_constant > 0"),
])
def test_bad_actuators_name_the_field(actuators, expected):
    with pytest.raises(ConfigError) as info:
        _scenario(actuators)
    assert expected in str(info.value), str(info.value)
