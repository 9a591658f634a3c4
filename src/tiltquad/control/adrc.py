"""Active disturbance rejection (ADRC): computed torque on an extended-state observer that models the actuators' lag.

An actuator-aware law for the fully actuated vehicle (docs/adrc.md derives it). Per generalized
coordinate the robot is ``dxi/dt = M^-1 (F - h) + sigma``: ``sigma`` (8,) (m/s^2, rad/s^2) is all the
model does not know (wind, payload, mass and inertia mismatch, the contact forces a force loop does
not balance). The law

- estimates ``sigma`` with an extended-state observer of bandwidth ``omega_o`` (Han, "From PID to
  active disturbance rejection control", IEEE TIE 56(3), 2009; the observer's gains placed by
  Gao's bandwidth rule, ACC 2003): ``e = dxi - v_hat``, ``dv_hat/dt = M^-1 (F_d + F_c - h) + sigma_hat +
  2 omega_o e``, ``dsigma_hat/dt = omega_o^2 e`` (``F_c`` the contact a force loop balances, below);
- drives the observer with the force the actuators deliver, ``F_d``: the generalized force the
  allocation's commands achieve after every limit (``achieved``, one sample late) passed through a
  first-order lag of the actuators' time constant per channel. Saturation and lag are therefore not
  mistaken for a disturbance, and nothing winds up: the observer only ever integrates what was
  applied. With ``F_d`` exact and ``M`` exact, ``sigma_hat`` is the incremental correction of
  incremental nonlinear dynamic inversion (Smeur, Chu, de Croon, JGCD 39(3), 2016), reached by an
  observer instead of a differentiated, filtered acceleration;
- knows the contact a force loop balances: it reads the input ``contact``
  (:class:`~tiltquad.control.base.ControlInput`): the measured normal force in the rows of
  x, y, z and the measured force's moments in the others, added unlagged to ``F_d``; and ``achieved``
  includes the loop's push. Hidden from it, the observer would take the push less the contact for a
  disturbance and cancel it, leaving the loop nothing to act with; friction is left to it to cancel;
- asks for ``F = M (nu - sigma_hat) + h`` with a bounded demand: for the translation
  ``nu = ddx1d + sat_a(kd (sat_v(kp/kd e1) + e2))`` (the position error is turned into a velocity of
  at most ``v_max``, the whole correction into an acceleration of at most ``a_max``, both as
  3-vectors so that the direction is kept), for the angles and joints ``nu = ddx1d + kp e1 + kd e2``.
  The bound keeps the demand inside what the tilts can give sideways (0.6 g at +-0.7 rad), so
  that the allocation never trades the attitude for an infeasible translation;
- leans the body where the force the rotors must make (its own, plus the push against the contact a
  force loop balances) is further from the vertical than the tilts can give sideways
  (:func:`lateral_capacity`, times ``lateral_margin``): position first, attitude second (Franchi et al.,
  IEEE T-RO 34(2), 2018). The lean is added to the attitude reference through a filter of the attitude
  loop's own time, and the shoulder turns with its pitch so that the tool keeps its place. The same demand
  measured in the reference attitude's axes turns a reference the tilts cannot hold at all back towards the
  force (``attitude_margin``), so that the position is kept rather than the reference's attitude.

Gains by bandwidth (Gao): ``kp = omega_c^2``, ``kd = 2 omega_c`` per channel, with the closed loop's
``omega_c`` below the actuators' corner (a double integrator behind a lag ``tau`` with a PD is stable
only for ``kp tau < kd``). ``"auto"`` (the default of the gains, the observer's bandwidth and the
bounds) reads the robot's actuators: lagged or limited ones get the gains tuned for 20-94 ms actuators;
the joints' damping keeps their loop's crossover ``sqrt(kd / tau_j)`` (:data:`JOINT_CROSSOVER`); every
coordinate's observer runs at Gao's ratio over its own loop in free flight, and the body's at
:data:`DEFAULT_CONTACT_BANDWIDTH` while a force loop hands the law a contact (its rate noise would be pushed into
the wall); the paper's ideal ones (no lag, no limit) leave the sample time
``T`` as the only limit, and get the
observer's best-damped discrete bandwidth ``omega_o = 0.5 / T``, ``omega_c = omega_o / 5`` on every
coordinate and no bound on the demand (:func:`sample_limited`, docs/adrc.md).
"""

