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

from .signals import SIGNALS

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
        signals = {}
        for name, spec in run["signals"].items():
            if "same_as" in spec:
                signals[name] = signals[spec["same_as"]].copy()
                continue
            cols = [table.column(c).to_numpy().astype(np.float64) for c in spec["columns"]]
            n = table.num_rows
            signals[name] = cols[0] if spec["ndim"] == 1 else (np.stack(cols, axis=1) if cols else np.zeros((n, 0)))
        return signals, run["status"], run["message"], run["meta"]
    except (KeyError, TypeError, AttributeError, ValueError, pa.ArrowException) as exc:
        # a file edited or written by another tool: its metadata does not describe its columns
        raise ValueError(f"{path}: not a tiltquad result (its metadata and columns disagree: "
                         f"{type(exc).__name__}: {exc})") from None
