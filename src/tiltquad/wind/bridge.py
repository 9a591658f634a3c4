"""A wind of the user's own, in Python, on the compiled plant (:mod:`tiltquad.core.bridge`).

Any :class:`~tiltquad.wind.WindModel` runs inside the compiled loop: its :meth:`force` is called from
the compiled plant at every integrator stage and at each sample's log, as the Python loop calls it. A
:class:`~tiltquad.wind.CompiledWind` used as compiled (its ``force`` not overridden) needs no bridge.
"""

import numpy as np
from numba import objmode

from ..core.bridge import active, bridge, raised
from ..core.kernel import WIND_SIGNATURE, first_class, shipped_wind_law
from .base import CompiledWind, WindPack


def runs_compiled(wind):
    """Whether ``wind`` is a compiled wind used as compiled (else it runs through the bridge)."""
    return isinstance(wind, CompiledWind) and type(wind).force is CompiledWind.force


def _force_into(key, t, xi, dxi, out):
    """The bridged wind's force at ``(t, xi, dxi)`` (s; paper order (8,), copied: they are the loop's
    scratch) into ``out`` (3,); 0, or 1 with NaN written when it raised or gave no 3 finite numbers
    (the first such problem kept for the run's end)."""
    record = active(key)
    if record is None:
        out[:] = np.nan
        return 1
    try:
        f = np.asarray(record.part.force(float(t), xi.copy(), dxi.copy()), dtype=float)
    except Exception as exc:  # noqa: BLE001 - the run stops at the next sample, the reason named
        record.fail(f"its force at t = {t:.4f} s raised {raised(exc)}")
        out[:] = np.nan
        return 1
    if f.shape != (3,) or not np.isfinite(f).all():
        record.fail(f"its force at t = {t:.4f} s is {np.array2string(f, precision=4)}, not 3 finite numbers (N)")
        out[:] = np.nan
        return 1
    out[:] = f
    return 0


@shipped_wind_law
def python_wind_law(t, xi, dxi, params, data, force):
    """The law of a bridged wind: its ``force`` in Python (``params[0]``: its key)."""
    with objmode(code="int64"):
        code = _force_into(params[0], t, xi, dxi, force)
    return code


def wind_pack(wind, duration):
    """``(WindPack, bridged)`` of ``wind`` for a run of ``duration`` s (after its reset): its own pack
    and None for a compiled wind, else the bridge's law and the :class:`~tiltquad.core.bridge.Bridged`
    record the run's records must hold while it runs."""
    if runs_compiled(wind):
        return wind.pack(duration), None
    record = bridge(wind, "wind")
    return WindPack(first_class(python_wind_law, WIND_SIGNATURE), np.array([float(record.key)]),
                    np.zeros((1, 1))), record
