"""The ``tiltquad`` command.

Exit codes: 0 success; 1 a run stopped early (everything computed up to then is saved);
2 bad input, refused before any work (one line per problem on stderr, naming the file, the
field and the reason); 3 the command could not finish (a result it could not write where asked,
saved elsewhere and named; or an internal error, with the traceback behind ``--debug``);
130 interrupted; 141 the output pipe was closed by its reader (``tiltquad ... | head``: what was
computed is saved as usual, only the printing stopped).
"""

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from .errors import UserError


def require(module, extra, what):
    """Refuse (exit 2, before any work) a command that needs an optional extra that is not installed."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise UserError(f"{what} needs the '{extra}' extra: pip install -e '.[{extra}]' (or: pip install "
                        f"'tiltquad[{extra}]'); tools/reproduce.sh installs it")


class _RunProgress:
    """``progress(k, n)`` for a run: a bar of samples (nothing when not at a terminal)."""

    def __init__(self, label):
        self.label, self.bar = label, None

    def __call__(self, k, n):
        from .progress import bar

        if self.bar is None:
            self.bar = bar(n, self.label, unit="sample")
        self.bar.update(k - self.bar.n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def cmd_reproduce(args):
    from .outputs import prepare_dir
    from .study import Storage, reproduce

    prepare_dir(args.out)
    doc = reproduce(args.out, jobs=args.jobs, set_name=args.set, storage=Storage(args.precision, args.csv)).doc
    print(summary_table(doc))
    print(f"\nreport: {Path(args.out) / 'report.html'}  (also report.md, results.json, runs/)")
    # every run was computed: a run that stopped early is a finding of the study (named in the
    # report and results.json), not a failure of the command
    return 0


def summary_table(doc):
    """A plain-text summary of a study's results.json document."""
    from .sim.result import COORDS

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


#: The most worker processes a command starts (far more than any machine's cores; a bound before work).
MAX_JOBS = 1024


def _check_dask_local(workers):
    """``--dask-local N``: N worker processes on this machine, at most 4 per core (100,000 of them took
    the machine down before a run started; more than the cores only adds overhead)."""
    if workers is None:
        return
    most = 4 * (os.cpu_count() or 1)
    if not 1 <= workers <= most:
        raise UserError(f"--dask-local: must be in 1 .. {most} (4 worker processes per core of this machine), "
                        f"got {workers}")


