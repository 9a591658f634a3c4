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
kind              signature (arrays: C-contiguous float64; shapes in the ``*_SIGNATURE``'s docs)
================  =====================================================================================
controller law    ``law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s) -> int``
wind law          ``law(t, xi, dxi, params, data, force) -> int``
allocation law    ``law(wrench, w_now, alpha_now, params, data, w, alpha) -> int``
================  =====================================================================================

Write one with :func:`controller_law`, :func:`wind_law` or :func:`allocation_law`
(Numba's ``njit`` with the signature, on-disk caching and the numpy error model, so a
division by zero gives inf, not an exception: compiled laws must not raise).
"""

import warnings

import numpy as np
from numba import njit, types
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.core.types.function_type import CompileResultWAP



def _install_cache():
    """Point Numba's cache at tiltquad's folder and locator before any kernel below compiles. Imported inside
    a function: compiled code reads nothing of that module, so its stamps leave it out (an edit there
    recompiles nothing)."""
    from . import compile_cache  # noqa: F401


_install_cache()

# The compiled loop holds its laws as first-class functions, which Numba calls experimental and says
# so at each compile of our loops: four lines a newcomer's first run printed, about nothing they did.
# Only for warnings located in tiltquad's own files (a user's own code still gets its warnings).
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning,
                        module=r".*tiltquad[/\\](sim|envs|control|actuation|wind|model)[/\\]")

_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_F8 = types.float64

#: The signatures of the pluggable laws (see the module docs).
CONTROLLER_SIGNATURE = types.int64(_F8, _F8, _A1, _A1, _A1, _A1, _A1, _A2, _A1, _A1, _A1, _A1, _A1, _A1, _A1)
WIND_SIGNATURE = types.int64(_F8, _A1, _A1, _A1, _A2, _A1)
ALLOCATION_SIGNATURE = types.int64(_A1, _A1, _A1, _A1, _A2, _A1, _A1)


def kernel(fn=None, *, inline=False, parallel=False, nogil=False):
    """Compile ``fn`` as a kernel: ``njit`` with on-disk caching and the numpy error model.

    ``inline=True`` inlines it into its compiled callers (hot paths); it stays callable from Python.
    ``parallel=True`` runs its ``numba.prange`` loops on all cores (iterations must be independent).
    ``nogil=True`` releases the interpreter while it runs, so that Python's other threads (the main
    one, whose signal handlers must run) go on meanwhile.
    """
    opts = {"cache": True, "error_model": "numpy"}
    if nogil:
        opts["nogil"] = True
    if inline:
        opts["inline"] = "always"
    if parallel:
        opts["parallel"] = True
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


def _import_law(module, qualname):
    import importlib

    return getattr(importlib.import_module(module), qualname)


class ShippedLaw:
    """A law of tiltquad's own, compiled (or loaded from the cache) with its signature at its first use
    rather than when its module is imported: every process imports all of them (a refused command
    included), and compiling them there cost a cold process some 27 s (the constrained allocation's
    18.5 s) and a warm one about a second of cache loads. Once made it is the eager law a
    :func:`controller_law` (or wind or allocation) decorator makes: the same cached function, its one
    signature, calls of another type refused. Every attribute but ``py_func`` and the names is the
    compiled dispatcher's."""

    _made = []  # every one defined, for compile_shipped_laws

    def __init__(self, fn, signature):
        import functools
        import threading

        functools.update_wrapper(self, fn)
        self.py_func, self.law_signature = fn, signature
        self._dispatcher, self._lock = None, threading.Lock()
        ShippedLaw._made.append(self)

    @property
    def dispatcher(self):
        if self._dispatcher is None:
            with self._lock:
                if self._dispatcher is None:
                    self._dispatcher = njit(self.law_signature, cache=True, error_model="numpy")(self.py_func)
        return self._dispatcher

    def __call__(self, *args):
        return self.dispatcher(*args)

    def __getattr__(self, name):  # only for what this object lacks: the dispatcher's own attributes
        if name.startswith("__") or name in ("_dispatcher", "_lock", "py_func", "law_signature"):
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __reduce__(self):  # pickled by name, as a module-level function is
        return _import_law, (self.__module__, self.__qualname__)


