"""A controller in Python on the compiled plant (the stepped path), a law's period and its output kind.

The stepped path is held to the Python loop (Pinocchio's plant, the oracle); a law's period to the same
law on a coarser loop; a law that commands the actuators to the same law through the loop's allocation.
"""

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.actuation import PseudoInverse
from tiltquad.scenarios.assemble import run_scenario, simulation_arguments
from tiltquad.control import ActuatorCommand, ControlOutput, Controller, Output
from tiltquad.model.dynamics import Dynamics, body_wrench
from tiltquad.sim import simulate

class PD(Controller):
    """Computed-torque PD (natural frequency 4 rad/s, critically damped) on the controller's model."""

    def compute(self, t, xi, dxi, ref):
        M, h = self.model.mass_and_bias(xi, dxi)
        return ControlOutput(M @ (ref.ddx1d + 8.0 * (ref.dx1d - dxi) + 16.0 * (ref.x1d - xi)) + h, s=dxi.copy())


class DirectPD(PD):
    """The same law, allocated by itself with the pseudo-inverse: it commands the actuators."""

    output = Output.ACTUATORS

    def __init__(self, model, actuation):
        super().__init__(model)
        self.allocation = PseudoInverse(actuation)

    def compute(self, t, xi, dxi, ref):
        out = super().compute(t, xi, dxi, ref)
        wrench, tau = body_wrench(xi, out.f_qm)
        w, alpha = self.allocation.allocate(wrench)
        return ActuatorCommand(w, alpha, tau, s=out.s)


def _scenario(name="realistic-stabilization", duration=1.5, **changes):
    return scenarios.load(name).with_changes(duration=duration, **changes)


def _both(scenario, make):
    """The same controller's run on the Python loop and on the stepped path."""
    return [run_scenario(scenario, controller=make(Dynamics(scenario.robot)), backend=b) for b in ("python", "stepped")]


def _close(a, b, names=("xi", "dxi", "f_qm", "w", "alpha", "w_act", "alpha_act", "tau", "xi_meas", "f_qm_achieved",
                        "s", "wind")):
    assert a.status == b.status and len(a.t) == len(b.t)
    for name in names:
        x, y = a.signals[name], b.signals[name]
        scale = max(1.0, float(np.nanmax(np.abs(x))))
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-9 * scale, err_msg=name)


def test_a_python_controller_on_the_compiled_plant_flies_as_on_the_python_loop():
    # lagged and limited actuators, Dryden wind, a payload picked up, noisy delayed sensing: every piece
    # of the loop the stepped path leaves to the compiled code
    sc = _scenario(sensing={"noise_xi": [1e-3] * 8, "noise_dxi": [1e-2] * 8, "delay": 2}, seed=4)
    py, st = _both(sc, PD)
    assert st.meta["backend"] == "stepped" and py.meta["backend"] == "python"
    _close(py, st)
    np.testing.assert_array_equal(st.signals["control_updated"], 1.0)


class Touchy(PD):
    """The PD, told the contact the force loop balances (it adds it back: a law's own use of the input)."""

    reads = ("achieved", "contact")

    def compute(self, t, xi, dxi, ref, achieved=None, contact=None):
        out = super().compute(t, xi, dxi, ref)
        return ControlOutput(out.f_qm + 0.5 * contact, s=out.s)


def test_a_python_law_inside_a_force_loop_is_called_back_from_the_compiled_loop_as_the_python_loop_calls_it():
    # the push against the wall (the tool touches at about 3.2 s): the force loop shapes the reference and
    # adds its push around the law in the compiled sample; noisy force sensing; the law reads the contact
    push = scenarios.load("contact-push").with_changes(duration=3.6, sensing={"noise_force": 0.05}, seed=5)
    assert run_scenario(_scenario(duration=0.05), controller=PD(Dynamics(_scenario().robot))).meta["backend"] == \
        "stepped"
    py, st = _both(push, Touchy)
    assert st.meta["backend"] == "stepped" and py.meta["backend"] == "python" and py.ok
    assert np.abs(py.f_contact).max() > 1.0  # it touched
    _close(py, st, names=("xi", "dxi", "f_qm", "f_qm_push", "f_contact", "f_contact_meas", "w", "alpha", "s",
                          "f_qm_achieved"))


def test_a_python_law_that_fails_inside_a_force_loop_stops_as_on_the_other_paths():
    class Fails(PD):
        def compute(self, t, xi, dxi, ref):
            if t >= 0.2:
                raise RuntimeError("lost")
            return super().compute(t, xi, dxi, ref)

    push = scenarios.load("contact-push").with_changes(duration=0.5)
    py, st = _both(push, Fails)
    assert st.status == py.status == "control_failed" and len(st.t) == len(py.t)
    assert "its law raised RuntimeError: lost at " in st.message and st.message == py.message


