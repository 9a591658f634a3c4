"""Rotor geometry, the allocation matrix A_c (Eq. 5) and pseudo-inverse allocation.

Rotor i sits at ``p_i = L [cos g_i, sin g_i, 0]`` in F_B and tilts by alpha_i
about its arm; its thrust direction is ``n_i = sin(alpha_i) t_i - cos(alpha_i) e_z``
with ``t_i = [-sin g_i, cos g_i, 0]``. The body wrench is ``F_Q = A_c F_w`` with
``F_w = [w_1^2 sin a_1, w_1^2 cos a_1, ...]`` (Eq. 7).
"""

import numpy as np


def allocation_matrix(rotors):
    """Allocation matrix A_c, shape (6, 2n), built from the rotor geometry.

    Parameters
    ----------
    rotors : tiltquad.robot.Rotors

    Returns
    -------
    ndarray, shape (6, 2n)
        Column ``2i`` maps ``w_i^2 sin(alpha_i)`` and column ``2i + 1`` maps
        ``w_i^2 cos(alpha_i)`` to ``[f_B (N), tau_B (N m)]``.
    """
    L, kf, kd = rotors.arm_length, rotors.kf, rotors.kd
    cols = []
    for g, s in zip(rotors.azimuth, rotors.spin):
        p = L * np.array([np.cos(g), np.sin(g), 0.0])
        t = np.array([-np.sin(g), np.cos(g), 0.0])
        for direction in (t, np.array([0.0, 0.0, -1.0])):
            force = kf * direction
            torque = np.cross(p, force) + s * kd * direction
            cols.append(np.concatenate([force, torque]))
    return np.array(cols).T


class Actuation:
    """Maps between rotor inputs ``(w, alpha)`` and the body wrench F_Q.

    Parameters
    ----------
    rotors : tiltquad.robot.Rotors
    """

    def __init__(self, rotors):
        self.rotors = rotors
        self.A_c = allocation_matrix(rotors)
        self.A_c_pinv = np.linalg.pinv(self.A_c)

    def wrench(self, w, alpha):
        """Body wrench ``F_Q = A_c F_w`` (6,) of rotor speeds ``w`` (n,) (rad/s) and tilts ``alpha`` (n,) (rad)."""
        w2 = np.asarray(w) ** 2
        f_w = np.empty(2 * len(w2))
        f_w[0::2] = w2 * np.sin(alpha)
        f_w[1::2] = w2 * np.cos(alpha)
        return self.A_c @ f_w

    def allocate(self, wrench_B):
        """Pseudo-inverse allocation (Eqs. 34-36): ``(w (n,) rad/s, alpha (n,) rad)`` for ``F_Q`` (6,).

        ``F_w = pinv(A_c) F_Q``; ``w_i^2 = hypot(F_w[2i], F_w[2i+1])`` and
        ``alpha_i = atan2(F_w[2i], F_w[2i+1])`` (0-based indices), so that
        ``A_c F_w(w, alpha) = F_Q`` exactly.
        """
        f_w = self.A_c_pinv @ wrench_B
        s, c = f_w[0::2], f_w[1::2]
        return np.sqrt(np.hypot(s, c)), np.arctan2(s, c)


class ActuatorModel:
    """What the actuators deliver for what is commanded: limits, first-order lags, tilt rate limit.

    The delivered rotor speeds and tilts are states when their lag is non-zero:
    ``dw/dt = (w_c - w) / T_m`` and ``dalpha/dt = clip((alpha_c - alpha) / T_s, -r, r)``, with the
    commands first clipped to the limits; with a zero lag the output is the clipped command.
    Joint torques are clipped to ``torque_max``.

    Parameters
    ----------
    actuators : tiltquad.robot.Actuators
    n_rotors : int
    """

    def __init__(self, actuators, n_rotors):
        self.spec = actuators
        self.n = int(n_rotors)
        a = actuators
        self.w_lo, self.w_hi = a.w_min, (np.inf if a.w_max is None else a.w_max)
        self.a_lo = -np.inf if a.alpha_min is None else a.alpha_min
        self.a_hi = np.inf if a.alpha_max is None else a.alpha_max
        self.rate = np.inf if a.tilt_rate_max is None else a.tilt_rate_max
        self.t_lo = None if a.torque_max is None else -np.asarray(a.torque_max, dtype=float)
        self.tm, self.ts = a.motor_time_constant, a.servo_time_constant

    @property
    def ideal(self):
        return self.spec.ideal

    @property
    def n_states(self):
        """Number of actuator states (rotor speeds if lagged, tilts if lagged)."""
        return (self.n if self.tm > 0 else 0) + (self.n if self.ts > 0 else 0)

    def limit(self, w, alpha, tau):
        """Commands clipped to the limits: ``(w (n,), alpha (n,), tau (2,))``."""
        w = np.clip(w, self.w_lo, self.w_hi)
        alpha = np.clip(alpha, self.a_lo, self.a_hi)
        if self.t_lo is not None:
            tau = np.clip(tau, self.t_lo, -self.t_lo)
        return w, alpha, tau

    def initial_state(self, w, alpha):
        """Actuator states (n_states,) starting at the (clipped) commands ``w, alpha``."""
        parts = ([w] if self.tm > 0 else []) + ([alpha] if self.ts > 0 else [])
        return np.concatenate(parts) if parts else np.zeros(0)

    def outputs(self, state, w_cmd, alpha_cmd):
        """Delivered ``(w, alpha)`` from the states and the clipped commands."""
        i = 0
        if self.tm > 0:
            w, i = state[: self.n], self.n
        else:
            w = w_cmd
        alpha = state[i: i + self.n] if self.ts > 0 else alpha_cmd
        return w, alpha

    def derivative(self, state, w_cmd, alpha_cmd):
        """d/dt of the actuator states (n_states,)."""
        out = []
        i = 0
        if self.tm > 0:
            out.append((w_cmd - state[: self.n]) / self.tm)
            i = self.n
        if self.ts > 0:
            out.append(np.clip((alpha_cmd - state[i: i + self.n]) / self.ts, -self.rate, self.rate))
        return np.concatenate(out) if out else np.zeros(0)

    def saturated(self, w, alpha, tau):
        """Boolean masks of which commands are at (or beyond) a limit: ``(w (n,), alpha (n,), tau (2,))``."""
        eps = 1e-9
        at_w = (w <= self.w_lo + eps) & (self.w_lo > 0) | (w >= self.w_hi - eps)
        at_a = (alpha <= self.a_lo + eps) | (alpha >= self.a_hi - eps)
        at_t = np.zeros(2, bool) if self.t_lo is None else np.abs(tau) >= -self.t_lo - eps
        return at_w, at_a, at_t


