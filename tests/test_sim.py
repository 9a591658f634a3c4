import numpy as np
import pytest

from tiltquad.control import BacksteppingController, ControlOutput, Controller, SuperTwistingController
from tiltquad.model.dynamics import Dynamics
from tiltquad.model.reference import Setpoint
from tiltquad.sim import Plant, load_result, simulate
from tiltquad.wind import NoWind, SinusoidalWind

from conftest import XI0_STAB, XID_STAB


# The BC is linear in the error: rounding stays rounding. The sampled super-twisting law amplifies
# rounding near S = 0 (its gain rho1/sqrt(||S||) is unbounded) into its small limit cycle.
@pytest.mark.parametrize("cls, tol, w_tol", [(BacksteppingController, 1e-12, 1e-9), (SuperTwistingController, 1e-6, 1e-2)])
def test_a_robot_on_its_setpoint_stays_there(robot, cls, tol, w_tol):
    res = simulate(Plant(robot), cls(Dynamics(robot)), Setpoint(XI0_STAB), xi0=XI0_STAB, duration=1.0, sample_time=1e-3)
    assert res.ok and res.samples == 1001
    assert np.max(np.abs(res.e1)) < tol
    np.testing.assert_allclose(res.w[-1], res.w[0], rtol=w_tol)


def test_paper_wind_is_eq_37_and_stops_at_12_5_s():
    wind = SinusoidalWind()
    for t in (0.0, 0.13, 5.0, 12.49):
        np.testing.assert_allclose(wind.force(t, None, None), np.array([1.5, 0.8, 0.5]) * (np.sin(4 * np.pi * t) + np.cos(4 * np.pi * t)))
    assert np.all(wind.force(12.5, None, None) == 0) and np.all(wind.force(20.0, None, None) == 0)


def test_wind_enters_the_translational_coordinates_only(robot):
    plant = Plant(robot, SinusoidalWind())
    y = np.concatenate([XI0_STAB, np.zeros(8)])
    held = plant.actuation.wrench(*plant.actuation.allocate(np.zeros(6)))
    with_wind = plant.derivative(0.0, y, held, np.zeros(2))
    plant.wind = NoWind()
    without = plant.derivative(0.0, y, held, np.zeros(2))
    M = plant.dynamics.mass_matrix(XI0_STAB)
    expected = np.linalg.solve(M, np.concatenate([[1.5, 0.8, 0.5], np.zeros(5)]))
    np.testing.assert_allclose(with_wind[8:] - without[8:], expected, rtol=1e-10, atol=1e-12)


def test_actuator_loop_is_closed_plant_sees_rotor_wrench(robot):
    """The logged rotor commands rebuild the demanded F_QM exactly at each sample."""
    plant = Plant(robot)
    res = simulate(plant, SuperTwistingController(Dynamics(robot)), Setpoint(XID_STAB), xi0=XI0_STAB, duration=0.05, sample_time=1e-3)
    from tiltquad.model.dynamics import generalized_force

    for k in range(0, res.samples, 7):
        rebuilt = generalized_force(res.xi[k], plant.actuation.wrench(res.w[k], res.alpha[k]), res.tau[k])
        np.testing.assert_allclose(rebuilt, res.f_qm[k], rtol=1e-9, atol=1e-8)


def test_a_run_through_theta_pi_2_stops_with_a_status(robot, tmp_path):
    target = XI0_STAB.copy()
    target[4] = 2.0  # beyond pi/2: the controller drives the pitch through the singularity
    res = simulate(Plant(robot), BacksteppingController(Dynamics(robot)), Setpoint(target), xi0=XI0_STAB, duration=5.0, sample_time=1e-3)
    assert res.status == "singularity" and "theta" in res.message
    assert 10 < res.samples < 5001
    assert np.all(np.isfinite(res.xi)) and np.max(np.abs(res.xi[:, 4])) < np.pi / 2
    res.save_parquet(tmp_path / "partial.parquet")
    back = load_result(tmp_path / "partial.parquet")
    assert back.status == "singularity" and back.samples == res.samples
    np.testing.assert_array_equal(back.xi, res.xi)


