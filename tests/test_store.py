"""The result files: Parquet any tool reads without tiltquad; float64 lossless bit for bit (NaN, inf, -0
included), float32 each value to float32 rounding; what is not a result is refused by name."""

import json
import subprocess
import sys

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.sim import SIGNALS, SimResult, load_result


@pytest.fixture(scope="module")
def run():
    return run_scenario(scenarios.load("paper-tracking").model_copy(update={"duration": 3.0, "rms_windows": []}))


def _bits(a):
    return np.asarray(a).tobytes()


def test_float64_files_give_back_every_bit(run, tmp_path):
    run.save_parquet(tmp_path / "r.parquet")
    back = load_result(tmp_path / "r.parquet")
    assert list(back.signals) == list(run.signals)
    for name, value in run.signals.items():
        assert back.signals[name].dtype == value.dtype and _bits(back.signals[name]) == _bits(value), name
    assert back.status == run.status and back.message == run.message
    assert back.meta["stored_precision"] == "float64"


def test_odd_values_and_copies_survive():
    from tiltquad.sim.store import load, save

    rng = np.random.default_rng(3)
    n = 500
    x1d = np.cumsum(rng.normal(size=(n, 8)), axis=0)
    xi = x1d + 1e-6 * rng.normal(size=(n, 8))
    xi[7, 2], xi[8, 3], xi[9, 4], xi[10, 5] = np.nan, np.inf, -np.inf, -0.0
    signals = {"t": np.arange(n) * 1e-3, "xi": xi, "x1d": x1d, "e1": x1d - xi, "xi_meas": xi.copy(),
               "w": np.full((n, 4), 500.0), "one": np.zeros((n, 1)), "wide": rng.normal(size=(n, 7))}
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "odd.parquet"
        save(path, signals, "ok", "m", {"a": 1})
        back, status, message, meta = load(path)
        import pyarrow.parquet as pq

        columns = pq.read_schema(path).names
    assert list(back) == list(signals) and (status, message, meta) == ("ok", "m", {"a": 1})
    for name, value in signals.items():
        assert _bits(back[name]) == _bits(value), name
    assert not any(c.startswith("xi_meas") for c in columns)  # a copy bit for bit is stored once
    assert "xi_theta" in columns and "w_1" in columns and "wide_7" in columns and "one_1" in columns


def test_float32_keeps_each_value_to_float32_rounding_and_time_exact(run, tmp_path):
    run.save_parquet(tmp_path / "r32.parquet", precision="float32")
    back = load_result(tmp_path / "r32.parquet")
    assert back.meta["stored_precision"] == "float32"
    for name, value in run.signals.items():
        if name == "t":
            assert _bits(back.t) == _bits(value)
            continue
        assert np.allclose(back.signals[name], value, rtol=6e-8, atol=1e-300, equal_nan=True), name
    # the tracking error is a signal of its own: 7 digits of its own, not those of the 8 m altitude
    big = np.abs(run.e1) > 1e-12
    assert np.max(np.abs(back.e1 - run.e1)[big] / np.abs(run.e1)[big]) < 1e-7
    run.save_parquet(tmp_path / "r64.parquet")
    assert (tmp_path / "r32.parquet").stat().st_size < 0.7 * (tmp_path / "r64.parquet").stat().st_size


def test_a_result_file_reads_without_tiltquad_a_column_per_component_with_its_unit(run, tmp_path):
    """Issue 23, item 3: pyarrow alone (what pandas, polars and DuckDB read with) in a fresh interpreter
    that never imports tiltquad: every column, its unit and the run's status are there."""
    path = tmp_path / "r.parquet"
    run.save_parquet(path)
    code = ("import json, sys, pyarrow.parquet as pq\n"
            "t = pq.read_table(sys.argv[1])\n"
            "run = json.loads(t.schema.metadata[b'tiltquad'])\n"
            "f = t.schema.field('xi_z')\n"
            "print(json.dumps({'rows': t.num_rows, 'names': t.column_names, 'status': run['status'],\n"
            "                  'unit': f.metadata[b'unit'].decode(), 'signal': f.metadata[b'signal'].decode(),\n"
            "                  'z0': t.column('xi_z')[0].as_py(), 'tiltquad': 'tiltquad' in sys.modules}))\n")
    out = json.loads(subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                                    check=True).stdout)
    assert out["rows"] == run.samples and out["status"] == "ok" and not out["tiltquad"]
    assert out["unit"] == SIGNALS["xi"].unit and out["signal"] == "xi" and out["z0"] == run.xi[0, 2]
    assert out["names"][:3] == ["t", "xi_x", "xi_y"] and "w_4" in out["names"] and "tau_tau1" in out["names"]


