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

import hashlib
import os
import re
import shutil
from pathlib import Path

import numba
import numpy as np
from numba import njit, types
from numba.core.types.function_type import CompileResultWAP

#: Cache folders of other source versions kept (the newest ones); older ones are removed.
KEEP_CACHES = 3


#: How a module holds compiled code: a kernel, a law or a plain njit.
_COMPILES = ("@kernel", "njit(", "@njit", "@controller_law", "@wind_law", "@allocation_law")


def _module_files(root):
    """``{dotted module name: path}`` of the package's sources under ``root`` (``""`` is the package)."""
    out = {}
    for path in root.rglob("*.py"):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


#: A module's top-level import of the package (``from .x import a, b``, ``from .. import y``, ``import tiltquad.z``);
#: an import indented inside a function is not one compiled code reads.
_IMPORT = re.compile(r"^(?:from\s+(\.+[\w.]*|tiltquad[\w.]*)\s+import\s+(\([^)]*\)|[^\n]*)|import\s+(tiltquad[\w.]*))",
                     re.MULTILINE)


def _imports(name, path, text, modules):
    """The package's modules that ``name``'s top-level statements import (and the packages above them)."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    package = [p for p in package if p]
    targets = []
    for source, names, plain in _IMPORT.findall(text):
        if plain:
            targets.append(plain.split(".")[1:])
            continue
        level = len(source) - len(source.lstrip("."))
        rest = source.lstrip(".")
        if level == 0:
            base = rest.split(".")[1:]
        else:
            base = package[:len(package) - (level - 1)] + (rest.split(".") if rest else [])
        targets.append(base)
        for alias in re.sub(r"#[^\n]*", "", names).strip("()").split(","):
            word = alias.split(" as ")[0].strip()
            if word.isidentifier():
                targets.append(base + [word])
    found = set()
    for parts in targets:
        for i in range(len(parts) + 1):  # the module and every package above it run on import
            candidate = ".".join(parts[:i])
            if candidate in modules:
                found.add(candidate)
    return found


def compiled_sources(root=None):
    """The source files whose content compiled code can depend on: the modules that hold kernels or
    laws, and every module of the package they import at their top level, transitively (the
    constants, enums and records a kernel reads are frozen into it when it compiles). Sorted paths."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    modules = _module_files(root)
    texts = {name: path.read_text(encoding="utf-8", errors="replace") for name, path in modules.items()}
    todo = [name for name, text in texts.items() if any(mark in text for mark in _COMPILES)]
    closure = set()
    while todo:
        name = todo.pop()
        if name in closure:
            continue
        closure.add(name)
        todo += [m for m in _imports(name, modules[name], texts[name], modules) if m not in closure]
    return sorted(modules[name] for name in closure)


def _source_stamp(root=None):
    """A hash of the sources compiled code depends on (:func:`compiled_sources`) and Numba's version:
    its cache must change with any of them, and with nothing else (an edit to a report or the
    command line recompiles nothing)."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    digest = hashlib.sha256(numba.__version__.encode())
    for path in compiled_sources(root):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _use_versioned_cache():
    """Point Numba's on-disk cache at a folder named after the package's sources.

    Numba invalidates a cached function when its own file changes, not when a kernel it calls
    from another module does: after an upgrade or an edit, a cached loop would run the old
    kernels. One cache folder per version of the sources compiled code reads
    (:func:`compiled_sources`) makes such a change recompile, and an edit elsewhere (a report,
    the command line, a campaign) recompile nothing.
    A cache folder the user chose (``NUMBA_CACHE_DIR``) is left as it is.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tiltquad" / "numba"
    folder = base / _source_stamp()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)
        others = sorted((p for p in base.iterdir() if p.is_dir() and p != folder), key=lambda p: p.stat().st_mtime)
        for old in others[:max(0, len(others) - (KEEP_CACHES - 1))]:
            shutil.rmtree(old, ignore_errors=True)
    except OSError:  # no writable home: a folder of its own under the system's temporary folder
        import tempfile

        folder = Path(tempfile.gettempdir()) / f"tiltquad-numba-{_source_stamp()}"
        folder.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(folder)


_use_versioned_cache()


def compile_note(dispatcher, what):
    """A context for the first call of a compiled entry point: a progress note when that call
    will compile (not yet compiled in this process, and no cache entry on disk), else nothing."""
    from contextlib import nullcontext

    from .progress import step

    if getattr(dispatcher, "signatures", None):
        return nullcontext()
    name = getattr(getattr(dispatcher, "py_func", None), "__name__", "")
    cache = Path(numba.config.CACHE_DIR or ".")
    if name and any(cache.glob(f"*/*.{name}-*.nbi")):
        return nullcontext()
    return step(f"compiling {what} (once per install or upgrade, about a minute; cached in {cache})")

_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_F8 = types.float64

#: The signatures of the pluggable laws (see the module docs).
CONTROLLER_SIGNATURE = types.int64(_F8, _F8, _A1, _A1, _A1, _A1, _A1, _A2, _A1, _A1, _A1, _A1, _A1, _A1)
WIND_SIGNATURE = types.int64(_F8, _A1, _A1, _A1, _A2, _A1)
ALLOCATION_SIGNATURE = types.int64(_A1, _A1, _A1, _A1, _A2, _A1, _A1)


def kernel(fn=None, *, inline=False, parallel=False):
    """Compile ``fn`` as a kernel: ``njit`` with on-disk caching and the numpy error model.

    ``inline=True`` inlines it into its compiled callers (hot paths); it stays callable from Python.
    ``parallel=True`` runs its ``numba.prange`` loops on all cores (iterations must be independent).
    """
    opts = {"cache": True, "error_model": "numpy"}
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
                        f"tiltquad.kernel.{kind}")
    return CompileResultWAP(overloads[signature.args])


#: What a guarded law returns when its body raised (an index out of bounds, under bounds checks, included).
LAW_RAISED = -(2 ** 62)

_GUARD = """def guard({args}):
    try:
        return inner({args})
    except Exception:
        return raised
"""


def guarded(law, signature, *, boundscheck=True):
    """A user's compiled law made safe for the compiled loop: same signature, never raises.

    A law called through a function pointer cannot raise: Numba prints "Exception ignored" and
    returns 0, so a law that fails would look like one that succeeded. The guard compiles the
    law again from its Python source, with bounds checks unless ``boundscheck=False`` (a law
    that writes past an array's end raises instead of corrupting memory), calls it directly and
    returns :data:`LAW_RAISED` for any exception. The guard itself is compiled without on-disk
    caching (Numba's cache index does not tell a bounds-checked build from a plain one): about a
    second, once per law and process.

    Raises
    ------
    TypeError
        If ``law`` is not a Numba-compiled function with exactly this signature.
    """
    first_class(law, signature)  # the signature check, with its message
    key = (law, signature, bool(boundscheck))
    if key not in _GUARDS:
        _GUARDS[key] = _compile_guard(law, signature, boundscheck)
    return _GUARDS[key]


#: The guards compiled in this process, by law, signature and bounds checks (each compiles once).
_GUARDS = {}


def _compile_guard(law, signature, boundscheck):
    inner = njit(signature, boundscheck=True, error_model="numpy")(law.py_func) if boundscheck else law
    args = ", ".join(f"a{i}" for i in range(len(signature.args)))
    space = {"inner": inner, "raised": LAW_RAISED}
    exec(compile(_GUARD.format(args=args), f"<guard of {law.py_func.__qualname__}>", "exec"), space)  # noqa: S102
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
