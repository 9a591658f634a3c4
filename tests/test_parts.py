"""A scenario as parts: built once (the preflight once a run), each part replaceable, the rest kept."""

import dataclasses

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import Parts, build, run_scenario
from tiltquad.wind import WindModel

class Breeze(WindModel):
    def force(self, t, xi, dxi):
        return np.array([1.0 + 0.5 * np.sin(np.pi * t), 0.0, 0.0])


def test_a_swapped_wind_blows_and_every_other_part_is_the_scenarios():
    sc = scenarios.load("contact-push").with_changes(duration=0.5, sensing={"noise_force": 0.05}, seed=3)
    parts = build(sc)
    windy = dataclasses.replace(parts, wind=Breeze())
    for name in ("robot", "payload", "ground", "surfaces", "controller", "reference", "allocator", "sensor",
                 "force_control", "duration", "sample_time", "seed"):
        assert getattr(windy, name) is getattr(parts, name), name
    res = windy.simulate()
    assert res.ok and res.meta["backend"] == "compiled" and res.meta["force_control"] == "hybrid"
    np.testing.assert_array_equal(res.wind[:, 0], 1.0 + 0.5 * np.sin(np.pi * res.t))
    assert res.f_contact_meas.std() > 0  # the scenario's noisy force sensor is still there
    with pytest.raises(dataclasses.FrozenInstanceError):
        parts.wind = Breeze()


def test_run_scenario_is_build_then_simulate():
    sc = scenarios.load("paper-stabilization").with_changes(duration=0.3)
    a, b = run_scenario(sc), build(sc).simulate()
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name])
    assert isinstance(build("paper-stabilization"), Parts)


def test_the_preflight_runs_once_a_run(monkeypatch, tmp_path):
    import tiltquad.scenarios.assemble as assemble
    from tiltquad.config import preflight as real

    calls = []
    monkeypatch.setattr("tiltquad.config.preflight", lambda sc, source="": calls.append(source) or real(sc, source))
    path = tmp_path / "s.toml"
    path.write_text(scenarios.text("paper-stabilization").replace("duration = 25.0", "duration = 0.05"))
    assert "duration = 0.05" in path.read_text()
    res = assemble.run_scenario(str(path))
    assert res.ok and calls == [str(path)]  # named by its file, as a file's errors are
