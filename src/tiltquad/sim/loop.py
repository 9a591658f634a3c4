"""The closed loop: a digital controller at ``T_s`` with zero-order hold, the plant integrated between samples.

At each sample ``t_k = k T_s`` the loop reads the state, asks the controller
for ``F_QM``, maps it to the body wrench and joint torques, allocates the
wrench to rotor speeds and tilts, logs everything, and then integrates the
plant over ``[t_k, t_k+1]`` with those actuator commands held. The plant is
driven by the actuators, not by ``F_QM``: it rebuilds the wrench from
``(w, alpha)`` and maps it with its own state at every integrator stage.

:func:`simulate` chooses the run's path and packs it: the compiled loop (:mod:`tiltquad.sim.compiled`)
for a compiled controller, the stepped path (:mod:`tiltquad.sim.stepped`) for one in Python, else the
Python loop (:mod:`tiltquad.sim.python`); :mod:`tiltquad.sim.slices` runs the compiled code and says how
the run ended.
"""

from typing import NamedTuple

import numpy as np

from ..actuation import Actuation
from ..actuation.bridge import allocation_pack
from ..control import CompiledController
from ..model.dynamics import Dynamics
from ..core.errors import RunInterrupted
from ..core.interrupts import redeliver
from ..model.reference import ReferenceTable
from ..model.sensing import Sensor
from ..core.status import Status
from ..wind import WindModel
from ..wind.bridge import wind_pack
from .integrators import get_tableau
from .plant import Plant
from .python import python_loop
from .slices import run_compiled, run_stepped
from .result import SIGNALS, SimResult, check_fits, logs_of, new_log_table

#: The paths a run can take: 'compiled' (every piece compiled: the whole loop in Numba), 'stepped' (a
#: controller in Python, the rest compiled: the compiled loop with the law called between its samples,
#: :mod:`tiltquad.sim.stepped`), 'python' (anything: the loop step by step with Pinocchio), and 'auto',
#: the first of them the run's pieces allow.
BACKENDS = ("auto", "compiled", "stepped", "python")


#: What the compiled loop's logs hold before it writes them. It writes every row it keeps (rows past a
#: stop are cut off), each signal copied from its source in the table (sim/signals.py), so nothing:
#: filling 30 arrays of a 22.5 s run costs about a tenth of the run. The parity tests set NaN, so
#: that a signal the loop failed to write would show as missing.
COMPILED_LOG_FILL = None