def test_a_law_that_commands_the_actuators_flies_as_the_same_law_through_the_allocation():
    sc = _scenario("paper-stabilization", duration=2.0)
    force = run_scenario(sc, controller=PD(Dynamics(sc.robot)), backend="stepped")
    for backend in ("stepped", "python"):
        args = simulation_arguments(sc)
        direct = simulate(**{**args, "controller": DirectPD(Dynamics(sc.robot), args["plant"].actuation)},
                          backend=backend)
        assert direct.ok and direct.meta["backend"] == backend
        _close(force, direct, names=("xi", "dxi", "w", "alpha", "w_act", "s"))
        assert np.isnan(direct.f_qm).all() and np.isnan(direct.f_q).all()  # no F_QM: nothing allocated
    assert np.abs(force.e1[-1, :3]).max() < 0.05  # (and the law flies: within 5 cm after 2 s)


def test_a_law_at_a_period_holds_its_output_and_flies_as_on_a_loop_at_that_period():
    # commands held over m samples of T_s on the plant are the same plant steps as one sample of m T_s with m
    # substeps (ideal actuators, no wind): the two runs meet at every m-th sample
    m, Ts = 5, 1e-3
    base = _scenario("paper-stabilization", duration=1.0, wind={"kind": "none"})

    class Slow(DirectPD):
        period = m * Ts

    fine = simulate(**{**(args := simulation_arguments(base)),
                       "controller": Slow(Dynamics(base.robot), args["plant"].actuation)})
    coarse_sc = base.with_changes(sample_time=m * Ts, integrator={"method": "rk4", "substeps": m})
    coarse = simulate(**{**(args := simulation_arguments(coarse_sc)),
                         "controller": DirectPD(Dynamics(base.robot), args["plant"].actuation)})
    assert fine.meta["backend"] == "stepped" and fine.ok and coarse.ok
    np.testing.assert_array_equal(fine.signals["control_updated"][:, 0], (np.arange(len(fine.t)) % m == 0) * 1.0)
    np.testing.assert_allclose(fine.xi[::m], coarse.xi, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fine.w[::m], coarse.w)  # the same commands, from the same measurements
    held = fine.w.reshape(-1, m, fine.w.shape[1]) if len(fine.t) % m == 0 else fine.w[:len(fine.t) // m * m].reshape(
        -1, m, fine.w.shape[1])
    assert np.all(held == held[:, :1])  # held between updates


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_compiled_law_with_a_period_runs_every_m_samples_on_both_loops(backend):
    sc = _scenario("paper-stabilization", duration=0.5, controller={"kind": "bc", "period": 0.004})
    res = run_scenario(sc, backend=backend)
    flags = res.signals["control_updated"][:, 0]
    np.testing.assert_array_equal(flags, (np.arange(len(res.t)) % 4 == 0) * 1.0)
    blocks = res.f_qm[:len(res.t) // 4 * 4].reshape(-1, 4, 8)
    assert np.all(blocks == blocks[:, :1]) and not np.all(blocks[1:, 0] == blocks[:-1, 0])
    other = run_scenario(sc, backend="python" if backend == "compiled" else "compiled")
    np.testing.assert_allclose(other.xi, res.xi, rtol=0, atol=1e-9)


def test_a_period_that_is_not_a_whole_number_of_samples_is_refused_before_the_run():
    from tiltquad.core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"controller\.period: 0\.0025 s is not a whole multiple"):
        _scenario("paper-stabilization").with_changes(controller={"kind": "bc", "period": 0.0025})

    class Odd(PD):
        period = 0.0015

    sc = _scenario("paper-stabilization", duration=0.1)
    with pytest.raises(ValueError, match=r"controller\.period"):
        run_scenario(sc, controller=Odd(Dynamics(sc.robot)))


def test_what_a_law_reads_is_declared_and_handed_over():
    with pytest.raises(TypeError, match="reads: unknown input 'wrench'"):
        type("Bad", (PD,), {"reads": ("wrench",)})
    with pytest.raises(TypeError, match=r"declare it in reads \(reads = \('achieved',\)\)"):
        type("Old", (Controller,), {"compute": lambda self, t, xi, dxi, ref, achieved=None: None})
    with pytest.raises(TypeError, match=r"compute takes 'contact': declare it in reads"):
        type("Blind", (Controller,), {"compute": lambda self, t, xi, dxi, ref, contact=None: None})
    with pytest.raises(TypeError, match=r"compute takes no 'contact', which the class reads"):
        type("Deaf", (Controller,), {"reads": ("contact",), "compute": lambda self, t, xi, dxi, ref: None})

    seen = []

    class Reads(PD):
        reads = ("achieved", "f_contact")

        def update(self, u):  # (a law that reads the record itself: its compute takes no keyword)
            seen.append((u.achieved, u.f_contact))
            return self.compute(u.t, u.xi, u.dxi, u.ref)

    sc = scenarios.load("contact-push").with_changes(duration=0.3, force_control={"kind": "none"})
    for backend in ("stepped", "python"):
        seen.clear()
        res = run_scenario(sc, controller=Reads(Dynamics(sc.robot)), backend=backend)
        assert seen[0][0] is None  # nothing achieved before the first sample
        np.testing.assert_array_equal(np.array([a for a, _ in seen[1:]]), res.f_qm_achieved[:-1])
        np.testing.assert_array_equal(np.array([f for _, f in seen]), res.f_contact_meas)
    # a law that declares nothing is handed nothing
    plain = []

    class Plain(PD):
        def update(self, u):
            plain.append((u.achieved, u.f_contact))
            return super().update(u)

    run_scenario(sc.with_changes(duration=0.01), controller=Plain(Dynamics(sc.robot)))
    assert all(a is None and f is None for a, f in plain)


