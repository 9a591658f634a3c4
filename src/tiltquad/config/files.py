"""Scenario files: read (a TOML file, checked before it is read), the fields that name other files
(resolved beside the scenario file, checked by kind), load and save."""

import functools
from pathlib import Path

from ..core.errors import ConfigError
from .preflight import preflight
from .schema import Scenario, scenario_from_dict


#: The largest TOML file read (bytes): a scenario, campaign or controller file is a few kB.
MAX_TOML_BYTES = 16 * 2**20


def read_toml(path, what="scenario"):
    """The mapping in a TOML file; a :class:`ConfigError` names the file if it cannot be read or parsed."""
    import tomllib
    from pathlib import Path

    import stat

    try:
        info = Path(path).stat()
        # a FIFO, a device (/dev/zero) or a huge file would be read forever or into all of memory
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(f"{path}: not a regular file (a {what} file must be one)")
        if info.st_size > MAX_TOML_BYTES:
            raise ConfigError(f"{path}: {info.st_size} bytes, more than a {what} file can be "
                              f"({MAX_TOML_BYTES // 2**20} MiB)")
        text = Path(path).read_text(encoding="utf-8-sig")  # a byte-order mark, as some editors write, is no error
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {what} file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text (UTF-8) {what} file (byte {exc.start} cannot be decoded)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:  # tomllib recurses once per level of nested arrays or tables
        raise ConfigError(f"{path}: not a {what} file (its arrays or tables nest too deeply to read)") from None


#: The scenario fields that name files: (section, key, whether the value is "module.py:function").
#: The one list every place that must know a scenario's files reads (resolving them against the
#: scenario file's folder, a campaign's hash of what its runs read).
FILE_FIELDS = (("wind", "file", False), ("controller", "law", True))


def files_named(data):
    """The files a scenario mapping names, as ``[(section, key, path)]`` (:data:`FILE_FIELDS`; a law given
    as "package.module:function" names no file)."""
    out = []
    for section, key, module in FILE_FIELDS:
        fields = data.get(section)
        value = fields.get(key) if isinstance(fields, dict) else None
        if not isinstance(value, str):
            continue
        if module:
            if ".py:" not in value:
                continue
            value = value.rsplit(":", 1)[0]
        out.append((section, key, value))
    return out


def module_sources(path):
    """A user's module file and the modules of its own folder it imports (``import helper``, ``from
    helper import f``, ``from pkg.sub import g``), transitively: the files whose edit changes what it
    does. Imports of installed packages are not followed (their version is the environment's)."""
    import ast

    first = Path(path)
    folder = first.resolve().parent
    todo, seen = [first], []
    while todo:
        current = todo.pop()
        if current in seen:
            continue
        seen.append(current)
        try:
            tree = ast.parse(current.read_text(encoding="utf-8", errors="replace"))
        except (OSError, SyntaxError, ValueError):
            continue
        names = []
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names += [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.append(node.module)
                names += [f"{node.module}.{a.name}" for a in node.names]
        for name in names:
            parts = name.split(".")
            for candidate in (folder.joinpath(*parts).with_suffix(".py"), folder.joinpath(*parts) / "__init__.py"):
                if candidate.is_file() and candidate not in seen:
                    todo.append(candidate)
    return seen


def files_digest(paths, digest, where="base"):
    """Update ``digest`` (a hashlib object) with the bytes of every file in ``paths`` and, for a law's
    module (``.py``), of the modules of its folder it imports (:func:`module_sources`): the one hash of
    what a campaign's or a benchmark's runs read, so that a resume after any of them changed is refused.
    :class:`ConfigError` naming ``where`` if one cannot be read."""
    for path in paths:
        try:
            digest.update(Path(path).read_bytes())
        except OSError as exc:
            raise ConfigError(f"{where}: cannot read {path} ({exc.strerror or exc})") from None
        if str(path).endswith(".py"):
            for source in module_sources(path)[1:]:
                try:
                    data = source.read_bytes()
                except OSError as exc:
                    raise ConfigError(f"{where}: cannot read {source} ({exc.strerror or exc})") from None
                digest.update(str(source.relative_to(Path(path).resolve().parent)).encode() + data)
    return digest


@functools.cache
def code_digest():
    """SHA-256 (hex) of tiltquad's own sources, every ``.py`` and ``.toml`` of the installed package (computed
    once a process): part of every campaign's and benchmark's hash, so that a folder of runs that other code
    made is not resumed as this code's (its rows would mix two simulators, as two laws)."""
    import hashlib

    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".toml") and "__pycache__" not in p.parts):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def resolve_paths(data, base_dir):
    """The files a scenario mapping names (:data:`FILE_FIELDS`), relative to ``base_dir``.

    A relative path is made absolute from ``base_dir``, the scenario file's folder, whatever the
    working folder holds: a file of the same name there must not be read instead.
    """
    from pathlib import Path

    data = dict(data)
    for section, key, path in files_named(data):
        if Path(path).is_absolute():
            continue
        where = str(Path(base_dir) / path)
        value = data[section][key]
        data[section] = {**data[section], key: where + value[len(path):]}  # keeps a law's ":function"
    return data


def read_scenario_file(path, checked=True):
    """Read and validate a TOML scenario file (files it names are read from its folder: :func:`resolve_paths`),
    and check it against physics and this machine (:func:`~tiltquad.config.preflight.preflight`; not with
    ``checked=False``, for a caller that runs it itself: :func:`tiltquad.scenarios.assemble.build`). What
    :func:`tiltquad.scenarios.load`, the one way to get a scenario, does with a file."""
    from pathlib import Path

    scenario = scenario_from_dict(resolve_paths(read_toml(path), Path(path).resolve().parent), str(path))
    check_files(scenario, str(path))
    return preflight(scenario, str(path)) if checked else scenario


def check_files(scenario, source=""):
    """Read the files a scenario names now (a CSV wind, a compiled law's module), so that a bad one is refused before any run,
    as bad input naming ``source`` and the field, not later as a failed run."""
    if getattr(scenario.wind, "kind", None) == "csv":
        from ..wind.tabulated import TabulatedWind

        try:
            TabulatedWind.from_config(scenario.wind)
        except ValueError as exc:
            raise ConfigError(f"{source}: {exc}" if source else str(exc)) from None
    if getattr(scenario.controller, "kind", None) == "compiled":  # a law that does not import or compile
        from ..control.userlaw import load_law

        from ..core.kernel import CONTROLLER_INPUTS, CONTROLLER_SIGNATURE, guarded

        try:  # its guard too, which checks what the law returns (compiled once a process, kept for the run)
            guarded(load_law(scenario.controller.law), CONTROLLER_SIGNATURE, boundscheck=scenario.controller.checked,
                    inputs=CONTROLLER_INPUTS)
        except (ValueError, TypeError) as exc:
            text = str(exc) if str(exc).startswith("controller.law") else f"controller.law: {exc}"
            raise ConfigError(f"{source}: {text}" if source else text) from None


def _drop_none(obj):
    """TOML has no null: unset optional fields (None) are left out, and read back as their default."""
    if isinstance(obj, dict):
        return {k: _drop_none(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, list):
        return [_drop_none(v) for v in obj]
    return obj


def scenario_to_toml(scenario):
    """The scenario as TOML text (every set field written out, defaults included)."""
    import tomli_w

    return tomli_w.dumps(_drop_none(scenario.model_dump(mode="json")))


def save_scenario(scenario, path):
    """Write the scenario to a TOML file that :func:`tiltquad.scenarios.load` reads back equal."""
    from pathlib import Path

    Path(path).write_text(scenario_to_toml(scenario))

