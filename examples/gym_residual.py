"""Learning on top of a model-based law: a residual policy for the paper's helix, found by the cross-entropy method.

The environment is ``tiltquad/TrackHelix-v0`` in the ``"residual"`` mode: the paper's backstepping controller (BC) flies
the helix and the policy adds a generalized force to its F_QM (at most 2 N, 0.2 N m per entry) every
10 ms (``action_repeat=10``). Three policies are compared on the same seeds (common random numbers):
a zero residual (the controller alone), a random one, and a residual PD law per coordinate,
``a_i = clip(kp_i e_i + kd_i de_i + b_i)`` with ``e, de`` the observation's world-frame position,
attitude and joint errors and their rates (24 numbers), which the cross-entropy method searches:
each generation runs its whole population as one vector environment, one compiled call per step.
The learning curve goes to a PNG.

Run: python examples/gym_residual.py [--generations 12] [--population 24] [--out gym_residual.png]
(218 s on a 2-core machine once compiled; needs the 'gym' extra: pip install 'tiltquad[gym]').
"""

import argparse
import time

import numpy as np

#: The observation's blocks the policy reads (tiltquad.envs.OBSERVATION): errors in x, y, z (world frame),
#: phi, theta, psi, q1, q2 (m, rad), and their rates (m/s, rad/s).
E1_BLOCKS = (("position_error_W", 3), ("attitude_error", 3), ("joint_error", 2))
E2_BLOCKS = (("velocity_error_W", 3), ("attitude_rate_error", 3), ("joint_rate_error", 2))


def indices(names, blocks):
    """Positions in the observation of the entries of ``blocks`` (names from observation_names)."""
    return np.array([names.index(f"{block}[{i}]") for block, size in blocks for i in range(size)])
OPTIONS = dict(scenario="paper-tracking", action="residual", action_repeat=10, horizon=2, start_spread=(0.0,) * 8,
               changes={"controller": {"kind": "bc"}})


def returns(venv, policy, seed):
    """Each copy's return (sum of rewards) over one episode, every copy reset with the same seed.
    ``policy(obs)`` maps observations (N, n) to actions (N, 8)."""
    obs, _ = venv.reset(seed=[seed] * venv.num_envs)
    total = np.zeros(venv.num_envs)
    alive = np.ones(venv.num_envs, dtype=bool)
    while alive.any():
        action = policy(obs)
        action[~alive] = 0.0  # a copy whose episode ended flies the controller alone (no crash, no resets)
        obs, reward, terminated, truncated, _ = venv.step(action)
        total += np.where(alive, reward, 0.0)
        alive &= ~(terminated | truncated)
    return total