import functools
from typing import Literal, Union

import numpy as np

from ..model.dynamics import inverse_dynamics_into
from ..core.compile_cache import cache_folder
from ..core.kernel import kernel, shipped_controller_law
from ..core.layout import layout
from ..core.linalg import cholesky_solve_into
from ..core.numbers import Gain, NonNegativeReal, PositiveReal, UnitFraction
from ..core.rotations import body_rate_inverse, euler_matrix
from .base import CompiledController, LawConfig, per_coordinate

#: Directions (evenly spaced in the body's x-y plane, the first along x_B) at which the rotors' lateral
#: capacity is tabulated for the law (:func:`lateral_capacity`)
CAPACITY_DIRECTIONS = 72
#: Yaw torques per unit of thrust (m, evenly spaced over what the tilts can give, the middle one zero) at which
#: it is tabulated too: a yaw torque is made by the same tangential forces, and takes its share of them
CAPACITY_YAWS = 9
#: The law's parameters per coordinate: kp (1/s^2), kd (1/s), the observer's bandwidth omega_o (rad/s) in free
#: flight and while a force loop hands it a contact, the actuators' one-sample lag factor beta = 1 - exp(-T/tau);
#: then a_max (m/s^2) and v_max (m/s); the body tilt's one-sample filter factor T / (T + tau_tilt) (0: the body never tilts for force), its largest angle (rad), and
#: the largest yaw torque per unit of thrust the table spans (m), the shares of the capacity the force measured from
#: the world's vertical (lateral_margin) and from the reference attitude (attitude_margin) may take before the body
#: leans (0: that lean off), and the lateral force the tilts can give per unit of thrust at CAPACITY_YAWS yaw torques
#: (rows) by CAPACITY_DIRECTIONS directions.
PARAMS = layout("ADRCParams", kp=8, kd=8, observer_bandwidth=8, contact_bandwidth=8, beta=8, a_max=1, v_max=1,
                tilt_gain=1, tilt_max=1, yaw_span=1, lateral_margin=1, attitude_margin=1,
                capacity=CAPACITY_YAWS * CAPACITY_DIRECTIONS)
#: The law's state: the observer's v_hat (8) and sigma_hat (8), the delivered force F_d (8), samples seen
#: (0, 1, 2 or more), the generalized force of the force loop's measured contact at the last sample (8:
#: the input contact, ControlInput.contact),
#: and the body's tilt for force (2: the rotation vector's x_B and y_B components, rad).
STATE = layout("ADRCState", v_hat=8, sigma_hat=8, f_delivered=8, seen=1, contact_last=8, tilt=2)

#: Default gains (1/s^2 and 1/s per coordinate x, y, z, phi, theta, psi, q1, q2): critically damped
#: with omega_c 8 rad/s for the translation and 6 rad/s for the attitude; the joints' damping above the
#: bound kd > tau_j (kp + f_n L / I) of a tool pressing on a wall behind lagged joint servos, and below
#: what a 48 ms joint servo's loop has phase for (docs/adrc.md).
DEFAULT_KP = (64.0, 64.0, 64.0, 36.0, 36.0, 36.0, 100.0, 100.0)
DEFAULT_KD = (16.0, 16.0, 16.0, 12.0, 12.0, 12.0, 35.0, 35.0)
#: rad/s: the body's observer while a force loop hands the law a contact (docs/adrc.md, "The observer's bandwidth"):
#: there the observer's rate noise, sigma_n sqrt(T omega_o^3 / 4), is pushed into the wall; in free flight the body's
#: observer runs at Gao's ratio over its own loop, OBSERVER_RATIO sqrt(kp), as the joints' does everywhere
DEFAULT_CONTACT_BANDWIDTH = 10.0
#: rad/s: the joints' loop crossover sqrt(kd / tau_j) behind a joint servo's lag tau_j, where the default
#: damping 35 1/s puts it behind the hardware tier's 48 ms servos; slower servos get kd = JOINT_CROSSOVER^2 tau_j,
#: which keeps the buckling bound's force f < I (JOINT_CROSSOVER^2 - kp) / L2 whatever the lag (docs/adrc.md)
JOINT_CROSSOVER = float(np.sqrt(35.0 / 0.048))
DEFAULT_A_MAX, DEFAULT_V_MAX = 5.5, 1.0  # m/s^2, m/s
#: The share of the tilts' sideways force (lateral_capacity) the translation may ask for before the body
#: tilts: the rest is left to the attitude's own torques and to what the force loop adds
DEFAULT_LATERAL_MARGIN = 0.6
#: The share of the tilts' sideways force a turned attitude reference may ask for, held in place, before the body
#: is turned less than asked (position first: docs/adrc.md, "An attitude the tilts cannot hold")
DEFAULT_ATTITUDE_MARGIN = 1.0
#: omega_o T of the ideal actuators' observer: its discrete error map (predictor-corrector Euler) has the
#: eigenvalues 0.75 and 0 there; past it one turns negative, and at omega_o T = 1 it leaves the unit circle
OBSERVER_STEP = 0.5
#: omega_o / omega_c of the ideal actuators' gains (Gao's rule of thumb: the observer 3-10 times faster)
OBSERVER_RATIO = 5.0


