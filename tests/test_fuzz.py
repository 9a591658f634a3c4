"""The input rule, fuzzed: any mutation of a shipped scenario or campaign file either runs (exit 0,
or 1 with its results saved) or is refused before any work (exit 2, every line naming the file);
never a traceback, never exit 3.

The mutations (Hypothesis): a value replaced by another type, NaN, +-inf, a huge or tiny number,
a negative, an expression that overflows; a list made shorter or longer; a key deleted or an
unknown one added; bytes of the file broken. Examples are derived from a fixed seed
(``derandomize``): the suite tries the same ones on every machine, so a failure is never a
fluke, and a new one is found by raising ``max_examples`` locally.
"""

import copy
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tiltquad import scenarios
from tiltquad.campaign import shipped as campaigns
from tiltquad.cli import main

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _short(name):
    """A shipped scenario cut to 0.6 s (its windows and pick-up moved inside), so that one that runs runs fast."""
    data = tomllib.loads(scenarios.text(name))
    data["duration"] = 0.6
    if "rms_windows" in data:
        data["rms_windows"] = [[0.1, 0.3], [0.3, 0.6]]
    if "payload" in data:
        data["payload"]["t_attach"] = 0.3
    if isinstance(data.get("reference"), dict) and "t_start" in data["reference"]:
        data["reference"]["t_start"] = 0.2
    return data


BASES = {name: _short(name) for name in scenarios.names()}

ODD_VALUES = st.one_of(
    st.sampled_from([float("nan"), float("inf"), float("-inf"), 0, 0.0, -1, -1.0, 1e300, -1e300, 1e12, 5e-324,
                     1e-300, True, "", "abc", "10**400", "pi/0", "1e999", "nan", "-inf", [], {}, [[]], "\u00e9\u0000"]),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=12),
)


def _paths(tree, prefix=()):
    """Every path to a value (tables, lists and leaves) in a TOML mapping."""
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else ()
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


def _at(tree, path):
    for key in path[:-1]:
        tree = tree[key]
    return tree


@st.composite
def mutated(draw, bases):
    """A base mapping with one to three mutations applied."""
    name = draw(st.sampled_from(sorted(bases)))
    data = copy.deepcopy(bases[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        if not paths:  # everything deleted already (a one-section tree): nothing left to mutate
            break
        path = draw(st.sampled_from(paths))
        parent, key = _at(data, path), path[-1]
        action = draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown", "resize", "negate"]))
        if action == "replace":
            parent[key] = draw(ODD_VALUES)
        elif action == "delete":
            del parent[key]
        elif action == "unknown" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "k_9", "mass ", "Duration"]))] = draw(ODD_VALUES)
        elif action == "resize" and isinstance(parent[key], list):
            n = draw(st.integers(0, 12))
            parent[key] = (parent[key] * 12)[:n] if parent[key] else [1.0] * n
        elif action == "negate" and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
            parent[key] = -parent[key] * draw(st.sampled_from([1, 10, 1e6]))
    return name, data


def _broken_bytes(text, draw):
    raw = bytearray(text.encode())
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(raw)))
        raw[at:at + draw(st.integers(0, 3))] = draw(st.binary(min_size=0, max_size=4))
    return bytes(raw)


def _write_toml(path, tree, draw):
    """Write ``tree`` as TOML to ``path``, its bytes broken when ``draw`` says so; False when the tree
    has no TOML form (a user cannot write it either)."""
    try:
        text = tomli_w.dumps(tree)
    except (TypeError, ValueError):
        return False
    if draw(st.booleans(), label="break bytes"):
        path.write_bytes(_broken_bytes(text, draw))
    else:
        path.write_text(text)
    return True


def assert_rule(code, err, source, out=None):
    """The rule, for one command's exit code and standard error."""
    lines = err.strip().splitlines()
    event(f"exit {code}")
    assert "Traceback" not in err and code in (0, 1, 2), (code, err)
    if code == 2:
        assert lines, "refused without a word"
        errors = [line for line in lines if line.startswith("error: ")]
        assert errors == lines[-len(errors):] and errors, lines
        for line in errors:
            assert str(source) in line, f"does not name the file: {line}"
    elif out is not None:
        assert (out / "result.parquet").exists(), "a run that ended kept no result"


@FUZZ
@given(case=mutated(BASES), data=st.data())
def test_fuzzed_scenarios_run_or_are_refused(tmp_path_factory, capsys, case, data):
    name, tree = case
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / f"{name}.toml"
    if not _write_toml(path, tree, data.draw):
        return
    out = folder / "out"
    code = main(["run", str(path), "--out", str(out)])
    assert_rule(code, capsys.readouterr().err, path, out)