class ConstrainedAllocator:
    """Feasible ``(w, alpha)`` whose wrench is closest to the demand, as a convex program (Clarabel).

    Per rotor, ``v_i = (w_i^2 sin a_i, w_i^2 cos a_i)`` must satisfy ``|v_i| <= w_max^2`` (a
    second-order cone) and lie in the wedge ``alpha_min <= a_i <= alpha_max`` (two half-planes,
    for a range narrower than pi). The program minimises ``|W (A_c F_w - F_Q)|^2 + eps |F_w|^2``;
    the weights W (6,) say which wrench components to keep first (large) and which to give up.
    When the pseudo-inverse solution is feasible it is returned unchanged. ``w_min`` (a non-convex
    lower bound on the norm) is enforced by clipping afterwards.

    Parameters
    ----------
    actuation : Actuation
    actuators : tiltquad.robot.Actuators
    weights : array_like (6,)
        Weight of each wrench component [fx, fy, fz, mx, my, mz] (default: forces 1, torques 10).
    """

    def __init__(self, actuation, actuators, weights=(1.0, 1.0, 1.0, 10.0, 10.0, 10.0)):
        self.actuation = actuation
        self.model = ActuatorModel(actuators, actuation.rotors.count)
        self.weights = np.asarray(weights, dtype=float)
        if self.weights.shape != (6,) or np.any(self.weights <= 0):
            raise ValueError(f"allocation.weights: need 6 positive weights, got {weights}")
        m = self.model
        if np.isfinite(m.a_lo) and m.a_hi - m.a_lo >= np.pi:
            raise ValueError("allocation: the constrained allocation needs a tilt range narrower than pi")
        self._build()

    def _build(self):
        from scipy import sparse

        A, W = self.actuation.A_c, np.diag(self.weights)
        n2 = A.shape[1]
        scale = np.linalg.norm(W @ A, 2) ** 2
        self.P = sparse.csc_matrix(2 * (A.T @ W @ W @ A) + 2e-12 * scale * np.eye(n2))
        self.WA = W @ A
        rows, b, cones = [], [], []
        import clarabel

        m = self.model
        n = self.actuation.rotors.count
        if np.isfinite(m.a_lo):
            # v = (s, c) = r (sin a, cos a) inside the wedge: cross(d(a_lo), v) >= 0 and cross(v, d(a_hi)) >= 0,
            # with cross(p, q) = p_s q_c - p_c q_s in the (s, c) plane... written as -G v <= 0.
            for i in range(n):
                for sign, a in ((1.0, m.a_lo), (-1.0, m.a_hi)):
                    row = np.zeros(n2)
                    # angle measured from the c axis towards the s axis: a = atan2(s, c)
                    row[2 * i] = -sign * np.cos(a)      # -( sin-component coefficient )
                    row[2 * i + 1] = sign * np.sin(a)
                    rows.append(row)
                    b.append(0.0)
            cones.append(clarabel.NonnegativeConeT(2 * n))
        if np.isfinite(m.w_hi):
            for i in range(n):
                for k in (None, 2 * i, 2 * i + 1):
                    row = np.zeros(n2)
                    if k is not None:
                        row[k] = -1.0
                    rows.append(row)
                    b.append(m.w_hi**2 if k is None else 0.0)
                cones.append(clarabel.SecondOrderConeT(3))
        self.G = sparse.csc_matrix(np.array(rows)) if rows else None
        self.h = np.array(b)
        self.cones = cones

    def feasible(self, f_w, tol=1e-9):
        """Whether ``F_w`` (2n,) meets the speed and tilt limits."""
        m = self.model
        s, c = f_w[0::2], f_w[1::2]
        ok = np.all(np.hypot(s, c) <= m.w_hi**2 * (1 + tol))
        if np.isfinite(m.a_lo):
            a = np.arctan2(s, c)
            ok &= np.all((a >= m.a_lo - tol) & (a <= m.a_hi + tol))
        return bool(ok)

    def allocate(self, wrench_B):
        """``(w (n,), alpha (n,))`` for the demanded body wrench ``F_Q`` (6,)."""
        f_w = self.actuation.A_c_pinv @ wrench_B
        if not self.feasible(f_w) and self.G is not None:
            import clarabel

            q = -2 * self.WA.T @ (self.weights * wrench_B)
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            sol = clarabel.DefaultSolver(self.P, q, self.G, self.h, self.cones, settings).solve()
            f_w = np.array(sol.x)
        s, c = f_w[0::2], f_w[1::2]
        w = np.sqrt(np.hypot(s, c))
        w = np.clip(w, self.model.w_lo, self.model.w_hi)
        return w, np.arctan2(s, c)
