"""Force control at the tool: an outer loop around any position controller, one law for both paths.

The tool presses on a surface whose outward normal ``n`` (F_W) the task states; the force sensor
gives ``f_m`` (3,) N, and the normal force is ``f_n = f_m . n`` (>= 0 in contact). The loop runs at
every sample, before the position controller's law (:func:`force_reference_into`, which may shape
the reference) and after it (:func:`force_action_into`, which adds to its F_QM). Both laws act from
the first contact: until the measured normal force first reaches ``contact_threshold`` the
position controller flies the reference alone (the approach).

A sensor's bias and noise must not close the loop before the wall: with ``tare`` the loop takes the mean
of the measured force over the run's first ``tare_time`` s, in which it does not latch (the sensor's zero,
the tool free), and subtracts it from every force it reads after; with ``latch_samples``
N > 1 it latches only when the (tared) normal force has reached
``contact_threshold`` on N samples in a row. White noise of standard deviation sigma then latches falsely
with probability ``p^N`` per window, ``p = Q(contact_threshold / sigma)``: at the default 0.5 N threshold,
N = 10 keeps the chance of a false latch over a 10 s approach at 1 kHz at about 1e-3 for a sigma of
0.6 N (p = 0.20), and far below for less, at the price of 10 samples' delay at the real contact;
``latch_samples = "auto"`` takes the fewest N for the scenario's sensor noise (:func:`latch_samples_for`;
docs/contact.md).

The set-point ``f_d`` is ``setpoint``, or a profile (:func:`force_setpoint`): with ``profile_amplitude``
A > 0 it swings as ``setpoint + A sin(2 pi (tau - profile_start) / profile_period)`` once ``tau``, the time
since the first contact (the latch), passes ``profile_start`` (a tool that writes or polishes with a
varying pressure; :func:`setpoint_series` gives the series a run's loop followed).

- ``hybrid`` (explicit force control along ``n``, position along the surface; after Raibert and
  Craig's hybrid position/force control, as aerial manipulators use it, e.g. Ryll et al., IJRR
  2019). Along ``n`` the body's position and velocity references are what is measured and its
  acceleration reference is zero: the position law sees no error there (nor does its integral, if
  it has one: a super-twisting law's would otherwise wind against the force loop's). The body
  presses along ``-n`` with::

      push = f_d + kp (f_d - f_n) + ki int (f_d - f_n) dt - kv v_in,   push >= 0

  ``v_in = -dxi[:3] . n`` the measured speed into the surface (``kv`` is all the damping along
  ``n``: the contact's mode, the vehicle on the surface's stiffness, is lightly damped); the
  integral's share is held within ``+- integral_limit`` N (it cannot wind up during a loss of contact).
- ``admittance`` (the reference is shaped by the force): an offset ``e`` (m) of the body's position
  reference into the surface (along ``-n``) follows the virtual dynamics
  ``m_a e'' + d_a e' = f_d - f_n``: it settles where ``f_n = f_d`` (no spring: an integral of the
  error); after a loss of contact the tool comes back at up to ``f_d / d_a``. The body's position
  loop yields to the contact force: that compliance, in series with the surface's, is what the
  offset acts through.

In both, the attitude and the arm's joints hold the measured force's reaction: rows 3-7 of
``J_E^T (-f_m)`` are added to F_QM, ``J_E`` (3, 8) the tool tip's Jacobian at the measured state by
the controller's model. Without it the paper's gains, which hold the arm's joints with about
0.3 N m/rad and the yaw with about 0.5 N m/rad, let a 5 N push fold the arm and friction turn the
body. The positions along the surface are tracked by the position controller.
"""

from enum import IntEnum
from typing import Annotated, Literal, NamedTuple, Union

import numpy as np
from pydantic import Field, StrictBool, field_validator, model_validator

from ..core.kernel import contiguous, kernel
from ..core.layout import layout
from ..core.numbers import NonNegativeReal, PositiveReal, Vec3, Whole, unit_vector
from ..core.numbers import Strict as _Strict


class ForceMode(IntEnum):
    """The outer loop's law: none (position control alone), hybrid, admittance."""

    NONE = 0
    HYBRID = 1
    ADMITTANCE = 2


