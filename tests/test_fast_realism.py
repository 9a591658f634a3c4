"""The compiled loop against the Python loop with the realism of issue 4 switched on, one piece at a time:
actuator limits and lags, payload pick-up, Dryden and the other winds, sensor noise and delay."""

import tomllib
from importlib import resources

import numpy as np
import pytest

from tiltquad.scenarios.assemble import run_scenario, tabulate_reference
from tiltquad.config import scenario_from_dict

ACTUATORS = {"w_min": 100.0, "w_max": 640.0, "motor_time_constant": 0.02, "alpha_min": -0.6, "alpha_max": 0.6,
             "tilt_rate_max": 4.0, "servo_time_constant": 0.02, "torque_max": [0.6, 0.6]}


def _scenario(controller="bc", duration=3.0, **sections):
    text = resources.files("tiltquad.scenarios").joinpath("paper-stabilization.toml").read_text()
    data = tomllib.loads(text)
    data["duration"] = duration
    data["controller"] = {"kind": controller}
    data["allocation"] = {"method": "pinv"}  # the paper's: limited robots default to the constrained one
    for key, value in sections.items():
        if key == "actuators":
            data.setdefault("robot", {})["actuators"] = value
        else:
            data[key] = value
    return scenario_from_dict(data, "test")


def _pair(sc):
    table = tabulate_reference(sc)
    fast = run_scenario(sc, reference=table, backend="compiled")
    slow = run_scenario(sc, reference=table, backend="python")
    assert fast.meta["backend"] == "compiled" and slow.meta["backend"] == "python"
    assert fast.status == slow.status and fast.samples == slow.samples, (fast.message, slow.message)
    return fast, slow


def _agree(fast, slow, xi_tol=1e-9, input_tol=1e-7):
    np.testing.assert_allclose(fast.xi, slow.xi, rtol=0, atol=xi_tol)
    for name in ("w_act", "alpha_act", "tau_act", "xi_meas", "wind"):
        a, b = getattr(fast, name), getattr(slow, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=input_tol * max(1.0, np.abs(b).max()), err_msg=name)


@pytest.mark.parametrize("controller", ["bc", "bstsmc"])
def test_actuator_limits_and_lags(controller):
    # 1.5 s: this aggressive manoeuvre with the pseudo-inverse under these limits hits the ground at
    # 1.6 s (BSTSMC) and 2.5 s (BC)
    fast, slow = _pair(_scenario(controller, duration=1.5, actuators=ACTUATORS))
    assert fast.status == "ok"
    _agree(fast, slow)
    # the limits were reached, and the delivered inputs lag the commands
    assert np.max(fast.w) > 640.0 and np.max(fast.w_act) <= 640.0 + 1e-9
    assert np.max(np.abs(fast.alpha_act)) <= 0.6 + 1e-9 and np.max(np.abs(fast.tau_act)) <= 0.6 + 1e-12
    assert not np.array_equal(fast.w_act, np.clip(fast.w, 100.0, 640.0))


def test_a_joint_torque_lag_is_first_order_on_both_paths():
    """Arm joints as servos: over each sample the delivered torque moves towards the command held as
    tau_d(k+1) = tau_c(k) + (tau_d(k) - tau_c(k)) exp(-T/T_j) (RK4 at T/T_j = 0.02: to 1e-9 of the step)."""
    T_j = 0.05
    fast, slow = _pair(_scenario("bc", duration=1.0, actuators={"joint_time_constant": T_j}))
    assert fast.status == "ok"
    _agree(fast, slow)
    decay = np.exp(-fast.t[1] / T_j)
    for run in (fast, slow):
        predicted = run.tau[:-1] + (run.tau_act[:-1] - run.tau[:-1]) * decay
        step = np.abs(run.tau[:-1] - run.tau_act[:-1]).max()
        np.testing.assert_allclose(run.tau_act[1:], predicted, rtol=0, atol=1e-9 * step)
        assert np.array_equal(run.tau_act[0], run.tau[0])  # the lag starts at the first command
        assert np.abs(run.tau_act - run.tau).max() > 0.05  # and it does lag
    ideal = run_scenario(_scenario("bc", duration=1.0), backend="compiled")
    assert np.abs(ideal.xi[-1] - fast.xi[-1]).max() > 1e-6  # the lag changes the flight


