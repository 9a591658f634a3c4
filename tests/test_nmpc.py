"""The NMPC as control: it tracks with an exact model, keeps its servo inside its range and rate, falls back
as documented when a solve fails or runs late, and is refused without CasADi."""

import numpy as np
import pytest

pytest.importorskip("casadi")

from tiltquad import scenarios  # noqa: E402
from tiltquad.scenarios.assemble import build, run_scenario  # noqa: E402

HARDWARE = {"w_min": 100.0, "w_max": 900.0, "motor_time_constant": 0.03, "alpha_min": -0.7, "alpha_max": 0.7,
            "tilt_rate_max": 5.0, "servo_time_constant": 0.05, "torque_max": [1.5, 1.5]}


def _updates(res):
    return res.signals["control_updated"][:, 0] == 1


def test_with_an_exact_model_and_no_disturbance_it_reaches_the_papers_set_point():
    # a 1 m step in x, y and z with 15 deg roll and pitch, 45 deg of yaw and both joints moved
    sc = scenarios.load("paper-stabilization").with_changes(duration=6.0, wind={"kind": "none"},
                                                            controller={"kind": "nmpc"})
    res = run_scenario(sc)
    assert res.ok and res.meta["backend"] == "stepped"
    # it converges, exponentially: the error at least halves every second from 2 s on, to 1e-3 at 6 s
    err = [np.abs(res.e1[np.searchsorted(res.t, t - 1e-9)]).max() for t in range(2, 7)]
    assert all(b < 0.5 * a for a, b in zip(err, err[1:])) and err[-1] < 1e-3
    s = res.s[_updates(res)]
    assert s[:, 1].all() and not s[:, 2].any()  # every QP solved, no fallback
    assert _updates(res).sum() == 601  # every 10 ms of 6 s


def test_it_tracks_the_helix_within_what_its_horizon_allows():
    sc = scenarios.load("paper-tracking").with_changes(duration=5.0, wind={"kind": "none"}, rms_windows=[],
                                                       controller={"kind": "nmpc"})
    res = run_scenario(sc)
    assert res.ok
    # from 2 s (the start's transient) to the last horizon, where the plan sees the reference stop with the run
    late = (res.t >= 2.0) & (res.t <= 5.0 - 1.0)
    tool = np.linalg.norm(res.xi_e[late, :3] - res.xi_ed[late, :3], axis=1)
    assert tool.max() < 0.05 and np.sqrt(np.mean(tool**2)) < 0.015  # (the helix starts moving at 2.5 s; BSTSMC: 1 mm)


def test_its_tilt_commands_stay_inside_the_servos_range_and_rate():
    sc = scenarios.load("paper-stabilization").with_changes(duration=5.0, wind={"kind": "none"},
                                                            robot={"actuators": HARDWARE}, controller={"kind": "nmpc"})
    res = run_scenario(sc)
    assert res.ok
    assert res.alpha.min() >= -0.7 - 1e-9 and res.alpha.max() <= 0.7 + 1e-9
    assert res.w.min() >= 100.0 - 1e-6 and res.w.max() <= 900.0 + 1e-6
    assert np.abs(res.tau).max() <= 1.5 + 1e-9
    # at each update the command is at most tau_s * rate_max from the tilt the servo delivers (the model's
    # lag is the plant's, so the model's tilt is the delivered one): the servo is never asked past its rate
    k = _updates(res)
    gap = np.abs(res.alpha[k] - res.alpha_act[k])
    assert gap.max() <= 0.05 * 5.0 * (1 + 1e-6) + 1e-9
    assert gap.max() > 0.05 * 5.0 * 0.5  # (and the bound is met, not far from it: the test can fail)
    assert np.abs(res.e1[-1, :3]).max() < 0.02


