"""The closed loop compiled whole (Numba): controller, allocation, plant integration and logging.

It mirrors :func:`tiltquad.sim.loop.simulate` step for step (same sampling,
zero-order hold, stage-time inset, checks and logs) for the built-in
controllers (BC, BSTSMC, SMC) and winds (none, sinusoid); :func:`run` is called
by ``simulate`` when a run can take this path.
"""

import numpy as np
from numba import njit

from ..multibody import PIN_ORDER
from .manipulator import frames_into, pack_params, solve_into, terms_into, tool_into

CONTROLLERS = {"bc": 0, "bstsmc": 1, "smc": 2}
WINDS = {"none": 0, "sinusoid": 1}
METHODS = {"euler": 0, "rk2": 1, "rk4": 2}
# The same thresholds as the Python loop (Numba freezes module globals at compile time).
from ..sim.loop import DIVERGENCE_LIMIT, SINGULARITY_COS, STAGE_INSET  # noqa: E402


@njit(cache=True, error_model="numpy", inline="always")
def _wind(wind, t, out):
    kind, amp, omega, t_on, t_off = wind
    if kind == 1 and t_on <= t < t_off:
        s = np.sin(omega * t) + np.cos(omega * t)
        for i in range(3):
            out[i] = amp[i] * s
    else:
        for i in range(3):
            out[i] = 0.0


@njit(cache=True, error_model="numpy")
def _euler_maps(xi, R, Tinv):
    """R_WB (3,3) and T(eta)^-1 (3,3) of the Euler angles xi[3:6]."""
    cf, sf = np.cos(xi[3]), np.sin(xi[3])
    ct, st = np.cos(xi[4]), np.sin(xi[4])
    cp, sp = np.cos(xi[5]), np.sin(xi[5])
    R[0, 0], R[0, 1], R[0, 2] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    R[1, 0], R[1, 1], R[1, 2] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    R[2, 0], R[2, 1], R[2, 2] = -st, ct * sf, ct * cf
    tt = st / ct
    Tinv[0, 0], Tinv[0, 1], Tinv[0, 2] = 1.0, sf * tt, cf * tt
    Tinv[1, 0], Tinv[1, 1], Tinv[1, 2] = 0.0, cf, -sf
    Tinv[2, 0], Tinv[2, 1], Tinv[2, 2] = 0.0, sf / ct, cf / ct


@njit(cache=True, error_model="numpy")
def _rhs(par, wind, t, y, held, tau, ws, buf, out, ready):
    """d/dt of the chain-order state ``y = [q, qd]`` (16,) with the body wrench and joint torques held.

    ``ws = (M, h, frames, K)``; ``ready``: it already holds the terms at this ``y``.
    """
    M, hb, fr, K = ws
    q, qd = y[:8], y[8:]
    if not ready:
        terms_into(par, q, qd, M, hb, fr)
    fW, mW, wv, F, acc = buf[0], buf[1], buf[2], buf[3], buf[4]
    # Body wrench to world axes with R_WB, then projected on each joint's world axis: force on
    # the prismatic joints (the world axes), torque on the Euler joints (= R f, T^T tau).
    for i in range(3):
        fW[i] = fr[i, 0] * held[0] + fr[i, 1] * held[1] + fr[i, 2] * held[2]
        mW[i] = fr[i, 0] * held[3] + fr[i, 1] * held[4] + fr[i, 2] * held[5]
    _wind(wind, t, wv)
    for j in range(3):
        F[j] = fW[j] + wv[j] - hb[j]
    F[3] = mW[2] - hb[3]
    F[4] = fr[7, 0] * mW[0] + fr[7, 1] * mW[1] + fr[7, 2] * mW[2] - hb[4]
    F[5] = fr[0, 0] * mW[0] + fr[1, 0] * mW[1] + fr[2, 0] * mW[2] - hb[5]
    F[6] = tau[0] - hb[6]
    F[7] = tau[1] - hb[7]
    solve_into(M, F, K, acc)
    for i in range(8):
        out[i] = qd[i]
        out[8 + i] = acc[i]


@njit(cache=True, error_model="numpy")
def _step(par, wind, method, t0, h, y, held, tau, ws, buf, k, ready):
    lo, hi = t0 + STAGE_INSET * h, t0 + (1.0 - STAGE_INSET) * h
    k1, k2, k3, k4, tmp = k[0], k[1], k[2], k[3], k[4]
    _rhs(par, wind, max(t0, lo), y, held, tau, ws, buf, k1, ready)
    if method == 0:
        for i in range(16):
            y[i] += h * k1[i]
        return
    if method == 1:
        for i in range(16):
            tmp[i] = y[i] + h * k1[i]
        _rhs(par, wind, min(t0 + h, hi), tmp, held, tau, ws, buf, k2, False)
        for i in range(16):
            y[i] += 0.5 * h * (k1[i] + k2[i])
        return
    tm = min(max(t0 + 0.5 * h, lo), hi)
    for i in range(16):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    _rhs(par, wind, tm, tmp, held, tau, ws, buf, k2, False)
    for i in range(16):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    _rhs(par, wind, tm, tmp, held, tau, ws, buf, k3, False)
    for i in range(16):
        tmp[i] = y[i] + h * k3[i]
    _rhs(par, wind, min(t0 + h, hi), tmp, held, tau, ws, buf, k4, False)
    for i in range(16):
        y[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, error_model="numpy")
