"""The closed loop: a digital controller at ``T_s`` with zero-order hold, the plant integrated between samples.

At each sample ``t_k = k T_s`` the loop reads the state, asks the controller
for ``F_QM``, maps it to the body wrench and joint torques, allocates the
wrench to rotor speeds and tilts, logs everything, and then integrates the
plant over ``[t_k, t_k+1]`` with those actuator commands held. The plant is
driven by the actuators, not by ``F_QM``: it rebuilds the wrench from
``(w, alpha)`` and maps it with its own state at every integrator stage.
"""

import numpy as np

from ..actuation import Actuation, ActuatorModel
from ..dynamics import Dynamics, body_wrench, generalized_force
from ..kinematics import Kinematics
from ..reference import ReferenceTable
from ..wind import NoWind
from .integrators import get_stepper
from .result import STATUS_OK, SimResult

#: Stop when ``cos(theta)`` falls below this: the Z-Y-X Euler chart is |theta| < pi/2.
SINGULARITY_COS = 1e-6
#: Stop when any coordinate or rate exceeds this magnitude.
DIVERGENCE_LIMIT = 1e6


class Plant:
    """The simulated robot: rigid-body dynamics driven by rotors, tilts and joint torques.

    Parameters
    ----------
    robot : tiltquad.robot.Robot
    wind : tiltquad.wind.WindModel, optional
        External force on the translational coordinates (default: none).
    payload : object with ``mass``, ``inertia``, ``t_attach``, optional
        A payload fixed at the tool from the first sample at or after ``t_attach`` (s).
    """

    def __init__(self, robot, wind=None, payload=None):
        self.robot = robot
        self.payload = payload
        self.carrying = False
        self.dynamics = Dynamics(robot)
        self.actuation = Actuation(robot.rotors)
        self.actuators = ActuatorModel(robot.actuators, robot.rotors.count)
        self.kinematics = Kinematics(robot)
        self.wind = wind if wind is not None else NoWind()

    def reset(self):
        """Back to the state before a run: no payload carried."""
        if self.carrying:
            self.dynamics = Dynamics(self.robot)
        self.carrying = False

    def attach_payload(self):
        """Fix ``payload`` (mass, inertia) at the tool: the dynamics change, the tool frame does not."""
        from ..robot import with_payload

        self.dynamics = Dynamics(with_payload(self.robot, self.payload.mass, self.payload.inertia))
        self.carrying = True

    def derivative(self, t, y, wrench_B, tau):
        """``d/dt [xi, dxi]`` (16,) with the body wrench ``wrench_B`` (6,) and joint torques ``tau`` (2,) held."""
        xi, dxi = y[:8], y[8:]
        force = generalized_force(xi, wrench_B, tau)
        force[0:3] += self.wind.force(t, xi, dxi)
        return np.concatenate([dxi, self.dynamics.forward(xi, dxi, force)])


#: Stage times are kept this fraction of a step inside the step (see :func:`_held_rhs`).
STAGE_INSET = 1e-9


def _held_rhs(plant, held, tau, start, h):
    """Plant right-hand side over the step ``[start, start + h]`` with the inputs held.

    Stage times are kept ``STAGE_INSET * h`` inside the step, so a wind that
    switches at a sample time (the paper's stops at 12.5 s) is seen from
    inside the step at both ends, whatever the rounding of ``start + h``.
    For a smooth wind the shift is negligible (1e-12 s at a 1 ms step).
    """
    inside = _stage_window(start, h)

    def rhs(t, y):
        return plant.derivative(inside(t), y, held, tau)

    return rhs


def _stage_window(start, h):
    """Clamp a stage time into ``[start, start + h]`` shrunk by ``STAGE_INSET * h`` at both ends."""
    lo, hi = start + STAGE_INSET * h, start + (1.0 - STAGE_INSET) * h
    return lambda t: min(max(t, lo), hi)


