"""The scenario schema (pydantic): every section, :class:`Scenario` with its cross-field checks, and
:func:`scenario_from_dict`, which validates a mapping into one.

Unknown keys are rejected, every number is checked, and an error names the field and the reason.
Angles may be written as expressions of ``pi`` (``"3*pi/4"``).
"""

import functools
import re
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import AfterValidator, BaseModel, Field, StrictBool, ValidationError, model_validator

from ..actuation import ALLOCATIONS
# sections whose schema lives beside their law (re-exported: they are part of the scenario schema)
from ..model.contact import ContactConfig, SurfaceConfig  # noqa: F401
from ..control import CONTROLLERS
from ..control.force import ForceControlConfig
from ..core.errors import ConfigError
from ..core.numbers import NonNegativePrincipalInertia, NonNegativeReal, PositiveReal, Real, Vec3, Vec8, Whole
from ..model.reference import HelixConfig, IKConfig, ReferenceConfig, SetpointConfig, WaypointsConfig  # noqa: F401
from ..model.robot import Robot
from ..wind import WINDS
from ..core.numbers import Strict as _Strict
from .errors import _UNION_FIELDS, format_validation_error
from .paths import _get_plain, parse_path, set_field, thaw


#: The most samples a run may have (a run's logs are checked against memory as well).
MAX_SAMPLES = 1e9
#: The largest seed (a scenario's, a campaign's, a suite's): a 64-bit signed integer, what TOML promises to
#: hold losslessly and a Parquet or numpy int64 column holds (2**70 was taken and run).
MAX_SEED = 2**63 - 1


#: A controller section: one of the registered controllers (tiltquad.control.CONTROLLERS).
ControllerConfig = CONTROLLERS.config_union()


#: A wind section: one of the registered winds (tiltquad.wind.WINDS).
WindConfig = WINDS.config_union()


#: An allocation section: one of the registered methods (tiltquad.actuation.ALLOCATIONS).
AllocationConfig = ALLOCATIONS.config_union()


BCConfig = CONTROLLERS["bc"].Config


BSTSMCConfig = CONTROLLERS["bstsmc"].Config


SMCConfig = CONTROLLERS["smc"].Config


NoWindConfig = WINDS["none"].Config


SinusoidWindConfig = WINDS["sinusoid"].Config


ConstantWindConfig = WINDS["constant"].Config


GustWindConfig = WINDS["gust"].Config


CsvWindConfig = WINDS["csv"].Config


DrydenWindConfig = WINDS["dryden"].Config


class InitialConfig(_Strict):
    """Initial coordinates xi (m, rad) and rates dxi (m/s, rad/s), 8 values each."""

    xi: Vec8
    dxi: Vec8 = (0.0,) * 8


class SensingConfig(_Strict):
    """What the controller measures: xi and dxi with Gaussian noise (standard deviations, scalar or 8
    values: m, rad; m/s, rad/s), ``delay`` samples old."""

    noise_xi: Union[NonNegativeReal, Vec8] = 0.0
    noise_dxi: Union[NonNegativeReal, Vec8] = 0.0
    delay: Annotated[Whole, Field(ge=0)] = 0
    #: The force sensor at the tool: its noise's standard deviation (N; scalar or per F_W axis), same delay.
    noise_force: Union[NonNegativeReal, Vec3] = 0.0
    #: The force sensor's bias: a constant offset (N; scalar or per F_W axis) in every force it measures, the
    #: sensor's zero drifted or never tared; a law that tares it in free flight removes it.
    bias_force: Union[Real, Vec3] = 0.0

    @model_validator(mode="after")
    def _non_negative(self):
        for name in ("noise_xi", "noise_dxi", "noise_force"):
            value = getattr(self, name)
            if isinstance(value, tuple) and min(value) < 0:
                raise ValueError(f"{name}: standard deviations must be >= 0, got {list(value)}")
        return self

    @property
    def ideal(self):
        return self == SensingConfig()


class PayloadConfig(_Strict):
    """A payload picked up at the tool at ``t_attach`` (s): mass (kg) and inertia (kg m^2, link-2 axes).
    The plant carries it from then on; the controller's model does not know it."""

    mass: PositiveReal
    inertia: NonNegativePrincipalInertia = (0.0, 0.0, 0.0)
    t_attach: NonNegativeReal = 0.0