def residual_pd(params, e1, e2):
    """The policy ``a_i = clip(kp_i e_i + kd_i de_i + b_i, -1, 1)``, one parameter row (24,) = (kp, kd, b)
    per copy (N, 24); gains in action units per m or rad (per m/s or rad/s); ``e1, e2``: where the
    errors and their rates are in the observation."""

    def policy(obs):
        kp, kd, bias = params[:, :8], params[:, 8:16], params[:, 16:]
        return np.clip(kp * obs[:, e1] + kd * obs[:, e2] + bias, -1.0, 1.0).astype(np.float32)

    return policy


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=12)
    parser.add_argument("--population", type=int, default=24)
    parser.add_argument("--elites", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=None, help="s; shorter episodes (default: the scenario's)")
    parser.add_argument("--out", default="gym_residual.png")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import gymnasium
    import matplotlib.pyplot as plt

    import tiltquad.envs  # noqa: F401  (registers the environments)
    from tiltquad.envs.spaces import observation_names

    options = dict(OPTIONS)
    if args.duration is not None:
        options["changes"] = {**options["changes"], "duration": args.duration}
    pop = args.population
    venv = gymnasium.make_vec("tiltquad/TrackHelix-v0", num_envs=pop, vectorization_mode="vector_entry_point",
                              **options)
    names = observation_names(venv.unwrapped.config, 8)
    e1, e2 = indices(names, E1_BLOCKS), indices(names, E2_BLOCKS)
    episode_seed = args.seed
    start = time.perf_counter()
    zero = returns(venv, lambda obs: np.zeros((pop, 8), np.float32), episode_seed)[0]
    noise = np.random.default_rng(args.seed)
    rand = returns(venv, lambda obs: noise.uniform(-1, 1, (pop, 8)).astype(np.float32), episode_seed).mean()
    print(f"zero residual (the BC alone): return {zero:.3f}")
    print(f"random residual:                  return {rand:.3f} (mean of {pop})")

    rng = np.random.default_rng(args.seed + 1)
    # initial spread: gains of a few action units per cm (per 10 cm/s), small biases
    mean, std = np.zeros(24), np.r_[np.full(8, 30.0), np.full(8, 3.0), np.full(8, 0.05)]
    best_w, best = np.zeros(24), zero
    curve = []
    for g in range(args.generations):
        candidates = mean + std * rng.standard_normal((pop, 24))
        candidates[0] = mean  # the current mean is always evaluated: the search never forgets it
        scores = returns(venv, residual_pd(candidates, e1, e2), episode_seed)
        order = np.argsort(scores)[::-1]
        elites = candidates[order[: args.elites]]
        mean, std = elites.mean(axis=0), elites.std(axis=0) + 0.01 * std
        if scores[order[0]] > best:
            best, best_w = scores[order[0]], candidates[order[0]]
        curve.append((scores[order[0]], scores[order[: args.elites]].mean(), scores.mean()))
        print(f"generation {g + 1:2d}: best {curve[-1][0]:.3f}, elite mean {curve[-1][1]:.3f}, "
              f"population mean {curve[-1][2]:.3f}")
    best_pop = np.broadcast_to(best_w, (pop, 24)).copy()
    final = returns(venv, residual_pd(best_pop, e1, e2), episode_seed)[0]
    # the paper's wind is one deterministic sinusoid: try the policy under one it was not tuned on
    stronger = {**options["changes"], "wind.amplitude": [2.25, 1.2, 0.75], "wind.angular_frequency": 3.0}
    other_env = gymnasium.make_vec("tiltquad/TrackHelix-v0", num_envs=pop, vectorization_mode="vector_entry_point",
                                   **{**options, "changes": stronger})
    other = returns(other_env, residual_pd(best_pop, e1, e2), episode_seed)[0]
    other_zero = returns(other_env, lambda obs: np.zeros((pop, 8), np.float32), episode_seed)[0]
    took = time.perf_counter() - start
    print("best gains kp:", np.round(best_w[:8], 2), "kd:", np.round(best_w[8:16], 2))
    print(f"best residual PD: return {final:.3f} against {zero:.3f} for the controller alone "
          f"({final - zero:+.3f}); under a 1.5x stronger, slower wind it was not tuned on: {other:.3f} against "
          f"{other_zero:.3f} ({other - other_zero:+.3f})")
    print(f"{took:.0f} s in all")

    # cost = steps - return: what the errors, the effort and any crash took from the "alive" reward
    scenario = venv.unwrapped.maker.scenario
    steps = round(scenario.duration / (scenario.sample_time * OPTIONS["action_repeat"]))
    curve = steps - np.array(curve)
    fig, ax = plt.subplots(figsize=(7, 4))
    gens = np.arange(1, len(curve) + 1)
    ax.semilogy(gens, curve[:, 0], "o-", label="best of the generation")
    ax.semilogy(gens, curve[:, 1], "s--", label="elite mean")
    ax.axhline(steps - zero, color="k", lw=1, label="zero residual (the BC alone)")
    ax.axhline(steps - rand, color="tab:red", lw=1, ls=":", label="random residual")
    ax.set_xlabel("generation")
    ax.set_ylabel("cost = steps - return")
    ax.set_title("CEM on a residual PD law over the BC, TrackHelix-v0")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"learning curve: {args.out}")


if __name__ == "__main__":
    main()
