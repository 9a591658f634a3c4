"""What a policy sees, does and is paid: the environments' options, observation and reward, one table each.

:class:`EnvConfig` is every option of :mod:`tiltquad.envs`' environments (keyword arguments of
``gymnasium.make``), validated as a scenario file is. :data:`OBSERVATION` and :data:`REWARD`
are the tables the compiled step (:mod:`tiltquad.envs.step`) fills, the docs print and the
environments' ``info`` names: change them there and nowhere else.
"""

from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field, StrictBool, ValidationError

from ..core.errors import ConfigError
from ..core.numbers import Strict as _Strict

#: What an action drives, by name, and the code the compiled loop reads (:mod:`tiltquad.sim.compiled`).
ACTION_MODES = {"residual": 1, "wrench": 2, "actuators": 3}


class Term(NamedTuple):
    """One block of the observation or one term of the reward: its size (``"horizon"``: 8 per
    reference sample ahead; ``"action"``: the action's size), unit and meaning, and (observation) the
    bound of its entries' magnitude, in its unit (``"box"``: twice ``max_position_error``)."""

    size: object
    unit: str
    meaning: str
    bound: object = None


#: The observation, in order (float32). Errors are reference minus measured state (what the
#: sensor gives: noise and delay included); ``R_WB`` is the measured attitude.
OBSERVATION = {
    "position_error_W": Term(3, "m", "p_d - p in the world frame (the frame of F_QM's force: the residual's)", "box"),
    "velocity_error_W": Term(3, "m/s", "v_d - v in the world frame", 20.0),
    "position_error_B": Term(3, "m", "R_WB^T (p_d - p): the position error in the body frame", "box"),
    "velocity_error_B": Term(3, "m/s", "R_WB^T (v_d - v): the velocity error in the body frame", 20.0),
    "attitude_error": Term(3, "rad", "phi_d - phi, theta_d - theta, psi_d - psi (wrapped to [-pi, pi))", 3.5),
    "attitude_rate_error": Term(3, "rad/s", "the Euler-rate errors", 50.0),
    "gravity_B": Term(3, "1", "R_WB^T e_z: the direction of gravity in the body frame (z down)", 1.0),
    "joint_error": Term(2, "rad", "q1_d - q1, q2_d - q2", 7.0),
    "joint_rate_error": Term(2, "rad/s", "the joint-rate errors", 50.0),
    "reference_ahead": Term("horizon", "m, rad", "for j = 1 .. horizon: x1d(t + j T) - x1d(t), T the control "
                            "period, its position part in the body frame (the reference's last row past its end)", 10.0),
    "previous_action": Term("action", "1", "the last action (zeros after a reset); only with previous_action", 1.0),
}

#: The reward of a step, term by term (their sum; ``info["reward_terms"]`` gives each): errors of
#: the true state at the step's end, the action and the actuators over the step. Every penalty is
#: bounded by its weight (an error enters as ``1 - exp(-(e / scale)^2)``, quadratic near zero, 1 far off;
#: a state that blew up counts 1), and ``alive`` is at least their sum (:class:`RewardWeights` refuses
#: less): a running step earns between 0 and ``alive``, so ending an episode early never pays.
REWARD = {
    "alive": Term(1, "1", "+alive every step"),
    "position": Term(1, "1", "-position (1 - exp(-|p_d - p|^2 / position_scale^2))"),
    "attitude": Term(1, "1", "-attitude (1 - exp(-|attitude error|^2 / attitude_scale^2))"),
    "joints": Term(1, "1", "-joints (1 - exp(-|q_d - q|^2 / joints_scale^2))"),
    "effort": Term(1, "1", "-effort mean(a^2) over the action's entries (in [0, 1]: a is clipped)"),
    "limits": Term(1, "1", "-limits x the fraction of actuator commands at a limit over the step's samples"),
    "termination": Term(1, "1", "-termination on the step the episode is terminated (not truncated)"),
}

