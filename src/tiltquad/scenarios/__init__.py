"""The scenario files shipped with tiltquad (the paper's included).

``names()`` lists them; ``path(name)`` gives the file, ``text(name)`` its TOML,
``load(name)`` the validated :class:`~tiltquad.config.Scenario`; ``find(name_or_file)`` either.
"""

from ..shipped import ShippedFiles

_FILES = ShippedFiles(__name__, "scenario")
names, path, text = _FILES.names, _FILES.path, _FILES.text


def load(name):
    """The validated shipped scenario ``name``, or the scenario file at the path ``name`` (as
    :func:`find`; :class:`~tiltquad.errors.ConfigError` naming it when it is neither)."""
    import tomllib

    from ..config import scenario_from_dict

    if str(name) not in names():
        return find(name)
    return scenario_from_dict(tomllib.loads(text(name)), f"{name}.toml")


def find(name_or_file, checked=True):
    """The scenario a command names: a TOML file that exists, else a shipped scenario's name, else the
    file's error (:class:`~tiltquad.errors.ConfigError` naming it and the shipped names). ``checked``: a
    file's preflight too (:func:`~tiltquad.config.load_scenario`)."""
    from pathlib import Path

    from ..config import load_scenario
    from ..errors import ConfigError

    text = str(name_or_file)
    if not text.strip():
        raise ConfigError(f"no scenario named: give a scenario file or a shipped scenario ({', '.join(names())})")
    if Path(text).exists():
        return load_scenario(text, checked=checked)
    if text in names():
        return load(text)
    raise ConfigError(f"{text}: no such scenario file, nor a shipped scenario ({', '.join(names())})")
