"""The closed loop compiled whole (Numba): sensing, controller, allocation, actuators, plant and logging.

It mirrors :func:`tiltquad.sim.loop.simulate` step for step (same sampling,
zero-order hold, stage-time inset, checks and logs) for the built-in
controllers (BC, BSTSMC, SMC), winds (none, sinusoid, constant, 1-cosine
gust, tabulated, Dryden), actuator models (limits, lags, tilt rate limit),
sensor (noise, delay) and payload, with the pseudo-inverse allocation;
:func:`run` packs them and is called by ``simulate`` when a run can take
this path. Random numbers (turbulence, sensor noise) are drawn in Python
beforehand, in the order the Python loop draws them, so both paths see the
same ones.
"""

import numpy as np
from numba import njit

from ..multibody import PIN_ORDER
from .manipulator import frames_into, pack_params, solve_into, terms_into, tool_into
from .wind import pack_wind, wind_force

METHODS = {"euler": 0, "rk2": 1, "rk4": 2}
# The same thresholds as the Python loop (Numba freezes module globals at compile time).
from ..sim.loop import DIVERGENCE_LIMIT, SINGULARITY_COS, STAGE_INSET  # noqa: E402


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


@njit(cache=True, error_model="numpy", inline="always")
def _delivered(act, y, w_cmd, a_cmd, w_out, a_out):
    """Delivered rotor speeds and tilts: the lag states in ``y[16:]`` where lagged, else the commands."""
    tm, ts = act[6], act[7]
    n = w_cmd.shape[0]
    i = 16
    for r in range(n):
        w_out[r] = y[i + r] if tm > 0 else w_cmd[r]
    if tm > 0:
        i += n
    for r in range(n):
        a_out[r] = y[i + r] if ts > 0 else a_cmd[r]


@njit(cache=True, error_model="numpy", inline="always")
def _rhs(par, wind, act, Ac, t, y, cmd, ws, buf, out, ready):
    """d/dt of the chain-order state ``y = [q, qd, actuator states]`` with the commands held.

    ``cmd = (held wrench (6,), tau (2,), w_cmd, alpha_cmd, w_del, alpha_del, fw)``: with lagged
    actuators the wrench is rebuilt here from the delivered speeds and tilts. ``ws = (M, h,
    frames, K)``; ``ready``: it already holds the terms at this ``y``.
    """
    held, tau, w_cmd, a_cmd, w_del, a_del, fw = cmd
    M, hb, fr, K = ws
    q, qd = y[:8], y[8:16]
    tm, ts, rate = act[6], act[7], act[4]
    lagged = tm > 0 or ts > 0
    if lagged:
        _delivered(act, y, w_cmd, a_cmd, w_del, a_del)
        _wrench_of(Ac, w_del, a_del, fw, held)
    if not ready:
        terms_into(par, q, qd, M, hb, fr)
    fW, mW, wv, F, acc = buf[0], buf[1], buf[2], buf[3], buf[4]
    # Body wrench to world axes with R_WB, then projected on each joint's world axis: force on
    # the prismatic joints (the world axes), torque on the Euler joints (= R f, T^T tau).
    for i in range(3):
        fW[i] = fr[i, 0] * held[0] + fr[i, 1] * held[1] + fr[i, 2] * held[2]
        mW[i] = fr[i, 0] * held[3] + fr[i, 1] * held[4] + fr[i, 2] * held[5]
    wind_force(wind, t, qd, wv)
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
    if lagged:
        n = w_cmd.shape[0]
        i = 16
        if tm > 0:
            for r in range(n):
                out[i + r] = (w_cmd[r] - y[i + r]) / tm
            i += n
        if ts > 0:
            for r in range(n):
                out[i + r] = min(max((a_cmd[r] - y[i + r]) / ts, -rate), rate)


