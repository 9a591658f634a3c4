"""Regenerate the shipped controllers' table in docs/benchmark.md from a fresh benchmark run.

    .venv/bin/python tools/benchmark_table.py [--suite v1|v2] [--out DIR] [--jobs N] [--force-new]

runs ``tiltquad benchmark`` with the shipped controllers (BC, BSTSMC, the conditioned BSTSMC, SMC, the
contact tasks with the default hybrid loop around each; and the ADRC as examples/adrc-benchmark.toml
gives it, with its own hybrid loop's gains) on the suite's default seeds (``--suite``, v1 by
default) into DIR (default bench-shipped/, bench-shipped-v2/ for v2; resumable; after a controller file changed, ``--force-new`` sets the old runs aside),
then replaces the text between that suite's table markers of docs/benchmark.md
with the report's ranked tables and its outcome table. Nothing in the table is typed by hand.
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ["bc", "bstsmc", "bstsmc-conditioned", "smc", "examples/adrc-benchmark.toml"]  # relative to ROOT


def markers(suite):
    """The lines between which docs/benchmark.md holds ``suite``'s table (v1's kept their first spelling)."""
    name = "" if suite == "v1" else f" {suite}"
    return f"<!-- benchmark table{name}: begin -->", f"<!-- benchmark table{name}: end -->"


def table_text(summary, made_by, command, suite="v1"):
    """The text between ``suite``'s markers: what made it, then the report's ranking, its tables per tier and its outcome table."""
    from tiltquad.benchmark.report import outcome_table, overall_table, ranked_tables
    from tiltquad.report.render import markdown
    from tiltquad.report.tables import Section

    BEGIN, END = markers(suite)
    body = markdown("x", [Section("x", tables=[overall_table(summary), *ranked_tables(summary), outcome_table(summary)])])
    body = body.split("## x", 1)[1].strip()
    return (f"{BEGIN}\n\nSuite {summary['suite']}, tiltquad {summary['tiltquad']}, {summary['seeds']} seeds per task "
            f"and tier (seed indices {summary['seed_start']}-{summary['seed_start'] + summary['seeds'] - 1}), "
            f"{sum(r['runs'] for r in summary['ranking'])} runs; made by `{made_by}` "
            f"(the same runs as `{command}`).\n\n{body}\n\n{END}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="v1", choices=["v1", "v2"])
    parser.add_argument("--out", default=None, help="default: bench-shipped/ (v1), bench-shipped-v2/ (v2)")
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--force-new", action="store_true",
                        help="start afresh in --out when it holds other runs (a controller file changed)")
    args = parser.parse_args()
    from tiltquad.benchmark import BenchmarkPlan, run
    from tiltquad.core.errors import ConfigError

    import os

    os.chdir(ROOT)  # the controller file is named relative to the repository, as the command below shows it
    out = args.out or str(ROOT / ("bench-shipped" if args.suite == "v1" else f"bench-shipped-{args.suite}"))
    plan = BenchmarkPlan(CONTROLLERS, suite=args.suite)
    try:
        summary = run(plan, out, jobs=args.jobs, force_new=args.force_new)
    except ConfigError as exc:  # e.g. the folder holds the runs of an older controller file
        print(f"benchmark_table: {exc}", file=sys.stderr)
        sys.exit(2)
    suite_flag = "" if args.suite == "v1" else f"--suite {args.suite} "
    command = f"tiltquad benchmark {suite_flag}" + " ".join(f"--controller {c}" for c in CONTROLLERS) + " --out DIR"
    made_by = "python tools/benchmark_table.py" + (f" --suite {args.suite}" if suite_flag else "")
    text = table_text(summary, made_by, command, args.suite)
    doc = ROOT / "docs" / "benchmark.md"
    old = doc.read_text()
    BEGIN, END = markers(args.suite)
    if BEGIN not in old or END not in old:
        sys.exit(f"{doc}: no table markers ({BEGIN} ... {END})")
    head, rest = old.split(BEGIN, 1)
    doc.write_text(head + text + rest.split(END, 1)[1])
    print(f"wrote the table into {doc}")


if __name__ == "__main__":
    main()
