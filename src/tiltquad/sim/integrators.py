"""Fixed-step explicit integrators for ``dy/dt = f(t, y)``.

Each method takes one step of size ``h`` (s) from ``(t, y)`` and returns the
new ``y``. The simulator takes ``substeps`` of them per controller sample.
"""

ORDERS = {"euler": 1, "rk2": 2, "rk4": 4}


def euler_step(f, t, y, h):
    """Forward Euler, order 1."""
    return y + h * f(t, y)


def rk2_step(f, t, y, h):
    """Heun's method (explicit trapezoid), order 2."""
    k1 = f(t, y)
    k2 = f(t + h, y + h * k1)
    return y + 0.5 * h * (k1 + k2)


def rk4_step(f, t, y, h):
    """Classical Runge-Kutta, order 4."""
    k1 = f(t, y)
    k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = f(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


STEPPERS = {"euler": euler_step, "rk2": rk2_step, "rk4": rk4_step}


def get_stepper(method):
    """The step function of ``method`` ('euler', 'rk2' or 'rk4'); ValueError names the argument."""
    try:
        return STEPPERS[method]
    except KeyError:
        raise ValueError(f"integrator.method: unknown method {method!r}; choose one of {sorted(STEPPERS)}") from None
