"""A compiled control law of the user's, named in a scenario file.

``[controller] kind = "compiled"`` with ``law = "package.module:function"`` (an importable
module) or ``law = "path/to/file.py:function"`` (a file, relative to the scenario file's
folder), ``params = [...]`` and the initial ``state = [...]``: the function must be a
:func:`tiltquad.core.kernel.controller_law`. It runs on the compiled path like a built-in law.
"""

import importlib
import sys
from pathlib import Path
from typing import Literal

from pydantic import StrictBool

from ..core.numbers import Real
from .base import CompiledController, LawConfig


def _first_line(exc):
    """``Type: first line of the message`` (Numba's typing errors run to a dozen lines; the first says it)."""
    if isinstance(exc, SystemExit):
        return f"it called sys.exit({exc.code!r}) on import"
    if isinstance(exc, _ExitOnImport):
        return str(exc)
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = lines[0] if lines else "no message"
    return f"{type(exc).__name__}: {text[:300]}" + (" ..." if len(lines) > 1 or len(text) > 300 else "")


class _ExitOnImport(Exception):
    """What ``os._exit`` raises while a user's law module is imported (it would end the process at once,
    exit code and all, with nothing said and nothing saved)."""


def _import(name):
    """``importlib.import_module(name)`` with ``os._exit`` held: a module that calls it raises instead."""
    import os

    real = os._exit

    def held(code):
        raise _ExitOnImport(f"it called os._exit({code!r}) on import")

    os._exit = held
    try:
        return importlib.import_module(name)
    finally:
        os._exit = real


def load_law(spec, base_dir=None):
    """The function named by ``"module:function"`` or ``"file.py:function"``; ValueError says why not."""
    if ":" not in spec:
        raise ValueError(f"controller.law: {spec!r} is not 'module:function' or 'file.py:function'")
    where, name = spec.rsplit(":", 1)
    if where.endswith(".py"):
        path = Path(where)
        if not path.is_absolute() and base_dir is not None:  # beside the scenario file, never the working folder's
            path = Path(base_dir) / path
        if not path.is_file():
            raise ValueError(f"controller.law: no such file {str(path)!r}")
        # Imported under its own name with its folder on the path, as a script beside it would
        # import it: Numba's on-disk cache of the law then serves both.
        name_of_module = path.stem
        module = sys.modules.get(name_of_module)
        if module is not None and Path(getattr(module, "__file__", "") or "").resolve() != path.resolve():
            raise ValueError(f"controller.law: a module named {name_of_module!r} from another folder is already "
                             f"imported; rename {str(path)!r}")
        if module is None:
            sys.path.insert(0, str(path.resolve().parent))
            try:
                module = _import(name_of_module)
            except (Exception, SystemExit) as exc:  # the user's file: whatever it raises (sys.exit too) is reported
                sys.modules.pop(name_of_module, None)
                raise ValueError(f"controller.law: importing {str(path)!r} failed ({_first_line(exc)})") from None
            finally:
                sys.path.pop(0)
    else:
        try:
            module = _import(where)
        except (Exception, SystemExit) as exc:  # an import error of the user's module is theirs to fix
            raise ValueError(f"controller.law: cannot import {where!r} ({_first_line(exc)})") from None
    law = getattr(module, name, None)
    if law is None:
        raise ValueError(f"controller.law: {where!r} has no function {name!r}")
    return law


class UserLawController(CompiledController):
    """A :class:`CompiledController` whose law, parameters and initial state come from a scenario file."""

    class Config(LawConfig):
        """A compiled law of your own: ``law`` ("module:function" or "file.py:function"), its
        ``params`` and its initial ``state`` (numbers, in the law's own units)."""

        kind: Literal["compiled"] = "compiled"
        law: str
        params: tuple[Real, ...] = ()
        state: tuple[Real, ...] = ()
        #: Bounds checks in the law (an index out of bounds stops the run as control_failed instead of
        #: corrupting memory); false drops them for a law you trust. A raise stops the run either way.
        checked: StrictBool = True

    @classmethod
    def from_config(cls, config, model, base_dir=None):
        law = load_law(config.law, base_dir)
        try:
            return cls(model, law=law, params=config.params, state=config.state, checked=config.checked,
                       period=config.period)
        except TypeError as exc:
            raise ValueError(f"controller.law: {exc}") from None
