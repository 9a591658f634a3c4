"""``tiltquad reproduce``: the paper's study, and its summary table."""

from pathlib import Path


def cmd_reproduce(args):
    from ..core.folders import prepare_dir
    from ..studies.study import Storage, reproduce

    prepare_dir(args.out)
    doc = reproduce(args.out, jobs=args.jobs, set_name=args.set, storage=Storage(args.precision, args.csv)).doc
    print(summary_table(doc))
    print(f"\nreport: {Path(args.out) / 'report.html'}  (also report.md, results.json, runs/)")
    # every run was computed: a run that stopped early is a finding of the study (named in the
    # report and results.json), not a failure of the command
    return 0


def summary_table(doc):
    """A plain-text summary of a study's results.json document."""
    from ..sim.result import COORDS

    width = max([28] + [len(r["id"]) + 1 for r in doc["runs"]])
    lines = [f"{'run':{width}s} {'status':12s} {'wall s':>7s}  measures"]
    for r in doc["runs"]:
        status = r["status"].split(":")[0]
        if "settling_time_s" in r:
            st = r["settling_time_s"]
            pos = [st[k] for k in "xyz"]
            what = "settling x,y,z: " + ", ".join("n/a" if v is None else f"{v:.3f}" for v in pos) + " s"
        elif "rms_e1" in r:
            what = "  ".join(f"RMS {w}: max {max(v):.2e}" for w, v in r["rms_e1"].items())
        else:
            what = r.get("message", "")
        lines.append(f"{r['id']:{width}s} {status:12s} {r.get('wall_s', 0):7.1f}  {what}")
    runs = {(r["scenario"], r["controller"]): r for r in doc["runs"] if r["wind"]}
    bc, st = runs.get(("tracking", "bc"), {}).get("rms_e1"), runs.get(("tracking", "bstsmc"), {}).get("rms_e1")
    if bc and st:
        lines.append("\nTable III (with wind), ours:")
        lines.append(f"{'':12s}" + "".join(f"{f'{c} {w}':>22s}" for c in ("BC", "BSTSMC") for w in bc))
        for i, name in enumerate(COORDS):
            vals = [bc[w][i] for w in bc] + [st[w][i] for w in st]
            lines.append(f"e1({i + 1}) {name:5s}" + "".join(f"{v:22.3e}" for v in vals))
    return "\n".join(lines)