def test_a_file_that_is_not_a_result_is_refused(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    (tmp_path / "x.parquet").write_bytes(b"PAR1 not really")
    pq.write_table(pa.table({"a": [1.0]}), tmp_path / "plain.parquet")
    np.savez(tmp_path / "old.npz", a=np.zeros(3))
    for name in ("x.parquet", "plain.parquet", "old.npz"):
        with pytest.raises(ValueError, match=f"{name}: not a tiltquad result"):
            load_result(tmp_path / name)
    with pytest.raises(ValueError, match="missing.parquet: no such file"):
        load_result(tmp_path / "missing.parquet")
    with pytest.raises(ValueError, match="precision"):
        SimResult("ok", "", {"t": np.zeros(2)}, {}).save_parquet(tmp_path / "y.parquet", precision="float16")


def test_pandas_reads_a_run_as_a_table_without_tiltquad(run, tmp_path):
    """Issue 23's must-show: ``pandas.read_parquet`` in a process that never imports tiltquad."""
    path = tmp_path / "r.parquet"
    run.save_parquet(path, precision="float32")
    code = ("import json, sys, pandas\n"
            "df = pandas.read_parquet(sys.argv[1])\n"
            "print(json.dumps({'shape': list(df.shape), 'first': list(df.columns[:3]), 'z_end': float(df['xi_z'].iloc[-1]),"
            " 't_end': float(df['t'].iloc[-1]), 'tiltquad': 'tiltquad' in sys.modules}))\n")
    out = json.loads(subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                                    check=True).stdout)
    assert out["shape"][0] == run.samples and out["first"] == ["t", "xi_x", "xi_y"] and not out["tiltquad"]
    assert out["t_end"] == run.t[-1] and abs(out["z_end"] - run.xi[-1, 2]) <= 1e-6 * abs(run.xi[-1, 2])


def test_a_run_that_stops_at_its_first_sample_is_saved_and_read_back(tmp_path):
    """The adversarial rerun on this version: a run that stopped at once (started below the ground, at
    the singularity, with a law that fails at once) has signals of 0 rows, which the Parquet writer
    could not reshape: exit 3 and nothing saved."""
    from tiltquad.cli import main

    sc = scenarios.load("paper-stabilization").with_changes({"initial.xi.2": 1.0, "duration": 0.1})
    result = run_scenario(sc)
    assert result.samples == 0 and result.status == "crashed"
    result.save_parquet(tmp_path / "r.parquet")
    back = load_result(tmp_path / "r.parquet")
    assert back.status == "crashed" and back.xi.shape == (0, 8) and back.w.shape == (0, 4)
    result.save_csv(tmp_path / "r.csv")
    from tiltquad.config import save_scenario

    save_scenario(sc, tmp_path / "below.toml")
    assert main(["run", str(tmp_path / "below.toml"), "--out", str(tmp_path / "o")]) == 1
    assert load_result(tmp_path / "o" / "result.parquet").status == "crashed"


def test_a_result_whose_metadata_is_broken_is_refused_naming_the_file(tmp_path):
    """Issue 22: metadata that is not JSON gave "Expecting property name ..." naming neither the file
    nor the problem; metadata that names columns the file lacks was a KeyError."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    import pytest

    from tiltquad.sim import load_result

    table = pa.table({"t": [0.0, 0.001]})
    for raw, said in ((b"{not json", "is not JSON"), (b'"a string"', "format 'str'"),
                      (b'{"format": "tiltquad-result-1", "signals": {"t": {"ndim": 1, "columns": ["nope"]}}}',
                       "columns ['nope'], where t's are ['t']")):
        path = tmp_path / "r.parquet"
        pq.write_table(table.replace_schema_metadata({"tiltquad": raw}), path)
        with pytest.raises(ValueError) as err:
            load_result(path)
        assert str(path) in str(err.value) and said in str(err.value), err.value
