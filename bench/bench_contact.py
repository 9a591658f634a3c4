"""What contact costs: contact-push (15 s, RK4 with 2 steps per 1 ms sample, the hybrid loop) on the
compiled path and on the Python path, beside the same run without the wall (no contact, no force
loop), in one process.

Run: python bench/bench_contact.py [--python-seconds 1.0]
"""

import argparse
import time


def best_of(fn, rounds):
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python-seconds", type=float, default=1.0, help="simulated seconds on the Python path")
    args = parser.parse_args()

    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario

    push = scenarios.load("contact-push")
    free = push.with_changes(contact={"surfaces": []}, force_control={"kind": "none"})
    short = push.with_changes({"duration": args.python_seconds})
    short_free = free.with_changes({"duration": args.python_seconds})
    for sc in (push, free):  # compiled (or loaded) outside the timings, the kernels Python calls too
        for backend in ("compiled", "python"):
            run_scenario(sc.with_changes({"duration": 0.01}), backend=backend)
    rows = []
    for what, sc, backend, rounds in (("contact-push, compiled", push, "compiled", 5),
                                      ("no wall, compiled", free, "compiled", 5),
                                      ("contact-push, Python + Pinocchio", short, "python", 1),
                                      ("no wall, Python + Pinocchio", short_free, "python", 1)):
        wall = best_of(lambda: run_scenario(sc, backend=backend), rounds)
        rows.append((what, sc.duration, wall))
    print(f"python bench/bench_contact.py   (RK4, 2 steps per 1 ms sample; warm; best of 5 compiled, 1 Python)")
    print(f"{'what':40s} {'sim s':>7s} {'wall s':>8s} {'x real time':>12s}")
    for what, sim, wall in rows:
        print(f"{what:40s} {sim:7.1f} {wall:8.3f} {sim / wall:12.1f}")
    c, f, p = rows[0][2] / rows[0][1], rows[1][2] / rows[1][1], rows[2][2] / rows[2][1]
    print(f"contact's cost on the compiled path: {c / f:.2f}x the run without it; Python / compiled: {p / c:.0f}x")


if __name__ == "__main__":
    main()
