"""The fast-kernel benchmarks of issue 3, measured side by side in one process.

Run: python bench/bench_fast.py [--baseline-seconds S] [--batch-runs N] [--repeat R]

Prints one table: the paper's 22.5 s tracking run (BSTSMC, RK4 at 1 kHz, IK reference
excluded) through
  - solve_ivp: scipy's RK45 over each 1 ms hold segment (rtol = atol = 1e-10), the way
    most people would write it, with the plant's dynamics in plain numpy
    (bench/numpy_model.py: the baseline issue 3 defines) and, a stronger baseline,
    with Pinocchio's;
  - python: our step-by-step loop calling Pinocchio;
  - compiled: the whole loop in Numba (warm, best of R);
the realistic tracking run (limits, lags, Dryden, payload; BC, and the ADRC as shipped) with the pseudo-inverse
allocation on both paths and with the constrained allocation (a QP per sample) compiled, the helix IK reference (Python and compiled), a batch of stabilization runs on 2 workers
that keeps only metrics (with its peak memory, in a fresh process), and the memory of one
run's logs. Ratios are against the same run in this process.
"""

import argparse
import resource
import time

import numpy as np


def _tracking(duration=None):
    from tiltquad.studies.study import RunSpec, scenario_for

    sc = scenario_for(RunSpec("tracking", "bstsmc", True))
    return sc if duration is None else sc.model_copy(update={"duration": duration})


def solve_ivp_run(scenario, table, numpy_model=False):
    """The honest baseline: the same digital loop, each 1 ms hold segment integrated by solve_ivp.

    ``numpy_model``: the plant's M and h from bench/numpy_model.py instead of Pinocchio.
    """
    from scipy.integrate import solve_ivp

    from tiltquad.scenarios.assemble import make_controller, make_wind
    from tiltquad.model.dynamics import Dynamics, body_wrench
    from tiltquad.sim import Plant

    robot = scenario.robot
    plant = Plant(robot, make_wind(scenario.wind))
    if numpy_model:
        from numpy_model import NumpyDynamics

        plant.dynamics = NumpyDynamics(robot)
    ctrl = make_controller(scenario.controller, Dynamics(robot))
    Ts = scenario.sample_time
    n = int(round(scenario.duration / Ts)) + 1
    ctrl.reset(Ts)
    y = np.concatenate([scenario.initial.xi, scenario.initial.dxi])
    xi_log = np.empty((n, 8))
    for k in range(n):
        xi_log[k] = y[:8]
        out = ctrl.compute(k * Ts, y[:8].copy(), y[8:].copy(), table.sample(k))
        wrench, tau = body_wrench(y[:8], out.f_qm)
        w, alpha = plant.actuation.allocate(wrench)
        if k == n - 1:
            break
        held = plant.actuation.wrench(w, alpha)
        # keep the wind window's switch inside a segment from inside, as the simulator does
        t0, t1 = k * Ts, (k + 1) * Ts
        eps = 1e-9 * Ts
        sol = solve_ivp(lambda t, yy: plant.derivative(min(max(t, t0 + eps), t1 - eps), yy, held, tau),
                        (t0, t1), y, method="RK45", rtol=1e-10, atol=1e-10)
        y = sol.y[:, -1]
    return xi_log


