"""A control law of your own, compiled: computed-torque PD, F_QM = M (ddx1d + Kd e2 + Kp e1) + h.

Used by ``compiled_controller.py`` and by ``compiled-controller.toml`` (``kind = "compiled"``).
"""

import numpy as np

from tiltquad.core.kernel import controller_law


@controller_law
def pd_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """``params = [Kp (1/s^2), Kd (1/s)]``; no state. Logs ``s = Kd e1 + e2`` (m/s, rad/s)."""
    kp, kd = params[0], params[1]
    v = np.empty(8)
    for i in range(8):
        e1, e2 = x1d[i] - xi[i], dx1d[i] - dxi[i]
        v[i] = ddx1d[i] + kd * e2 + kp * e1
        s[i] = kd * e1 + e2
    for i in range(8):
        f = h[i]
        for j in range(8):
            f += M[i, j] * v[j]
        f_qm[i] = f
    return 0
