"""What all compiled code of tiltquad shares: the kernel decorators and the pluggable law signatures.

A *kernel* is a Numba-compiled function with a documented signature, the one
implementation of a law. Both simulation paths call it: the compiled loop
composes kernels directly, the Python classes (controllers, winds, actuators,
the sensor, the integrators) call them from Python.

Three kinds of law are *pluggable*: controllers, winds and allocations. The
compiled loop calls them through first-class function pointers of a fixed
signature, so it is compiled once (and cached on disk) for every law of a kind,
a user's included:

================  =====================================================================================
kind              signature (arrays: C-contiguous float64; shapes in :data:`SIGNATURES`' docs)
================  =====================================================================================
controller law    ``law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, params, state, f_qm, s) -> int``
wind law          ``law(t, xi, dxi, params, data, force) -> int``
allocation law    ``law(wrench, w_now, alpha_now, params, data, w, alpha) -> int``
================  =====================================================================================

Write one with :func:`controller_law`, :func:`wind_law` or :func:`allocation_law`
(Numba's ``njit`` with the signature, on-disk caching and the numpy error model, so a
division by zero gives inf, not an exception: compiled laws must not raise).
"""

import numpy as np
from numba import njit, types
from numba.core.types.function_type import CompileResultWAP

_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_F8 = types.float64

#: The signatures of the pluggable laws (see the module docs).
CONTROLLER_SIGNATURE = types.int64(_F8, _F8, _A1, _A1, _A1, _A1, _A1, _A2, _A1, _A1, _A1, _A1, _A1, _A1)
WIND_SIGNATURE = types.int64(_F8, _A1, _A1, _A1, _A2, _A1)
ALLOCATION_SIGNATURE = types.int64(_A1, _A1, _A1, _A1, _A2, _A1, _A1)


def kernel(fn=None, *, inline=False):
    """Compile ``fn`` as a kernel: ``njit`` with on-disk caching and the numpy error model.

    ``inline=True`` inlines it into its compiled callers (hot paths); it stays callable from Python.
    """
    opts = {"cache": True, "error_model": "numpy"}
    if inline:
        opts["inline"] = "always"
    if fn is None:
        return lambda f: njit(**opts)(f)
    return njit(**opts)(fn)


def _law(signature):
    def decorate(fn):
        return njit(signature, cache=True, error_model="numpy")(fn)

    return decorate


#: Decorators of the three pluggable kinds of law (compiled eagerly with their signature).
controller_law = _law(CONTROLLER_SIGNATURE)
wind_law = _law(WIND_SIGNATURE)
allocation_law = _law(ALLOCATION_SIGNATURE)


def first_class(law, signature):
    """A compiled law as a first-class function the compiled loop can hold in a record.

    Raises
    ------
    TypeError
        If ``law`` is not a Numba-compiled function with exactly this signature.
    """
    overloads = getattr(law, "overloads", None)
    if overloads is None or signature.args not in overloads:
        name = getattr(law, "__name__", repr(law))
        raise TypeError(f"{name}: not compiled with the signature {signature}; decorate it with "
                        "tiltquad.kernel.controller_law, wind_law or allocation_law")
    return CompileResultWAP(overloads[signature.args])


def contiguous(array, shape=None, name="array", finite=True):
    """``array`` as a C-contiguous float64 array of ``shape`` (None: any; -1 in it: any length there).

    Every array that enters compiled code passes here first (compiled code does not check
    bounds): a wrong shape is a ValueError naming ``name``, and so is a value that is not
    finite (``finite=True``), or NaN (``finite=False``); ``finite=None`` checks no values.
    """
    try:
        out = np.ascontiguousarray(array, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not an array of numbers ({exc})") from None
    if shape is not None:
        want = tuple(shape)
        if out.ndim != len(want) or any(w != -1 and w != s for w, s in zip(want, out.shape)):
            shown = tuple("n" if w == -1 else w for w in want)
            raise ValueError(f"{name}: expected shape {shown}, got {out.shape}")
    if finite is not None:
        bad = ~np.isfinite(out) if finite else np.isnan(out)
        if np.any(bad):
            raise ValueError(f"{name}: values must be {'finite' if finite else 'numbers (no NaN)'}")
    return out