def batch_only(n_runs):
    """Run the batch row alone and print its wall time, successes and peak memory as JSON."""
    import json

    from tiltquad import scenarios
    from tiltquad.scenarios.batch import run_batch
    from tiltquad.config import SinusoidWindConfig

    base = scenarios.load("paper-stabilization")
    batch = [base.model_copy(update={"wind": SinusoidWindConfig(amplitude=(1.0 + 0.001 * i, 0.8, 0.5))})
             for i in range(n_runs)]
    run_batch(batch[:4], jobs=2)  # writes the compile cache if cold; the timed pool loads it from disk
    t0 = time.perf_counter()
    items = run_batch(batch, jobs=2)
    wall = time.perf_counter() - t0
    print(json.dumps({"wall": wall, "ok": sum(i.status == "ok" for i in items),
                      "rss_parent_mb": _own_peak_rss_mb(),
                      "rss_worker_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e3}))


def _own_peak_rss_mb():
    """This process's peak resident set (MB) from /proc (getrusage's would carry over from the forking parent)."""
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1e3
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def _batch_in_subprocess(n_runs):
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, __file__, "--batch-only", str(n_runs)], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser(description="fast-kernel benchmarks")
    parser.add_argument("--baseline-seconds", type=float, default=22.5,
                        help="simulated seconds for the solve_ivp and Python rows (default: the whole run)")
    parser.add_argument("--batch-runs", type=int, default=1000, help="stabilization runs in the batch row (default 1000)")
    parser.add_argument("--repeat", type=int, default=5, help="repeats of the compiled run (best kept)")
    parser.add_argument("--batch-only", type=int, metavar="N", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.batch_only:
        return batch_only(args.batch_only)

    from tiltquad.scenarios.assemble import make_reference, run_scenario, sample_times
    from tiltquad.model.reference import InverseKinematicsReference

    full = _tracking()
    # IK reference: compiled (and warm-up), then Python
    ref = make_reference(full.reference, full.robot)
    t_grid = sample_times(full)
    xi0 = np.array(full.initial.xi)
    ref.tabulate(t_grid[:10], xi0, backend="compiled")
    t0 = time.perf_counter()
    table = ref.tabulate(t_grid, xi0, backend="compiled")
    ik_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    table_py = ref.tabulate(t_grid, xi0, backend="python")
    ik_py = time.perf_counter() - t0
    assert isinstance(ref, InverseKinematicsReference) and table.complete and table_py.complete
    ik_gap = np.max(np.abs(table.x1d - table_py.x1d))

    # the run itself
    run_scenario(full.model_copy(update={"duration": 0.1}), reference=table)  # compile / load cache
    best = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        fast = run_scenario(full, reference=table)
        best = min(best, time.perf_counter() - t0)
    short = _tracking(args.baseline_seconds)
    n_short = int(round(short.duration / short.sample_time)) + 1
    t0 = time.perf_counter()
    from tiltquad.scenarios.assemble import make_controller, make_wind
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.sim import Plant, simulate

    t0 = time.perf_counter()
    slow = simulate(Plant(short.robot, make_wind(short.wind)), make_controller(short.controller, Dynamics(short.robot)),
                    table, xi0=short.initial.xi, duration=short.duration, sample_time=short.sample_time,
                    backend="python")
    py_wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    base_xi = solve_ivp_run(short, table)
    ivp_wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    np_xi = solve_ivp_run(short, table, numpy_model=True)
    ivp_np_wall = time.perf_counter() - t0
    fast_short_wall = best * short.duration / full.duration
    gap_ivp = max(np.max(np.abs(base_xi - fast.xi[:n_short])), np.max(np.abs(np_xi - fast.xi[:n_short])))
    gap_py = np.max(np.abs(slow.xi - fast.xi[:n_short]))

    # the realistic tracking run (limits, lags, Dryden, payload), BC: the pseudo-inverse and the constrained
    # allocation, interleaved; the pseudo-inverse run also on the Python path
    from tiltquad import scenarios
    from tiltquad.actuation import ALLOCATIONS
    from tiltquad.scenarios.assemble import tabulate_reference
    from tiltquad.config import BCConfig

    base = scenarios.load("realistic-tracking").model_copy(update={"controller": BCConfig()})
    real_table = tabulate_reference(base)
    real = {m: base.model_copy(update={"allocation": ALLOCATIONS[m].Config()}) for m in ("pinv", "constrained")}
    real["adrc"] = scenarios.load("realistic-tracking")  # as shipped: the ADRC, the constrained allocation
    real_best = {}
    for m, sc in real.items():
        run_scenario(sc.model_copy(update={"duration": 0.1}), reference=real_table)
        real_best[m] = np.inf
    for _ in range(args.repeat):
        for m, sc in real.items():
            t0 = time.perf_counter()
            real_fast = run_scenario(sc, reference=real_table)
            real_best[m] = min(real_best[m], time.perf_counter() - t0)
            assert real_fast.status == "ok" and real_fast.meta["backend"] == "compiled"
    real_fast = run_scenario(real["pinv"], reference=real_table)
    t0 = time.perf_counter()
    real_slow = run_scenario(real["pinv"], reference=real_table, backend="python")
    real_py = time.perf_counter() - t0
    assert real_slow.status == "ok"
    gap_real = np.max(np.abs(real_fast.xi - real_slow.xi))

    # batch of stabilization runs on 2 workers, in a fresh process so its memory is its own
    batch = _batch_in_subprocess(args.batch_runs)
    log_mb = sum(a.nbytes for a in fast.signals.values()) / 1e6
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    batch_wall = batch["wall"]

    sim = full.duration
    print(f"{'what':58s} {'wall s':>9s} {'x real time':>12s} {'ratio':>10s}")
    line = lambda what, wall, simulated, ratio="": print(f"{what:58s} {wall:9.3f} {simulated / wall if simulated else float('nan'):12.1f} {ratio:>10s}")  # noqa: E731
    line(f"tracking, solve_ivp per 1 ms segment, numpy model ({short.duration:g} s)", ivp_np_wall, short.duration,
         f"{ivp_np_wall / fast_short_wall:.0f}x")
    line(f"tracking, solve_ivp per 1 ms segment, Pinocchio ({short.duration:g} s)", ivp_wall, short.duration,
         f"{ivp_wall / fast_short_wall:.0f}x")
    line(f"tracking, Python loop + Pinocchio ({short.duration:g} s)", py_wall, short.duration,
         f"{py_wall / fast_short_wall:.0f}x")
    line("tracking, compiled loop (22.5 s, warm, best)", best, sim, "1x")
    line("realistic tracking, BC, pinv: Python loop (22.5 s)", real_py, sim, f"{real_py / real_best['pinv']:.0f}x")
    line("realistic tracking, BC, pinv: compiled (warm, best)", real_best["pinv"], sim, "1x")
    line("realistic tracking, constrained: compiled (warm, best)", real_best["constrained"], sim,
         f"{real_best['constrained'] / real_best['pinv']:.2f}x")
    line("realistic tracking, ADRC, constrained: compiled (warm, best)", real_best["adrc"], sim,
         f"{real_best['adrc'] / real_best['pinv']:.2f}x")
    line("IK reference of the helix, Python (22501 samples)", ik_py, 0, f"{ik_py / ik_fast:.0f}x")
    line("IK reference of the helix, compiled", ik_fast, 0, "1x")
    line("tracking with its IK reference, compiled", best + ik_fast, sim)
    print(f"{'batch: %d stabilization runs (25 s) on 2 workers' % args.batch_runs:58s} {batch_wall:9.3f} "
          f"{args.batch_runs * 60 / batch_wall:9.0f} runs/min ({batch['ok']} ok)")
    print(f"that batch (metrics only), peak resident: parent {batch['rss_parent_mb']:.0f} MB + 2 workers x "
          f"{batch['rss_worker_mb']:.0f} MB = {batch['rss_parent_mb'] + 2 * batch['rss_worker_mb']:.0f} MB at most")
    print(f"max |xi| gap to compiled: solve_ivp {gap_ivp:.2e}, Python loop {gap_py:.2e}, realistic {gap_real:.2e}; "
          f"IK paths {ik_gap:.2e}")
    print(f"one run's logged signals: {log_mb:.1f} MB; peak RSS of this process: {rss_mb:.0f} MB")


if __name__ == "__main__":
    main()