#: What a step tells a task (:class:`~tiltquad.envs.tasks.StepData`'s ``signals``, side by side in this order):
#: the true state at the step's end and the reference at that sample. The compiled step writes them so.
STEP_SIGNALS = {
    "xi": Term(8, "m, rad", "the true generalised coordinates (x, y, z, phi, theta, psi, q1, q2)"),
    "dxi": Term(8, "m/s, rad/s", "their rates"),
    "x1d": Term(8, "m, rad", "the reference at that sample (its last row past its end)"),
    "dx1d": Term(8, "m/s, rad/s", "the reference's rates"),
}
#: Columns of :data:`STEP_SIGNALS` in all.
N_STEP_SIGNALS = sum(term.size for term in STEP_SIGNALS.values())

#: The error terms of :data:`REWARD` and the fields of their scales, in the kernel's order.
ERROR_SCALES = {"position": "position_scale", "attitude": "attitude_scale", "joints": "joints_scale"}


class RewardWeights(_Strict):
    """Weights of :data:`REWARD` (all >= 0; ``alive`` at least the sum of the penalties but
    ``termination``) and the scales of its error terms. Near zero an error costs ``weight / scale^2``
    per unit of its square: the defaults give 10 per m^2, 1 per rad^2 and 0.1 per rad^2, the quadratic
    weights these terms had before they were bounded."""

    alive: float = Field(1.0, ge=0, le=1e6, description="per step")
    position: float = Field(0.4, ge=0, le=1e6, description="per step, at the most (an error far beyond position_scale)")
    attitude: float = Field(0.25, ge=0, le=1e6, description="per step, at the most")
    joints: float = Field(0.1, ge=0, le=1e6, description="per step, at the most")
    effort: float = Field(0.01, ge=0, le=1e6, description="per step at |a| = 1 in every entry")
    limits: float = Field(0.1, ge=0, le=1e6, description="per step with every command at a limit")
    termination: float = Field(100.0, ge=0, le=1e9, description="once, when terminated")
    position_scale: float = Field(0.2, gt=0, le=1e3, description="m: the position error that costs 63 % of `position`")
    attitude_scale: float = Field(0.5, gt=0, le=1e3, description="rad: the attitude error that costs 63 % of `attitude`")
    joints_scale: float = Field(1.0, gt=0, le=1e3, description="rad: the joint error that costs 63 % of `joints`")

    def check_early_end(self):
        """ConfigError unless ``alive`` covers every penalty but termination (so that no running step pays less than 0)."""
        most = sum(getattr(self, name) for name in ("position", "attitude", "joints", "effort", "limits"))
        if self.alive < most:
            raise ConfigError(f"reward.alive: must be at least the sum of the penalties' weights (position, attitude, "
                              f"joints, effort, limits: {most:g}), so that ending an episode early never pays; "
                              f"got {self.alive:g}")


Vec8 = tuple[float, float, float, float, float, float, float, float]


