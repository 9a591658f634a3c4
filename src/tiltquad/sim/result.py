"""The result of a simulation: logged signals, a status and a message."""

from dataclasses import dataclass, field

import numpy as np

COORDS = ("x", "y", "z", "phi", "theta", "psi", "q1", "q2")

#: Logged signals: name -> (column labels, unit, description). Every array has one row per sample.
SIGNALS = {
    "t": ((), "s", "sample time"),
    "xi": (COORDS, "m, rad", "generalized coordinates"),
    "dxi": (COORDS, "m/s, rad/s", "generalized velocities"),
    "x1d": (COORDS, "m, rad", "joint-space reference"),
    "dx1d": (COORDS, "m/s, rad/s", "reference velocity"),
    "ddx1d": (COORDS, "m/s^2, rad/s^2", "reference acceleration"),
    "e1": (COORDS, "m, rad", "tracking error x1d - xi"),
    "s": (COORDS, "m/s, rad/s", "sliding variable K1 e1 + e2"),
    "f_qm": (COORDS, "N, N m", "demanded generalized force F_QM"),
    "f_q": (("fx", "fy", "fz", "mx", "my", "mz"), "N, N m", "demanded body wrench F_Q in F_B"),
    "w": (None, "rad/s", "rotor speeds commanded"),
    "alpha": (None, "rad", "rotor tilt angles commanded"),
    "tau": (("tau1", "tau2"), "N m", "joint torques commanded"),
    "w_act": (None, "rad/s", "rotor speeds delivered by the actuators"),
    "alpha_act": (None, "rad", "tilt angles delivered by the actuators"),
    "tau_act": (("tau1", "tau2"), "N m", "joint torques delivered"),
    "wind": (("x", "y", "z"), "N", "wind force in F_W"),
    "xi_meas": (COORDS, "m, rad", "coordinates as the controller measured them"),
    "dxi_meas": (COORDS, "m/s, rad/s", "rates as the controller measured them"),
    "xi_e": (("x", "y", "z", "phi", "theta", "psi"), "m, rad", "tool coordinates (position in F_W, Z-Y-X Euler)"),
    "xi_ed": (("x", "y", "z", "phi", "theta", "psi"), "m, rad", "tool coordinates of the reference x1d"),
}

STATUS_OK = "ok"


@dataclass
class SimResult:
    """A finished (or stopped) run.

    Attributes
    ----------
    status : str
        'ok', or why the run stopped: 'diverged', 'singularity',
        'unreachable_reference', 'control_failed'.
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
            cols = SIGNALS.get(name, (None,))[0] or [str(i + 1) for i in range(arr.shape[1])]
            labels += [f"{name}_{c}" for c in cols]
            blocks.append(arr)
        return labels, np.hstack(blocks)

    def save_npz(self, path):
        """Save every signal, the status, message and meta to a ``.npz`` file (``numpy.load``)."""
        import json

        np.savez_compressed(path, status=self.status, message=self.message, meta=json.dumps(self.meta), **self.signals)

    def save_csv(self, path, fmt="%.10g"):
        """Save every signal as one CSV table (header: ``signal_component``)."""
        labels, matrix = self.columns()
        np.savetxt(path, matrix, delimiter=",", header=",".join(labels), comments="", fmt=fmt)


def load_result(path):
    """Load a :class:`SimResult` saved by :meth:`SimResult.save_npz`."""
    import json

    with np.load(path, allow_pickle=False) as data:
        signals = {k: data[k] for k in data.files if k not in ("status", "message", "meta")}
        return SimResult(str(data["status"]), str(data["message"]), signals, json.loads(str(data["meta"])))
