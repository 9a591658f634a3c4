"""The closed loop compiled whole (Numba): the same kernels as the Python loop, composed in one function.

Per sample, in the order of :func:`tiltquad.sim.python.python_loop`: the checks
(:mod:`tiltquad.sim.checks`), the payload switch, the measurement (:mod:`tiltquad.model.sensing`),
the controller's law through its function pointer (:mod:`tiltquad.control`), the body wrench
(:mod:`tiltquad.model.dynamics`), the allocation's law (:mod:`tiltquad.actuation.allocation`), the
actuator model (:mod:`tiltquad.actuation.actuators`), the logs, then the plant over the sample
with the commands held, one Runge-Kutta step over a Butcher tableau at a time
(:mod:`tiltquad.sim.integrators`) with the wind's law at every stage (:mod:`tiltquad.wind`).
The plant's dynamics are the structure-specialised kernels of :mod:`tiltquad.model.chain.manipulator`
(the one deliberate twin: Pinocchio, on the Python path, is their oracle).

The controller, wind and allocation laws are first-class functions of fixed signatures
(:mod:`tiltquad.core.kernel`), so this loop is compiled once, and cached, for every law.
Its inputs are named records nested in one (:mod:`tiltquad.sim.records`: :class:`Run` of
:class:`PlantPack` ...), checked before they get here.

What a run carries from one sample to the next is one record,
:class:`~tiltquad.sim.workspace.Work` (declared as a table and made by its factory,
:func:`~tiltquad.sim.workspace.new_work`), so the samples
(:func:`run_samples`) can be run a slice at a time (:func:`tiltquad.sim.loop.simulate` does, to
hand an interruption on between slices) or a few at a time, with the commands given in part or
whole from outside: the learning environments of :mod:`tiltquad.envs` step the same loop.
"""

import numpy as np

from ..actuation.actuators import delivered_into, delivered_torque_into, lag_derivative_into, limit_into, \
    saturation_into, start_states_into
from ..actuation.rotors import rotor_wrench_into
from ..model.contact import contact_force_into
from ..control.force import PARAMS as FORCE_PARAMS, STATE as FORCE_STATE, balanced_into, force_action_into, \
    force_reference_into
from ..model.dynamics import body_wrench_into, generalized_force_into
from ..model.chain.manipulator import (body_rotation, frames_into, solve_into, terms_at, terms_into, theta_axis, tool_into,
                               tool_jacobian_into, tool_point_into)
from ..core.kernel import LAW_RAISED, kernel
from ..core.rotations import body_rate_inverse, euler_matrix
from ..model.sensing import measure_force_into, measure_into
from ..core.status import STAGE_INSET, Stop
from .checks import carrying_at, ground_stop, state_stop, surface_stop
from .integrators import combine_into, stage_input_into, stage_time
# the records the loop reads and carries (re-exported: they are this loop's interface)
from .records import (ACTUATORS, CONTROLLER, FLAG_CARRYING, FLAG_SHARED_AFTER, FLAG_SHARED_TERMS,  # noqa: F401
                      RESIDUAL, WRENCH, P, CompiledRun, PlantPack, ReferencePack, Run, SensorPack, StepPack)
_REFERENCE_ENDS, _CONTROL_FAILED, _CRASHED = int(Stop.REFERENCE_ENDS), int(Stop.CONTROL_FAILED), int(Stop.CRASHED)
_LAW_RAISED = int(Stop.LAW_RAISED)


