"""The compiled kernels against Pinocchio (the oracle), and the compiled loop against the Python loop."""

import numpy as np
import pytest

from tiltquad.control import BacksteppingController, SlidingModeController, SuperTwistingController
from tiltquad.model.dynamics import Dynamics
from tiltquad.model.chain import manipulator as mp
from tiltquad.model.chain import model as fm
from tiltquad.model.kinematics import Kinematics, LevenbergMarquardtIK
from tiltquad.core.linalg import cholesky_solve_into
from tiltquad.model.multibody import PIN_ORDER as P
from tiltquad.model.reference import HoverHelix, InverseKinematicsReference, Setpoint
from tiltquad.model.robot import Robot
from tiltquad.sim import Plant, simulate
from tiltquad.wind import NoWind, SinusoidalWind

from conftest import XI0_STAB, XID_STAB, random_states

OTHER = Robot(body={"mass": 2.0, "inertia": (0.03, 0.02, 0.04)}, gravity=9.7,
              arm={"base_position": (0.05, -0.02, 0.1), "tool_angle": 1.0,
                   "link1": {"length": 0.3, "mass": 0.3, "inertia": (1e-5, 2e-3, 2e-3), "com_fraction": 0.3},
                   "link2": {"length": 0.25, "mass": 0.2, "inertia": (2e-5, 1e-3, 1e-3)}})


# a mount turned about all three axes (not the default's quarter turns), body com on the origin
_Rm = (np.array([[np.cos(0.3), -np.sin(0.3), 0], [np.sin(0.3), np.cos(0.3), 0], [0, 0, 1]])
       @ np.array([[1, 0, 0], [0, np.cos(1.1), -np.sin(1.1)], [0, np.sin(1.1), np.cos(1.1)]])
       @ np.array([[np.cos(-0.7), 0, np.sin(-0.7)], [0, 1, 0], [-np.sin(-0.7), 0, np.cos(-0.7)]]))
TURNED = Robot(arm={"base_position": (-0.03, 0.04, 0.08), "base_rotation": tuple(map(tuple, _Rm)), "tool_angle": -0.4,
                    "link1": {"length": 0.2, "mass": 0.25, "inertia": (3e-5, 1e-3, 1.02e-3), "com_fraction": 0.6}})


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("robot", [Robot(), OTHER, TURNED], ids=["table-i", "other", "turned-mount"])
def test_compiled_model_matches_pinocchio(robot):
    m = fm.pack(robot)
    par = mp.pack_params(m)
    dyn, kin = Dynamics(robot), Kinematics(robot)
    rng = np.random.default_rng(7)
    for xi, dxi in random_states(rng, 20):
        q, qd = xi[P].copy(), dxi[P].copy()
        M, h = mp.mass_and_bias(par, q, qd)
        assert _rel(M[np.ix_(P, P)], dyn.mass_matrix(xi)) < 1e-10
        assert _rel(h[P], dyn.bias(xi, dxi)) < 1e-10
        tau = rng.normal(size=8)
        acc = mp.forward_dynamics(par, q, qd, tau[P].copy())
        assert _rel(acc[P], dyn.forward(xi, dxi, tau)) < 1e-10
        xe, J, dJ = fm.tool_jacobian(m.jtype, m.axis, m.R_pl, m.t_pl, m.R_tool, m.t_tool, q, qd, True)
        J0, dJ0 = kin.jacobian_and_rate(xi, dxi)
        assert _rel(xe, kin.tool_coordinates(xi)) < 1e-10 and _rel(mp.tool_coordinates(par, q), xe) < 1e-12
        assert _rel(J[:, P], J0) < 1e-10 and _rel(dJ[:, P], dJ0) < 1e-10
        # the Cholesky solve of the chain kernels (the IK's) against numpy
        x = np.zeros(8)
        cholesky_solve_into(M, tau, np.zeros((8, 8)), np.zeros(8), x)
        assert _rel(x, np.linalg.solve(M, tau)) < 1e-10


def test_specialised_kernels_refuse_a_chain_of_another_structure():
    m = fm.pack(Robot())
    mp.pack_params(m)
    moved = m._replace(t_pl=m.t_pl.copy())
    moved.t_pl[4] = [0.0, 0.0, 0.1]  # the theta joint off the body origin
    heavy = m._replace(mass=m.mass.copy())
    heavy.mass[2] = 0.5              # a massive body on a base joint
    for chain in (moved, heavy):
        with pytest.raises(ValueError, match="chain: not the aerial manipulator's structure"):
            mp.pack_params(chain)


def _pair(robot, ctrl_cls, wind, reference, xi0, duration, **kw):
    runs = {}
    for backend in ("compiled", "python"):
        runs[backend] = simulate(Plant(robot, wind), ctrl_cls(Dynamics(robot)), reference, xi0=xi0, duration=duration,
                                 sample_time=1e-3, backend=backend, **kw)
    return runs["compiled"], runs["python"]


