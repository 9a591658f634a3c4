"""The paper's simulation study re-done: both scenarios, both controllers, with and without wind.

:func:`reproduce` runs the eight runs (in worker processes), measures them,
and writes ``results.json``, every signal (CSV and NPZ) and the report.
"""

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..sim.result import COORDS
from ..core.variants import label, section

#: The study sets: their shipped scenario files, controllers (the main tables) and variants (runs
#: compared beside them). 'paper' is the paper's idealised study, with the implicit BSTSMC beside
#: the paper's law; 'realistic' adds actuator limits and lags, Dryden wind and a payload, the
#: first-order SMC and the conditioned BSTSMC, and a sweep of the actuator lags.
SETS = {
    "paper": {"files": {"stabilization": "paper-stabilization", "tracking": "paper-tracking"},
              "controllers": ("bc", "bstsmc"), "variants": ("bstsmc-implicit",), "lag_sweep": False},
    "realistic": {"files": {"stabilization": "realistic-stabilization", "tracking": "realistic-tracking"},
                  "controllers": ("bc", "smc", "bstsmc", "bstsmc-conditioned", "adrc"), "variants": (),
                  "lag_sweep": True},
}
CONTROLLERS = SETS["paper"]["controllers"]
#: The paper's estimate of the disturbance bound ("||dZ|| < 80"), for the gain conditions (27)/(33).
PAPER_DISTURBANCE_BOUND = 80.0
SCENARIOS = SETS["paper"]["files"]
#: The motor and servo time constants of the lag sweep (s).
LAG_SWEEP_S = (0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.03)
#: The decoupling runs (shipped scenarios): what moves and which coordinates are held (paper order).
DECOUPLING = {"translate": {"file": "decoupling-translate", "moved": (0,), "held": (3, 4, 5)},
              "rotate": {"file": "decoupling-rotate", "moved": (3, 4), "held": (0, 1, 2)}}
#: The contact runs (shipped scenarios), each flown with every (force loop, position controller) of
#: CONTACT_LOOPS: the scenario's hybrid loop first, then the admittance loop, then the position
#: controllers alone (force loop 'none').
CONTACT = {"push": "contact-push", "slide": "contact-slide"}
CONTACT_LOOPS = (("hybrid", "bc"), ("hybrid", "bstsmc"), ("admittance", "bc"), ("none", "bc"), ("none", "bstsmc"))
#: Every how many samples the contact runs' series are kept for the report's figures.
CONTACT_DECIMATION = 10


@dataclass(frozen=True)
class RunSpec:
    """One run of the study: scenario ('stabilization' or 'tracking'), controller, wind on or off."""

    scenario: str
    controller: str
    wind: bool
    set_name: str = "paper"

    @property
    def run_id(self):
        return f"{self.scenario}-{self.controller}-{'wind' if self.wind else 'nowind'}"


def study_specs(set_name="paper"):
    """The runs of a study set, in report order (the paper's: eight)."""
    if set_name not in SETS:
        from ..core.errors import UserError

        raise UserError(f"--set: unknown study set {set_name!r}; choose one of {', '.join(SETS)}")
    spec = SETS[set_name]
    ctrls = spec["controllers"] + spec["variants"]
    return [RunSpec(s, c, w, set_name) for s in spec["files"] for w in (True, False) for c in ctrls]


def scenario_for(spec, substeps=None):
    """The validated scenario of a run: the shipped paper file with the run's controller and wind."""
    from .. import scenarios
    from ..config import IntegratorConfig, NoWindConfig
    from ..control import CONTROLLERS as REGISTRY

    base = scenarios.load(SETS[spec.set_name]["files"][spec.scenario])
    fields = section(spec.controller)
    update = {"name": spec.run_id, "controller": REGISTRY[fields["kind"]].Config(**fields)}
    if not spec.wind:
        update["wind"] = NoWindConfig()
    if substeps is not None:
        update["integrator"] = IntegratorConfig(method=base.integrator.method, substeps=substeps)
    return base.model_copy(update=update)


def run_conditions(scenario):
    """What a run was flown under, as the report states it: the wind's kind and the times it is on
    (s; ``t_off`` None: to the end), the allocation's method, the sample time (s), the integrator and
    its substeps, and whether the actuators are the paper's ideal ones (no limits, no lags)."""
    from ..analysis.metrics import wind_on

    return {"wind": scenario.wind.kind, "wind_on_s": wind_on(scenario.wind),
            "allocation": scenario.allocation_config.method, "sample_time_s": scenario.sample_time,
            "integrator": scenario.integrator.method, "substeps": scenario.integrator.substeps,
            "duration_s": scenario.duration, "ideal_actuators": scenario.plant_robot.actuators.ideal}


