"""The compiled loop's inputs: :class:`PlantPack`, :class:`ReferencePack`, :class:`SensorPack`,
:class:`StepPack`, all of them and the laws' packs nested in one :class:`Run`; the modes that say
what drives the actuators; the names of ``Work.flags``. :mod:`tiltquad.sim.compiled` runs them,
:mod:`tiltquad.sim.loop` packs them; what a run carries from one sample to the next is
:mod:`tiltquad.sim.workspace`'s.
"""

from typing import NamedTuple

import numpy as np

from ..model.multibody import PIN_ORDER

#: Paper index of each chain position (and, the map being its own inverse, the reverse).
P = tuple(int(i) for i in PIN_ORDER)


class PlantPack(NamedTuple):
    """The plant and the controller's model as the loop reads them.

    Attributes
    ----------
    par, par_carrying : ndarray (78,)
        The plant's dynamics parameters (:func:`~tiltquad.model.chain.manipulator.pack_params`) before and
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
        The contact surfaces (:data:`~tiltquad.model.contact.SURFACE_COLUMNS`; none: no contact).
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


class Run(NamedTuple):
    """Every record the compiled loop reads, nested in one: what :func:`~tiltquad.sim.compiled.run_samples`
    and the environments' kernels take as their first argument (Numba passes nested named tuples as
    they are). ``ctrl``, ``wind``, ``alloc`` are the laws' packs (:mod:`tiltquad.core.kernel`), ``force`` a
    :class:`~tiltquad.control.force.ForcePack`."""

    plant: PlantPack
    ctrl: tuple
    wind: tuple
    alloc: tuple
    ref: ReferencePack
    sense: SensorPack
    step: StepPack
    force: tuple


class CompiledRun(NamedTuple):
    """A packed run: its :class:`Run`, the message of a reference that ends early (kept out of
    compiled code: a string), and the records of its parts in Python that the compiled loop calls back
    (:class:`~tiltquad.core.bridge.Bridged`: a wind, an allocation), held here while the run runs."""

    run: Run
    reference_message: str
    bridged: tuple = ()


#: What drives the actuators at a sample (:func:`run_samples`' ``mode``): the controller's law alone,
#: the law plus an added F_QM (N, N m; paper order), an F_QM given in place of the law (through the
#: allocation), or the actuator commands given directly (speeds rad/s, tilts rad, joint torques N m).
CONTROLLER, RESIDUAL, WRENCH, ACTUATORS = 0, 1, 2, 3


#: ``Work.flags`` by name: the payload is carried; the controller may reuse the plant's terms now; it
#: may before the pick-up; it may after it (measurement exact and model equal to the plant's parameters)
FLAG_CARRYING, FLAG_SHARED_TERMS, FLAG_SHARED_BEFORE, FLAG_SHARED_AFTER = 0, 1, 2, 3
N_FLAGS = 4
