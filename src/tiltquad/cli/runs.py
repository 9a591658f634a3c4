"""The commands of one run and its files: ``run``, ``scenario``, ``animate``, ``export-urdf``, ``export-mjcf``, ``export-mat``."""

import sys
from pathlib import Path

import numpy as np

from ..core.errors import UserError
from .common import _hold_further_interrupts, _RunProgress, require


def cmd_run(args):
    from .. import scenarios
    from ..scenarios.assemble import run_scenario
    from ..core.errors import RunInterrupted
    from ..core.interrupts import deferred_interrupts
    from ..core.folders import prepare_dir

    scenario = scenarios.load(args.file)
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
    with deferred_interrupts() as late:  # a signal now, the run done, is noted: its files are written first
        code = _save_run(args, scenario, result, out, stopped)
    if late and stopped is None:
        print(f"interrupted after the run ended: the whole run ({result.samples} samples) is saved", file=sys.stderr)
        return 130
    return code


def _save_run(args, scenario, result, out, stopped):
    """Write a run's files into ``out``, print its summary; the command's exit code."""
    from ..analysis.metrics import rms, settling_time
    from ..core.folders import drop_stale, save_files

    writers = {"result.parquet": result.save_parquet}
    if args.csv:
        writers["result.csv"] = result.save_csv
    drop_stale(out, ["result.csv"], writers, "--csv writes it")
    paths = save_files(writers, out)
    print(f"{scenario.name}: {result.status}: {result.message}")
    if result.samples > 1:
        from ..sim.result import COORDS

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
    """The force task's measures of a run in one line (:func:`tiltquad.analysis.metrics.contact_metrics`)."""
    from ..analysis.metrics import contact_metrics

    m = contact_metrics(scenario, result)
    if m["first_contact_s"] is None:
        return "contact: the tool never touched a surface"
    # without a force loop nothing commands the set-point: overshoot and errors are against
    # [force_control]'s, for comparison (what a loop would change), and the line says so first
    head = ("contact" if scenario.force_control.kind != "none" else
            f"contact (no force loop: overshoot and errors against [force_control]'s {m['setpoint_n']:g} N, "
            "for comparison)")
    line = (f"{head}: first at {m['first_contact_s']:.3f} s, peak {m['peak_force_n']:.2f} N "
            f"(overshoot {100 * m['peak_overshoot']:.0f} %), {m['contact_losses']} losses ({m['contact_lost_s']:.3f} s)")
    if "force_rms_error_n" in m:
        line += (f"; from {m['window_s'][0]:.2f} s: normal force {m['force_mean_n']:.3f} N mean "
                 f"(set-point {m['setpoint_n']:g}), RMS error {m['force_rms_error_n']:.3f} N, largest "
                 f"{m['force_max_error_n']:.3f} N, tangential RMS {1e3 * m['tangential_rms_m']:.2f} mm")
    return line


def cmd_scenario(args):
    from .. import scenarios

    if args.action == "list":
        from ..config import scenario_from_dict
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
    from ..model.robot import Robot

    if arg is None:
        return Robot()
    from .. import scenarios

    return scenarios.load(arg).robot


def cmd_export_urdf(args):
    from ..model.export import robot_to_urdf
    from ..core.folders import prepare_file, save_files

    out = prepare_file(args.out, suffixes=(".urdf", ".xml"))
    text = robot_to_urdf(_robot_of(args.scenario))
    save_files({out.name: lambda p: Path(p).write_text(text)}, out.parent)  # a failed write: a named fallback
    print(f"wrote {out}")
    return 0


