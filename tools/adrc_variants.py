"""Score variants of the shipped ADRC (examples/adrc-benchmark.toml) side by side on a suite's tuning seeds.

Each variant is a name and the fields it changes, ``[controller]`` or ``[force_control]``:

    python tools/adrc_variants.py --suite v2 --seed-start 1000 --seeds 20 --task push --tier slow \
        --variant shipped --variant "kd35:controller.kd=[16,16,16,12,12,12,35,35]" \
        --variant "nolead:force_control.reaction_lead=0.0" --out /tmp/variants

It writes one controller file per variant into --out, runs ``tiltquad benchmark`` on them (resumable, as the
benchmark is) and prints runs passed per tier and task. Tune on seeds from 1000 on; the scored seeds are
0-19 (docs/benchmark.md). The measurements of docs/adrc.md were taken with it.
"""

import argparse
import collections
import json
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "examples" / "adrc-benchmark.toml"


def _value(text):
    """A TOML value (a number, an array, a quoted string, true or false) or, failing that, a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def variant_file(spec, folder):
    """Write the controller file of ``NAME[:section.field=value;...]`` into ``folder``; its path."""
    name, _, changes = spec.partition(":")
    data = tomllib.loads(SHIPPED.read_text())
    data["name"] = name
    for change in filter(None, changes.split(";")):
        key, _, text = change.partition("=")
        section, _, field = key.strip().partition(".")
        if section not in ("controller", "force_control") or not field:
            sys.exit(f"adrc_variants: {change!r}: expected controller.FIELD=VALUE or force_control.FIELD=VALUE")
        data[section][field] = _value(text.strip())
    lines = [f"name = {_toml(data['name'])}"]
    for section in ("controller", "force_control"):
        lines.append(f"\n[{section}]")
        lines += [f"{k} = {_toml(v)}" for k, v in data[section].items()]
    path = folder / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def table(rows_path):
    """Runs passed per controller, tier and task, as text."""
    passed = collections.Counter()
    seen = set()
    tiers, tasks = [], []
    for line in rows_path.read_text().splitlines():
        r = json.loads(line)
        key = (r["controller"], r["tier"], r["task"])
        seen.add(key)
        passed[key] += r["outcome"] == "pass"
        for item, order in ((r["tier"], tiers), (r["task"], tasks)):
            if item not in order:
                order.append(item)
    out = []
    for c in sorted({k[0] for k in seen}):
        total = sum(v for k, v in passed.items() if k[0] == c)
        out.append(f"{c}: {total} passed")
        out.append("  " + " " * 9 + " ".join(f"{t[:7]:>7}" for t in tasks))
        for tier in tiers:
            cells = [f"{passed[(c, tier, t)]:>7}" if (c, tier, t) in seen else " " * 7 for t in tasks]
            out.append(f"  {tier:<9}" + " ".join(cells))
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", action="append", required=True,
                        help="NAME or NAME:section.field=value;section.field=value (repeat for more)")
    parser.add_argument("--suite", default="v2")
    parser.add_argument("--seed-start", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--task", action="append", default=[])
    parser.add_argument("--tier", action="append", default=[])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.seed_start < 20:
        print("adrc_variants: warning: seeds below 20 are the scored ones; tune on others (--seed-start 1000)")
    args.out.mkdir(parents=True, exist_ok=True)
    files = [variant_file(spec, args.out) for spec in args.variant]
    cmd = [sys.executable, "-m", "tiltquad", "benchmark", "--suite", args.suite, "--seed-start", str(args.seed_start),
           "--seeds", str(args.seeds), "--jobs", str(args.jobs), "--out", str(args.out / "runs")]
    for f in files:
        cmd += ["--controller", str(f)]
    for t in args.task:
        cmd += ["--task", t]
    for t in args.tier:
        cmd += ["--tier", t]
    done = subprocess.run(cmd)
    if done.returncode not in (0, 1):
        sys.exit(done.returncode)
    print(table(args.out / "runs" / "rows.jsonl"))


if __name__ == "__main__":
    main()