def _hold_further_interrupts():
    """After a Ctrl-C or SIGTERM stopped a run: ignore the next ones while what was computed is saved (an
    impatient second Ctrl-C killed the process by its signal instead of the documented exit 130)."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def cmd_run(args):
    from . import scenarios
    from .assemble import run_scenario
    from .errors import RunInterrupted
    from .metrics import rms, settling_time
    from .outputs import prepare_dir, save_files

    scenario = scenarios.find(args.file)
    out = prepare_dir(args.out or f"out/{scenario.name}")
    progress = _RunProgress(scenario.name)
    stopped = None  # a Ctrl-C or SIGTERM: the samples before it are saved, then exit 130
    try:
        result = run_scenario(scenario, progress=progress)
    except RunInterrupted as exc:
        result, stopped = exc.result, exc
        _hold_further_interrupts()
    finally:
        progress.close()
    writers = {"result.parquet": result.save_parquet}
    if args.csv:
        writers["result.csv"] = result.save_csv
    paths = save_files(writers, out)
    print(f"{scenario.name}: {result.status}: {result.message}")
    if result.samples > 1:
        from .sim.result import COORDS

        st = settling_time(result.t, result.e1)
        print("settling time [s]: " + ", ".join(f"{c} {v:.3f}" if np.isfinite(v) else f"{c} not settled"
                                                if np.isinf(v) else f"{c} n/a (starts on its reference)"
                                                for c, v in zip(COORDS, st)))
        # "ok" says the run completed, not that it ended on its reference: the final error says that
        print("final error [m, rad]: " + ", ".join(f"{c} {v:.3g}" for c, v in zip(COORDS, result.e1[-1])))
        for a, b in scenario.rms_windows:
            if result.ok:
                print(f"RMS e1 {a:g}-{b:g} s: " + " ".join(f"{v:.3e}" for v in rms(result.t, result.e1, a, b)))
        if scenario.contact.surfaces:
            print(_contact_line(scenario, result))
    print("signals: " + ", ".join(str(p) for p in paths))
    if stopped is not None:
        print(f"interrupted: the run as far as it got ({result.samples} samples) is saved", file=sys.stderr)
        return 130
    return 0 if result.ok else 1


def _contact_line(scenario, result):
    """The force task's measures of a run in one line (:func:`tiltquad.metrics.contact_metrics`)."""
    from .metrics import contact_metrics

    m = contact_metrics(scenario, result)
    if m["first_contact_s"] is None:
        return "contact: the tool never touched a surface"
    line = (f"contact: first at {m['first_contact_s']:.3f} s, peak {m['peak_force_n']:.2f} N "
            f"(overshoot {100 * m['peak_overshoot']:.0f} %), {m['contact_losses']} losses ({m['contact_lost_s']:.3f} s)")
    if "force_rms_error_n" in m:
        line += (f"; from {m['window_s'][0]:.2f} s: normal force {m['force_mean_n']:.3f} N mean "
                 f"(set-point {m['setpoint_n']:g}), RMS error {m['force_rms_error_n']:.3f} N, largest "
                 f"{m['force_max_error_n']:.3f} N, tangential RMS {1e3 * m['tangential_rms_m']:.2f} mm")
    return line


def cmd_scenario(args):
    from . import scenarios

    if args.action == "list":
        from .config import scenario_from_dict
        import tomllib

        for name in scenarios.names():
            sc = scenario_from_dict(tomllib.loads(scenarios.text(name)), name)
            print(f"{name:24s} {sc.description}")
        return 0
    if not args.name:
        raise UserError("scenario show: give a NAME (see 'tiltquad scenario list')")
    print(scenarios.text(args.name), end="")
    return 0


def _robot_of(arg):
    """The robot of a scenario file or shipped scenario name (default: Table I)."""
    from .robot import Robot

    if arg is None:
        return Robot()
    from . import scenarios

    return scenarios.find(arg).robot


def cmd_export_urdf(args):
    from .export import robot_to_urdf
    from .outputs import prepare_file, save_files

    out = prepare_file(args.out, suffixes=(".urdf", ".xml"))
    text = robot_to_urdf(_robot_of(args.scenario))
    save_files({out.name: lambda p: Path(p).write_text(text)}, out.parent)  # a failed write: a named fallback
    print(f"wrote {out}")
    return 0


def cmd_export_mat(args):
    from .export import result_names, results_to_mat
    from .outputs import prepare_file, save_files
    from .sim import load_result

    out = prepare_file(args.out, suffixes=(".mat",))
    paths = [Path(name) for name in args.results]
    for path in paths:
        if not path.is_file():
            raise UserError(f"export-mat: no such result file {path}")
    from .progress import bar, step

    runs = {}
    reading = bar(len(paths), "reading results", unit="file")
    for name, path in zip(result_names(paths), paths):
        try:
            runs[name] = load_result(path)
        except (OSError, ValueError, KeyError) as exc:
            raise UserError(f"export-mat: {exc}") from None
        reading.update(1)
    reading.close()
    structs = {}
    with step(f"writing {out}"):
        save_files({out.name: lambda p: structs.update(names=results_to_mat(runs, p))}, out.parent)
    print(f"wrote {out}: " + ", ".join(f"{s} ({p})" for s, p in zip(structs["names"], paths)))
    return 0


