"""Each law is written once: the Python classes and the compiled loop call the same kernel.

For every registered controller, wind and allocation, and for the actuator model, the sensor,
the wrench maps and the integrator stages, the Python-facing object's output equals the
kernel's own output bit for bit, and the record the compiled loop runs holds that same kernel.
"""

import numpy as np
import pytest

from tiltquad.actuation import ALLOCATIONS, Actuation, ActuatorModel, CompiledAllocation
from tiltquad.actuation.actuators import delivered_into, delivered_torque_into, lag_derivative_into, limit_into
from tiltquad.control import CONTROLLERS, CompiledController, Controller
from tiltquad.model.dynamics import Dynamics, body_wrench, body_wrench_into, generalized_force, generalized_force_into
from tiltquad.core.errors import ConfigError
from tiltquad.core.kernel import CONTROLLER_SIGNATURE, WIND_SIGNATURE, controller_law, first_class
from tiltquad.model.reference import ReferenceSample, Setpoint
from tiltquad.model.robot import Actuators, Robot
from tiltquad.core.rotations import body_rate_inverse, euler_matrix
from tiltquad.model.sensing import Sensor, measure_into
from tiltquad.sim import Plant, simulate
from tiltquad.core.butcher import step_expression
from tiltquad.sim.integrators import TABLEAUS, combine_into, rk_step, stage_input_into, stage_time
from tiltquad.wind import WINDS, CompiledWind

from conftest import XI0_STAB, XID_STAB, random_states

BUILT_IN_CONTROLLERS = [name for name in CONTROLLERS.names() if name != "compiled"
                        and issubclass(CONTROLLERS[name], CompiledController)]  # (the NMPC is a Python law)


def _same_kernel(wap, law, signature):
    """Whether a first-class function record holds exactly ``law``'s compiled code."""
    return wap.cres is law.overloads[signature.args]


@pytest.mark.parametrize("kind", BUILT_IN_CONTROLLERS)
def test_each_built_in_controller_is_its_kernel(kind):
    robot = Robot()
    model = Dynamics(robot)
    ctrl = CONTROLLERS.build(CONTROLLERS[kind].Config(), model=model)
    assert isinstance(ctrl, CompiledController) and _same_kernel(ctrl.pack().law, type(ctrl).law, CONTROLLER_SIGNATURE)
    ctrl.reset(1e-3)
    rng = np.random.default_rng(3)
    state = ctrl.state.copy()
    for xi, dxi in random_states(rng, 5):
        ref = ReferenceSample(xi + rng.normal(0, 0.1, 8), rng.normal(size=8), rng.normal(size=8))
        out = ctrl.compute(0.1, xi, dxi, ref)
        M, h = model.mass_and_bias(xi, dxi)
        f, s = np.empty(8), np.full(8, np.nan)
        assert type(ctrl).law(0.1, 1e-3, xi, dxi, ref.x1d, ref.dx1d, ref.ddx1d, np.ascontiguousarray(M), h,
                              np.zeros(8), np.zeros(8), ctrl.params, state, f, s) == 0
        assert np.array_equal(out.f_qm, f) and np.array_equal(out.s, s, equal_nan=True)
        assert np.array_equal(ctrl.state, state)  # the class's state moved exactly as the kernel's


@pytest.mark.parametrize("kind", WINDS.names())
def test_each_built_in_wind_is_its_kernel(kind, tmp_path):
    if kind == "csv":
        path = tmp_path / "w.csv"
        path.write_text("t,fx,fy,fz\n0,0,0,0\n1,1,2,3\n2,-1,0,1\n")
        config = WINDS[kind].Config(file=str(path))
    else:
        config = WINDS[kind].Config()
    wind = WINDS.build(config)
    wind.reset(np.random.default_rng(1))
    pack = wind.pack(3.0)
    assert isinstance(wind, CompiledWind) and _same_kernel(pack.law, type(wind).law, WIND_SIGNATURE)
    rng = np.random.default_rng(2)
    for t in np.linspace(0.0, 2.9, 23):
        xi, dxi = rng.normal(size=8), rng.normal(size=8)
        out = np.zeros(3)
        type(wind).law(t, xi, dxi, pack.params, pack.data, out)
        assert np.array_equal(wind.force(t, xi, dxi), out)