class GroundConfig(_Strict):
    """The ground: a horizontal plane ``altitude`` m above the world origin (z = -altitude, z down). A run
    whose body, a rotor, the elbow or the tool reaches it stops as ``crashed``; ``enabled = false``:
    no ground."""

    enabled: StrictBool = True
    altitude: Real = 0.0


class IntegratorConfig(_Strict):
    """Plant integration: a fixed-step method and the number of steps per controller sample
    (1 .. 1000: past a step of T_s / 1000 round-off, not the step, limits the accuracy)."""

    method: Literal["rk4", "rk2", "euler"] = "rk4"
    substeps: Annotated[Whole, Field(ge=1, le=1000)] = 1


def _folder_name(name):
    """A name that is one folder name: not empty, no path separator or control character (a newline
    made a folder 'a<newline>b'), not ``.`` or ``..``."""
    if (not name.strip() or name in (".", "..") or any(c in name for c in "/\\")
            or any(ord(c) < 32 or ord(c) == 127 for c in name)):
        raise ValueError(f"{name!r} cannot name an output folder: use letters, digits, '-', '_' or '.', "
                         "without '/' or '\\'")
    if len(name.encode()) > 200:  # a folder name is at most 255 bytes; the runs' files add to it
        raise ValueError(f"{len(name.encode())} bytes is too long to name an output folder (at most 200)")
    return name


