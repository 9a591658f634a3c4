"""The facts docs/benchmark.md and the README state about one controller's benchmark rows, printed from them.

    python tools/benchmark_facts.py bench-shipped-v2/rows.jsonl --controller adrc

Runs passed per tier and task, each tier's share, every run that did not pass (its draws and the judge's
reasons), and on the contact tasks the force and tool errors of the passed runs (median and largest), so
that a sentence about a result is read from the rows, not remembered.
"""

import argparse
import collections
import json
import statistics
from pathlib import Path


def load(path, controller):
    rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return [r for r in rows if r["controller"] == controller]


def facts(rows):
    """The lines of text of :mod:`tools.benchmark_facts` for one controller's ``rows``."""
    tiers, tasks = [], []
    passed, count = collections.Counter(), collections.Counter()
    for r in rows:
        for item, order in ((r["tier"], tiers), (r["task"], tasks)):
            if item not in order:
                order.append(item)
        count[(r["tier"], r["task"])] += 1
        passed[(r["tier"], r["task"])] += r["outcome"] == "pass"
    out = [f"passed {sum(passed.values())} of {len(rows)} ({100 * sum(passed.values()) / max(len(rows), 1):.1f} %)"]
    out.append(f"{'':10}" + " ".join(f"{t[:7]:>7}" for t in tasks) + "   tier share")
    for tier in tiers:
        got = sum(passed[(tier, t)] for t in tasks)
        n = sum(count[(tier, t)] for t in tasks)
        out.append(f"{tier:10}" + " ".join(f"{passed[(tier, t)]:>7}" for t in tasks) + f"   {100 * got / n:.0f} %")
    worst = min(((passed[(ti, ta)] / count[(ti, ta)], ti, ta) for ti in tiers for ta in tasks if count[(ti, ta)]),
                default=None)
    if worst:
        out.append(f"worst cell: {worst[2]} on {worst[1]}, {100 * worst[0]:.0f} %")
    out.append("not passed:")
    for r in sorted((r for r in rows if r["outcome"] != "pass"), key=lambda r: (r["task"], r["tier"], r["seed_index"])):
        draws = ", ".join(f"{k[5:]}={v:.3g}" for k, v in r.items() if k.startswith("draw:"))
        out.append(f"  {r['task']} {r['tier']} seed {r['seed_index']} {r['outcome']}: {r['reasons'][:160]} [{draws}]")
    out.append("contact tasks, passed runs (median; largest):")
    for task in tasks:
        for tier in tiers:
            ok = [r for r in rows if r["task"] == task and r["tier"] == tier and r["outcome"] == "pass"]
            parts = []
            for key, unit in (("m:force_rms_error_n", "N"), ("m:tangential_rms_m", "m"), ("m:peak_force_n", "N")):
                values = [r[key] for r in ok if isinstance(r.get(key), (int, float))]
                if values:
                    parts.append(f"{key[2:]} {statistics.median(values):.3g}; {max(values):.3g} {unit}")
            if parts:
                out.append(f"  {task} {tier} ({len(ok)} passed): " + ", ".join(parts))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rows", type=Path, help="a benchmark's rows.jsonl")
    parser.add_argument("--controller", default="adrc")
    args = parser.parse_args()
    print("\n".join(facts(load(args.rows, args.controller))))


if __name__ == "__main__":
    main()
