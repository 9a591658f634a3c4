"""The active disturbance rejection law (control/adrc.py) tested as physics in closed loop on the robot: an unknown
constant force and a payload cancelled, the realistic scenarios flown, both paths equal, the contact input, the lean,
the arm against a wall behind lagged joint servos, a turn at the tilts' edge behind slow actuators
(tests/test_adrc_observer.py tests the observer and its gains on stand-in plants)."""

import tomllib
from importlib import resources
import numpy as np
import pytest

from tiltquad.scenarios.assemble import run_scenario, tabulate_reference
from tiltquad.config import scenario_from_dict
from tiltquad.control import ADRCController
from tiltquad.model.robot import Actuators

# --- in closed loop on the robot -------------------------------------------------------------------------

HARDWARE = {"w_min": 100.0, "w_max": 900.0, "motor_time_constant": 0.0942, "alpha_min": -0.7, "alpha_max": 0.7,
            "tilt_rate_max": 10.9, "servo_time_constant": 0.048, "torque_max": [1.7, 1.7], "joint_time_constant": 0.048}

FAST = {"w_min": 100.0, "w_max": 900.0, "motor_time_constant": 0.03, "alpha_min": -0.7, "alpha_max": 0.7,
        "tilt_rate_max": 5.0, "servo_time_constant": 0.02, "torque_max": [1.5, 1.5]}


def _hover(controller, duration=6.0, **sections):
    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("paper-stabilization.toml").read_text())
    data.update(duration=duration, controller=controller, allocation={"method": "constrained"})
    data["robot"] = {"actuators": HARDWARE}
    xi = [0.0, 0.0, -8.0, 0.0, 0.0, 0.0, 3 * np.pi / 4, np.pi / 2]
    data["initial"] = {"xi": xi}
    data["reference"] = {"kind": "setpoint", "xi": xi}
    data.update(sections)
    return scenario_from_dict(data, "test")


