"""Suite v1's rows of a few cells, run now, and their digest: the check that a change left v1's numbers as
they were (run it on the commit before and on the change; the digests must be equal).

    .venv/bin/python tools/v1_rows.py [--controller bc --controller examples/adrc-benchmark.toml]
                                      [--task push --task slide] [--tier ideal --tier hardware] [--seeds 2]

prints each row's outcome and score (repr: every bit) and the SHA-256 of the rows as JSON, without the
fields that name the code or the machine (none of a row's numbers do).
"""

import argparse
import hashlib
import json


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", action="append")
    parser.add_argument("--task", action="append")
    parser.add_argument("--tier", action="append")
    parser.add_argument("--seeds", type=int, default=2)
    args = parser.parse_args()
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.benchmark.plan import run_and_judge

    plan = BenchmarkPlan(args.controller or ["bc", "examples/adrc-benchmark.toml"], suite="v1",
                         tasks=args.task or ["hover", "helix", "payload", "push", "slide"],
                         tiers=args.tier or ["ideal", "hardware"], seeds=args.seeds)
    h = hashlib.sha256()
    for rid in range(plan.n_runs):
        row, _ = run_and_judge(plan.task(rid))
        h.update(json.dumps(row, sort_keys=True, default=repr).encode())
        print(f"{row['controller']:8s} {row['task']:8s} {row['tier']:9s} {row['seed_index']:3d} {row['outcome']:8s} "
              f"{row['score']!r}")
    print(f"{plan.n_runs} rows, sha256 {h.hexdigest()}")


if __name__ == "__main__":
    main()