def _short_campaign():
    data = tomllib.loads(campaigns.text("bc-vs-bstsmc-wind"))
    data["base"] = "fuzz-base.toml"
    data["keep_series"] = [0]
    for v in data["vary"]:
        if v["field"] == "payload.t_attach":
            v["values"] = [0.3]
    return {"bc-vs-bstsmc-wind": data}


CAMPAIGNS = _short_campaign()


@FUZZ
@given(case=mutated(CAMPAIGNS), data=st.data())
def test_fuzzed_campaigns_run_or_are_refused(tmp_path_factory, capsys, case, data):
    _, tree = case
    folder = tmp_path_factory.mktemp("fuzz-campaign")
    (folder / "fuzz-base.toml").write_text(tomli_w.dumps(BASES["paper-stabilization"]))
    path = folder / "campaign.toml"
    if not _write_toml(path, tree, data.draw):
        return
    code = main(["campaign", str(path), "--out", str(folder / "out"), "--runs", "2", "--jobs", "1"])
    err = capsys.readouterr().err
    assert_rule(code, err, path)
    if code == 0:
        assert (folder / "out" / "runs.parquet").exists()


@pytest.mark.parametrize("name", sorted(BASES))
def test_the_fuzz_bases_run(tmp_path, capsys, name):
    """The unmutated bases run: the fuzz starts from inputs that are accepted."""
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(BASES[name]))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0, capsys.readouterr().err


# --- the places where a scenario names files, and force tasks: fuzzed on their own ---------------------------

FORCE_BASES = {name: BASES[name] for name in ("contact-push", "contact-slide")}
FORCE_SECTIONS = ("contact", "force_control", "reference", "payload", "sensing")


@st.composite
def mutated_in(draw, bases, sections):
    """A base with one to three mutations, each inside one of ``sections`` (its contact, force loop,
    waypoints...): the fuzz spends its examples where a force task's consistency is checked."""
    name = draw(st.sampled_from(sorted(bases)))
    data = copy.deepcopy(bases[name])
    inside = {k: v for k, v in data.items() if k in sections}
    name_, sub = draw(mutated({"x": inside}))
    data.update(sub)
    for key in set(inside) - set(sub):
        data.pop(key, None)
    return name, data


@FUZZ
@given(case=mutated_in(FORCE_BASES, FORCE_SECTIONS), data=st.data())
def test_fuzzed_force_tasks_contact_and_waypoints_run_or_are_refused(tmp_path_factory, capsys, case, data):
    name, tree = case
    _runs_or_is_refused(tmp_path_factory.mktemp("fuzz-force") / f"{name}.toml", tree, capsys)


def _runs_or_is_refused(path, tree, capsys):
    """Write ``tree`` to ``path`` as TOML and ``tiltquad run`` it under the rule (one TOML cannot hold: skipped)."""
    try:
        path.write_text(tomli_w.dumps(tree))
    except (TypeError, ValueError):
        return  # not expressible in TOML: a user cannot write it either
    out = path.parent / "out"
    code = main(["run", str(path), "--out", str(out)])
    assert_rule(code, capsys.readouterr().err, path, out)


_LAW = (Path(__file__).resolve().parents[1] / "examples" / "pd_law.py").read_text()
LAW_SOURCES = {
    "as shipped": _LAW,
    "raises": _LAW.replace("    return 0", "    if t > 0.1:\n        raise ValueError('x')\n    return 0"),
    "past its array": _LAW.replace("    return 0", "    f_qm[int(t * 1e4)] = 0.0\n    return 0"),
    "exits on import": "import sys\nsys.exit(3)\n" + _LAW,
    "undecorated": _LAW.replace("@controller_law\n", ""),
    "wrong signature": _LAW.replace("achieved, contact, params", "params"),
    "not python": _LAW.replace("def pd_law", "def pd_law pd_law"),
    "returns a code": _LAW.replace("    return 0", "    return 7 if t > 0.1 else 0"),
    "returns a fraction": _LAW.replace("    return 0", "    return 0.5"),
}
LAW_BASE = tomllib.loads((Path(__file__).resolve().parents[1] / "examples" / "compiled-controller.toml").read_text())
LAW_BASE["duration"] = 0.3
_LAWS_WRITTEN = iter(range(10**9))


