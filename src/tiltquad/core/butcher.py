"""Explicit Runge-Kutta methods as Butcher tableaus, and one step of them on any arithmetic.

A method is its tableau (``a``, ``b``, ``c``). Each row of ``a`` and ``b`` is stored as integer
numerators over one denominator (RK4's ``b = (1, 2, 2, 1) / 6``), so a step computes
``y + (h / 6) (k1 + 2 k2 + 2 k3 + k4)`` exactly as the textbook writes it. The simulator's stepper
(:mod:`tiltquad.sim.integrators`: two kernels, called by both simulation paths) and the NMPC's
prediction model (:func:`step_expression` on CasADi expressions) step through the same tables.
"""

from typing import NamedTuple

import numpy as np


class Tableau(NamedTuple):
    """An explicit Runge-Kutta method: ``a`` (s, s) strictly lower triangular numerators over
    ``a_den`` (s,), weights ``b`` (s,) over ``b_den``, nodes ``c`` (s,); ``order`` of accuracy."""

    a: np.ndarray
    a_den: np.ndarray
    b: np.ndarray
    b_den: float
    c: np.ndarray
    order: int


def _tableau(a, a_den, b, b_den, c, order):
    return Tableau(np.array(a, dtype=float), np.array(a_den, dtype=float), np.array(b, dtype=float), float(b_den),
                   np.array(c, dtype=float), int(order))


#: The methods by name: forward Euler, Heun's RK2 (explicit trapezoid) and classical RK4.
TABLEAUS = {
    "euler": _tableau([[0]], [1], [1], 1, [0], 1),
    "rk2": _tableau([[0, 0], [1, 0]], [1, 1], [1, 1], 2, [0, 1], 2),
    "rk4": _tableau([[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]], [1, 2, 2, 1], [1, 2, 2, 1], 6,
                    [0, 0.5, 0.5, 1], 4),
}
#: Order of accuracy of each method.
ORDERS = {name: tab.order for name, tab in TABLEAUS.items()}


def get_tableau(method):
    """The :class:`Tableau` of ``method`` ('euler', 'rk2' or 'rk4'); ValueError names the argument."""
    try:
        return TABLEAUS[method]
    except (KeyError, TypeError):
        raise ValueError(f"integrator.method: unknown method {method!r}; choose one of {sorted(TABLEAUS)}") from None


def step_expression(f, y, h, tableau):
    """One step of ``tableau`` from ``y`` of size ``h`` on any arithmetic that adds and scales (numbers,
    arrays, CasADi expressions): ``y + (h / b_den) sum_i b_i k_i`` with ``k_i = f(c_i h, y + (h / a_den_i)
    sum_j a_ij k_j)``, the stage's time measured from the step's start; zero coefficients skipped, as the
    simulator's kernels skip them."""
    k = []
    for i in range(len(tableau.b)):
        stage = None
        for j in range(i):
            if tableau.a[i, j] != 0.0:
                term = float(tableau.a[i, j]) * k[j]
                stage = term if stage is None else stage + term
        y_i = y if stage is None else y + (h / float(tableau.a_den[i])) * stage
        k.append(f(float(tableau.c[i]) * h, y_i))
    total = None
    for i in range(len(tableau.b)):
        if tableau.b[i] != 0.0:
            term = float(tableau.b[i]) * k[i]
            total = term if total is None else total + term
    return y + (h / float(tableau.b_den)) * total