@pytest.mark.parametrize("backend", ["stepped", "python"])
@pytest.mark.parametrize("bad, says", [
    (lambda: ControlOutput(np.zeros(7)), r"F_QM has shape \(7,\), not \(8,\)"),
    (lambda: ControlOutput(np.full(8, np.nan)), "F_QM is not finite"),
    (lambda: ActuatorCommand(np.zeros(4), np.zeros(4), np.zeros(2)), "returned ActuatorCommand, where a law of "
                                                                      "output force returns ControlOutput"),
])
def test_an_output_the_loop_cannot_take_stops_the_run_as_control_failed(backend, bad, says):
    class Broken(PD):
        def compute(self, t, xi, dxi, ref):
            return bad() if t >= 0.01 else super().compute(t, xi, dxi, ref)

    sc = _scenario("paper-stabilization", duration=0.05)
    res = run_scenario(sc, controller=Broken(Dynamics(sc.robot)), backend=backend)
    assert str(res.status) == "control_failed" and len(res.t) == 10
    assert pytest.approx(res.t[-1]) == 0.009
    assert __import__("re").search(says, res.message), res.message


def test_a_law_that_commands_the_actuators_cannot_run_inside_a_force_loop():
    sc = scenarios.load("contact-push").with_changes(duration=0.05)
    args = simulation_arguments(sc)
    with pytest.raises(ValueError, match="force_control: a controller that commands the actuators directly"):
        simulate(**{**args, "controller": DirectPD(Dynamics(sc.robot), args["plant"].actuation)})


def test_a_built_in_law_with_python_of_its_own_leaves_the_compiled_loop():
    from tiltquad.control import BacksteppingController

    calls = []

    class Tweak(BacksteppingController):
        def update(self, u):
            calls.append(u.t)
            out = super().update(u)
            return ControlOutput(0.5 * out.f_qm, out.s)

    sc = _scenario("paper-stabilization", duration=0.05)
    res = run_scenario(sc, controller=Tweak(Dynamics(sc.robot)))
    assert res.meta["backend"] == "stepped" and len(calls) == len(res.t)
    plain = run_scenario(sc.with_changes(controller={"kind": "bc"}))
    np.testing.assert_allclose(res.f_qm[0], 0.5 * plain.f_qm[0], rtol=1e-9)  # (then the runs part)


@pytest.mark.parametrize("backend", ["stepped", "python"])
@pytest.mark.parametrize("bad, says", [
    (lambda f: ControlOutput(f.astype(complex)), r"F_QM is not real numbers \(dtype complex128\)"),
    (lambda f: ControlOutput(np.array(["1"] * 8)), r"F_QM is not real numbers"),
    (lambda f: ControlOutput(f, s=np.zeros(3)), r"its s has shape \(3,\), not \(8,\)"),
])
def test_an_output_of_the_wrong_kind_of_numbers_is_refused_alike_on_both_paths(backend, bad, says):
    class Odd(PD):
        def compute(self, t, xi, dxi, ref):
            out = super().compute(t, xi, dxi, ref)
            return bad(out.f_qm) if t >= 0.01 else out

    sc = _scenario("paper-stabilization", duration=0.05)
    res = run_scenario(sc, controller=Odd(Dynamics(sc.robot)), backend=backend)
    assert str(res.status) == "control_failed" and len(res.t) == 10
    assert __import__("re").search(says, res.message), res.message


@pytest.mark.parametrize("backend", ["stepped", "python"])
def test_a_law_that_raises_stops_the_run_with_its_samples_and_the_exception_named(backend):
    class Raises(PD):
        def compute(self, t, xi, dxi, ref):
            if t >= 0.02:
                return 1 / 0
            return super().compute(t, xi, dxi, ref)

    sc = _scenario("paper-stabilization", duration=0.05)
    res = run_scenario(sc, controller=Raises(Dynamics(sc.robot)), backend=backend)
    assert str(res.status) == "control_failed" and len(res.t) == 20
    assert "its law raised ZeroDivisionError: division by zero at " in res.message and "test_stepped.py" in res.message