class EnvConfig(_Strict):
    """The options of an environment (keyword arguments of ``gymnasium.make``).

    Actions are normalised to [-1, 1] (clipped there); what they drive:

    - ``"residual"``: F_QM = the scenario's controller's F_QM + a * residual_scale (N, N m; x, y, z,
      phi, theta, psi, q1, q2), the way learning is put on a model-based law. ``a = 0`` is the
      controller's own run, exactly.
    - ``"wrench"``: F_QM = G(xi0) + a * wrench_scale, through the scenario's allocation (no
      controller); ``G(xi0)`` is the controller model's gravity force at the initial pose, so
      ``a = 0`` answers gravity at that pose (it holds the pose only with no wind, no kick at the
      start, ``start_spread`` zero, and no mismatch: the vehicle is open-loop unstable).
    - ``"actuators"``: the rotor speeds (rad/s), tilts (rad) and joint torques (N m) themselves
      (``2 n + 2`` entries), each range mapped onto [-1, 1]: the actuators' limits where the
      scenario sets them, else speeds [0, 2 x hover], tilts [-pi/2, pi/2], torques
      +-torque_scale. Then the actuator model (limits, lags) as always.
    """

    action: Literal["residual", "wrench", "actuators"] = Field(
        "residual", description="what an action drives: 'residual', 'wrench' or 'actuators'")
    action_repeat: int = Field(10, ge=1, le=10000, description="samples of the scenario's sample time per step "
                               "(10: a 10 ms control period at the shipped 1 ms, 100 Hz, the rate tilt-rotor NMPC "
                               "flies at; 1 made 25,000-step episodes that a discount of 0.99 saw 0.1 s of)")
    horizon: int = Field(2, ge=0, le=100, description="reference samples ahead in the observation")
    previous_action: StrictBool = Field(False, description="append the last action to the observation")
    residual_scale: Vec8 = Field((2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.1, 0.1),
                                 description="N (x, y, z), N m (phi, theta, psi, q1, q2) at a = 1")
    wrench_scale: Vec8 = Field((10.0, 10.0, 10.0, 1.0, 1.0, 1.0, 0.5, 0.5),
                               description="N (x, y, z), N m (phi, theta, psi, q1, q2) at a = 1")
    torque_scale: float = Field(1.0, gt=0, description="N m: joint torque at a = 1 where the scenario sets no limit")
    max_position_error: float = Field(2.0, gt=0, description="m: terminate when |p_d - p| exceeds it")
    reward: RewardWeights = Field(default_factory=RewardWeights)
    changes: dict[str, object] = Field(default_factory=dict, description="scenario fields changed once, by dotted "
                                       "path (Scenario.with_changes): {'duration': 5.0} (the scenario's rms_windows past a new duration "
                                       "are dropped: the environments do not use them)")
    start_spread: Vec8 = Field((0.3, 0.3, 0.3, 0.1, 0.1, 0.3, 0.1, 0.1), description=(
        "m (x, y, z), rad (phi, theta, psi, q1, q2): half-widths of a uniform offset drawn from the seed at every "
        "reset and added to the plant's start (the controller and the actuators start as the scenario's, as "
        "after a kick); zeros: the scenario's start, and run_scenario with the episode's seed is the episode"))
    randomize: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="scenario fields drawn uniformly from [low, high] at every reset, by "
        "dotted path: {'payload.mass': (0.02, 0.3), 'plant.body.mass': (1.1, 1.3)}")

    def scales_positive(self):
        self.reward.check_early_end()
        if min(self.start_spread) < 0 or not all(v < float("inf") for v in self.start_spread):
            raise ConfigError(f"start_spread: every entry must be finite and >= 0, got {self.start_spread}")
        for name in ("residual_scale", "wrench_scale"):
            if min(getattr(self, name)) <= 0:
                raise ConfigError(f"{name}: every entry must be > 0, got {getattr(self, name)}")
        for path, (low, high) in self.randomize.items():
            if not low <= high:
                raise ConfigError(f"randomize.{path}: need low <= high, got ({low}, {high})")


def env_config(**options):
    """:class:`EnvConfig` of keyword options; ConfigError names the option and the reason."""
    from ..config import format_validation_error

    try:
        config = EnvConfig(**options)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, "environment")) from None
    config.scales_positive()
    return config


def term_size(term, horizon, n_action):
    """The size of an :data:`OBSERVATION` term."""
    if term.size == "horizon":
        return 8 * horizon
    if term.size == "action":
        return n_action
    return term.size


def observation_size(config, n_action):
    """Entries of the observation of ``config`` with actions of ``n_action`` entries."""
    return sum(term_size(term, config.horizon, n_action) for name, term in OBSERVATION.items()
               if name != "previous_action" or config.previous_action)


def observation_bounds(config, n_action):
    """The bound (n,) of each observation entry's magnitude (:data:`OBSERVATION`'s ``bound``): the
    observation space is ``[-bound, bound]``, and the step clips every entry there (a NaN of a state
    that blew up becomes 0), so that every observation is finite and inside its space."""
    out = []
    for name, term in OBSERVATION.items():
        if name != "previous_action" or config.previous_action:
            bound = 2.0 * config.max_position_error if term.bound == "box" else float(term.bound)
            out += [bound] * term_size(term, config.horizon, n_action)
    return np.array(out, dtype=float)


def observation_names(config, n_action):
    """A label per observation entry (``position_error_B[0]`` ...), in order."""
    out = []
    for name, term in OBSERVATION.items():
        if name != "previous_action" or config.previous_action:
            out += [f"{name}[{i}]" for i in range(term_size(term, config.horizon, n_action))]
    return out