@settings(FUZZ, max_examples=20)  # each example compiles a law of its own (0.5-1 s)
@given(source=st.sampled_from(sorted(LAW_SOURCES)), case=mutated_in({"law": LAW_BASE}, ("controller",)),
       data=st.data())
def test_fuzzed_user_laws_run_or_are_refused(tmp_path_factory, capsys, source, case, data):
    _, tree = case
    folder = tmp_path_factory.mktemp("fuzz-law")
    module = f"fuzz_law_{next(_LAWS_WRITTEN)}"  # a module name is imported once per process
    text = LAW_SOURCES[source]
    if data.draw(st.booleans(), label="break the law's bytes"):
        (folder / f"{module}.py").write_bytes(_broken_bytes(text, data.draw))
    else:
        (folder / f"{module}.py").write_text(text)
    controller = tree.get("controller")
    if isinstance(controller, dict) and controller.get("law") == "pd_law.py:pd_law":
        controller["law"] = f"{module}.py:pd_law"
    _runs_or_is_refused(folder / "law.toml", tree, capsys)


def _grid_campaign():
    """A campaign whose grid names files: CSV winds and compiled laws, read from the campaign's folder."""
    return {"name": "grid-files", "base": "grid-base.toml", "runs": 4, "seed": 3,
            "vary": [{"field": "wind.file", "values": ["w0.csv", "w1.csv"]},
                     {"field": "controller.law", "values": ["grid_law_a.py:pd_law", "grid_law_b.py:pd_law"]}]}


GRID_CAMPAIGNS = {"grid": _grid_campaign()}
_GRID_BASE = dict(LAW_BASE, wind={"kind": "csv", "file": "w0.csv"})
_WIND_CSV = "t,fx,fy,fz\n0,0.5,0,0\n0.2,1.0,0.5,0\n1,0,0,0\n"


@settings(FUZZ, max_examples=12)  # each example compiles two laws of its own: about 1.3 s apiece
@given(case=mutated(GRID_CAMPAIGNS), data=st.data())
def test_fuzzed_campaign_grids_of_files_run_or_are_refused(tmp_path_factory, capsys, case, data):
    _, tree = case
    folder = tmp_path_factory.mktemp("fuzz-grid")
    tag = next(_LAWS_WRITTEN)
    base = copy.deepcopy(_GRID_BASE)
    base["controller"]["law"] = f"grid_law_a_{tag}.py:pd_law"
    (folder / "grid-base.toml").write_text(tomli_w.dumps(base))
    for name, text in (("w0.csv", _WIND_CSV), ("w1.csv", _WIND_CSV), (f"grid_law_a_{tag}.py", _LAW),
                       (f"grid_law_b_{tag}.py", _LAW)):
        what = data.draw(st.sampled_from(["as is", "as is", "broken", "missing"]), label=name)
        if what == "broken":
            (folder / name).write_bytes(_broken_bytes(text, data.draw))
        elif what == "as is":
            (folder / name).write_text(text)
    for v in tree.get("vary", []) if isinstance(tree.get("vary"), list) else []:
        if isinstance(v, dict) and v.get("field") == "controller.law" and isinstance(v.get("values"), list):
            v["values"] = [x.replace(".py", f"_{tag}.py") if isinstance(x, str) else x for x in v["values"]]
    path = folder / "campaign.toml"
    try:
        path.write_text(tomli_w.dumps(tree))
    except (TypeError, ValueError):
        return
    code = main(["campaign", str(path), "--out", str(folder / "out"), "--jobs", "1"])
    assert_rule(code, capsys.readouterr().err, path)
    if code == 0:
        assert (folder / "out" / "runs.parquet").exists()


def test_the_grid_fuzz_base_runs(tmp_path, capsys):
    """The unmutated grid campaign (all its files present) runs: its fuzz starts from an accepted input."""
    for name, text in (("w0.csv", _WIND_CSV), ("w1.csv", _WIND_CSV), ("grid_law_a.py", _LAW), ("grid_law_b.py", _LAW)):
        (tmp_path / name).write_text(text)
    base = copy.deepcopy(_GRID_BASE)
    base["controller"]["law"] = "grid_law_a.py:pd_law"
    (tmp_path / "grid-base.toml").write_text(tomli_w.dumps(base))
    path = tmp_path / "campaign.toml"
    path.write_text(tomli_w.dumps(_grid_campaign()))
    code = main(["campaign", str(path), "--out", str(tmp_path / "out"), "--jobs", "1"])
    assert code == 0, capsys.readouterr().err


# --- the benchmark's inputs (issue 37): controller specs, suite files, rows edited on resume, result files ---