def cmd_animate(args):
    from .report.animation import animate
    from .sim import load_result

    from .outputs import prepare_file, save_files

    path = Path(args.result)
    if not path.is_file():
        raise UserError(f"animate: no such result file {args.result}")
    out = prepare_file(args.out, suffixes=(".gif", ".mp4"))
    for flag, v in (("--fps", args.fps), ("--speed", args.speed)):
        if not (np.isfinite(v) and v > 0):
            raise UserError(f"animate: {flag}: must be a finite number > 0, got {v}")
    for flag, v in (("--start", args.start), ("--end", args.end)):
        if v is not None and not np.isfinite(v):
            raise UserError(f"animate: {flag}: must be a finite time in seconds, got {v}")
    if out.suffix.lower() == ".mp4":
        require("imageio_ffmpeg", "video", "animate --out FILE.mp4")
    from .report.animation import MAX_FPS, MAX_FRAMES, frame_count

    if args.fps > MAX_FPS:
        raise UserError(f"animate: --fps: at most {MAX_FPS:g} (a GIF's frames last at least 10 ms), got {args.fps:g}")
    try:
        result = load_result(path)
    except (OSError, ValueError, KeyError) as exc:
        raise UserError(f"animate: {exc}") from None
    if result.samples < 2:
        raise UserError(f"animate: {args.result} holds {result.samples} sample(s): nothing moves to animate")
    from .report.animation import SIGNALS_DRAWN

    missing = [name for name in SIGNALS_DRAWN if name not in result.signals]
    if missing:
        raise UserError(f"animate: {args.result} holds no {', '.join(missing)}: a result of tiltquad run or reproduce "
                        "has them")
    bad = ~np.all(np.isfinite(np.column_stack([result.signals[n] for n in ("xi", "xi_e")])), axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise UserError(f"animate: {args.result}'s coordinates are not finite from t = {result.t[k]:g} s (sample {k}); "
                        f"animate the run before it with --end {result.t[max(k - 1, 0)]:g}")
    t0, t1 = float(result.t[0]), float(result.t[-1])
    start = t0 if args.start is None else args.start
    end = t1 if args.end is None else args.end
    if not t0 - 1e-9 <= start < t1:
        raise UserError(f"animate: --start: {start:g} s is not within the run ({t0:g} .. {t1:g} s)")
    if not start < end:
        raise UserError(f"animate: --end: {end:g} s is not after --start ({start:g} s)")
    n = frame_count(start, min(end, t1), args.fps, args.speed)
    if n > MAX_FRAMES:
        raise UserError(f"animate: {n} frames is more than {MAX_FRAMES} (--fps {args.fps:g}, --speed {args.speed:g}, "
                        f"{min(end, t1) - start:g} s): lower --fps, raise --speed or shorten --start/--end")
    from .parallel import default_jobs

    got = {}
    jobs = default_jobs() if args.jobs is None else args.jobs
    save_files({out.name: lambda p: got.update(frames=animate(result, p, fps=args.fps, speed=args.speed, camera=args.camera,
                                                          start=args.start, end=args.end, jobs=jobs,
                                                          label=out.name))}, out.parent)
    print(f"wrote {out}: {got['frames']} frames at {args.fps:g} fps, {args.speed:g}x speed")
    return 0


class _dask:
    """``with _dask(args) as client``: the Dask client ``--dask-scheduler`` or ``--dask-local`` asks for
    (None for neither), closed afterwards with the local cluster it started."""

    def __init__(self, args):
        self.args, self.client = args, None

    def __enter__(self):
        if self.args.dask_scheduler or self.args.dask_local:
            from .campaign.runner import dask_client

            self.client = dask_client(self.args.dask_scheduler, self.args.dask_local)
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            cluster = self.client.cluster if self.args.dask_local else None
            self.client.close()
            if cluster is not None:
                cluster.close()
        return False


def cmd_campaign(args):
    from . import campaigns

    if args.target == "list":
        import tomllib

        for name in campaigns.names():
            print(f"{name:24s} {tomllib.loads(campaigns.text(name)).get('description', '')}")
        return 0
    if args.target == "show":
        if not args.name:
            raise UserError("campaign show: give a NAME (see 'tiltquad campaign list')")
        print(campaigns.text(args.name), end="")
        return 0
    if args.name:
        raise UserError(f"campaign: unexpected argument {args.name!r}")
    if not args.out:
        raise UserError("campaign: --out DIR is required to run a campaign")
    if args.dask_scheduler and args.dask_local:
        raise UserError("campaign: give --dask-scheduler or --dask-local, not both")
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs: must be >= 1, got {args.jobs}")
    _check_dask_local(args.dask_local)
    if args.dask_scheduler or args.dask_local:
        require("distributed", "campaign", "campaign --dask-*")
    from .campaign import load_campaign, run_campaign
    from .campaign.runner import runs_checked
    from .outputs import prepare_dir

    plan = load_campaign(args.target, runs=args.runs, check=False)
    plan.check_runs(runs_checked(args.out, plan))  # all of them, or on a resume the new ones only
    if args.run_id is not None:
        prepare_dir(args.out)
        return _campaign_one(plan, args.run_id, Path(args.out), args.csv)
    with _dask(args) as client:  # a scheduler that cannot be reached is refused before --out is made
        prepare_dir(args.out)
        table = run_campaign(plan, args.out, jobs=args.jobs, client=client, force_new=args.force_new)
    statuses = table.column("status").to_pylist() if table.num_rows else []
    failed = sum(s != "ok" for s in statuses)
    print(f"{plan.spec.name}: {len(statuses)} runs in {Path(args.out) / 'runs.parquet'}, {failed} not ok")
    return 0


def _campaign_one(plan, run_id, out, csv=False):
    """Re-run one run of a campaign alone, with its full time series."""
    from .assemble import run_scenario
    import numpy as np

    if not 0 <= run_id < plan.n_runs:
        raise UserError(f"--run-id: must be in 0 .. {plan.n_runs - 1}, got {run_id}")
    scenario = plan.scenario_of(run_id)
    from .outputs import save_files

    from .errors import RunInterrupted

    stopped = None  # a Ctrl-C or SIGTERM: the samples before it are saved, then exit 130 (as tiltquad run)
    try:
        result = run_scenario(scenario, rng=np.random.default_rng(plan.seeds[run_id]))
    except RunInterrupted as exc:
        result, stopped = exc.result, exc
        _hold_further_interrupts()
    writers = {f"run-{run_id}.parquet": result.save_parquet}
    if csv:
        writers[f"run-{run_id}.csv"] = result.save_csv
    paths = save_files(writers, out)
    print(f"{plan.spec.name} run {run_id} (seed {plan.seeds[run_id]}): {result.status}: {result.message}")
    print("parameters: " + ", ".join(f"{k} = {v}" for k, v in plan.params_of(run_id).items()))
    print("signals: " + ", ".join(str(p) for p in paths))
    if stopped is not None:
        print(f"interrupted: the run as far as it got ({result.samples} samples) is saved", file=sys.stderr)
        return 130
    return 0 if result.ok else 1


def cmd_benchmark(args):
    from .benchmark import BenchmarkPlan, load_suite

    if args.show_suite:
        print(load_suite(args.suite).text, end="")
        return 0
    if not args.controller:
        raise UserError("benchmark: give at least one --controller (e.g. --controller bc; a built-in kind with "
                        "options 'bstsmc:anti_windup=conditioned', or a controller .toml file)")
    if not args.out:
        raise UserError("benchmark: --out DIR is required")
    if args.seeds is not None and args.seeds < 1:
        raise UserError(f"--seeds: must be >= 1, got {args.seeds}")
    if args.dask_scheduler and args.dask_local:
        raise UserError("benchmark: give --dask-scheduler or --dask-local, not both")
    _check_dask_local(args.dask_local)
    if args.dask_scheduler or args.dask_local:
        require("distributed", "campaign", "benchmark --dask-*")
    from .outputs import prepare_dir

    rerun = None
    if args.rerun is not None:
        parts = args.rerun.split(":")
        if len(parts) != 3 or not parts[2].strip().isdigit():
            raise UserError(f"--rerun: {args.rerun!r} is not TASK:TIER:SEED (e.g. push:fast:7)")
        if int(parts[2]) > 10**9:
            raise UserError(f"--rerun: seed {int(parts[2])} is past the last one, {10**9}")
        if len(args.controller) != 1:
            raise UserError("--rerun: give exactly one --controller (the one whose run to re-run)")
        rerun = parts
    if rerun is not None:
        from .benchmark import rerun as rerun_one

        task, tier, seed = rerun
        seed = int(seed)
        plan = BenchmarkPlan(args.controller, suite=args.suite, tasks=[task], tiers=[tier], seeds=1, seed_start=seed)
        prepare_dir(args.out)
        row = rerun_one(plan, 0, args.out)
        print(f"{row['controller']} on {task}, tier {tier}, seed {seed}: {row['outcome']} ({row['status']}: "
              f"{row['message']}); score {row.get('score')}")
        if row.get("reasons"):
            print(f"why: {row['reasons']}")
        print("draws: " + ", ".join(f"{k[5:]} = {v:.6g}" for k, v in row.items() if k.startswith("draw:")))
        print(f"wrote {Path(args.out) / 'scenario.toml'}, {Path(args.out) / 'result.parquet'}, {Path(args.out) / 'row.json'}")
        return 0
    plan = BenchmarkPlan(args.controller, suite=args.suite, tasks=args.task, tiers=args.tier, seeds=args.seeds,
                         seed_start=args.seed_start)
    from .benchmark import run as run_benchmark

    with _dask(args) as client:  # a scheduler that cannot be reached is refused before --out is made
        prepare_dir(args.out)
        summary = run_benchmark(plan, args.out, jobs=args.jobs, client=client, force_new=args.force_new)
    width = max(len(r["controller"]) for r in summary["ranking"])
    for r in summary["ranking"]:
        print(f"{r['rank']:2d}. {r['controller']:{width}s}  {r['passed']}/{r['runs']} runs passed")
    print(f"report: {Path(args.out) / 'benchmark.html'}  (also benchmark.md, summary.json, runs.parquet)")
    return 0


def cmd_campaign_report(args):
    from .outputs import prepare_dir
    from .report.campaign import write_campaign_report

    folder = Path(args.dir)
    if not (folder / "runs.parquet").is_file():
        raise UserError(f"campaign-report: {folder} has no runs.parquet (run 'tiltquad campaign FILE --out {folder}' "
                        "first)")
    prepare_dir(folder, "campaign-report")  # a folder it cannot write in: refused before any figure
    path = write_campaign_report(folder)
    print(f"report: {path}")
    return 0


class _Parser(argparse.ArgumentParser):
    """An argument parser whose refusals follow the rule: one line, ``error: ...``, exit 2 (argparse
    prints its usage block first; ``tiltquad COMMAND --help`` still shows it)."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see: {self.prog} --help)\n")


def build_parser():
    parser = _Parser(
        prog="tiltquad", description="Tilt-rotor quadrotor manipulator simulation.",
        epilog="Any command also takes --quiet (no progress display; progress shows only on a terminal anyway) "
               "and --debug (a traceback instead of one line for an internal error).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reproduce", help="re-do the paper's simulation study and write a report")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--precision", default="float32", choices=["float32", "float64"],
                   help="of the runs' series in DIR/runs/*.parquet: float32 (default, ~7 digits, about 40 %% of the size) "
                        "or float64 (every bit); the measures are computed in float64 either way")
    p.add_argument("--csv", action="store_true", help="also write each run's series as DIR/runs/*.csv (large)")
    p.add_argument("--set", default="paper", choices=["paper", "realistic"],
                   help="'paper' (default): the paper's idealised study; 'realistic': limits, lags, Dryden wind, "
                        "payload, and the SMC beside BC and BSTSMC")
    p.set_defaults(func=cmd_reproduce)
    p = sub.add_parser("run", help="run one scenario (a file, or a shipped one by name)")
    p.add_argument("file", help="a TOML scenario file, or a shipped scenario's name (tiltquad scenario list)")
    p.add_argument("--out", help="output folder (default out/NAME)")
    p.add_argument("--csv", action="store_true", help="also write result.csv (every signal, one column each)")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("campaign", help="run a campaign file (or 'list' / 'show NAME' the shipped ones)")
    p.add_argument("target", help="a campaign file, a shipped campaign name, 'list' or 'show'")
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="with 'show': a shipped campaign's name, as 'tiltquad campaign list' prints it")
    p.add_argument("--out", help="results folder (resumable: the same folder skips runs already done)")
    p.add_argument("--runs", type=int, help="run only the first N runs of the campaign's seeded sequence")
    p.add_argument("--jobs", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--dask-scheduler", help="address of a running Dask scheduler (tcp://host:port)")
    p.add_argument("--dask-local", type=int, help="start a local Dask cluster of N workers")
    p.add_argument("--run-id", type=int, help="re-run this one run alone, with its full time series, into --out "
                   "(DIR/run-N.parquet)")
    p.add_argument("--csv", action="store_true", help="with --run-id: also write DIR/run-N.csv (every signal, one "
                   "column each; about 43 MB for a 22.5 s run)")
    p.add_argument("--force-new", action="store_true",
                   help="start afresh in an --out folder that holds another campaign (or this one with its base "
                        "scenario changed); its old files are renamed *.old-TIME")
    p.set_defaults(func=cmd_campaign)
    p = sub.add_parser("benchmark", help="score controllers on the benchmark suite (tasks x actuator tiers x seeds)")
    p.add_argument("--controller", action="append",
                   help="a controller to score (repeat for more): a kind or variant with options "
                        "('bc', 'bstsmc:anti_windup=conditioned', 'bstsmc-conditioned'), or a .toml file with "
                        "[controller] (and [force_control]) tables")
    p.add_argument("--out", help="results folder (resumable: the same command into it finishes the runs not done)")
    p.add_argument("--suite", default="v1", help="a shipped suite's name (default v1) or a suite .toml file")
    p.add_argument("--show-suite", action="store_true", help="print the suite file and exit")
    p.add_argument("--task", action="append", help="only this task (repeat for more; default: all)")
    p.add_argument("--tier", action="append", help="only this tier (repeat for more; default: all)")
    p.add_argument("--seeds", type=int, help="runs per task and tier (default: the suite's, 20)")
    p.add_argument("--seed-start", type=int, default=0,
                   help="first seed index (default 0: the scored seeds; tune your controller on others, e.g. 1000)")
    p.add_argument("--rerun", metavar="TASK:TIER:SEED", help="re-run one run alone with its series into --out")
    p.add_argument("--jobs", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--dask-scheduler", help="address of a running Dask scheduler (tcp://host:port)")
    p.add_argument("--dask-local", type=int, help="start a local Dask cluster of N workers")
    p.add_argument("--force-new", action="store_true",
                   help="start afresh in an --out folder that holds another benchmark (its files renamed *.old-TIME)")
    p.set_defaults(func=cmd_benchmark)
    p = sub.add_parser("campaign-report", help="plots and tables of a campaign's results folder")
    p.add_argument("dir", help="the campaign's --out folder (holding runs.parquet)")
    p.set_defaults(func=cmd_campaign_report)
    p = sub.add_parser("animate", help="3-D animation of a result (.parquet) to GIF or MP4")
    p.add_argument("result", help="a result .parquet (tiltquad run, or DIR/runs/*.parquet of reproduce)")
    p.add_argument("--out", required=True, help="FILE.gif or FILE.mp4")
    p.add_argument("--fps", type=float, default=15.0, help="frames per second of the file (default 15)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second of video (1 = real time; 0.5 = slowed)")
    p.add_argument("--camera", choices=["follow", "fixed"], default="follow")
    p.add_argument("--start", type=float, help="first simulated time (s)")
    p.add_argument("--end", type=float, help="last simulated time (s)")
    p.add_argument("--jobs", type=int, help="processes drawing frames (default: all cores)")
    p.set_defaults(func=cmd_animate)
    p = sub.add_parser("export-urdf", help="write the robot description as URDF")
    p.add_argument("--scenario", help="scenario file or shipped name whose robot to export (default: Table I)")
    p.add_argument("--out", required=True, help="the .urdf file to write")
    p.set_defaults(func=cmd_export_urdf)
    p = sub.add_parser("export-mat", help="write results (.parquet) to one MATLAB .mat file, one struct per run")
    p.add_argument("results", nargs="+", help="result .parquet files (e.g. DIR/runs/*.parquet)")
    p.add_argument("--out", required=True, help="the .mat file to write")
    p.set_defaults(func=cmd_export_mat)
    p = sub.add_parser("scenario", help="list or print the shipped scenario files")
    p.add_argument("action", choices=["list", "show"], help="list: the shipped scenarios; show: print one")
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="with 'show': a shipped scenario's name, as 'tiltquad scenario list' prints it "
                        "(e.g. paper-tracking); save the text to a file, edit it, and 'tiltquad run' it")
    p.set_defaults(func=cmd_scenario)
    return parser


def _quiet_stdout():
    """Point stdout at /dev/null: its reader is gone, and Python's flush at exit would complain again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _terminate_as_interrupt():
    """SIGTERM (a scheduler's or ``kill``'s stop) as a Ctrl-C: the command keeps what it computed
    and exits 130, instead of dying at once with 143 and no word."""
    import signal
    import threading

    def stop(number, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        return signal.signal(signal.SIGTERM, stop)
    return None


def main(argv=None):
    """Run the command; returns its exit code (see the module)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    if "--quiet" in argv:
        from .progress import set_quiet

        set_quiet()
    argv = [a for a in argv if a not in ("--debug", "--quiet")]
    args = build_parser().parse_args(argv)
    jobs = getattr(args, "jobs", 1)
    if jobs is not None and not 1 <= jobs <= MAX_JOBS:  # (10**30 workers overflowed a C int, exit 3)
        print(f"error: --jobs: must be in 1 .. {MAX_JOBS}, got {jobs}", file=sys.stderr)
        return 2
    import signal

    keep_int = signal.getsignal(signal.SIGINT)  # a command may hold them while it saves (restored here)
    previous = _terminate_as_interrupt()
    try:
        return _command(args, debug)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
            if keep_int is not None:
                signal.signal(signal.SIGINT, keep_int)


def _command(args, debug):
    """Run the parsed command; returns its exit code, every failure mapped to its code (see the module)."""
    from .outputs import OutputError

    try:
        return args.func(args)
    except UserError as exc:
        for line in str(exc).splitlines():
            print(f"error: {line}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        return 141
    except Exception as exc:  # a bug of ours: one line, and the traceback on request
        import errno

        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EIO, errno.EDQUOT):
            # the environment, not a bug of ours: results go through save_files, which falls back; what
            # could not be written here is the printing (standard output on a full disk, say)
            _quiet_stdout()
            print(f"error: could not write the command's output ({exc.strerror or exc}); the files it saved "
                  "are where it said, or under the system's temporary folder", file=sys.stderr)
            return 3
        from .errors import interrupted

        if interrupted(exc):
            print("interrupted", file=sys.stderr)
            return 130
        if debug:  # the traceback, and still the documented code of an internal error
            import traceback

            traceback.print_exc()
            return 3
        where = exc.__traceback__
        while where.tb_next is not None:
            where = where.tb_next
        print(f"error: internal error ({type(exc).__name__}: {exc}) at {Path(where.tb_frame.f_code.co_filename).name}:"
              f"{where.tb_lineno}; please report it with the command and its input (--debug shows the traceback)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