@kernel(inline=True)
def _lean(params, f0, f1, f2, yaw, margin):
    """The lean (rad, about the frame's x and y axes) that brings the force ``(f0, f1, f2)`` (N, in a frame whose
    z is the body's axis, down) within ``margin`` times the tilts' sideways capacity for its direction and the yaw
    torque ``yaw`` (N m), at most ``tilt_max``; (0, 0) within it (docs/adrc.md, "Force the tilts cannot give")."""
    up, lat = -f2, np.sqrt(f0 * f0 + f1 * f1)
    if margin <= 0.0 or up <= 0.0 or lat <= 0.0:
        return 0.0, 0.0
    n, m = CAPACITY_DIRECTIONS, CAPACITY_YAWS
    u = (np.arctan2(f1, f0) / (2.0 * np.pi)) % 1.0 * n
    k = int(u) % n
    w = u - np.floor(u)
    # the yaw torque the rotors must make with it, per unit of thrust (its row of the table)
    y = (yaw / up / params[PARAMS.yaw_span] + 1.0) * 0.5 * (m - 1)
    y = min(max(y, 0.0), m - 1.0)
    r = min(int(y), m - 2)
    v = y - r
    c0, c1 = PARAMS.capacity + r * n, PARAMS.capacity + (r + 1) * n
    ratio = margin * ((1.0 - v) * ((1.0 - w) * params[c0 + k] + w * params[c0 + (k + 1) % n])
                      + v * ((1.0 - w) * params[c1 + k] + w * params[c1 + (k + 1) % n]))
    lean = np.arctan2(lat, up) - np.arctan(ratio)
    if lean <= 0.0:
        return 0.0, 0.0
    lean = min(lean, params[PARAMS.tilt_max])
    # about (-z) x (the force's direction): the thrust axis turns towards the force
    return lean * f1 / lat, -lean * f0 / lat


