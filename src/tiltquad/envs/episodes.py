"""From a scenario and a seed to an :class:`~tiltquad.envs.step.Episode`: the environments' Python side.

An episode is the scenario's run on the compiled path, built by the same functions as
``tiltquad run`` (:func:`tiltquad.scenarios.assemble.simulation_arguments`,
:func:`tiltquad.sim.loop.prepare_compiled`): the robot, wind, actuators, payload, sensor and
controller are the scenario's. Each reset draws two seeds from the environment's generator: one
for the scenario's randomised fields and the start's offset (``start_spread``), one for the run (its
wind and sensor noise, as ``run_scenario(scenario, rng=np.random.default_rng(seed))`` would use it).
"""

import numpy as np

from ..core.errors import ConfigError
from .step import ActionMap, StepSpec
from .spaces import ACTION_MODES, ERROR_SCALES, REWARD, observation_bounds, observation_size


#: The keys ``reset(options=...)`` takes.
RESET_OPTIONS = ("start_offset",)


def reset_options(options, n_envs=None):
    """The start offsets ``options`` asks for: None, or (8,) (a single env) / (N, 8) (a vector env; one
    row for all copies or one each). ``options``: None or a dict of :data:`RESET_OPTIONS` keys:
    ``start_offset`` (m, rad), added to the plant's start in place of the draw within ``start_spread``.
    ValueError (naming the key) for anything else, before any episode starts."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise ValueError(f"options: need a dict (keys {', '.join(RESET_OPTIONS)}), got {type(options).__name__}")
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(f"options: unknown key {unknown[0]!r}; the keys are {', '.join(RESET_OPTIONS)}")
    if "start_offset" not in options:
        return None
    try:
        value = np.array(options["start_offset"], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"options.start_offset: need 8 numbers (m, rad), got {options['start_offset']!r}") from None
    shapes = [(8,)] if n_envs is None else [(8,), (n_envs, 8)]
    if value.shape not in shapes or not np.all(np.isfinite(value)):
        raise ValueError(f"options.start_offset: need finite numbers of shape {' or '.join(map(str, shapes))}, got "
                         f"shape {value.shape}")
    return value if n_envs is None else np.broadcast_to(value, (n_envs, 8))


def _scenario(scenario):
    """:func:`tiltquad.scenarios.load` of an environment's ``scenario``, its refusal a ConfigError naming the field."""
    from .. import scenarios

    try:
        return scenarios.load(scenario)
    except TypeError:
        raise ConfigError(f"scenario: need a Scenario, a shipped scenario's name or a TOML file, got {scenario!r}") from None
    except ConfigError as exc:
        raise ConfigError(f"scenario: {exc}") from None


