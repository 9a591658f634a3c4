"""The compiled loop's records: its inputs (:class:`PlantPack`, :class:`ReferencePack`,
:class:`SensorPack`, :class:`StepPack`, all of them together as :class:`CompiledRun`), the modes that
say what drives the actuators, and what a run carries from one sample to the next (:class:`Work`,
made by :func:`new_work`). :mod:`tiltquad.sim.compiled` runs them; :mod:`tiltquad.sim.loop` packs them.
"""

from typing import NamedTuple

import numpy as np

from ..actuation.actuators import n_states
from ..kernel import kernel
from ..multibody import PIN_ORDER

#: Paper index of each chain position (and, the map being its own inverse, the reverse).
P = tuple(int(i) for i in PIN_ORDER)


class PlantPack(NamedTuple):
    """The plant and the controller's model as the loop reads them.

    Attributes
    ----------
    par, par_carrying : ndarray (78,)
        The plant's dynamics parameters (:func:`~tiltquad.fast.manipulator.pack_params`) before and
        after the payload pick-up.
    t_attach : float
        Time of the pick-up (s; inf: none).
    ctrl_par : ndarray (78,)
        The controller's model.
    A_c : ndarray (6, 2n)
        The plant's allocation matrix (its true rotors).
    ctrl_A_c : ndarray (6, 2n)
        The controller's allocation matrix (its nominal rotors): what it can know it achieved.
    limits : tiltquad.actuation.ActuatorLimits
    rotors : ndarray (n, 3)
        Rotor centres in F_B (m), for the ground check.
    z_ground : float
        The ground's z in F_W (m; z down); inf: no ground.
    surfaces : ndarray (s, 10)
        The contact surfaces (:data:`~tiltquad.contact.SURFACE_COLUMNS`; none: no contact).
    """

    par: np.ndarray
    par_carrying: np.ndarray
    t_attach: float
    ctrl_par: np.ndarray
    A_c: np.ndarray
    ctrl_A_c: np.ndarray
    limits: tuple
    rotors: np.ndarray
    z_ground: float
    surfaces: np.ndarray


class ReferencePack(NamedTuple):
    """The tabulated reference: ``x1d, dx1d, ddx1d`` (N, 8), its tool coordinates ``xi_ed`` (N, 6) and
    the number of valid rows."""

    x1d: np.ndarray
    dx1d: np.ndarray
    ddx1d: np.ndarray
    xi_ed: np.ndarray
    valid: int


class SensorPack(NamedTuple):
    """The measurement: whether there is one (else the true state and force), its delay (samples) and
    the noise of every sample, already scaled: ``noise_xi``, ``noise_dxi`` (N, 8), the force
    sensor's ``noise_f`` (N, 3)."""

    on: bool
    delay: int
    noise_xi: np.ndarray
    noise_dxi: np.ndarray
    noise_f: np.ndarray


class StepPack(NamedTuple):
    """Timing: initial state ``xi0, dxi0`` (8,), ``n_steps`` samples after the first, the sample
    time ``Ts`` (s), plant steps per sample and the integrator's tableau."""

    xi0: np.ndarray
    dxi0: np.ndarray
    n_steps: int
    Ts: float
    substeps: int
    tableau: tuple


class CompiledRun(NamedTuple):
    """Every record :func:`~tiltquad.sim.compiled.run_samples` reads (its first eight arguments, in order), and the message of a
    reference that ends early. ``force`` is a :class:`~tiltquad.control.force.ForcePack`."""

    plant: PlantPack
    ctrl: tuple
    wind: tuple
    alloc: tuple
    ref: ReferencePack
    sense: SensorPack
    step: StepPack
    force: tuple
    reference_message: str


#: What drives the actuators at a sample (:func:`run_samples`' ``mode``): the controller's law alone,
#: the law plus an added F_QM (N, N m; paper order), an F_QM given in place of the law (through the
#: allocation), or the actuator commands given directly (speeds rad/s, tilts rad, joint torques N m).
CONTROLLER, RESIDUAL, WRENCH, ACTUATORS = 0, 1, 2, 3


#: ``Work.flags`` by name: the payload is carried; the controller may reuse the plant's terms now; it
#: may before the pick-up; it may after it (measurement exact and model equal to the plant's parameters)
FLAG_CARRYING, FLAG_SHARED_TERMS, FLAG_SHARED_BEFORE, FLAG_SHARED_AFTER = 0, 1, 2, 3
N_FLAGS = 4