@shipped_controller_law
def adrc_law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    """The ADRC law (see the module); ``params`` in :data:`PARAMS`, ``state`` in :data:`STATE`."""
    seen = state[STATE.seen]
    work = np.empty(8)
    a_m = np.empty(8)
    if seen == 0.0:  # the first sample: the observer starts at the measurement, no disturbance known
        for i in range(8):
            state[STATE.v_hat + i] = dxi[i]
            state[STATE.sigma_hat + i] = 0.0
    else:
        # the force delivered over the last sample: the lag states start at the first commands
        for i in range(8):
            if seen == 1.0:
                state[STATE.f_delivered + i] = achieved[i]
            else:
                state[STATE.f_delivered + i] += params[PARAMS.beta + i] * (achieved[i] - state[STATE.f_delivered + i])
            # the normal force measured over the last sample is known: not the observer's to estimate (the
            # force loop pushes against it; an observer that took it for a disturbance would cancel the push)
            work[i] = state[STATE.f_delivered + i] + state[STATE.contact_last + i] - h[i]
        cholesky_solve_into(M, work, np.empty((8, 8)), np.empty(8), a_m)
        # in contact (the force loop hands the law one: nonzero) the observer runs at its contact bandwidth
        touching = False
        for i in range(8):
            touching = touching or state[STATE.contact_last + i] != 0.0
        band = PARAMS.contact_bandwidth if touching else PARAMS.observer_bandwidth
        for i in range(8):
            wo = params[band + i]
            v_pred = state[STATE.v_hat + i] + Ts * (a_m[i] + state[STATE.sigma_hat + i])
            e = dxi[i] - v_pred
            state[STATE.v_hat + i] = v_pred + 2.0 * wo * Ts * e
            state[STATE.sigma_hat + i] += wo * wo * Ts * e
    state[STATE.seen] = min(seen + 1.0, 2.0)
    for i in range(8):
        state[STATE.contact_last + i] = contact[i]
    # the demand: bounded for the translation, linear for the angles and joints
    a_max, v_max = params[PARAMS.a_max], params[PARAMS.v_max]
    w = np.empty(3)
    norm = 0.0
    for i in range(3):
        w[i] = params[PARAMS.kp + i] / params[PARAMS.kd + i] * (x1d[i] - xi[i])
        norm += w[i] * w[i]
    norm = np.sqrt(norm)
    scale = v_max / norm if (v_max > 0.0 and norm > v_max) else 1.0
    u = np.empty(3)
    norm = 0.0
    for i in range(3):
        u[i] = params[PARAMS.kd + i] * (scale * w[i] + dx1d[i] - dxi[i])
        norm += u[i] * u[i]
    norm = np.sqrt(norm)
    scale = a_max / norm if (a_max > 0.0 and norm > a_max) else 1.0
    for i in range(3):
        work[i] = ddx1d[i] + scale * u[i] - state[STATE.sigma_hat + i]
    for i in range(3, 8):
        work[i] = (ddx1d[i] + params[PARAMS.kp + i] * (x1d[i] - xi[i]) + params[PARAMS.kd + i] * (dx1d[i] - dxi[i])
                   - state[STATE.sigma_hat + i])
    inverse_dynamics_into(M, h, work, f_qm)  # F_QM = M nu' + h, summed as every law sums it
    gain = params[PARAMS.tilt_gain]
    if gain > 0.0:
        # the body tilts where the tilts cannot give the sideways force (docs/adrc.md, "Force the tilts cannot
        # give"): the world force the rotors must make is the law's, plus the push against the contact the
        # force loop balances (the loop replaces the law's own along the normal)
        # measured from the world's vertical in the heading's axes: a turned attitude reference is the user's
        # own demand, kept as given (the allocation arbitrates it, as without the lean)
        fx, fy, fz = f_qm[0] - contact[0], f_qm[1] - contact[1], f_qm[2] - contact[2]
        yaw = f_qm[5] - contact[5]
        cy, sy = np.cos(x1d[5]), np.sin(x1d[5])
        tx, ty = _lean(params, cy * fx + sy * fy, -sy * fx + cy * fy, fz, yaw, params[PARAMS.lateral_margin])
        # and from the reference attitude: a turned reference whose force the tilts cannot give, held in place, is
        # turned less (position first); only near the capacity, so that a feasible turn is flown as asked
        R = euler_matrix(x1d[3], x1d[4], x1d[5])
        ax, ay = _lean(params, R[0][0] * fx + R[1][0] * fy + R[2][0] * fz, R[0][1] * fx + R[1][1] * fy + R[2][1] * fz,
                       R[0][2] * fx + R[1][2] * fy + R[2][2] * fz, yaw, params[PARAMS.attitude_margin])
        if ax * ax + ay * ay > tx * tx + ty * ty:
            tx, ty = ax, ay
        state[STATE.tilt] += gain * (tx - state[STATE.tilt])
        state[STATE.tilt + 1] += gain * (ty - state[STATE.tilt + 1])
        # the small rotation (tilt_x, tilt_y, 0) in body axes as Euler angles (deta = T^-1 w_B); the shoulder
        # turns with the pitch, so that the arm (in the body's x-z plane, its joints about -y_B) keeps its
        # direction in the world and the tool its place
        bx, by = state[STATE.tilt], state[STATE.tilt + 1]
        if bx != 0.0 or by != 0.0:
            Ti = body_rate_inverse(x1d[3], x1d[4])
            for i in range(3):
                work[3 + i] += params[PARAMS.kp + 3 + i] * (Ti[i][0] * bx + Ti[i][1] * by)
            work[6] += params[PARAMS.kp + 6] * by
            inverse_dynamics_into(M, h, work, f_qm)
    for i in range(8):
        s[i] = state[STATE.sigma_hat + i]
    return 0