@pytest.mark.parametrize("kind", ALLOCATIONS.names())
def test_each_compiled_allocation_is_its_kernel(kind):
    robot = Robot(actuators=Actuators(w_max=700.0, alpha_min=-0.6, alpha_max=0.6))
    alloc = ALLOCATIONS.build(ALLOCATIONS[kind].Config(), actuation=Actuation(robot.rotors), actuators=robot.actuators)
    if not isinstance(alloc, CompiledAllocation):
        pytest.skip(f"{kind} is an allocation in Python, not a kernel (a solver call per sample)")
    rng = np.random.default_rng(4)
    for _ in range(20):
        F = np.concatenate([rng.normal(0, 5, 3) + [0, 0, -18], rng.normal(0, 0.5, 3)])
        w, a = np.empty(4), np.empty(4)
        alloc.law(F, np.full(4, np.nan), np.full(4, np.nan), alloc.params, alloc.data, w, a)
        w2, a2 = alloc.allocate(F)
        assert np.array_equal(w, w2) and np.array_equal(a, a2)


def test_actuator_model_sensor_and_wrench_maps_are_their_kernels():
    acts = ActuatorModel(Actuators(w_max=700.0, motor_time_constant=0.02, alpha_min=-0.6, alpha_max=0.6,
                                   tilt_rate_max=3.0, servo_time_constant=0.03, torque_max=(1.0, 0.5),
                                   joint_time_constant=0.04), 4)
    rng = np.random.default_rng(5)
    w, a, tau = rng.uniform(0, 900, 4), rng.uniform(-1, 1, 4), rng.normal(0, 1, 2)
    wl, al, tl = np.empty(4), np.empty(4), np.empty(2)
    limit_into(acts.limits, w, a, tau, wl, al, tl)
    assert all(np.array_equal(x, y) for x, y in zip(acts.limit(w, a, tau), (wl, al, tl)))
    state = rng.uniform(0, 1, 10)
    wd, ad, td = np.empty(4), np.empty(4), np.empty(2)
    delivered_into(acts.limits, state, 0, wl, al, wd, ad)
    assert all(np.array_equal(x, y) for x, y in zip(acts.outputs(state, wl, al), (wd, ad)))
    delivered_torque_into(acts.limits, state, 0, 4, tl, td)
    assert np.array_equal(acts.torque(state, tl), td) and np.array_equal(td, state[8:])
    d = np.empty(10)
    lag_derivative_into(acts.limits, state, 0, wl, al, tl, d, 0)
    assert np.array_equal(acts.derivative(state, wl, al, tl), d)
    # the sensor: the Python class and the kernel, on the same draws
    sensor = Sensor(noise_xi=0.01, noise_dxi=0.1, delay=2)
    sensor.reset(np.random.default_rng(6))
    draws = np.random.default_rng(6).standard_normal((5, 16))
    ring = np.zeros((3, 16))
    for k in range(5):
        xi, dxi = rng.normal(size=8), rng.normal(size=8)
        xm, dxm = np.empty(8), np.empty(8)
        measure_into(ring, k, 2, xi, dxi, 0.01 * draws[:, :8], 0.1 * draws[:, 8:], k, xm, dxm)
        got = sensor.measure(xi, dxi)
        assert np.array_equal(got[0], xm) and np.array_equal(got[1], dxm)
    # the generalized-force maps
    for xi, _ in random_states(rng, 5):
        wrench, tl = rng.normal(size=6), rng.normal(size=2)
        out = np.empty(8)
        generalized_force_into(euler_matrix(xi[3], xi[4], xi[5]), (-np.sin(xi[5]), np.cos(xi[5]), 0.0), wrench, tl, out)
        assert np.array_equal(generalized_force(xi, wrench, tl), out)
        f = rng.normal(size=8)
        wb, tb = np.empty(6), np.empty(2)
        body_wrench_into(euler_matrix(xi[3], xi[4], xi[5]), body_rate_inverse(xi[3], xi[4]), f, wb, tb)
        got = body_wrench(xi, f)
        assert np.array_equal(got[0], wb) and np.array_equal(got[1], tb)


@pytest.mark.parametrize("method", sorted(TABLEAUS))
def test_the_python_stepper_is_the_tableau_kernels(method):
    tab = TABLEAUS[method]
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    f = lambda t, y: A @ y + np.array([np.sin(t), 0.0])  # noqa: E731
    y0, t0, h = np.array([1.0, -0.5]), 0.3, 0.01
    k = np.zeros((len(tab.b), 2))
    tmp = np.empty(2)
    for i in range(len(tab.b)):
        if i == 0:
            tmp[:] = y0
        else:
            stage_input_into(tab.a, tab.a_den, i, y0, k, h, tmp)
        k[i] = f(stage_time(t0, h, tab.c[i], 0.0), tmp)
    y = y0.copy()
    combine_into(tab.b, tab.b_den, y, k, h)
    assert np.array_equal(rk_step(f, t0, y0, h, tab), y)
    # the NMPC's step on expressions (core.butcher.step_expression), on arrays: the same step, bit for bit
    assert np.array_equal(step_expression(lambda s, v: f(t0 + s, v), y0, h, tab), y)