@kernel(inline=True)
def _rhs(par, A_c, lim, wind_law, wind_params, wind_data, surfaces, t, y, held, tau, w_cmd, a_cmd, w_del, a_del, fw,
         M, hb, fr, K, xi_p, dxi_p, wv, gen, F, acc, JE, kbuf, st, ready):
    """``kbuf[st] = d/dt`` of the chain-order state ``y = [q, qd, actuator states]`` with the commands held.

    With lagged actuators the wrench ``held`` is rebuilt from the delivered speeds and tilts at
    ``y``; ``ready``: ``M, hb, fr`` already hold M, h and the frames at this ``y``. The contact force
    of the ``surfaces`` at the tool tip enters as ``J_E^T f``. The rest are
    scratch arrays the loop allocates once, passed bare and indexed with offsets: no views, no
    records (each costs reference counting on this hot path).
    """
    lagged = lim.tm > 0 or lim.ts > 0
    if lagged:
        delivered_into(lim, y, 16, w_cmd, a_cmd, w_del, a_del)
        rotor_wrench_into(A_c, w_del, a_del, fw, held)
    if not ready:
        terms_at(par, y, 0, y, 8, M, hb, fr)
    if lim.tj > 0:  # the joints' delivered torques, from their lag states (wv is free until the wind)
        delivered_torque_into(lim, y, 16, w_cmd.shape[0], tau, wv)
        generalized_force_into(body_rotation(fr), theta_axis(fr), held, wv, gen)
    else:
        generalized_force_into(body_rotation(fr), theta_axis(fr), held, tau, gen)
    for i in range(8):
        xi_p[i] = y[P[i]]
        dxi_p[i] = y[8 + P[i]]
    wind_law(t, xi_p, dxi_p, wind_params, wind_data, wv)
    for j in range(3):
        F[j] = gen[j] + wv[j] - hb[j]
    for j in range(3, 8):
        F[j] = gen[P[j]] - hb[j]
    if surfaces.shape[0] > 0:  # the tip's position, velocity and force in xi_p, dxi_p, wv (free by now)
        tool_point_into(par, y, xi_p, JE, dxi_p)
        contact_force_into(surfaces, xi_p, dxi_p, wv)
        for j in range(8):
            F[j] += JE[0, j] * wv[0] + JE[1, j] * wv[1] + JE[2, j] * wv[2]
    solve_into(M, F, K, acc)
    for i in range(8):
        kbuf[st, i] = y[8 + i]
        kbuf[st, 8 + i] = acc[i]
    if lagged or lim.tj > 0:
        lag_derivative_into(lim, y, 16, w_cmd, a_cmd, tau, kbuf[st], 16)


@kernel(inline=True)
def _paper_jacobian_into(ctrl_par, P, xm, dxm, ahead, qm, pE, JE, out):
    """The tool tip's Jacobian ``out`` (3, 8), paper order, by the controller's model at the measured state
    ``xm`` moved ``ahead`` s along ``dxm`` (0: at it); ``qm``, ``pE``, ``JE`` its chain-order scratch."""
    for i in range(8):
        qm[P[i]] = xm[i] if ahead == 0.0 else xm[i] + ahead * dxm[i]
    tool_jacobian_into(ctrl_par, qm, 0, pE, JE)
    for i in range(3):
        for j in range(8):
            out[i, j] = JE[i, P[j]]


