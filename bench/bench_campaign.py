"""Campaign throughput: runs per minute of the paper's tracking scenario with 1 and 2 local
workers and on a 2-worker Dask LocalCluster, and Dask's overhead per run, side by side.

Run: python bench/bench_campaign.py [--runs N]
"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path

CAMPAIGN = """
name = "bench"
base = "paper-tracking"
runs = {runs}
seed = 1
[[vary]]
field = "wind.amplitude.0"
distribution = "uniform"
low = 0.0
high = 3.0
"""


def main():
    parser = argparse.ArgumentParser(description="campaign throughput")
    parser.add_argument("--runs", type=int, default=40)
    args = parser.parse_args()
    from tiltquad.campaign import load_campaign, run_campaign
    from tiltquad.campaign.cluster import dask_client

    tmp = Path(tempfile.mkdtemp())
    try:
        path = tmp / "bench.toml"
        path.write_text(CAMPAIGN.format(runs=args.runs))
        plan = load_campaign(path)
        run_campaign(load_campaign(path, runs=2), tmp / "warm", jobs=2, progress=False)  # compile caches, IK
        rows = []
        for label, kwargs in (("local, 1 worker", {"jobs": 1}), ("local, 2 workers", {"jobs": 2})):
            t0 = time.perf_counter()
            run_campaign(plan, tmp / label.replace(" ", "_").replace(",", ""), progress=False, **kwargs)
            rows.append((label, time.perf_counter() - t0))
        client = dask_client(local_workers=2)
        try:
            run_campaign(load_campaign(path, runs=2), tmp / "dask_warm", client=client, progress=False)
            t0 = time.perf_counter()
            run_campaign(plan, tmp / "dask", client=client, progress=False)
            rows.append(("Dask LocalCluster, 2 workers", time.perf_counter() - t0))
        finally:
            cluster = client.cluster
            client.close()
            cluster.close()
        print(f"{'executor':32s} {'wall s':>8s} {'runs/min':>9s}")
        for label, wall in rows:
            print(f"{label:32s} {wall:8.2f} {args.runs * 60 / wall:9.0f}")
        local2, dask2 = rows[1][1], rows[2][1]
        print(f"Dask overhead per run against the local pool: {(dask2 - local2) / args.runs * 1e3:.1f} ms "
              f"(each worker solves the helix IK once, about 1 s, then reuses it)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
