"""The NMPC's step task (and others) on tuning seeds for a few weight sets: how its defaults were chosen.

    .venv/bin/python tools/nmpc_weights.py [--task step] [--tier ideal --tier hardware] [--seeds 4]

Flies v2's task on the tuning seeds 1000.. (never the scored 0..19) for each candidate in CANDIDATES and
prints, per candidate, the runs passed and the largest roll/pitch and yaw excursions.
"""

import argparse

#: Candidate weights (the Config's fields), each from a rule rather than a search: Bryson's (1 / the largest
#: acceptable value) for the inputs, the position's weight lowered so that a 1 m step is a transient, not an
#: error to remove at any cost.
CANDIDATES = {
    "first": {"w_position": 30.0, "w_tilt": 1.0, "w_speed": 1.0},
    "defaults": {},
    "bryson inputs": {"w_tilt": 3.0, "w_speed": 2.0},
    "bryson inputs, position 10": {"w_tilt": 3.0, "w_speed": 2.0, "w_position": 10.0},
    "bryson inputs, position 10, attitude 50": {"w_tilt": 3.0, "w_speed": 2.0, "w_position": 10.0, "w_attitude": 50.0},
    "bryson inputs, position 10, attitude 100": {"w_tilt": 3.0, "w_speed": 2.0, "w_position": 10.0,
                                                 "w_attitude": 100.0},
    "bryson inputs, position 5": {"w_tilt": 3.0, "w_speed": 2.0, "w_position": 5.0},
    # the disturbance estimate's gain per 10 ms update: its bandwidth beta / T, 20 rad/s at 0.2, against
    # the noise it differentiates (the noisy tier)
    "disturbance gain 0.1": {"disturbance_gain": 0.1},
    "disturbance gain 0.05": {"disturbance_gain": 0.05},
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", action="append")
    parser.add_argument("--tier", action="append")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--only", action="append", help="candidate names to fly (default: all)")
    args = parser.parse_args()
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.benchmark.plan import run_and_judge

    for name, fields in CANDIDATES.items():
        if args.only and name not in args.only:
            continue
        spec = "nmpc" + (":" + ",".join(f"{k}={v}" for k, v in fields.items()) if fields else "")
        plan = BenchmarkPlan([spec], suite="v2", tasks=args.task or ["step"], tiers=args.tier or ["ideal", "hardware"],
                             seeds=args.seeds, seed_start=1000)
        rows = [run_and_judge(plan.task(i))[0] for i in range(plan.n_runs)]
        passed = sum(r["outcome"] == "pass" for r in rows)
        tilt = max(r.get("m:tilt_max_deg", 0.0) or 0.0 for r in rows)
        yaw = max(r.get("m:yaw_max_deg", 0.0) or 0.0 for r in rows)
        print(f"{name:42s} {passed:3d}/{len(rows)} passed; worst roll/pitch {tilt:5.1f} deg, yaw {yaw:5.1f} deg", flush=True)
        for r in rows:
            if r["outcome"] != "pass":
                print(f"    {r['task']} {r['tier']} {r['seed_index']}: {r.get('reasons')}")


if __name__ == "__main__":
    main()
