"""Environment steps per second: one TiltquadEnv (through gymnasium.make's wrappers, and bare) and a
vector of N copies in one compiled call, the paper's helix at 1 kHz (action_repeat 1), side by side; then
the shipped reward against a task of one's own, in Python and compiled (examples/env_task.py).

Run: python bench/bench_env.py [--num-envs 256] [--seconds 3]
"""

import argparse
import time

import numpy as np


def stepper(env, action):
    """One step of ``env``, resetting it when its episode ends (a single env's episode of 22 500 steps
    ends within a round)."""

    def step():
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return step


def rate(step, seconds):
    """Calls per second of ``step()`` over about ``seconds`` (best of three rounds)."""
    n = 200
    while True:  # size a round to about a third of the time
        start = time.perf_counter()
        for _ in range(n):
            step()
        took = time.perf_counter() - start
        if took > seconds / 6:
            break
        n *= 2
    best = 0.0
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(n):
            step()
        best = max(best, n / (time.perf_counter() - start))
    return best


def main():
    parser = argparse.ArgumentParser(description="environment steps per second")
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    import gymnasium

    import tiltquad.envs  # noqa: F401  (registers the environments)
    from tiltquad.envs import TiltquadEnv

    rows = []
    for mode in ("residual", "wrench", "actuators"):
        env = gymnasium.make("tiltquad/TrackHelix-v0", action=mode, action_repeat=1)
        env.reset(seed=0)
        zero = np.zeros(env.action_space.shape, np.float32)
        rows.append((f"single env, gymnasium.make, {mode}", rate(stepper(env, zero), args.seconds), 1))
    bare = TiltquadEnv("paper-tracking", action_repeat=1)
    bare.reset(seed=0)
    zero = np.zeros(8, np.float32)
    rows.append(("single env, bare, residual", rate(stepper(bare, zero), args.seconds), 1))
    n = args.num_envs
    venv = gymnasium.make_vec("tiltquad/TrackHelix-v0", num_envs=n, vectorization_mode="vector_entry_point",
                            action_repeat=1)
    start = time.perf_counter()
    venv.reset(seed=0)
    reset_s = (time.perf_counter() - start) / n
    zeros = np.zeros((n, 8), np.float32)
    rows.append((f"vector env, {n} copies, residual", rate(lambda: venv.step(zeros), args.seconds) * n, n))
    print(f"{'what (paper helix, 1 kHz: action_repeat 1)':46s} {'env steps/s':>12s} {'x real time':>12s}")
    for label, steps, copies in rows:
        print(f"{label:46s} {steps:12.0f} {steps * 1e-3:12.1f}")
    print(f"a reset costs {reset_s * 1e3:.1f} ms a copy (a new episode: wind, noise, controller state, packs)")
    # the start's offset (start_spread) against none, resets alternated in this process (the machine is noisy)
    kicked, still = TiltquadEnv("paper-tracking"), TiltquadEnv("paper-tracking", start_spread=(0.0,) * 8)
    times = {"default start_spread": [], "start_spread zero": []}
    for k in range(60):
        for label, env in (("default start_spread", kicked), ("start_spread zero", still)):
            start = time.perf_counter()
            env.reset(seed=k)
            times[label].append(time.perf_counter() - start)
    # the registered environments draw the wind at every reset (tiltquad.envs.WIND_DRAWS): against no draw
    drawn = gymnasium.make("tiltquad/Hover-v0").unwrapped
    fixed = gymnasium.make("tiltquad/Hover-v0", randomize={}).unwrapped
    times.update({"Hover-v0, wind drawn": [], "Hover-v0, randomize={}": []})
    for k in range(60):
        for label, env in (("Hover-v0, wind drawn", drawn), ("Hover-v0, randomize={}", fixed)):
            start = time.perf_counter()
            env.reset(seed=k)
            times[label].append(time.perf_counter() - start)
    for label, ts in times.items():
        print(f"single env reset, {label:22s} median {np.median(ts) * 1e3:.2f} ms")
    tasks(args)


def tasks(args):
    """The shipped reward against a task of one's own (examples/env_task.py's level hover, in Python and
    compiled): single env and vector env, rounds alternated in this process (the machine is noisy)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    from env_task import LevelHover, compiled_level_hover

    from tiltquad.envs import TiltquadEnv, TiltquadVectorEnv

    made = {"shipped reward": None, "Python task": LevelHover(), "compiled task": compiled_level_hover()}
    n = args.num_envs
    rounds = {}
    for label, task in made.items():
        env = TiltquadEnv("paper-stabilization", action="wrench", task=task, start_spread=(0.0,) * 8)
        env.reset(seed=0)
        venv = TiltquadVectorEnv(n, "paper-stabilization", action="wrench", task=task, start_spread=(0.0,) * 8)
        venv.reset(seed=0)
        zeros = np.zeros((n, 8))
        rounds[label] = (stepper(env, np.zeros(8)), lambda venv=venv, zeros=zeros: venv.step(zeros))
    rates = {label: ([], []) for label in made}
    for _ in range(3):
        for label, (single, vector) in rounds.items():
            rates[label][0].append(rate(single, args.seconds / 3))
            rates[label][1].append(rate(vector, args.seconds / 3) * n)
    base = [max(r) for r in rates["shipped reward"]]
    print(f"\n{'task (paper stabilisation, wrench mode, zero action)':52s} {'single env steps/s':>18s} {'ratio':>6s} "
          f"{f'vector ({n}) steps/s':>20s} {'ratio':>6s}")
    for label, (single, vector) in rates.items():
        s1, v1 = max(single), max(vector)
        print(f"{label:52s} {s1:18.0f} {s1 / base[0]:6.2f} {v1:20.0f} {v1 / base[1]:6.2f}")


if __name__ == "__main__":
    main()