def _shipped(signature):
    return lambda fn: ShippedLaw(fn, signature)


#: The decorators of tiltquad's own laws (:class:`ShippedLaw`); a user's law takes the eager ones above.
shipped_controller_law = _shipped(CONTROLLER_SIGNATURE)
shipped_wind_law = _shipped(WIND_SIGNATURE)
shipped_allocation_law = _shipped(ALLOCATION_SIGNATURE)


def compile_shipped_laws():
    """Compile (or load) every shipped law defined so far, in this process: before worker processes are
    handed runs, which would otherwise each compile the laws they meet at once."""
    for law in ShippedLaw._made:
        law.dispatcher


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
        kind = {CONTROLLER_SIGNATURE: "controller_law", WIND_SIGNATURE: "wind_law",
                ALLOCATION_SIGNATURE: "allocation_law"}.get(signature, "controller_law, wind_law or allocation_law")
        raise TypeError(f"{name} is not a compiled law of this kind (with its signature): decorate it with "
                        f"tiltquad.core.kernel.{kind}")
    return CompileResultWAP(overloads[signature.args])


#: What a guarded law returns when its body raised (an index out of bounds, under bounds checks, included).
LAW_RAISED = -(2 ** 62)

_GUARD = """def guard({args}):
    try:
        return inner({passed})
    except Exception:
        return raised
"""

#: The arguments of a controller law it reads and must not write (``xi`` .. ``params``): a user's law
#: gets copies of them, so that a write to one changes nothing of the run (it changed the logged state).
CONTROLLER_INPUTS = tuple(range(2, 12))


def guarded(law, signature, *, boundscheck=True, inputs=()):
    """A user's compiled law made safe for the compiled loop: same signature, never raises.

    A law called through a function pointer cannot raise: Numba prints "Exception ignored" and
    returns 0, so a law that fails would look like one that succeeded. The guard compiles the
    law again from its Python source, with bounds checks unless ``boundscheck=False`` (a law
    that writes past an array's end raises instead of corrupting memory) and with its own return
    type (a law must return an integer: one returning 0.5 would be cast to 0), calls it directly and
    returns :data:`LAW_RAISED` for any exception; the arguments at the positions ``inputs`` (what
    the law reads: :data:`CONTROLLER_INPUTS`) are passed as copies. The guard itself is compiled without on-disk
    caching (Numba's cache index does not tell a bounds-checked build from a plain one): about a
    second, once per law and process.

    Raises
    ------
    TypeError
        If ``law`` is not a Numba-compiled function with exactly this signature, or its body
        returns anything but an integer.
    """
    first_class(law, signature)  # the signature check, with its message
    key = (law, signature, bool(boundscheck), tuple(inputs))
    if key not in _GUARDS:
        _GUARDS[key] = _compile_guard(law, signature, boundscheck, tuple(inputs))
    return _GUARDS[key]


#: The guards compiled in this process, by law, signature and bounds checks (each compiles once).
_GUARDS = {}


def _compile_guard(law, signature, boundscheck, inputs=()):
    # Compiled again from its source with the argument types alone, so that the return type is the
    # law's own: under the declared int64 signature a law returning 0.5 is cast to 0 ("it succeeded")
    # without a word, and its own decorator's build has the cast in it.
    inner = njit(boundscheck=True if boundscheck else None, error_model="numpy")(law.py_func)
    inner.compile(signature.args)
    returned = inner.overloads[signature.args].signature.return_type
    if not isinstance(returned, types.Integer):
        raise TypeError(f"{law.py_func.__qualname__} returns {returned}, where a law returns an integer code "
                        f"(0 when it succeeded)")
    args = ", ".join(f"a{i}" for i in range(len(signature.args)))
    passed = ", ".join(f"a{i}.copy()" if i in inputs else f"a{i}" for i in range(len(signature.args)))
    space = {"inner": inner, "raised": LAW_RAISED}
    exec(compile(_GUARD.format(args=args, passed=passed), f"<guard of {law.py_func.__qualname__}>", "exec"),  # noqa: S102
         space)
    guard = njit(signature, error_model="numpy")(space["guard"])
    guard.guarded_law = law
    return guard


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