#: The loop's parameters (:func:`pack_force`): its law (:class:`ForceMode`), the surface's unit normal n
#: (3,), the set-point (N), the hybrid gains kp (1), ki (1/s), kv (N s/m), the contact threshold (N), the
#: integral's limit (N), the admittance's mass (kg) and damping (N s/m), the set-point profile's amplitude
#: (N), period (s) and start (s after the latch), the samples in a row that latch, tare (0 or 1) and its time (s).
PARAMS = layout("ForceParams", mode=1, normal=3, setpoint=1, kp=1, ki=1, kv=1, contact_threshold=1,
                integral_limit=1, mass=1, damping=1, amplitude=1, period=1, profile_start=1,
                latch_samples=1, tare=1, tare_time=1, lead=1)
#: The loop's state: in contact (latched), the force error's integral (N s), the admittance offset (m)
#: and its rate (m/s), the time since the latch (s: 0 at the sample that latched), the samples in a row
#: at or above the threshold before it, the samples the tare has averaged and its average (3,) N.
STATE = layout("ForceState", latched=1, integral=1, offset=1, rate=1, since=1, above=1, tared=1, bias=3)
_STATE_SIZE = STATE.size  # (compiled code reads a module's plain numbers, not a layout's attributes)
_HYBRID, _ADMITTANCE = int(ForceMode.HYBRID), int(ForceMode.ADMITTANCE)


class ForcePack(NamedTuple):
    """The force loop as the compiled loop holds it: ``params`` (:data:`PARAMS`) and ``state`` (:data:`STATE`,
    updated in place)."""

    params: np.ndarray
    state: np.ndarray


@kernel(inline=True)
def _tared(state, f_m):
    """The measured force less the tare's average (3 values, N; the average stays 0 without a tare)."""
    b = STATE.bias
    return f_m[0] - state[b], f_m[1] - state[b + 1], f_m[2] - state[b + 2]


@kernel(inline=True)
def _normal_force(params, state, f_m):
    fx, fy, fz = _tared(state, f_m)
    return fx * params[PARAMS.normal] + fy * params[PARAMS.normal + 1] + fz * params[PARAMS.normal + 2]


@kernel(inline=True)
def force_setpoint(params, state):
    """The set-point ``f_d`` (N) at this sample: ``setpoint``, plus the profile's swing once the time since the
    latch passes ``profile_start`` (see the module)."""
    fd = params[PARAMS.setpoint]
    amplitude = params[PARAMS.amplitude]
    if amplitude != 0.0:
        tau = state[STATE.since] - params[PARAMS.profile_start]
        if tau > 0.0:
            fd += amplitude * np.sin(2.0 * np.pi * tau / params[PARAMS.period])
    return fd


@kernel(inline=True)
def _learn(state, f_m, weight):
    """The tare's mean moved toward the sample ``f_m`` by ``weight`` (and one more sample counted)."""
    for i in range(3):
        state[STATE.bias + i] += weight * (f_m[i] - state[STATE.bias + i])
    state[STATE.tared] += 1.0


@kernel(inline=True)
def _approach(params, state, Ts, f_m):
    """One sample before the latch: the tare (the mean of the first ``tare_time`` s, which do not latch: the
    tool starts free; held after them, so that no light touch of a wall is taken for the sensor's zero), the
    samples in a row at the threshold, and whether this sample latches (the state's ``latched`` set; the time
    since is 0 at this sample)."""
    if params[PARAMS.tare] != 0.0 and state[STATE.tared] * Ts < params[PARAMS.tare_time]:
        _learn(state, f_m, 1.0 / (state[STATE.tared] + 1.0))  # the first tare_time s: the mean, no latch
        return False
    if _normal_force(params, state, f_m) < params[PARAMS.contact_threshold]:
        state[STATE.above] = 0.0
        return False
    state[STATE.above] += 1.0
    if state[STATE.above] < params[PARAMS.latch_samples]:
        return False
    state[STATE.latched] = 1.0
    return True


