"""The ``tiltquad`` command.

Exit codes: 0 success; 1 a run stopped early (everything computed up to then is saved);
2 bad input, refused before any work (one line per problem on stderr, naming the file, the
field and the reason); 3 the command could not finish (a result it could not write where asked,
saved elsewhere and named; or an internal error, with the traceback behind ``--debug``);
130 interrupted; 141 the output pipe was closed by its reader (``tiltquad ... | head``: what was
computed is saved as usual, only the printing stopped).

The commands live by family: :mod:`.runs` (one run and its files), :mod:`.many` (campaigns and the
benchmark), :mod:`.reproduce` (the paper's study); :mod:`.common` holds what they share. This module
parses the command line and maps every outcome to its exit code.
"""

import argparse
import os
import sys
from pathlib import Path

from ..core.errors import UserError
from ..core.parallel import MAX_JOBS
from .common import require  # noqa: F401 (require: re-exported)
from .many import cmd_benchmark, cmd_campaign, cmd_campaign_report, cmd_tune
from .runs import cmd_animate, cmd_export_mat, cmd_export_mjcf, cmd_export_urdf, cmd_run, cmd_scenario
from .reproduce import cmd_reproduce, summary_table  # noqa: F401 (summary_table: re-exported)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose refusals follow the rule: one line, ``error: ...``, exit 2 (argparse
    prints its usage block first; ``tiltquad COMMAND --help`` still shows it)."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see: {self.prog} --help)\n")


def _given(what):
    """An option's value that must name ``what``: an empty one was taken for no option (``--out ''`` ran
    into the default folder, ``--dask-scheduler ''`` on the local pool)."""

    def check(text):
        if not text.strip():
            raise argparse.ArgumentTypeError(f"must name {what}, got an empty string")
        return text

    return check


