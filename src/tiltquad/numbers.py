"""Numbers as written in scenario files: plain values or arithmetic of ``pi``.

``Real`` is a float field that also accepts strings such as ``"3*pi/4"``.
"""

import ast
import math
import operator
from typing import Annotated, Union

from pydantic import BeforeValidator, Field

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}


def _evaluate(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
        return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_evaluate(node.left), _evaluate(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_evaluate(node.operand))
    raise ValueError("only numbers, pi and + - * / ** are allowed")


def parse_number(value):
    """A number, or the value of an arithmetic expression of pi such as ``'3*pi/4'``."""
    if isinstance(value, str):
        try:
            return _evaluate(ast.parse(value, mode="eval").body)
        except (SyntaxError, ValueError, ZeroDivisionError, TypeError, MemoryError, RecursionError) as exc:
            raise ValueError(f"cannot read {value!r} as a number: {exc}") from None
        except OverflowError:
            raise ValueError(f"cannot read {value!r} as a number: it is too large") from None
    if isinstance(value, bool):  # TOML's true is not the number 1: a value of the wrong type
        raise ValueError(f"expected a number, got the boolean {str(value).lower()}")
    return value


Real = Annotated[float, BeforeValidator(parse_number)]


def _whole(value):
    """A whole number as given, never a boolean (TOML's true is not 1)."""
    if isinstance(value, bool):
        raise ValueError(f"expected a whole number, got the boolean {str(value).lower()}")
    return value


#: A whole number (a count, a seed, an index): refused when given as a boolean.
Whole = Annotated[int, BeforeValidator(_whole)]
PositiveReal = Annotated[float, BeforeValidator(parse_number), Field(gt=0.0)]
NonNegativeReal = Annotated[float, BeforeValidator(parse_number), Field(ge=0.0)]
Vec3 = tuple[Real, Real, Real]
PositiveVec3 = tuple[PositiveReal, PositiveReal, PositiveReal]
Vec8 = tuple[Real, Real, Real, Real, Real, Real, Real, Real]
PositiveVec8 = tuple[PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal, PositiveReal,
                     PositiveReal]
#: A diagonal gain: one positive value for all eight coordinates, or eight.
Gain = Union[PositiveReal, PositiveVec8]


def unit_vector(values):
    """``values`` (a direction; any finite, non-zero size) as a unit vector (ndarray), scaled by its largest
    component first so that neither a huge nor a tiny one overflows or underflows to zero on the way;
    ValueError when it is zero or not finite."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    scale = float(np.max(np.abs(v))) if v.size else 0.0
    if not (np.isfinite(scale) and scale > 0.0):
        raise ValueError("must not be zero" if scale == 0.0 else "must be finite")
    v = v / scale
    return v / np.linalg.norm(v)
