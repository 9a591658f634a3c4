"""The closed loop step by step in Python: any controller, wind or allocator, Pinocchio's dynamics.

It calls, per sample and per stage, the same kernels as the compiled loop
(:mod:`tiltquad.sim.compiled`), through the classes that wrap them: what differs between the
two paths is only who composes the kernels and whose rigid-body dynamics (Pinocchio here).
"""

import math

import numpy as np

from ..control.base import ActuatorCommand, ControlInput, ControlOutput, Output
from ..model.dynamics import body_wrench, generalized_force
from ..core.bridge import raised
from ..core.errors import interrupted
from ..core.kernel import LAW_RAISED
from ..core.status import STAGE_INSET, Status, Stop, stop_message
from .checks import carrying_at, state_stop
from .integrators import rk_step
from .result import LOG_NAMES


def control_failure(law_code, f_qm):
    """Why a controller failed, in words: the non-zero code its law returned, else its F_QM (8,) that
    was not finite."""
    if law_code != 0:
        return f"its law returned code {law_code} (a law returns 0 when it succeeds)"
    return f"its F_QM is not finite ({np.array2string(np.asarray(f_qm), precision=4)})"


def output_problem(out, direct, n_rot):
    """Why a controller's output cannot be used, in words ('' when it can): the record of its
    :class:`~tiltquad.control.base.Output` kind, with entries of the right shapes, all finite."""
    want = ActuatorCommand if direct else ControlOutput
    if not direct and type(out) is ControlOutput and _usable(out.f_qm, (8,)) and (out.s is None or _usable(out.s, (8,), False)):
        return ""  # (the common case, checked in a few microseconds: the stepped path's every sample)
    if not isinstance(out, want):
        return f"it returned {type(out).__name__}, where a law of output {'actuators' if direct else 'force'} " \
               f"returns {want.__name__}"
    fields = (("w", (n_rot,)), ("alpha", (n_rot,)), ("tau", (2,))) if direct else (("f_qm", (8,)),)
    for name, shape in fields + ((("s", (8,)),) if out.s is not None else ()):
        label = "F_QM" if name == "f_qm" else name
        value = np.asarray(getattr(out, name))
        if value.shape != shape:
            return f"its {label} has shape {value.shape}, not {shape}"
        if value.dtype.kind not in "biuf":
            return f"its {label} is not real numbers (dtype {value.dtype})"
        if name != "s" and not np.isfinite(value).all():
            return f"its {label} is not finite ({np.array2string(value, precision=4)})"
    return ""


def _usable(value, shape, finite=True):
    """Whether ``value`` is a float64 ndarray of ``shape`` (all finite with ``finite``): the fast yes of
    :func:`output_problem` (a sum is finite only when every entry is; an overflowing one goes the long way)."""
    return (type(value) is np.ndarray and value.dtype == np.float64 and value.shape == shape
            and (not finite or math.isfinite(value.sum())))


def call_law(controller, t, xi, dxi, ref, achieved, f_contact, table, direct, n_rot, contact=None):
    """The controller's update at one sample, vetted, for both loops that call a Python law: ``(out,
    stop, detail)``, ``stop`` None where ``out`` is usable, else the :class:`~tiltquad.core.status.Stop` and
    the reason in words. The law is handed copies of what it declares it reads (``controller.reads``)."""
    reads = controller.reads
    try:
        out = controller.update(ControlInput(
            t, xi.copy(), dxi.copy(), ref,
            achieved=None if achieved is None or "achieved" not in reads else achieved.copy(),
            f_contact=f_contact.copy() if "f_contact" in reads else None,
            preview=table if "preview" in reads else None,
            contact=contact.copy() if contact is not None and "contact" in reads else None))
    except Exception as exc:  # noqa: BLE001 - the run stops, its samples kept, the reason named
        return None, Stop.CONTROL_FAILED, law_raised(exc)
    if controller.code == LAW_RAISED:
        return None, Stop.LAW_RAISED, ""
    problem = control_failure(controller.code, None) if controller.code != 0 else output_problem(out, direct, n_rot)
    return out, (Stop.CONTROL_FAILED if problem else None), problem


def law_raised(exc):
    """Why a Python law failed, in words: the exception it raised and where (:func:`~tiltquad.core.bridge.raised`)."""
    return f"its law raised {raised(exc)}"