@kernel
def latch_index(params, Ts, f_meas):
    """The sample at which the loop of ``params`` latches on the measured forces ``f_meas`` (N, 3) N, sampled
    every ``Ts`` s (:func:`_approach`, as the loop runs it), or -1 if it never does."""
    state = np.zeros(_STATE_SIZE)
    for k in range(f_meas.shape[0]):
        if _approach(params, state, Ts, f_meas[k]):
            return k
    return -1


@kernel
def setpoint_series_into(params, Ts, f_meas, out):
    """The set-point (N) the loop of ``params`` follows at each sample of the measured forces ``f_meas`` (N, 3) N,
    into ``out`` (N,): :func:`force_setpoint` at the time since the latch (:func:`latch_index`), ``(k - k0) Ts``
    (the loop sums its steps: the two agree to rounding); returns the latch's sample (-1: never, ``setpoint``
    throughout)."""
    k0 = latch_index(params, Ts, f_meas)
    state = np.zeros(_STATE_SIZE)
    for k in range(f_meas.shape[0]):
        state[STATE.since] = (k - k0) * Ts if 0 <= k0 <= k else 0.0
        out[k] = force_setpoint(params, state)
    return k0


@kernel(inline=True)
def force_reference_into(params, state, Ts, xm, dxm, f_m, x1d, dx1d, ddx1d):
    """Before the position law: update the loop's state from the measured force ``f_m`` (3,) N and shape
    the body's position reference ``x1d, dx1d, ddx1d`` (8,) in place (see the module)."""
    mode = int(params[PARAMS.mode])
    if mode == 0:
        return
    nx, ny, nz = params[PARAMS.normal], params[PARAMS.normal + 1], params[PARAMS.normal + 2]
    if state[STATE.latched] == 0.0:
        if not _approach(params, state, Ts, f_m):
            return
    else:
        state[STATE.since] += Ts
    fn = _normal_force(params, state, f_m)
    fd = force_setpoint(params, state)
    if mode == _HYBRID:
        ki, limit = params[PARAMS.ki], params[PARAMS.integral_limit]
        state[STATE.integral] += (fd - fn) * Ts
        if ki > 0.0 and abs(ki * state[STATE.integral]) > limit:
            state[STATE.integral] = np.copysign(limit / ki, state[STATE.integral])
        dn = (x1d[0] - xm[0]) * nx + (x1d[1] - xm[1]) * ny + (x1d[2] - xm[2]) * nz
        vn = (dx1d[0] - dxm[0]) * nx + (dx1d[1] - dxm[1]) * ny + (dx1d[2] - dxm[2]) * nz
        an = ddx1d[0] * nx + ddx1d[1] * ny + ddx1d[2] * nz
        x1d[0], x1d[1], x1d[2] = x1d[0] - dn * nx, x1d[1] - dn * ny, x1d[2] - dn * nz
        dx1d[0], dx1d[1], dx1d[2] = dx1d[0] - vn * nx, dx1d[1] - vn * ny, dx1d[2] - vn * nz
        ddx1d[0], ddx1d[1], ddx1d[2] = ddx1d[0] - an * nx, ddx1d[1] - an * ny, ddx1d[2] - an * nz
    elif mode == _ADMITTANCE:
        acc = (fd - fn - params[PARAMS.damping] * state[STATE.rate]) / params[PARAMS.mass]
        state[STATE.rate] += Ts * acc
        state[STATE.offset] += Ts * state[STATE.rate]
        e, de = state[STATE.offset], state[STATE.rate]
        x1d[0], x1d[1], x1d[2] = x1d[0] - e * nx, x1d[1] - e * ny, x1d[2] - e * nz
        dx1d[0], dx1d[1], dx1d[2] = dx1d[0] - de * nx, dx1d[1] - de * ny, dx1d[2] - de * nz
        ddx1d[0], ddx1d[1], ddx1d[2] = ddx1d[0] - acc * nx, ddx1d[1] - acc * ny, ddx1d[2] - acc * nz