def test_payload_pick_up():
    fast, slow = _pair(_scenario("bc", payload={"mass": 0.2, "inertia": [1e-5, 1e-5, 1e-5], "t_attach": 1.0}))
    _agree(fast, slow)
    # the pick-up changes the motion from t_attach on, not before
    free, _ = _pair(_scenario("bc"))
    k = int(round(1.0 / 1e-3))
    assert np.array_equal(free.xi[:k + 1], fast.xi[:k + 1]) and not np.allclose(free.xi[k + 5:], fast.xi[k + 5:])


@pytest.mark.parametrize("wind", [
    {"kind": "dryden", "intensity": "severe", "mean": [2.0, 1.0, 0.0]},
    {"kind": "constant", "force": [1.0, -0.5, 0.3], "t_on": 0.5, "t_off": 2.0},
    {"kind": "gust", "amplitude": [2.0, 1.0, 0.0], "start": 0.7, "length": 0.9},
    "csv",
])
def test_winds(wind, tmp_path):
    if wind == "csv":
        t = np.linspace(0.2, 2.5, 37)
        path = tmp_path / "wind.csv"
        np.savetxt(path, np.column_stack([t, np.sin(3 * t), 0.5 * np.cos(2 * t), 0.1 * t]), delimiter=",",
                   header="t,fx,fy,fz", comments="")
        wind = {"kind": "csv", "file": str(path)}
    for controller, xi_tol, input_tol in (("bc", 1e-9, 1e-7), ("bstsmc", 1e-7, 1e-3)):
        fast, slow = _pair(_scenario(controller, wind=wind, seed=5))
        assert fast.status == "ok" and np.max(np.abs(fast.wind)) > 0.1
        # The BC runs agree to rounding (measured 4e-16 under severe Dryden); the super-twisting
        # law's gain rho1/sqrt(|S|) near S = 0 amplifies it: measured 4e-9 in xi and 8e-5
        # (relative) in the rotor speeds after 3 s of severe turbulence.
        _agree(fast, slow, xi_tol, input_tol)


def test_dryden_longer_than_one_block_of_turbulence():
    # 4096 samples of 1 ms: a run past 4.1 s draws a second block of each component
    sc = _scenario("bc", duration=4.5, wind={"kind": "dryden", "intensity": "moderate", "dt": 0.001}, seed=3)
    fast, slow = _pair(sc)
    np.testing.assert_allclose(fast.wind, slow.wind, rtol=0, atol=1e-9)


def test_sensor_noise_and_delay_same_seed_same_run():
    sc = _scenario("bc", sensing={"noise_xi": 1e-3, "noise_dxi": 1e-2, "delay": 3}, seed=11)
    fast, slow = _pair(sc)
    _agree(fast, slow)
    np.testing.assert_allclose(fast.s, slow.s, rtol=0, atol=1e-8)
    again = run_scenario(sc, backend="compiled")
    assert np.array_equal(again.xi, fast.xi) and np.array_equal(again.xi_meas, fast.xi_meas)
    # what the controller saw: 3 samples old, noisy
    assert np.std(fast.xi_meas[10:, 0] - fast.xi[7:-3, 0]) == pytest.approx(1e-3, rel=0.1)


@pytest.mark.parametrize("controller", ["bc", "bstsmc"])
def test_the_constrained_allocation_on_both_paths(controller):
    fast, slow = _pair(_scenario(controller, duration=1.5, actuators=ACTUATORS, allocation={"method": "constrained"}))
    # the allocation is one kernel on both paths; what differs is the rigid-body model's rounding
    _agree(fast, slow, *((1e-9, 1e-7) if controller == "bc" else (1e-7, 1e-3)))
    assert np.max(fast.w) <= 640.0 * (1 + 1e-9) and np.max(np.abs(fast.alpha)) <= 0.6 + 1e-9  # commands within limits