def simulate(plant, controller, reference, *, xi0, dxi0=None, duration, sample_time, integrator="rk4",
             substeps=1, rng=None, progress=None, meta=None, backend="auto", allocator=None, sensor=None,
             force_control=None):
    """Run the closed loop and return a :class:`~tiltquad.sim.result.SimResult`.

    Parameters
    ----------
    plant : Plant
    controller : tiltquad.control.Controller
    reference : tiltquad.model.reference.JointReference or ReferenceTable
        A reference, or one already tabulated on this run's sample grid.
    xi0, dxi0 : array_like, shape (8,)
        Initial coordinates (m, rad) and rates (m/s, rad/s; default 0).
    duration : float
        Simulated time (s), > 0; samples at ``k T_s`` for ``k = 0 .. round(duration/T_s)``.
    sample_time : float
        Controller period T_s (s), > 0.
    integrator : str
        Fixed-step method for the plant: 'rk4' (default), 'rk2' or 'euler'.
    substeps : int
        Plant steps per sample (step ``T_s / substeps``), >= 1.
    rng : numpy.random.Generator, optional
        Spawns the wind's and the sensor's generators.
    progress : callable, optional
        ``progress(k, n)``: ``k`` of the run's ``n`` samples done, called as the run goes (every 1000
        samples on the Python path, about every 0.2 s of wall time on the compiled one).
    meta : dict, optional
        Stored in the result.
    backend : {'auto', 'compiled', 'stepped', 'python'}
        'compiled' runs the whole loop in compiled code: compiled controllers (the built-in ones
        and any :class:`~tiltquad.control.CompiledController`), the actuator models, the sensor and
        the payload; a wind or an allocator of your own in Python is called back from it
        (:mod:`tiltquad.core.bridge`). 'stepped' runs a controller in Python on the same compiled
        plant (inside a force loop, the law called back from the compiled loop). 'python' runs the loop step by step in Python with Pinocchio:
        anything, the oracle the tests hold the compiled plant to. 'auto' (default) takes the
        compiled path when it can, else the stepped one, else the Python one.
    sensor : tiltquad.model.sensing.Sensor, optional
        What the controller measures (default: the true state, at once).
    allocator : tiltquad.actuation.Allocator, optional
        The controller side's allocation (default: the pseudo-inverse of the
        controller's rotor model).
    force_control : tiltquad.control.force.ForceControl, optional
        A force loop around the controller (hybrid or admittance), fed by the force sensor at
        the tool (the plant's contact force, through ``sensor``'s delay and noise).

    Returns
    -------
    SimResult
        Status 'ok', or the reason the run stopped, with every sample logged up to then.
    """
    _check_types(plant, controller, reference, rng)
    setup = _setup(plant, controller, reference, xi0, dxi0, duration, sample_time, integrator, substeps, rng,
                   backend, allocator, sensor, force_control)
    table, xi, dxi, n_steps, tableau, substeps, allocation, path = setup
    n = n_steps + 1
    t = np.arange(n) * sample_time
    n_rotors = plant.actuation.rotors.count
    log_table = new_log_table(n, n_rotors, fill=COMPILED_LOG_FILL if path != "python" else np.nan)
    logs = logs_of(log_table, n_rotors)
    came = []  # signals the compiled loop held back, raised again once its result is built
    if path == "compiled":
        status, message, done, came = run_compiled(plant, compiled_inputs(plant, controller, setup, sample_time, sensor,
                                                                 force_control=force_control), log_table, progress)
        log = logs._asdict()
    elif path == "stepped" and force_control is not None:  # the force loop's shaping and push run in the
        # compiled sample around the law: the law is called back from there (sim.stepped.bridged_pack)
        from .stepped import bridged_pack

        pack, record = bridged_pack(controller, table, sample_time)
        packed = compiled_inputs(plant, controller, setup, sample_time, sensor, force_control=force_control,
                                 controller_pack=pack)
        packed = packed._replace(bridged=packed.bridged + (record,))
        status, message, done, came = run_compiled(plant, packed, log_table, progress)
        log = logs._asdict()
    elif path == "stepped":
        from .stepped import held_pack

        packed = compiled_inputs(plant, controller, setup, sample_time, sensor,
                                 controller_pack=held_pack(controller.every))
        status, message, done = run_stepped(plant, controller, packed, table, log_table, progress)
        log = logs._asdict()
    else:
        log = logs._asdict()
        log["t"] = t
        status, message, done = python_loop(plant, controller, allocation, table, xi, dxi, n_steps, sample_time,
                                            tableau, substeps, log, progress, sensor,
                                            _controller_actuation(plant, controller), force_control)
    log["t"] = t
    signals = {name: log[name][:done] for name in SIGNALS}
    meta = dict(meta or {})
    meta.update(integrator=integrator, substeps=substeps, sample_time=sample_time, duration=duration, backend=path)
    result = SimResult(status, message, signals, meta)
    try:  # a signal the compiled loop held goes to the handler that was there (a campaign's notes it)
        redeliver(came)
    except KeyboardInterrupt:
        raise RunInterrupted(result) from None
    if status == Status.INTERRUPTED:
        raise RunInterrupted(result)
    return result


def _check_types(plant, controller, reference, rng):
    """A TypeError naming the argument and what it got, before any work (an AttributeError from deep
    inside said neither)."""
    from ..control import Controller
    from ..model.reference import JointReference

    for name, value, kinds, want in (
            ("plant", plant, (Plant,), "a tiltquad.sim.Plant"),
            ("controller", controller, (Controller,), "a tiltquad.control.Controller (e.g. BacksteppingController)"),
            ("reference", reference, (JointReference, ReferenceTable), "a tiltquad.model.reference.JointReference or "
                                                                       "ReferenceTable"),
            ("rng", rng, (np.random.Generator, type(None)), "a numpy.random.Generator or None")):
        if not isinstance(value, kinds):
            raise TypeError(f"{name}: need {want}, got {type(value).__name__}")


class Setup(NamedTuple):
    """A run checked and ready: the reference table on its grid, the initial state (8,) + (8,), the
    samples after the first, the tableau, the substeps, the controller side's allocation and the path
    it takes (one of :data:`BACKENDS` but 'auto')."""

    table: ReferenceTable
    xi: np.ndarray
    dxi: np.ndarray
    n_steps: int
    tableau: tuple
    substeps: int
    allocation: object
    path: str