class Work(NamedTuple):
    """What the loop carries from one sample to the next, and its scratch arrays: one record, made once
    per run by :func:`new_work`, so that a run can be stepped a few samples at a time and resumed
    (:mod:`tiltquad.envs` does). Paper order unless named chain order; shapes for ``n`` rotors.

    The state: ``y`` (16 + actuator states,) the plant in chain order; ``par`` (78,) the plant's
    parameters now (the carrying ones from the pick-up on); ``flags`` int64 (4,): carrying, the
    controller may reuse the plant's terms now, before and after the pick-up (``FLAG_*``); ``ring`` (delay + 1, 16)
    the sensor's delay line; ``achieved`` (8,) the F_QM the last commands achieve; ``w_cmd, a_cmd``
    (n,), ``tau_cmd`` (2,) the commands held; ``held`` (6,) their body wrench. The rest is scratch,
    valid after a sample's measurement (``xi, dxi`` true and ``xm, dxm`` measured state of the sample;
    the plant's ``M, hb, fr`` there) and after its control (the sample's signals as logged). The force
    sensor's delay line ``fring`` (delay + 1, 3), the sample's true and measured contact force
    ``f_c, f_m`` (3,), and the contact's scratch ``pE, vE`` (3,), ``JE`` (3, 8) chain order, ``JP`` (3, 8)
    paper order; ``tau_del`` (2,) the joint torques delivered at the sample (the lag states' where lagged);
    ``f_range`` (2,) the smallest and largest contact force magnitude at the integrator's steps since the
    last logged sample (carried: a run stepped in slices keeps it).
    """

    y: np.ndarray
    par: np.ndarray
    flags: np.ndarray
    ring: np.ndarray
    achieved: np.ndarray
    w_cmd: np.ndarray
    a_cmd: np.ndarray
    tau_cmd: np.ndarray
    held: np.ndarray
    xi: np.ndarray
    dxi: np.ndarray
    xm: np.ndarray
    dxm: np.ndarray
    qm: np.ndarray
    qdm: np.ndarray
    r_x: np.ndarray
    r_dx: np.ndarray
    r_ddx: np.ndarray
    Mp: np.ndarray
    hp: np.ndarray
    f_qm: np.ndarray
    s_log: np.ndarray
    wrench: np.ndarray
    tau: np.ndarray
    w: np.ndarray
    alpha: np.ndarray
    w_now: np.ndarray
    a_now: np.ndarray
    w_del: np.ndarray
    a_del: np.ndarray
    fw: np.ndarray
    wind_log: np.ndarray
    tool_log: np.ndarray
    wrench_ach: np.ndarray
    wrench_del: np.ndarray
    f_del: np.ndarray
    sat_w: np.ndarray
    sat_a: np.ndarray
    sat_t: np.ndarray
    contact: np.ndarray
    M: np.ndarray
    hb: np.ndarray
    fr: np.ndarray
    K: np.ndarray
    cM: np.ndarray
    ch: np.ndarray
    cfr: np.ndarray
    xi_p: np.ndarray
    dxi_p: np.ndarray
    wv: np.ndarray
    gen: np.ndarray
    F: np.ndarray
    acc: np.ndarray
    kbuf: np.ndarray
    tmp: np.ndarray
    fring: np.ndarray
    f_c: np.ndarray
    f_m: np.ndarray
    pE: np.ndarray
    JE: np.ndarray
    vE: np.ndarray
    JP: np.ndarray
    tau_del: np.ndarray
    f_range: np.ndarray


@kernel
def new_work(plant, sense, step):
    """The :class:`Work` of a run at its start: the plant at ``step.xi0, step.dxi0``, nothing carried."""
    n_rot = plant.A_c.shape[1] // 2
    ny = 16 + n_states(plant.limits, n_rot)
    y = np.zeros(ny)
    for i in range(8):
        y[P[i]] = step.xi0[i]
        y[8 + P[i]] = step.dxi0[i]
    flags = np.zeros(N_FLAGS, dtype=np.int64)
    flags[FLAG_SHARED_BEFORE] = (not sense.on) and np.all(plant.par == plant.ctrl_par)
    flags[FLAG_SHARED_AFTER] = (not sense.on) and np.all(plant.par_carrying == plant.ctrl_par)
    flags[FLAG_SHARED_TERMS] = flags[FLAG_SHARED_BEFORE]
    z8, zn = np.zeros(8), np.zeros(n_rot)
    return Work(y, plant.par.copy(), flags, np.zeros((sense.delay + 1, 16)), z8.copy(), zn.copy(), zn.copy(),
                np.zeros(2), np.zeros(6), z8.copy(), z8.copy(), z8.copy(), z8.copy(), z8.copy(), z8.copy(), z8.copy(),
                z8.copy(), z8.copy(), np.zeros((8, 8)), z8.copy(), z8.copy(), z8.copy(), np.zeros(6), np.zeros(2),
                zn.copy(), zn.copy(), zn.copy(), zn.copy(), zn.copy(), zn.copy(), np.zeros(2 * n_rot), np.zeros(3),
                np.zeros(6), np.zeros(6), np.zeros(6), z8.copy(), zn.copy(), zn.copy(), np.zeros(2), np.zeros(6),
                np.zeros((8, 8)), z8.copy(), np.zeros((8, 3)), np.zeros((5, 5)), np.zeros((8, 8)), z8.copy(),
                np.zeros((8, 3)), z8.copy(), z8.copy(), np.zeros(3), z8.copy(), z8.copy(), z8.copy(),
                np.zeros((step.tableau.c.shape[0], ny)), np.zeros(ny), np.zeros((sense.delay + 1, 3)), np.zeros(3),
                np.zeros(3), np.zeros(3), np.zeros((3, 8)), np.zeros(3), np.zeros((3, 8)), np.zeros(2),
                np.array([np.inf, 0.0]))
