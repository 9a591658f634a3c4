"""The scenario files shipped with tiltquad (the paper's included).

``names()`` lists them; ``path(name)`` gives the file, ``text(name)`` its TOML. ``load(source)`` is
the one way to get a validated :class:`~tiltquad.config.Scenario`: from a shipped scenario's name or from
a scenario file (also ``tiltquad.load_scenario``).
"""

from ..core.shipped import ShippedFiles

_FILES = ShippedFiles(__name__, "scenario")
names, path, text = _FILES.names, _FILES.path, _FILES.text


def load(source, checked=True):
    """The one way to get a scenario: a :class:`~tiltquad.config.Scenario`, returned as it is; a scenario
    file's path (str or path-like: read, validated, the files it names read, and with ``checked`` its
    preflight against physics and this machine: :func:`~tiltquad.config.preflight.preflight`); or a
    shipped scenario's name (:func:`names`). A file that exists is taken before a shipped name.

    Raises
    ------
    tiltquad.core.errors.ConfigError
        Naming ``source`` and the field, when it does not read or validate, or names nothing.
    TypeError
        For anything but a Scenario, a path or a name, naming what it got.
    """
    import os
    from pathlib import Path

    from ..config import Scenario, read_scenario_file, scenario_from_dict
    from ..core.errors import ConfigError

    if isinstance(source, Scenario):
        return source
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(f"scenario: need a tiltquad.config.Scenario, a scenario file or a shipped scenario's name, "
                        f"got {type(source).__name__}")
    text = str(source)
    if not text.strip():
        raise ConfigError(f"no scenario named: give a scenario file or a shipped scenario ({', '.join(names())})")
    path = Path(text)
    if path.exists() and not path.is_dir():  # a file (or a FIFO, a device: refused there, by name)
        return read_scenario_file(text, checked=checked)
    if text in names():  # (before a folder of that name: `tiltquad run NAME --out NAME` makes one)
        import tomllib

        return scenario_from_dict(tomllib.loads(_FILES.text(text)), f"{text}.toml")
    what = "a folder, not a scenario file" if path.is_dir() else "no such scenario file"
    raise ConfigError(f"{text}: {what}, nor a shipped scenario ({', '.join(names())})")
