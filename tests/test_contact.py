"""Contact at the tool, the force sensor and the force loops, tested as physics (docs/contact.md).

The contact law against analytic cases (a point mass: the Hunt-Crossley restitution from the
law's first integral, the static deflection, sticking and sliding at mu f_n), the tool Jacobian
against Pinocchio and finite differences, the vehicle's energy budget and its static balance
against a wall, the two simulation paths against each other, the step check, and the shipped
contact scenarios' claims.
"""

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario, simulation_arguments
from tiltquad.config import ConfigError
from tiltquad.model.contact import (S_MU, Surface, contact_force, effective_mass, pack_surfaces, stability_polynomial,
                              substeps_needed)
from tiltquad.sim.integrators import get_tableau, rk_step

G = 9.81


def _plane(k=1e4, d=0.0, mu=0.0, vs=0.01, normal=(0.0, 0.0, -1.0), point=(0.0, 0.0, 0.0)):
    return pack_surfaces([Surface(point, normal, k, d, mu, vs)])


# --- the law -----------------------------------------------------------------------------------

finite = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(p=st.tuples(finite, finite, finite), v=st.tuples(finite, finite, finite), k=st.floats(1.0, 1e6),
       d=st.floats(0.0, 10.0), mu=st.floats(0.0, 2.0), vs=st.floats(1e-4, 1.0))
def test_the_surface_never_pulls_and_friction_stays_in_the_cone(p, v, k, d, mu, vs):
    n = np.array([0.3, -0.4, -0.866])
    n /= np.linalg.norm(n)
    surfaces = _plane(k, d, mu, vs, tuple(n))
    f = contact_force(surfaces, p, v)
    fn = f @ n
    ft = f - fn * n
    depth = -(np.asarray(p) @ n)
    assert fn >= 0.0
    if depth <= 0:
        assert np.all(f == 0.0)
    assert np.linalg.norm(ft) <= mu * fn + 1e-12 * (1 + fn)  # (round-off of the projection)
    vt = np.asarray(v) - (np.asarray(v) @ n) * n
    if np.linalg.norm(vt) > 1e-6 and mu * fn > 1e-6:
        assert ft @ vt < 0  # friction opposes the sliding


def _drop(h, v_in, k, d, m=0.5, t_end=None):
    """A point mass (no gravity) hitting a floor at v_in: its speed when it leaves, RK4 at step h."""
    surfaces = _plane(k, d)
    t_end = t_end or 4 * math.pi * math.sqrt(m / k)

    def rhs(t, y):
        f = contact_force(surfaces, y[:3], y[3:])
        return np.concatenate([y[3:], f / m])

    y = np.array([0.0, 0.0, -1e-9, 0.0, 0.0, v_in])  # just above the floor (z down), moving down
    t = 0.0
    while t < t_end:
        y = rk_step(rhs, t, y, h, get_tableau("rk4"))
        t += h
        if y[2] < 0 and y[5] < 0:
            break
    return -y[5]


def _hunt_crossley_exit_speed(v_in, d):
    """The exit speed of the linear Hunt-Crossley contact from its first integral:
    m u du / (1 + d u) = -k delta d(delta) gives g(v_in) = g(-v_out), g(u) = u/d - ln(1 + d u)/d^2."""
    def g(u):
        return u / d - math.log1p(d * u) / d**2

    return brentq(lambda vo: g(-vo) - g(v_in), 1e-12, min(v_in, 1 / d * (1 - 1e-12)))


@pytest.mark.parametrize("d", [0.5, 2.0])
def test_a_bounce_leaves_with_the_restitution_the_damping_predicts_and_converges(d):
    k, v_in = 2e4, 0.3
    exact = _hunt_crossley_exit_speed(v_in, d)
    errors = [abs(_drop(h, v_in, k, d) - exact) for h in (2e-4, 1e-4, 5e-5)]
    assert errors[-1] < 1e-3 * exact
    assert errors[2] < errors[0]  # converges as the step shrinks
    assert exact < v_in  # energy lost: e = v_out / v_in < 1


