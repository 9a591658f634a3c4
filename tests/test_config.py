import math

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.config import save_scenario, scenario_from_dict
from tiltquad.scenarios import load as load_scenario
from tiltquad.core.errors import ConfigError
from tiltquad.model.robot import Robot


def _base():
    import tomllib

    return tomllib.loads(scenarios.text("paper-stabilization"))


def test_shipped_scenarios_load_and_hold_the_paper_values():
    assert {"paper-stabilization", "paper-tracking"} <= set(scenarios.names())
    stab = scenarios.load("paper-stabilization")
    np.testing.assert_allclose(stab.initial.xi, [0, 0, -8, 0, 0, 0, 3 * math.pi / 4, math.pi / 2])
    np.testing.assert_allclose(stab.reference.xi, [0.6, 0.6, -9, math.pi / 12, math.pi / 12, math.pi / 4, 3 * math.pi / 5, 2 * math.pi / 3])
    assert stab.robot == Robot() and stab.duration == 25.0 and stab.sample_time == 0.001
    track = scenarios.load("paper-tracking")
    assert track.reference.kind == "helix" and track.rms_windows == ((2.5, 12.5), (12.5, 22.5))
    assert track.controller.rho1 == 14.5 and track.controller.rho2 == 100.0


def test_save_and_load_round_trip(tmp_path):
    sc = scenarios.load("paper-tracking").model_copy(update={"robot": Robot(body={"mass": 1.5})})
    save_scenario(sc, tmp_path / "s.toml")
    assert load_scenario(tmp_path / "s.toml") == sc


def _error(data):
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, "f.toml")
    return str(info.value)


@pytest.mark.parametrize("edit, expected", [
    (lambda d: d.setdefault("robot", {}).setdefault("body", {}).update(mass=-1.0), "robot.body.mass: must be greater than 0"),
    (lambda d: d["initial"].update(xi=[0.0] * 7), "initial.xi: too few values"),
    (lambda d: d["initial"].update(dxi=[0.0] * 9), "initial.dxi: Tuple should have at most 8 items"),
    (lambda d: d["controller"].update(kind="pid"), "controller: unknown kind 'pid'"),
    (lambda d: d["controller"].update(rho3=1.0), "controller.rho3: unknown key"),
    (lambda d: d.update(colour="red"), "colour: unknown key"),
    (lambda d: d["controller"].update(rho1=float("nan")), "controller.rho1: must be a finite number"),
    (lambda d: d["controller"].update(k1=[8.0, 8.0]), "controller.k1"),
    (lambda d: d.update(sample_time=0.0), "sample_time: must be greater than 0"),
    (lambda d: d.update(sample_time=-0.001), "sample_time: must be greater than 0"),
    (lambda d: d["wind"].update(t_on=5.0, t_off=1.0), "wind: t_off (1.0) is before t_on (5.0)"),
    (lambda d: d["reference"].update(xi=[0, 0, 0, 0, "2*pie", 0, 0, 0]), "reference.xi.4: cannot read '2*pie'"),
    (lambda d: d.setdefault("robot", {}).setdefault("rotors", {}).update(spin=[1, -1]), "robot.rotors.spin: 2 entries for 4 rotors"),
    (lambda d: d.setdefault("robot", {}).setdefault("arm", {}).update(base_rotation=[[1, 0, 0], [0, 1, 0], [0, 0, 2]]), "robot.arm.base_rotation: must be a proper rotation"),
    (lambda d: d["integrator"].update(method="rk45"), "integrator.method"),
    # principal moments that no body has (issue 23: accepted, then the exported URDF was refused by MuJoCo)
    (lambda d: d.setdefault("robot", {}).setdefault("arm", {}).update(
        link1={"length": 0.2, "mass": 0.21, "inertia": [2e-5, 1.9e-3, 1.7e-3]}),
     "robot.arm.link1.inertia: principal moments (2e-05, 0.0019, 0.0017) that no body has"),
    (lambda d: d.setdefault("robot", {}).setdefault("body", {}).update(inertia=[0.01, 0.01, 0.03]),
     "robot.body.inertia: principal moments"),
    (lambda d: d.update(payload={"mass": 0.1, "inertia": [0.0, 0.0, 1e-5]}), "payload.inertia: principal moments"),
    # a whole-section check's field joins the path (it read "robot.rotors: azimuth: ...")
    (lambda d: d.setdefault("robot", {}).setdefault("rotors", {}).update(azimuth=[0.0, 1.0], spin=[1, -1]),
     "robot.rotors.azimuth: need at least 3 rotors"),
    (lambda d: d.setdefault("robot", {}).setdefault("actuators", {}).update(w_max=10.0),
     "robot.actuators.w_max: 4 rotors at 10 rad/s"),
    (lambda d: d.update(reference={"kind": "waypoints", "times": [0.0, 0.1, 0.05], "xi": [[0.0] * 8] * 3}),
     "reference.times: must increase strictly"),
    (lambda d: d.update(ground={"enabled": "yes"}), "ground.enabled: must be a valid boolean"),
])
def test_bad_input_names_the_field_and_the_reason(edit, expected):
    data = _base()
    edit(data)
    msg = _error(data)
    assert msg.startswith("f.toml: ") and expected in msg, msg