def test_an_unknown_constant_force_is_cancelled_within_a_few_actuator_time_constants():
    # a constant 2 N push along x from the start, on the hardware tier's actuators (94 ms rotors, 48 ms
    # servos): the BC holds a steady offset, the ADRC's observer takes the force out
    from tiltquad.model.dynamics import Dynamics

    wind = {"kind": "constant", "force": [2.0, 0.0, 0.0]}
    sc = _hover({"kind": "adrc"}, wind=wind)
    adrc = run_scenario(sc)
    bc = run_scenario(_hover({"kind": "bc"}, wind=wind))
    assert adrc.ok and bc.ok
    late = adrc.t >= 1.0  # about 10 rotor time constants
    e_adrc = np.abs(adrc.xi[late, :3] - adrc.x1d[late, :3]).max()
    e_bc = np.abs(bc.xi[late, 0] - bc.x1d[late, 0]).min()
    assert e_adrc < 1e-3 and e_bc > 20 * e_adrc, (e_adrc, e_bc)
    # the estimate is the force seen through the model: sigma = M^-1 [2 N, 0, ...]
    M, _ = Dynamics(sc.robot).mass_and_bias(adrc.xi[-1], adrc.dxi[-1])
    expected = np.linalg.solve(M, np.array([2.0, 0, 0, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(adrc.s[-1, :3], expected[:3], rtol=0.05, atol=0.01)


def test_a_payload_at_the_tool_is_cancelled_on_the_hardware_tier():
    # 200 g picked up at 1 s in still air, unknown to both laws: the BC's joints sag by more than a radian
    # (no integral action), the ADRC's observer takes the payload's weight out of every channel
    payload, still = {"mass": 0.2, "t_attach": 1.0}, {"kind": "none"}
    adrc = run_scenario(_hover({"kind": "adrc"}, duration=5.0, payload=payload, wind=still))
    bc = run_scenario(_hover({"kind": "bc"}, duration=5.0, payload=payload, wind=still))
    assert adrc.ok and bc.ok, (adrc.message, bc.message)
    late = adrc.t >= 4.0
    assert np.abs(adrc.xi[late, :3] - adrc.x1d[late, :3]).max() < 1e-3
    assert np.abs(adrc.xi[late, 6:8] - adrc.x1d[late, 6:8]).max() < 0.01
    assert np.abs(bc.xi[late, 6:8] - bc.x1d[late, 6:8]).max() > 0.5


@pytest.mark.parametrize("name", ["realistic-stabilization", "realistic-tracking"])
def test_the_shipped_realistic_scenarios_fly_the_adrc_to_the_end(name):
    from tiltquad import scenarios

    sc = scenarios.load(name)
    assert sc.controller.kind == "adrc"
    result = run_scenario(sc)
    assert result.ok, result.message


def test_both_paths_log_every_signal_alike_with_lags_noise_payload_contact_and_a_force_loop(monkeypatch):
    """Every signal of the table (issue 24), on both paths, with both loops' logs filled with NaN
    first: a signal one loop failed to log would show as NaN on that side."""
    from tiltquad.sim import loop
    from tiltquad.sim.signals import SIGNALS

    monkeypatch.setattr(loop, "COMPILED_LOG_FILL", np.nan)

    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("contact-push.toml").read_text())
    data.update(duration=4.0, controller={"kind": "adrc"}, wind={"kind": "dryden", "intensity": "light", "altitude": 8.0})
    data["robot"] = {"actuators": {**FAST, "joint_time_constant": 0.01}}
    data["allocation"] = {"method": "constrained"}
    data["sensing"] = {"noise_xi": 0.001, "noise_dxi": 0.01, "delay": 2, "noise_force": 0.1}
    # the reaction's lead on (a joint lag of 10 ms): both paths take the tool's Jacobian at x + lead dx
    data["force_control"] = {**data.get("force_control", {}), "kind": "hybrid", "kp": 0.0, "ki": 5.0, "kv": 0.0,
                             "reaction_lead": "auto"}
    data["payload"] = {"mass": 0.05, "t_attach": 3.5}
    data["seed"] = 7  # the turbulence and the noise: one draw for both paths
    sc = scenario_from_dict(data, "test")
    table = tabulate_reference(sc)
    fast = run_scenario(sc, reference=table, backend="compiled")
    slow = run_scenario(sc, reference=table, backend="python")
    assert fast.status == slow.status and fast.samples == slow.samples, (fast.message, slow.message)
    assert fast.ok, fast.message
    assert np.max(np.abs(fast.f_contact)) > 1.0  # it touched
    assert set(fast.signals) == set(slow.signals) == set(SIGNALS)
    for name in SIGNALS:
        a, b = fast.signals[name], slow.signals[name]
        assert a.shape == b.shape, name
        assert not np.isnan(a).all(axis=0).any(), f"{name}: a column the compiled loop never wrote"
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        scale = max(1.0, np.nanmax(np.abs(b)))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7 * scale, equal_nan=True, err_msg=name)


def test_a_law_without_a_contact_input_is_given_its_own_share_of_what_was_achieved():
    from tiltquad.control import Controller

    seen = []

    class Recorder(Controller):
        reads = ("achieved",)

        def __init__(self, model):
            super().__init__(model)
            self.inner = ADRCController(model)

        def reset(self, sample_time):
            super().reset(sample_time)
            self.inner.reset(sample_time)

        def compute(self, t, xi, dxi, ref, achieved=None):
            seen.append(None if achieved is None else np.array(achieved))
            return self.inner.compute(t, xi, dxi, ref, achieved=achieved)

    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("contact-push.toml").read_text())
    data.update(duration=3.5, controller={"kind": "adrc"})
    sc = scenario_from_dict(data, "test")
    from tiltquad.scenarios.assemble import simulation_arguments
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.sim import simulate

    kwargs = simulation_arguments(sc, controller=Recorder(Dynamics(sc.robot)))
    result = simulate(backend="python", **kwargs)
    assert result.ok
    total = result.f_qm_achieved
    law_share = np.array(seen[1:len(total)])
    pushed = total[:-1] - law_share  # what the force loop added at each sample
    touching = np.abs(pushed).max(axis=1) > 0
    assert touching.any() and not touching[:100].any()
    # the logged push is that difference (the signal f_qm_push), and f_qm is the law's own plus it
    np.testing.assert_allclose(result.f_qm_push[:-1], pushed, rtol=0, atol=1e-9 * np.abs(total).max())
    # without a force loop's push the two are the same
    np.testing.assert_array_equal(law_share[~touching], total[:-1][~touching])