@kernel(inline=True)
def force_action_into(params, state, dxm, f_m, J, JL, f_qm):
    """After the position law, in contact: rows 3-7 of ``J^T (-f_m)`` added to ``f_qm`` (8,) N, N m (the
    attitude and the arm hold the measured force's reaction) and, hybrid, the push along ``-n`` to its
    rows 0-2 (see the module). ``J`` (3, 8): the tool tip's Jacobian at the measured state (paper order);
    ``JL`` (3, 8) the same at the state ``reaction_lead`` s ahead (``xi + lead dxi``), which the joints'
    rows take (``J`` itself without a lead)."""
    if state[STATE.latched] == 0.0:
        return
    fx, fy, fz = _tared(state, f_m)
    for j in range(3, 6):
        f_qm[j] -= J[0, j] * fx + J[1, j] * fy + J[2, j] * fz
    for j in range(6, 8):
        f_qm[j] -= JL[0, j] * fx + JL[1, j] * fy + JL[2, j] * fz
    if int(params[PARAMS.mode]) == _HYBRID:
        nx, ny, nz = params[PARAMS.normal], params[PARAMS.normal + 1], params[PARAMS.normal + 2]
        fd = force_setpoint(params, state)
        v_in = -(dxm[0] * nx + dxm[1] * ny + dxm[2] * nz)
        push = (fd + params[PARAMS.kp] * (fd - _normal_force(params, state, f_m)) + params[PARAMS.ki] * state[STATE.integral]
                - params[PARAMS.kv] * v_in)
        push = max(push, 0.0)
        for j in range(3):  # (J's translational rows are the identity: the body presses)
            f_qm[j] -= J[0, j] * push * nx + J[1, j] * push * ny + J[2, j] * push * nz


@kernel(inline=True)
def balanced_into(params, state, f_m, J, out):
    """What :func:`force_action_into` answers of the measured force ``f_m`` (3,) N (tared as it is there), as a generalized force
    ``out`` (8,) N, N m: the normal force ``n (n . f_m)`` in rows 0-2 (the push balances it) and the
    moments ``(J^T f_m)[3:8]`` (the reaction cancels them). ``J`` (3, 8) paper order, as there. It is
    what a law that reads ``contact`` is told (:class:`~tiltquad.control.base.ControlInput`, docs/adrc.md)."""
    f_n = _normal_force(params, state, f_m)
    fx, fy, fz = _tared(state, f_m)
    for j in range(3):
        out[j] = f_n * params[PARAMS.normal + j]
    for j in range(3, 8):
        out[j] = J[0, j] * fx + J[1, j] * fy + J[2, j] * fz


#: The most samples a latch may wait for (10 s at 1 kHz).
MAX_LATCH_SAMPLES = 10_000
#: What ``latch_samples = "auto"`` holds a false latch to: the expected count over this many windows (a 10 s
#: approach at 1 kHz) at most this.
LATCH_WINDOWS, LATCH_CHANCE = 10_000, 1e-3


