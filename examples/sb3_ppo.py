"""Train Stable-Baselines3's PPO on a tiltquad environment and score it against the zero and the random action.

The vector environment goes to SB3 through its adapter (tiltquad.envs.sb3, the 'rl' extra:
`pip install 'tiltquad[rl]'`); observations and rewards are normalised by SB3's VecNormalize. The
scores are mean episode returns on held-out seeds (copies seeded from --eval-seed, never trained on):
the trained policy (deterministic), the zero action (in residual mode the scenario's own controller
alone; in wrench mode gravity's force at the start, open loop) and uniform random actions.
Run: python examples/sb3_ppo.py --mode wrench --steps 1000000
"""

import argparse
import time

import numpy as np


def episode_returns(env, policy, seed, rng):
    """One episode of every copy of ``env`` (an SB3 VecEnv) from ``seed``: the returns (N,) and lengths (N,)."""
    env.seed(seed)
    obs = env.reset()
    n = env.num_envs
    running, length = np.zeros(n), np.zeros(n, dtype=int)
    returns, lengths = np.full(n, np.nan), np.zeros(n, dtype=int)
    while np.isnan(returns).any():
        obs, rewards, dones, _ = env.step(policy(obs, rng))
        running += rewards
        length += 1
        first = dones & np.isnan(returns)
        returns[first], lengths[first] = running[first], length[first]
        running[dones], length[dones] = 0.0, 0
    return returns, lengths


def train_and_score(mode, steps, scenario="paper-stabilization", duration=5.0, n_envs=16, seed=0, eval_seed=10_000,
                    say=print):
    """Train PPO for ``steps`` environment steps in action mode ``mode``; returns a dict of mean returns on the
    held-out seeds ('ppo', 'zero', 'random') and the training time (s) and rate (steps/s)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from tiltquad.envs.sb3 import TiltquadSB3VecEnv

    def make():
        return TiltquadSB3VecEnv(n_envs, scenario, action=mode, changes={"duration": duration})

    env = VecNormalize(make(), gamma=0.99)
    env.seed(seed)
    model = PPO("MlpPolicy", env, n_steps=256, batch_size=1024, gamma=0.99, seed=seed, verbose=0,
                policy_kwargs={"log_std_init": -1.0})  # exploration noise of 0.37 of an action's range
    began = time.perf_counter()
    model.learn(steps)
    took = time.perf_counter() - began
    scoring = VecNormalize(make(), training=False, norm_reward=False)
    scoring.obs_rms = env.obs_rms  # the observations as the policy saw them in training
    d = scoring.action_space.shape[0]
    policies = {"ppo": lambda obs, rng: model.predict(obs, deterministic=True)[0],
                "zero": lambda obs, rng: np.zeros((n_envs, d)),
                "random": lambda obs, rng: rng.uniform(-1.0, 1.0, (n_envs, d))}
    out = {"train_s": took, "steps_per_s": steps / took}
    for name, policy in policies.items():
        returns, lengths = episode_returns(scoring, policy, eval_seed, np.random.default_rng(eval_seed))
        out[name], out[name + "_length"] = float(returns.mean()), float(lengths.mean())
        say(f"{mode:8s} {name:6s}: return {returns.mean():8.1f} +- {returns.std():5.1f}, {lengths.mean():5.0f} steps")
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=("residual", "wrench"), default="wrench")
    parser.add_argument("--steps", type=int, default=1_000_000, help="environment steps of training")
    args = parser.parse_args()
    if args.steps < 4096:
        parser.error("--steps: at least 4096 (one PPO update of 16 copies x 256 steps)")
    result = train_and_score(args.mode, args.steps)
    print(f"trained {args.steps} steps in {result['train_s']:.0f} s ({result['steps_per_s']:.0f} steps/s)")


if __name__ == "__main__":
    main()
