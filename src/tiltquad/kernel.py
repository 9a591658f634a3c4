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
import warnings
from pathlib import Path

import numba
import numba.core.caching
import numpy as np
from numba import njit, types
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.core.types.function_type import CompileResultWAP

# The compiled loop holds its laws as first-class functions, which Numba calls experimental and says
# so at each compile of our loops: four lines a newcomer's first run printed, about nothing they did.
# Only for warnings located in tiltquad's own files (a user's own code still gets its warnings).
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning,
                        module=r".*tiltquad[/\\](sim|envs|control|actuation|wind|chain)[/\\]")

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


def _imports(name, path, text, modules, above=True):
    """The package's modules that ``name``'s top-level statements import.

    With ``above`` the packages above each one too (they run on import). Without, only the modules
    whose names the statements take: the module named, and for ``from P import n`` the submodule
    ``P.n`` when there is one, else ``P`` (``n`` is defined there): what compiled code can read.
    """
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
        words = [alias.split(" as ")[0].strip() for alias in re.sub(r"#[^\n]*", "", names).strip("()").split(",")]
        submodules = [base + [w] for w in words if w.isidentifier() and ".".join(base + [w]) in modules]
        targets += submodules
        if above or len(submodules) < sum(w.isidentifier() for w in words):
            targets.append(base)
    found = set()
    for parts in targets:
        for i in range(0 if above else len(parts), len(parts) + 1):
            candidate = ".".join(parts[:i])
            if candidate in modules:
                found.add(candidate)
    return found


def _closure(names, modules, texts, above=True):
    """``names`` and every module of the package they import (:func:`_imports`), transitively."""
    todo, closure = list(names), set()
    while todo:
        name = todo.pop()
        if name in closure:
            continue
        closure.add(name)
        todo += [m for m in _imports(name, modules[name], texts[name], modules, above) if m not in closure]
    return closure


def _read_package(root):
    modules = _module_files(root)
    return modules, {name: path.read_text(encoding="utf-8", errors="replace") for name, path in modules.items()}


def compiled_sources(root=None):
    """The source files whose content compiled code can depend on: the modules that hold kernels or
    laws, and every module of the package they import at their top level, transitively, with the
    packages above them (the constants, enums and records a kernel reads are frozen into it when it
    compiles). Sorted paths."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    modules, texts = _read_package(root)
    compiling = [name for name, text in texts.items() if any(mark in text for mark in _COMPILES)]
    return sorted(modules[name] for name in _closure(compiling, modules, texts))


def module_sources(path, root=None):
    """The source files a compiled function of the module at ``path`` can read: that module and the
    modules it takes names from at its top level, transitively (:func:`_imports` without the
    packages above). An edit to any other file cannot change what it compiles to. Sorted paths."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    modules, texts = _package(root)
    name = next(n for n, p in modules.items() if p.resolve() == Path(path).resolve())
    return sorted(modules[n] for n in _closure([name], modules, texts, above=False))


def _package(root):
    """:func:`_read_package` of ``root``, read once per process: Numba asks once per compiled function."""
    if str(root) not in _PACKAGES:
        _PACKAGES[str(root)] = _read_package(root)
    return _PACKAGES[str(root)]


_CODE = {}  # sha256 of a source text -> its code (:func:`_code_of`), once per process


def _code_of(text):
    key = hashlib.sha256(text.encode()).digest()
    if key not in _CODE:
        _CODE[key] = _parse_code(text)
    return _CODE[key]


def _parse_code(text):
    """What of a module's source compiled code can depend on: its syntax tree without docstrings,
    comments or positions (an edit to a docstring or a comment changes nothing compiled; a function
    that moves to another line is cached under another name by Numba anyway). The text itself
    when it does not parse."""
    import ast

    try:
        tree = ast.parse(text)
    except SyntaxError:
        return text.encode()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree).encode()


_STAMPS = {}  # source path -> stamp, once per process
_PACKAGES = {}  # package root -> its modules and texts, once per process


