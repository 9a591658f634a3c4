"""From a validated :class:`~tiltquad.config.Scenario` to the objects that run it.

This is the one place that knows both the file schema and the library's
classes; the simulator, controllers and models know nothing of files.
"""

from dataclasses import dataclass, field

import numpy as np


def make_controller(config, model, base_dir=None):
    """The controller named by ``config`` (a controller section), using ``model``: its registry entry."""
    from ..control import CONTROLLERS

    return CONTROLLERS.build(config, model=model, base_dir=base_dir)


def make_wind(config, base_dir=None):
    """The wind model of a wind section: its registry entry."""
    from ..wind import WINDS

    return WINDS.build(config, base_dir=base_dir)


def make_allocation(config, robot, sample_time=1e-3):
    """The controller side's allocation of an allocation section, for ``robot``'s rotors and actuators."""
    from ..actuation import ALLOCATIONS, Actuation

    return ALLOCATIONS.build(config, actuation=Actuation(robot.rotors), actuators=robot.actuators,
                             sample_time=sample_time)


def make_reference(config, robot):
    """The joint-space reference of a reference section for ``robot``: its registry entry."""
    from ..model.reference import REFERENCES

    return REFERENCES.build(config, robot=robot)


def sample_times(scenario):
    """The controller's sample times (s), shape (N,), of a scenario."""
    n = int(round(scenario.duration / scenario.sample_time)) + 1
    return np.arange(n) * scenario.sample_time


def tabulate_reference(scenario, progress=None):
    """The scenario's reference tabulated on its sample grid (a :class:`~tiltquad.model.reference.ReferenceTable`)."""
    reference = make_reference(scenario.reference, scenario.robot)
    t = sample_times(scenario)
    if progress is not None and hasattr(reference, "solver"):
        return reference.tabulate(t, np.array(scenario.initial.xi), progress=progress)
    return reference.tabulate(t, np.array(scenario.initial.xi))


def reference_key(scenario):
    """What a scenario's tabulated reference depends on, as a string: its robot's geometry and masses (not
    its actuators: the inverse kinematics does not see them), reference section, initial state and sample
    grid (scenarios with equal keys share one :func:`tabulate_reference`)."""
    import dataclasses
    import json

    from ..model.robot import Actuators

    robot = dataclasses.replace(scenario.robot, actuators=Actuators())
    return json.dumps([scenario.reference.model_dump(mode="json"), repr(robot), list(scenario.initial.xi),
                       scenario.duration, scenario.sample_time])


class ReferenceCache:
    """Tabulated references by :func:`reference_key`, computed on first use (the IK of a helix is
    shared by every run that flies it); at most ``size`` kept (all dropped when full)."""

    def __init__(self, size=8):
        self.size, self._tables = int(size), {}

    def get(self, scenario):
        """The scenario's :class:`~tiltquad.model.reference.ReferenceTable`."""
        key = reference_key(scenario)
        if key not in self._tables:
            if len(self._tables) >= self.size:
                self._tables.clear()
            self._tables[key] = tabulate_reference(scenario)
        return self._tables[key]


def compile_loop():
    """Compile the simulation loop in this process, or load it from the on-disk cache (a run of
    one sample, announced when it compiles), and the stepped path's kernels (a Python law on the
    compiled plant).

    Call it before handing runs to worker processes: they then load the loop from the cache,
    where each would otherwise compile it at once (on 2 cores, twice the work, and beside the
    parent's own compiling). One compile serves every scenario: the loop takes any law of a kind
    through the same function type.
    """
    from .. import scenarios
    from ..core.kernel import compile_shipped_laws

    from ..control import ControlOutput, Controller
    from ..model.dynamics import Dynamics

    class _Hold(Controller):  # a Python law: the stepped path's kernels
        def compute(self, t, xi, dxi, ref):
            return ControlOutput(np.zeros(8))

    tiny = scenarios.load("paper-stabilization").with_changes(duration=1e-3, sample_time=1e-3)
    run_scenario(tiny, backend="compiled")
    run_scenario(tiny, controller=_Hold(Dynamics(tiny.robot)), backend="stepped")
    compile_shipped_laws()  # the laws are compiled at their first use: here, not in every worker at once


def run_scenario(scenario, *, reference=None, controller=None, rng=None, progress=None, backend="auto"):
    """Simulate a scenario and return its :class:`~tiltquad.sim.SimResult`: ``build(...).simulate(...)``.

    Parameters
    ----------
    scenario : tiltquad.config.Scenario, or a scenario file or shipped scenario's name
    reference : ReferenceTable, optional
        A reference already tabulated for this scenario (reused across runs).
    controller : tiltquad.control.Controller, optional
        Use this controller instead of the scenario's controller section.
    rng : numpy.random.Generator, optional
    progress : callable, optional
        ``progress(k, n)`` during the run.
    backend : {'auto', 'compiled', 'stepped', 'python'}
        As in :func:`tiltquad.sim.simulate`.
    """
    return build(scenario, reference=reference, controller=controller).simulate(rng=rng, progress=progress,
                                                                               backend=backend)


