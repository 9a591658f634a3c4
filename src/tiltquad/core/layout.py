"""Layouts of flat parameter and state vectors, declared once: names and sizes give the offsets.

A compiled law takes its constants and its state as flat float64 arrays (the compiled loop holds
every law behind one function type). Their layout is declared once, as data::

    PARAMS = layout("BacksteppingParams", k1=8, k2=8)
    params[PARAMS.k2 + i]            # in the law: PARAMS is a module global, its offsets constants
    PARAMS.pack(k1=gains, k2=2.0)    # in Python: the vector, each value checked against its size
    PARAMS.size                      # 16

The layout is a named tuple of the slots' first offsets (ints), so that Numba reads a module-level
layout as a constant tuple and folds ``PARAMS.k2`` into the code; its methods are for Python.
"""

from collections import namedtuple

import numpy as np


class _Layout:
    """The Python side of a layout (mixed into the named tuple :func:`layout` makes)."""

    __slots__ = ()

    @property
    def sizes(self):
        """``{name: size}`` in order."""
        return dict(type(self)._sizes)

    @property
    def size(self):
        """The vector's length."""
        return sum(type(self)._sizes.values())

    def slice(self, name):
        """The slot ``name`` as a slice of the vector."""
        start = getattr(self, name)
        return slice(start, start + type(self)._sizes[name])

    def pack(self, **values):
        """The vector (size,) float64 of ``values`` by slot name: every slot given, each a scalar
        (broadcast over its slot) or exactly its size of values. ValueError naming the slot
        otherwise (a bug in the caller: what users give is checked by the schema first)."""
        sizes = type(self)._sizes
        if set(values) != set(sizes):
            missing, extra = sorted(set(sizes) - set(values)), sorted(set(values) - set(sizes))
            raise ValueError(f"{type(self).__name__}: missing {missing}, unknown {extra}")
        out = np.empty(self.size)
        for name, size in sizes.items():
            value = np.asarray(values[name], dtype=float)
            if value.ndim == 0:
                value = np.full(size, float(value))
            if value.shape != (size,):
                raise ValueError(f"{type(self).__name__}.{name}: need {size} values, got shape {value.shape}")
            out[self.slice(name)] = value
        return out

    def unpack(self, vector):
        """``{name: view}`` of ``vector`` (size,), each slot a view (a size-1 slot a 1-element view)."""
        vector = np.asarray(vector)
        if vector.shape != (self.size,):
            raise ValueError(f"{type(self).__name__}: need shape ({self.size},), got {vector.shape}")
        return {name: vector[self.slice(name)] for name in type(self)._sizes}


def layout(name, **sizes):
    """A layout named ``name`` of slots of these sizes (ints >= 1), in order: a named tuple of their
    offsets with :class:`_Layout`'s methods (``size``, ``sizes``, ``slice``, ``pack``, ``unpack``)."""
    offsets, at = [], 0
    for slot, size in sizes.items():
        if not (isinstance(size, int) and size >= 1):
            raise ValueError(f"{name}.{slot}: a slot's size is an int >= 1, got {size!r}")
        offsets.append(at)
        at += size
    cls = type(name, (_Layout, namedtuple(name, tuple(sizes))), {"__slots__": (), "_sizes": dict(sizes)})
    return cls(*offsets)
