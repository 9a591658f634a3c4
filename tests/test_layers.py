"""The package's layout is its architecture (docs/architecture.md): imports point one way, no cycles,
and ``import tiltquad`` stays light."""

import json
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "tiltquad"

#: The layers, one per folder of the package (docs/architecture.md): a module's layer is its top folder's,
#: and a module imports only from layers <= its own. The root holds only the package's entry points.
FOLDER_LAYERS = {
    "core": 0,  # numbers, statuses and errors, the kernels' decorators and cache, records, registries, resources
    "model": 1,  # the robot: description, dynamics (Pinocchio, the compiled chain), contact, kinematics, references
    "actuation": 2, "wind": 2,  # what drives the robot and what disturbs it
    "control": 3,
    "sim": 4,
    "analysis": 5,  # what a run's signals say
    "config": 6, "scenarios": 6,  # a scenario: its schema, its files, its parts assembled into a run
    "campaign": 7, "envs": 7,  # many runs; learning environments
    "report": 8, "benchmark": 8, "tune": 8,
    "studies": 9, "cli": 9,
}
ROOT_MODULES = {"tiltquad": 0, "tiltquad.__main__": 9}


def _layer(module):
    if module in ROOT_MODULES:
        return ROOT_MODULES[module]
    folder = module.split(".")[1]
    if folder not in FOLDER_LAYERS:
        raise AssertionError(f"{module}: not in a folder with a layer (tests/test_layers.py FOLDER_LAYERS)")
    return FOLDER_LAYERS[folder]


def test_every_module_lives_in_a_layers_folder():
    loose = sorted(p.name for p in SRC.glob("*.py"))
    assert loose == ["__init__.py", "__main__.py"], loose
    folders = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert folders == set(FOLDER_LAYERS), folders ^ set(FOLDER_LAYERS)


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        parts = list(rel.parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        yield ".".join(parts), path, is_package


def _imports(module, path, is_package):
    """Modules of the package this file imports, at any depth (function-level imports included), read by
    the compile cache's own reader (:func:`tiltquad.core.compile_cache.package_imports`)."""
    from tiltquad.core.compile_cache import package_imports

    package = (module if is_package else module.rsplit(".", 1)[0]).split(".")[1:]
    out = set()
    for base, names in package_imports(path.read_text(), package, top_level=False):
        target = ".".join(["tiltquad", *base])
        out.add(target)
        for name in names:  # "from . import x" names a module
            if (SRC.parent / Path(*f"{target}.{name}".split("."))).with_suffix(".py").exists():
                out.add(f"{target}.{name}")
    out.discard(module)
    return out


def test_imports_point_from_higher_layers_to_lower_ones():
    wrong = []
    for module, path, is_package in _modules():
        for target in _imports(module, path, is_package):
            if _layer(target) > _layer(module) and not module.startswith(target + "."):
                wrong.append(f"{module} (layer {_layer(module)}) imports {target} (layer {_layer(target)})")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycles():
    graph = {m: {t for t in _imports(m, p, pkg)} for m, p, pkg in _modules()}
    names = set(graph)
    graph = {m: {t for t in ts if t in names and not m.startswith(t + ".")} for m, ts in graph.items()}
    state, cycle = {}, []

    def visit(m, stack):
        state[m] = 1
        for t in graph[m]:
            if state.get(t) == 1:
                cycle.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack + [t])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])
    assert not cycle, " -> ".join(cycle[0])


