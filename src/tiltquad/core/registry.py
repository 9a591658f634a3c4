"""Registries of the built-in kinds (controllers, winds, allocations, references): one entry each, one place.

An entry is a class with three things:

- ``Config``: its pydantic model for scenario files, whose ``kind`` field is a ``Literal``
  of the entry's name (the schema's tagged union is built from the entries);
- ``from_config(config, **context)``: the object a config section describes;
- the class itself: the object's Python contract (which calls the entry's compiled kernel).

A kind that is not registered is an error, never a silent default.
"""

from typing import Annotated, Union

from pydantic import Field

from .errors import ConfigError


class Registry:
    """The registered classes of one kind of thing, by the ``kind`` name in their ``Config``.

    Parameters
    ----------
    what : str
        The scenario section it fills ('controller', 'wind', 'allocation'), for messages.
    field : str
        The config field that names the kind (the union's discriminator).
    """

    def __init__(self, what, field="kind"):
        self.what, self.field = what, field
        self._entries = {}

    def add(self, cls):
        """Register ``cls`` under the name its ``Config`` declares; returns ``cls`` (a decorator)."""
        name = self.name_of(cls.Config)
        if name in self._entries:
            raise ValueError(f"{self.what}: {name!r} is registered twice")
        self._entries[name] = cls
        return cls

    def name_of(self, config_cls):
        """The kind name a config model declares (the default of its discriminator field)."""
        return config_cls.model_fields[self.field].default

    def names(self):
        """The registered kind names, in registration order."""
        return list(self._entries)

    def __getitem__(self, name):
        try:
            return self._entries[name]
        except KeyError:
            raise ConfigError(f"{self.what}.{self.field}: unknown {self.what} {name!r}; expected one of "
                              f"{self.names()}") from None

    def __contains__(self, name):
        return name in self._entries

    def config_union(self):
        """The tagged union of every entry's ``Config`` (what a scenario's section may hold)."""
        configs = tuple(cls.Config for cls in self._entries.values())
        if len(configs) == 1:
            return configs[0]
        return Annotated[Union[configs], Field(discriminator=self.field)]

    def build(self, config, **context):
        """The object a validated config section describes: its entry's ``from_config``.

        A ValueError from the constructor becomes a :class:`ConfigError` naming the section.
        """
        cls = self[getattr(config, self.field)]
        try:
            return cls.from_config(config, **context)
        except ConfigError:
            raise
        except ValueError as exc:
            text = str(exc)
            named = text.startswith((f"{self.what}.", f"{self.what}:"))
            raise ConfigError(text if named else f"{self.what}: {text}") from None