@njit(cache=True, error_model="numpy")
def _step(par, wind, act, Ac, method, t0, h, y, cmd, ws, buf, k, ready):
    """One step of Euler (0), Heun's RK2 (1) or RK4 (2) over ``[t0, t0 + h]``; ``k`` (5, ny) is scratch.

    The stages run through one call site of the (inlined) right-hand side, which keeps the
    compile time down; stage times are kept inside the step as in the Python loop.
    """
    lo, hi = t0 + STAGE_INSET * h, t0 + (1.0 - STAGE_INSET) * h
    ny = y.shape[0]
    tmp = k[4, :ny]
    n_stages = 1 if method == 0 else (2 if method == 1 else 4)
    for st in range(n_stages):
        if st == 0:
            ts = max(t0, lo)
            src = y
        else:
            a = h if (method == 1 or st == 3) else 0.5 * h
            ts = min(t0 + h, hi) if (method == 1 or st == 3) else min(max(t0 + 0.5 * h, lo), hi)
            prev = k[st - 1, :ny]
            for i in range(ny):
                tmp[i] = y[i] + a * prev[i]
            src = tmp
        _rhs(par, wind, act, Ac, ts, src, cmd, ws, buf, k[st, :ny], ready and st == 0)
    k1, k2, k3, k4 = k[0, :ny], k[1, :ny], k[2, :ny], k[3, :ny]
    if method == 0:
        for i in range(ny):
            y[i] += h * k1[i]
    elif method == 1:
        for i in range(ny):
            y[i] += 0.5 * h * (k1[i] + k2[i])
    else:
        for i in range(ny):
            y[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, error_model="numpy")
