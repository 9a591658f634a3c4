"""The NMPC's solve time per update, at horizons 10 and 20, on ideal and hardware-like actuators.

Run: python bench/bench_nmpc.py [--duration S]

Prints one table: per horizon and actuators, the median, 95th percentile and largest wall time of one
update (the QP's build and solve, the model's M and h, the trim), over a run of the paper's stabilization
(a 1 m, 15 deg, 45 deg-yaw step; no wind) at the law's 10 ms period, and the run's final position error.
Each run is in this process, one after the other: compare rows of one table, not of two machines.
"""

import argparse

import numpy as np


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    args = parser.parse_args()
    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import run_scenario

    hardware = {"w_min": 100.0, "w_max": 900.0, "motor_time_constant": 0.03, "alpha_min": -0.7, "alpha_max": 0.7,
                "tilt_rate_max": 5.0, "servo_time_constant": 0.05, "torque_max": [1.5, 1.5]}
    base = scenarios.load("paper-stabilization").with_changes(duration=args.duration, wind={"kind": "none"})
    print(f"{'horizon':>7s} {'step s':>7s} {'actuators':10s} {'median ms':>10s} {'p95 ms':>8s} {'max ms':>8s} "
          f"{'solved':>7s} {'final |e_p| m':>14s}")
    for horizon, step in ((10, 0.1), (10, 0.05), (20, 0.05)):
        for name, acts in (("ideal", {}), ("hardware", hardware)):
            sc = base.with_changes(controller={"kind": "nmpc", "horizon": horizon, "step": step},
                                   robot={"actuators": acts} if acts else {})
            res = run_scenario(sc)
            s = res.s[res.signals["control_updated"][:, 0] == 1]
            ms = s[:, 0] * 1e3
            print(f"{horizon:7d} {step:7.2f} {name:10s} {np.median(ms):10.1f} {np.percentile(ms, 95):8.1f} "
                  f"{ms.max():8.1f} {s[:, 1].mean():7.0%} {np.linalg.norm(res.e1[-1, :3]):14.2e}")


if __name__ == "__main__":
    main()
