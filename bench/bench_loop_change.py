"""The compiled tracking run's time, for comparing two checkouts of the loop in alternating processes.

Run: python bench/bench_loop_change.py [--repeat R]   (under each checkout's PYTHONPATH; see docs/testing.md)

Prints the best wall time of R runs of the paper's 22.5 s tracking run (BSTSMC, wind, RK4 at 1 kHz) on
the compiled loop, its reference tabulated once outside the timing.
"""

import argparse
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    import tiltquad
    from tiltquad.scenarios.assemble import run_scenario, tabulate_reference
    from tiltquad.studies.study import RunSpec, scenario_for

    sc = scenario_for(RunSpec("tracking", "bstsmc", True))
    table = tabulate_reference(sc)
    run_scenario(sc, reference=table, backend="compiled")  # compile or load
    best = min(_timed(run_scenario, sc, table) for _ in range(args.repeat))
    print(f"{tiltquad.__file__}: compiled tracking best of {args.repeat}: {best:.4f} s")


def _timed(run_scenario, sc, table):
    began = time.perf_counter()
    res = run_scenario(sc, reference=table, backend="compiled")
    assert res.ok
    return time.perf_counter() - began


if __name__ == "__main__":
    main()
