"""What the ADRC's lean and the force loop's reaction lead cost, side by side in one process (compiled, warm).

Run: python bench/bench_adrc.py [--repeat 5]

Rows: the shipped `realistic-tracking` (the ADRC, the constrained allocation) with and without the lean
(`lateral_margin` auto / 0), and v2's `write` run on the hardware tier (seed 0) with and without the lean
and the lead, each the best of --repeat runs; and the lean's capacity table, computed cold (once per robot
and process).
"""

import argparse
import time


def _best(fn, repeat):
    """bench_contact's best of ``repeat`` runs, after one that compiles and warms."""
    from bench_contact import best_of  # (bench/ is the script's folder, first on the path)

    fn()
    return best_of(fn, repeat)


def main():
    parser = argparse.ArgumentParser(description="the ADRC's additions, timed")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.control.adrc import _capacity_table, lateral_capacity
    from tiltquad.model.robot import Actuators, Rotors

    rows = []
    tracking = scenarios.load("realistic-tracking")
    for margin in ("auto", 0.0):
        sc = tracking.with_changes(controller={**tracking.controller.model_dump(), "lateral_margin": margin})
        rows.append((f"realistic-tracking, ADRC, lateral_margin={margin}", sc.duration,
                     _best(lambda sc=sc: run_scenario(sc), args.repeat)))
    plan = BenchmarkPlan(["examples/adrc-benchmark.toml"], suite="v2", seeds=1, tasks=["write"], tiers=["hardware"])
    write = plan.scenario_of(0)
    for margin, lead in (("auto", "auto"), (0.0, "auto"), ("auto", 0.0), (0.0, 0.0)):
        sc = write.with_changes(controller={**write.controller.model_dump(), "lateral_margin": margin},
                                force_control={**write.force_control.model_dump(), "reaction_lead": lead})
        rows.append((f"v2 write, hardware, seed 0: lateral_margin={margin}, reaction_lead={lead}", sc.duration,
                     _best(lambda sc=sc: run_scenario(sc), args.repeat)))
    _capacity_table.cache_clear()
    start = time.perf_counter()
    lateral_capacity(Rotors(), Actuators(alpha_min=-0.7, alpha_max=0.7))
    cold = time.perf_counter() - start

    base = rows[0][2]
    print(f"{'what':72s} {'wall s':>8s} {'x real time':>12s} {'ratio':>7s}")
    for name, duration, wall in rows:
        print(f"{name:72s} {wall:8.3f} {duration / wall:12.1f} {wall / base:7.2f}")
    print(f"{'the lean capacity table (72 directions x 9 yaws), cold':72s} {cold:8.3f}")


if __name__ == "__main__":
    main()