def _wrench_of(Ac, w, alpha, fw, out):
    """Body wrench (6,) of rotor speeds and tilts: ``A_c [w^2 sin(alpha); w^2 cos(alpha)]`` (``fw`` scratch)."""
    n = w.shape[0]
    for i in range(n):
        w2 = w[i] * w[i]
        fw[2 * i] = w2 * np.sin(alpha[i])
        fw[2 * i + 1] = w2 * np.cos(alpha[i])
    for r in range(6):
        s = 0.0
        for c in range(2 * n):
            s += Ac[r, c] * fw[c]
        out[r] = s


@njit(cache=True, error_model="numpy")
def run_loop(par, cpar, same_model, ctrl, wind, ref, Ac, Ac_pinv, P, xi0, dxi0, n_steps, Ts, substeps, method, logs):
    """Run the closed loop; fills ``logs`` and returns ``(status code, samples done, final state)``.

    The plant state is kept in chain order; the controller and the logs use the paper's order.
    Codes: 0 ok, 1 not finite, 2 too large, 3 Euler singularity, 4 reference ends, 5 control not finite.
    """
    kind, k1, k2, rho1, rho2 = ctrl
    x1d, dx1d, ddx1d, xi_ed, valid = ref
    (L_xi, L_dxi, L_x1d, L_dx1d, L_ddx1d, L_e1, L_s, L_fqm, L_fq, L_w, L_alpha, L_tau, L_wind, L_xie, L_xied) = logs
    ws = (np.zeros((8, 8)), np.zeros(8), np.zeros((8, 3)), np.zeros((5, 5)))  # M, h, frames, Schur scratch
    cws = (np.zeros((8, 8)), np.zeros(8), np.zeros((8, 3)), np.zeros((5, 5)))
    buf = np.zeros((6, 8))
    kbuf = np.zeros((5, 16))
    y = np.empty(16)  # chain order
    for i in range(8):
        y[P[i]] = xi0[i]
        y[8 + P[i]] = dxi0[i]
    xi = np.zeros(8)
    dxi = np.zeros(8)
    z = np.zeros(8)
    e1 = np.zeros(8)
    e2 = np.zeros(8)
    s = np.zeros(8)
    v = np.zeros(8)
    vc = np.zeros(8)
    f_qm = np.zeros(8)
    wrench = np.zeros(6)
    held = np.zeros(6)
    tau = np.zeros(2)
    R = np.zeros((3, 3))
    Tinv = np.zeros((3, 3))
    n_rot = Ac.shape[1] // 2
    w = np.zeros(n_rot)
    alpha = np.zeros(n_rot)
    fw = np.zeros(2 * n_rot)
    h = Ts / substeps
    n = n_steps + 1
    done = 0
    for k in range(n):
        tk = k * Ts
        for i in range(8):
            xi[i] = y[P[i]]
            dxi[i] = y[8 + P[i]]
        finite = True
        big = False
        for i in range(16):
            if not np.isfinite(y[i]):
                finite = False
            elif abs(y[i]) > DIVERGENCE_LIMIT:
                big = True
        if not finite:
            return 1, done, y
        if big:
            return 2, done, y
        if np.cos(xi[4]) < SINGULARITY_COS:
            return 3, done, y
        if k >= valid:
            return 4, done, y
        # --- the plant's frames, M and h at y_k: reused by the tool log and the first RK stage ---
        terms_into(par, y[:8], y[8:], ws[0], ws[1], ws[2])
        # --- controller, on its own model (the plant's when they are equal): F_QM = M v + h ---
        if same_model:
            Mc, hc = ws[0], ws[1]
        else:
            terms_into(cpar, y[:8], y[8:], cws[0], cws[1], cws[2])
            Mc, hc = cws[0], cws[1]
        norm2 = 0.0
        for i in range(8):
            e1[i] = x1d[k, i] - xi[i]
            e2[i] = dx1d[k, i] - dxi[i]
            s[i] = k1[i] * e1[i] + e2[i]
            norm2 += s[i] * s[i]
        norm = np.sqrt(norm2)
        if kind == 0:
            for i in range(8):
                v[i] = e1[i] + k1[i] * e2[i] + k2[i] * s[i] + ddx1d[k, i]
        elif kind == 2:  # SMC: k2 holds the switching gain K, rho1 the boundary layer phi
            for i in range(8):
                if rho1 == 0.0:
                    sw = 1.0 if s[i] > 0.0 else (-1.0 if s[i] < 0.0 else 0.0)
                else:
                    sw = min(1.0, max(-1.0, s[i] / rho1))
                v[i] = k1[i] * e2[i] + ddx1d[k, i] + k2[i] * sw
        else:
            root = np.sqrt(norm)
            for i in range(8):
                v[i] = k1[i] * e2[i] + ddx1d[k, i] + rho2 * z[i]
                if norm > 0.0:
                    v[i] += rho1 * s[i] / root
            if norm > 0.0:
                for i in range(8):
                    z[i] += Ts * s[i] / norm
        for i in range(8):
            vc[P[i]] = v[i]
        for i in range(8):
            acc_i = hc[i]
            for j in range(8):
                acc_i += Mc[i, j] * vc[j]
            f_qm[P[i]] = acc_i
        for i in range(8):
            if not np.isfinite(f_qm[i]):
                return 5, done, y
        # --- body wrench and allocation ---
        _euler_maps(xi, R, Tinv)
        for i in range(3):
            wrench[i] = R[0, i] * f_qm[0] + R[1, i] * f_qm[1] + R[2, i] * f_qm[2]
            wrench[3 + i] = Tinv[0, i] * f_qm[3] + Tinv[1, i] * f_qm[4] + Tinv[2, i] * f_qm[5]
        tau[0], tau[1] = f_qm[6], f_qm[7]
        for r in range(2 * n_rot):
            acc_r = 0.0
            for c in range(6):
                acc_r += Ac_pinv[r, c] * wrench[c]
            fw[r] = acc_r
        for i in range(n_rot):
            w[i] = np.sqrt(np.hypot(fw[2 * i], fw[2 * i + 1]))
            alpha[i] = np.arctan2(fw[2 * i], fw[2 * i + 1])
        # --- log ---
        for i in range(8):
            L_xi[k, i] = xi[i]
            L_dxi[k, i] = dxi[i]
            L_x1d[k, i] = x1d[k, i]
            L_dx1d[k, i] = dx1d[k, i]
            L_ddx1d[k, i] = ddx1d[k, i]
            L_e1[k, i] = e1[i]
            L_s[k, i] = s[i]
            L_fqm[k, i] = f_qm[i]
        for i in range(6):
            L_fq[k, i] = wrench[i]
            L_xied[k, i] = xi_ed[k, i]
        for i in range(n_rot):
            L_w[k, i] = w[i]
            L_alpha[k, i] = alpha[i]
        L_tau[k, 0], L_tau[k, 1] = tau[0], tau[1]
        _wind(wind, tk, L_wind[k])
        tool_into(par, ws[2], L_xie[k])
        done = k + 1
        if k == n_steps:
            break
        # --- plant over [t_k, t_k+1] with the actuators held ---
        _wrench_of(Ac, w, alpha, fw, held)
        for j in range(substeps):
            _step(par, wind, method, tk + j * h, h, y, held, tau, ws, buf, kbuf, j == 0)
    return 0, done, y