def test_the_nmpc_prediction_step_is_the_simulators_rk4_on_casadi_expressions():
    ca = pytest.importorskip("casadi")
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    x = ca.SX.sym("x", 2)
    step = ca.Function("step", [x], [step_expression(lambda s, v: ca.mtimes(A, v) + ca.vertcat(ca.sin(s), 0.0), x,
                                                     0.01, TABLEAUS["rk4"])])
    y0 = np.array([1.0, -0.5])
    want = rk_step(lambda t, y: A @ y + np.array([np.sin(t), 0.0]), 0.0, y0, 0.01, TABLEAUS["rk4"])
    np.testing.assert_allclose(np.array(step(y0)).ravel(), want, rtol=0, atol=1e-15)


def test_registries_refuse_unknown_kinds_and_build_the_schema():
    for registry in (CONTROLLERS, WINDS, ALLOCATIONS):
        with pytest.raises(ConfigError, match="unknown"):
            registry["no-such-kind"]
        for name in registry.names():
            assert registry.name_of(registry[name].Config) == name


@controller_law
def _fails_after_a_while(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
    state[0] += 1.0
    return 1 if state[0] > params[0] else 0


def test_the_compiled_loop_runs_the_law_it_is_given():
    robot = Robot()
    for backend in ("compiled", "python"):
        ctrl = CompiledController(Dynamics(robot), law=_fails_after_a_while, params=[40.0], state=[0.0])
        res = simulate(Plant(robot), ctrl, Setpoint(XI0_STAB), xi0=XI0_STAB, duration=0.1, sample_time=1e-3,
                       backend=backend)
        assert res.meta["backend"] == backend
        assert res.status == "control_failed" and res.samples == 40 and ctrl.state[0] == 41.0


def test_a_law_without_the_signature_is_refused_at_once():
    from numba import njit

    @njit
    def untyped(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
        return 0

    with pytest.raises(TypeError, match="controller_law"):
        CompiledController(Dynamics(Robot()), law=untyped)
    with pytest.raises(TypeError, match="controller_law"):
        first_class(lambda: 0, CONTROLLER_SIGNATURE)


def test_a_python_subclass_overriding_compute_runs_its_python_compute_on_the_stepped_path():
    class Tweaked(type(CONTROLLERS.build(CONTROLLERS["bc"].Config(), model=Dynamics(Robot())))):
        reads = ()  # (its compute takes no achieved)

        def compute(self, t, xi, dxi, ref):
            return super().compute(t, xi, dxi, ref)

    robot = Robot()
    res = simulate(Plant(robot), Tweaked(Dynamics(robot)), Setpoint(XID_STAB), xi0=XI0_STAB, duration=0.02,
                   sample_time=1e-3)
    assert res.ok and res.meta["backend"] == "stepped" and issubclass(Tweaked, Controller)


def test_shipped_laws_compile_at_their_first_use_not_on_import_and_then_are_eager_ones():
    """Importing the loop compiles no law (a refused command's process compiled all 12: 27 s cold); the
    first use makes the law with its one signature, which refuses another argument type as an eager
    law does, pickles by name, and is what first_class hands the loop."""
    import pickle
    import subprocess
    import sys

    from tiltquad.control.backstepping import bc_law
    from tiltquad.core.kernel import ShippedLaw

    probe = ("import tiltquad.sim, tiltquad.benchmark, tiltquad.envs\n"
             "from tiltquad.core.kernel import ShippedLaw\n"
             "print(len(ShippedLaw._made), sum(law._dispatcher is not None for law in ShippedLaw._made))\n")
    made, compiled = map(int, subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                                             check=True).stdout.split())
    assert made >= 12 and compiled == 0
    assert isinstance(bc_law, ShippedLaw) and bc_law.__name__ == "bc_law" and bc_law.py_func.__module__.startswith("tiltquad.")
    assert list(bc_law.signatures) == [CONTROLLER_SIGNATURE.args]
    ints = (np.zeros(8, dtype=np.int64),) * 5  # integer arrays: no overload, and none is compiled for them
    with pytest.raises(TypeError):
        bc_law(0.0, 1e-3, *ints, np.eye(8), *(np.zeros(8),) * 7)
    assert list(bc_law.signatures) == [CONTROLLER_SIGNATURE.args]
    assert pickle.loads(pickle.dumps(bc_law)) is bc_law
    assert _same_kernel(first_class(bc_law, CONTROLLER_SIGNATURE), bc_law, CONTROLLER_SIGNATURE)
