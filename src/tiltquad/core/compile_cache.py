"""Tiltquad's on-disk compile cache: where Numba keeps compiled code, and when a cached function is stale.

Numba takes a cached function as fresh while its own file is unchanged. Here a compiled function's
*source stamp* is a hash of every module of the package its module reads at its top level, transitively
(:func:`module_sources`), so an edit recompiles the functions that can read the edited file, and nothing
else. The stamps of one set of texts are kept on disk (:class:`_StampMemo`). Importing this module points
Numba's cache at ``~/.cache/tiltquad/compiled`` and installs the locator (:func:`_use_cache`);
:mod:`tiltquad.core.kernel` imports it before any kernel is defined.
"""

import functools
import hashlib
import os
from pathlib import Path

import numba
import numba.core.caching


#: The package's root folder (this module lives in its core/ folder): the sources compiled code reads are under it.
_PACKAGE = Path(__file__).resolve().parents[1]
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


def package_imports(text, package, top_level=True):
    """The package's imports in a module's source ``text``: ``[(module parts, names taken)]``, one per
    ``from P import a, b`` (``P``'s dotted parts below ``tiltquad``, ``names`` ``["a", "b"]``) or
    ``import tiltquad.P`` (names ``[]``), with relative imports resolved against ``package`` (the
    module's package, parts below ``tiltquad``). ``top_level``: the module's own statements only (what
    runs at import, and what compiled code can read); else every import, in functions too (the layer
    test's). The one reader of imports: the compile cache's stamps and ``tests/test_layers.py``."""
    return [(list(base), list(names)) for base, names in _parsed_imports(text, tuple(package), top_level)]


@functools.lru_cache(maxsize=2048)
def _parsed_imports(text, package, top_level):
    """:func:`package_imports` as tuples, once per text: a stamp walks the modules a kernel reads, and
    every stamp parses the same texts again (the cache test's 45 rounds of stamps spent 7 s in ``ast.parse``)."""
    import ast

    tree = ast.parse(text)
    out = []
    for node in (tree.body if top_level else ast.walk(tree)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(package[:len(package) - (node.level - 1)]) + (node.module.split(".") if node.module else [])
            elif (node.module or "").split(".")[0] == "tiltquad":
                base = node.module.split(".")[1:]
            else:
                continue
            out.append((tuple(base), tuple(alias.name for alias in node.names)))
        elif isinstance(node, ast.Import):
            out += [(tuple(alias.name.split(".")[1:]), ()) for alias in node.names if alias.name.split(".")[0] == "tiltquad"]
    return tuple(out)


def _imports(name, path, text, modules, above=True):
    """The package's modules that ``name``'s top-level statements import (:func:`package_imports`).

    With ``above`` the packages above each one too (they run on import). Without, only the modules
    whose names the statements take: the module named, and for ``from P import n`` the submodule
    ``P.n`` when there is one, else ``P`` (``n`` is defined there): what compiled code can read.
    """
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    package = [p for p in package if p]
    targets = []
    for base, words in package_imports(text, package):
        if not words:
            targets.append(base)
            continue
        submodules = [base + [w] for w in words if ".".join(base + [w]) in modules]
        targets += submodules
        if above or len(submodules) < len(words):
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
    root = _PACKAGE if root is None else Path(root)
    modules, texts = _read_package(root)
    compiling = [name for name, text in texts.items() if any(mark in text for mark in _COMPILES)]
    return sorted(modules[name] for name in _closure(compiling, modules, texts))


def module_sources(path, root=None):
    """The source files a compiled function of the module at ``path`` can read: that module and the
    modules it takes names from at its top level, transitively (:func:`_imports` without the
    packages above). An edit to any other file cannot change what it compiles to. Sorted paths."""
    root = _PACKAGE if root is None else Path(root)
    modules, texts = _package(root)
    wanted = Path(path).resolve()
    name = next(n for n, p in modules.items() if p == wanted or p.resolve() == wanted)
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
    root = _PACKAGE if root is None else Path(root)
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

        from .folders import write_atomic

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

    _root = str(_PACKAGE) + os.sep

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
    root = _PACKAGE if root is None else Path(root)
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