def run_loop(plant, ctrl, wind, ref, alloc, act, sense, sim, logs):
    """Run the closed loop; fills ``logs`` and returns ``(status code, samples done, final state)``.

    ``plant = (par, par_carrying, t_attach, cpar)``: the plant's parameters before and after the
    payload is picked up, the time of the pick-up and the controller's model.
    ``alloc = (A_c plant, pinv(A_c) controller)``; ``act = (w_lo, w_hi (rad/s), a_lo, a_hi (rad),
    rate (rad/s), tau_max (2,) (N m), T_motor, T_servo (s; 0: no lag))``, infinite where unlimited;
    ``sense = (sensing, delay (samples), noise_xi (N, 8), noise_dxi (N, 8))``, the noise already
    scaled by its standard deviations; ``sim = (P, xi0, dxi0, n_steps, Ts (s), substeps, method)``.
    The plant state is kept in chain order; the controller and the logs use the paper's order.
    Codes: 0 ok, 1 not finite, 2 too large, 3 Euler singularity, 4 reference ends, 5 control not finite.
    """
    par0, par1, t_attach, cpar = plant
    kind, k1, k2, rho1, rho2 = ctrl
    x1d, dx1d, ddx1d, xi_ed, valid = ref
    Ac, Ac_pinv = alloc
    w_lo, w_hi, a_lo, a_hi, rate, tau_max, tm, ts = act
    sensing, delay, N_xi, N_dxi = sense
    P, xi0, dxi0, n_steps, Ts, substeps, method = sim
    (L_xi, L_dxi, L_x1d, L_dx1d, L_ddx1d, L_e1, L_s, L_fqm, L_fq, L_w, L_alpha, L_tau, L_wind, L_xie, L_xied,
     L_wact, L_aact, L_tauact, L_xim, L_dxim) = logs
    n_rot = Ac.shape[1] // 2
    n_act = (n_rot if tm > 0 else 0) + (n_rot if ts > 0 else 0)
    ny = 16 + n_act
    ws = (np.zeros((8, 8)), np.zeros(8), np.zeros((8, 3)), np.zeros((5, 5)))  # M, h, frames, Schur scratch
    cws = (np.zeros((8, 8)), np.zeros(8), np.zeros((8, 3)), np.zeros((5, 5)))
    buf = np.zeros((6, 8))
    kbuf = np.zeros((5, ny))
    y = np.zeros(ny)  # chain order, then the actuator states
    for i in range(8):
        y[P[i]] = xi0[i]
        y[8 + P[i]] = dxi0[i]
    same0 = (not sensing) and np.all(par0 == cpar)
    same1 = (not sensing) and np.all(par1 == cpar)
    par, same, carrying = par0, same0, False
    xi = np.zeros(8)
    dxi = np.zeros(8)
    xm = np.zeros(8)
    dxm = np.zeros(8)
    qm = np.zeros(8)
    qdm = np.zeros(8)
    z = np.zeros(8)
    e1 = np.zeros(8)
    e2 = np.zeros(8)
    s = np.zeros(8)
    v = np.zeros(8)
    vc = np.zeros(8)
    f_qm = np.zeros(8)
    wrench = np.zeros(6)
    R = np.zeros((3, 3))
    Tinv = np.zeros((3, 3))
    w = np.zeros(n_rot)
    alpha = np.zeros(n_rot)
    cmd = (np.zeros(6), np.zeros(2), np.zeros(n_rot), np.zeros(n_rot), np.zeros(n_rot), np.zeros(n_rot),
           np.zeros(2 * n_rot))
    held, tau_l, w_l, a_l, w_d, a_d, fw = cmd
    tau = np.zeros(2)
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
        if not carrying and tk >= t_attach - 1e-12:
            par, same, carrying = par1, same1, True
        # --- the measurement: the state `delay` samples old (the first while there is none), plus noise ---
        if sensing:
            j = max(0, k - delay)  # that sample's true state is in the logs, unless it is this one
            for i in range(8):
                if j < k:
                    xm[i], dxm[i] = L_xi[j, i] + N_xi[k, i], L_dxi[j, i] + N_dxi[k, i]
                else:
                    xm[i], dxm[i] = xi[i] + N_xi[k, i], dxi[i] + N_dxi[k, i]
        else:
            for i in range(8):
                xm[i], dxm[i] = xi[i], dxi[i]
        # --- the plant's frames, M and h at y_k: reused by the tool log and the first RK stage ---
        terms_into(par, y[:8], y[8:16], ws[0], ws[1], ws[2])
        # --- controller, on its own model at what it measures (the plant's terms when they are equal) ---
        if same:
            Mc, hc = ws[0], ws[1]
        else:
            for i in range(8):
                qm[P[i]] = xm[i]
                qdm[P[i]] = dxm[i]
            terms_into(cpar, qm, qdm, cws[0], cws[1], cws[2])
            Mc, hc = cws[0], cws[1]
        norm2 = 0.0
        for i in range(8):
            e1[i] = x1d[k, i] - xm[i]
            e2[i] = dx1d[k, i] - dxm[i]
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
        # --- body wrench (with the measured attitude), allocation, actuator limits ---
        _euler_maps(xm, R, Tinv)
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
            w_l[i] = min(max(w[i], w_lo), w_hi)
            a_l[i] = min(max(alpha[i], a_lo), a_hi)
        for i in range(2):
            tau_l[i] = min(max(tau[i], -tau_max[i]), tau_max[i])
        if k == 0:  # the lag states start at the first (limited) commands
            j = 16
            if tm > 0:
                for r in range(n_rot):
                    y[j + r] = w_l[r]
                j += n_rot
            if ts > 0:
                for r in range(n_rot):
                    y[j + r] = a_l[r]
        _delivered(act, y, w_l, a_l, w_d, a_d)
        # --- log ---
        for i in range(8):
            L_xi[k, i] = xi[i]
            L_dxi[k, i] = dxi[i]
            L_xim[k, i] = xm[i]
            L_dxim[k, i] = dxm[i]
            L_x1d[k, i] = x1d[k, i]
            L_dx1d[k, i] = dx1d[k, i]
            L_ddx1d[k, i] = ddx1d[k, i]
            L_e1[k, i] = x1d[k, i] - xi[i]
            L_s[k, i] = s[i]
            L_fqm[k, i] = f_qm[i]
        for i in range(6):
            L_fq[k, i] = wrench[i]
            L_xied[k, i] = xi_ed[k, i]
        for i in range(n_rot):
            L_w[k, i] = w[i]
            L_alpha[k, i] = alpha[i]
            L_wact[k, i] = w_d[i]
            L_aact[k, i] = a_d[i]
        L_tau[k, 0], L_tau[k, 1] = tau[0], tau[1]
        L_tauact[k, 0], L_tauact[k, 1] = tau_l[0], tau_l[1]
        wind_force(wind, tk, y[8:16], L_wind[k])
        tool_into(par, ws[2], L_xie[k])
        done = k + 1
        if k == n_steps:
            break
        # --- plant over [t_k, t_k+1] with the commands held ---
        if n_act == 0:
            _wrench_of(Ac, w_l, a_l, fw, held)
        for j in range(substeps):
            _step(par, wind, act, Ac, method, tk + j * h, h, y, cmd, ws, buf, kbuf, j == 0)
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


