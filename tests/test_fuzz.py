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
import tomllib

import pytest
import tomli_w
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tiltquad import campaigns, scenarios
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
        assert (out / "result.npz").exists(), "a run that ended kept no result"


@FUZZ
@given(case=mutated(BASES), data=st.data())
def test_fuzzed_scenarios_run_or_are_refused(tmp_path_factory, capsys, case, data):
    name, tree = case
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / f"{name}.toml"
    try:
        text = tomli_w.dumps(tree)
    except (TypeError, ValueError):
        return  # not expressible in TOML: a user cannot write it either
    if data.draw(st.booleans(), label="break bytes"):
        path.write_bytes(_broken_bytes(text, data.draw))
    else:
        path.write_text(text)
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
    try:
        text = tomli_w.dumps(tree)
    except (TypeError, ValueError):
        return
    if data.draw(st.booleans(), label="break bytes"):
        path.write_bytes(_broken_bytes(text, data.draw))
    else:
        path.write_text(text)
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
