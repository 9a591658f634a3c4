import numpy as np
import pytest

from tiltquad.control import BacksteppingController, SuperTwistingController
from tiltquad.model.reference import ReferenceSample

from conftest import XI0_STAB, XID_STAB


def _ref(x1d, dx1d=None, ddx1d=None):
    z = np.zeros(8)
    return ReferenceSample(np.asarray(x1d, float), z if dx1d is None else dx1d, z if ddx1d is None else ddx1d)


@pytest.mark.parametrize("cls", [BacksteppingController, SuperTwistingController])
def test_on_the_reference_the_law_is_the_equivalent_control(dynamics, cls):
    rng = np.random.default_rng(0)
    ctrl = cls(dynamics)
    ctrl.reset(1e-3)
    dxi = rng.normal(size=8)
    ddx = rng.normal(size=8)
    out = ctrl.compute(0.0, XI0_STAB, dxi, _ref(XI0_STAB, dxi, ddx))
    M, h = dynamics.mass_and_bias(XI0_STAB, dxi)
    np.testing.assert_allclose(out.f_qm, M @ ddx + h, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.s, 0)


def test_bc_closed_loop_error_dynamics(dynamics):
    """With F_QM from the BC and the exact model, dS/dt = -e1 - K2 S."""
    ctrl = BacksteppingController(dynamics, k1=8, k2=2)
    ctrl.reset(1e-3)
    xi, dxi = XI0_STAB, np.linspace(-0.5, 0.5, 8)
    ref = _ref(XID_STAB)
    out = ctrl.compute(0.0, xi, dxi, ref)
    acc = dynamics.forward(xi, dxi, out.f_qm)
    e1, e2 = ref.x1d - xi, ref.dx1d - dxi
    s_dot = 8 * e2 + (ref.ddx1d - acc)
    np.testing.assert_allclose(s_dot, -e1 - 2 * out.s, rtol=1e-10, atol=1e-10)


def test_super_twisting_closed_loop_and_integral_update(dynamics):
    ctrl = SuperTwistingController(dynamics, k1=8, rho1=14.5, rho2=100)
    Ts = 1e-3
    ctrl.reset(Ts)
    xi, dxi = XI0_STAB, np.linspace(-0.5, 0.5, 8)
    ref = _ref(XID_STAB)
    out = ctrl.compute(0.0, xi, dxi, ref)
    s = out.s
    acc = dynamics.forward(xi, dxi, out.f_qm)
    s_dot = 8 * (ref.dx1d - dxi) + (ref.ddx1d - acc)
    np.testing.assert_allclose(s_dot, -14.5 * s / np.sqrt(np.linalg.norm(s)), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(ctrl.z, Ts * s / np.linalg.norm(s), rtol=1e-14)
    ctrl.compute(Ts, xi, dxi, ref)
    np.testing.assert_allclose(ctrl.z, 2 * Ts * s / np.linalg.norm(s), rtol=1e-14)
    ctrl.reset(Ts)
    assert np.all(ctrl.z == 0)


@pytest.mark.parametrize("kwargs, field", [({"k1": float("nan")}, "controller.k1"), ({"k1": [1, 2]}, "controller.k1"),
                                           ({"rho1": -1}, "controller.rho1"), ({"rho2": float("inf")}, "controller.rho2")])
def test_bad_gains_name_the_field(dynamics, kwargs, field):
    with pytest.raises(ValueError, match=field):
        SuperTwistingController(dynamics, **kwargs)