class Scenario(_Strict):
    """One simulation: robot, controller, reference, wind, initial state and timing."""

    #: The run's name; it names its output folder (``out/NAME``), so it must be a single folder name.
    name: Annotated[str, AfterValidator(_folder_name)] = "scenario"
    description: str = ""
    duration: PositiveReal
    sample_time: PositiveReal = 0.001
    integrator: IntegratorConfig = IntegratorConfig()
    #: How the wrench becomes rotor commands; none given: the constrained allocation when the robot's
    #: rotors have limits (speed range, tilt range or rate), else the paper's pseudo-inverse.
    allocation: Optional[AllocationConfig] = None
    ground: GroundConfig = GroundConfig()
    sensing: SensingConfig = SensingConfig()
    payload: Optional[PayloadConfig] = None
    #: Contact surfaces the tool touches (none: no contact).
    contact: ContactConfig = ContactConfig()
    #: The force task (set-point, normal) and the force loop around the controller (kind 'none': none).
    force_control: ForceControlConfig = ForceControlConfig()
    robot: Robot = Field(default_factory=Robot)
    controller: ControllerConfig = CONTROLLERS["bstsmc"].Config()
    wind: WindConfig = WINDS["none"].Config()
    reference: ReferenceConfig
    initial: InitialConfig
    #: RMS windows (s) reported for this scenario, as [start, end) pairs.
    rms_windows: tuple[tuple[Real, Real], ...] = ()
    #: Seed of the run's random numbers (turbulence); none: fresh entropy each run.
    seed: Optional[Annotated[Whole, Field(ge=0, le=MAX_SEED)]] = None
    #: Model mismatch: fields of ``robot`` that differ for the simulated plant only (same layout as
    #: ``[robot]``, e.g. ``[plant.body] mass = 1.3``). The controller and the allocation keep ``robot``.
    plant: dict = Field(default_factory=dict)

    @model_validator(mode="after")
    def _timing(self):
        if self.sample_time > self.duration:
            raise ValueError(f"sample_time ({self.sample_time}) is longer than duration ({self.duration})")
        steps = self.duration / self.sample_time
        if not steps <= MAX_SAMPLES:
            raise ValueError(f"duration: {self.duration:g} s at sample_time {self.sample_time:g} s is {steps:.3g} "
                             f"samples, more than {MAX_SAMPLES:.0e}")
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            # the run would end at the nearest whole sample: say so rather than run another length
            raise ValueError(f"duration: {self.duration:g} s is not a whole number of samples of {self.sample_time:g} s "
                             f"({steps:.6g}); the run would last {round(steps) * self.sample_time:g} s")
        period = getattr(self.controller, "period", None)
        if period is not None:
            from ..control.base import samples_per_update

            samples_per_update(period, self.sample_time)  # ValueError naming controller.period
        if self.sensing.delay > round(steps):  # its ring of old measurements would outgrow the run itself
            raise ValueError(f"sensing.delay: {self.sensing.delay} samples is longer than the run ({round(steps)} "
                             "samples): the controller would never see a measurement")
        return self

    @model_validator(mode="after")
    def _waypoint_gaps(self):
        times = getattr(self.reference, "times", None)
        if getattr(self.reference, "kind", None) == "waypoints" and times:
            for i, (a, b) in enumerate(zip(times, times[1:])):
                if b - a < self.sample_time * (1 - 1e-9):
                    raise ValueError(f"reference.times.{i + 1}: {b:g} s is {b - a:.3g} s after the waypoint before it, "
                                     f"less than one sample ({self.sample_time:g} s)")
        return self

    @model_validator(mode="after")
    def _force_task(self):
        fc = self.force_control
        if fc.kind == "none":
            return self
        if not self.contact.surfaces:
            raise ValueError(f"force_control.kind: a {fc.kind!r} force loop needs a surface to push on "
                             "([[contact.surfaces]]); none is given")
        from ..core.numbers import unit_vector

        n = unit_vector(fc.normal)
        if all(float(n @ unit_vector(s.normal)) <= 0.0 for s in self.contact.surfaces):
            raise ValueError(f"force_control.normal: {list(fc.normal)} points against every surface's outward normal "
                             "(the loop would pull where the wall pushes); give the wall's outward normal")
        return self

    @model_validator(mode="after")
    def _plant_robot(self):
        try:
            plant = self.plant_robot
        except ValidationError as exc:
            # each problem at its own path in the scenario ('plant.body.mass: must be greater than 0')
            raise ValueError("; ".join(f"plant.{line}" for line in format_validation_error(exc).splitlines())) from None
        except TypeError as exc:
            raise ValueError(f"plant: {exc}") from None
        if plant.rotors.count != self.robot.rotors.count:
            raise ValueError(f"plant.rotors: the plant has {plant.rotors.count} rotors and the controller's robot "
                             f"{self.robot.rotors.count}; model mismatch may change the rotors' values, not their number")
        return self

    @model_validator(mode="after")
    def _windows(self):
        for i, (a, b) in enumerate(self.rms_windows):
            if not 0 <= a < b:
                raise ValueError(f"rms_windows.{i}: [{a}, {b}) must satisfy 0 <= start < end (s)")
            if b > self.duration + 1e-9:
                raise ValueError(f"rms_windows.{i}: [{a}, {b}) s ends after the run (duration {self.duration} s)")
        return self

    def with_changes(self, changes=None, /, **fields):
        """A new scenario with some fields changed, validated as a scenario file is.

        ``fields`` are top-level fields (``duration=5.0``; a mapping for a section is merged into
        it: ``robot={"body": {"mass": 1.5}}``); ``changes`` maps dotted paths to values
        (``{"robot.body.mass": 1.5, "initial.xi.2": -9.0, "plant.rotors.kf": 1.1e-5}``), as a
        campaign's ``[[vary]]`` fields. A typo or a bad value raises :class:`ConfigError` naming
        the field, where ``model_copy(update=...)`` would keep it silently.
        """
        import dataclasses

        data = thaw(self.model_dump(mode="json"))
        for key, value in fields.items():
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                value = thaw(dataclasses.asdict(value))
            elif isinstance(value, BaseModel):
                value = thaw(value.model_dump(mode="json"))
            if isinstance(value, dict) and isinstance(data.get(key), dict) and "kind" not in value:
                value = _deep_merge(data[key], value)
            data[key] = value
        if changes is not None and not isinstance(changes, dict):
            raise ConfigError(f"with_changes: changes must map dotted fields to values, got {type(changes).__name__}")
        bad = [key for key in changes or {} if not isinstance(key, str)]
        if bad:  # (3: 1.0 was an AttributeError from the path's split)
            raise ConfigError(f"with_changes: a field is a dotted path as a string ('robot.body.mass'), got {bad[0]!r}")
        # a section's kind first: it replaces the section (the old kind's fields would be unknown keys),
        # and the other changes go into the new one (as a campaign's [[vary]] does)
        ordered = sorted((changes or {}).items(), key=lambda fv: not (str(fv[0]).count(".") == 1
                                                                    and str(fv[0]).endswith(".kind")
                                                                    and str(fv[0]).split(".")[0] in _UNION_FIELDS))
        for field, value in ordered:
            path = parse_path(field)
            if len(path) == 2 and path[1] == "kind" and path[0] in _UNION_FIELDS:
                data[path[0]] = {"kind": value}
                continue
            try:
                set_field(data, path, value)
            except (KeyError, IndexError, TypeError):
                raise ConfigError(f"with_changes: {field}: no such field in this scenario") from None
        return scenario_from_dict(data, "with_changes")

    @property
    def samples(self):
        """Samples of a complete run (the first at t = 0 included)."""
        return int(round(self.duration / self.sample_time)) + 1

    @property
    def log_bytes(self):
        """Bytes the logs of a complete run take in memory."""
        from ..sim.result import log_bytes

        return log_bytes(self.samples, self.robot.rotors.count)

    @property
    def allocation_config(self):
        """The allocation section in force (see ``allocation``)."""
        if self.allocation is not None:
            return self.allocation
        a = self.robot.actuators
        limited = a.w_min > 0 or a.w_max is not None or a.alpha_min is not None or a.tilt_rate_max is not None
        return ALLOCATIONS["constrained" if limited else "pinv"].Config()

    @property
    def plant_robot(self):
        """The robot the plant simulates: ``robot`` with the ``plant`` overrides applied."""
        if not self.plant:
            return self.robot
        import dataclasses

        return Robot(**_deep_merge(dataclasses.asdict(self.robot), self.plant))


