"""Gymnasium environments of the tilt-rotor aerial manipulator (extra ``gym``): ``import tiltquad.envs`` registers them.

=========================  ======================  ==================================================
id                         scenario (default)      task
=========================  ======================  ==================================================
``tiltquad/Hover-v0``      ``paper-stabilization``  reach and hold a pose in the paper's wind, drawn
``tiltquad/TrackHelix-v0`` ``paper-tracking``       the paper's tool helix in its wind, drawn
=========================  ======================  ==================================================

``gymnasium.make("tiltquad/TrackHelix-v0", scenario="my.toml", action="residual")`` makes one
(any scenario: robot, wind, actuators, payload, noise are the file's); ``gymnasium.make_vec(id,
num_envs=256, vectorization_mode="vector_entry_point")`` steps 256 in one compiled call. Options,
observation and reward: :mod:`tiltquad.envs.spaces`; a reward and ends of your own (``task=``):
:mod:`tiltquad.envs.tasks`; docs/envs.md.
"""

try:
    import gymnasium
except ImportError:  # pragma: no cover - the message is the point
    raise ImportError("tiltquad.envs needs the 'gym' extra: pip install 'tiltquad[gym]'") from None

from .env import TiltquadEnv, TiltquadVectorEnv
from .step import Outcome
from .spaces import OBSERVATION, REWARD, STEP_SIGNALS, EnvConfig
from .tasks import CompiledTask, ShippedTask, StepData, Task

#: The registered environments: id -> default scenario.
ENVIRONMENTS = {"tiltquad/Hover-v0": "paper-stabilization", "tiltquad/TrackHelix-v0": "paper-tracking"}

#: What the registered environments draw at every reset besides the start (``randomize``; pass
#: ``randomize={}`` for the paper's wind itself): the paper's sinusoidal wind with each axis's amplitude
#: drawn in [0, 2] times the paper's (1.5, 0.8, 0.5 N), so that different seeds meet different winds. A
#: reset with it took 11 ms against 10 ms without (``python bench/bench_env.py``).
WIND_DRAWS = {f"wind.amplitude.{i}": (0.0, 2.0 * a) for i, a in enumerate((1.5, 0.8, 0.5))}

for _id, _scenario in ENVIRONMENTS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point="tiltquad.envs.env:TiltquadEnv",
                           vector_entry_point="tiltquad.envs.env:TiltquadVectorEnv",
                           kwargs={"scenario": _scenario, "randomize": WIND_DRAWS}, disable_env_checker=False)

__all__ = ["CompiledTask", "ENVIRONMENTS", "WIND_DRAWS", "EnvConfig", "OBSERVATION", "Outcome", "REWARD", "STEP_SIGNALS", "ShippedTask",
           "StepData", "Task", "TiltquadEnv", "TiltquadVectorEnv"]