def test_a_solve_past_its_period_is_not_used_when_the_deadline_is_the_period():
    sc = scenarios.load("paper-stabilization").with_changes(duration=0.1, wind={"kind": "none"},
                                                            controller={"kind": "nmpc", "period": 0.001,
                                                                        "deadline": "period"})
    res = run_scenario(sc)  # a solve takes some ms: every one is late at 1 ms
    s = res.s[_updates(res)]
    assert res.ok and s[:, 3].all() and s[:, 2].all()  # late, and fallen back: the last command held
    np.testing.assert_array_equal(res.w, np.broadcast_to(res.w[0], res.w.shape))  # hover's, held throughout


def test_a_solve_that_fails_holds_the_last_command_and_says_so(monkeypatch):
    parts = build(scenarios.load("paper-stabilization").with_changes(duration=0.2, wind={"kind": "none"},
                                                                     controller={"kind": "nmpc"}))
    law = parts.controller
    law.reset(parts.sample_time)
    qp = law._problem["qp"]
    calls = []

    class Failing:
        def __call__(self, **kw):
            calls.append(1)
            out = qp(**kw)
            return out if len(calls) < 5 else {"x": out["x"] * np.nan}

        def stats(self):
            return qp.stats() if len(calls) < 5 else {"success": False, "return_status": "failed (test)"}

    monkeypatch.setitem(law._problem, "qp", Failing())
    res = parts.simulate()
    s = res.s[_updates(res)]
    assert res.ok and s[:4, 2].sum() == 0 and s[4:, 2].all() and not s[4:, 1].any()
    k = np.flatnonzero(_updates(res))
    np.testing.assert_array_equal(res.w[k[4]:], np.broadcast_to(res.w[k[3]], res.w[k[4]:].shape))


def test_without_casadi_the_kind_is_refused_naming_the_extra(monkeypatch):
    import importlib.util

    from tiltquad.core.errors import ConfigError

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "casadi" else real(name, *a))
    with pytest.raises(ConfigError, match=r"controller.*'nmpc' needs CasADi.*pip install 'tiltquad\[nmpc\]'"):
        scenarios.load("paper-stabilization").with_changes(controller={"kind": "nmpc"})


def test_its_model_of_the_generalized_force_is_the_loops():
    # the loop's kernels evaluated on CasADi's symbols against the same kernels on numbers
    import casadi as ca

    from tiltquad.actuation import Actuation
    from tiltquad.control.nmpc import generalized_force_expr
    from tiltquad.model.dynamics import generalized_force
    from tiltquad.model.robot import Robot

    rng = np.random.default_rng(0)
    n, unit = 4, 3.0e5
    A_c = Actuation(Robot().rotors).A_c
    for _ in range(5):
        xi = rng.normal(0, 0.4, 8)
        s, alpha, tau = rng.uniform(0.5, 1.5, n), rng.uniform(-0.6, 0.6, n), rng.normal(0, 0.2, 2)
        want = generalized_force(xi, Actuation(Robot().rotors).wrench(np.sqrt(s * unit), alpha), tau)
        syms = [ca.SX.sym(name, k) for name, k in (("xi", 8), ("s", n), ("a", n), ("t", 2))]
        f = ca.Function("f", syms, [generalized_force_expr(A_c, unit, *syms)])
        np.testing.assert_allclose(np.asarray(f(xi, s, alpha, tau)).ravel(), want, rtol=1e-12, atol=1e-9)


def test_its_disturbance_estimate_removes_the_offset_of_a_plant_heavier_than_its_model():
    base = scenarios.load("paper-stabilization")
    heavy = {"body": {"mass": base.robot.body.mass * 1.2}}  # the plant 20 % heavier than the controller's model
    errors = {}
    for gain in (0.0, 0.1):
        sc = base.with_changes(duration=5.0, wind={"kind": "none"}, plant=heavy,
                               controller={"kind": "nmpc", "disturbance_gain": gain})
        res = run_scenario(sc)
        assert res.ok
        errors[gain] = np.abs(res.e1[res.t >= 4.5, :3]).max()
    assert errors[0.0] > 0.05  # without it, the weight it does not know pulls it down
    assert errors[0.1] < 0.05 * errors[0.0] and errors[0.1] < 8e-3  # (18 cm against mm, still converging)
