"""The benchmark's cost: a suite for one controller (v1: 7 tasks x 3 tiers x 20 seeds = 420 runs; v2: 7 x 7 x 20
= 980) on 2 local workers, warm (compiled code cached), and the cost of a run per task, serially, side by side.

Run: python bench/bench_benchmark.py [--suite v1|v2] [--controller bc] [--seeds 20] [--jobs 2]
"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path


def main():
    parser = argparse.ArgumentParser(description="benchmark suite throughput")
    parser.add_argument("--suite", default="v1")
    parser.add_argument("--controller", default="bc")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    from tiltquad.benchmark import BenchmarkPlan, run
    from tiltquad.benchmark.plan import benchmark_row

    tmp = Path(tempfile.mkdtemp())
    try:
        run([args.controller], tmp / "warm", suite=args.suite, seeds=1, jobs=args.jobs, progress=False,
            report=False)  # compile caches
        start = time.perf_counter()
        plan = BenchmarkPlan([args.controller], suite=args.suite, seeds=args.seeds)
        planned = time.perf_counter() - start
        start = time.perf_counter()
        summary = run(plan, tmp / "suite", jobs=args.jobs, progress=False)
        wall = time.perf_counter() - start
        per_task = []
        for k, task in enumerate(plan.tasks):
            t0 = time.perf_counter()
            for r in range(len(plan.tiers)):
                benchmark_row(plan.task(plan.run_id(0, k, r, 1)))
            per_task.append((task, (time.perf_counter() - t0) / len(plan.tiers),
                             plan.suite.tasks[task].base.duration))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    runs = plan.n_runs
    print(f"{'what':52s} {'wall s':>8s} {'runs/min':>9s}")
    print(f"{'plan (validate every task x tier)':52s} {planned:8.2f}")
    print(f"{f'suite {plan.suite.version}, {args.controller}, {runs} runs, {args.jobs} workers (report included)':52s} "
          f"{wall:8.1f} {60 * runs / wall:9.0f}")
    print(f"  passed {summary['ranking'][0]['passed']}/{runs}")
    print(f"\n{'task (one run per tier, serial, mean)':40s} {'wall s':>8s} {'x real time':>12s}")
    for task, seconds, duration in per_task:
        print(f"{task:40s} {seconds:8.3f} {duration / seconds:12.0f}")


if __name__ == "__main__":
    main()
