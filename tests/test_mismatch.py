"""Model mismatch: the plant simulates perturbed parameters, the controller and allocation keep the nominal ones."""

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import scenario_from_dict
from tiltquad.model.dynamics import Dynamics
from tiltquad.core.errors import ConfigError


def _scenario(kind, plant):
    import tomllib

    data = tomllib.loads(scenarios.text("paper-stabilization"))
    data.update(duration=8.0, plant=plant, wind={"kind": "none"}, controller={"kind": kind})
    data["reference"]["xi"] = data["initial"]["xi"]  # hold the initial pose
    return scenario_from_dict(data)


def test_plant_overrides_change_the_plant_only():
    sc = _scenario("bc", {"body": {"mass": 1.5}})
    assert sc.plant_robot.body.mass == 1.5 and sc.robot.body.mass == 1.2
    assert sc.plant_robot.body.inertia == sc.robot.body.inertia and sc.plant_robot.arm == sc.robot.arm


def test_bc_sags_by_the_predicted_offset_and_bstsmc_rejects_it():
    sc = _scenario("bc", {"body": {"mass": 1.5}})
    res = run_scenario(sc)
    assert res.ok
    nominal, true = Dynamics(sc.robot), Dynamics(sc.plant_robot)
    xd = np.array(sc.reference.xi)
    # Steady state of the BC with a wrong model, at rest: (1 + K1 K2) M_nom(xi) e1 = G_true(xi) - G_nom(xi)
    # with xi = xd - e1 (solved by fixed-point iteration: the offsets are large enough to be nonlinear).
    e1 = np.zeros(8)
    for _ in range(60):
        xi = xd - e1
        e1 = np.linalg.solve(17.0 * nominal.mass_matrix(xi), true.gravity(xi) - nominal.gravity(xi))
    np.testing.assert_allclose(res.e1[-1], e1, rtol=1e-4, atol=1e-7)
    assert res.e1[-1, 2] < -0.05  # heavier: it hangs lower (z down), e1 = z_d - z < 0
    st = run_scenario(_scenario("bstsmc", {"body": {"mass": 1.5}}))
    assert st.ok and np.max(np.abs(st.e1[-1])) < 1e-3


def test_allocation_uses_the_nominal_rotor_model_and_both_paths_agree():
    from tiltquad.actuation import Actuation
    from tiltquad.scenarios.assemble import make_controller, make_wind
    from tiltquad.sim import Plant, simulate

    sc = _scenario("bstsmc", {"rotors": {"kf": 2.0e-5}})
    nominal = Actuation(sc.robot.rotors)
    from tiltquad.model.reference import Setpoint

    runs = {}
    for backend in ("compiled", "python"):
        runs[backend] = simulate(Plant(sc.plant_robot, make_wind(sc.wind)), make_controller(sc.controller, Dynamics(sc.robot)),
                                 Setpoint(sc.reference.xi), xi0=sc.initial.xi, duration=2.0, sample_time=sc.sample_time,
                                 backend=backend)
    fast, slow = runs["compiled"], runs["python"]
    np.testing.assert_allclose(fast.xi, slow.xi, atol=1e-9)
    for k in (0, 500, 1999):
        np.testing.assert_allclose(nominal.wrench(slow.w[k], slow.alpha[k]), slow.f_q[k], rtol=1e-9, atol=1e-9)


def test_bad_plant_override_names_the_field():
    with pytest.raises(ConfigError, match="plant.body.mass: must be greater than 0"):
        _scenario("bc", {"body": {"mass": -1.0}})
    with pytest.raises(ConfigError, match=r"plant\..*unknown key"):
        _scenario("bc", {"bodee": {"mass": 1.0}})