def test_no_dissipation_bounces_back_at_the_same_speed():
    assert _drop(5e-5, 0.3, 2e4, 0.0) == pytest.approx(0.3, rel=1e-5)


def test_a_resting_mass_settles_at_the_static_deflection():
    m, k, d = 0.8, 5e3, 5.0
    surfaces = _plane(k, d)

    def rhs(t, y):
        f = contact_force(surfaces, y[:3], y[3:])
        return np.concatenate([y[3:], f / m + np.array([0.0, 0.0, G])])

    y = np.zeros(6)
    for i in range(20000):
        y = rk_step(rhs, i * 1e-4, y, 1e-4, get_tableau("rk4"))
    assert y[2] == pytest.approx(m * G / k, rel=1e-6)
    assert abs(y[5]) < 1e-9


def _slide(push, mu=0.4, m=1.0, vs=0.01, t_end=1.0, h=1e-4):
    """A mass pressed on a floor by gravity, pushed sideways by ``push`` N: its speed at t_end."""
    surfaces = _plane(1e4, 2.0, mu, vs)

    def rhs(t, y):
        f = contact_force(surfaces, y[:3], y[3:])
        return np.concatenate([y[3:], (f + np.array([push, 0.0, m * G])) / m])

    y = np.array([0.0, 0.0, m * G / 1e4, 0.0, 0.0, 0.0])
    for i in range(int(round(t_end / h))):
        y = rk_step(rhs, i * h, y, h, get_tableau("rk4"))
    return y[3]


def test_sticking_and_sliding_switch_at_mu_times_the_normal_force():
    mu, m, vs = 0.4, 1.0, 0.01
    limit = mu * m * G
    for share in (0.3, 0.9):  # below mu f_n: creeps at v_s F / sqrt((mu f_n)^2 - F^2), the regularised stick
        F = share * limit
        assert _slide(F, mu, m, vs) == pytest.approx(vs * F / math.sqrt(limit**2 - F**2), rel=1e-3)
    for share in (1.2, 2.0):  # above: slides, accelerating at (F - mu f_n) / m
        F = share * limit
        v1, v2 = _slide(F, mu, m, vs, 0.5), _slide(F, mu, m, vs, 1.0)
        assert (v2 - v1) / 0.5 == pytest.approx((F - limit) / m, rel=2e-2)


