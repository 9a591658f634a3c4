import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import BSTSMCConfig, SMCConfig
from tiltquad.control import SuperTwistingController
from tiltquad.model.dynamics import Dynamics
from tiltquad.analysis.metrics import input_metrics


@pytest.fixture(scope="module")
def runs():
    base = scenarios.load("paper-stabilization").model_copy(update={"duration": 4.0})
    out = {}
    for name, ctrl in (("smc", SMCConfig(k=5.0)), ("smc-layer", SMCConfig(k=5.0, boundary_layer=0.5)), ("bstsmc", BSTSMCConfig())):
        out[name] = run_scenario(base.model_copy(update={"controller": ctrl}))
    return out


def test_the_sign_law_chatters_measurably_more_than_the_bstsmc(runs):
    assert all(r.ok for r in runs.values())
    jitter = {k: np.array(input_metrics(r.t, r.w, steady_from=2.0)["jitter_rms"]) for k, r in runs.items()}
    ratio = jitter["smc"] / jitter["bstsmc"]
    assert np.all(ratio > 5), ratio  # sample-to-sample rotor speed changes, after the transient
    # the boundary layer removes the chattering (and leaves a small error)
    assert np.all(jitter["smc-layer"] < jitter["bstsmc"])
    assert runs["smc"].meta["backend"] == "compiled"  # a built-in controller: the fast path


def test_every_controller_reaches_the_setpoint(runs):
    for name, r in runs.items():
        assert np.max(np.abs(r.e1[-1])) < 0.05, name


def test_paper_gains_meet_only_the_relaxed_condition():
    ctrl = SuperTwistingController(Dynamics(scenarios.load("paper-stabilization").robot))
    cond = ctrl.gain_conditions(80.0)  # the paper's estimate ||dZ|| < 80
    assert cond == {"eq27": False, "eq33": True, "rho1_min": pytest.approx(np.sqrt(200.0)), "d": 80.0}
    assert SuperTwistingController(ctrl.model, rho1=30.0, rho2=400.0).gain_conditions(80.0)["eq27"]
    with pytest.raises(ValueError, match="disturbance_bound"):
        ctrl.gain_conditions(-1.0)