def run_metrics(spec, scenario, result):
    """The measures of one run, as a JSON-ready dict in the shape of ``results.json``
    (:func:`tiltquad.scenarios.measures.measure_run` with the run's identity; settling times for the
    stabilization runs, the gain conditions for the BSTSMC)."""
    from ..scenarios.measures import measure_run

    entry = {"scenario": spec.scenario, "controller": spec.controller, "wind": spec.wind, "id": spec.run_id,
             "label": label(spec.controller), "kind": scenario.controller.kind,
             "wind_description": scenario.wind.describe(), "conditions": run_conditions(scenario)}
    if scenario.controller.kind == "bstsmc":
        entry["variant"] = {"discretization": scenario.controller.discretization,
                            "anti_windup": scenario.controller.anti_windup}
    entry.update(measure_run(scenario, result, full=True))
    if not result.ok:
        entry["status"] = f"{result.status}: {result.message}"
    if spec.scenario != "stabilization":
        entry.pop("settling_time_s", None)
    if scenario.controller.kind == "bstsmc" and result.samples >= 2:
        from ..control import SuperTwistingController
        from ..model.dynamics import Dynamics

        c = scenario.controller
        ctrl = SuperTwistingController(Dynamics(scenario.robot), k1=c.k1, rho1=c.rho1, rho2=c.rho2)
        entry["gain_conditions"] = ctrl.gain_conditions(PAPER_DISTURBANCE_BOUND)
    return entry


def _tabulate(set_name):
    from .. import scenarios
    from ..scenarios.assemble import tabulate_reference

    start = time.perf_counter()
    table = tabulate_reference(scenarios.load(SETS[set_name]["files"]["tracking"]))
    return table, time.perf_counter() - start


_WARM = set()


def _warm_up(scenario, table):
    """Load (or compile, on a cold cache) the loop once per process, so run wall times exclude it."""
    from ..scenarios.assemble import run_scenario

    key = (scenario.controller.kind, scenario.wind.kind)
    if key not in _WARM:
        short = scenario.model_copy(update={"duration": 2 * scenario.sample_time})
        run_scenario(short, reference=table)
        _WARM.add(key)


class Storage(NamedTuple):
    """How a study keeps its runs' series: the precision of ``runs/*.parquet`` ('float32': about 7
    significant digits, about 40 % of the size; 'float64': every bit) and whether a CSV is written too."""

    precision: str = "float32"
    csv: bool = False


def _run(spec, table, runs_dir, substeps=None, storage=Storage()):
    from ..scenarios.assemble import run_scenario

    scenario = scenario_for(spec, substeps)
    _warm_up(scenario, table)
    start = time.perf_counter()
    result = run_scenario(scenario, reference=table)
    wall = time.perf_counter() - start
    result.meta["wall_s"] = wall
    entry = run_metrics(spec, scenario, result)
    entry["wall_s"] = wall
    entry["real_time_factor"] = float(result.t[-1] / wall) if result.samples else 0.0
    _save(result, runs_dir, spec.run_id, storage)
    return spec, entry, result


def _save(result, runs_dir, name, storage):
    """A run's series in ``runs_dir/name.parquet`` (and ``.csv``) as ``storage`` says; nothing without a folder."""
    if runs_dir is not None:
        result.save_parquet(Path(runs_dir) / f"{name}.parquet", precision=storage.precision)
        if storage.csv:
            result.save_csv(Path(runs_dir) / f"{name}.csv")


def _say(msg):
    """The study's log lines: shown to a person at a terminal (see :mod:`tiltquad.core.progress`)."""
    from ..core.progress import shown

    if shown():
        print(msg, file=sys.stderr, flush=True)


