"""The paper's explicit BSTSMC with three conditionings of its integral, as a user compiled law: 0 none, 1 the
shipped one (the achieved force through the full M^-1), 2 per channel in force space (F_ach,i - F_dem,i) / M_ii.

The experiment behind docs/supertwisting.md's account of the conditioned law's pitch-up on the 1 m step."""
import numpy as np
from tiltquad.core.kernel import controller_law

# params: K1 (8), rho1, rho2, mode (0 none, 1 full M^-1 conditioning as shipped, 2 per-channel force space)
# state: z (8), has, F_dem (8), M (64), h (8), u (8), p (8)

@controller_law
def bstsmc_conditioning(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    rho1, rho2, mode = params[8], params[9], params[10]
    if state[8] > 0.0 and mode != 0.0:
        if mode == 1.0:
            Mp = np.empty((8, 8)); rhs = np.empty(8)
            for i in range(8):
                rhs[i] = achieved[i] - state[81 + i]
                for j in range(8):
                    Mp[i, j] = state[17 + 8 * i + j]
            v_ach = np.linalg.solve(Mp, rhs)
            for i in range(8):
                state[i] += ((v_ach[i] - state[97 + i]) - state[89 + i]) / rho2
        else:
            for i in range(8):
                miss = (achieved[i] - state[9 + i]) / state[17 + 9 * i]
                state[i] += miss / rho2
    norm2 = 0.0
    for i in range(8):
        s[i] = params[i] * (x1d[i] - xi[i]) + (dx1d[i] - dxi[i])
        norm2 += s[i] * s[i]
    norm = np.sqrt(norm2)
    root = np.sqrt(norm)
    v = np.empty(8)
    for i in range(8):
        p = params[i] * (dx1d[i] - dxi[i]) + ddx1d[i]
        v[i] = p + rho2 * state[i]
        if norm > 0.0:
            v[i] += rho1 * s[i] / root
        state[97 + i] = p
        state[89 + i] = v[i] - p
    for i in range(8):
        acc = h[i]
        for j in range(8):
            acc += M[i, j] * v[j]
        f_qm[i] = acc
        state[9 + i] = acc
        state[81 + i] = h[i]
        for j in range(8):
            state[17 + 8 * i + j] = M[i, j]
    if norm > 0.0:
        for i in range(8):
            state[i] += Ts * s[i] / norm
    state[8] = 1.0
    return 0
