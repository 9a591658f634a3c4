"""The campaign files shipped with tiltquad: ``names()``, ``path(name)``, ``text(name)``."""

from ...core.shipped import ShippedFiles

_FILES = ShippedFiles(__name__, "campaign")
names, path, text = _FILES.names, _FILES.path, _FILES.text