def test_a_nan_initial_state_is_refused_and_a_state_that_overflows_stops_the_run(robot):
    xi0 = XI0_STAB.copy()
    xi0[0] = np.nan
    with pytest.raises(ValueError, match="xi0: values must be finite"):
        simulate(Plant(robot), BacksteppingController(Dynamics(robot)), Setpoint(XI0_STAB), xi0=xi0, duration=1.0,
                 sample_time=1e-3)
    res = simulate(Plant(robot), BacksteppingController(Dynamics(robot)), Setpoint(XI0_STAB), xi0=XI0_STAB,
                   dxi0=np.full(8, 1e200), duration=1.0, sample_time=1e-3)
    assert res.status == "diverged" and res.samples < 3


class Exploding(Controller):
    """A user controller that returns NaN after 10 samples."""

    def compute(self, t, xi, dxi, ref):
        M, h = self.model.mass_and_bias(xi, dxi)
        return ControlOutput(h if t < 0.01 else np.full(8, np.nan))


def test_a_controller_returning_nan_stops_the_run(robot):
    res = simulate(Plant(robot), Exploding(Dynamics(robot)), Setpoint(XI0_STAB), xi0=XI0_STAB, duration=1.0, sample_time=1e-3)
    assert res.status == "control_failed" and res.samples == 10


@pytest.mark.parametrize("kwargs, field", [({"sample_time": 0.0}, "sample_time"), ({"sample_time": -1e-3}, "sample_time"),
                                           ({"duration": 0.0}, "duration"), ({"substeps": 0}, "substeps"),
                                           ({"integrator": "rk45"}, "integrator.method")])
def test_bad_simulation_arguments_name_the_argument(robot, kwargs, field):
    args = dict(xi0=XI0_STAB, duration=1.0, sample_time=1e-3) | kwargs
    with pytest.raises(ValueError, match=field):
        simulate(Plant(robot), BacksteppingController(Dynamics(robot)), Setpoint(XI0_STAB), **args)


def test_plant_step_convergence_on_a_short_stabilization(robot):
    """Halving the plant step (RK4 substeps) changes the run by far less than the errors measured."""
    runs = []
    for sub in (1, 2, 4):
        runs.append(simulate(Plant(robot, SinusoidalWind()), SuperTwistingController(Dynamics(robot)), Setpoint(XID_STAB),
                             xi0=XI0_STAB, duration=2.0, sample_time=1e-3, substeps=sub))
    d12 = np.max(np.abs(runs[0].xi - runs[1].xi))
    d24 = np.max(np.abs(runs[1].xi - runs[2].xi))
    assert d12 < 1e-6 and d24 < d12


def test_a_wind_that_stops_at_a_sample_time_is_integrated_consistently(robot):
    """Each RK4 stage sees the wind from inside its step: refining the step converges (regression:
    a last stage landing on t_off by rounding used to see the wind off, an O(h) kick)."""
    finals = []
    for sub in (1, 2, 3, 4):
        res = simulate(Plant(robot, SinusoidalWind(t_off=0.05)), BacksteppingController(Dynamics(robot)), Setpoint(XID_STAB),
                       xi0=XI0_STAB, duration=0.2, sample_time=1e-3, substeps=sub)
        finals.append(res.xi[-1])
    for a, b in zip(finals, finals[1:]):
        assert np.max(np.abs(a - b)) < 1e-11


def test_settling_time_of_a_decaying_error_one_that_never_settles_and_one_on_its_reference():
    from tiltquad.analysis.metrics import settling_time

    t = np.linspace(0, 10, 10001)
    error = np.column_stack([np.exp(-t), np.ones_like(t), np.zeros_like(t), 1e-3 * np.sin(t)])
    error[0, 3] = 0.0  # starts on its reference, then moves a little
    st = settling_time(t, error)
    assert abs(st[0] - np.log(50)) < 2e-3  # exp(-t) < 2 % of 1 from t = ln 50 on
    assert np.isinf(st[1])  # outside its band at the end: never settled
    assert np.isnan(st[2]) and np.isnan(st[3])  # no relative band around a zero initial error: not applicable