def test_the_step_check_is_the_method_s_stability_region():
    rk4 = get_tableau("rk4")
    for z in (-1.0, 0.5j, -2.0 + 1.0j):
        assert stability_polynomial(rk4, z) == pytest.approx(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
    assert stability_polynomial(get_tableau("euler"), -0.5) == pytest.approx(0.5)
    row = _plane(1e4, 2.0, 0.3, 0.05)[0]
    need = substeps_needed(rk4, 1e-3, row, 0.1, 30.0)
    assert need is not None and need > 1
    assert substeps_needed(rk4, 1e-3, row, 0.1, 3.0) < need  # friction's slope grows with the load
    stiffer = row.copy()
    stiffer[6] = 1e8
    assert substeps_needed(rk4, 1e-3, stiffer, 0.1, 30.0) > need


def test_pack_surfaces_refuses_bad_values_naming_the_field():
    with pytest.raises(ValueError, match=r"contact.surfaces.0.normal"):
        pack_surfaces([Surface((0, 0, 0), (0, 0, 0), 1e3)])
    with pytest.raises(ValueError, match=r"contact.surfaces.0.stiffness"):
        pack_surfaces([Surface((0, 0, 0), (0, 0, 1), -1.0)])
    with pytest.raises(ValueError, match=r"contact.surfaces.0.point"):
        pack_surfaces([Surface((0, np.nan, 0), (0, 0, 1), 1e3)])
    row = pack_surfaces([Surface((0, 0, 0), (0, 0, 2), 1e3, friction=0.5)])[0]
    assert np.allclose(row[3:6], [0, 0, 1]) and row[S_MU] == 0.5


# --- the tool Jacobian -------------------------------------------------------------------------

def test_the_compiled_tool_jacobian_is_pinocchio_s_and_the_position_s_derivative():
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.model.chain.manipulator import pack_params, tool_jacobian_into
    from tiltquad.model.chain.model import pack
    from tiltquad.model.multibody import PIN_ORDER
    from tiltquad.model.robot import Robot

    robot = Robot()
    dyn, par = Dynamics(robot), pack_params(pack(robot))
    rng = np.random.default_rng(3)
    for _ in range(20):
        xi = rng.uniform(-1.2, 1.2, 8)
        p, J = dyn.tool_jacobian(xi)
        pc, Jc = np.zeros(3), np.zeros((3, 8))
        tool_jacobian_into(par, np.ascontiguousarray(xi[PIN_ORDER]), 0, pc, Jc)
        assert np.allclose(pc, p, atol=1e-14) and np.allclose(Jc[:, PIN_ORDER], J, atol=1e-14)
        dxi = rng.normal(size=8)
        h = 1e-6
        fd = (dyn.tool_jacobian(xi + h * dxi)[0] - dyn.tool_jacobian(xi - h * dxi)[0]) / (2 * h)
        assert np.allclose(J @ dxi, fd, atol=1e-8)


def test_the_effective_mass_is_between_the_tip_link_and_the_vehicle():
    from tiltquad.model.robot import Robot

    robot = Robot()
    m = effective_mass(robot, [0, 0, -8, 0, 0, 0, math.pi / 2, 0])
    assert 0.01 < m < robot.total_mass


# --- the vehicle ---------------------------------------------------------------------------------

def _push(**changes):
    return scenarios.load("contact-push").with_changes(changes)


@pytest.fixture(scope="module")
def push_runs():
    base = _push()
    return {loop: run_scenario(base.with_changes({"force_control.kind": loop})) for loop in ("hybrid", "none")}


def _normal(scenario, result):
    return result.f_contact @ scenario.force_control.unit_normal


def test_the_hybrid_loop_holds_the_force_within_ten_percent_in_the_wind_and_never_loses_contact(push_runs):
    from tiltquad.analysis.metrics import contact_metrics

    sc = _push()
    m = contact_metrics(sc, push_runs["hybrid"])
    assert push_runs["hybrid"].ok
    assert m["force_max_error_n"] <= 0.1 * sc.force_control.setpoint
    assert m["contact_losses"] == 0 and m["contact_lost_s"] == 0.0
    assert m["window_s"][1] - m["window_s"][0] >= 10.0  # held for 10 s and more
    assert np.max(np.abs(push_runs["hybrid"].wind[:, 0])) > 1.0  # in the paper's wind, along the normal too


def test_the_position_controller_alone_pushes_with_what_its_error_gives(push_runs):
    from tiltquad.analysis.metrics import contact_metrics

    sc = _push(**{"force_control.kind": "none"})
    m = contact_metrics(sc, push_runs["none"])
    # the backstepping law is a spring M (1 + K1 K2) ~ 28 N/m: the tool 1 cm in gives a fraction of a newton
    assert m["force_mean_n"] < 0.3 * sc.force_control.setpoint
    assert m["contact_losses"] > 0


def test_the_vehicle_at_rest_on_the_wall_balances_the_contact_force():
    from tiltquad.model.dynamics import Dynamics

    sc = _push(duration=12.0).with_changes(wind={"kind": "none"})
    r = run_scenario(sc)
    assert r.ok
    xi, dxi = r.xi[-1], r.dxi[-1]
    assert np.max(np.abs(dxi)) < 1e-6  # at rest
    dyn = Dynamics(sc.plant_robot)
    _, J = dyn.tool_jacobian(xi)
    residual = r.f_qm_delivered[-1] + J.T @ r.f_contact[-1] - dyn.gravity(xi)
    assert np.max(np.abs(residual)) < 1e-4  # N, N m: the forces balance (M ddxi ~ 0)
    assert _normal(sc, r)[-1] == pytest.approx(sc.force_control.setpoint, rel=1e-4)


def _dropped(backend="auto", **changes):
    """The vehicle with its rotors and joints off (a zero F_QM), falling onto a floor 0.2 m below its tool."""
    from tiltquad.control import CompiledController
    from tiltquad.sim import simulate

    sc = scenarios.load("paper-stabilization").with_changes(
        {"duration": 0.4, "sample_time": 1e-4, "wind": {"kind": "none"},
         "contact": {"surfaces": [{"point": [0, 0, -7.5], "normal": [0.3, 0, -1], "stiffness": 3e3,
                                   "dissipation": 1.5, "friction": 0.3}], "slip_speed": 0.05},
         "initial": {"xi": [0, 0, -7.85, 0, 0, 0, 3 * math.pi / 4, math.pi / 2]}, **changes})
    args = simulation_arguments(sc)
    args["controller"] = CompiledController(args["controller"].model, law=_zero_law())
    return sc, simulate(**args, backend=backend)


@functools.cache
def _zero_law():
    """A compiled law of F_QM = 0 (compiled once, on first use)."""
    from tiltquad.core.kernel import controller_law

    @controller_law
    def zero(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
        for i in range(8):
            f_qm[i] = 0.0
        return 0

    return zero


def test_a_dropped_tool_loses_exactly_the_energy_the_contact_dissipates():
    from tiltquad.model.dynamics import Dynamics

    sc, r = _dropped()
    dyn = Dynamics(sc.plant_robot)
    n = r.samples
    energy = np.array([dyn.kinetic_energy(r.xi[k], r.dxi[k]) + dyn.potential_energy(r.xi[k]) for k in range(n)])
    power = np.array([r.f_contact[k] @ (dyn.tool_jacobian(r.xi[k])[1] @ r.dxi[k]) for k in range(n)])
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * sc.sample_time)])
    touched = np.flatnonzero(np.linalg.norm(r.f_contact, axis=1) > 0)
    assert touched.size > 100  # it hit the floor and stayed on it a while
    assert work[-1] < -0.05 * (energy[0] - energy[touched[0]]) - 1e-3  # the contact took energy out
    budget = energy - energy[0] - work
    assert np.max(np.abs(budget)) < 2e-4 * max(1.0, abs(work[-1]))  # J: all of it, no more, no less
    assert np.all(np.diff(energy[touched[0]:] - work[touched[0]:]) < 1e-6)