def _setup(plant, controller, reference, xi0, dxi0, duration, sample_time, integrator, substeps, rng, backend,
           allocator, sensor, force_control=None):
    """Check a run's inputs (ValueError naming the argument), tabulate its reference, reset its pieces
    (spawning their generators from ``rng``) and choose its path: :func:`simulate`'s first half."""
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise ValueError(f"sample_time: must be > 0, got {sample_time}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: must be > 0, got {duration}")
    if int(substeps) != substeps or int(substeps) < 1:
        raise ValueError(f"integrator.substeps: must be a whole number >= 1, got {substeps}")
    if backend not in BACKENDS:
        raise ValueError(f"backend: must be one of {', '.join(map(repr, BACKENDS))}, got {backend!r}")
    from ..control.base import Output

    if controller.output == Output.ACTUATORS and force_control is not None:
        raise ValueError("force_control: a controller that commands the actuators directly (output 'actuators') "
                         "leaves no F_QM for a force loop to add its push to; run it without one")
    tableau = get_tableau(integrator)
    substeps = int(substeps)
    n_steps = int(round(duration / sample_time))
    if abs(n_steps * sample_time - duration) > 1e-9 * max(duration, sample_time):  # (a scenario file is refused so)
        raise ValueError(f"duration: {duration:g} s is not a whole number of {sample_time:g} s samples (the run "
                         f"would last {n_steps * sample_time:g} s)")
    n = n_steps + 1
    check_fits(n, plant.actuation.rotors.count, sample_time)
    xi = _state_vector(xi0, "xi0")
    dxi = np.zeros(8) if dxi0 is None else _state_vector(dxi0, "dxi0")
    t = np.arange(n) * sample_time
    table = reference if isinstance(reference, ReferenceTable) else reference.tabulate(t, xi)
    table.check(n)
    if len(table.t) < n or not np.allclose(table.t[:n], t):
        raise ValueError("reference: table is not on this run's sample grid")
    plant.reset()
    wind_rng, sensor_rng = (None, None) if rng is None else rng.spawn(2)
    plant.wind.reset(wind_rng)
    if sensor is not None:
        sensor.reset(sensor_rng)
    controller.reset(sample_time)
    if force_control is not None:
        force_control.reset()
    allocation = _allocation_of(plant, controller) if allocator is None else allocator
    can_compile = compiled_path_available(plant, controller, allocation, sensor)
    can_step = stepped_path_available(plant, controller, allocation, sensor, force_control)
    if backend == "auto":
        path = "compiled" if can_compile else "stepped" if can_step else "python"
    else:
        path = backend
    if path == "compiled" and not can_compile:
        raise ValueError("backend: the compiled path runs compiled controllers (the built-in ones, or a "
                         "CompiledController of your own) with the built-in plant and sensor; use backend='stepped' "
                         "or 'python'")
    if path == "stepped" and not can_step:
        raise ValueError("backend: the stepped path runs a controller in Python on the compiled plant: the "
                         "built-in plant and sensor, the controller's model a tiltquad.model.dynamics.Dynamics; "
                         "use backend='python'")
    return Setup(table, xi, dxi, n_steps, tableau, substeps, allocation, path)


def prepare_compiled(plant, controller, reference, *, xi0, dxi0=None, duration, sample_time, integrator="rk4",
                     substeps=1, rng=None, allocator=None, sensor=None, tool_reference=None, force_control=None):
    """The records the compiled loop runs (a :class:`~tiltquad.sim.compiled.CompiledRun`), for the
    arguments of :func:`simulate` on its compiled path: what steps a run from outside
    (:func:`~tiltquad.sim.compiled.run_samples`). ValueError if a piece is not compiled.

    ``tool_reference`` (N, 6): the reference's tool coordinates by the plant's kinematics, when a
    caller already has them from an earlier run of the same reference and plant (else computed)."""
    setup = _setup(plant, controller, reference, xi0, dxi0, duration, sample_time, integrator, substeps, rng,
                   "compiled", allocator, sensor, force_control)
    return compiled_inputs(plant, controller, setup, sample_time, sensor, tool_reference, force_control)


