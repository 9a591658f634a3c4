"""Every signal of a fixed set of runs, hashed: the check that a change to the loop left the runs as they were.

    .venv/bin/python tools/signal_digest.py > before.txt     # on the commit before the change
    .venv/bin/python tools/signal_digest.py > after.txt      # on the change
    diff before.txt after.txt                                 # only added signals may show

The runs: the paper and realistic study sets (every controller, with and without wind), the decoupling
and contact runs of both sets, a few benchmark v2 runs on the sensing tiers (noise, delay, mismatch, the
ADRC and the BC) and environment episodes (the three action modes, fixed seeds). One line per run and
signal: ``run signal sha256-of-its-bytes``, so that a diff names what changed; the last line hashes them all.
"""

import argparse
import hashlib
import sys

import numpy as np


def _runs(quick):
    """(name, thunk returning a SimResult or a dict of arrays) of every run the digest covers."""
    from tiltquad.studies import study
    from tiltquad.scenarios.assemble import run_scenario

    out = []
    for set_name in ("paper", "realistic"):
        for spec in study.study_specs(set_name):
            out.append((f"study-{set_name}-{spec.run_id}", lambda s=spec: run_scenario(study.scenario_for(s))))
        for case in study.DECOUPLING:
            for c in study.SETS[set_name]["controllers"]:
                out.append((f"decoupling-{set_name}-{case}-{c}",
                            lambda a=(set_name, case, c): run_scenario(study._decoupling_scenario(*a))))
        for case in study.CONTACT:
            for loop, c in study.CONTACT_LOOPS:
                out.append((f"contact-{set_name}-{case}-{loop}-{c}",
                            lambda a=(set_name, case, loop, c): run_scenario(study.contact_scenario(*a))))
    out.extend(_benchmark_runs())
    out.extend(_episodes())
    return out[::7] if quick else out


def _benchmark_runs():
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.benchmark.plan import run_and_judge

    plan = BenchmarkPlan(["bc", "examples/adrc-benchmark.toml"], suite="v2", tasks=["step", "push", "write"],
                         tiers=["noisy", "mismatch", "slow"], seeds=1)
    out = []
    for rid in range(plan.n_runs):
        task = plan.task(rid)
        out.append((f"v2-{rid}", lambda t=task: run_and_judge(t)[1]))
    return out


def _episodes():
    def episode(mode, seed):
        from tiltquad.envs import TiltquadEnv

        env = TiltquadEnv("paper-tracking", action=mode)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        got = [obs]
        for _ in range(40):
            obs, reward, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape))
            got.extend([obs, np.array([reward, term, trunc], dtype=float)])
            if term or trunc:
                break
        return {"episode": np.concatenate([np.ravel(g) for g in got])}

    return [(f"env-{mode}-{seed}", lambda m=mode, s=seed: episode(m, s))
            for mode in ("residual", "wrench", "actuators") for seed in (0, 1)]


def _signals(result):
    if isinstance(result, dict):
        return result
    return {"status": np.frombuffer(f"{result.status} {result.message}".encode(), dtype=np.uint8),
            **{name: np.ascontiguousarray(value) for name, value in result.signals.items()}}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="every seventh run only")
    args = parser.parse_args()
    total = hashlib.sha256()
    for name, thunk in _runs(args.quick):
        for signal, value in sorted(_signals(thunk()).items()):
            digest = hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()[:16]
            line = f"{name} {signal} {digest}"
            total.update(line.encode())
            print(line)
        sys.stdout.flush()
    print(f"all {total.hexdigest()}")


if __name__ == "__main__":
    main()