def test_the_two_paths_agree_in_contact():
    sc, compiled = _dropped("compiled", duration=0.15)
    _, python = _dropped("python", duration=0.15)
    assert compiled.samples == python.samples
    assert np.max(np.abs(compiled.xi - python.xi)) < 1e-9
    assert np.max(np.abs(compiled.f_contact - python.f_contact)) < 1e-6
    assert np.max(np.abs(compiled.f_contact)) > 1.0


def test_the_force_loop_is_the_same_on_both_paths():
    sc = _push(**{"duration": 3.6, "sensing.noise_force": 0.1, "sensing.bias_force": [0.2, -0.1, 0.05],
                  "sensing.delay": 2, "seed": 4})
    a = run_scenario(sc, backend="compiled")
    b = run_scenario(sc, backend="python")
    assert a.samples == b.samples
    assert np.max(np.abs(_normal(sc, a))) > 1.0  # in contact, under force control
    for name in ("xi", "f_qm", "f_contact", "f_contact_meas", "x1d"):
        assert np.max(np.abs(getattr(a, name) - getattr(b, name))) < 1e-7, name


def test_the_force_sensor_has_the_scenario_s_noise_and_delay():
    sc = _push(**{"duration": 6.0, "sensing.noise_force": 0.2, "sensing.delay": 3, "seed": 9})
    r = run_scenario(sc)
    lagged = r.f_contact[:-3]
    noise = r.f_contact_meas[3:] - lagged
    assert np.std(noise, axis=0) == pytest.approx([0.2, 0.2, 0.2], rel=0.05)
    assert abs(np.mean(noise)) < 0.01
    again = run_scenario(sc)
    assert np.array_equal(r.f_contact_meas, again.f_contact_meas)  # same seed, same noise
    quiet = run_scenario(_push(**{"duration": 6.0, "seed": 9, "sensing.noise_xi": 0.0}))
    assert np.array_equal(quiet.f_contact, quiet.f_contact_meas)  # no sensor: the true force


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_biased_force_sensor_reads_its_bias_in_free_flight_and_on_the_wall(backend):
    bias = np.array([0.3, -0.2, 0.1])
    sc = _push(**{"duration": 4.0 if backend == "compiled" else 0.3, "sensing.bias_force": bias.tolist(),
                  "sensing.noise_force": 0.05, "sensing.delay": 1, "seed": 5})
    r = run_scenario(sc, backend=backend)
    offset = r.f_contact_meas[1:] - r.f_contact[:-1]
    assert np.allclose(np.mean(offset, axis=0), bias, atol=0.01)  # the bias, plus zero-mean noise
    free = ~np.any(r.f_contact[:-1] != 0.0, axis=1)
    assert free.any() and np.allclose(np.mean(offset[free], axis=0), bias, atol=0.02)  # before contact too
    if backend == "compiled":
        assert np.any(r.f_contact != 0.0)  # the wall was touched: the bias is read on it as well
        assert np.allclose(np.mean(offset[~free], axis=0), bias, atol=0.02)


