"""The commands of many runs: ``campaign``, ``campaign-report``, ``benchmark`` (local workers or Dask) and ``tune``."""

import sys
from pathlib import Path

from ..core.errors import UserError
from .common import _check_dask_local, _check_dask_wait, _hold_further_interrupts, require


class _dask:
    """``with _dask(args) as client``: the Dask client ``--dask-scheduler`` or ``--dask-local`` asks for
    (None for neither), closed afterwards with the local cluster it started."""

    def __init__(self, args):
        self.args, self.client = args, None

    def __enter__(self):
        if self.args.dask_scheduler or self.args.dask_local:
            from ..campaign.cluster import dask_client

            self.client = dask_client(self.args.dask_scheduler, self.args.dask_local, self.args.dask_wait)
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            cluster = self.client.cluster if self.args.dask_local else None
            self.client.close()
            if cluster is not None:
                cluster.close()
        return False


def cmd_campaign(args):
    from ..campaign import shipped as campaigns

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
    _check_dask_wait(args)
    if args.dask_scheduler or args.dask_local:
        require("distributed", "campaign", "campaign --dask-*")
    from ..campaign import load_campaign, run_campaign
    from ..campaign.runner import runs_checked
    from ..core.folders import prepare_dir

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
    from ..scenarios.assemble import run_scenario
    import numpy as np

    if not 0 <= run_id < plan.n_runs:
        raise UserError(f"--run-id: must be in 0 .. {plan.n_runs - 1}, got {run_id}")
    scenario = plan.scenario_of(run_id)
    from ..core.folders import save_files

    from ..core.errors import RunInterrupted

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
    from ..benchmark import BenchmarkPlan, load_suite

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
    _check_dask_wait(args)
    if args.dask_scheduler or args.dask_local:
        require("distributed", "campaign", "benchmark --dask-*")
    from ..core.folders import prepare_dir

    rerun = None
    if args.rerun is not None:
        parts = args.rerun.split(":")
        if len(parts) != 3 or not parts[2].strip().isdigit():
            raise UserError(f"--rerun: {args.rerun!r} is not TASK:TIER:SEED (e.g. push:fast:7)")
        from ..benchmark.suite import MAX_SEED_INDEX

        if int(parts[2]) > MAX_SEED_INDEX:
            raise UserError(f"--rerun: seed {int(parts[2])} is past the last one, {MAX_SEED_INDEX}")
        if len(args.controller) != 1:
            raise UserError("--rerun: give exactly one --controller (the one whose run to re-run)")
        rerun = parts
    if rerun is not None:
        from ..benchmark import rerun as rerun_one

        task, tier, seed = rerun
        seed = int(seed)
        plan = BenchmarkPlan(args.controller, suite=args.suite, tasks=[task], tiers=[tier], seeds=1, seed_start=seed)
        prepare_dir(args.out)
        from ..core.errors import RunInterrupted

        try:
            row = rerun_one(plan, 0, args.out)
        except RunInterrupted as exc:
            print(f"interrupted: the run as far as it got ({exc.result.samples} samples) is saved in "
                  f"{Path(args.out) / 'result.parquet'}", file=sys.stderr)
            return 130
        print(f"{row['controller']} on {task}, tier {tier}, seed {seed}: {row['outcome']} ({row['status']}: "
              f"{row['message']}); score {row.get('score')}")
        if row.get("reasons"):
            print(f"why: {row['reasons']}")
        print("draws: " + ", ".join(f"{k[5:]} = {v:.6g}" for k, v in row.items() if k.startswith("draw:")))
        from ..benchmark.runner import RERUN_FILES

        print("wrote " + ", ".join(str(Path(args.out) / n) for n in RERUN_FILES if (Path(args.out) / n).is_file()))
        # the exit of `tiltquad run` on the same scenario: 1 for a run that stopped early (its files saved)
        from ..benchmark import Outcome

        if row["outcome"] == str(Outcome.ERROR):
            print(f"error: --rerun: the run could not run ({row['message']}); its row is in "
                  f"{Path(args.out) / 'row.json'}", file=sys.stderr)
            return 3
        return 1 if row["outcome"] == str(Outcome.STOPPED) else 0
    plan = BenchmarkPlan(args.controller, suite=args.suite, tasks=args.task, tiers=args.tier, seeds=args.seeds,
                         seed_start=args.seed_start)
    from ..benchmark import run as run_benchmark

    with _dask(args) as client:  # a scheduler that cannot be reached is refused before --out is made
        prepare_dir(args.out)
        summary = run_benchmark(plan, args.out, jobs=args.jobs, client=client, force_new=args.force_new)
    width = max(len(r["controller"]) for r in summary["ranking"])
    for r in summary["ranking"]:
        print(f"{r['rank']:2d}. {r['controller']:{width}s}  {r['passed']}/{r['runs']} runs passed")
    print(f"report: {Path(args.out) / 'benchmark.html'}  (also benchmark.md, summary.json, runs.parquet)")
    return 0


#: ``tiltquad tune``'s options that set a study's field of the same name.
TUNE_FIELDS = ("controller", "suite", "trials", "seed", "seed_start", "seeds", "score_seed_start", "score_seeds",
               "steps")


def cmd_tune(args):
    if not args.out:
        raise UserError("tune: --out DIR is required")
    if args.study is None and not args.controller:
        raise UserError("tune: give a study file, or --controller and at least one --param (see docs/tune.md)")
    require("optuna", "tune", "tune")
    from ..tune import parse_param, read_spec, tune
    from ..core.folders import prepare_dir

    overrides = {k: getattr(args, k) for k in TUNE_FIELDS if getattr(args, k) is not None}
    if args.task:
        overrides["tasks"] = args.task
    if args.tier:
        overrides["tiers"] = args.tier
    if args.param:
        params = {}
        for text in args.param:
            path, rng = parse_param(text)
            if path in params:
                raise UserError(f"--param: {path} is given twice")
            params[path] = rng
        overrides["params"] = params
    from ..tune import Tuning

    tuning = Tuning(read_spec(args.study, overrides), where=args.study)  # every field checked before the folder
    prepare_dir(args.out)
    result = tune(tuning, args.out, jobs=args.jobs, force_new=args.force_new)
    from ..tune.report import score_sentence

    values = ", ".join(f"{k} = {v:.6g}" for k, v in result["best_params"].items())
    print(f"best: trial {result['best_trial']} of {result['trials']} ({values})")
    print(score_sentence(tuning, result["score"]))
    print(f"report: {Path(args.out) / 'tune.html'}  (also tune.md, best.toml, trials.parquet, study.sqlite3, "
          "score/benchmark.html)")
    return 0


def cmd_campaign_report(args):
    from ..core.folders import prepare_dir
    from ..report.campaign import write_campaign_report

    folder = Path(args.dir)
    if not (folder / "runs.parquet").is_file():
        raise UserError(f"campaign-report: {folder} has no runs.parquet (run 'tiltquad campaign FILE --out {folder}' "
                        "first)")
    prepare_dir(folder, "campaign-report")  # a folder it cannot write in: refused before any figure
    path = write_campaign_report(folder)
    print(f"report: {path}")
    return 0


