"""The result of a simulation: logged signals, a status and a message."""

from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np

from ..core.status import Status

from .signals import COORDS, JOINTS, ROTORS, SIGNALS, TOOL, WRENCH, Signal  # noqa: F401 (re-exported)

#: The names of the logged arrays (every signal but ``t``), in :data:`SIGNALS` order.
LOG_NAMES = tuple(name for name in SIGNALS if name != "t")
#: The logged arrays as one record, by name (views of the log table the compiled loop writes).
Logs = namedtuple("Logs", LOG_NAMES)


def signal_width(name, n_rotors):
    """Columns of signal ``name`` for a robot with ``n_rotors`` rotors."""
    width = SIGNALS[name].width
    return n_rotors if width == ROTORS else width


def log_columns(n_rotors):
    """Each logged signal's columns in the log table, ``{name: slice}`` in :data:`LOG_NAMES` order, and
    the table's width: the signals side by side, as the compiled loop writes a sample's row at once."""
    columns, at = {}, 0
    for name in LOG_NAMES:
        width = signal_width(name, n_rotors)
        columns[name] = slice(at, at + width)
        at += width
    return columns, at


def new_log_table(n, n_rotors, fill=np.nan):
    """The log table (n, width) of ``n`` samples (:func:`log_columns`), each value ``fill`` (None: uninitialised)."""
    width = log_columns(n_rotors)[1]
    return np.empty((n, width)) if fill is None else np.full((n, width), fill)


def logs_of(table, n_rotors):
    """The :class:`Logs` record of a log table: each signal a view (n, width) of its columns."""
    columns = log_columns(n_rotors)[0]
    return Logs(*(table[:, columns[name]] for name in LOG_NAMES))


def log_bytes(n, n_rotors):
    """Bytes the logs of ``n`` samples take in memory (the time column and the reference table included)."""
    width = 1 + 3 * 8 + sum(signal_width(name, n_rotors) for name in LOG_NAMES)
    return 8 * width * int(n)


def check_fits(n, n_rotors, sample_time):
    """Raise ValueError (naming ``duration``) if ``n`` samples of logs cannot fit in this machine's memory."""
    from ..core.resources import available_memory, gib

    need, have = log_bytes(n, n_rotors), available_memory()
    if have is not None and need > 0.8 * have:
        raise ValueError(f"duration: {(n - 1) * sample_time:g} s at {sample_time:g} s a sample logs {n:.3g} samples, "
                         f"{gib(need)}; this machine has {gib(have)} available")


STATUS_OK = Status.OK


@dataclass
class SimResult:
    """A finished (or stopped) run.

    Attributes
    ----------
    status : tiltquad.core.status.Status
        'ok', or why the run stopped (a ``str`` enum: compare with ``Status.OK`` or ``"ok"``).
    message : str
        One human-readable line.
    signals : dict of str to ndarray
        The logged arrays named in :data:`SIGNALS`, one row per sample up to
        the failure (shape (n,) for ``t``, (n, k) otherwise). Access them as
        attributes: ``result.xi``.
    meta : dict
        Free-form description of the run (scenario, controller, integrator).
    """

    status: str
    message: str
    signals: dict
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.status = Status(self.status)

    def __getattr__(self, name):
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"SimResult has no attribute or signal {name!r}")

    @property
    def ok(self):
        """Whether the run completed."""
        return self.status == STATUS_OK

    @property
    def samples(self):
        """Number of logged samples."""
        return len(self.signals["t"])

    def columns(self):
        """``(labels, matrix)``: every signal flattened to named columns, shape (n, m) (the result file's
        columns: :func:`tiltquad.sim.store.column_names`)."""
        from .store import column_names

        labels, blocks = [], []
        for name, arr in self.signals.items():
            arr = np.asarray(arr, dtype=float)
            labels += column_names(name, arr)
            blocks.append(arr.reshape(arr.shape[0], arr.shape[1] if arr.ndim == 2 else 1))  # (0 rows: -1 cannot be inferred)
        return labels, np.hstack(blocks)

    def save_parquet(self, path, precision="float64"):
        """Save every signal, the status, message and meta to one Parquet file (a column per signal
        component: see :mod:`tiltquad.sim.store`; pandas, polars, DuckDB, MATLAB read it as it is).

        ``precision``: 'float64' (default) stores every bit; 'float32' rounds the series to about
        7 significant digits, for about two thirds of the size. Read it back with :func:`load_result`.
        """
        from .store import save

        save(path, self.signals, self.status, self.message, dict(self.meta, stored_precision=precision), precision)

    def save_csv(self, path, fmt="%.10g"):
        """Save every signal as one CSV table (header: ``signal_component``)."""
        labels, matrix = self.columns()
        np.savetxt(path, matrix, delimiter=",", header=",".join(labels), comments="", fmt=fmt)


def load_result(path):
    """Load a :class:`SimResult` saved by :meth:`SimResult.save_parquet` (float64 arrays). ValueError
    naming the file if it is not one."""
    from .store import load

    signals, status, message, meta = load(path)
    if "t" not in signals:
        raise ValueError(f"{path}: not a tiltquad result (no t)")
    if not isinstance(meta, dict) or not isinstance(message, str) or status not in {str(s) for s in Status}:
        raise ValueError(f"{path}: not a tiltquad result (its metadata's status, message or meta is malformed)")
    return SimResult(status, message, signals, meta)