@njit(cache=True, error_model="numpy")
def reference_tool_coordinates(par, x1d, valid, P):
    """Tool coordinates (N, 6) of the reference rows ``x1d`` (paper order) up to ``valid``."""
    fr = np.zeros((8, 3))
    out = np.full((x1d.shape[0], 6), np.nan)
    q = np.zeros(8)
    for k in range(min(valid, x1d.shape[0])):
        for i in range(8):
            q[i] = x1d[k, P[i]]
        frames_into(par, q, fr)
        tool_into(par, fr, out[k])
    return out


def run(plant_model, controller_model, controller, wind, table, actuation, allocation, xi0, dxi0, n_steps,
        sample_time, substeps, method, logs):
    """Python-side wrapper: pack arguments, run :func:`run_loop`; returns ``(code, samples, final state (16,))``.

    ``actuation`` is the plant's rotor model (commands to wrench), ``allocation`` the controller's
    (wrench to commands); they differ under model mismatch.
    """
    from ..control import BacksteppingController, SlidingModeController

    if isinstance(controller, BacksteppingController):
        ctrl = (0, controller.k1, controller.k2, 0.0, 0.0)
    elif isinstance(controller, SlidingModeController):
        ctrl = (2, controller.k1, controller.k, controller.boundary_layer, 0.0)
    else:
        ctrl = (1, controller.k1, np.zeros(8), controller.rho1, controller.rho2)
    from ..wind import SinusoidalWind

    if isinstance(wind, SinusoidalWind):
        wind_t = (1, wind.amplitude.astype(float), wind.angular_frequency, wind.t_on, wind.t_off)
    else:
        wind_t = (0, np.zeros(3), 0.0, 0.0, 0.0)
    P = PIN_ORDER.astype(np.int64)
    par = pack_params(plant_model)
    cpar = pack_params(controller_model)
    x1d = np.ascontiguousarray(table.x1d)
    ref = (x1d, np.ascontiguousarray(table.dx1d), np.ascontiguousarray(table.ddx1d),
           reference_tool_coordinates(par, x1d, int(table.valid), P), int(table.valid))
    return run_loop(par, cpar, bool(np.array_equal(par, cpar)), ctrl, wind_t, ref,
                    np.ascontiguousarray(actuation.A_c), np.ascontiguousarray(allocation.A_c_pinv),
                    P, np.asarray(xi0, float), np.asarray(dxi0, float),
                    int(n_steps), float(sample_time), int(substeps), METHODS[method], logs)