def _rhs(plant, w_cmd, alpha_cmd, held, tau):
    """Right-hand side of ``[xi, dxi, actuator states]`` with the commands held over a step."""
    acts = plant.actuators
    if acts.n_states == 0:
        return lambda t, y: plant.derivative(t, y, held, tau)

    def rhs(t, y):
        state = y[16:]
        w, alpha = acts.outputs(state, w_cmd, alpha_cmd)
        tau_d = acts.torque(state, tau) if acts.tj > 0 else tau
        body = plant.derivative(t, y[:16], plant.actuation.wrench(w, alpha), tau_d)
        return np.concatenate([body, acts.derivative(state, w_cmd, alpha_cmd, tau)])

    return rhs


def python_loop(plant, controller, allocation, table, xi, dxi, n_steps, sample_time, tableau, substeps, logs, progress,
                sensor=None, ctrl_actuation=None, force_control=None):
    """Fill the ``logs`` (a dict of arrays by signal name); returns ``(status, message, samples done)``.

    ``ctrl_actuation``: the controller's rotor model (what it can know the commands achieve;
    default: the plant's). ``force_control``: a :class:`~tiltquad.control.force.ForceControl` around
    the controller (None: none).
    """
    t = logs["t"]
    n = n_steps + 1
    status, message = Status.OK, f"completed {n_steps * sample_time:g} s ({n} samples)"
    h = sample_time / substeps
    y = np.concatenate([xi, dxi])
    acts = plant.actuators
    lagged = acts.n_states > 0
    reads_contact = "contact" in controller.reads
    every = controller.every
    direct = controller.output == Output.ACTUATORS
    n_rot = plant.actuation.rotors.count
    ctrl_actuation = plant.actuation if ctrl_actuation is None else ctrl_actuation
    w_l = alpha_l = achieved = None
    touchable = len(plant.surfaces) > 0
    f_range = [np.inf, 0.0]  # the contact force's least and largest magnitude since the last sample
    done = 0
    try:  # a Ctrl-C or SIGTERM keeps the samples logged before it (rows below `done` are whole)
        for k in range(n):
            xi, dxi = y[:8], y[8:16]
            code = state_stop(y)
            if code != Stop.NONE:
                status, message = stop_message(code, t[k], theta=float(xi[4]))
                break
            if k >= table.valid:
                status, message = stop_message(Stop.REFERENCE_ENDS, t[k], reference=table.message)
                break
            if plant.payload is not None and not plant.carrying and carrying_at(t[k], float(plant.payload.t_attach)):
                plant.attach_payload()
            if plant.ground is not None or len(plant.surfaces):
                contact = plant.contact_message(xi, dxi)
                if contact:
                    status, message = stop_message(Stop.CRASHED, t[k], detail=contact)
                    break
            ref = table.sample(k)
            xi_m, dxi_m = (xi.copy(), dxi.copy()) if sensor is None else sensor.measure(xi, dxi)
            f_c = plant.contact_force(xi, dxi)
            f_m = f_c.copy() if sensor is None else sensor.measure_force(f_c)
            if force_control is not None:
                ref = force_control.shape(sample_time, xi_m, dxi_m, f_m, ref)
            f_abs = float(np.linalg.norm(f_c))
            log_row = {"xi_meas": xi_m, "dxi_meas": dxi_m, "f_contact": f_c, "f_contact_meas": f_m,
                       "f_contact_range": (min(f_range[0], f_abs), max(f_range[1], f_abs))}
            f_range = [np.inf, 0.0]
            # the tool's Jacobian at the measured state (controller's model), once the force loop acts
            acting = force_control is not None and force_control.active
            J_E = controller.model.tool_jacobian(xi_m)[1] if acting else None
            contact = None
            if reads_contact:  # the contact the force loop balances (ControlInput.contact)
                contact = np.zeros(8) if J_E is None else force_control.balanced(f_m, J_E)
            updated = k % every == 0  # the law at its own period, its output held between
            if updated:
                out, stop, detail = call_law(controller, t[k], xi_m, dxi_m, ref, achieved, f_m, table, direct, n_rot,
                                             contact=contact)
                if stop is not None:
                    status, message = stop_message(stop, t[k], detail=detail)
                    break
            log_row["control_updated"] = float(updated)
            pushed = None  # what the force loop adds to the law's F_QM
            if k == 0:
                w_now = alpha_now = None
            else:
                w_now, alpha_now = acts.outputs(y[16:], w_l, alpha_l)
            if direct:
                f_qm, wrench = np.full(8, np.nan), np.full(6, np.nan)
                w, alpha, tau = (np.asarray(v, dtype=float) for v in (out.w, out.alpha, out.tau))
            else:
                f_qm = np.asarray(out.f_qm, dtype=float)
            if J_E is not None and not direct:
                f_law = f_qm.copy()
                lead = force_control.lead
                J_L = controller.model.tool_jacobian(xi_m + lead * dxi_m)[1] if lead > 0.0 else None
                f_qm = force_control.act(dxi_m, f_m, J_E, f_qm, J_lead=J_L)
                pushed = f_qm - f_law
            if not direct:
                wrench, tau = body_wrench(xi_m, f_qm)  # the controller maps F_QM with the attitude it measures
                w, alpha = allocation.allocate(wrench, w_now, alpha_now)
            w_l, alpha_l, tau_l = acts.limit(w, alpha, tau)
            sat = acts.saturated(w_l, alpha_l, tau, alpha_now)
            if lagged and k == 0:
                y = np.concatenate([y, acts.initial_state(w_l, alpha_l, tau_l)])
            w_d, alpha_d = acts.outputs(y[16:], w_l, alpha_l)
            tau_d = acts.torque(y[16:], tau_l) if lagged else tau_l
            # what the commands achieve (the controller's model, measured attitude; fed back at the next
            # sample) and what the actuators deliver now (the plant's rotors, true attitude)
            total = generalized_force(xi_m, ctrl_actuation.wrench(w_l, alpha_l), tau_l)
            # the law is given its own share: a force loop's push is not the law's to condition (a law that
            # takes the contact force is given the whole: its observer accounts for every known force)
            achieved = total if (pushed is None or reads_contact) else total - pushed
            delivered = generalized_force(xi, plant.actuation.wrench(w_d, alpha_d), tau_d)
            log_row.update(f_qm_achieved=total, f_qm_delivered=delivered, sat_w=sat[0], sat_alpha=sat[1], sat_tau=sat[2],
                           alloc_status=0 if direct else getattr(allocation, "status", 0))
            log_row.update(w_act=w_d, alpha_act=alpha_d, tau_act=tau_d, xi=xi, dxi=dxi, x1d=ref.x1d, dx1d=ref.dx1d,
                           ddx1d=ref.ddx1d, e1=ref.x1d - xi, f_qm=f_qm, f_q=wrench, tau=tau, w=w, alpha=alpha,
                           wind=plant.wind.force(t[k], xi, dxi), xi_e=plant.kinematics.tool_coordinates(xi),
                           xi_ed=plant.kinematics.tool_coordinates(table.x1d[k]))
            log_row["s"] = np.nan if out.s is None else out.s
            log_row["f_qm_push"] = 0.0 if pushed is None else pushed
            for name in LOG_NAMES:  # every signal of the table, by name (a KeyError: one not logged here)
                logs[name][k] = log_row[name]
            done = k + 1
            if k == n_steps:
                break
            held = None if lagged else plant.actuation.wrench(w_l, alpha_l)
            rhs = _rhs(plant, w_l, alpha_l, held, tau_l)
            for j in range(substeps):
                y = rk_step(rhs, t[k] + j * h, y, h, tableau, STAGE_INSET)
                if touchable and j < substeps - 1:  # a step inside the sample: the contact force there
                    f_abs = float(np.linalg.norm(plant.contact_force(y[:8], y[8:16])))
                    f_range = [min(f_range[0], f_abs), max(f_range[1], f_abs)]
            if progress is not None and k % 1000 == 0:
                progress(k, n)
    except KeyboardInterrupt:
        status, message = stop_message(Stop.INTERRUPTED, t[min(done, n - 1)])
    except SystemError as exc:  # the signal landed in a compiled kernel the loop called
        if not interrupted(exc):
            raise
        status, message = stop_message(Stop.INTERRUPTED, t[min(done, n - 1)])
    return status, message, done
