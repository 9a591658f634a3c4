"""The campaign files shipped with tiltquad: ``names()``, ``path(name)``, ``text(name)``."""

from importlib import resources

from ..errors import UserError


def names():
    """Names of the shipped campaigns (file names without ``.toml``), sorted."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def path(name):
    """The shipped file of campaign ``name``."""
    if name not in names():
        raise UserError(f"campaign: no shipped campaign named {name!r}; available: {', '.join(names())}")
    return resources.files(__name__) / f"{name}.toml"


def text(name):
    """The TOML text of shipped campaign ``name``."""
    return path(name).read_text()
