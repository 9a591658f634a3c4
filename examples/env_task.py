"""A learning task of your own on tiltquad's environments: what a step pays and when an episode ends.

The task here, "level hover": stay at the reference and keep the body level. A step pays 1, less a
bounded position cost and a bounded tilt cost (each at most 0.4, so a running step never pays less than
0.2 and ending early never pays), and the episode ends when the body tilts past 45 deg. It is written
twice, as a Python task on the batch's numpy arrays and as a compiled one, and both are flown:

    python examples/env_task.py

``python bench/bench_env.py`` puts their step rates beside the shipped reward's.
"""

import numpy as np

from tiltquad.envs import CompiledTask, Task, TiltquadEnv, TiltquadVectorEnv

#: The tilt (rad) past which an episode ends, and the scales (m, rad) of the bounded costs.
TILT_END = np.radians(45.0)
POSITION_SCALE, TILT_SCALE = 0.2, 0.3


class LevelHover(Task):
    """The task on numpy arrays: ``step.xi`` and ``step.x1d`` are (N, 8), one row per episode."""

    terms = ("alive", "position", "tilt")

    def reward(self, step, out):
        e2 = np.sum((step.x1d[:, :3] - step.xi[:, :3]) ** 2, axis=1)
        tilt2 = step.xi[:, 3] ** 2 + step.xi[:, 4] ** 2
        out[:, 0] = 1.0
        out[:, 1] = -0.4 * (1.0 - np.exp(-e2 / POSITION_SCALE ** 2))
        out[:, 2] = -0.4 * (1.0 - np.exp(-tilt2 / TILT_SCALE ** 2))

    def terminated(self, step):
        return np.hypot(step.xi[:, 3], step.xi[:, 4]) > TILT_END


def level_hover_reward(signals, action, outcome, out):
    """The same reward as Numba compiles it: ``signals`` (N, 32) holds xi (columns 0-7), dxi, x1d (16-23), dx1d."""
    for i in range(signals.shape[0]):
        e2 = 0.0
        for j in range(3):
            e2 += (signals[i, 16 + j] - signals[i, j]) ** 2
        tilt2 = signals[i, 3] ** 2 + signals[i, 4] ** 2
        out[i, 0] = 1.0
        out[i, 1] = -0.4 * (1.0 - np.exp(-e2 / POSITION_SCALE ** 2))
        out[i, 2] = -0.4 * (1.0 - np.exp(-tilt2 / TILT_SCALE ** 2))


def level_hover_ended(signals, action, outcome, ended):
    for i in range(signals.shape[0]):
        ended[i] = np.sqrt(signals[i, 3] ** 2 + signals[i, 4] ** 2) > TILT_END


def compiled_level_hover():
    return CompiledTask(level_hover_reward, terms=("alive", "position", "tilt"), terminated=level_hover_ended)


def fly(env, seed, policy):
    """One episode's return, steps and how it ended."""
    obs, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total, steps = total + reward, steps + 1
        if terminated or truncated:
            return total, steps, info["outcome"]


def main():
    for name, task in (("Python task", LevelHover()), ("compiled task", compiled_level_hover())):
        env = TiltquadEnv("paper-stabilization", action="wrench", changes={"duration": 5.0}, task=task)
        rng = np.random.default_rng(0)  # the same random actions for both: the two tasks pay alike
        policies = {"zero action": lambda obs: np.zeros(8), "random action": lambda obs: rng.uniform(-1, 1, 8)}
        for label, policy in policies.items():
            total, steps, outcome = fly(env, 1, policy)
            print(f"{name:14s} wrench mode, {label:13s}: return {total:7.2f} over {steps:3d} steps ({outcome})")
    venv = TiltquadVectorEnv(4, "paper-stabilization", changes={"duration": 5.0}, task=compiled_level_hover())
    venv.reset(seed=0)
    _, rewards, _, _, infos = venv.step(np.zeros((4, 8)))
    print("vector env, first step's terms:", {k: np.round(v, 4).tolist() for k, v in infos["reward_terms"].items()})


if __name__ == "__main__":
    main()