class ForceControlConfig(_Strict):
    """The force task and its loop (``[force_control]``): ``kind`` 'none' (position control alone; the
    set-point and normal still define the task's metrics), 'hybrid' or 'admittance'.

    ``normal`` (3,): the surface's outward normal in F_W (normalised); ``setpoint`` the normal force to
    hold (N); hybrid gains ``kp`` (1), ``ki`` (1/s), ``kv`` (N s/m), ``contact_threshold`` (N),
    ``integral_limit`` (N); admittance ``mass`` (kg) and ``damping`` (N s/m); ``transient`` (s) after
    the first contact that the force metrics leave out."""

    kind: Literal["none", "hybrid", "admittance"] = "none"
    normal: Vec3 = (-1.0, 0.0, 0.0)
    setpoint: PositiveReal = 5.0
    kp: NonNegativeReal = 1.0
    ki: NonNegativeReal = 100.0
    kv: NonNegativeReal = 150.0
    contact_threshold: PositiveReal = 0.5
    integral_limit: PositiveReal = 10.0
    mass: PositiveReal = 0.2
    damping: PositiveReal = 5.0
    #: Seconds after the first contact that the metrics leave out (the impact and its transient).
    transient: NonNegativeReal = 1.0
    #: The set-point's profile: a swing of this amplitude (N; 0: a constant set-point), less than ``setpoint``
    #: (the tool keeps pressing), with this period (s), from ``profile_start`` s after the first contact.
    profile_amplitude: NonNegativeReal = 0.0
    profile_period: PositiveReal = 2.0
    profile_start: NonNegativeReal = 1.0
    #: The samples in a row the (tared) normal force must reach ``contact_threshold`` on before the loop latches
    #: (1: the first, as a noiseless sensor allows), or "auto": the fewest that keep a false latch on the
    #: scenario's sensor noise this unlikely (:func:`latch_samples_for`; see the module).
    latch_samples: Union[Annotated[Whole, Field(ge=1, le=MAX_LATCH_SAMPLES)], Literal["auto"]] = 1
    #: Take the measured force's mean over the first ``tare_time`` s (the sensor's zero, the tool free; no latch
    #: then) and subtract it from every force the loop reads after.
    tare: StrictBool = False
    tare_time: PositiveReal = 0.5           # s
    #: s: the joints hold the reaction of the measured force at the state this far ahead, ``xi + lead dxi``: a
    #: first-order lead against the joint servos' lag, which would otherwise leave the arm's buckling under
    #: the force uncancelled for that long (docs/adrc.md, "The whole arm"); 0: at the measured state;
    #: "auto": the robot's joint time constant.
    reaction_lead: Union[NonNegativeReal, Literal["auto"]] = 0.0

    @model_validator(mode="after")
    def _presses(self):
        if self.profile_amplitude >= self.setpoint:
            raise ValueError(f"profile_amplitude: must be below the setpoint ({self.setpoint:g} N: the tool keeps "
                             f"pressing), got {self.profile_amplitude:g} N")
        return self

    @field_validator("normal")
    @classmethod
    def _unit(cls, value):
        unit_vector(value)  # a direction of any size; zero refused
        return value

    @property
    def unit_normal(self):
        """``normal`` normalised (3,) (:func:`tiltquad.core.numbers.unit_vector`: a huge one does not vanish)."""
        return unit_vector(self.normal)

    def resolved(self, noise_force=0.0, joint_time_constant=0.0):
        """This config with ``latch_samples = "auto"`` made a number for a force sensor whose noise has the
        standard deviation ``noise_force`` (N, scalar or per F_W axis: its largest counts) and ``reaction_lead =
        "auto"`` the joints' time constant (s); itself where neither is "auto"."""
        update = {}
        if self.latch_samples == "auto":
            sigma = float(np.max(np.broadcast_to(np.asarray(noise_force, dtype=float), (3,))))
            update["latch_samples"] = latch_samples_for(self.contact_threshold, sigma)
        if self.reaction_lead == "auto":
            update["reaction_lead"] = float(joint_time_constant)
        return self.model_copy(update=update) if update else self


def latch_samples_for(threshold, sigma, windows=LATCH_WINDOWS, chance=LATCH_CHANCE):
    """The fewest samples N in a row at ``threshold`` (N) that white noise of standard deviation ``sigma`` (N)
    reaches falsely at most ``chance`` times over ``windows`` windows: ``windows * Q(threshold / sigma)^N <=
    chance`` (1 for a noiseless sensor)."""
    from scipy.stats import norm

    if sigma <= 0.0:
        return 1
    p = float(norm.sf(threshold / sigma))
    if p <= chance / windows:
        return 1
    if p >= 1.0:
        return MAX_LATCH_SAMPLES
    n = int(np.ceil(np.log(chance / windows) / np.log(p)))
    return int(min(max(n, 1), MAX_LATCH_SAMPLES))


def pack_force(config):
    """The parameter array (:data:`PARAMS`) of a :class:`ForceControlConfig` (``latch_samples`` resolved:
    :meth:`ForceControlConfig.resolved`)."""
    for name in ("latch_samples", "reaction_lead"):
        if getattr(config, name) == "auto":
            raise ValueError(f"force_control.{name}: 'auto' must be resolved for the run's sensor and robot first "
                             "(ForceControlConfig.resolved)")
    return PARAMS.pack(mode=int(ForceMode[config.kind.upper()]), normal=config.unit_normal, setpoint=config.setpoint,
                       kp=config.kp, ki=config.ki, kv=config.kv, contact_threshold=config.contact_threshold,
                       integral_limit=config.integral_limit, mass=config.mass, damping=config.damping,
                       amplitude=config.profile_amplitude, period=config.profile_period,
                       profile_start=config.profile_start, latch_samples=config.latch_samples,
                       tare=float(config.tare), tare_time=config.tare_time, lead=config.reaction_lead)