def _state_vector(value, name):
    """``value`` as 8 finite real floats, or ValueError naming ``name``."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name}: must be real numbers, got dtype {arr.dtype}")
    arr = np.array(arr, dtype=float)
    if arr.shape != (8,):
        raise ValueError(f"{name}: need 8 values (x, y, z, phi, theta, psi, q1, q2), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: values must be finite, got {arr}")
    return arr


def compiled_path_available(plant, controller, allocation=None, sensor=None):
    """Whether this run can take the compiled loop.

    Every piece must be compiled and used as compiled: a subclass that overrides the Python
    method the compiled loop replaces (a plant's dynamics, a controller's ``compute``, a wind's
    ``force``, an allocation's ``allocate``, a sensor's ``measure``) keeps the run in Python.
    """
    if type(plant) is not Plant or type(getattr(controller, "model", None)) is not Dynamics:
        return False
    if not isinstance(controller, CompiledController) or type(controller).compute is not CompiledController.compute:
        return False
    from ..control import Controller
    from ..control.base import Output

    if type(controller).update is not Controller.update or controller.output != Output.FORCE:
        return False  # (Python code of its own, or an output the compiled law cannot give: the stepped path)
    return _compiled_plant(plant, allocation, sensor)


def stepped_path_available(plant, controller, allocation=None, sensor=None, force_control=None):
    """Whether this run can take the stepped path: the controller in Python (any
    :class:`~tiltquad.control.Controller` on a :class:`~tiltquad.model.dynamics.Dynamics` model) and every
    other piece as :func:`compiled_path_available` asks. Inside a force loop (whose reference shaping and
    push run in the compiled sample around the law) the law is called back from the compiled loop."""
    if type(plant) is not Plant or type(getattr(controller, "model", None)) is not Dynamics:
        return False
    return _compiled_plant(plant, allocation, sensor)


def _compiled_plant(plant, allocation, sensor):
    """Whether the plant's side can run compiled: the built-in sensor (or none). A wind or an allocation
    in Python runs inside the compiled loop through a bridge (:mod:`tiltquad.core.bridge`), called back
    where the loop calls a compiled one."""
    if not isinstance(plant.wind, WindModel):
        return False
    if allocation is not None and not callable(getattr(allocation, "allocate", None)):
        return False
    return sensor is None or type(sensor) is Sensor


def _controller_actuation(plant, controller):
    """The rotor model the controller side knows: its own robot's, else the plant's.

    Under model mismatch the controller only knows its nominal K_f, K_d and geometry, so its
    allocation and what it takes as achieved use them, while the plant turns the commands into
    its true wrench.
    """
    robot = getattr(getattr(controller, "model", None), "robot", None)
    if robot is None or robot.rotors == plant.robot.rotors:
        return plant.actuation
    if robot.rotors.count != plant.robot.rotors.count:
        raise ValueError("plant: the plant and the controller's model must have the same number of rotors")
    return Actuation(robot.rotors)


def _allocation_of(plant, controller):
    """The default allocation: the pseudo-inverse of the controller's rotor model."""
    from ..actuation import PseudoInverse

    return PseudoInverse(_controller_actuation(plant, controller))


def compiled_inputs(plant, controller, setup, sample_time, sensor, tool_reference=None, force_control=None,
                    controller_pack=None):
    """Pack a run's pieces for the compiled loop (arrays checked): a :class:`~tiltquad.sim.compiled.CompiledRun`;
    ``controller_pack``: the controller's pack (default ``controller.pack()``; a stepped run's law is called outside)."""
    from ..control.force import ForceControl
    from ..model.chain.manipulator import pack_params
    from ..model.chain.model import pack
    from ..model.robot import with_payload
    from . import compiled as loop

    table, xi, dxi, n_steps, tableau, substeps, allocation, _ = setup
    sensor = None if sensor is None or sensor.ideal else sensor
    n = n_steps + 1
    par = pack_params(pack(plant.robot))
    if plant.payload is not None:
        carrying = pack_params(pack(with_payload(plant.robot, plant.payload.mass, plant.payload.inertia)))
        t_attach = float(plant.payload.t_attach)
    else:
        carrying, t_attach = par, np.inf
    n_rot = plant.actuation.rotors.count
    if getattr(allocation, "n", n_rot) != n_rot:
        raise ValueError(f"allocation: made for {allocation.n} rotors, the plant has {n_rot}")
    plant_pack = loop.PlantPack(par, carrying, t_attach, pack_params(pack(controller.model.robot)),
                                plant.actuation.A_c, _controller_actuation(plant, controller).A_c, plant.actuators.limits,
                                plant.rotor_positions, float(plant.z_ground), plant.surfaces)
    x1d = table.x1d
    if tool_reference is None:
        tool_reference = loop.reference_tool_coordinates(par, x1d, int(table.valid))
    ref = loop.ReferencePack(x1d, table.dx1d, table.ddx1d, tool_reference, int(table.valid))
    if sensor is None:
        sense = loop.SensorPack(False, 0, np.zeros((1, 8)), np.zeros((1, 8)), np.zeros((1, 3)))
    else:
        noise_xi, noise_dxi = sensor.noise(n)
        sense = loop.SensorPack(True, int(sensor.delay), noise_xi, noise_dxi, sensor.force_noise(n))
    step = loop.StepPack(xi, dxi, int(n_steps), float(sample_time), int(substeps), tableau)
    force = (ForceControl() if force_control is None else force_control).pack()
    wind, wind_bridged = wind_pack(plant.wind, n_steps * sample_time)
    alloc, alloc_bridged = allocation_pack(allocation)
    bridged = tuple(b for b in (wind_bridged, alloc_bridged) if b is not None)
    return loop.CompiledRun(loop.Run(plant_pack, controller.pack() if controller_pack is None else controller_pack,
                                     wind, alloc, ref, sense, step, force), table.message, bridged)