def ideal_actuators(model):
    """Whether the model's robot has the paper's ideal actuators: no lag and no limit of any kind."""
    acts = getattr(getattr(model, "robot", None), "actuators", None)
    if acts is None:
        return False
    lags = (acts.motor_time_constant, acts.servo_time_constant, getattr(acts, "joint_time_constant", 0.0))
    limits = (acts.w_max, acts.alpha_min, acts.alpha_max, acts.tilt_rate_max, acts.torque_max)
    return all(float(t) == 0.0 for t in lags) and float(acts.w_min) == 0.0 and all(v is None for v in limits)


def sample_limited(sample_time):
    """The ``"auto"`` gains for ideal actuators at the sample time ``T`` (s): ``(kp (8,), kd (8,), omega_o (8,))``.

    ``omega_o = OBSERVER_STEP / T`` (500 rad/s at 1 ms), ``omega_c = omega_o / OBSERVER_RATIO``,
    ``kp = omega_c^2``, ``kd = 2 omega_c`` (critically damped) on every coordinate.
    """
    omega_o = OBSERVER_STEP / float(sample_time)
    omega_c = omega_o / OBSERVER_RATIO
    return np.full(8, omega_c * omega_c), np.full(8, 2.0 * omega_c), np.full(8, omega_o)


def lag_time_constants(actuators):
    """The actuators' time constant per generalized coordinate (8,) (s), as ``time_constant = "auto"`` reads them.

    Every body coordinate is given the slower of the motors' and the servos' time constant, the joints
    the joints' (0 where a lag is absent). A sideways force or a yaw torque needs the tilts and the rotor
    speeds together, so no body channel is faster than its slower actuator; giving x, y and yaw the
    servos' lag alone let the observer take the motors' delay for a disturbance and hold a limit cycle
    at saturated tilts (the `turn` task on the hardware tier, tuning seeds 1000-1003).
    """
    tm, ts = float(actuators.motor_time_constant), float(actuators.servo_time_constant)
    tj = float(getattr(actuators, "joint_time_constant", 0.0))
    tb = max(tm, ts)
    return np.array([tb, tb, tb, tb, tb, tb, tj, tj])


def lateral_capacity(rotors, actuators, directions=CAPACITY_DIRECTIONS, yaws=CAPACITY_YAWS):
    """The sideways force the tilts can give per unit of thrust, by direction in the body's x-y plane and yaw torque.

    Rotor ``i`` at ``p_i`` (``L`` from the centre) tilted by ``alpha_i`` gives ``F_v,i`` up and ``lambda_i = F_v,i
    tan(alpha_i)`` along its tangential axis ``t_i`` (docs/model.md, "Rotors"). For a unit thrust ``sum_i F_v,i
    = 1`` with no roll or pitch torque (``sum_i F_v,i p_i = 0``) and a yaw torque ``L sum_i lambda_i = y`` per unit
    of thrust (m) from the sideways forces (the drag torques are left as the yaw's margin), the largest ``s``
    with ``s u = sum_i lambda_i t_i`` and ``F_v,i tan(alpha_min) <= lambda_i <= F_v,i tan(alpha_max)``,
    ``F_v,i >= 0``, is one linear program per direction ``u`` and yaw ``y``. The rotor speeds' range is not in
    it (a margin is: ``lateral_margin``).

    Parameters
    ----------
    rotors : tiltquad.model.robot.Rotors
    actuators : tiltquad.model.robot.Actuators
        Its tilt range (rad); None (unlimited) gives ``inf`` everywhere.
    directions, yaws : int
        The table's size; ``yaws`` odd (its middle row is no yaw torque).

    Returns
    -------
    capacity : numpy.ndarray (yaws, directions)
        The ratio of sideways to vertical force (1) along ``(cos b, sin b, 0)`` in body axes, ``b = 2 pi k /
        directions``, at the yaw torque ``y_j = span (2 j / (yaws - 1) - 1)``; 0 where that yaw is out of reach.
    span : float
        The largest yaw torque per unit of thrust the tilts make (m): ``L`` times the larger of ``tan`` of the
        tilt range's ends.
    """
    if actuators.alpha_min is None:
        return np.full((yaws, directions), np.inf), np.inf
    cap, span = _capacity_table(tuple(float(g) for g in rotors.azimuth), float(rotors.arm_length),
                                float(actuators.alpha_min), float(actuators.alpha_max), int(directions), int(yaws))
    return cap.copy(), span


