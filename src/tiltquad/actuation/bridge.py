"""An allocation of the user's own, in Python, inside the compiled loop (:mod:`tiltquad.core.bridge`).

Any :class:`~tiltquad.actuation.Allocator` runs inside the compiled loop: its :meth:`allocate` is called
once a sample, as the Python loop calls it, and its ``status`` (0 where it has none) is logged. A
:class:`~tiltquad.actuation.CompiledAllocation` used as compiled needs no bridge.
"""

import numpy as np
from numba import objmode

from ..core.bridge import active, bridge, raised
from ..core.kernel import ALLOCATION_SIGNATURE, first_class, shipped_allocation_law
from .allocation import AllocationPack, CompiledAllocation

#: What a bridged allocation's law returns when the allocation failed (its commands are NaN).
FAILED = -1


def runs_compiled(allocation):
    """Whether ``allocation`` is a compiled allocation used as compiled (else it runs through the bridge)."""
    return isinstance(allocation, CompiledAllocation) and type(allocation).allocate is CompiledAllocation.allocate


def _allocate_into(key, wrench, w_now, alpha_now, w, alpha):
    """The bridged allocation of ``wrench`` (6,) from the delivered ``w_now``, ``alpha_now`` (n,; NaN at the
    first sample, handed on as None there, as the Python loop does) into ``w``, ``alpha`` (n,); its status,
    or :data:`FAILED` with NaN written when it raised or gave no n finite speeds and tilts."""
    record = active(key)
    if record is None:
        w[:] = alpha[:] = np.nan
        return FAILED
    n = w.shape[0]
    first = bool(np.isnan(w_now).all())
    try:
        out = record.part.allocate(wrench.copy(), None if first else w_now.copy(), None if first else alpha_now.copy())
        ws, alphas = (np.asarray(v, dtype=float) for v in out)
        status = int(getattr(record.part, "status", 0))
    except Exception as exc:  # noqa: BLE001 - the run stops at the next sample, the reason named
        record.fail(f"its allocate raised {raised(exc)}")
        w[:] = alpha[:] = np.nan
        return FAILED
    for name, value in (("w", ws), ("alpha", alphas)):
        if value.shape != (n,) or not np.isfinite(value).all():
            record.fail(f"its {name} is {np.array2string(value, precision=4)}, not {n} finite numbers")
            w[:] = alpha[:] = np.nan
            return FAILED
    w[:], alpha[:] = ws, alphas
    return status


@shipped_allocation_law
def python_allocation_law(wrench, w_now, alpha_now, params, data, w, alpha):
    """The law of a bridged allocation: its ``allocate`` in Python (``params[0]``: its key)."""
    with objmode(code="int64"):
        code = _allocate_into(params[0], wrench, w_now, alpha_now, w, alpha)
    return code


def allocation_pack(allocation):
    """``(AllocationPack, bridged)`` of ``allocation``: its own pack and None for a compiled one, else the
    bridge's law and the :class:`~tiltquad.core.bridge.Bridged` record the run's records must hold."""
    if runs_compiled(allocation):
        return allocation.pack(), None
    record = bridge(allocation, "allocation")
    return AllocationPack(first_class(python_allocation_law, ALLOCATION_SIGNATURE), np.array([float(record.key)]),
                          np.zeros((1, 1))), record
