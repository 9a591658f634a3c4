"""What the actuators deliver for what is commanded: limits, first-order lags, the tilt rate limit.

The delivered rotor speeds, tilts and joint torques are states when their lag is non-zero:
``dw/dt = (w_c - w) / T_m``, ``dalpha/dt = clip((alpha_c - alpha) / T_s, -r, r)`` and
``dtau/dt = (tau_c - tau) / T_j``, with the commands first clipped to the limits; with a zero lag
the output is the clipped command. Joint torques are clipped to ``torque_max``. The actuator states
follow the rigid-body state in the simulated state vector: ``[rotor speeds if T_m > 0, tilts if
T_s > 0, joint torques if T_j > 0]``.
"""

from typing import NamedTuple

import numpy as np

from ..core.kernel import kernel


class ActuatorLimits(NamedTuple):
    """The actuator model as the kernels read it (infinite where unlimited; a lag of 0: none).

    Attributes
    ----------
    w_lo, w_hi : float
        Rotor speed range (rad/s).
    a_lo, a_hi : float
        Tilt range (rad).
    rate : float
        Largest tilt rate (rad/s).
    tau1_max, tau2_max : float
        Joint torque limits |tau_i| (N m).
    tm, ts : float
        Motor and servo time constants (s).
    tj : float
        Joint torque time constant (s).

    Only numbers: the record holds no array, so the compiled loop reads it for free.
    """

    w_lo: float
    w_hi: float
    a_lo: float
    a_hi: float
    rate: float
    tau1_max: float
    tau2_max: float
    tm: float
    ts: float
    tj: float


@kernel(inline=True)
def torque_offset(lim, n):
    """Where the joint torque states start among the actuator states (with ``n`` rotors)."""
    return (n if lim.tm > 0 else 0) + (n if lim.ts > 0 else 0)


@kernel(inline=True)
def n_states(lim, n):
    """Number of actuator states for ``n`` rotors."""
    return torque_offset(lim, n) + (2 if lim.tj > 0 else 0)


@kernel(inline=True)
def limit_into(lim, w, alpha, tau, w_out, a_out, tau_out):
    """Commands clipped to the limits: speeds (n,), tilts (n,), joint torques (2,) into the outputs."""
    for i in range(w.shape[0]):
        w_out[i] = min(max(w[i], lim.w_lo), lim.w_hi)
        a_out[i] = min(max(alpha[i], lim.a_lo), lim.a_hi)
    tau_out[0] = min(max(tau[0], -lim.tau1_max), lim.tau1_max)
    tau_out[1] = min(max(tau[1], -lim.tau2_max), lim.tau2_max)


@kernel(inline=True)
def start_states_into(lim, w_cmd, a_cmd, tau_cmd, states, o):
    """The actuator states ``states[o:]`` at the start of a run: at the first (limited) commands."""
    n = w_cmd.shape[0]
    j = o
    if lim.tm > 0:
        for r in range(n):
            states[j + r] = w_cmd[r]
        j += n
    if lim.ts > 0:
        for r in range(n):
            states[j + r] = a_cmd[r]
        j += n
    if lim.tj > 0:
        states[j], states[j + 1] = tau_cmd[0], tau_cmd[1]




@kernel(inline=True)
def delivered_torque_into(lim, states, o, n, tau_cmd, tau_out):
    """Delivered joint torques (2,): the lag states where lagged, else the (limited) commands ``tau_cmd``."""
    if lim.tj > 0:
        j = o + torque_offset(lim, n)
        tau_out[0], tau_out[1] = states[j], states[j + 1]
    else:
        tau_out[0], tau_out[1] = tau_cmd[0], tau_cmd[1]


@kernel(inline=True)
def delivered_into(lim, states, o, w_cmd, a_cmd, w_out, a_out):
    """Delivered speeds and tilts (n,): the lag states ``states[o:]`` where lagged, else the (limited) commands."""
    n = w_cmd.shape[0]
    j = o
    for r in range(n):
        w_out[r] = states[j + r] if lim.tm > 0 else w_cmd[r]
    if lim.tm > 0:
        j += n
    for r in range(n):
        a_out[r] = states[j + r] if lim.ts > 0 else a_cmd[r]


@kernel(inline=True)
def lag_derivative_into(lim, states, o, w_cmd, a_cmd, tau_cmd, out, oo):
    """d/dt of the actuator states ``states[o:]`` (first-order lags, the tilt rate limit) into ``out[oo:]``."""
    n = w_cmd.shape[0]
    j = 0
    if lim.tm > 0:
        for r in range(n):
            out[oo + r] = (w_cmd[r] - states[o + r]) / lim.tm
        j = n
    if lim.ts > 0:
        for r in range(n):
            out[oo + j + r] = min(max((a_cmd[r] - states[o + j + r]) / lim.ts, -lim.rate), lim.rate)
        j += n
    if lim.tj > 0:
        for r in range(2):
            out[oo + j + r] = (tau_cmd[r] - states[o + j + r]) / lim.tj