_OPTION_KEYS = st.sampled_from(["k1", "k2", "rho1", "kp", "anti_windup", "discretization", "k1 ", "", "kind", "x"])
_OPTION_VALUES = st.one_of(
    st.sampled_from(["6", "-1", "nan", "inf", "1e400", "[1, 2, 3, 4, 5, 6, 7, 8]", "[1, -1, 1, 1, 1, 1, 1, 1]", "[1,",
                     "]", "\"a,b\"", "'x", "auto", "conditioned", "true", "", "{a = 1}", "[[1]]", "pi/2"]),
    st.text(max_size=6))


@st.composite
def controller_specs(draw):
    """A --controller string: a kind (or not one), then options (some given twice, some broken)."""
    name = draw(st.sampled_from(["bc", "smc", "bstsmc", "adrc", "bstsmc-conditioned", "bcc", "", "b|c", "bc\n"]))
    options = [f"{draw(_OPTION_KEYS)}={draw(_OPTION_VALUES)}" for _ in range(draw(st.integers(0, 3)))]
    if options and draw(st.booleans()):
        options.append(options[0])
    separator = draw(st.sampled_from([",", ", ", ",,"]))
    return name + (":" + separator.join(options) if options or draw(st.booleans()) else "")


@FUZZ
@given(spec=controller_specs())
def test_fuzzed_benchmark_controller_specs_plan_or_are_refused(spec):
    """A --controller string either gives a plan whose every scenario validated, or a ConfigError of one line
    per problem naming --controller (never another exception: the plan is made before any run)."""
    from tiltquad.benchmark import BenchmarkPlan
    from tiltquad.core.errors import ConfigError

    try:
        plan = BenchmarkPlan([spec], tasks=["hover"], tiers=["fast"], seeds=1)
    except ConfigError as exc:
        event("refused")
        assert str(exc) and all("--controller" in line or "controller" in line for line in str(exc).splitlines()), exc
        return
    event("planned")
    assert plan.scenario_of(0).controller.kind in ("bc", "smc", "bstsmc", "adrc")
    assert "\n" not in plan.controllers[0].name


def _suite_base():
    """The shipped suite cut to two tasks (its tiers whole): a suite file a user starts from."""
    from tiltquad.benchmark.suite import SUITES_DIR

    data = tomllib.loads((SUITES_DIR / "v1.toml").read_text())
    data["tasks"] = {k: data["tasks"][k] for k in ("hover", "push")}
    # and v2's fields: a tier with a plant unlike the model, drawn factors and wind; the arm judged
    v2 = tomllib.loads(tomli_w.dumps(data))
    v2["tiers"]["mismatch"] = {**v2["tiers"]["hardware"], "plant": {"rotors": {"kd": 2.0e-7}},
                               "plant_factors": {"body.mass": {"low": 1.0, "high": 1.25},
                                                 "arm.link1.mass": {"low": 0.8, "high": 1.2}},
                               "wind": {"intensity": "moderate"}, "wind_factor": 1.5}
    v2["tasks"]["hover"].update(joints_max_rad=0.1, tool_max_m=0.1, arm_from_s=1.0, diverged_m=1.0,
                                diverged_deg=45.0, worst_score=1.0, score_resolution=1e-4)
    v2["tasks"]["push"].update(impact_max_n=30.0)
    return {"v1": data, "v2": v2}


SUITES = _suite_base()


@settings(FUZZ, max_examples=40)
@given(case=mutated(SUITES), data=st.data())
def test_fuzzed_suite_files_load_or_are_refused(tmp_path_factory, case, data):
    """A suite file edited anyhow loads (every task valid under every tier) or is refused naming the file."""
    from tiltquad.benchmark import load_suite
    from tiltquad.core.errors import ConfigError

    _, tree = case
    path = tmp_path_factory.mktemp("fuzz-suite") / "suite.toml"
    if not _write_toml(path, tree, data.draw):
        return
    try:
        suite = load_suite(path)
    except ConfigError as exc:
        event("refused")
        assert all(str(path) in line for line in str(exc).splitlines()), exc
        return
    event("loaded")
    assert suite.tasks and suite.tiers
    for tier_name, tier in suite.tiers.items():  # a loaded tier's factors draw within their ranges
        for path, factor in suite.tier_draws(tier_name, next(iter(suite.tasks)), 0).items():
            assert tier.plant_factors[path].low <= factor <= tier.plant_factors[path].high


