"""The scenario files shipped with tiltquad (the paper's included).

``names()`` lists them; ``path(name)`` gives the file, ``load(name)`` the
validated :class:`~tiltquad.config.Scenario`.
"""

from importlib import resources

from ..errors import UserError


def names():
    """Names of the shipped scenarios (file names without ``.toml``), sorted."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def path(name):
    """The shipped file of scenario ``name`` (a traversable path)."""
    if name not in names():
        raise UserError(f"scenario: no shipped scenario named {name!r}; available: {', '.join(names())}")
    return resources.files(__name__) / f"{name}.toml"


def text(name):
    """The TOML text of shipped scenario ``name``."""
    return path(name).read_text()


def load(name):
    """The validated shipped scenario ``name``."""
    from ..config import scenario_from_dict
    import tomllib

    return scenario_from_dict(tomllib.loads(text(name)), f"{name}.toml")
