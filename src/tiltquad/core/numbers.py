"""Numbers as written in scenario files: plain values or arithmetic of ``pi``.

``Real`` is a float field that also accepts strings such as ``"3*pi/4"``.
"""

import ast
import math
import operator
from typing import Annotated, Union

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field


class Strict(BaseModel):
    """The base of every schema section: an unknown key is refused, inf and NaN are refused, and a
    validated section is frozen (hashable, compared by value). Every section of a scenario, a
    campaign, a suite or an environment's options derives from it, so that the rules are one."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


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


def whole_argument(value, name, low=None, high=None):
    """An API argument that is a whole number (a count, a seed index): an ``int`` or a numpy integer, never a
    boolean nor a float (``seeds=1.7`` is not 1), within ``low`` .. ``high``; else a
    :class:`~tiltquad.core.errors.ConfigError` naming the argument."""
    import numbers

    from .errors import ConfigError

    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{name}: must be a whole number, got {value!r} ({type(value).__name__})")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        span = f"{low if low is not None else '...'} .. {high if high is not None else '...'}"
        raise ConfigError(f"{name}: must be in {span}, got {value}")
    return value


#: A whole number (a count, a seed, an index): refused when given as a boolean.
Whole = Annotated[int, BeforeValidator(_whole)]
PositiveReal = Annotated[float, BeforeValidator(parse_number), Field(gt=0.0)]
NonNegativeReal = Annotated[float, BeforeValidator(parse_number), Field(ge=0.0)]
UnitFraction = Annotated[float, BeforeValidator(parse_number), Field(ge=0.0, le=1.0)]
Vec3 = tuple[Real, Real, Real]
PositiveVec3 = tuple[PositiveReal, PositiveReal, PositiveReal]


def _principal_moments(moments):
    """Principal moments of inertia that a rigid body can have: each at most the sum of the other two
    (the triangle inequality of ``I = sum m (|r|^2 1 - r r^T)``; equality is a body flat in a plane, a
    thin rod one of zero moment). A relative slack of 1e-9 lets a rod or plate computed in floating
    point through."""
    big = max(moments)
    rest = sum(moments) - big
    if big > rest * (1.0 + 1e-9):
        raise ValueError(f"principal moments {tuple(float(m) for m in moments)} that no body has: the largest "
                         f"({big:g}) must be at most the sum of the other two ({rest:g}); a MuJoCo or URDF model "
                         "of it is refused too")
    return moments


#: Principal moments of inertia (kg m^2), each > 0, that a rigid body can have.
PrincipalInertia = Annotated[PositiveVec3, AfterValidator(_principal_moments)]
#: The same, each >= 0 (a point mass is (0, 0, 0)).
NonNegativePrincipalInertia = Annotated[tuple[NonNegativeReal, NonNegativeReal, NonNegativeReal],
                                        AfterValidator(_principal_moments)]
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
