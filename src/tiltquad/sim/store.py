"""How a result is stored: one Parquet file that pandas, polars, DuckDB, MATLAB and Julia read as it is.

A column per signal component, in :data:`~tiltquad.sim.signals.SIGNALS` order: ``t``, then
``<signal>_<label>`` (``xi_x`` ... ``xi_q2``, ``w_1`` ... ``w_4`` where a signal's components have no
names). Each column's field metadata holds its ``signal``, ``unit`` and ``description``. The file's
key-value metadata ``tiltquad`` holds one JSON object: the :data:`FORMAT`, the run's ``status``,
``message`` and ``meta`` (its scenario's name, integrator, sample time ...), the ``precision``
and, per signal, its columns (:func:`load` rebuilds the arrays from them). A signal equal bit for bit
to one before it (the measured state without a sensor model, the delivered commands without
actuator lags) has no columns of its own: the metadata names it ``same_as`` that one.

``precision="float64"`` stores every bit (NaN, inf and -0 included); ``"float32"`` rounds the
values to float32 (about 7 significant digits: enough for plots, animations and error measures;
the tracking error ``e1`` is a signal of its own, so it keeps 7 digits of its own, not those of
the 8 m altitude). Floats are written with the BYTE_STREAM_SPLIT encoding and zstd, which is
what makes logged series compress at all (their low mantissa bytes are noise).
"""

import json

import numpy as np

from .signals import ROTORS, SIGNALS

#: The ``format`` of the file's ``tiltquad`` metadata.
FORMAT = "tiltquad-result-1"
#: The key of the file's metadata that holds the run (status, message, meta, columns).
KEY = b"tiltquad"
PRECISIONS = {"float64": np.float64, "float32": np.float32}
_COMPRESSION_LEVEL = 9  # zstd: a smaller file for about the same reading time as the default


def column_names(name, array):
    """The column names of one signal ``(n,)`` or ``(n, m)``: ``name`` alone for a 1-D signal, else
    ``name_<label>`` by :data:`~tiltquad.sim.signals.SIGNALS`' labels (numbered from 1 where it has none)."""
    if np.ndim(array) == 1:
        return [name]
    width = np.shape(array)[1]
    labels = SIGNALS[name].labels if name in SIGNALS and SIGNALS[name].labels else None
    if labels is None or len(labels) != width:
        labels = [str(i + 1) for i in range(width)]
    return [f"{name}_{label}" for label in labels]


def _table(signals, status, message, meta, precision):
    import pyarrow as pa

    if precision not in PRECISIONS:
        raise ValueError(f"precision: must be one of {sorted(PRECISIONS)}, got {precision!r}")
    dtype = PRECISIONS[precision]
    fields, columns, layout, stored = [], [], {}, {}
    for name, value in signals.items():
        arr = np.asarray(value)
        if arr.ndim not in (1, 2):
            raise ValueError(f"signal {name}: shape {arr.shape}: a result holds (n,) or (n, m) signals")
        same = next((other for other, a in stored.items() if a.shape == arr.shape and a.dtype == arr.dtype
                     and a.tobytes() == arr.tobytes()), None)
        if same is not None:  # e.g. the measured state without a sensor model: not stored twice
            layout[name] = {"same_as": same, "ndim": int(arr.ndim)}
            continue
        stored[name] = arr
        names = column_names(name, arr)
        layout[name] = {"columns": names, "ndim": int(arr.ndim)}
        info = SIGNALS.get(name)
        field_meta = {"signal": name, "unit": info.unit if info else "", "description": info.description if info else ""}
        block = arr.reshape(arr.shape[0], arr.shape[1] if arr.ndim == 2 else 1)  # (0 rows: -1 is not inferable)
        for i, column in enumerate(names):
            data = block[:, i].astype(np.float64 if name == "t" else dtype)  # time stays exact
            fields.append(pa.field(column, pa.from_numpy_dtype(data.dtype), metadata=field_meta))
            columns.append(pa.array(data))
    run = {"format": FORMAT, "status": str(status), "message": message, "meta": meta, "precision": precision,
           "signals": layout}
    schema = pa.schema(fields, metadata={KEY: json.dumps(run).encode()})
    return pa.Table.from_arrays(columns, schema=schema)


def save(path, signals, status, message, meta, precision="float64"):
    """Write a run's ``signals`` (name -> (n,) or (n, m) array) and its ``status``, ``message`` and
    ``meta`` (a JSON-able dict) to the Parquet file ``path``."""
    import pyarrow.parquet as pq

    table = _table(signals, status, message, meta, precision)
    pq.write_table(table, path, compression="zstd", compression_level=_COMPRESSION_LEVEL, use_dictionary=False,
                   use_byte_stream_split=True, write_statistics=False)