def test_a_surface_never_touched_changes_nothing():
    base = scenarios.load("paper-stabilization").with_changes({"duration": 2.0})
    far = base.with_changes({"contact": {"surfaces": [{"point": [50, 0, 0], "normal": [-1, 0, 0],
                                                       "stiffness": 1e3}]}})
    for backend in ("compiled", "python"):
        a, b = run_scenario(base, backend=backend), run_scenario(far, backend=backend)
        for name in a.signals:
            assert np.array_equal(a.signals[name], b.signals[name]), (backend, name)
        assert not np.any(b.f_contact)


def test_a_part_but_the_tool_behind_a_surface_is_a_crash():
    sc = _push(**{"force_control.kind": "none", "duration": 6.0})
    sc = sc.with_changes(reference={"kind": "setpoint", "xi": [0.6, 0, -8, 0, 0, 0, math.pi / 2, 0]})
    for backend in ("compiled", "python"):
        r = run_scenario(sc, backend=backend)
        assert r.status == "crashed"
        assert "crossed contact surface 0 (contact.surfaces.0)" in r.message


# --- scenario files -----------------------------------------------------------------------------

def test_a_stiffness_the_step_cannot_integrate_is_refused_with_the_steps_it_needs():
    import re

    from tiltquad.config import preflight

    stiff = _push(**{"contact.surfaces.0.stiffness": 1e8})  # the schema takes it: the step is physics
    with pytest.raises(ConfigError, match=r"contact.surfaces.0: stiffness 1e\+08 N/m.*integrator.substeps >= \d+") as info:
        preflight(stiff)
    with pytest.raises(ConfigError, match=r"contact.surfaces.0: stiffness 1e\+08"):
        run_scenario(stiff)  # every run is checked before it starts
    need = int(re.search(r"substeps >= (\d+)", str(info.value)).group(1))
    assert preflight(stiff.with_changes({"integrator.substeps": need})).integrator.substeps == need