def setpoint_series(config, t, f_meas, noise_force=0.0):
    """The set-point (N) the loop of ``config`` (:class:`ForceControlConfig`) followed at each sample ``t`` (N,) s,
    from the measured force ``f_meas`` (N, 3) N it latched on (:func:`force_setpoint`'s profile, from the
    sample :func:`latch_index` finds: the loop's own tare and latch, ``latch_samples = "auto"`` resolved for a
    sensor noise of ``noise_force`` N, as the run's loop was; :func:`setpoint_series_into`, the loop's own
    kernels); ``setpoint`` before it. For
    ``kind = "none"`` (no loop) it is the profile the task asks the position controller to press."""
    t = np.asarray(t, dtype=float)
    out = np.full(t.shape, float(config.setpoint))
    if config.profile_amplitude == 0.0 or t.size < 2:
        return out
    f = contiguous(np.asarray(f_meas, dtype=float), (t.size, 3), "f_meas")
    setpoint_series_into(pack_force(config.resolved(noise_force)), float(t[1] - t[0]), f, out)
    return out


class ForceControl:
    """The force loop of a run: :func:`force_reference_into` and :func:`force_action_into` with their state.

    Parameters
    ----------
    config : ForceControlConfig
    """

    def __init__(self, config=None):
        self.config = ForceControlConfig() if config is None else config
        self.params = contiguous(pack_force(self.config), (PARAMS.size,), "force_control")
        self.state = np.zeros(STATE.size)

    @property
    def active(self):
        """Whether the loop acts now: a loop other than 'none' after the first contact."""
        return self.config.kind != "none" and self.state[STATE.latched] != 0.0

    def reset(self):
        self.state = np.zeros(STATE.size)

    def pack(self):
        """The :class:`ForcePack` the compiled loop runs (its state is this object's, in place)."""
        return ForcePack(self.params, self.state)

    def shape(self, sample_time, xi_m, dxi_m, f_m, ref):
        """The reference sample ``ref`` shaped for this sample (a new one; ``f_m`` (3,) the measured force)."""
        from ..model.reference import ReferenceSample

        x1d, dx1d, ddx1d = (np.array(a, dtype=float) for a in ref)
        force_reference_into(self.params, self.state, float(sample_time), contiguous(xi_m, (8,), "xi_m"),
                             contiguous(dxi_m, (8,), "dxi_m"), contiguous(f_m, (3,), "f_m"), x1d, dx1d, ddx1d)
        return ReferenceSample(x1d, dx1d, ddx1d)

    def balanced(self, f_m, J):
        """:func:`balanced_into` (8,) for the measured force ``f_m`` (3,) N and ``J`` (3, 8) (a new array)."""
        out = np.zeros(8)
        balanced_into(self.params, self.state, contiguous(f_m, (3,), "f_m"), contiguous(J, (3, 8), "J"), out)
        return out

    @property
    def lead(self):
        """``reaction_lead`` (s), resolved."""
        return float(self.params[PARAMS.lead])

    def act(self, dxi_m, f_m, J, f_qm, J_lead=None):
        """``f_qm`` (8,) with the loop's ``J^T f_E`` added (a new array); ``J`` (3, 8) the tool tip's Jacobian
        at the measured state (paper order), ``J_lead`` (3, 8) at the state :attr:`lead` s ahead (None: ``J``)."""
        out = np.array(f_qm, dtype=float)
        J = contiguous(J, (3, 8), "J")
        force_action_into(self.params, self.state, contiguous(dxi_m, (8,), "dxi_m"), contiguous(f_m, (3,), "f_m"),
                          J, J if J_lead is None else contiguous(J_lead, (3, 8), "J_lead"), out)
        return out
