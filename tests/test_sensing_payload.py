import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import scenario_from_dict
from tiltquad.model.dynamics import Dynamics
from tiltquad.core.errors import ConfigError
from tiltquad.model.robot import Robot, with_payload
from tiltquad.sim import Sensor


def _scenario(**extra):
    import tomllib

    data = tomllib.loads(scenarios.text("paper-stabilization"))
    data.update(duration=3.0, wind={"kind": "none"}, **extra)
    return scenario_from_dict(data)


def test_payload_changes_the_plant_at_its_time_and_not_the_controller():
    robot = Robot()
    heavy = with_payload(robot, 0.3, (1e-5, 1e-5, 1e-5))
    xi = np.array([0, 0, -8, 0.1, 0.2, 0.3, 2.0, 1.2])
    assert Dynamics(heavy).mass_matrix(xi)[0, 0] == pytest.approx(robot.total_mass + 0.3)
    # the payload's centre sits at the tip: the combined link's first moment is m2 c2 + mp L2
    l2, l2h = robot.arm.link2, heavy.arm.link2
    assert l2h.mass * l2h.com_fraction * l2h.length == pytest.approx(l2.mass * 0.1 + 0.3 * 0.2)
    sc = _scenario(controller={"kind": "bc"}, payload={"mass": 0.3, "t_attach": 1.5})
    from tiltquad.scenarios.assemble import make_controller, make_wind, tabulate_reference
    from tiltquad.sim import Plant, simulate

    free = run_scenario(_scenario(controller={"kind": "bc"}))
    for backend in ("python", "compiled"):
        plant = Plant(sc.robot, make_wind(sc.wind), payload=sc.payload)
        ctrl = make_controller(sc.controller, Dynamics(sc.robot))
        res = simulate(plant, ctrl, tabulate_reference(sc), xi0=sc.initial.xi, duration=sc.duration,
                       sample_time=sc.sample_time, backend=backend)
        assert res.ok and res.meta["backend"] == backend and plant.carrying
        assert plant.dynamics.mass_matrix(xi)[0, 0] == pytest.approx(robot.total_mass + 0.3)
        assert ctrl.model.mass_matrix(xi)[0, 0] == pytest.approx(robot.total_mass)
        # nothing happens before the pick-up; the BC sags after it
        k = int(1.5 / sc.sample_time)
        np.testing.assert_allclose(res.xi[:k + 1], free.xi[:k + 1], atol=1e-9)
        assert np.abs(res.e1[-1, 2] - free.e1[-1, 2]) > 0.01
        plant.reset()
        assert not plant.carrying and plant.dynamics.mass_matrix(xi)[0, 0] == pytest.approx(robot.total_mass)


def test_sensor_delay_and_seeded_noise():
    s = Sensor(noise_xi=0.0, noise_dxi=0.0, delay=2)
    s.reset(np.random.default_rng(0))
    outs = [s.measure(np.full(8, k), np.zeros(8))[0][0] for k in range(5)]
    assert outs == [0, 0, 0, 1, 2]
    a, b = Sensor(0.01, 0.1), Sensor(0.01, 0.1)
    a.reset(np.random.default_rng(4))
    b.reset(np.random.default_rng(4))
    ma = [a.measure(np.zeros(8), np.zeros(8)) for _ in range(2000)]
    mb = [b.measure(np.zeros(8), np.zeros(8)) for _ in range(2000)]
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(ma, mb))
    std = np.std([m[0] for m in ma], axis=0)
    assert np.all(np.abs(std / 0.01 - 1) < 0.1)


def test_noisy_delayed_runs_repeat_with_their_seed_and_differ_without_noise():
    kw = dict(sensing={"noise_xi": 1e-4, "noise_dxi": 1e-3, "delay": 2}, seed=9)
    one, two = run_scenario(_scenario(**kw)), run_scenario(_scenario(**kw))
    assert one.ok and np.array_equal(one.xi, two.xi) and np.array_equal(one.w, two.w)
    clean = run_scenario(_scenario(seed=9))
    assert not np.array_equal(one.xi, clean.xi)
    assert np.max(np.abs(one.xi_meas - one.xi)) > 1e-5  # the controller saw noise
    assert np.array_equal(clean.xi_meas, clean.xi)


@pytest.mark.parametrize("edit, expected", [
    ({"sensing": {"noise_xi": -0.1}}, "sensing.noise_xi"),
    ({"sensing": {"delay": -1}}, "sensing.delay: must be greater than or equal to 0"),
    ({"payload": {"mass": -0.2}}, "payload.mass: must be greater than 0"),
])
def test_bad_sensing_and_payload_name_the_field(edit, expected):
    with pytest.raises(ConfigError) as info:
        _scenario(**edit)
    assert expected in str(info.value), str(info.value)