def run(plant, controller, allocation, sensor, table, xi0, dxi0, n_steps, sample_time, substeps, method, logs):
    """Python-side wrapper: pack arguments, run :func:`run_loop`; returns ``(code, samples, final state)``.

    ``plant`` is a :class:`~tiltquad.sim.loop.Plant` (after ``reset``, its wind reset too),
    ``allocation`` the controller side's :class:`~tiltquad.actuation.Actuation`, ``sensor`` a
    :class:`~tiltquad.sim.loop.Sensor` (after ``reset``) or None; ``logs`` the 20 arrays in
    :func:`run_loop`'s order.
    """
    from ..control import BacksteppingController, SlidingModeController
    from ..robot import with_payload
    from .model import pack

    if isinstance(controller, BacksteppingController):
        ctrl = (0, controller.k1, controller.k2, 0.0, 0.0)
    elif isinstance(controller, SlidingModeController):
        ctrl = (2, controller.k1, controller.k, controller.boundary_layer, 0.0)
    else:
        ctrl = (1, controller.k1, np.zeros(8), controller.rho1, controller.rho2)
    P = PIN_ORDER.astype(np.int64)
    par = pack_params(pack(plant.robot))
    if plant.payload is not None:
        carrying = pack_params(pack(with_payload(plant.robot, plant.payload.mass, plant.payload.inertia)))
        t_attach = float(plant.payload.t_attach)
    else:
        carrying, t_attach = par, np.inf
    cpar = pack_params(pack(controller.model.robot))
    x1d = np.ascontiguousarray(table.x1d)
    ref = (x1d, np.ascontiguousarray(table.dx1d), np.ascontiguousarray(table.ddx1d),
           reference_tool_coordinates(par, x1d, int(table.valid), P), int(table.valid))
    a = plant.actuators
    tau_max = np.full(2, np.inf) if a.t_lo is None else -np.asarray(a.t_lo, float)
    act = (float(a.w_lo), float(a.w_hi), float(a.a_lo), float(a.a_hi), float(a.rate), tau_max, float(a.tm),
           float(a.ts))
    n = int(n_steps) + 1
    if sensor is None:
        sense = (False, 0, np.zeros((1, 8)), np.zeros((1, 8)))
    else:  # the Python path draws 8 + 8 normals per sample, in this order
        draws = sensor.rng.standard_normal((n, 16))
        sense = (True, int(sensor.delay), sensor.noise_xi * draws[:, :8], sensor.noise_dxi * draws[:, 8:])
    sim = (P, np.asarray(xi0, float), np.asarray(dxi0, float), int(n_steps), float(sample_time), int(substeps),
           METHODS[method])
    return run_loop((par, carrying, t_attach, cpar), ctrl, pack_wind(plant.wind, n_steps * sample_time), ref,
                    (np.ascontiguousarray(plant.actuation.A_c), np.ascontiguousarray(allocation.A_c_pinv)),
                    act, sense, sim, logs)