class Sensor:
    """The controller's measurement: ``delay`` samples old, with Gaussian noise (seeded).

    Parameters
    ----------
    noise_xi, noise_dxi : float or array_like (8,)
        Standard deviations (m, rad; m/s, rad/s), >= 0.
    delay : int
        Samples of delay, >= 0 (before enough samples exist, the first state is repeated).
    """

    def __init__(self, noise_xi=0.0, noise_dxi=0.0, delay=0):
        self.noise_xi = np.broadcast_to(np.asarray(noise_xi, float), (8,)).copy()
        self.noise_dxi = np.broadcast_to(np.asarray(noise_dxi, float), (8,)).copy()
        if np.any(self.noise_xi < 0) or np.any(self.noise_dxi < 0):
            raise ValueError("sensing: noise standard deviations must be >= 0")
        self.delay = int(delay)
        if self.delay < 0:
            raise ValueError(f"sensing.delay: must be >= 0, got {delay}")
        self.rng = None
        self.history = []

    @property
    def ideal(self):
        return self.delay == 0 and not np.any(self.noise_xi) and not np.any(self.noise_dxi)

    def reset(self, rng=None):
        self.rng = np.random.default_rng() if rng is None else rng
        self.history = []

    def measure(self, xi, dxi):
        """``(xi_m, dxi_m)`` (8,) for the true state at this sample (call once per sample, in order)."""
        self.history.append((np.array(xi), np.array(dxi)))
        if len(self.history) > self.delay + 1:
            self.history.pop(0)
        xi_d, dxi_d = self.history[0]
        return (xi_d + self.noise_xi * self.rng.standard_normal(8),
                dxi_d + self.noise_dxi * self.rng.standard_normal(8))


def _lagged_rhs(plant, w_cmd, alpha_cmd, tau, start, h):
    """Right-hand side of ``[xi, dxi, actuator states]`` over one step with the commands held."""
    inside = _stage_window(start, h)
    acts = plant.actuators

    def rhs(t, y):
        state = y[16:]
        w, alpha = acts.outputs(state, w_cmd, alpha_cmd)
        body = plant.derivative(inside(t), y[:16], plant.actuation.wrench(w, alpha), tau)
        return np.concatenate([body, acts.derivative(state, w_cmd, alpha_cmd)])

    return rhs


def _state_problem(xi, dxi):
    if not (np.all(np.isfinite(xi)) and np.all(np.isfinite(dxi))):
        return "diverged", "state is not finite (NaN or inf)"
    if np.max(np.abs(xi)) > DIVERGENCE_LIMIT or np.max(np.abs(dxi)) > DIVERGENCE_LIMIT:
        return "diverged", f"state magnitude exceeds {DIVERGENCE_LIMIT:g}"
    if np.cos(xi[4]) < SINGULARITY_COS:
        return "singularity", f"pitch theta = {xi[4]:.6f} rad reached the Euler singularity +-pi/2"
    return None