def test_expressions_of_pi_are_read():
    data = _base()
    data["reference"]["xi"] = ["-pi/2", "2*pi/3", 1, "1e-3", "-(pi)", "pi**2", 0, 0]
    sc = scenario_from_dict(data)
    np.testing.assert_allclose(sc.reference.xi, [-math.pi / 2, 2 * math.pi / 3, 1, 1e-3, -math.pi, math.pi**2, 0, 0])


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="nope.toml: no such scenario file, nor a shipped scenario"):
        load_scenario(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text("duration = = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(tmp_path / "bad.toml")


def test_round_trip_of_a_realistic_scenario(tmp_path):
    sc = scenarios.load("realistic-tracking")
    save_scenario(sc, tmp_path / "r.toml")
    back = load_scenario(tmp_path / "r.toml")
    assert back == sc and back.payload.mass == 0.15 and back.robot.actuators.w_max == 900.0


def test_with_changes_validates_what_model_copy_would_keep():
    from tiltquad.core.errors import ConfigError

    base = scenarios.load("paper-stabilization")
    sc = base.with_changes(duration=5.0, robot={"body": {"mass": 1.5}})
    assert sc.duration == 5.0 and sc.robot.body.mass == 1.5 and sc.robot.arm == base.robot.arm
    sc = base.with_changes({"initial.xi.2": -9.0, "plant.rotors.kf": 1.1e-5})
    assert sc.initial.xi[2] == -9.0 and sc.plant_robot.rotors.kf == 1.1e-5 and sc.robot.rotors.kf == base.robot.rotors.kf
    for bad, message in [({"durration": 5.0}, "durration: unknown key"), ({"duration": -1.0}, "duration: must be greater than 0")]:
        with pytest.raises(ConfigError, match=message):
            base.with_changes(**bad)
    with pytest.raises(ConfigError, match="robot.nope.x: no such field"):
        base.with_changes({"robot.nope.x": 1.0})


def test_shipped_files_name_every_kind_where_they_choose_one():
    import re

    from tiltquad.actuation import ALLOCATIONS
    from tiltquad.control import CONTROLLERS
    from tiltquad.model.reference import REFERENCES
    from tiltquad.wind import WINDS

    kinds = {"controller": CONTROLLERS.names(), "wind": WINDS.names(), "allocation": ALLOCATIONS.names(),
             "reference": REFERENCES.names(), "integrator": ["rk4", "rk2", "euler"],
             "force_control": ["none", "hybrid", "admittance"]}
    for name in scenarios.names():
        section = None
        for line in scenarios.text(name).splitlines():
            head = re.match(r"^\[([a-z_.]+)\]", line)
            section = head.group(1) if head else section
            if section in kinds and re.match(r"^(kind|method) = ", line):
                for kind in kinds[section]:
                    assert f'"{kind}"' in line.split("#", 1)[1], f"{name}: [{section}] does not name {kind!r}"


def test_principal_moments_of_real_bodies_pass_and_the_others_are_refused():
    """The triangle inequality I_a <= I_b + I_c holds for every rigid body (I = sum m (|r|^2 1 - r r^T));
    a thin rod (0, I, I), a flat plate (I_a + I_b = I_c) and a point mass (0, 0, 0) are its edge cases."""
    from pydantic import ValidationError

    from tiltquad.model.robot import Link

    rng = np.random.default_rng(0)
    for _ in range(200):  # random point clouds: their principal moments always pass
        pts = rng.normal(size=(rng.integers(2, 6), 3)) * rng.uniform(0.01, 1.0, size=3)
        masses = rng.uniform(0.01, 1.0, size=len(pts))
        pts -= masses @ pts / masses.sum()
        inertia = sum(m * (p @ p * np.eye(3) - np.outer(p, p)) for m, p in zip(masses, pts))
        moments = tuple(float(v) for v in np.linalg.eigvalsh(inertia))
        if min(moments) > 0:
            Link(length=0.2, mass=float(masses.sum()), inertia=moments)
    Link(length=0.2, mass=0.1, inertia=(1e-9, 1e-3, 1e-3))  # a rod
    Link(length=0.2, mass=0.1, inertia=(1e-3, 2e-3, 3e-3))  # a plate
    with pytest.raises(ValidationError, match="that no body has"):
        Link(length=0.2, mass=0.1, inertia=(2e-5, 1.9e-3, 1.7e-3))


def test_scenarios_load_takes_a_file_as_well_as_a_shipped_name(tmp_path):
    """Issue 23: loading one's own file from Python (``scenarios.load("file.toml")`` failed)."""
    path = tmp_path / "mine.toml"
    path.write_text(scenarios.text("paper-stabilization").replace("duration = 25.0", "duration = 2.0"))
    assert scenarios.load(str(path)).duration == 2.0 and scenarios.load(path).duration == 2.0
    with pytest.raises(ConfigError, match="nope.toml: no such scenario file, nor a shipped scenario"):
        scenarios.load(tmp_path / "nope.toml")


def test_a_scenario_file_that_is_no_regular_file_or_nests_too_deeply_is_refused_in_one_line(tmp_path):
    """Issue 22: a FIFO or /dev/zero given as a scenario hung (read forever); arrays nested 100,000 deep
    were an internal error (RecursionError)."""
    import os

    from tiltquad.scenarios import load as load_scenario
    from tiltquad.core.errors import ConfigError

    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    for path, said in ((fifo, "not a regular file"), ("/dev/zero", "not a regular file"), (deep, "nest too deeply")):
        with pytest.raises(ConfigError) as err:
            load_scenario(path)
        assert said in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_field_a_union_takes_reads_as_one_line():
    """A gain that may be "auto" or numbers gave two lines, the first naming pydantic's member
    (controller.kp.literal['auto']: must be 'auto'); one line a field, in a file as in the constructor."""
    from tiltquad.control import ADRCController
    from tiltquad.model.dynamics import Dynamics

    with pytest.raises(ConfigError) as err:
        scenarios.load("paper-stabilization").with_changes(controller={"kind": "adrc", "kp": "x"})
    lines = str(err.value).splitlines()
    assert len(lines) == 1 and "controller.kp: must be 'auto'; or cannot read 'x' as a number" in lines[0], lines
    with pytest.raises(ValueError, match=r"^controller\.kp: must be 'auto'; or cannot read 'x'"):
        ADRCController(Dynamics(Robot()), kp="x")


def test_one_way_gets_a_scenario_from_a_file_a_shipped_name_or_a_scenario(tmp_path, monkeypatch):
    """`scenarios.load` (also `tiltquad.load_scenario`) is the one loader: a Scenario as it is, a file, a
    shipped name; an output folder named like a shipped scenario does not hide it; anything else is refused."""
    import tiltquad
    from tiltquad import scenarios
    from tiltquad.core.errors import ConfigError

    assert tiltquad.load_scenario is scenarios.load
    shipped = scenarios.load("paper-stabilization")
    assert scenarios.load(shipped) is shipped
    (tmp_path / "mine.toml").write_text(scenarios.text("paper-stabilization").replace("duration = 25.0",
                                                                                     "duration = 2.0"))
    assert scenarios.load(tmp_path / "mine.toml") == shipped.with_changes(duration=2.0)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper-stabilization").mkdir()  # `tiltquad run paper-stabilization --out paper-stabilization`
    assert scenarios.load("paper-stabilization") == shipped
    (tmp_path / "out").mkdir()
    with pytest.raises(ConfigError, match="out: a folder, not a scenario file"):
        scenarios.load("out")
    with pytest.raises(ConfigError, match="nope.toml: no such scenario file, nor a shipped scenario"):
        scenarios.load("nope.toml")
    with pytest.raises(TypeError, match="got dict"):
        scenarios.load({"duration": 1.0})
