"""Wall time and real-time factor of each run of the paper study, one process, side by side.

Run: python bench/bench_runs.py [--jobs N]
Prints a table: run, simulated seconds, wall seconds, real-time factor (simulated / wall),
and the inverse-kinematics time of the tracking reference.
"""

import argparse
import time

from tiltquad.scenarios.assemble import run_scenario, tabulate_reference
from tiltquad.studies.study import scenario_for, study_specs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each (best wall time is kept)")
    args = parser.parse_args()
    rows = []
    start = time.perf_counter()
    table = tabulate_reference(scenario_for(study_specs()[-1]))
    ik_wall = time.perf_counter() - start
    rows.append(("IK reference (tracking, 22501 samples)", float("nan"), ik_wall))
    for spec in study_specs():
        scenario = scenario_for(spec)
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = run_scenario(scenario, reference=table if spec.scenario == "tracking" else None)
            best = min(best, time.perf_counter() - t0)
            assert result.ok, result.message
        rows.append((spec.run_id, scenario.duration, best))
    print(f"{'run':40s} {'simulated s':>12s} {'wall s':>8s} {'real-time factor':>17s}")
    for name, sim, wall in rows:
        rtf = sim / wall if sim == sim else float("nan")
        print(f"{name:40s} {sim:12.1f} {wall:8.2f} {rtf:17.2f}")
    total = sum(r[2] for r in rows)
    print(f"{'total (serial)':40s} {'':12s} {total:8.2f}")


if __name__ == "__main__":
    main()