@pytest.mark.parametrize("change, field", [
    ({"contact.surfaces.0.normal": [0, 0, 0]}, "contact.surfaces.0.normal"),
    ({"contact.surfaces.0.stiffness": -5}, "contact.surfaces.0.stiffness"),
    ({"force_control.kind": "impedance"}, "force_control.kind"),
    ({"force_control.normal": [0, 0, 0]}, "force_control.normal"),
    ({"sensing.noise_force": -1}, "sensing.noise_force"),
    ({"sensing.bias_force": [0.1, 0.2]}, "sensing.bias_force"),
])
def test_bad_contact_fields_are_refused_naming_them(change, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        _push(**change)


def test_waypoints_are_minimum_jerk_segments_at_rest_at_their_ends():
    from tiltquad.model.reference import Waypoints

    xi = np.zeros((3, 8))
    xi[1, 0], xi[2, 0], xi[2, 1] = 1.0, 1.0, 0.5
    ref = Waypoints([0.5, 2.0, 3.0], xi)
    t = np.arange(0, 4.0, 1e-3)
    table = ref.tabulate(t, xi[0])
    assert np.array_equal(table.x1d[t < 0.5], np.zeros((np.sum(t < 0.5), 8)))
    assert np.allclose(table.x1d[-1], xi[2]) and np.all(table.dx1d[-1] == 0)
    k = np.flatnonzero(np.isclose(t, 2.0))[0]
    assert np.allclose(table.x1d[k], xi[1]) and np.allclose(table.dx1d[k], 0) and np.allclose(table.ddx1d[k], 0)
    # the derivatives are the positions' (central differences inside the segments)
    fd = (table.x1d[2:] - table.x1d[:-2]) / 2e-3
    assert np.max(np.abs(fd - table.dx1d[1:-1])) < 1e-5
    fdd = (table.dx1d[2:] - table.dx1d[:-2]) / 2e-3
    assert np.max(np.abs(fdd - table.ddx1d[1:-1])) < 2e-2  # (the jerk jumps at the waypoints: O(h) there)
    assert np.max(table.dx1d[:, 0]) == pytest.approx(1.875 / 1.5, rel=1e-3)  # 15/8 of the mean speed


def test_a_bad_contact_scenario_file_exits_2_with_one_line(tmp_path):
    import subprocess
    import sys

    text = scenarios.text("contact-push").replace("stiffness = 5000.0", "stiffness = 1e9")
    bad = tmp_path / "stiff.toml"
    bad.write_text(text)
    out = subprocess.run([sys.executable, "-m", "tiltquad", "run", str(bad), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "stiff.toml" in lines[0] and "contact.surfaces.0" in lines[0]
    assert "Traceback" not in out.stderr


def _pushed_alone(stiffness, substeps, duration, **surface):
    sc = scenarios.load("contact-push")
    wall = {**sc.contact.surfaces[0].model_dump(), "stiffness": stiffness, **surface}
    return sc.with_changes(duration=duration, wind={"kind": "none"}, force_control={"kind": "none"},
                           integrator={"method": "rk4", "substeps": substeps}, contact={"surfaces": [wall]})


def test_an_impact_between_two_samples_is_seen_by_the_range_and_the_measures():
    # a 2e7 N/m wall, no dissipation: the vehicle's first impact lasts under a millisecond and falls
    # between two samples; the samples never see a force, the integrator's steps do (f_contact_range)
    from tiltquad.analysis.metrics import contact_metrics

    sc = _pushed_alone(2e7, 20, 3.3, dissipation=0.0, friction=0.0)
    r = run_scenario(sc)
    assert r.ok, r.message
    fn = r.f_contact @ np.array([-1.0, 0.0, 0.0])
    assert fn.max() == 0.0  # no sample touched
    peak = r.f_contact_range[:, 1]
    assert peak.max() > 50.0  # the impact, at the steps inside a sample
    m = contact_metrics(sc, r)
    assert m["first_contact_s"] is not None and m["contact_losses"] >= 1
    assert m["peak_force_magnitude_n"] == pytest.approx(peak.max())


def test_the_contact_range_brackets_the_sampled_force_and_is_the_same_on_both_paths():
    from tiltquad.scenarios.assemble import tabulate_reference

    sc = _pushed_alone(2e5, 8, 3.4)
    table = tabulate_reference(sc)
    fast = run_scenario(sc, reference=table, backend="compiled")
    slow = run_scenario(sc, reference=table, backend="python")
    assert fast.ok and slow.ok
    for r in (fast, slow):
        f = np.linalg.norm(r.f_contact, axis=1)
        assert np.all(r.f_contact_range[:, 0] <= f) and np.all(r.f_contact_range[:, 1] >= f)
        assert r.f_contact_range[:, 1].max() > f.max()  # a peak between samples, above every sample's
    np.testing.assert_allclose(fast.f_contact_range, slow.f_contact_range, rtol=0,
                               atol=1e-6 * fast.f_contact_range.max())
    # no surface: nothing touched, at any step
    one = run_scenario(sc.with_changes(duration=0.5, integrator={"method": "rk4", "substeps": 1},
                                       contact={"surfaces": []}))
    np.testing.assert_array_equal(one.f_contact_range, 0.0)
