"""The promise, no silent wrong number, for result files: one edited by hand is refused, one as written reads back
(test_promise_no_silent.py has the rest).

Each test's name says the promise it checks: ``test_promise_<promise>_<case>`` (tests/promises.py)."""

from promises import *  # noqa: F401,F403


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    """A short run's result file (every signal; the measured state stored once, as ``same_as`` xi)."""
    from tiltquad.scenarios.assemble import run_scenario

    path = tmp_path_factory.mktemp("result") / "r.parquet"
    run_scenario(scenarios.load("paper-stabilization").with_changes(duration=0.05)).save_parquet(path)
    return path


def _tampered(path, out, edit_meta=None, edit_columns=None):
    """A copy of a result file with its 'tiltquad' metadata (and columns) edited, as by hand with pyarrow."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    run = json.loads(table.schema.metadata[b"tiltquad"])
    if edit_meta:
        edit_meta(run["signals"])
    if edit_columns:
        table = edit_columns(table)
    table = table.replace_schema_metadata({b"tiltquad": json.dumps(run).encode()})
    pq.write_table(table, out)
    return out


def _set_column(name, values):
    import pyarrow as pa

    return lambda table: table.set_column(table.column_names.index(name), name, pa.array(values))


@pytest.mark.parametrize("edit, named", [
    ({"meta": lambda s: s.update(xi={"same_as": "t", "ndim": 2})}, "signal xi: same_as t, whose shape"),
    ({"meta": lambda s: s["xi"].update(columns=s["xi"]["columns"][:7])}, "signal xi: 7 columns, where xi has 8"),
    ({"meta": lambda s: s["xi"].update(columns=["xi_x"] * 8)}, "signal xi: columns ['xi_x', 'xi_x'"),
    ({"meta": lambda s: s["xi"].update(columns=[])}, "signal xi: 0 columns"),
    ({"meta": lambda s: s["alpha"].update(columns=s["alpha"]["columns"][:3])}, "signal alpha: 3 columns"),
    ({"meta": lambda s: s.update(vel={"columns": ["xi_x"], "ndim": 2})}, "signal vel: columns ['xi_x'], where vel's "
     "are ['vel_1']"),
    ({"meta": lambda s: s.update(xi_meas={"same_as": "later", "ndim": 2})}, "signal xi_meas: same_as 'later' names no signal"),
    ({"meta": lambda s: s["xi"].update(ndim=1)}, "signal xi: ndim 1"),
    ({"columns": lambda n: _set_column("t", [np.nan] + [0.001 * i for i in range(1, n)])}, "column t: holds a value "
     "that is not finite (row 0)"),
    ({"columns": lambda n: _set_column("t", [0.0] * n)}, "column t: not increasing (row 1)"),
])
def test_promise_no_silent_wrong_number_a_result_file_edited_by_hand_is_refused(result_file, tmp_path, capsys, edit,
                                                                               named):
    """Issue 37: load_result (and so animate and export-mat) read an xi whose same_as named t as the
    time, an xi of 7 columns or of one column eight times, and a NaN time, each with exit 0. Every signal
    is checked against its declaration now, and every command that reads a file refuses it by name."""
    import pyarrow.parquet as pq

    from tiltquad.sim import load_result

    n = pq.read_metadata(result_file).num_rows
    bad = _tampered(result_file, tmp_path / "bad.parquet", edit.get("meta"),
                    edit["columns"](n) if "columns" in edit else None)
    with pytest.raises(ValueError, match=f"bad.parquet: not a tiltquad result \\({__import__('re').escape(named)}"):
        load_result(bad)
    for command in (["export-mat", bad, "--out", tmp_path / "r.mat"], ["animate", bad, "--out", tmp_path / "a.gif"]):
        line = refused(capsys, *command)
        assert "bad.parquet" in line and named in line
    assert not (tmp_path / "r.mat").exists() and not (tmp_path / "a.gif").exists()


def test_promise_no_silent_wrong_number_a_result_file_as_written_reads_back(result_file):
    """The checks refuse only what a file written by tiltquad never holds: every signal comes back in its shape."""
    from tiltquad.sim import load_result
    from tiltquad.sim.result import signal_width

    result = load_result(result_file)
    n = result.samples
    for name, value in result.signals.items():
        assert value.shape == ((n,) if name == "t" else (n, signal_width(name, 4))), name