@pytest.mark.parametrize("ctrl_cls", [BacksteppingController, SuperTwistingController])
def test_compiled_and_python_runs_agree(ctrl_cls):
    fast, slow = _pair(Robot(), ctrl_cls, SinusoidalWind(), Setpoint(XID_STAB), XI0_STAB, 3.0)
    assert fast.meta["backend"] == "compiled" and slow.meta["backend"] == "python"
    assert fast.status == slow.status == "ok" and fast.samples == slow.samples == 3001
    np.testing.assert_allclose(fast.xi, slow.xi, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.xi_e, slow.xi_e, rtol=0, atol=1e-9)
    # Near S = 0 the sampled super-twisting law has a gain rho1/sqrt(||S||) that amplifies the
    # paths' different rounding (Pinocchio's ABA against our composite inertias + Schur solve): the coordinates
    # still agree to 1e-9, the rates and inputs to about 1e-7 (measured 4e-8 and 5e-7 relative).
    np.testing.assert_allclose(fast.dxi, slow.dxi, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fast.w, slow.w, rtol=2e-6)
    for name in ("x1d", "dx1d", "ddx1d", "wind", "t"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))


@pytest.mark.parametrize("layer", [0.0, 0.5])
def test_sliding_mode_runs_on_the_compiled_path_like_on_the_python_path(layer):
    smc = lambda model: SlidingModeController(model, k1=8.0, k=5.0, boundary_layer=layer)  # noqa: E731
    fast, slow = _pair(Robot(), smc, SinusoidalWind(), Setpoint(XID_STAB), XI0_STAB, 2.0)
    assert fast.meta["backend"] == "compiled" and fast.status == slow.status == "ok"
    if layer > 0:
        np.testing.assert_allclose(fast.xi, slow.xi, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.f_qm, slow.f_qm, rtol=0, atol=1e-7 * np.abs(slow.f_qm).max())
    else:
        # The sign law switches on S's sign: where S sits at rounding level the two paths may switch
        # differently in a sample, a kick of K Ts; the coordinates still agree closely.
        np.testing.assert_allclose(fast.xi, slow.xi, rtol=0, atol=1e-6)
        assert np.mean(np.sign(fast.s) == np.sign(slow.s)) > 0.99


def test_compiled_and_python_agree_with_other_parameters_and_integrators():
    for method, sub in (("rk2", 2), ("euler", 3)):
        fast, slow = _pair(OTHER, BacksteppingController, NoWind(), Setpoint(XID_STAB), XI0_STAB, 1.0,
                           integrator=method, substeps=sub)
        np.testing.assert_allclose(fast.xi, slow.xi, rtol=0, atol=1e-9)


def test_compiled_and_python_stop_the_same_way():
    target = XI0_STAB.copy()
    target[4] = 2.0
    fast, slow = _pair(Robot(), BacksteppingController, NoWind(), Setpoint(target), XI0_STAB, 5.0)
    assert fast.status == slow.status == "singularity"
    assert fast.samples == slow.samples and fast.message == slow.message
    # a state that overflows in the first step: both stop it as diverged at the same sample
    fast, slow = _pair(Robot(), BacksteppingController, NoWind(), Setpoint(XI0_STAB), XI0_STAB, 1.0,
                       dxi0=np.full(8, 1e200))
    assert fast.status == slow.status == "diverged" and fast.message == slow.message
    assert fast.samples == slow.samples


def test_compiled_ik_matches_python_ik():
    kin = Kinematics(Robot())
    ref = InverseKinematicsReference(HoverHelix(), LevenbergMarquardtIK(kin))
    t = 2.4 + np.arange(300) * 1e-3  # across the start of the helix
    xi0 = np.array([0.7, 0, -8.7, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    fast, slow = ref.tabulate(t, xi0, backend="compiled"), ref.tabulate(t, xi0, backend="python")
    assert fast.complete and slow.complete
    np.testing.assert_array_equal(fast.iterations, slow.iterations)
    for name in ("x1d", "dx1d", "ddx1d"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-11)


def test_compiled_ik_stops_like_python_ik():
    kin = Kinematics(Robot())
    xi0 = np.array([0.7, 0, -8.7, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    t = np.arange(100) * 1e-3
    for helix, solver in ((HoverHelix(attitude_amplitude=(0.0, 1.7, 0.0), t_start=0.0, attitude_rate=50.0), LevenbergMarquardtIK(kin)),
                          (HoverHelix(t_start=0.0, angular_rate=40.0), LevenbergMarquardtIK(kin, max_iterations=20))):
        ref = InverseKinematicsReference(helix, solver)
        fast, slow = ref.tabulate(t, xi0, backend="compiled"), ref.tabulate(t, xi0, backend="python")
        assert fast.valid == slow.valid < 100 and fast.message == slow.message


def test_user_code_runs_on_the_stepped_path():
    from tiltquad.control import ControlOutput, Controller

    class Hold(Controller):
        def compute(self, t, xi, dxi, ref):
            M, h = self.model.mass_and_bias(xi, dxi)
            return ControlOutput(h)

    robot = Robot()
    res = simulate(Plant(robot), Hold(Dynamics(robot)), Setpoint(XI0_STAB), xi0=XI0_STAB, duration=0.1, sample_time=1e-3)
    assert res.ok and res.meta["backend"] == "stepped"  # a Python law on the compiled plant
    with pytest.raises(ValueError, match="backend"):
        simulate(Plant(robot), Hold(Dynamics(robot)), Setpoint(XI0_STAB), xi0=XI0_STAB, duration=0.1, sample_time=1e-3,
                 backend="compiled")