def load(path):
    """``(signals, status, message, meta)`` of a file :func:`save` wrote: float64 arrays in their shapes.
    ValueError if ``path`` is not such a file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from pathlib import Path

    if not Path(path).is_file():
        raise ValueError(f"{path}: no such file" if not Path(path).exists() else f"{path}: not a file")
    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError) as exc:
        raise ValueError(f"{path}: not a tiltquad result (not a Parquet file: {exc})") from None
    raw = (schema.metadata or {}).get(KEY)
    if raw is None:
        raise ValueError(f"{path}: not a tiltquad result (a Parquet file without its 'tiltquad' metadata)")
    try:
        run = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a tiltquad result (its 'tiltquad' metadata is not JSON: {exc})") from None
    if not isinstance(run, dict) or run.get("format") != FORMAT:
        got = run.get("format") if isinstance(run, dict) else type(run).__name__
        raise ValueError(f"{path}: not a {FORMAT} file (format {got!r})")
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise ValueError(f"{path}: not a tiltquad result (its columns cannot be read: {exc})") from None
    return _signals(path, run, table) + (run.get("status"), run.get("message"), run.get("meta"))


def _signals(path, run, table):
    """The signals of a file's ``run`` metadata and ``table``, each checked against its declaration
    (:data:`~tiltquad.sim.signals.SIGNALS`) before it is used: ``t`` first, finite and increasing;
    the columns :func:`column_names` gives each signal, each a float column of the file; a declared
    signal 2-D and of its width (one column a rotor for the rotors' signals, the same number for
    each); ``same_as`` a signal stored before it, of the same shape. A signal that tiltquad does not
    declare (:func:`save` takes any) is checked for its columns and shape alone. ValueError naming the file and the signal
    (or column) otherwise: a file edited by hand is refused, never read as something it is not."""
    import pyarrow as pa

    def bad(what):
        return ValueError(f"{path}: not a tiltquad result ({what})")

    layout = run.get("signals")
    if not isinstance(layout, dict) or not layout:
        raise bad("its metadata has no 'signals' table")
    if list(layout)[0] != "t":
        raise bad("its first signal is not t, the sample time")
    n_rotors = None
    signals = {}
    for name, spec in layout.items():
        if not isinstance(spec, dict):
            raise bad(f"signal {name}: its entry in the metadata is not a table")
        declared = SIGNALS.get(name)  # a signal of another writer's (save takes any): its columns checked alone
        ndim = 1 if name == "t" else 2 if declared is not None else spec.get("ndim")
        if ndim not in (1, 2) or spec.get("ndim") != ndim:
            raise bad(f"signal {name}: ndim {spec.get('ndim')!r}, where {name} is {ndim if ndim in (1, 2) else '1- or 2'}-D")
        if "same_as" in spec:
            other = spec["same_as"]
            if not isinstance(other, str) or other not in signals or other == name:
                raise bad(f"signal {name}: same_as {other!r} names no signal stored before it")
            if signals[other].ndim != ndim or (ndim == 2 and declared is not None
                                               and not _width_fits(name, signals[other].shape[1], n_rotors)):
                raise bad(f"signal {name}: same_as {other}, whose shape {signals[other].shape} is not {name}'s")
            signals[name] = signals[other].copy()
            if declared is not None and declared.width == ROTORS:
                n_rotors = signals[name].shape[1]
            continue
        columns = spec.get("columns")
        if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
            raise bad(f"signal {name}: its 'columns' is not a list of column names")
        width = len(columns)
        if ndim == 2 and declared is not None:
            if declared.width == ROTORS:
                if width < 1 or (n_rotors is not None and width != n_rotors):
                    raise bad(f"signal {name}: {width} columns, where the rotors' signals have "
                              f"{n_rotors if n_rotors is not None else 'one a rotor, at least one'}")
                n_rotors = width
            elif width != declared.width:
                raise bad(f"signal {name}: {width} columns, where {name} has {declared.width} "
                          f"({', '.join(declared.labels)})")
        elif ndim == 1 and width != 1:
            raise bad(f"signal {name}: {width} columns, where {name} is one")
        expected = [name] if ndim == 1 else column_names(name, np.zeros((0, width)))
        if columns != expected:
            raise bad(f"signal {name}: columns {columns}, where {name}'s are {expected}")
        cols = []
        for column in columns:
            if column not in table.column_names:
                raise bad(f"column {column}: named in the metadata, not in the file")
            data = table.column(column)
            if not pa.types.is_floating(data.type):
                raise bad(f"column {column}: of type {data.type}, where a signal's values are floats")
            cols.append(data.to_numpy().astype(np.float64))
        signals[name] = cols[0] if ndim == 1 else np.stack(cols, axis=1) if cols else np.zeros((table.num_rows, 0))
        if name == "t":
            t = signals["t"]
            if not np.all(np.isfinite(t)):
                raise bad(f"column t: holds a value that is not finite (row {int(np.argmin(np.isfinite(t)))})")
            if t.size > 1 and not np.all(np.diff(t) > 0):
                raise bad(f"column t: not increasing (row {int(np.argmin(np.diff(t) > 0)) + 1})")
    return (signals,)


def _width_fits(name, width, n_rotors):
    declared = SIGNALS[name].width
    return width == n_rotors if declared == ROTORS and n_rotors is not None else (
        width >= 1 if declared == ROTORS else width == declared)