@functools.lru_cache(maxsize=16)
def _capacity_table(azimuth, arm, alpha_min, alpha_max, directions, yaws):
    """:func:`lateral_capacity`'s table, once per geometry and tilt range: from this process's memory, else from
    the compile cache's folder (the 648 small programs take 1-3 s; a benchmark's every worker needs them),
    else solved and stored there (the same float64 values, read back bit for bit)."""
    import hashlib

    from ..core.folders import write_atomic

    args = (azimuth, arm, alpha_min, alpha_max, directions, yaws)
    key = hashlib.sha256(repr(("lateral_capacity 1", args)).encode()).hexdigest()[:24]
    path = cache_folder() / f"adrc-capacity-{key}.npy"
    try:
        table = np.load(path)
        if table.shape == (yaws, directions) and np.all(np.isfinite(table)):
            return table, _tilt_tangents(alpha_min, alpha_max, arm)[2]
    except (OSError, ValueError):
        pass
    table, span = _solve_capacity(*args)
    try:
        write_atomic(path, lambda tmp: np.save(tmp, table))
    except OSError:  # a cache that cannot be written costs the next process the solve, nothing more
        pass
    return table, span


def _tilt_tangents(alpha_min, alpha_max, arm):
    """``tan`` of the tilt range's ends (1) and the largest yaw torque per unit of thrust they make (m)."""
    limit = 1.4  # rad: tan is taken no further (a rotor tilted beyond it gives almost no vertical share)
    lo, hi = np.tan(max(alpha_min, -limit)), np.tan(min(alpha_max, limit))
    return lo, hi, arm * max(abs(lo), abs(hi))


def _solve_capacity(azimuth, arm, alpha_min, alpha_max, directions, yaws):
    """The linear programs of :func:`lateral_capacity`: ``(table (yaws, directions), span m)``."""
    from scipy.optimize import linprog

    gam = np.asarray(azimuth, dtype=float)
    n = gam.size
    t = np.stack([-np.sin(gam), np.cos(gam)])  # (2, n): the tangential axes in the body's x-y plane
    p = np.stack([np.cos(gam), np.sin(gam)])   # (2, n): the rotors' directions (their distance L cancels)
    lo, hi, span = _tilt_tangents(alpha_min, alpha_max, arm)
    # variables x = (F_v (n), lambda (n), s); maximise s
    c = np.zeros(2 * n + 1)
    c[-1] = -1.0
    a_ub = np.zeros((2 * n, 2 * n + 1))
    a_ub[:n, :n], a_ub[:n, n:2 * n] = -hi * np.eye(n), np.eye(n)   # lambda_i <= hi F_v,i
    a_ub[n:, :n], a_ub[n:, n:2 * n] = lo * np.eye(n), -np.eye(n)   # lo F_v,i <= lambda_i
    bounds = [(0.0, None)] * n + [(None, None)] * n + [(0.0, None)]
    out = np.zeros((yaws, directions))
    for j in range(yaws):
        y = span * (2.0 * j / (yaws - 1) - 1.0)
        for k in range(directions):
            b = 2.0 * np.pi * k / directions
            a_eq = np.zeros((6, 2 * n + 1))
            a_eq[0, :n] = 1.0                                   # unit thrust
            a_eq[1:3, :n] = p                                   # no roll or pitch torque
            a_eq[3:5, n:2 * n], a_eq[3:5, -1] = t, -np.array([np.cos(b), np.sin(b)])  # s u = sum lambda_i t_i
            a_eq[5, n:2 * n] = arm                              # the yaw torque
            res = linprog(c, A_ub=a_ub, b_ub=np.zeros(2 * n), A_eq=a_eq, b_eq=[1.0, 0, 0, 0, 0, y], bounds=bounds,
                          method="highs")
            out[j, k] = res.x[-1] if res.status == 0 else 0.0
    return out, span