def build_parser():
    parser = _Parser(
        prog="tiltquad", description="Tilt-rotor quadrotor manipulator simulation.",
        epilog="Any command also takes --quiet (no progress display; progress shows only on a terminal anyway) "
               "and --debug (a traceback instead of one line for an internal error).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("reproduce", help="re-do the paper's simulation study and write a report")
    p.add_argument("--out", type=_given("a file or folder"), required=True, help="output folder")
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
    p.add_argument("--out", type=_given("a file or folder"), help="output folder (default out/NAME)")
    p.add_argument("--csv", action="store_true", help="also write result.csv (every signal, one column each)")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("campaign", help="run a campaign file (or 'list' / 'show NAME' the shipped ones)")
    p.add_argument("target", help="a campaign file, a shipped campaign name, 'list' or 'show'")
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="with 'show': a shipped campaign's name, as 'tiltquad campaign list' prints it")
    p.add_argument("--out", type=_given("a file or folder"), help="results folder (resumable: the same folder skips runs already done)")
    p.add_argument("--runs", type=int, help="run only the first N runs of the campaign's seeded sequence")
    p.add_argument("--jobs", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--dask-scheduler", type=_given("a scheduler's address (tcp://host:port)"), help="address of a running Dask scheduler (tcp://host:port)")
    p.add_argument("--dask-local", type=int, help="start a local Dask cluster of N workers")
    p.add_argument("--dask-wait", type=float, metavar="SECONDS",
                   help="seconds the --dask-scheduler has to answer before it is refused (default 10; a far "
                        "cluster may need more)")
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
    p.add_argument("--out", type=_given("a file or folder"), help="results folder (resumable: the same command into it finishes the runs not done)")
    p.add_argument("--suite", default="v1", help="a shipped suite's name (default v1) or a suite .toml file")
    p.add_argument("--show-suite", action="store_true", help="print the suite file and exit")
    p.add_argument("--task", action="append", help="only this task (repeat for more; default: all)")
    p.add_argument("--tier", action="append", help="only this tier (repeat for more; default: all)")
    p.add_argument("--seeds", type=int, help="runs per task and tier (default: the suite's, 20)")
    p.add_argument("--seed-start", type=int, default=0,
                   help="first seed index (default 0: the scored seeds; tune your controller on others, e.g. 1000)")
    p.add_argument("--rerun", metavar="TASK:TIER:SEED", help="re-run one run alone with its series into --out")
    p.add_argument("--jobs", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--dask-scheduler", type=_given("a scheduler's address (tcp://host:port)"), help="address of a running Dask scheduler (tcp://host:port)")
    p.add_argument("--dask-local", type=int, help="start a local Dask cluster of N workers")
    p.add_argument("--dask-wait", type=float, metavar="SECONDS",
                   help="seconds the --dask-scheduler has to answer before it is refused (default 10; a far "
                        "cluster may need more)")
    p.add_argument("--force-new", action="store_true",
                   help="start afresh in an --out folder that holds another benchmark (its files renamed *.old-TIME)")
    p.set_defaults(func=cmd_benchmark)
    p = sub.add_parser("tune", help="search a controller's gains with Optuna on tuning seeds, then score the tuned "
                       "controller beside the untuned one on seeds the search never ran (needs the 'tune' extra)")
    p.add_argument("study", nargs="?", metavar="STUDY", help="a tuning study file (TOML: controller, [params], suite, "
                   "tasks, seeds...; docs/tune.md); the options below set or add to its fields")
    p.add_argument("--out", type=_given("a folder"), help="results folder (resumable: the same study into it "
                   "runs the trials missing; more --trials continues it)")
    p.add_argument("--controller", help="the controller to tune: a kind with options or a controller .toml file")
    p.add_argument("--param", action="append", metavar="SECTION.KEY=LOW:HIGH[:log][:int]",
                   help="a field to search and its range (repeat for more), e.g. force_control.kv=5:80")
    p.add_argument("--suite", help="a shipped suite's name or a suite .toml file (default v1)")
    p.add_argument("--task", action="append", help="tune on this task (repeat for more; default: all)")
    p.add_argument("--tier", action="append", help="tune on this tier (repeat for more; default: all)")
    p.add_argument("--trials", type=int, help="trials in all (default 40)")
    p.add_argument("--seed", type=int, help="the sampler's seed (default 0)")
    p.add_argument("--seed-start", type=int, help="first tuning seed index (default 1000)")
    p.add_argument("--seeds", type=int, help="tuning seeds per task and tier (default 10)")
    p.add_argument("--score-seed-start", type=int, help="first scored seed index (default 0)")
    p.add_argument("--score-seeds", type=int, help="scored seeds per task and tier (default: the suite's, 20)")
    p.add_argument("--steps", type=int, help="pruning reports per trial (default 4; 1: no pruning)")
    p.add_argument("--jobs", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--force-new", action="store_true",
                   help="start afresh in an --out folder that holds another study (its files renamed *.old-TIME)")
    p.set_defaults(func=cmd_tune)
    p = sub.add_parser("campaign-report", help="plots and tables of a campaign's results folder")
    p.add_argument("dir", help="the campaign's --out folder (holding runs.parquet)")
    p.set_defaults(func=cmd_campaign_report)
    p = sub.add_parser("animate", help="3-D animation of a result (.parquet) to GIF or MP4")
    p.add_argument("result", help="a result .parquet (tiltquad run, or DIR/runs/*.parquet of reproduce)")
    p.add_argument("--out", type=_given("a file or folder"), required=True, help="FILE.gif or FILE.mp4")
    p.add_argument("--fps", type=float, default=15.0, help="frames per second of the file (default 15)")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second of video (1 = real time; 0.5 = slowed)")
    p.add_argument("--camera", choices=["follow", "fixed"], default="follow")
    p.add_argument("--start", type=float, help="first simulated time (s)")
    p.add_argument("--end", type=float, help="last simulated time (s)")
    p.add_argument("--jobs", type=int, help="processes drawing frames (default: all cores)")
    p.set_defaults(func=cmd_animate)
    p = sub.add_parser("export-urdf", help="write the robot description as URDF")
    p.add_argument("--scenario", help="scenario file or shipped name whose robot to export (default: Table I)")
    p.add_argument("--out", type=_given("a file or folder"), required=True, help="the .urdf file to write")
    p.set_defaults(func=cmd_export_urdf)
    p = sub.add_parser("export-mjcf", help="write the robot (and a scenario's start, limits, lags and surfaces) as "
                       "MuJoCo's MJCF")
    p.add_argument("--scenario", help="scenario file or shipped name: its plant robot, actuators, initial pose, ground "
                   "and contact surfaces (default: Table I hovering at the origin)")
    p.add_argument("--out", type=_given("a file or folder"), required=True, help="the .xml file to write")
    p.set_defaults(func=cmd_export_mjcf)
    p = sub.add_parser("export-mat", help="write results (.parquet) to one MATLAB .mat file, one struct per run")
    p.add_argument("results", nargs="+", help="result .parquet files (e.g. DIR/runs/*.parquet)")
    p.add_argument("--out", type=_given("a file or folder"), required=True, help="the .mat file to write")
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
    """Run the command; returns its exit code (see the module). ``argv`` None: the process's own command
    line, and the process ends with this code: a Ctrl-C or SIGTERM after the command is done (its files
    written, its code decided) is ignored, where the default handler put back would have killed the
    process by the signal (143, no word) in its last moments."""
    whole_process = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    if "--quiet" in argv:
        from ..core.progress import set_quiet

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
    code = 130  # (what a signal before the command's own handling leaves)
    try:
        try:
            code = _command(args, debug)
        finally:
            if whole_process:
                signal.signal(signal.SIGTERM, signal.SIG_IGN)
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            elif previous is not None:
                signal.signal(signal.SIGTERM, previous)
                if keep_int is not None:
                    signal.signal(signal.SIGINT, keep_int)
    except KeyboardInterrupt:  # a signal between the command's end and the handlers' change
        if not whole_process:
            raise
    if whole_process and code == 130:  # the files are written; an exit stuck in the pool's threads is not waited on
        exit_within(EXIT_GRACE_S, code)
    slices = sys.modules.get("tiltquad.sim.slices")
    if whole_process and slices is not None and slices.ABANDONED:
        # A slice left running (a compiled law that never returns) would run on through the
        # interpreter's shutdown, over arrays it frees; its files are written, so end here.
        end_now(code)
    return code


def end_now(code):
    """End this process with ``code`` at once, what it printed flushed, the interpreter's exit skipped (the
    command's files are written by then)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


#: Seconds an interrupted command's process has to end once its files are written (docs/cli.md: 130).
EXIT_GRACE_S = 10.0


def exit_within(seconds, code):
    """End this process with ``code`` if it has not ended ``seconds`` from now: the interpreter's exit
    joins the threads of a process pool, and one of them can wait for good on a pipe to a worker the
    stop killed (seen once in the adversarial set: ``tiltquad reproduce`` under SIGTERM said
    'interrupted' and was still alive 180 s later). Nothing is lost: the command has written its files."""
    import threading
    import time

    def watchdog():
        time.sleep(seconds)
        end_now(code)

    threading.Thread(target=watchdog, name="exit-watchdog", daemon=True).start()


def _command(args, debug):
    """Run the parsed command; returns its exit code, every failure mapped to its code (see the module)."""
    from ..core.folders import OutputError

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
        from ..core.errors import interrupted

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