class EpisodeMaker:
    """Builds the episodes of one environment's scenario and options (:class:`~tiltquad.envs.spaces.EnvConfig`).

    Attributes
    ----------
    scenario : tiltquad.config.Scenario
        The scenario after ``config.changes``.
    action_size, observation_size : int
    sample_time : float
        s; a step is ``config.action_repeat`` of them.
    """

    def __init__(self, scenario, config):
        scenario = _scenario(scenario)
        self.config = config
        changes = dict(config.changes)
        if "duration" in changes and "rms_windows" not in changes:  # the reports' windows: not used here
            changes["rms_windows"] = [w for w in scenario.rms_windows if w[1] <= float(changes["duration"])]
        self.scenario = scenario.with_changes(changes) if changes else scenario
        for path in config.randomize:  # a typo is refused now, not at the first reset
            self._draw(self.scenario, {path: config.randomize[path][0]})
        self.sample_time = self.scenario.sample_time
        robot = self.scenario.robot
        self.n_rotors = robot.rotors.count
        self.action_size = 8 if config.action != "actuators" else 2 * self.n_rotors + 2
        self.observation_size = observation_size(config, self.action_size)
        from ..scenarios.assemble import ReferenceCache

        self._references, self._tools = ReferenceCache(), {}
        self.action_map = ActionMap(ACTION_MODES[config.action], *self._action_range())
        weights = np.array([getattr(config.reward, name) for name in REWARD], dtype=float)
        from ..sim.result import log_columns

        columns = log_columns(self.n_rotors)[0]
        if not (columns["sat_w"].stop == columns["sat_alpha"].start and columns["sat_alpha"].stop == columns["sat_tau"].start):
            raise RuntimeError("the log table's saturation flags are not side by side")  # SIGNALS' order: a bug
        scales = np.array([getattr(config.reward, field) for field in ERROR_SCALES.values()], dtype=float)
        self.spec = StepSpec(int(config.action_repeat), int(config.horizon), bool(config.previous_action),
                             float(config.max_position_error), weights, scales, columns["sat_w"].start,
                             columns["sat_tau"].stop, observation_bounds(config, self.action_size))
        self.make(np.random.default_rng(0))  # refuse a scenario the compiled loop cannot run, now

    def _action_range(self):
        """``(offset, scale)`` (d,) of the action's map (see :class:`~tiltquad.envs.spaces.EnvConfig`)."""
        config, robot = self.config, self.scenario.robot
        if config.action == "residual":
            return np.zeros(8), np.array(config.residual_scale, dtype=float)
        if config.action == "wrench":
            from ..model.dynamics import Dynamics

            gravity = Dynamics(robot).bias(np.array(self.scenario.initial.xi, dtype=float), np.zeros(8))
            return np.ascontiguousarray(gravity, dtype=float), np.array(config.wrench_scale, dtype=float)
        from ..actuation import ActuatorModel

        lim = ActuatorModel(robot.actuators, self.n_rotors).limits  # infinite where unlimited
        w_hover = robot.hover_rotor_speed

        def bounded(value, default):
            return value if np.isfinite(value) else default

        n = self.n_rotors
        t1, t2 = bounded(lim.tau1_max, config.torque_scale), bounded(lim.tau2_max, config.torque_scale)
        lo = np.concatenate([np.full(n, lim.w_lo), np.full(n, bounded(lim.a_lo, -np.pi / 2)), [-t1, -t2]])
        hi = np.concatenate([np.full(n, bounded(lim.w_hi, 2.0 * w_hover)), np.full(n, bounded(lim.a_hi, np.pi / 2)),
                             [t1, t2]])
        return (lo + hi) / 2, (hi - lo) / 2

    @staticmethod
    def _draw(scenario, values):
        try:
            return scenario.with_changes(values)
        except ConfigError as exc:
            raise ConfigError(f"randomize: {exc}") from None

    def make(self, rng, start_offset=None):
        """The records of a new episode (what :func:`~tiltquad.envs.step.start_episode` takes after
        the list and slot, but the observation) and its reset info; seeds drawn from ``rng``, the start's
        offset too unless ``start_offset`` (8,) (m, rad) is given (checked by :func:`reset_options`)."""
        from ..scenarios.assemble import reference_key, simulation_arguments
        from ..sim.loop import prepare_compiled
        from ..sim.result import new_log_table
        from ..sim.stepped import loop_pointer
        from ..sim.workspace import new_work

        scenario_seed, run_seed = (int(s) for s in rng.integers(0, 2**63 - 1, size=2))
        scenario, drawn = self.scenario, {}
        if start_offset is not None:
            offset, kicked = np.array(start_offset, dtype=float), True  # asked for: applied, zeros included
        else:  # its own stream of the scenario seed: the randomised fields draw what they drew without it
            spread = np.array(self.config.start_spread, dtype=float)
            offset, kicked = np.random.default_rng([scenario_seed, 1]).uniform(-1.0, 1.0, 8) * spread, spread.any()
        if self.config.randomize:
            draw = np.random.default_rng(scenario_seed)
            drawn = {path: float(draw.uniform(low, high)) for path, (low, high) in self.config.randomize.items()}
            scenario = self._draw(scenario, drawn)
        args = simulation_arguments(scenario, reference=self._references.get(scenario),
                                    rng=np.random.default_rng(run_seed))
        args.pop("meta")
        tool_key = (reference_key(scenario), repr(scenario.plant_robot))
        try:
            packed = prepare_compiled(**args, tool_reference=self._tools.get(tool_key))
        except ValueError as exc:
            raise ConfigError(f"scenario {scenario.name}: {exc}") from None
        if packed.bridged:  # (a step may run on the vector env's threads, and an episode keeps only the records)
            kinds = " and ".join(sorted({b.kind for b in packed.bridged}))
            raise ConfigError(f"scenario {scenario.name}: its {kinds} runs in Python; an environment steps compiled "
                              f"parts only")
        if tool_key not in self._tools and len(self._tools) >= self._references.size:
            self._tools.clear()  # bounded as the references are (randomised robots make new keys)
        self._tools[tool_key] = packed.run.ref.xi_ed
        logs = new_log_table(self.spec.repeat, self.n_rotors, fill=np.nan)
        work = new_work(packed.run)
        if kicked:  # the plant's state (the integrator's, Pinocchio's order), before the first sample is sensed
            from ..sim.records import P

            for i in range(8):
                work.y[P[i]] += offset[i]
        loop = loop_pointer(packed.run, logs, work, self.action_map.offset)
        return (packed.run, logs, work, self.action_map, self.spec, loop), {"episode_seed": run_seed, "randomized": drawn,
                                                                      "start_offset": offset}