def run_study(specs=None, jobs=2, runs_dir=None, substeps=None, reference_table=None, say=_say, storage=Storage()):
    """Run the study's runs in ``jobs`` processes (each run's series saved in ``runs_dir`` as ``storage`` says).

    ``reference_table`` reuses a tabulated tracking reference instead of
    solving the inverse kinematics again; ``substeps`` overrides the plant
    steps per sample.

    Returns
    -------
    entries : list of dict
        ``run_metrics`` of each run (in ``specs`` order), with wall time.
    results : dict of str to SimResult
        By run id.
    reference : dict
        The tracking reference's table and IK statistics (if a tracking run was asked for).
    """
    from ..core.parallel import TaskRunner

    specs = study_specs() if specs is None else specs
    start = time.perf_counter()
    entries, results, reference = {}, {}, {}
    tracking = [s for s in specs if s.scenario == "tracking"]
    total = len(specs) + bool(tracking and reference_table is None)
    done = 0
    with TaskRunner(jobs=jobs) as runner:
        if tracking and reference_table is None:
            runner.submit("ik", _tabulate, tracking[0].set_name)
            say(f"[{time.perf_counter() - start:6.1f} s] started: inverse kinematics of the tracking reference")
        elif tracking:
            reference = {"table": reference_table, "wall_s": None}
        if not runner.serial and runner.client is None:  # here, beside the IK's worker: the others load it
            from ..scenarios.assemble import compile_loop

            compile_loop()
        for spec in specs:
            if spec.scenario != "tracking" or reference_table is not None:
                runner.submit(spec, _run, spec, reference_table, runs_dir, substeps, storage)
        for what, value in runner.results():
            done += 1
            stamp = f"[{time.perf_counter() - start:6.1f} s] {done}/{total}"
            if what == "ik":
                table, wall = value
                reference = {"table": table, "wall_s": wall}
                it = table.iterations[: table.valid]
                say(f"{stamp} IK reference: {table.valid} samples, {it.mean():.1f} LM steps per sample, {wall:.1f} s"
                    + ("" if table.complete else f" -- {table.message}"))
                for spec in tracking:
                    runner.submit(spec, _run, spec, table, runs_dir, substeps, storage)
                continue
            spec, entry, result = value
            entries[spec.run_id], results[spec.run_id] = entry, result
            say(f"{stamp} {spec.run_id}: {result.status}, {entry['wall_s']:.1f} s wall, "
                f"{entry['real_time_factor']:.1f}x real time")
    return [entries[s.run_id] for s in specs], results, reference


def _sweep_scenario(set_name, tau, limits, discretization, anti_windup):
    """The realistic stabilization (no payload) with motor and servo lags ``tau`` (s), the realistic limits
    or none, and a BSTSMC variant."""
    import dataclasses

    from .. import scenarios
    from ..actuation import ALLOCATIONS
    from ..config import BSTSMCConfig
    from ..model.robot import Actuators

    base = scenarios.load(SETS[set_name]["files"]["stabilization"])
    a = base.robot.actuators
    if limits:
        acts = dataclasses.replace(a, motor_time_constant=tau, servo_time_constant=tau,
                                   tilt_rate_max=a.tilt_rate_max if tau > 0 else None)
    else:
        acts = Actuators(motor_time_constant=tau, servo_time_constant=tau)
    robot = dataclasses.replace(base.robot, actuators=acts)
    return base.model_copy(update={
        "name": f"lag-{tau * 1e3:g}ms-{'limits' if limits else 'free'}-{discretization}-{anti_windup}",
        "robot": robot, "payload": None,
        "allocation": ALLOCATIONS["constrained" if limits else "pinv"].Config(),
        "controller": BSTSMCConfig(discretization=discretization, anti_windup=anti_windup)})


def _sweep_run(set_name, tau, limits, discretization, anti_windup):
    from ..scenarios.assemble import run_scenario
    from ..analysis.metrics import sample_jitter, total_variation_rate

    scenario = _sweep_scenario(set_name, tau, limits, discretization, anti_windup)
    result = run_scenario(scenario)
    row = {"tau_s": tau, "limits": limits, "discretization": discretization, "anti_windup": anti_windup,
           "status": str(result.status), "message": result.message, "t_end_s": float(result.t[-1])}
    if result.ok:
        k = int(round(15.0 / scenario.sample_time))
        row["w_jitter_rms"] = float(np.max(sample_jitter(result.w, k)))
        row["w_tv_per_s"] = float(np.max(total_variation_rate(result.t[k:], result.w[k:])))
    return row


def lag_sweep(set_name="realistic", jobs=2, say=None):
    """The actuator-lag sweep of the BSTSMC's discretizations: the realistic stabilization (no payload)
    with equal motor and servo time constants :data:`LAG_SWEEP_S`, without limits (the paper's law and
    the implicit one) and with the limits (both conditioned). Each row: status, and the rotor-speed
    jitter (max over rotors of the RMS sample-to-sample change after 15 s, rad/s) and total
    variation per second where the run completed."""
    from ..core.parallel import run_all

    cases = [(tau, limits, disc, "conditioned" if limits else "none") for limits in (False, True)
             for tau in LAG_SWEEP_S for disc in ("explicit", "implicit")]
    rows = run_all(_sweep_run, [(set_name, *case) for case in cases], jobs=jobs, label="lag sweep")
    if say is not None:
        say(f"lag sweep: {len(rows)} runs, {sum(r['status'] == 'ok' for r in rows)} completed")
    return {"lags_s": list(LAG_SWEEP_S), "rows": rows}