def test_the_loop_writes_the_normal_force_and_the_contacts_moments_where_the_law_takes_them():
    # ControlInput.contact: rows x, y, z get n (n . f_m), the angles and joints (J_E^T f_m)[3:8],
    # at the measured state by the controller's model; zeros before the first contact. On the compiled loop
    # (the law called back from its sample), against the logged measurements; the parity test holds the
    # Python loop to it (the ADRC reads the contact: a wrong one would change its output).
    from tiltquad.scenarios.assemble import simulation_arguments
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.sim import simulate

    seen = []

    class Recording(ADRCController):
        def update(self, u):
            seen.append(u.contact.copy())
            return super().update(u)

    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("contact-slide.toml").read_text())
    data.update(duration=6.0, controller={"kind": "adrc"})
    data["sensing"] = {"noise_xi": 0.001, "noise_dxi": 0.01, "delay": 2, "noise_force": 0.1}
    sc = scenario_from_dict(data, "test")
    model = Dynamics(sc.robot)
    result = simulate(backend="stepped", **simulation_arguments(sc, controller=Recording(model)))
    assert result.ok, result.message
    seen = np.array(seen)
    n = np.asarray(sc.force_control.unit_normal)
    f_m, xi_m = result.f_contact_meas, result.xi_meas
    latched = np.flatnonzero(np.abs(f_m @ n) >= sc.force_control.contact_threshold)[0]
    assert np.all(seen[:latched] == 0.0)
    for k in range(latched, len(seen), 97):
        J_E = model.tool_jacobian(xi_m[k])[1]
        np.testing.assert_allclose(seen[k, :3], n * (n @ f_m[k]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(seen[k, 3:], (J_E.T @ f_m[k])[3:], rtol=1e-10, atol=1e-12)
    assert np.abs(seen[latched:, 3:]).max() > 0.1  # the moments are there: friction and the arm's lever


def _push_on_hardware(joint_kp, joint_kd, setpoint, duration=8.0):
    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("contact-push.toml").read_text())
    data.update(duration=duration, wind={"kind": "none"}, allocation={"method": "constrained"})
    data["controller"] = {"kind": "adrc", "kp": [64, 64, 64, 36, 36, 36, joint_kp, joint_kp],
                          "kd": [16, 16, 16, 12, 12, 12, joint_kd, joint_kd]}
    data["robot"] = {"actuators": HARDWARE}
    data["force_control"] = {**data["force_control"], "kind": "hybrid", "setpoint": setpoint, "kp": 0.0, "ki": 5.0,
                             "kv": 20.0}
    sc = scenario_from_dict(data, "test")
    return sc, run_scenario(sc)


def test_a_tool_pressing_on_a_wall_behind_lagged_joint_servos_needs_the_joint_damping_the_routh_bound_asks():
    # Pressing with f_n along a straight arm is a column under load: the elbow sees a negative stiffness
    # of about f_n L2 (N m/rad). Behind a torque lag tau_j the elbow's loop tau_j I s^3 + I s^2 +
    # (kd I - f_n L2 tau_j) s + kp I is stable only for kd > tau_j (kp + f_n L2 / I) (docs/adrc.md):
    # at 8 N, about 19 1/s for the attitude-like gains (64, 16), which are below it, against 21 for the
    # default (100, 35), a margin of 1.7
    from tiltquad.analysis.metrics import contact_metrics

    sc, stiff = _push_on_hardware(100.0, 35.0, 8.0)
    _, soft = _push_on_hardware(64.0, 16.0, 8.0)
    assert stiff.ok, stiff.message
    good = contact_metrics(sc, stiff)
    assert good["contact_losses"] == 0 and good["force_rms_error_n"] < 0.4, good
    late = stiff.t >= 4.0
    assert np.abs(stiff.xi[late, 7] - stiff.x1d[late, 7]).max() < 0.05
    # the under-damped elbow folds: contact lost or the run stopped, and a large elbow error
    bad_elbow = np.abs(soft.xi[:, 7] - soft.x1d[:, 7]).max()
    assert bad_elbow > 0.3, bad_elbow
    assert not soft.ok or contact_metrics(sc, soft)["contact_losses"] > 0


def test_the_default_joint_gains_fly_fast_rotors_with_slow_joint_servos():
    # the joint loop's crossover behind a 48 ms servo sits near sqrt(kd / tau_j): more damping than the
    # buckling bound asks costs phase, and (100, 50) diverged here where the default (100, 35) flies
    xi = [0.0, 0.0, -8.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0]
    acts = {**HARDWARE, "motor_time_constant": 0.03, "servo_time_constant": 0.02}
    sc = _hover({"kind": "adrc"}, duration=3.0, wind={"kind": "none"}).with_changes(
        robot={"actuators": acts}, initial={"xi": xi}, reference={"kind": "setpoint", "xi": xi}, seed=3,
        sensing={"noise_xi": 0.001, "noise_dxi": 0.01, "delay": 2, "noise_force": 0.1})
    assert run_scenario(sc).ok
    overdamped = sc.with_changes(controller={"kind": "adrc", "kd": [16, 16, 16, 12, 12, 12, 50, 50]})
    assert not run_scenario(overdamped).ok


def test_the_tilts_sideways_capacity_is_the_analytic_one_of_the_x_configuration():
    # four rotors at 45 deg + k 90 deg, no torque from the tilted thrusts: along x_B all four lean equally
    # (|t_i . x| = 1/sqrt 2), tan(0.7) / sqrt(2); along a diagonal the two rotors whose tangent it is carry
    # the whole thrust, tan(0.7); a tilt range of [-0.3, 0.7] gives what its smaller side can balance
    # (no yaw torque from the sideways forces only with as much on each side)
    from tiltquad.control.adrc import CAPACITY_DIRECTIONS, lateral_capacity
    from tiltquad.model.robot import Rotors

    # A yaw torque y per unit of thrust takes its share of the same tangential forces: with y at the span
    # (L tan(0.7), all of them turning one way) nothing is left sideways, and in between the capacity falls
    # linearly for this symmetric geometry
    from tiltquad.control.adrc import CAPACITY_YAWS

    n, m = CAPACITY_DIRECTIONS, CAPACITY_YAWS
    table, span = lateral_capacity(Rotors(), Actuators(alpha_min=-0.7, alpha_max=0.7))
    assert table.shape == (m, n)
    np.testing.assert_allclose(span, 0.25 * np.tan(0.7), rtol=1e-12)
    cap = table[m // 2]  # no yaw torque
    np.testing.assert_allclose(cap[0], np.tan(0.7) / np.sqrt(2.0), rtol=1e-9)
    np.testing.assert_allclose(cap[n // 8], np.tan(0.7), rtol=1e-9)
    np.testing.assert_allclose(cap, np.roll(cap, n // 4), rtol=1e-9)  # the square's symmetry
    assert np.all(cap >= cap[0] - 1e-9) and np.all(cap <= cap[n // 8] + 1e-9)
    np.testing.assert_allclose(table[[0, -1]], 0.0, atol=1e-9)
    np.testing.assert_allclose(table[m // 2 + 2], 0.5 * cap, rtol=1e-7)
    np.testing.assert_allclose(table, table[::-1], rtol=1e-7, atol=1e-12)  # either way round
    lop, _ = lateral_capacity(Rotors(), Actuators(alpha_min=-0.3, alpha_max=0.7))
    np.testing.assert_allclose(lop[m // 2, 0], np.tan(0.3) / np.sqrt(2.0), rtol=1e-9)
    assert np.all(np.isinf(lateral_capacity(Rotors(), Actuators())[0]))


def test_leaning_the_body_with_the_shoulder_turned_back_keeps_the_tool_in_place():
    # the law's lean pitches the body by d and turns q1 by the same d: the arm (in the body's x-z plane,
    # its joints about -y_B, its base at the body's centre) keeps its direction, the tool its place
    from tiltquad.model.kinematics import Kinematics
    from tiltquad.model.robot import Robot

    kin = Kinematics(Robot())
    xi = np.array([0.1, 0.0, -8.0, 0.0, 0.0, 0.3, np.pi / 2, 0.2])
    for d in (0.05, 0.2, -0.3):
        leaned = xi + d * np.eye(8)[4] + d * np.eye(8)[6]
        np.testing.assert_allclose(kin.tool_pose(leaned)[0], kin.tool_pose(xi)[0], atol=1e-12)


def test_a_push_beyond_the_tilts_sideways_force_is_made_by_leaning_the_body():
    # 11 N on the wall asks sideways 0.67 of the 16.3 N weight; the tilts give at most tan(0.7)/sqrt(2) =
    # 0.596 along x_B (lateral_capacity). The law leans the body by about atan(0.67) - atan(0.6 * 0.596) =
    # 14 deg (more for what the attitude's torques and the push's transients add), the shoulder turned back; without
    # the lean the run is lost within a second of the contact
    from tiltquad.analysis.metrics import contact_metrics

    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("contact-push.toml").read_text())
    data.update(duration=6.0, wind={"kind": "none"}, allocation={"method": "constrained"})
    data["robot"] = {"actuators": FAST}
    data["force_control"] = {**data["force_control"], "kind": "hybrid", "setpoint": 11.0, "kp": 0.0, "ki": 5.0,
                             "kv": 30.0}
    runs = {}
    for margin in (0.0, "auto"):
        data["controller"] = {"kind": "adrc", "lateral_margin": margin, "attitude_margin": margin}
        sc = scenario_from_dict(data, "test")
        runs[margin] = (sc, run_scenario(sc))
    sc, lean = runs["auto"]
    assert lean.ok, lean.message
    m = contact_metrics(sc, lean)
    assert m["contact_losses"] == 0 and m["force_rms_error_n"] < 0.05 * 11.0, m
    late = lean.t >= 4.0
    pitch = -np.degrees(lean.xi[late, 4]).mean()
    assert 10.0 < pitch < 20.0, pitch  # nose down, towards the wall (+x), by about the predicted lean (17 here)
    np.testing.assert_allclose(lean.xi[late, 6] - lean.xi[late, 4], np.pi / 2, atol=0.05)  # shoulder turned back
    # the tilts off their stops but for a few samples (2 % of them here)
    assert np.mean(np.abs(lean.alpha[late]) > 0.7 - 1e-6) < 0.05
    sc, stiff = runs[0.0]
    assert not stiff.ok, stiff.message  # upright, the push pitches the body to the Euler singularity


def test_behind_slow_joint_servos_the_joints_damping_follows_the_lag():
    # kd = JOINT_CROSSOVER^2 tau_j keeps the buckling bound's force at (JOINT_CROSSOVER^2 - kp) / lambda_max for
    # any lag (the next test); behind 86 ms joint servos the hardware tier's fixed 35 sits twice as close to its
    # bound: at 5.5 N (no lead) the elbow swings twice as far with it as with the rule's 62.6
    from tiltquad.control.adrc import JOINT_CROSSOVER
    from tiltquad.model.dynamics import Dynamics

    elbow = {}
    for kd in ("auto", [16, 16, 16, 12, 12, 12, 35, 35]):
        sc, run = _push_hardware(5.5, 0.0, joint_time_constant=0.0859, kd=kd)
        assert run.ok, run.message
        elbow[str(kd)] = np.abs(run.xi[:, 7] - run.x1d[:, 7]).max()
    law = ADRCController(Dynamics(sc.robot))
    law.reset(1e-3)
    np.testing.assert_allclose(law.kd[6:], JOINT_CROSSOVER ** 2 * 0.0859)
    assert elbow["auto"] < 0.6 * elbow[str([16, 16, 16, 12, 12, 12, 35, 35])], elbow


def _push_hardware(setpoint, lead, duration=8.0, joint_time_constant=0.048, kd="auto"):
    data = tomllib.loads(resources.files("tiltquad.scenarios").joinpath("contact-push.toml").read_text())
    data.update(duration=duration, wind={"kind": "none"}, allocation={"method": "constrained"})
    data["controller"] = {"kind": "adrc", "kd": kd}
    data["robot"] = {"actuators": {**HARDWARE, "joint_time_constant": joint_time_constant}}
    data["force_control"] = {**data["force_control"], "kind": "hybrid", "setpoint": setpoint, "kp": 0.0, "ki": 5.0,
                             "kv": 30.0, "reaction_lead": lead}
    sc = scenario_from_dict(data, "test")
    return sc, run_scenario(sc)


def test_the_whole_arm_buckles_past_its_stiffest_modes_bound_and_the_reaction_lead_holds_it():
    # With the computed torque M nu each mode of M^-1 K_g (K_g = -f [[L1 + L2, L2], [L2, L2]], the straight arm's
    # stiffness under a tip force f along it; M the joints' block less the body's share) is a double
    # integrator of its own: kd > tau_j (kp + f lambda_max) (docs/adrc.md, "The whole arm"). lambda_max is
    # about twice the elbow's L2 / I alone, so the 48 ms servos' default (100, 35) is sure to hold f < 7.2 N,
    # not the elbow's 14.8 N; the arm in fact folds between 9 and 11 N (the bound is sufficient, not tight).
    # The force loop's reaction taken a servo's lag ahead (reaction_lead) cancels the buckling in time: 11 N
    # holds behind 48 ms servos, 9 N behind 86 ms ones (which fold without it from 7 N).
    from tiltquad.control.adrc import DEFAULT_KD, DEFAULT_KP
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.analysis.metrics import contact_metrics
    from tiltquad.model.robot import Robot

    robot = Robot()
    M, _ = Dynamics(robot).mass_and_bias(np.array([0.11, 0, -8.0, 0, 0, 0, np.pi / 2, 0.0]), np.zeros(8))
    L1, L2 = robot.arm.link1.length, robot.arm.link2.length
    M_eff = M[6:, 6:] - M[:6, 6:].T @ np.linalg.solve(M[:6, :6], M[:6, 6:])
    lam = np.linalg.eigvals(np.linalg.solve(M_eff, [[L1 + L2, L2], [L2, L2]])).real.max()
    assert lam > 1.8 * L2 / M[7, 7]
    bound = (DEFAULT_KD[7] / 0.048 - DEFAULT_KP[7]) / lam
    assert 6.5 < bound < 8.0, bound
    sc, below = _push_hardware(0.75 * bound, 0.0)
    assert below.ok and contact_metrics(sc, below)["contact_losses"] == 0
    sc, past = _push_hardware(11.0, 0.0)
    assert not past.ok or contact_metrics(sc, past)["contact_losses"] > 0
    for tau_j, f in ((0.048, 11.0), (0.0859, 9.0)):
        sc, led = _push_hardware(f, "auto", joint_time_constant=tau_j)
        assert led.ok, led.message
        m = contact_metrics(sc, led)
        assert m["contact_losses"] == 0 and m["force_rms_error_n"] < 0.05 * f, m
        assert np.abs(led.xi[:, 7] - led.x1d[:, 7]).max() < 0.3  # the elbow holds


def test_the_capacity_table_is_read_back_bit_for_bit_and_a_broken_file_is_solved_again(tmp_path, monkeypatch):
    import numba

    from tiltquad.control import adrc
    from tiltquad.model.robot import Rotors

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    acts = Actuators(alpha_min=-0.5, alpha_max=0.6)
    adrc._capacity_table.cache_clear()
    solved, span = adrc.lateral_capacity(Rotors(), acts)
    (stored,) = tmp_path.glob("adrc-capacity-*.npy")
    adrc._capacity_table.cache_clear()
    read, span_read = adrc.lateral_capacity(Rotors(), acts)
    np.testing.assert_array_equal(read, solved)
    assert span_read == span
    stored.write_bytes(b"not a table")
    adrc._capacity_table.cache_clear()
    again, _ = adrc.lateral_capacity(Rotors(), acts)
    np.testing.assert_array_equal(again, solved)
    adrc._capacity_table.cache_clear()


SLOW = {"w_min": 100.0, "w_max": 900.0, "motor_time_constant": 0.141, "alpha_min": -0.7, "alpha_max": 0.7,
        "tilt_rate_max": 5.0, "servo_time_constant": 0.0859, "torque_max": [1.7, 1.7], "joint_time_constant": 0.0859}


def test_a_turn_at_the_tilts_edge_behind_slow_actuators_needs_the_observer_at_gaos_ratio():
    # a 25.8 deg pitch held in place behind 141 ms rotors and 86 ms rate-limited servos: the rotors must give
    # tan(25.8 deg) = 0.48 of their thrust along x_B, 81 % of the tilts' 0.596 there. The observer models each
    # coordinate's delivered force as one first-order lag; what it gets wrong of two lags, a rate limit and the
    # tilts at their stops is a disturbance it must follow. At Gao's ratio over the attitude loop (5 x 6 rad/s)
    # it does, and the body settles; at the old 10 rad/s, barely above the loop's own 6, the error builds into a
    # limit cycle that loses the attitude (docs/adrc.md, "The observer's bandwidth")
    xi = [0.0, 0.0, -8.0, 0.0, 0.45, 0.0, 3 * np.pi / 4, np.pi / 2]
    turn = {"kind": "setpoint", "xi": xi}
    runs = {}
    for name, law in (("auto", {"kind": "adrc"}),
                      ("slow observer", {"kind": "adrc", "observer_bandwidth": [10.0] * 6 + [50.0, 50.0]})):
        sc = _hover(law, duration=6.0, wind={"kind": "none"}, reference=turn).with_changes(
            robot={"actuators": SLOW}, allocation={"method": "constrained", "weights": [1.0, 1.0, 1.0, 10.0, 10.0, 10.0]})
        r = run_scenario(sc)
        assert r.ok, (name, r.message)
        att = np.degrees(np.abs(r.xi[:, 3:6] - r.x1d[:, 3:6])).max(axis=1)
        runs[name] = (att[r.t >= 3.0].max(), np.abs(r.xi[r.t >= 3.0, :3] - r.x1d[r.t >= 3.0, :3]).max())
    assert runs["auto"][0] < 0.5 and runs["auto"][1] < 0.01, runs
    assert runs["slow observer"][0] > 5.0, runs


def test_a_roll_beyond_what_the_tilts_can_hold_is_flown_as_far_as_they_can_with_the_position_kept():
    # a 32 deg roll held in place asks the rotors for tan(32 deg) = 0.63 of their thrust along y_B, beyond the
    # tilts' 0.596 (atan: 30.8 deg): no controller can fly it. Position first: the law turns the body less, as far
    # as the tilts hold the position, and keeps it within centimetres; flying the reference as given, the lateral
    # force runs out, the position error grows and asks for more of it, and the body flies away rolled further
    xi = [0.0, 0.0, -8.0, np.radians(32.0), 0.0, 0.0, 3 * np.pi / 4, np.pi / 2]
    runs = {}
    for margin in ("auto", 0.0):
        sc = _hover({"kind": "adrc", "attitude_margin": margin}, duration=6.0, wind={"kind": "none"},
                    reference={"kind": "setpoint", "xi": xi}).with_changes(
            allocation={"method": "constrained", "weights": [1.0, 1.0, 1.0, 10.0, 10.0, 10.0]})
        r = run_scenario(sc)
        assert r.ok, (margin, r.message)
        late = r.t >= 3.0
        runs[margin] = (np.abs(r.xi[:, :3] - r.x1d[:, :3]).max(), np.degrees(np.abs(r.xi[late, 3])).max())
    assert runs["auto"][0] < 0.05 and runs["auto"][1] < 31.8, runs
    assert runs[0.0][0] > 1.0, runs