def simulate(plant, controller, reference, *, xi0, dxi0=None, duration, sample_time, integrator="rk4",
             substeps=1, rng=None, progress=None, meta=None, backend="auto", allocator=None, sensor=None):
    """Run the closed loop and return a :class:`~tiltquad.sim.result.SimResult`.

    Parameters
    ----------
    plant : Plant
    controller : tiltquad.control.Controller
    reference : tiltquad.reference.JointReference or ReferenceTable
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
        Passed to the wind model's ``reset``.
    progress : callable, optional
        ``progress(k, n)`` called every 1000 samples (Python backend only).
    meta : dict, optional
        Stored in the result.
    backend : {'auto', 'compiled', 'python'}
        'compiled' runs the whole loop in compiled code (Numba): the built-in
        controllers (BC, BSTSMC, SMC), winds, actuator models, sensor and payload,
        with the pseudo-inverse allocation. 'python' runs the loop step by step in
        Python with Pinocchio: anything (a controller, wind or allocator of your
        own, the constrained allocation). 'auto' (default) takes the compiled path
        when it can.
    sensor : Sensor, optional
        What the controller measures (default: the true state, at once).
    allocator : object with ``allocate(wrench) -> (w, alpha)``, optional
        The controller side's allocation (default: the pseudo-inverse of the
        controller's rotor model), e.g. a :class:`~tiltquad.actuation.ConstrainedAllocator`.

    Returns
    -------
    SimResult
        Status 'ok', or the reason the run stopped, with every sample logged up to then.
    """
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise ValueError(f"sample_time: must be > 0, got {sample_time}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration: must be > 0, got {duration}")
    if int(substeps) < 1:
        raise ValueError(f"integrator.substeps: must be >= 1, got {substeps}")
    if backend not in ("auto", "compiled", "python"):
        raise ValueError(f"backend: must be 'auto', 'compiled' or 'python', got {backend!r}")
    get_stepper(integrator)
    substeps = int(substeps)
    n_steps = int(round(duration / sample_time))
    n = n_steps + 1
    t = np.arange(n) * sample_time
    xi = np.array(xi0, dtype=float)
    dxi = np.zeros(8) if dxi0 is None else np.array(dxi0, dtype=float)
    if xi.shape != (8,) or dxi.shape != (8,):
        raise ValueError(f"initial state: xi and dxi need 8 values, got {xi.shape} and {dxi.shape}")

    table = reference if isinstance(reference, ReferenceTable) else reference.tabulate(t, xi)
    if len(table.t) < n or not np.allclose(table.t[:n], t):
        raise ValueError("reference: table is not on this run's sample grid")
    plant.reset()
    wind_rng, sensor_rng = (None, None) if rng is None else rng.spawn(2)
    plant.wind.reset(wind_rng)
    if sensor is not None:
        sensor.reset(sensor_rng)
    controller.reset(sample_time)
    allocation = _allocation_of(plant, controller) if allocator is None else allocator
    can_compile = compiled_path_available(plant, controller, allocation, sensor)
    compiled = can_compile if backend == "auto" else backend == "compiled"
    if compiled and not can_compile:
        raise ValueError("backend: the compiled path runs the built-in controllers (BC, BSTSMC, SMC), winds, "
                         "actuator models, sensor and payload with the pseudo-inverse allocation only; "
                         "use backend='python'")
    # The compiled loop writes every row it keeps (rows past a stop are cut off below), so it
    # skips the NaN fill: 22 MB for the paper's tracking run, about 5 ms.
    new = np.empty if compiled else (lambda shape: np.full(shape, np.nan))
    n_rotors = plant.actuation.rotors.count
    log = {"t": t, **{name: new((n, 8)) for name in ("xi", "dxi", "x1d", "dx1d", "ddx1d", "e1", "s", "f_qm")}}
    for name, width in (("f_q", 6), ("w", n_rotors), ("alpha", n_rotors), ("tau", 2), ("wind", 3), ("xi_e", 6),
                        ("xi_ed", 6), ("w_act", n_rotors), ("alpha_act", n_rotors), ("tau_act", 2), ("xi_meas", 8),
                        ("dxi_meas", 8)):
        log[name] = new((n, width))
    args = (plant, controller, allocation, table, xi, dxi, n_steps, sample_time, integrator, substeps, log)
    status, message, done = (_compiled_loop(*args, sensor if sensor is not None and not sensor.ideal else None)
                             if compiled else _python_loop(*args, progress, sensor))
    signals = {name: arr[:done] for name, arr in log.items()}
    meta = dict(meta or {})
    meta.update(integrator=integrator, substeps=substeps, sample_time=sample_time, duration=duration,
                backend="compiled" if compiled else "python")
    return SimResult(status, message, signals, meta)


def compiled_path_available(plant, controller, allocation=None, sensor=None):
    """Whether this run can take the compiled loop.

    Only the exact built-in classes qualify: a subclass may change what the compiled
    loop would hard-code (a plant's dynamics, a controller's law, a wind's force, a
    sensor's measurement). The compiled loop has the pseudo-inverse allocation only
    (the constrained one calls a solver at every sample).
    """
    from ..control import BacksteppingController, SlidingModeController, SuperTwistingController
    from ..fast.wind import compiled_wind

    if type(plant) is not Plant or type(controller) not in (BacksteppingController, SuperTwistingController,
                                                            SlidingModeController):
        return False
    if not compiled_wind(plant.wind) or type(controller.model) is not Dynamics:
        return False
    if allocation is not None and type(allocation) is not Actuation:
        return False
    if sensor is not None and type(sensor) is not Sensor:
        return False
    return True


def _allocation_of(plant, controller):
    """The rotor model the controller side allocates with: its own robot's, else the plant's.

    Under model mismatch the controller only knows its nominal K_f, K_d and geometry, so the
    allocation uses them, while the plant turns the commands into its true wrench.
    """
    robot = getattr(getattr(controller, "model", None), "robot", None)
    if robot is None or robot.rotors == plant.robot.rotors:
        return plant.actuation
    if robot.rotors.count != plant.robot.rotors.count:
        raise ValueError("plant: the plant and the controller's model must have the same number of rotors")
    return Actuation(robot.rotors)