def _decoupling_scenario(set_name, case, controller):
    """A decoupling scenario flown by ``controller`` (a variant name); in the realistic set with the
    realistic robot's actuators and allocation (no wind, no payload: the coupling alone)."""
    from .. import scenarios

    base = scenarios.load(DECOUPLING[case]["file"])
    changes = {"name": f"decoupling-{case}-{controller}", "controller": section(controller)}
    if set_name != "paper":
        real = scenarios.load(SETS[set_name]["files"]["stabilization"])
        changes.update(robot=real.robot, allocation=real.allocation_config)
    return base.with_changes(**changes)


def _decoupling_run(set_name, case, controller, runs_dir=None, storage=Storage()):
    from ..scenarios.assemble import run_scenario
    from ..analysis.metrics import held_deviation, settling_time

    scenario = _decoupling_scenario(set_name, case, controller)
    result = run_scenario(scenario)
    _save(result, runs_dir, scenario.name, storage)
    spec = DECOUPLING[case]
    worst, rms_dev = held_deviation(result.e1, spec["held"])
    settle = settling_time(result.t, result.e1) if result.ok else None
    return {"case": case, "controller": controller, "status": str(result.status), "message": result.message,
            "t_end_s": float(result.t[-1]), "held": [COORDS[i] for i in spec["held"]],
            "held_max": [float(v) for v in worst], "held_rms": [float(v) for v in rms_dev],
            "moved": [COORDS[i] for i in spec["moved"]],
            "moved_settling_s": None if settle is None else [_finite(settle[i]) for i in spec["moved"]]}


def _finite(value):
    value = float(value)
    return value if np.isfinite(value) else None


def decoupling(set_name="paper", jobs=2, runs_dir=None, storage=Storage()):
    """The paper's decoupling claim, measured: every controller of the set on
    :data:`DECOUPLING`'s two scenarios (a 1 m step in x at zero attitude; a 20 deg roll and pitch
    change at a held position). Each row: status, the held coordinates' largest and RMS deviation
    (m or rad) and the moved coordinates' settling times (s). Each run's series are saved in
    ``runs_dir`` (as ``storage`` says)."""
    from ..core.parallel import run_all

    cases = [(set_name, case, c, runs_dir, storage) for case in DECOUPLING for c in SETS[set_name]["controllers"]]
    return {"rows": run_all(_decoupling_run, cases, jobs=jobs, label="decoupling")}


def contact_scenario(set_name, case, loop, controller):
    """A contact scenario (:data:`CONTACT`) flown with the force loop ``loop`` ('hybrid', 'admittance' or
    'none') around ``controller`` (a variant name); in the realistic set with the realistic robot's
    actuators and allocation."""
    from .. import scenarios

    base = scenarios.load(CONTACT[case])
    changes = {"name": f"contact-{case}-{loop}-{controller}", "controller": section(controller),
               "force_control": {**base.force_control.model_dump(mode="json"), "kind": loop}}
    if set_name != "paper":
        real = scenarios.load(SETS[set_name]["files"]["stabilization"])
        changes.update(robot=real.robot, allocation=real.allocation_config)
    return base.with_changes(**changes)


def _contact_run(set_name, case, loop, controller, runs_dir=None, storage=Storage()):
    from ..scenarios.assemble import run_scenario
    from ..analysis.metrics import contact_metrics

    scenario = contact_scenario(set_name, case, loop, controller)
    result = run_scenario(scenario)
    _save(result, runs_dir, scenario.name, storage)
    row = {"case": case, "loop": loop, "controller": controller, "id": scenario.name, "status": str(result.status),
           "message": result.message, "t_end_s": float(result.t[-1])}
    row.update(contact_metrics(scenario, result))
    k = slice(None, None, CONTACT_DECIMATION)
    series = {"t": result.t[k], "f_n": (result.f_contact @ scenario.force_control.unit_normal)[k],
              "tool": result.xi_e[k, :3], "tool_ref": result.xi_ed[k, :3]}
    return row, series