def test_what_a_class_declares_is_checked_at_its_class_statement():
    with pytest.raises(TypeError, match=r"reads: a tuple of input names"):
        type("Bare", (PD,), {"reads": "f_contact"})
    with pytest.raises(TypeError, match=r"output: 'banana' is not one of 'force', 'actuators'"):
        type("Banana", (PD,), {"output": "banana"})
    with pytest.raises(TypeError, match=r"'f_contact' is handed to update\(u\) as u.f_contact, not to compute"):
        type("Kw", (PD,), {"reads": ("f_contact",)})
    assert type("Star", (Controller,), {"reads": ("achieved",), "compute": lambda self, t, xi, dxi, ref, **kw: None})
    assert type("Named", (PD,), {"output": "actuators"}).output is Output.ACTUATORS


def test_odd_periods_are_refused_in_one_line_and_a_float32_one_is_taken():
    from tiltquad.control.base import samples_per_update
    from tiltquad.core.errors import ConfigError

    for bad, says in ((True, "got the boolean true|need a number"), (1e308, "more than 2\\^40 samples"),
                      (1e20, "more than 2\\^40 samples")):
        with pytest.raises((ConfigError, ValueError), match=says):
            _scenario("paper-stabilization").with_changes(controller={"kind": "bc", "period": bad})
    assert samples_per_update(np.float32(0.003), 1e-3) == 3
    assert _scenario("paper-stabilization").with_changes(controller={"kind": "bc", "period": "3/1000"}) \
        .controller.period == pytest.approx(0.003)
    assert samples_per_update(0.0100000001, 1e-3) == 10  # (1e-8 off: rounding, not another period)
    with pytest.raises(ValueError, match=r"0\.01001 s is not a whole multiple"):  # the digits as given
        samples_per_update(0.01001, 1e-3)


def test_a_compiled_law_at_a_period_is_given_that_period_as_its_sample_time():
    # the BSTSMC integrates its own state: at a 5 ms period on a 1 ms loop it must fly as at a 5 ms loop
    fine = run_scenario(_scenario("paper-stabilization", duration=2.0, wind={"kind": "none"},
                                  controller={"kind": "bstsmc", "period": 0.005}))
    coarse = run_scenario(_scenario("paper-stabilization", duration=2.0, wind={"kind": "none"}, sample_time=0.005,
                                    integrator={"method": "rk4", "substeps": 5}, controller={"kind": "bstsmc"}))
    assert fine.ok and coarse.ok
    np.testing.assert_allclose(fine.xi[::5, :3], coarse.xi[:, :3], rtol=0, atol=0.01)


def test_a_law_that_discretises_itself_at_reset_does_so_at_its_period():
    # the ADRC computes its observer's discrete gains at reset: at a 5 ms period they are the 5 ms loop's
    base = _scenario("paper-stabilization", duration=3.0, wind={"kind": "none"})
    held = run_scenario(base.with_changes(controller={"kind": "adrc", "period": 0.005}))
    coarse = run_scenario(base.with_changes(sample_time=0.005, integrator={"method": "rk4", "substeps": 5},
                                            controller={"kind": "adrc"}))
    assert held.ok and coarse.ok
    np.testing.assert_allclose(held.xi[::5, :3], coarse.xi[:, :3], rtol=0, atol=0.01)


def test_parts_of_the_wrong_kind_are_refused_and_the_result_names_what_flew():
    from tiltquad.scenarios.assemble import build

    parts = build(scenarios.load("contact-push").with_changes(duration=0.05))
    for name, value in (("allocator", "pinv"), ("sensor", 1), ("force_control", 1), ("surfaces", None),
                        ("meta", None), ("duration", "0.3"), ("ground", "x")):
        with pytest.raises(TypeError, match=f"parts.{name}: need"):
            dataclasses_replace(parts, **{name: value})

    class Calm(__import__("tiltquad.wind", fromlist=["WindModel"]).WindModel):
        def force(self, t, xi, dxi):
            return np.zeros(3)

    res = dataclasses_replace(parts, wind=Calm(), force_control=None).simulate()
    assert res.meta["wind"] == "custom:Calm" and "force_control" not in res.meta
    assert parts.simulate().meta["wind"] == "sinusoid" and parts.simulate().meta["force_control"] == "hybrid"
    sc = _scenario("paper-stabilization", duration=0.01)
    assert run_scenario(sc, controller=PD(Dynamics(sc.robot))).meta["controller"] == "custom:PD"


def dataclasses_replace(obj, **changes):
    import dataclasses

    return dataclasses.replace(obj, **changes)