@kernel(inline=True)
def saturation_into(lim, w, alpha, tau_raw, alpha_now, sat_w, sat_a, sat_t):
    """Flags (1.0 / 0.0) of the commands at a limit: a speed at its range's end (the lower one if
    above 0); a tilt at its range's end, or far enough from the delivered tilt ``alpha_now`` that the
    servo moves at its rate limit (``|alpha - alpha_now| >= rate T_servo``; NaN: not known); a
    joint torque ``tau_raw`` (before the limit) at or beyond it. Relative tolerance 1e-9."""
    eps = 1e-9
    servo_band = lim.rate * lim.ts if lim.ts > 0 else np.inf
    for i in range(w.shape[0]):
        at = (lim.w_lo > 0 and w[i] <= lim.w_lo * (1.0 + eps)) or w[i] >= lim.w_hi * (1.0 - eps)
        sat_w[i] = 1.0 if at else 0.0
        at = alpha[i] <= lim.a_lo + eps or alpha[i] >= lim.a_hi - eps
        if np.isfinite(servo_band) and np.isfinite(alpha_now[i]):
            at = at or abs(alpha[i] - alpha_now[i]) >= servo_band * (1.0 - eps)
        sat_a[i] = 1.0 if at else 0.0
    sat_t[0] = 1.0 if abs(tau_raw[0]) >= lim.tau1_max * (1.0 - eps) else 0.0
    sat_t[1] = 1.0 if abs(tau_raw[1]) >= lim.tau2_max * (1.0 - eps) else 0.0


class ActuatorModel:
    """The actuators of a :class:`~tiltquad.model.robot.Actuators` description, calling the kernels above.

    Parameters
    ----------
    actuators : tiltquad.model.robot.Actuators
    n_rotors : int
    """

    def __init__(self, actuators, n_rotors):
        self.spec = actuators
        self.n = int(n_rotors)
        a = actuators
        self.w_lo, self.w_hi = float(a.w_min), (np.inf if a.w_max is None else float(a.w_max))
        self.a_lo = -np.inf if a.alpha_min is None else float(a.alpha_min)
        self.a_hi = np.inf if a.alpha_max is None else float(a.alpha_max)
        self.rate = np.inf if a.tilt_rate_max is None else float(a.tilt_rate_max)
        self.tau_max = np.full(2, np.inf) if a.torque_max is None else np.array(a.torque_max, dtype=float)
        self.tm, self.ts = float(a.motor_time_constant), float(a.servo_time_constant)
        self.tj = float(a.joint_time_constant)
        self.limits = ActuatorLimits(self.w_lo, self.w_hi, self.a_lo, self.a_hi, self.rate, float(self.tau_max[0]),
                                     float(self.tau_max[1]), self.tm, self.ts, self.tj)

    @property
    def ideal(self):
        return self.spec.ideal

    @property
    def n_states(self):
        """Number of actuator states (rotor speeds if lagged, tilts if lagged, joint torques if lagged)."""
        return n_states(self.limits, self.n)

    def _vec(self, x, n):
        return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), (n,)))

    def limit(self, w, alpha, tau):
        """Commands clipped to the limits: ``(w (n,), alpha (n,), tau (2,))``."""
        w_out, a_out, tau_out = np.empty(self.n), np.empty(self.n), np.empty(2)
        limit_into(self.limits, self._vec(w, self.n), self._vec(alpha, self.n), self._vec(tau, 2), w_out, a_out,
                   tau_out)
        return w_out, a_out, tau_out

    def initial_state(self, w, alpha, tau=(0.0, 0.0)):
        """Actuator states (n_states,) starting at the (clipped) commands ``w, alpha, tau``."""
        out = np.zeros(self.n_states)
        start_states_into(self.limits, self._vec(w, self.n), self._vec(alpha, self.n), self._vec(tau, 2), out, 0)
        return out

    def outputs(self, state, w_cmd, alpha_cmd):
        """Delivered ``(w, alpha)`` from the states and the clipped commands."""
        w_out, a_out = np.empty(self.n), np.empty(self.n)
        delivered_into(self.limits, np.ascontiguousarray(state, dtype=float), 0, self._vec(w_cmd, self.n),
                       self._vec(alpha_cmd, self.n), w_out, a_out)
        return w_out, a_out

    def torque(self, state, tau_cmd):
        """Delivered joint torques (2,) from the states and the clipped commands."""
        out = np.empty(2)
        delivered_torque_into(self.limits, np.ascontiguousarray(state, dtype=float), 0, self.n, self._vec(tau_cmd, 2),
                              out)
        return out

    def derivative(self, state, w_cmd, alpha_cmd, tau_cmd=(0.0, 0.0)):
        """d/dt of the actuator states (n_states,)."""
        out = np.zeros(self.n_states)
        lag_derivative_into(self.limits, np.ascontiguousarray(state, dtype=float), 0, self._vec(w_cmd, self.n),
                            self._vec(alpha_cmd, self.n), self._vec(tau_cmd, 2), out, 0)
        return out

    def saturated(self, w, alpha, tau, alpha_now=None):
        """Boolean masks of which commands are at a limit (:func:`saturation_into`): ``(w (n,), alpha (n,), tau (2,))``.

        ``w``, ``alpha``: the commands after the limits; ``tau``: the joint torques asked for (before
        their limit); ``alpha_now``: the delivered tilts (None: not known, no rate check).
        """
        sw, sa, st = np.empty(self.n), np.empty(self.n), np.empty(2)
        now = np.full(self.n, np.nan) if alpha_now is None else self._vec(alpha_now, self.n)
        saturation_into(self.limits, self._vec(w, self.n), self._vec(alpha, self.n), self._vec(tau, 2), now, sw, sa, st)
        return sw > 0, sa > 0, st > 0