def _compiled_loop(plant, controller, allocation, table, xi, dxi, n_steps, sample_time, integrator, substeps, log,
                   sensor):
    from ..fast import loop as fast_loop

    order = ("xi", "dxi", "x1d", "dx1d", "ddx1d", "e1", "s", "f_qm", "f_q", "w", "alpha", "tau", "wind", "xi_e",
             "xi_ed", "w_act", "alpha_act", "tau_act", "xi_meas", "dxi_meas")
    code, done, y = fast_loop.run(plant, controller, allocation, sensor, table, xi, dxi, n_steps, sample_time,
                                  substeps, integrator, tuple(log[name] for name in order))
    # Leave the plant as the Python loop would: carrying, if a sample at or past t_attach got as far
    # as the pick-up (the last such sample is the one that failed its control, or the last one logged).
    last = done if code == 5 else done - 1
    if plant.payload is not None and last >= 0 and last * sample_time >= plant.payload.t_attach - 1e-12:
        plant.attach_payload()
    t_stop = done * sample_time
    if code == 0:
        return STATUS_OK, f"completed {n_steps * sample_time:g} s ({done} samples)", done
    if code in (1, 2, 3):
        status, why = _state_problem(y[:8], y[8:16])
        return status, f"stopped at t = {t_stop:.4f} s: {why}", done
    if code == 4:
        return "unreachable_reference", f"stopped at t = {t_stop:.4f} s: {table.message}", done
    return "control_failed", f"stopped at t = {t_stop:.4f} s: controller returned a non-finite F_QM", done


def _python_loop(plant, controller, allocation, table, xi, dxi, n_steps, sample_time, integrator, substeps, log,
                 progress, sensor=None):
    step = get_stepper(integrator)
    t = log["t"]
    n = n_steps + 1
    status, message = STATUS_OK, f"completed {n_steps * sample_time:g} s ({n} samples)"
    h = sample_time / substeps
    y = np.concatenate([xi, dxi])
    acts = plant.actuators
    lagged = acts.n_states > 0
    done = 0
    for k in range(n):
        xi, dxi = y[:8], y[8:16]
        problem = _state_problem(xi, dxi)
        if problem is not None:
            status, why = problem
            message = f"stopped at t = {t[k]:.4f} s: {why}"
            break
        if k >= table.valid:
            status, message = "unreachable_reference", f"stopped at t = {t[k]:.4f} s: {table.message}"
            break
        if plant.payload is not None and not plant.carrying and t[k] >= plant.payload.t_attach - 1e-12:
            plant.attach_payload()
        ref = table.sample(k)
        xi_m, dxi_m = (xi.copy(), dxi.copy()) if sensor is None else sensor.measure(xi, dxi)
        log["xi_meas"][k], log["dxi_meas"][k] = xi_m, dxi_m
        out = controller.compute(t[k], xi_m.copy(), dxi_m.copy(), ref)
        f_qm = np.asarray(out.f_qm, dtype=float)
        if f_qm.shape != (8,) or not np.all(np.isfinite(f_qm)):
            status, message = "control_failed", f"stopped at t = {t[k]:.4f} s: controller returned {f_qm!r}"
            break
        wrench, tau = body_wrench(xi_m, f_qm)  # the controller maps F_QM with the attitude it measures
        w, alpha = allocation.allocate(wrench)
        w_l, alpha_l, tau_l = acts.limit(w, alpha, tau)
        if lagged and k == 0:
            y = np.concatenate([y, acts.initial_state(w_l, alpha_l)])
        w_d, alpha_d = acts.outputs(y[16:], w_l, alpha_l)
        log["w_act"][k], log["alpha_act"][k], log["tau_act"][k] = w_d, alpha_d, tau_l
        log["xi"][k], log["dxi"][k] = xi, dxi
        log["x1d"][k], log["dx1d"][k], log["ddx1d"][k] = ref
        log["e1"][k] = ref.x1d - xi
        if out.s is not None:
            log["s"][k] = out.s
        log["f_qm"][k], log["f_q"][k], log["tau"][k] = f_qm, wrench, tau
        log["w"][k], log["alpha"][k] = w, alpha
        log["wind"][k] = plant.wind.force(t[k], xi, dxi)
        log["xi_e"][k] = plant.kinematics.tool_coordinates(xi)
        log["xi_ed"][k] = plant.kinematics.tool_coordinates(ref.x1d)
        done = k + 1
        if k == n_steps:
            break
        if lagged:
            for j in range(substeps):
                y = step(_lagged_rhs(plant, w_l, alpha_l, tau_l, t[k] + j * h, h), t[k] + j * h, y, h)
        else:
            held = plant.actuation.wrench(w_l, alpha_l)
            for j in range(substeps):
                y = step(_held_rhs(plant, held, tau_l, t[k] + j * h, h), t[k] + j * h, y, h)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    return status, message, done