def test_the_steady_window_opens_after_the_last_switch_of_the_wind_or_the_payload():
    """Issue 23: the limit cycle was measured from 12.5 s, the sample the paper's wind steps off, so its
    peak-to-peak was the step's transient."""
    from tiltquad import scenarios
    from tiltquad.analysis.metrics import steady_start

    assert steady_start(scenarios.load("paper-tracking")) == 13.5  # 22.5 s, wind off at 12.5 s
    assert steady_start(scenarios.load("paper-stabilization")) == 15.0  # 25 s: its last 10 s start later
    assert steady_start(scenarios.load("realistic-tracking")) == 13.5  # Dryden all along; payload at 12.5 s
    short = scenarios.load("paper-tracking").with_changes(duration=12.8, rms_windows=[])
    assert steady_start(short) == 13.5  # past the end: the steady measures are NaN, not the transient's


def test_every_logged_signal_is_copied_from_a_work_array_of_its_width():
    """The signal table names, for each signal, the Work array that holds its value when the compiled
    loop logs a sample (issue 24: declared once); the workspace's factory makes each such array a view
    of the sample's log row at the signal's columns, so the loop logs a sample with one copy."""
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import simulation_arguments
    from tiltquad.sim.loop import prepare_compiled
    from tiltquad.sim.result import LOG_NAMES, log_columns, signal_width
    from tiltquad.sim.signals import SIGNALS
    from tiltquad.sim.workspace import WORK_ARRAYS, Work, new_work

    names = [name for name, _, _ in WORK_ARRAYS]
    assert len(names) == len(set(names)) and Work._fields == (*names, "log_row")
    sources = [SIGNALS[name].source for name in LOG_NAMES]
    assert len(set(sources)) == len(sources) and set(sources) <= set(names)  # one array per signal
    args = simulation_arguments(scenarios.load("realistic-tracking").with_changes(duration=0.01, rms_windows=[]))
    args.pop("meta")
    work = new_work(prepare_compiled(**args).run)
    columns, width = log_columns(4)
    assert work.log_row.shape == (width,)
    for name in LOG_NAMES:
        source = getattr(work, SIGNALS[name].source)
        assert source.shape == (signal_width(name, 4),) and source.dtype == np.float64, name
        assert source.base is work.log_row and source.ctypes.data == work.log_row[columns[name]].ctypes.data, name
    assert work.flags.dtype == np.int64 and work.y.shape == (16 + 4 + 4,)  # lagged rotors and tilts


def test_a_failed_control_names_the_law_s_code_or_the_non_finite_force_on_both_paths(robot):
    """Issue 22: a law's return code 7 was reported as "a non-zero code or a non-finite F_QM"."""
    from tiltquad.control import CompiledController
    from tiltquad.core.kernel import controller_law

    @controller_law
    def failing(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
        for i in range(8):
            f_qm[i] = h[i]
        if t > 0.0095 and params[0] == 0.0:
            return 7
        if t > 0.0095:
            f_qm[2] = np.inf
        return 0

    for backend in ("compiled", "python"):
        for flag, said in ((0.0, "its law returned code 7"), (1.0, "its F_QM is not finite")):
            ctrl = CompiledController(Dynamics(robot), failing, params=[flag])
            r = simulate(Plant(robot, NoWind()), ctrl, Setpoint(XID_STAB), xi0=XI0_STAB, duration=0.05,
                         sample_time=1e-3, backend=backend)
            assert r.status == "control_failed" and said in r.message, (backend, r.message)
            assert r.samples == 10 and "stopped at t = 0.0100 s" in r.message, (backend, r.message)
