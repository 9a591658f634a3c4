"""Fixed-step explicit Runge-Kutta methods for ``dy/dt = f(t, y)``, as Butcher tableaus (:mod:`tiltquad.core.butcher`).

One stepper for every method: a method is its tableau (``a``, ``b``, ``c``), and the
arithmetic of a step is two kernels, :func:`stage_input_into` and :func:`combine_into`,
called by both simulation paths (the Python one around a Python right-hand side, the compiled
one around the compiled plant). Each row of ``a`` and ``b`` is stored as integer numerators
over one denominator (RK4's ``b = (1, 2, 2, 1) / 6``), so a step computes
``y + (h / 6) (k1 + 2 k2 + 2 k3 + k4)`` exactly as the textbook writes it.

The simulator keeps stage times :data:`~tiltquad.core.status.STAGE_INSET` of a step inside the
step (:func:`stage_time`).
"""

import numpy as np

from ..core.butcher import ORDERS, TABLEAUS, Tableau, get_tableau  # noqa: F401 - the methods, by name, here too
from ..core.kernel import kernel


@kernel(inline=True)
def stage_time(t0, h, c, inset):
    """The time of a stage at node ``c`` of the step ``[t0, t0 + h]``, kept ``inset * h`` inside it."""
    lo, hi = t0 + inset * h, t0 + (1.0 - inset) * h
    return min(max(t0 + c * h, lo), hi)


@kernel(inline=True)
def stage_input_into(a, a_den, i, y, k, h, out):
    """The state at which stage ``i`` is evaluated: ``y + (h / a_den_i) sum_j a_ij k_j`` into ``out``.

    ``a``, ``a_den``: the tableau's; ``k`` (s, ny) holds the stage derivatives so far; zero
    coefficients are skipped.
    """
    ny = y.shape[0]
    scale = h / a_den[i]
    for m in range(ny):
        acc = 0.0
        for j in range(i):
            if a[i, j] != 0.0:
                acc += a[i, j] * k[j, m]
        out[m] = y[m] + scale * acc


@kernel(inline=True)
def combine_into(b, b_den, y, k, h):
    """The step's end: ``y += (h / b_den) sum_i b_i k_i`` in place (zero weights skipped; ``b``, ``b_den``: the tableau's)."""
    ny = y.shape[0]
    s = b.shape[0]
    scale = h / b_den
    for m in range(ny):
        acc = 0.0
        for i in range(s):
            if b[i] != 0.0:
                acc += b[i] * k[i, m]
        y[m] += scale * acc


def rk_step(f, t, y, h, tableau, inset=0.0):
    """One step of the method ``tableau`` from ``(t, y)`` (s; ndarray (ny,)) of size ``h`` (s): the new ``y``.

    ``f(t, y) -> dy/dt`` is called at the stage times of :func:`stage_time`; the simulator
    keeps them ``inset = STAGE_INSET`` inside the step (so a wind switching at a sample time
    is seen from inside), a plain integration at the nodes (``inset = 0``).
    """
    y = np.array(y, dtype=float)
    s = tableau.b.shape[0]
    k = np.empty((s, y.shape[0]))
    tmp = np.empty_like(y)
    for i in range(s):
        if i == 0:
            src = y
        else:
            stage_input_into(tableau.a, tableau.a_den, i, y, k, h, tmp)
            src = tmp
        k[i] = f(stage_time(t, h, tableau.c[i], inset), src)
    combine_into(tableau.b, tableau.b_den, y, k, h)
    return y


def _stepper(name):
    tab = TABLEAUS[name]

    def step(f, t, y, h):
        return rk_step(f, t, y, h, tab)

    step.__name__ = f"{name}_step"
    step.__doc__ = f"One {name} step of ``f`` from ``(t, y)`` of size ``h`` (order {tab.order})."
    return step


euler_step, rk2_step, rk4_step = _stepper("euler"), _stepper("rk2"), _stepper("rk4")
