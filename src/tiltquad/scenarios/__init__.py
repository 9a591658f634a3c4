"""The scenario files shipped with tiltquad (the paper's included).

``names()`` lists them; ``path(name)`` gives the file, ``text(name)`` its TOML,
``load(name)`` the validated :class:`~tiltquad.config.Scenario`.
"""

from ..shipped import ShippedFiles

_FILES = ShippedFiles(__name__, "scenario")
names, path, text = _FILES.names, _FILES.path, _FILES.text


def load(name):
    """The validated shipped scenario ``name``."""
    import tomllib

    from ..config import scenario_from_dict

    return scenario_from_dict(tomllib.loads(text(name)), f"{name}.toml")