def cmd_export_mjcf(args):
    from ..model.export import robot_to_mjcf
    from ..core.folders import prepare_file, save_files

    out = prepare_file(args.out, suffixes=(".xml", ".mjcf"))
    if args.scenario is None:
        from ..model.robot import Robot

        text = robot_to_mjcf(Robot())
    else:
        from .. import scenarios

        sc = scenarios.load(args.scenario)
        robot = sc.plant_robot  # the vehicle flown, not the controller's model of it
        text = robot_to_mjcf(robot, name=sc.name, xi=sc.initial.xi, surfaces=sc.contact.surfaces,
                             ground=sc.ground.altitude if sc.ground.enabled else None,
                             timestep=sc.sample_time / sc.integrator.substeps)
    save_files({out.name: lambda p: Path(p).write_text(text)}, out.parent)
    print(f"wrote {out} (mujoco.MjModel.from_xml_path; keyframe 0 is the start)")
    return 0


def cmd_export_mat(args):
    from ..model.export import result_names, results_to_mat
    from ..core.folders import prepare_file, save_files
    from ..sim import load_result

    out = prepare_file(args.out, suffixes=(".mat",))
    paths = [Path(name) for name in args.results]
    for path in paths:
        if not path.is_file():
            raise UserError(f"export-mat: no such result file {path}")
    from ..core.progress import bar, step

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
    from ..report.animation import animate
    from ..sim import load_result

    from ..core.folders import prepare_file, save_files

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
    from ..report.animation import MAX_FPS, MAX_FRAMES, frame_count

    if args.fps > MAX_FPS:
        raise UserError(f"animate: --fps: at most {MAX_FPS:g} (a GIF's frames last at least 10 ms), got {args.fps:g}")
    try:
        result = load_result(path)
    except (OSError, ValueError, KeyError) as exc:
        raise UserError(f"animate: {exc}") from None
    if result.samples < 2:
        raise UserError(f"animate: {args.result} holds {result.samples} sample(s): nothing moves to animate")
    from ..report.animation import SIGNALS_DRAWN

    missing = [name for name in SIGNALS_DRAWN if name not in result.signals]
    if missing:
        raise UserError(f"animate: {args.result} holds no {', '.join(missing)}: a result of tiltquad run or reproduce "
                        "has them")
    from ..sim.store import column_names

    drawn = {n: np.asarray(result.signals[n], dtype=float) for n in ("xi", "xi_e")}
    bad = ~np.all(np.isfinite(np.column_stack(list(drawn.values()))), axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        columns = [c for n, a in drawn.items() for c, v in zip(column_names(n, a), np.atleast_1d(a[k]))
                   if not np.isfinite(v)]
        raise UserError(f"animate: {args.result}: {', '.join(columns)} not finite from t = {result.t[k]:g} s "
                        f"(sample {k}); animate the run before it with --end {result.t[max(k - 1, 0)]:g}")
    t0, t1 = float(result.t[0]), float(result.t[-1])
    start = t0 if args.start is None else args.start
    end = t1 if args.end is None else args.end
    if not t0 - 1e-9 <= start < t1:
        raise UserError(f"animate: --start: {start:g} s is not within the run ({t0:g} .. {t1:g} s)")
    if not start < end:
        raise UserError(f"animate: --end: {end:g} s is not after --start ({start:g} s)")
    end = min(end, t1)  # the run's end: an --end past it animates to there (the frames were counted so)
    n = frame_count(start, end, args.fps, args.speed)
    if n > MAX_FRAMES:
        raise UserError(f"animate: {n} frames is more than {MAX_FRAMES} (--fps {args.fps:g}, --speed {args.speed:g}, "
                        f"{end - start:g} s): lower --fps, raise --speed or shorten --start/--end")
    from ..core.parallel import default_jobs

    got = {}
    jobs = default_jobs() if args.jobs is None else args.jobs
    save_files({out.name: lambda p: got.update(frames=animate(result, p, fps=args.fps, speed=args.speed, camera=args.camera,
                                                          start=start, end=end, jobs=jobs,
                                                          label=out.name))}, out.parent)
    print(f"wrote {out}: {got['frames']} frames at {args.fps:g} fps, {args.speed:g}x speed")
    return 0