def contact_step_needs(scenario, contact=None):
    """For each contact surface (of ``contact``, default the scenario's): ``(i, packed row, the tool tip's
    effective mass (kg), the load assumed (N), the plant steps per sample it needs (None: no count up
    to 1000 does))`` with the scenario's integrator and sample time (docs/contact.md)."""
    contact = scenario.contact if contact is None else contact
    return contact_step_needs_of(scenario.plant_robot, tuple(scenario.initial.xi), scenario.integrator.method,
                                 scenario.sample_time, contact)


def contact_step_needs_of(robot, xi, method, sample_time, contact):
    """:func:`contact_step_needs` of a robot at the pose ``xi`` (8,), an integrator method and a sample time (s)."""
    if not contact.surfaces:
        return []
    from ..model.contact import CHECK_FORCE_WEIGHTS, substeps_needed
    from ..sim.integrators import get_tableau

    tableau = get_tableau(method)
    m_eff = _effective_mass(robot, tuple(xi))
    f_n = CHECK_FORCE_WEIGHTS * robot.total_mass * robot.gravity
    return [(i, row, m_eff, f_n, substeps_needed(tableau, sample_time, row, m_eff, f_n))
            for i, row in enumerate(contact.packed())]


@functools.lru_cache(maxsize=64)
def _effective_mass(robot, xi):
    # one Pinocchio model per robot (frozen, hashable) and pose: campaigns and benchmarks validate many runs of one
    from ..model.contact import effective_mass

    return effective_mass(robot, xi)


def contact_substeps_needed(data, source="benchmark"):
    """The plant steps per controller sample that the contact surfaces of a scenario mapping need with its
    integrator (the largest over its surfaces; 1 without surfaces; None where no count up to 1000 does)."""
    contact = ContactConfig.model_validate((data.get("contact") or {}))
    probe = {**data, "contact": {**(data.get("contact") or {}), "surfaces": []}, "force_control": {"kind": "none"}}
    needs = [need for *_, need in contact_step_needs(scenario_from_dict(probe, source), contact)]
    return None if any(n is None for n in needs) else max(needs, default=1)


def _deep_merge(base, overrides):
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


#: What a ``payload.*`` field reads when the base scenario carries no payload: no mass, the
#: other fields at their defaults (those a created payload section gets).
NO_PAYLOAD = {"mass": 0.0, **{name: list(f.default) if isinstance(f.default, tuple) else f.default
                              for name, f in PayloadConfig.model_fields.items() if name != "mass"}}


def get_field(data, path):
    """The value at ``path``; a ``plant.*`` field not overridden reads the robot's (the nominal value),
    a ``payload.*`` field of a base without a payload reads :data:`NO_PAYLOAD`."""
    if path and path[0] == "plant":
        try:
            return _get_plain(data, path)
        except (KeyError, IndexError, TypeError):
            return _get_plain(data, ["robot", *path[1:]])
    if path and path[0] == "payload" and data.get("payload") is None:
        return _get_plain(NO_PAYLOAD, path[1:])
    return _get_plain(data, path)


def scenario_from_dict(data, source=""):
    """Validate a mapping into a :class:`Scenario`; raise :class:`ConfigError` naming each bad field."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source)) from None