def test_import_tiltquad_is_light():
    code = ("import sys, tiltquad; heavy = [m for m in ('numba', 'pinocchio', 'matplotlib', 'scipy', 'pydantic', "
            "'dask') if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_the_compile_cache_changes_with_what_compiled_code_reads_and_nothing_else(tmp_path):
    """A compiled function's cache entry is stamped with the sources its module can read (its file and
    what it takes names from, transitively; their code, not their docstrings or comments): an edit to
    a report, the command line, the Python loop or a campaign keeps every compiled function; one to a
    kernel, or to a constant or record a kernel reads, makes the functions that read it compile again,
    and those alone."""
    import shutil

    from tiltquad.core import compile_cache as cache

    root = tmp_path / "tiltquad"
    shutil.copytree(SRC, root, ignore=shutil.ignore_patterns("__pycache__"))
    watched = ("sim/compiled.py", "envs/step.py", "model/chain/ik.py", "wind/dryden.py", "control/supertwisting.py",
               "actuation/constrained.py")

    def stamps(memo=False):
        """The stamps as a new process finds them: computed (the kept ones removed), or read back with ``memo``."""
        cache._STAMPS.clear()
        cache._PACKAGES.clear()
        cache._StampMemo._open.clear()
        if not memo:
            cache._StampMemo.of(root).file.unlink(missing_ok=True)
            cache._StampMemo._open.clear()
        return {name: cache.module_stamp(root / name, root) for name in watched}

    before = stamps()
    assert before == {name: cache.module_stamp(SRC / name, SRC) for name in watched}  # where the package lies
    loop = {p.relative_to(root).as_posix() for p in cache.module_sources(root / "sim/compiled.py", root)}
    assert {"sim/compiled.py", "sim/records.py", "core/status.py", "model/chain/manipulator.py", "core/kernel.py"} <= loop
    assert not loop & {"cli/__init__.py", "report/document.py", "sim/loop.py", "sim/python.py", "config/schema.py", "wind/dryden.py"}

    # the kept stamps (cache._StampMemo) are the computed ones, and a broken file is computed again
    assert stamps(memo=True) == before
    memo = cache._StampMemo.of(root)
    assert memo.file.exists() and set(json.loads(memo.file.read_text())["stamps"]) == set(watched)
    memo.file.write_text("{not json")
    assert stamps(memo=True) == before

    def changed(name, edit="\n_AN_EDIT = 1\n"):
        path = root / name
        text = path.read_text()
        path.write_text(text + edit if isinstance(edit, str) else edit(text))
        try:
            after = stamps(memo=True)  # the kept file holds another content's stamps: not taken
            assert after == stamps()
        finally:
            path.write_text(text)
        return {module for module in watched if after[module] != before[module]}

    for name in ("report/document.py", "cli/runs.py", "campaign/runner.py", "studies/study.py", "analysis/metrics.py", "sim/loop.py",
                 "sim/python.py", "sim/result.py", "config/files.py", "model/robot.py"):
        assert changed(name) == set(), name
    assert changed("model/chain/manipulator.py") == {"sim/compiled.py"}  # (the environments call the loop through a pointer)
    assert changed("wind/dryden.py") == {"wind/dryden.py"}
    assert changed("core/status.py") >= {"sim/compiled.py", "envs/step.py", "model/chain/ik.py"}
    assert changed("sim/records.py") == {"sim/compiled.py"}
    assert changed("core/kernel.py") == set(watched)
    assert changed("core/compile_cache.py") == set()  # how the cache is kept: nothing compiled reads it
    # what compiled code cannot read: a comment, a docstring (a module's or a function's), reformatting
    assert changed("sim/compiled.py", "\n# a comment\n") == set()
    assert changed("sim/compiled.py", lambda t: t.replace('"""', '"""An edited docstring. ', 1)) == set()
    assert changed("sim/records.py", lambda t: t.replace("Every record", "Each record", 1)) == set()
    assert changed("sim/checks.py", lambda t: t.replace("return _NONE", "return _NONE  # why", 1)) == set()
    assert changed("sim/checks.py", lambda t: t.replace("return _NONE", "return _SINGULAR", 1)) == {"sim/compiled.py"}


def test_numba_stamps_tiltquad_s_cache_entries_with_their_module_s_sources_and_a_user_s_with_numba_s_own():
    from numba.core.caching import UserProvidedCacheLocator

    from tiltquad.core import compile_cache as cache
    from tiltquad.sim import compiled

    locator = compiled.run_samples._cache._impl.locator
    assert isinstance(locator, cache._ModuleSourcesLocator)
    assert locator.get_source_stamp() == cache.module_stamp(compiled.__file__)
    assert cache._ModuleSourcesLocator.from_function(test_import_tiltquad_is_light, __file__) is None
    assert cache._ModuleSourcesLocator in __import__("numba").core.caching.CacheImpl._locator_classes
    assert issubclass(cache._ModuleSourcesLocator, UserProvidedCacheLocator)


def test_a_compile_is_announced_exactly_when_it_will_happen(tmp_path):
    """The note says "compiling" when a call will compile (no fresh cache entry) and nothing when the
    entry on disk is fresh (issue 23: the environments' compile at a reset went unannounced, and a
    stale entry counted as fresh). Run in a fresh process with a cache folder of its own."""
    code = (
        "import contextlib, sys\n"
        "from tiltquad.core.compile_cache import compile_note\nfrom tiltquad.core.kernel import kernel\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "import lawmod\n"
        "def said(f):\n"
        "    return not isinstance(compile_note(f, 'x'), contextlib.nullcontext)\n"
        "print(said(lawmod.double), end=' ')\n"
        "lawmod.double(2.0)\n"
        "print(said(lawmod.double))\n")
    (tmp_path / "lawmod.py").write_text("from tiltquad.core.kernel import kernel\n\n@kernel\ndef double(x):\n    return 2 * x\n")
    # (tiltquad's own cache folder: the module's entries are kept under its own path, a fresh one per test)
    first = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True)
    again = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True)
    assert first.stdout.split() == ["True", "False"], first.stderr  # to compile; compiled
    assert again.stdout.split() == ["False", "False"], again.stderr  # the cache entry is fresh: no note
    (tmp_path / "lawmod.py").write_text("from tiltquad.core.kernel import kernel\n\n@kernel\ndef double(x):\n    return 3 * x\n")
    stale = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True)
    assert stale.stdout.split() == ["True", "False"], stale.stderr  # edited: the entry is stale, it compiles


def test_the_root_gives_the_main_entry_points_lazily():
    """`tiltquad.run_scenario` and the others (issue 22: a newcomer's first guess) load their module on
    first use; `import tiltquad` alone imports none of them."""
    code = ("import sys, tiltquad\n"
            "assert 'tiltquad.scenarios.assemble' not in sys.modules and 'tiltquad.config' not in sys.modules\n"
            "from tiltquad.scenarios.assemble import run_scenario\n"
            "from tiltquad.scenarios import load as load_scenario\n"
            "from tiltquad.sim import load_result, simulate\n"
            "assert (tiltquad.run_scenario, tiltquad.load_scenario, tiltquad.simulate, tiltquad.load_result) == "
            "(run_scenario, load_scenario, simulate, load_result)\n"
            "assert tiltquad.scenarios.load('paper-stabilization').name == 'paper-stabilization'\n"
            "assert set(dir(tiltquad)) >= {'run_scenario', 'load_scenario', 'simulate', 'load_result', 'scenarios'}\n"
            "try:\n    tiltquad.nothing\nexcept AttributeError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "has no attribute 'nothing'" in out.stdout