@dataclass(frozen=True)
class Parts:
    """A scenario taken apart: every piece a run is made of, each one replaceable with
    ``dataclasses.replace(parts, wind=MyWind())`` before :meth:`simulate` (:func:`build` makes them).

    Attributes
    ----------
    robot : tiltquad.model.robot.Robot
        The plant's robot (its true parameters; the controller's model is the controller's own).
    wind : tiltquad.wind.WindModel
        The wind on the plant (a Python one of your own is called back from the compiled loop).
    payload : tiltquad.config.PayloadConfig or None
        The payload picked up during the run (mass kg, inertia kg m^2, pick-up time s).
    ground : float or None
        The ground's altitude (m, above the origin; None: no ground).
    surfaces : tuple of tiltquad.model.contact.Surface
        The contact surfaces the tool can touch.
    controller : tiltquad.control.Controller
    reference : tiltquad.model.reference.ReferenceTable
        The reference tabulated on the run's sample grid (rows (N, 8); a shorter run uses its first rows).
    allocator : tiltquad.actuation.Allocator
        The controller side's allocation.
    sensor : tiltquad.model.sensing.Sensor or None
        What the controller measures (None: the true state, at once).
    force_control : tiltquad.control.force.ForceControl or None
        A force loop around the controller.
    xi0, dxi0 : ndarray, shape (8,)
        The initial coordinates (m, rad) and rates (m/s, rad/s).
    duration, sample_time : float
        The run's length and the loop's sample time (s).
    integrator : str
        'rk4', 'rk2' or 'euler'.
    substeps : int
        Plant steps per sample.
    seed : int or None
        The random numbers' seed (None: fresh entropy each run).
    meta : dict
        Stored in the result.
    """

    robot: object
    wind: object
    payload: object
    ground: object
    surfaces: tuple
    controller: object
    reference: object
    allocator: object
    sensor: object
    force_control: object
    xi0: np.ndarray
    dxi0: np.ndarray
    duration: float
    sample_time: float
    integrator: str
    substeps: int
    seed: object
    meta: dict
    #: The parts as :func:`build` made them (what ``meta`` describes): a part replaced since is named by its class.
    built: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        """A TypeError naming the part and what it got (a wrong part failed deep inside the loop)."""
        from ..actuation import Allocator
        from ..control import Controller
        from ..control.force import ForceControl
        from ..model.reference import ReferenceTable
        from ..model.robot import Robot
        from ..model.sensing import Sensor
        from ..wind import WindModel

        for name, kinds, want in (
                ("robot", Robot, "a tiltquad.model.robot.Robot"), ("wind", WindModel, "a tiltquad.wind.WindModel"),
                ("controller", Controller, "a tiltquad.control.Controller"),
                ("reference", ReferenceTable, "a tiltquad.model.reference.ReferenceTable"),
                ("allocator", Allocator, "a tiltquad.actuation.Allocator"),
                ("sensor", (Sensor, type(None)), "a tiltquad.model.sensing.Sensor or None"),
                ("force_control", (ForceControl, type(None)), "a tiltquad.control.force.ForceControl or None"),
                ("surfaces", tuple, "a tuple of tiltquad.model.contact.Surface"), ("meta", dict, "a dict"),
                ("integrator", str, "'rk4', 'rk2' or 'euler'")):
            if not isinstance(getattr(self, name), kinds):
                raise TypeError(f"parts.{name}: need {want}, got {type(getattr(self, name)).__name__}")
        for name in ("duration", "sample_time", "ground"):
            value = getattr(self, name)
            if not (value is None and name == "ground") and (isinstance(value, bool) or
                                                             not isinstance(value, (int, float, np.number))):
                raise TypeError(f"parts.{name}: need a number of {'m' if name == 'ground' else 's'}, got "
                                f"{type(value).__name__}")

    def described(self):
        """``meta`` as these parts make it true: a part replaced since :func:`build` named by its class
        (``custom:<class>``), a force loop removed dropped."""
        meta = dict(self.meta)
        for name in ("wind", "controller", "force_control"):
            part = getattr(self, name)
            if name in self.built and part is not self.built[name]:
                if part is None:
                    meta.pop(name, None)
                else:
                    meta[name] = f"custom:{type(part).__name__}"
        return meta

    def plant(self):
        """A fresh :class:`~tiltquad.sim.Plant` of :attr:`robot`, :attr:`wind`, the payload, ground and
        surfaces."""
        from ..sim import Plant

        return Plant(self.robot, self.wind, payload=self.payload, ground=self.ground, surfaces=list(self.surfaces))

    def arguments(self, rng=None):
        """The keyword arguments of :func:`tiltquad.sim.simulate` for these parts (``rng``: default one
        seeded from :attr:`seed`)."""
        if rng is None and self.seed is not None:
            rng = np.random.default_rng(self.seed)
        return dict(plant=self.plant(), controller=self.controller, reference=self.reference,
                    allocator=self.allocator, sensor=self.sensor, force_control=self.force_control, xi0=self.xi0,
                    dxi0=self.dxi0, duration=self.duration, sample_time=self.sample_time,
                    integrator=self.integrator, substeps=self.substeps, rng=rng, meta=self.described())

    def simulate(self, *, rng=None, progress=None, backend="auto"):
        """Run them: :func:`tiltquad.sim.simulate` (the path chosen as ``backend`` says)."""
        from ..sim import simulate

        return simulate(**self.arguments(rng), progress=progress, backend=backend)


