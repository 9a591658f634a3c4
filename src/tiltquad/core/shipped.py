"""Files shipped inside the package (scenarios, campaigns): list, locate, read."""

from importlib import resources

from .errors import UserError


class ShippedFiles:
    """The ``*.toml`` files of package ``package``, named without the suffix; ``kind`` names them in errors."""

    def __init__(self, package, kind):
        self.package, self.kind = package, kind

    def names(self):
        """Names of the shipped files (without ``.toml``), sorted."""
        return sorted(p.name[:-5] for p in resources.files(self.package).iterdir() if p.name.endswith(".toml"))

    def path(self, name):
        """The shipped file ``name`` (a traversable path); UserError lists the names if there is none."""
        if name not in self.names():
            raise UserError(f"{self.kind}: no shipped {self.kind} named {name!r}; available: {', '.join(self.names())}")
        return resources.files(self.package) / f"{name}.toml"

    def text(self, name):
        """The TOML text of shipped file ``name``."""
        return self.path(name).read_text()