def module_stamp(path, root=None):
    """A hash of :func:`module_sources` (their paths within the package and contents) and Numba's
    version: the source stamp of the on-disk cache of the compiled functions in ``path``.

    A stamp is a function of the package's texts alone, so the stamps of one set of texts are kept
    on disk (:class:`_StampMemo`): parsing them again cost every process about a second before it
    ran anything (97 compiled functions, 32 modules parsed), a refused command's line included."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    key = (str(Path(path).resolve()), str(root))
    if key not in _STAMPS:
        memo = _StampMemo.of(root)
        name = Path(path).resolve().relative_to(root.resolve()).as_posix()
        stamp = memo.get(name)
        if stamp is None:
            digest = hashlib.sha256(numba.__version__.encode())
            for source in module_sources(path, root):
                digest.update(source.relative_to(root).as_posix().encode())
                digest.update(_code_of(source.read_text(encoding="utf-8", errors="replace")))
            stamp = digest.hexdigest()
            memo.put(name, stamp)
        _STAMPS[key] = stamp
    return _STAMPS[key]


class _StampMemo:
    """The stamps (:func:`module_stamp`) of one package's sources as they are now, read from and written
    to a small JSON file in the cache folder. Its key is a hash of every module's path and bytes and of
    Numba's version: an edit anywhere in the package starts it afresh, so a stamp read back is the one
    the texts would give (tests/test_layers.py holds the two equal)."""

    _open = {}  # package root -> its memo, once per process

    def __init__(self, root):
        modules, texts = _package(root)
        digest = hashlib.sha256(numba.__version__.encode())
        for name in sorted(modules):
            digest.update(modules[name].relative_to(root).as_posix().encode() + b"\0")
            digest.update(texts[name].encode() + b"\0")
        self.key = digest.hexdigest()
        self.file = cache_folder() / f"source-stamps-{hashlib.sha256(str(root).encode()).hexdigest()[:12]}.json"
        self.stamps = {}
        try:
            import json

            kept = json.loads(self.file.read_text())
            if kept.get("key") == self.key and isinstance(kept.get("stamps"), dict):
                self.stamps = {str(k): str(v) for k, v in kept["stamps"].items()}
        except (OSError, ValueError, AttributeError):  # none yet, unreadable or broken: computed again
            pass

    @classmethod
    def of(cls, root):
        if str(root) not in cls._open:
            cls._open[str(root)] = cls(root)
        return cls._open[str(root)]

    def get(self, name):
        return self.stamps.get(name)

    def put(self, name, stamp):
        import json

        from .outputs import write_atomic

        self.stamps[name] = stamp
        text = json.dumps({"key": self.key, "stamps": self.stamps}, sort_keys=True)
        try:  # another process may write it too: each writes a whole file and renames it over
            write_atomic(self.file, lambda tmp: tmp.write_text(text))
        except OSError:  # a cache folder that cannot be written: computed again next time
            pass


class _ModuleSourcesLocator(numba.core.caching.UserProvidedCacheLocator):
    """Numba's cache locator for tiltquad's own compiled functions: the cache folder Numba is given,
    and a source stamp of the module's sources (:func:`module_stamp`) where Numba's stamps the
    module's file alone. Numba takes a cached function as fresh while its own file is unchanged,
    even when a kernel it calls from another module changed; with this stamp an edit recompiles the
    functions that can read the edited file, and nothing else (an edit to a report, the command
    line or the Python loop recompiles nothing)."""

    _root = str(Path(__file__).resolve().parent) + os.sep

    def get_source_stamp(self):
        return module_stamp(self._py_file)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not str(Path(py_file).resolve()).startswith(cls._root):
            return None  # a user's law: Numba's own locators
        return super().from_function(py_func, py_file)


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


def _use_cache():
    """Point Numba's on-disk cache at ``~/.cache/tiltquad/compiled`` (or ``$XDG_CACHE_HOME``'s), and
    take tiltquad's compiled functions through :class:`_ModuleSourcesLocator`, whose stamps say when
    a cached function is stale. A cache folder the user chose (``NUMBA_CACHE_DIR``) is used as it is.
    Nothing is removed: a stale entry is overwritten when its function compiles again.
    """
    from numba.core.caching import CacheImpl

    if _ModuleSourcesLocator not in CacheImpl._locator_classes:
        CacheImpl._locator_classes.insert(0, _ModuleSourcesLocator)
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    # not .../tiltquad/numba: tiltquad 0.x before this layout removed every folder there but its newest two
    folder = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tiltquad" / "compiled"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK):
            raise PermissionError(folder)
    except OSError:  # no writable home: a folder of its own under the system's temporary folder
        import tempfile

        folder = Path(tempfile.gettempdir()) / "tiltquad-compiled"
        folder.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(folder)


_use_cache()


def cache_folder():
    """The folder of the on-disk compile cache (:func:`_use_cache`): a computed table keyed by its inputs may be
    kept there beside the compiled code."""
    return Path(numba.config.CACHE_DIR or ".")


def compile_note(dispatcher, what):
    """A context for the first call of a compiled entry point: a progress note when that call
    will compile (not yet compiled in this process, and no cache entry on disk), else nothing."""
    from contextlib import nullcontext

    from .progress import step

    if getattr(dispatcher, "signatures", None):
        return nullcontext()
    cache = getattr(dispatcher, "_cache", None)
    try:  # a fresh index with entries: the call loads, it does not compile
        if cache._cache_file._load_index():
            return nullcontext()
    except Exception:  # noqa: BLE001 - no cache to ask: say it compiles
        pass
    where = Path(numba.config.CACHE_DIR or ".")
    return step(f"compiling {what} (once per install or upgrade, about a minute; cached in {where})")


_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_F8 = types.float64

#: The signatures of the pluggable laws (see the module docs).
CONTROLLER_SIGNATURE = types.int64(_F8, _F8, _A1, _A1, _A1, _A1, _A1, _A2, _A1, _A1, _A1, _A1, _A1, _A1)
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
                        f"tiltquad.kernel.{kind}")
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
CONTROLLER_INPUTS = tuple(range(2, 11))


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