def contact(set_name="paper", jobs=2, runs_dir=None, storage=Storage()):
    """Contact and force control: :data:`CONTACT`'s two scenarios (push 5 N on a wall for 10 s; slide
    0.5 m along it at 5 N), each flown with every loop of :data:`CONTACT_LOOPS`. Returns ``(doc, series)``:
    ``doc["rows"]`` the runs' :func:`~tiltquad.analysis.metrics.contact_metrics` with their status, ``series`` by
    run id the decimated time (s), normal force (N), tool position and its reference (m, F_W) for the
    figures. Each run's series are saved in ``runs_dir`` (as ``storage`` says)."""
    from ..core.parallel import run_all

    cases = [(set_name, case, loop, c, runs_dir, storage) for case in CONTACT for loop, c in CONTACT_LOOPS]
    from .. import scenarios

    out = run_all(_contact_run, cases, jobs=jobs, label="contact")
    doc = {"rows": [row for row, _ in out], "transient_s": scenarios.load(CONTACT["push"]).force_control.transient}
    return doc, {row["id"]: series for row, series in out}


@dataclass
class Study:
    """A finished study: the ``results.json`` document, the runs by id, the tracking reference table and
    the contact runs' decimated series by id (:func:`contact`)."""

    doc: dict
    results: dict
    reference_table: object = None
    contact_series: dict = None


def reproduce(out_dir, jobs=2, say=_say, set_name="paper", storage=Storage()):
    """Re-do a study set (default: the paper's) and write everything to ``out_dir``; returns a :class:`Study`.

    ``storage``: the precision of the runs' series in ``out_dir/runs`` and whether CSV copies are
    written (:class:`Storage`; the measures in ``results.json`` are computed in float64 whatever it is).
    """
    from ..core.folders import check_places
    from ..report import write_report

    out = Path(out_dir)
    check_places(out, ("results.json", "report.html", "report.md"), ("runs", "figures"), "study")  # before any run
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    entries, results, reference = run_study(study_specs(set_name), jobs=jobs, runs_dir=runs_dir, say=say, storage=storage)
    doc = {
        "set": set_name,
        "controllers": list(SETS[set_name]["controllers"]),
        "variants": list(SETS[set_name]["variants"]),
        "labels": {name: label(name) for name in SETS[set_name]["controllers"] + SETS[set_name]["variants"]},
        "runs": entries,
        "paper": _paper_numbers(),
        "reference": {"ik_wall_s": reference.get("wall_s"),
                      "ik_mean_iterations": float(np.mean(reference["table"].iterations)) if reference else None,
                      "ik_max_iterations": int(np.max(reference["table"].iterations)) if reference else None},
        "conventions": "docs/model.md of the tiltquad project; see report.md",
        "integrator": _integrator_summary(set_name),
        "runs_wall_s": time.perf_counter() - start,
        "series": {"folder": "runs", "precision": storage.precision, "csv": storage.csv},
    }
    if SETS[set_name]["lag_sweep"]:
        say(f"[{time.perf_counter() - start:6.1f} s] lag sweep: {4 * len(LAG_SWEEP_S)} runs")
        doc["lag_sweep"] = lag_sweep(set_name, jobs=jobs)
    say(f"[{time.perf_counter() - start:6.1f} s] decoupling: {len(DECOUPLING) * len(SETS[set_name]['controllers'])} runs")
    doc["decoupling"] = decoupling(set_name, jobs=jobs, runs_dir=runs_dir, storage=storage)
    say(f"[{time.perf_counter() - start:6.1f} s] contact: {len(CONTACT) * len(CONTACT_LOOPS)} runs")
    doc["contact"], contact_series = contact(set_name, jobs=jobs, runs_dir=runs_dir, storage=storage)
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    say(f"[{time.perf_counter() - start:6.1f} s] writing the report: figures and animations")
    write_report(out, doc, results, jobs=jobs, contact_series=contact_series)
    say(f"[{time.perf_counter() - start:6.1f} s] report written")
    doc["total_wall_s"] = time.perf_counter() - start
    (out / "results.json").write_text(json.dumps(doc, indent=1))
    return Study(doc, results, reference.get("table"), contact_series)


def _integrator_summary(set_name="paper"):
    sc = scenario_for(study_specs(set_name)[0])
    return {"method": sc.integrator.method, "step_s": sc.sample_time / sc.integrator.substeps,
            "controller_sample_s": sc.sample_time, "hold": "zero-order"}


def _paper_numbers():
    from ..model.paper import SETTLING_TIME_POSITION, TABLE_III

    return {"table_iii": TABLE_III, "settling_time_position_s": SETTLING_TIME_POSITION}