class ADRCController(CompiledController):
    """Computed torque on an extended-state observer of the unknown acceleration (:func:`adrc_law`).

    ``F_QM = M (nu - sigma_hat) + h``; ``sigma_hat`` (8,) the observer's estimate of what the model
    does not know, logged as the signal ``s``; ``nu`` the bounded demand of the module's docstring.

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
    kp : float or array_like (8,) or "auto"
        Proportional gains (1/s^2), > 0; ``"auto"``: :data:`DEFAULT_KP`, or :func:`sample_limited` for
        the paper's ideal actuators (:func:`ideal_actuators`).
    kd : float or array_like (8,) or "auto"
        Derivative gains (1/s), > 0; ``"auto"`` as ``kp``.
    observer_bandwidth : float or array_like (8,) or "auto"
        omega_o (rad/s), > 0: the observer's double pole in free flight; ``"auto"``: Gao's ratio over each
        coordinate's own loop, ``OBSERVER_RATIO sqrt(kp)`` (40, 30 and 50 rad/s for the translation, the
        attitude and the joints with the default gains), or as ``kp``.
    contact_observer_bandwidth : float or array_like (8,) or "auto"
        omega_o (rad/s), > 0, while a force loop hands the law a contact; ``"auto"``: the body's
        :data:`DEFAULT_CONTACT_BANDWIDTH` and the joints' free-flight one, or ``observer_bandwidth`` itself
        where that is given (and for ideal actuators).
    time_constant : float or array_like (8,) or "auto"
        The actuators' lag per coordinate (s), >= 0, as the observer models it; ``"auto"`` takes the
        model's robot actuators (:func:`lag_time_constants`).
    a_max : float or "auto"
        Largest translational correction (m/s^2), >= 0 (0: unbounded); ``"auto"``: 5.5, or unbounded for
        ideal actuators.
    v_max : float or "auto"
        Largest approach speed the position error asks for (m/s), >= 0 (0: unbounded); ``"auto"``: 1.0, or
        unbounded for ideal actuators.
    """

    law = adrc_law
    reads = ("achieved", "contact")

    class Config(LawConfig):
        """Active disturbance rejection: PD gains kp (1/s^2), kd (1/s), observer bandwidth (rad/s), the
        actuators' time constants (s), translational bounds a_max (m/s^2) and v_max (m/s); each "auto"
        by default: read from the robot's actuators (docs/adrc.md)."""

        kind: Literal["adrc"] = "adrc"
        kp: Union[Literal["auto"], Gain] = "auto"
        kd: Union[Literal["auto"], Gain] = "auto"
        observer_bandwidth: Union[Literal["auto"], Gain] = "auto"
        contact_observer_bandwidth: Union[Literal["auto"], Gain] = "auto"
        time_constant: Union[Literal["auto"], NonNegativeReal, tuple[(NonNegativeReal,) * 8]] = "auto"
        a_max: Union[Literal["auto"], NonNegativeReal] = "auto"
        v_max: Union[Literal["auto"], NonNegativeReal] = "auto"
        lateral_margin: Union[Literal["auto"], UnitFraction] = "auto"
        attitude_margin: Union[Literal["auto"], UnitFraction] = "auto"
        tilt_time: Union[Literal["auto"], PositiveReal] = "auto"
        tilt_max: NonNegativeReal = 0.35

    def __init__(self, model, **gains):
        c = self.configured(gains)
        self.ideal = ideal_actuators(model)  # what "auto" reads
        # the gains given (None: "auto", resolved at every reset: the ideal ones read T)
        self._given = tuple(None if isinstance(value, str) else per_coordinate(value)
                            for value in (c.kp, c.kd, c.observer_bandwidth, c.contact_observer_bandwidth))
        a_max = (0.0 if self.ideal else DEFAULT_A_MAX) if isinstance(c.a_max, str) else c.a_max
        v_max = (0.0 if self.ideal else DEFAULT_V_MAX) if isinstance(c.v_max, str) else c.v_max
        if isinstance(c.time_constant, str):
            tau = lag_time_constants(model.robot.actuators)
        else:
            tau = per_coordinate(c.time_constant)
        self.time_constant = tau
        self.a_max, self.v_max = float(a_max), float(v_max)
        robot = getattr(model, "robot", None)
        # (a model without rotors, as the tests' stand-ins, has no tilts to lean for)
        limited = getattr(robot, "rotors", None) is not None and robot.actuators.alpha_min is not None
        margin = (DEFAULT_LATERAL_MARGIN if limited else 0.0) if isinstance(c.lateral_margin, str) else c.lateral_margin
        turned = ((DEFAULT_ATTITUDE_MARGIN if limited else 0.0) if isinstance(c.attitude_margin, str)
                  else c.attitude_margin)
        self.lateral_margin, self.attitude_margin = float(margin), float(turned)
        if (margin > 0.0 or turned > 0.0) and limited:  # the tilts' sideways force per unit of thrust, the yaw's span (m)
            self.capacity, self.yaw_span = lateral_capacity(robot.rotors, robot.actuators)
        else:  # no lean
            self.capacity, self.yaw_span = np.zeros((CAPACITY_YAWS, CAPACITY_DIRECTIONS)), None
        self._tilt_time = None if isinstance(c.tilt_time, str) else float(c.tilt_time)
        self.tilt_max = float(c.tilt_max)
        super().__init__(model, params=self._params(1e-3), state=np.zeros(STATE.size))

    def _gains(self, sample_time):
        """kp, kd, omega_o in free flight and in contact (8,) each at the sample time (s): the given ones, "auto"
        resolved."""
        given_contact = self._given[3]
        if self.ideal:
            kp, kd, wo = (a if given is None else given for a, given in zip(sample_limited(sample_time), self._given))
            return kp, kd, wo, (wo if given_contact is None else given_contact)
        kp, kd, wo = (a if given is None else given for a, given in
                      zip((np.asarray(DEFAULT_KP), np.asarray(DEFAULT_KD), None), self._given))
        if self._given[1] is None:  # the joints' damping keeps their loop's crossover sqrt(kd / tau_j) (docs/adrc.md)
            kd = kd.copy()
            kd[6:] = np.maximum(kd[6:], JOINT_CROSSOVER ** 2 * self.time_constant[6:])
        if wo is not None:  # a bandwidth given is the user's for contact too
            wc = wo
        else:  # Gao's ratio over each coordinate's own loop's omega_c = sqrt(kp); the body slower in contact
            wo = OBSERVER_RATIO * np.sqrt(kp)
            wc = wo.copy()
            wc[:6] = DEFAULT_CONTACT_BANDWIDTH
        return kp, kd, wo, (wc if given_contact is None else given_contact)

    def _params(self, sample_time):
        self.kp, self.kd, self.observer_bandwidth, self.contact_observer_bandwidth = self._gains(sample_time)
        tau = self.time_constant
        beta = np.where(tau > 0, -np.expm1(-sample_time / np.where(tau > 0, tau, 1.0)), 1.0)
        # the body's tilt for force follows within the attitude loop's own time, 1 / omega_c = 1 / sqrt(kp)
        self.tilt_time = (1.0 / np.sqrt(self.kp[4])) if self._tilt_time is None else self._tilt_time
        on = self.yaw_span is not None and self.tilt_max > 0.0
        gain = sample_time / (sample_time + self.tilt_time) if on else 0.0
        return PARAMS.pack(kp=self.kp, kd=self.kd, observer_bandwidth=self.observer_bandwidth,
                           contact_bandwidth=self.contact_observer_bandwidth, beta=beta,
                           a_max=self.a_max, v_max=self.v_max, tilt_gain=gain, tilt_max=self.tilt_max,
                           yaw_span=self.yaw_span if on else 1.0, lateral_margin=self.lateral_margin,
                           attitude_margin=self.attitude_margin, capacity=self.capacity.ravel())

    def reset(self, sample_time):
        super().reset(sample_time)
        self.params[:] = self._params(self.update_time)  # (its discretisation: the time between its updates)

    @property
    def disturbance(self):
        """The observer's estimate sigma_hat (8,) (m/s^2, rad/s^2)."""
        return self.state[STATE.slice("sigma_hat")]