def build(scenario, *, reference=None, controller=None):
    """The :class:`Parts` of a scenario (a :class:`~tiltquad.config.Scenario`, a scenario file or a
    shipped scenario's name), checked against physics and this machine once
    (:func:`~tiltquad.config.preflight`: every run passes here). ``reference``: a table already
    tabulated for it; ``controller``: one in place of its ``[controller]`` section."""
    import dataclasses

    from ..config import preflight
    from ..control import Controller
    from ..model.dynamics import Dynamics
    from ..model.reference import ReferenceTable
    from ..model.sensing import Sensor

    for name, value, kinds, want in (("reference", reference, ReferenceTable, "a ReferenceTable"),
                                     ("controller", controller, Controller, "a tiltquad.control.Controller")):
        if value is not None and not isinstance(value, kinds):  # a name such as 'bc' goes in the scenario
            raise TypeError(f"{name}: need {want} or None, got {type(value).__name__}")
    import os

    from .. import scenarios

    source = str(scenario) if isinstance(scenario, (str, os.PathLike)) else None
    scenario = scenarios.load(scenario, checked=False)
    preflight(scenario, source or scenario.name)  # once a run
    robot = scenario.robot
    given = controller is not None
    if controller is None:
        controller = make_controller(scenario.controller, Dynamics(robot))
    if reference is None:
        reference = tabulate_reference(scenario)
    allocator = make_allocation(scenario.allocation_config, robot, scenario.sample_time)
    meta = {"scenario": scenario.name,
            "controller": f"custom:{type(controller).__name__}" if given else getattr(scenario.controller, "kind",
                                                                                    "custom"),
            "wind": scenario.wind.kind, "robot": dataclasses.asdict(scenario.plant_robot),
            "controller_robot": dataclasses.asdict(robot), "allocation": allocator.__class__.__name__}
    sensor = None
    if not scenario.sensing.ideal:
        sensor = Sensor(scenario.sensing.noise_xi, scenario.sensing.noise_dxi, scenario.sensing.delay,
                        scenario.sensing.noise_force, scenario.sensing.bias_force)
    force_control = None
    if scenario.force_control.kind != "none":
        from ..control.force import ForceControl

        force_control = ForceControl(scenario.force_control.resolved(
            scenario.sensing.noise_force, scenario.robot.actuators.joint_time_constant))
        meta["force_control"] = scenario.force_control.kind
    wind = make_wind(scenario.wind)
    return Parts(robot=scenario.plant_robot, wind=wind, payload=scenario.payload,
                 ground=scenario.ground.altitude if scenario.ground.enabled else None,
                 surfaces=tuple(scenario.contact.records()), controller=controller, reference=reference,
                 allocator=allocator, sensor=sensor, force_control=force_control,
                 xi0=np.array(scenario.initial.xi, dtype=float), dxi0=np.array(scenario.initial.dxi, dtype=float),
                 duration=scenario.duration, sample_time=scenario.sample_time, integrator=scenario.integrator.method,
                 substeps=scenario.integrator.substeps, seed=scenario.seed, meta=meta,
                 built={"wind": wind, "controller": controller, "force_control": force_control})


def simulation_arguments(scenario, *, reference=None, controller=None, rng=None):
    """The arguments of :func:`tiltquad.sim.simulate` for a scenario (a dict; the parameters are
    :func:`run_scenario`'s): ``build(...).arguments(rng)``."""
    return build(scenario, reference=reference, controller=controller).arguments(rng)