@kernel(nogil=True)  # run off the main thread, whose handlers then see a signal (sim.slices._off_main)
def run_samples(run, log, work, k_begin, k_end, sense_last, mode, command):
    """Samples ``k_begin .. k_end`` of ``run`` (a :class:`~tiltquad.sim.records.Run`) whose
    :class:`~tiltquad.sim.workspace.Work` is ``work``, logged into the log table ``log`` (rows, width)
    (:func:`~tiltquad.sim.result.log_columns`; row ``k`` modulo its length); returns ``(stop code,
    samples done)`` (:class:`~tiltquad.core.status.Stop`; done counts from 0).

    A sample ``k``: the checks, the payload switch, the plant's terms at ``y_k`` (reused by the
    ground check, the tool log and the first RK stage), the measurement; the controller on its own
    model at what it measures, the body wrench, the allocation, the actuator limits, what the
    commands achieve and deliver, the log's row ``k`` (modulo its length); then the plant over
    ``[t_k, t_k+1]`` with the commands held. Sample ``step.n_steps`` is not integrated past, and
    with ``sense_last`` sample ``k_end`` stops after its measurement (the next call begins there;
    measuring a sample twice changes nothing). ``mode`` (:data:`CONTROLLER` ...) says what
    ``command`` holds: nothing, F_QM to add or to use (8,), or ``[w (n), alpha (n), tau (2)]``. The
    force loop ``force`` (:class:`~tiltquad.control.force.ForcePack`) shapes the reference before
    the law and adds its push after it (in the modes that run the law).

    Every record is unpacked once, here: the loop body reads locals only. A sample is logged by
    copying ``work.log_row``, of which each signal's source array is a view (:mod:`tiltquad.sim.workspace`).
    """
    plant, ctrl, wind, alloc, ref, sense, step, force = (run.plant, run.ctrl, run.wind, run.alloc, run.ref, run.sense,
                                                         run.step, run.force)
    lim, A_c, t_attach, ctrl_par = plant.limits, plant.A_c, plant.t_attach, plant.ctrl_par
    ctrl_A_c, rotors, z_ground, par_carrying = plant.ctrl_A_c, plant.rotors, plant.z_ground, plant.par_carrying
    surfaces = plant.surfaces
    force_params, force_state = force.params, force.state
    force_on = force_params[0] != 0.0
    ctrl_law, ctrl_params, ctrl_state, reads_contact, every = (ctrl.law, ctrl.params, ctrl.state, ctrl.reads_contact,
                                                               ctrl.every)
    wind_law, wind_params, wind_data = wind.law, wind.params, wind.data
    alloc_law, alloc_params, alloc_data = alloc.law, alloc.params, alloc.data
    x1d, dx1d, ddx1d, xi_ed, valid = ref.x1d, ref.dx1d, ref.ddx1d, ref.xi_ed, ref.valid
    sensing, delay, noise_xi, noise_dxi, noise_f = sense.on, sense.delay, sense.noise_xi, sense.noise_dxi, sense.noise_f
    tab, Ts, n_steps, substeps = step.tableau, step.Ts, step.n_steps, step.substeps
    tab_a, tab_a_den, tab_b, tab_b_den, c_nodes = tab.a, tab.a_den, tab.b, tab.b_den, tab.c
    f_range, e1, r_tool, total, alloc_log, range_log = (work.f_range, work.e1, work.r_tool, work.total, work.alloc_log,
                                                        work.range_log)
    pushed, law_code, log_row, logged = work.pushed, work.law_code, work.log_row, work.logged
    f_law, s_law, updated, contact_in = work.f_law, work.s_law, work.updated, work.contact_in
    width = log_row.shape[0]
    y, par, flags, ring, achieved = work.y, work.par, work.flags, work.ring, work.achieved
    w_cmd, a_cmd, tau_cmd, held, tau_del = work.w_cmd, work.a_cmd, work.tau_cmd, work.held, work.tau_del
    xi, dxi, xm, dxm, qm, qdm = work.xi, work.dxi, work.xm, work.dxm, work.qm, work.qdm
    r_x, r_dx, r_ddx, Mp, hp, f_qm, s_log = work.r_x, work.r_dx, work.r_ddx, work.Mp, work.hp, work.f_qm, work.s_log
    wrench, tau, w, alpha, w_now, a_now = work.wrench, work.tau, work.w, work.alpha, work.w_now, work.a_now
    w_del, a_del, fw, wind_log, tool_log = work.w_del, work.a_del, work.fw, work.wind_log, work.tool_log
    wrench_ach, wrench_del, f_del = work.wrench_ach, work.wrench_del, work.f_del
    sat_w, sat_a, sat_t, contact = work.sat_w, work.sat_a, work.sat_t, work.contact
    M, hb, fr, K, cM, ch, cfr = work.M, work.hb, work.fr, work.K, work.cM, work.ch, work.cfr
    xi_p, dxi_p, wv, gen, F, acc, kbuf, tmp = (work.xi_p, work.dxi_p, work.wv, work.gen, work.F, work.acc, work.kbuf,
                                               work.tmp)
    fring, f_c, f_m, pE, JE, vE, JP, JL = work.fring, work.f_c, work.f_m, work.pE, work.JE, work.vE, work.JP, work.JL
    n_surf = surfaces.shape[0]
    n_rot = A_c.shape[1] // 2
    ny = y.shape[0]
    n_stages = c_nodes.shape[0]
    n_rows = log.shape[0]
    h = Ts / substeps
    done = k_begin
    for k in range(k_begin, k_end + 1):
        tk = k * Ts
        for i in range(8):
            xi[i] = y[P[i]]
            dxi[i] = y[8 + P[i]]
        code = state_stop(y)
        if code != 0:
            return code, done
        if k >= valid:
            return _REFERENCE_ENDS, done
        if flags[FLAG_CARRYING] == 0 and carrying_at(tk, t_attach):
            par[:] = par_carrying
            flags[FLAG_CARRYING], flags[FLAG_SHARED_TERMS] = 1, flags[FLAG_SHARED_AFTER]
        # --- the plant's frames, M and h at y_k: reused by the ground check, the tool log and the first RK stage ---
        terms_at(par, y, 0, y, 8, M, hb, fr)
        if ground_stop(par, y, fr, rotors, z_ground, n_surf == 0, contact) != 0:
            return _CRASHED, done
        # --- the contact force at the tool tip now (what the force sensor reads) ---
        if n_surf > 0:
            if surface_stop(y, fr, rotors, surfaces, contact) != 0:
                return _CRASHED, done
            tool_point_into(par, y, pE, JE, vE)
            contact_force_into(surfaces, pE, vE, f_c)
        else:
            f_c[0], f_c[1], f_c[2] = 0.0, 0.0, 0.0
        # --- the measurement ---
        if sensing:
            measure_into(ring, k, delay, xi, dxi, noise_xi, noise_dxi, k, xm, dxm)
            measure_force_into(fring, k, delay, f_c, noise_f, k, f_m)
        else:
            for i in range(8):
                xm[i], dxm[i] = xi[i], dxi[i]
            f_m[0], f_m[1], f_m[2] = f_c[0], f_c[1], f_c[2]
        if sense_last and k == k_end:
            break
        # --- controller, on its own model at what it measures (the plant's terms when they are equal) ---
        if flags[FLAG_SHARED_TERMS] != 0:
            for i in range(8):
                hp[i] = hb[P[i]]
                for j in range(8):
                    Mp[i, j] = M[P[i], P[j]]
        else:
            for i in range(8):
                qm[P[i]] = xm[i]
                qdm[P[i]] = dxm[i]
            terms_into(ctrl_par, qm, qdm, cM, ch, cfr)
            for i in range(8):
                hp[i] = ch[P[i]]
                for j in range(8):
                    Mp[i, j] = cM[P[i], P[j]]
        for i in range(8):
            r_x[i], r_dx[i], r_ddx[i] = x1d[k, i], dx1d[k, i], ddx1d[k, i]
            s_log[i] = np.nan
        failed = 0
        # a command from outside is new at the call's first sample and held at the others
        updated[0] = 1.0 if k == k_begin else 0.0
        for i in range(8):
            pushed[i] = 0.0
        if mode == CONTROLLER or mode == RESIDUAL:
            force_reference_into(force_params, force_state, Ts, xm, dxm, f_m, r_x, r_dx, r_ddx)
            latched = force_on and force_state[FORCE_STATE.latched] != 0.0
            if latched:  # the tool's Jacobian at the measured state, by the controller's model (force_action_into
                # and the contact input use it from the first contact on), and at the loop's lead state
                lead = force_params[FORCE_PARAMS.lead]
                if lead > 0.0:
                    _paper_jacobian_into(ctrl_par, P, xm, dxm, lead, qm, pE, JE, JL)
                _paper_jacobian_into(ctrl_par, P, xm, dxm, 0.0, qm, pE, JE, JP)  # (last: qm is the measured state)
                if lead <= 0.0:
                    JL[:, :] = JP
            if reads_contact != 0:  # the contact the force loop balances (ControlInput.contact)
                if latched:
                    balanced_into(force_params, force_state, f_m, JP, contact_in)
                else:
                    contact_in[:] = 0.0
            updated[0] = 1.0 if k % every == 0 else 0.0  # the law runs at its own period, its output held between
            if updated[0] != 0.0:
                for i in range(8):
                    s_law[i] = np.nan
                # (its Ts: the time between its updates, for its integrators and filters)
                failed = ctrl_law(tk, Ts * every, xm, dxm, r_x, r_dx, r_ddx, Mp, hp, achieved, contact_in, ctrl_params,
                                  ctrl_state, f_law, s_law)
                law_code[0] = failed  # (the stop's message names it)
                if failed == LAW_RAISED:
                    return _LAW_RAISED, done
            for i in range(8):
                f_qm[i], s_log[i] = f_law[i], s_law[i]
            if latched:
                for i in range(8):
                    pushed[i] = f_qm[i]
                force_action_into(force_params, force_state, dxm, f_m, JP, JL, f_qm)
                for i in range(8):
                    pushed[i] = f_qm[i] - pushed[i]
            if mode == RESIDUAL:
                for i in range(8):
                    f_qm[i] += command[i]
        elif mode == WRENCH:  # F_QM given (8,), then, where the command is longer, the law's own signal (8,)
            for i in range(8):
                f_qm[i] = command[i]
                if command.shape[0] >= 16:
                    s_log[i] = command[8 + i]
        if mode != ACTUATORS:
            for i in range(8):
                if not np.isfinite(f_qm[i]):
                    failed = 1
            if failed != 0:
                return _CONTROL_FAILED, done
            # --- body wrench (with the measured attitude), allocation, actuator limits ---
            body_wrench_into(euler_matrix(xm[3], xm[4], xm[5]), body_rate_inverse(xm[3], xm[4]), f_qm, wrench, tau)
        if k == 0:
            for i in range(n_rot):
                w_now[i], a_now[i] = np.nan, np.nan
        else:
            delivered_into(lim, y, 16, w_cmd, a_cmd, w_now, a_now)
        if mode != ACTUATORS:
            alloc_code = alloc_law(wrench, w_now, a_now, alloc_params, alloc_data, w, alpha)
        else:  # the commands given: no F_QM, no allocation (after them, where given, the law's own signal)
            alloc_code = 0
            for i in range(n_rot):
                w[i], alpha[i] = command[i], command[n_rot + i]
            tau[0], tau[1] = command[2 * n_rot], command[2 * n_rot + 1]
            if command.shape[0] >= 2 * n_rot + 10:
                for i in range(8):
                    s_log[i] = command[2 * n_rot + 2 + i]
            for i in range(8):
                f_qm[i] = np.nan
            for i in range(6):
                wrench[i] = np.nan
        limit_into(lim, w, alpha, tau, w_cmd, a_cmd, tau_cmd)
        saturation_into(lim, w_cmd, a_cmd, tau, a_now, sat_w, sat_a, sat_t)
        if k == 0:  # the lag states start at the first (limited) commands
            start_states_into(lim, w_cmd, a_cmd, tau_cmd, y, 16)
        delivered_into(lim, y, 16, w_cmd, a_cmd, w_del, a_del)
        delivered_torque_into(lim, y, 16, n_rot, tau_cmd, tau_del)
        # --- what the commands achieve (the controller's model, measured attitude; fed back at the
        # next sample) and what the actuators deliver now (the plant's rotors, true attitude) ---
        rotor_wrench_into(ctrl_A_c, w_cmd, a_cmd, fw, wrench_ach)
        generalized_force_into(euler_matrix(xm[3], xm[4], xm[5]), (-np.sin(xm[5]), np.cos(xm[5]), 0.0), wrench_ach,
                               tau_cmd, total)
        for i in range(8):  # a law that reads the contact is given the whole (ControlInput.contact)
            achieved[i] = total[i] if reads_contact != 0 else total[i] - pushed[i]
        rotor_wrench_into(A_c, w_del, a_del, fw, wrench_del)
        generalized_force_into(body_rotation(fr), theta_axis(fr), wrench_del, tau_del, f_del)
        # --- log: the sample's values not yet in Work, then the row every signal's source is a view of ---
        wind_law(tk, xi, dxi, wind_params, wind_data, wind_log)
        tool_into(par, fr, tool_log)
        for i in range(8):
            e1[i] = r_x[i] - xi[i]
        for i in range(6):
            r_tool[i] = xi_ed[k, i]
        alloc_log[0] = alloc_code
        f_abs = np.sqrt(f_c[0] * f_c[0] + f_c[1] * f_c[1] + f_c[2] * f_c[2])
        range_log[0], range_log[1] = min(f_range[0], f_abs), max(f_range[1], f_abs)
        f_range[0], f_range[1] = np.inf, 0.0
        row = k % n_rows
        for i in range(width):
            log[row, i] = log_row[i]
        done = k + 1
        logged[0] = done
        if k == n_steps:
            break
        # --- plant over [t_k, t_k+1] with the commands held: substeps of the tableau's method ---
        if not (lim.tm > 0 or lim.ts > 0):  # rotors and tilts not lagged: their wrench is held over the sample
            rotor_wrench_into(A_c, w_cmd, a_cmd, fw, held)
        for j in range(substeps):
            t0 = tk + j * h
            for st in range(n_stages):
                if st == 0:
                    for m in range(ny):
                        tmp[m] = y[m]
                else:
                    stage_input_into(tab_a, tab_a_den, st, y, kbuf, h, tmp)
                # (no expressions in this call's arguments, and at most 30 of them: Python packs more into a
                # tuple, which Numba cannot inline)
                ready = j == 0 and st == 0
                t_st = stage_time(t0, h, c_nodes[st], STAGE_INSET)
                _rhs(par, A_c, lim, wind_law, wind_params, wind_data, surfaces, t_st, tmp, held, tau_cmd, w_cmd, a_cmd,
                     w_del, a_del, fw, M, hb, fr, K, xi_p, dxi_p, wv, gen, F, acc, JE, kbuf, st, ready)
                if st == 0 and j > 0 and n_surf > 0:  # a step's start inside the sample: _rhs left the contact
                    # force at it in wv (the first stage is evaluated at the step's start itself)
                    f_abs = np.sqrt(wv[0] * wv[0] + wv[1] * wv[1] + wv[2] * wv[2])
                    f_range[0], f_range[1] = min(f_range[0], f_abs), max(f_range[1], f_abs)
            combine_into(tab_b, tab_b_den, y, kbuf, h)
    return 0, done


@kernel
def reference_tool_coordinates(par, x1d, valid):
    """Tool coordinates (N, 6) of the reference rows ``x1d`` (paper order) up to ``valid`` (NaN after)."""
    fr = np.zeros((8, 3))
    out = np.full((x1d.shape[0], 6), np.nan)
    q = np.zeros(8)
    for k in range(min(valid, x1d.shape[0])):
        for i in range(8):
            q[P[i]] = x1d[k, i]
        frames_into(par, q, fr)
        tool_into(par, fr, out[k])
    return out
