"""The result of a simulation: logged signals, a status and a message."""

from collections import namedtuple
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..status import Status

COORDS = ("x", "y", "z", "phi", "theta", "psi", "q1", "q2")
TOOL = ("x", "y", "z", "phi", "theta", "psi")
WRENCH = ("fx", "fy", "fz", "mx", "my", "mz")
JOINTS = ("tau1", "tau2")
#: The width of a signal with one column per rotor.
ROTORS = "rotors"


class Signal(NamedTuple):
    """One logged signal: column labels (None: numbered), width (or ROTORS), unit, description."""

    labels: tuple
    width: object
    unit: str
    description: str


def _signal(labels, unit, description, width=None):
    return Signal(labels, len(labels) if width is None else width, unit, description)


#: Every logged signal, in log order, one row per sample: the one table both loops, the files
#: (NPZ, CSV, MAT) and the reports read.
SIGNALS = {
    "t": Signal((), 0, "s", "sample time"),
    "xi": _signal(COORDS, "m, rad", "generalized coordinates"),
    "dxi": _signal(COORDS, "m/s, rad/s", "generalized velocities"),
    "x1d": _signal(COORDS, "m, rad", "joint-space reference"),
    "dx1d": _signal(COORDS, "m/s, rad/s", "reference velocity"),
    "ddx1d": _signal(COORDS, "m/s^2, rad/s^2", "reference acceleration"),
    "e1": _signal(COORDS, "m, rad", "tracking error x1d - xi"),
    "s": _signal(COORDS, "m/s, rad/s", "sliding variable K1 e1 + e2"),
    "f_qm": _signal(COORDS, "N, N m", "demanded generalized force F_QM"),
    "f_qm_achieved": _signal(COORDS, "N, N m", "generalized force the allocation could achieve: its commands after "
                             "the limits, by the controller's rotor model at the measured attitude"),
    "f_qm_delivered": _signal(COORDS, "N, N m", "generalized force the actuators delivered (after their lags), by "
                              "the plant's rotors at the true attitude"),
    "f_q": _signal(WRENCH, "N, N m", "demanded body wrench F_Q in F_B"),
    "w": _signal(None, "rad/s", "rotor speeds commanded", ROTORS),
    "alpha": _signal(None, "rad", "rotor tilt angles commanded", ROTORS),
    "tau": _signal(JOINTS, "N m", "joint torques commanded"),
    "wind": _signal(("x", "y", "z"), "N", "wind force in F_W"),
    "xi_e": _signal(TOOL, "m, rad", "tool coordinates (position in F_W, Z-Y-X Euler)"),
    "xi_ed": _signal(TOOL, "m, rad", "tool coordinates of the reference x1d"),
    "w_act": _signal(None, "rad/s", "rotor speeds delivered by the actuators", ROTORS),
    "alpha_act": _signal(None, "rad", "tilt angles delivered by the actuators", ROTORS),
    "tau_act": _signal(JOINTS, "N m", "joint torques delivered"),
    "sat_w": _signal(None, "1", "1 where a rotor speed command is at its range's end", ROTORS),
    "sat_alpha": _signal(None, "1", "1 where a tilt command is at its range's end or moves its servo at the rate "
                         "limit", ROTORS),
    "sat_tau": _signal(JOINTS, "1", "1 where a joint torque command is at its limit"),
    "alloc_status": _signal(("code",), "1", "the allocation's return code (0: exact; 1: a fallback was used)"),
    "xi_meas": _signal(COORDS, "m, rad", "coordinates as the controller measured them"),
    "dxi_meas": _signal(COORDS, "m/s, rad/s", "rates as the controller measured them"),
    "f_contact": _signal(("x", "y", "z"), "N", "force the contact surfaces exert on the tool tip, in F_W (0: no contact)"),
    "f_contact_meas": _signal(("x", "y", "z"), "N", "that force as the force sensor measured it (noise, delay)"),
}

#: The names of the logged arrays (every signal but ``t``), in :data:`SIGNALS` order.
LOG_NAMES = tuple(name for name in SIGNALS if name != "t")
#: The logged arrays as one record, by name (what the compiled loop writes).
Logs = namedtuple("Logs", LOG_NAMES)


def signal_width(name, n_rotors):
    """Columns of signal ``name`` for a robot with ``n_rotors`` rotors."""
    width = SIGNALS[name].width
    return n_rotors if width == ROTORS else width


def new_logs(n, n_rotors, fill=np.nan):
    """A :class:`Logs` record of ``n`` rows per signal (``fill=None``: uninitialised)."""
    make = (lambda shape: np.empty(shape)) if fill is None else (lambda shape: np.full(shape, fill))
    return Logs(*(make((n, signal_width(name, n_rotors))) for name in LOG_NAMES))


def log_bytes(n, n_rotors):
    """Bytes the logs of ``n`` samples take in memory (the time column and the reference table included)."""
    width = 1 + 3 * 8 + sum(signal_width(name, n_rotors) for name in LOG_NAMES)
    return 8 * width * int(n)


def check_fits(n, n_rotors, sample_time):
    """Raise ValueError (naming ``duration``) if ``n`` samples of logs cannot fit in this machine's memory."""
    from ..system import available_memory, gib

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
    status : tiltquad.status.Status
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
        """``(labels, matrix)``: every signal flattened to named columns, shape (n, m)."""
        labels, blocks = [], []
        for name, arr in self.signals.items():
            arr = np.asarray(arr, dtype=float)
            if arr.ndim == 1:
                labels.append(name)
                blocks.append(arr[:, None])
                continue
            cols = (SIGNALS[name].labels if name in SIGNALS else None) or [str(i + 1) for i in range(arr.shape[1])]
            labels += [f"{name}_{c}" for c in cols]
            blocks.append(arr)
        return labels, np.hstack(blocks)

    def save_npz(self, path, precision="float64"):
        """Save every signal, the status, message and meta to a compressed ``.npz`` file.

        ``precision``: 'float64' (default) stores every bit; 'float32' rounds the series to about
        7 significant digits, for a quarter of the size (see :mod:`tiltquad.sim.store`). Read it
        back with :func:`load_result`.
        """
        import json

        from .store import save

        meta = dict(self.meta, stored_precision=precision)
        save(path, self.signals, {"status": str(self.status), "message": self.message, "meta": json.dumps(meta)},
             precision)

    def save_csv(self, path, fmt="%.10g"):
        """Save every signal as one CSV table (header: ``signal_component``)."""
        labels, matrix = self.columns()
        np.savetxt(path, matrix, delimiter=",", header=",".join(labels), comments="", fmt=fmt)


def load_result(path):
    """Load a :class:`SimResult` saved by :meth:`SimResult.save_npz`."""
    import json

    from .store import load

    import pickle
    import zipfile

    try:
        signals, extra = load(path, ("status", "message", "meta"))
    except (ValueError, KeyError, EOFError, zipfile.BadZipFile, pickle.UnpicklingError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a tiltquad result ({type(exc).__name__}: {exc})") from None
    missing = [k for k in ("status", "message", "meta", "t") if k not in extra and k not in signals]
    if missing:
        raise ValueError(f"{path}: not a tiltquad result (no {', '.join(missing)})")
    return SimResult(extra["status"], extra["message"], signals, json.loads(extra["meta"]))