@pytest.fixture(scope="module")
def benchmark_folder(tmp_path_factory):
    """A finished small benchmark (BC, the hover task on the ideal tier, 2 seeds) and its rows."""
    import pyarrow.parquet as pq

    from tiltquad.benchmark import run

    out = tmp_path_factory.mktemp("fuzz-bench") / "done"
    run(["bc"], out, tasks=["hover"], tiers=["ideal"], seeds=2, jobs=1, progress=False, report=False)
    return out, pq.read_table(out / "runs.parquet").to_pylist()


_ROW_VALUES = st.one_of(st.sampled_from([None, True, 0, 1, -1, 0.5, "pass", "fail", "error", "ok", "bc", "ideal",
                                         "hover", "", float("nan")]),
                        st.integers(-3, 2**40), st.floats(allow_nan=False), st.text(max_size=5))


@settings(FUZZ, max_examples=12)
@given(data=st.data())
def test_fuzzed_benchmark_rows_edited_on_resume_are_never_kept(benchmark_folder, tmp_path_factory, data):
    """Any edit of a row's keys or values, or a line broken, on resume: the benchmark's table comes out as a
    fresh one's (an edited row set aside and its run done again; an edit that changes nothing kept)."""
    import shutil

    import pyarrow.parquet as pq

    from tiltquad.benchmark import run

    done, rows = benchmark_folder
    out = tmp_path_factory.mktemp("fuzz-resume") / "out"
    shutil.copytree(done, out)
    lines = (out / "rows.jsonl").read_text().splitlines()
    at = data.draw(st.integers(0, len(lines) - 1), label="line")
    row = json.loads(lines[at])
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        key = data.draw(st.sampled_from(sorted(row) + ["draw:new", "param:x", "extra"]), label="key")
        if data.draw(st.booleans(), label="delete") and key in row:
            del row[key]
        else:
            row[key] = data.draw(_ROW_VALUES, label="value")
    text = json.dumps(row)
    if data.draw(st.integers(0, 5), label="break") == 0:
        text = text[: data.draw(st.integers(0, len(text)), label="cut")]
    lines[at] = text
    (out / "rows.jsonl").write_text("\n".join(lines) + "\n")
    run(["bc"], out, tasks=["hover"], tiers=["ideal"], seeds=2, jobs=1, progress=False, report=False)
    assert pq.read_table(out / "runs.parquet").to_pylist() == rows


@pytest.fixture(scope="module")
def result_path(tmp_path_factory):
    from tiltquad.scenarios.assemble import run_scenario

    path = tmp_path_factory.mktemp("fuzz-result") / "r.parquet"
    run_scenario(scenarios.load("paper-stabilization").with_changes(duration=0.02)).save_parquet(path)
    return path


@FUZZ
@given(data=st.data())
def test_fuzzed_result_files_edited_by_hand_load_in_their_shapes_or_are_refused(result_path, tmp_path_factory, data):
    """A result file whose metadata (its signals' table) or columns were edited: load_result gives every
    signal in its declared shape, with a finite increasing time, or a ValueError naming the file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from tiltquad.sim import load_result
    from tiltquad.sim.result import signal_width

    table = pq.read_table(result_path)
    run = json.loads(table.schema.metadata[b"tiltquad"])
    _, tree = data.draw(mutated({"signals": run["signals"]}), label="metadata")
    run["signals"] = tree
    if data.draw(st.booleans(), label="edit a column"):
        name = data.draw(st.sampled_from(table.column_names), label="column")
        values = table.column(name).to_numpy().copy()
        values[data.draw(st.integers(0, len(values) - 1), label="row")] = data.draw(
            st.sampled_from([np.nan, np.inf, -1.0, 0.0, 1e300]), label="to")
        table = table.set_column(table.column_names.index(name), name, pa.array(values))
    path = tmp_path_factory.mktemp("fuzz-parquet") / "edited.parquet"
    try:
        pq.write_table(table.replace_schema_metadata({b"tiltquad": json.dumps(run).encode()}), path)
    except (TypeError, ValueError):
        return
    try:
        result = load_result(path)
    except ValueError as exc:
        event("refused")
        assert str(path) in str(exc)
        return
    event("loaded")
    n = result.samples
    from tiltquad.sim.signals import ROTORS, SIGNALS

    rotors = next((v.shape[1] for k, v in result.signals.items() if SIGNALS[k].width == ROTORS), None)
    assert np.all(np.isfinite(result.t)) and np.all(np.diff(result.t) > 0)
    for name, value in result.signals.items():
        width = signal_width(name, rotors) if name != "t" else None
        assert value.shape == ((n,) if name == "t" else (n, width)), (name, value.shape)
