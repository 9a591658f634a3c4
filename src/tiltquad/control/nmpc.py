"""Servo- and rotor-aware nonlinear MPC with a real-time iteration: the field's baseline, adapted to this robot.

After Li, Sugihara and Zhao, "Servo Integrated Nonlinear Model Predictive Control for Overactuated
Tiltable-Quadrotors" (IEEE RA-L 2024; jsk-ros-pkg/jsk_aerial_robot ``nmpc_tilt_mt``): the actuators'
lags are states of the model, the law commands the actuators themselves, and each update makes one
Gauss-Newton SQP step (a real-time iteration) warm-started from the last. What differs here, and why
(``docs/nmpc.md``):

- **The arm is in the model.** The state is ``[xi (8), dxi (8), alpha (n), s (n), tau (2)]``: the
  paper's coordinates and rates, the tilts the servos deliver, the squared rotor speeds ``s = w^2`` the
  motors deliver and the torques the joints deliver; the inputs ``[s_cmd (n), alpha_cmd (n), tau (2)]``. The arm's joints move the
  body's centre of mass and load it with their reactions; a vehicle-only model would see those as
  disturbance. Its dynamics ``M ddxi + h = F_QM`` use the controller's model's ``M`` and ``h`` at the
  measured state, frozen over the horizon (one solve's linearisation point, as the RTI linearises
  anyway); ``F_QM`` of the inputs is exact in the attitude: the body wrench ``A_c F_w(s, alpha)``
  mapped by the same kernels as the loop's (:func:`tiltquad.model.dynamics.generalized_force_into`, run on
  CasADi's symbols).
- **The lags are integrated exactly.** A lag ``tau`` (the tier's motor or servo time constant, the
  controller's robot's) moves its state as ``c + (x0 - c) exp(-t / tau)`` within a step, 0 lag
  included, so the model holds ideal and slow actuators alike; the servo's rate limit bounds
  ``|alpha_cmd - alpha| <= tau_s rate_max`` at each step's start. The motor lag acts on ``w`` in the
  plant and on ``w^2`` here: to first order the same.
- **One QP a period.** The Gauss-Newton QP of the horizon (a least-squares cost on the position,
  attitude, joints, velocities and on the inputs' distance from each step's feed-forward, the inputs the
  reference's own acceleration needs) is solved by OSQP (CasADi's ``conic``), with the sparsity fixed
  once. Its solve time is measured every update and logged.
- **Offset-free.** A generalized-force disturbance is estimated from the measured rates against the
  model's one-period prediction and enters the plan as part of ``h`` (``disturbance_gain``).

Deterministic by default: the law's output depends on its inputs alone, not on the wall time. With
``deadline = "period"`` a solve that takes longer than the period is not used (the plan's next input
is held instead, as a solve that fails); that run then depends on the machine, and says so in the
logged flags.

Logged as the law's own signal ``s`` (8,): ``[solve time (s), QP status (1 solved, 0 not), fallback
(1: the last command was held), late (1: past the period), cost, position error in the plan's last step
(m), the disturbance estimate's size on the position (N) and on the rest (N m)]``.
"""

import time
from typing import Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from ..actuation import Actuation, PseudoInverse
from ..model.dynamics import body_wrench
from ..core.butcher import TABLEAUS, step_expression
from ..core.numbers import PositiveReal
from .base import ActuatorCommand, Controller, LawConfig, Output

#: The index of each entry of the logged signal ``s``.
SIGNAL = ("solve_s", "solved", "fallback", "late", "cost", "end_error_m", "disturbance_N", "disturbance_Nm")


def _casadi():
    try:
        import casadi
    except ImportError:  # the extra is checked when the scenario is read; this is the API's own word
        raise ValueError("controller.kind: 'nmpc' needs CasADi: pip install 'tiltquad[nmpc]'") from None
    try:
        casadi.GlobalOptions.setNumpyMode(-1)  # numpy's functions on symbols give symbols, silently
    except AttributeError:
        pass
    return casadi


def _lagged(x0, cmd, tc, t):
    """A first-order lag of time constant ``tc`` (s; 0: none) from ``x0`` toward ``cmd`` after ``t`` s, exactly
    (numbers or CasADi symbols)."""
    return cmd if tc <= 0.0 else cmd + (x0 - cmd) * np.exp(-t / tc)


def _moved(x, v, a, t):
    """``(x + v t + a t^2 / 2, v + a t)`` (8, len(t)): a reference sample moved along its rate and acceleration."""
    t = np.asarray(t, dtype=float)[None, :]
    return x[:, None] + v[:, None] * t + 0.5 * a[:, None] * t**2, v[:, None] + a[:, None] * t


def generalized_force_expr(A_c, s_unit, xi, s, alpha, tau):
    """F_QM (8,) of rotor speeds squared ``s`` (n,) (in units of ``s_unit``, rad^2/s^2), tilts ``alpha`` (n,)
    (rad) and joint torques ``tau`` (2,) (N m) at the coordinates ``xi`` (8,), as CasADi symbols: the body
    wrench ``A_c F_w`` mapped by the loop's own kernels (:func:`tiltquad.core.rotations.euler_matrix`,
    :func:`tiltquad.model.dynamics.generalized_force_into`) run on symbols, one law on two scalar types."""
    ca = _casadi()
    from ..model.dynamics import generalized_force_into
    from ..core.rotations import euler_matrix

    fw = []
    for i in range(A_c.shape[1] // 2):
        fw += [s_unit * s[i] * ca.sin(alpha[i]), s_unit * s[i] * ca.cos(alpha[i])]
    wrench = ca.mtimes(ca.DM(A_c), ca.vertcat(*fw))
    out = [None] * 8
    R = euler_matrix.py_func(xi[3], xi[4], xi[5])
    generalized_force_into.py_func(R, (-ca.sin(xi[5]), ca.cos(xi[5]), 0.0), [wrench[i] for i in range(6)],
                                   [tau[0], tau[1]], out)
    return ca.vertcat(*out)


class NMPCController(Controller):
    """Nonlinear MPC on the arm-carrying tilt-rotor with its actuators' lags; commands the actuators.

    Parameters
    ----------
    model : tiltquad.model.dynamics.Dynamics
        The controller's model (its robot's rotors, limits and lags are the MPC's).
    **fields
        :class:`NMPCController.Config`'s fields.
    """

    output = Output.ACTUATORS
    reads = ("preview",)

    class Config(LawConfig):
        """Nonlinear MPC (Li et al. 2024, adapted): horizon, weights (1/m, 1/rad, ...), QP solver."""

        kind: Literal["nmpc"] = "nmpc"
        period: Optional[PositiveReal] = Field(0.01, description="s between solves (the command held between)")
        horizon: int = Field(20, ge=2, le=200, description="steps of the plan")
        step: float = Field(0.05, gt=0, description="s per step of the plan (horizon x step: its length)")
        w_position: float = Field(5.0, gt=0, description="cost weight of the position error (1/m)")
        w_attitude: float = Field(20.0, gt=0, description="of the attitude error (1/rad)")
        w_joints: float = Field(20.0, gt=0, description="of the joints' error (1/rad)")
        w_velocity: float = Field(4.0, gt=0, description="of the velocity and rates' errors (s/m, s/rad)")
        w_speed: float = Field(2.0, gt=0, description="of w^2's distance from hover, in units of hover's w^2")
        w_tilt: float = Field(3.0, gt=0, description="of the tilts' distance from hover (1/rad)")
        w_torque: float = Field(1.0, gt=0, description="of the joint torques' distance from hover (1/(N m))")
        terminal: float = Field(3.0, gt=0, description="the last step's state weights, times this")
        disturbance_gain: float = Field(0.1, ge=0, le=1, description="the disturbance estimate's gain per update "
                                                                       "(0: none; docs/nmpc.md)")
        deadline: Literal["off", "period"] = Field("off", description="'period': a solve slower than the period is "
                                                                        "not used (the run then depends on the machine)")
        qp_solver: Literal["osqp", "qrqp"] = "osqp"

        @model_validator(mode="after")
        def _casadi_installed(self):
            import importlib.util

            if importlib.util.find_spec("casadi") is None:
                raise ValueError("kind: 'nmpc' needs CasADi, which is not installed: pip install 'tiltquad[nmpc]'")
            return self

    def __init__(self, model, **fields):
        super().__init__(model)
        self.config = self.configured(fields)  # (its period set too)
        robot = model.robot
        self.actuation = Actuation(robot.rotors)
        self.allocation = PseudoInverse(self.actuation)
        self.n = robot.rotors.count
        self.limits = robot.actuators
        self._problem = None  # built at the first reset (CasADi is imported then)
        self.plan = None

    # --- the problem, built once -------------------------------------------------------------------------------
    def _build(self):
        ca = _casadi()
        c, n, lim = self.config, self.n, self.limits
        N, dt = c.horizon, c.step
        nx, nu = 18 + 2 * n, 2 * n + 2
        A_c = self.actuation.A_c
        tau_s, tau_m, tau_j = (float(lim.servo_time_constant), float(lim.motor_time_constant),
                               float(lim.joint_time_constant))

        # w^2 in units of hover's (about 1): the QP's variables of one size (w^2 itself is some 1e5 rad^2/s^2)
        s_unit = self._hover_speed() ** 2
        x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        Minv, h0 = ca.SX.sym("Minv", 8, 8), ca.SX.sym("h0", 8)

        def accel(xi, dxi, s, alpha, tau):
            return ca.mtimes(Minv, generalized_force_expr(A_c, s_unit, xi, s, alpha, tau) - h0)

        # one step of the plan: RK4 on (xi, dxi) with the lags' exact solutions inside it
        xi0, dxi0, a0, s0, t0 = x[:8], x[8:16], x[16:16 + n], x[16 + n:16 + 2 * n], x[16 + 2 * n:]
        s_cmd, a_cmd, tau = u[:n], u[n:2 * n], u[2 * n:]

        def f(t, q, v):
            return v, accel(q, v, _lagged(s0, s_cmd, tau_m, t), _lagged(a0, a_cmd, tau_s, t),
                            _lagged(t0, tau, tau_j, t))

        def step_over(h):  # one RK4 step over h s (the simulator's tableau), the lags exact inside it
            body = step_expression(lambda t, y: ca.vertcat(*f(t, y[:8], y[8:])), ca.vertcat(xi0, dxi0), h,
                                   TABLEAUS["rk4"])
            return ca.vertcat(body, _lagged(a0, a_cmd, tau_s, h), _lagged(s0, s_cmd, tau_m, h),
                              _lagged(t0, tau, tau_j, h))

        F = ca.Function("F", [x, u, Minv, h0], [step_over(dt)]).expand()
        hold = self.update_time
        # the model over one period: what it predicts the next update measures (the disturbance estimate's error)
        F_hold = ca.Function("F_hold", [x, u, Minv, h0], [step_over(hold)]).expand()

        # the horizon: z = [x_0, u_0, x_1, u_1, ..., x_N]; parameters: x_hat, Minv, h0, references, u_ref
        X = [ca.SX.sym(f"x{k}", nx) for k in range(N + 1)]
        U = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
        z = ca.vertcat(*[v for k in range(N) for v in (X[k], U[k])], X[N])
        x_hat, u_ref = ca.SX.sym("x_hat", nx), ca.SX.sym("u_ref", nu, N)  # u_ref: each step's feed-forward
        ref = ca.SX.sym("ref", 16, N + 1)  # [x1d; dx1d] per step
        Mi, hh = ca.SX.sym("Mi", 8, 8), ca.SX.sym("hh", 8)
        w_state = np.concatenate([[c.w_position] * 3, [c.w_attitude] * 3, [c.w_joints] * 2, [c.w_velocity] * 8])
        w_input = np.concatenate([[c.w_speed] * n, [c.w_tilt] * n, [c.w_torque] * 2])
        g, r, lin = [X[0] - x_hat], [], []
        for k in range(N):
            g.append(F(X[k], U[k], Mi, hh) - X[k + 1])
            r.append(w_state * (X[k][:16] - ref[:, k]))
            r.append(w_input * (U[k] - u_ref[:, k]))
            if tau_s > 0.0 and lim.tilt_rate_max is not None:  # the servo's rate at the step's start
                lin.append(U[k][n:2 * n] - X[k][16:16 + n])
        r.append(c.terminal * w_state * (X[N][:16] - ref[:, N]))
        g, r = ca.vertcat(*g), ca.vertcat(*r)
        p = ca.vertcat(x_hat, ca.vec(Mi), hh, ca.vec(ref), ca.vec(u_ref))
        lin = ca.vertcat(*lin) if lin else ca.SX(0, 1)
        terms = ca.Function("terms", [z, p], [g, ca.jacobian(g, z), r, ca.jacobian(r, z), lin, ca.jacobian(lin, z)])
        Jg, Jr, Jl = (terms.sparsity_out(i) for i in (1, 3, 5))
        H = ca.mtimes(ca.DM.ones(Jr).T, ca.DM.ones(Jr)).sparsity()
        A = ca.vertcat(ca.DM.ones(Jg), ca.DM.ones(Jl)).sparsity()
        opts = {"error_on_fail": False, "verbose": False}
        if c.qp_solver == "osqp":
            opts["osqp"] = {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 4000, "polish": True}
        else:
            opts["print_iter"] = False
            opts["print_header"] = False
        qp = ca.conic("qp", c.qp_solver, {"h": H, "a": A}, opts)

        # bounds of z: each input's range (a lag state's too: it moves between its commands)
        w_lo = max(lim.w_min, 0.0) ** 2 / s_unit
        w_hi = (lim.w_max ** 2 / s_unit) if lim.w_max is not None else 9.0
        a_lo = lim.alpha_min if lim.alpha_min is not None else -np.pi / 2
        a_hi = lim.alpha_max if lim.alpha_max is not None else np.pi / 2
        t_hi = np.asarray(lim.torque_max if lim.torque_max is not None else (20.0, 20.0), dtype=float)
        x_lo = np.concatenate([np.full(16, -np.inf), np.full(n, a_lo), np.full(n, w_lo), -t_hi])
        x_hi = np.concatenate([np.full(16, np.inf), np.full(n, a_hi), np.full(n, w_hi), t_hi])
        u_lo = np.concatenate([np.full(n, w_lo), np.full(n, a_lo), -t_hi])
        u_hi = np.concatenate([np.full(n, w_hi), np.full(n, a_hi), t_hi])
        z_lo = np.concatenate([np.concatenate([x_lo, u_lo]) for _ in range(N)] + [x_lo])
        z_hi = np.concatenate([np.concatenate([x_hi, u_hi]) for _ in range(N)] + [x_hi])
        # (less by 1e-4 of it: the QP meets its constraints to its own tolerance, 1e-6, and the servo's rate is
        # a limit the commands must never pass)
        rate = 0.0 if lim.tilt_rate_max is None else tau_s * float(lim.tilt_rate_max) * (1.0 - 1e-4)
        self._problem = dict(terms=terms, qp=qp, N=N, nx=nx, nu=nu, z_lo=z_lo, z_hi=z_hi, rate=rate, s_unit=s_unit,
                             F_hold=F_hold, hold=hold,
                             n_lin=int(lin.shape[0]), n_g=int(g.shape[0]))

    def _hover_speed(self):
        f_qm = self.model.gravity(np.zeros(8))
        w, _ = self.allocation.allocate(body_wrench(np.zeros(8), f_qm)[0])
        return float(np.max(w))

    # --- the law -----------------------------------------------------------------------------------------------
    def reset(self, sample_time):
        super().reset(sample_time)
        if self._problem is None:
            self._build()
        self.plan = None
        self.last = None
        self.command = None
        self.disturbance = np.zeros(8)  # the generalized force (N, N m) the model misses, estimated
        self.previous = None  # (x_hat, command, Minv, h) of the last update, for the estimate

    def _ahead(self, u):
        """The reference at the plan's steps: ``[x1d; dx1d]`` (16, N + 1) and ``ddx1d`` (8, N + 1), from the
        run's table where the loop hands it (``preview``), else the sample's moved along its rate and
        acceleration. Past the table's end (the run's), its last row moved so: the reference does not stop
        because the run does (a plan that saw it stop braked in the run's last horizon). The sample itself
        (a force loop's shaping included) at step 0."""
        N, dt = self.config.horizon, self.config.step
        t = dt * np.arange(N + 1)
        table = u.preview
        if table is None:
            return np.vstack(_moved(u.ref.x1d, u.ref.dx1d, u.ref.ddx1d, t)), np.tile(u.ref.ddx1d[:, None], N + 1)
        last = int(table.valid) - 1
        wanted = np.rint((u.t + t) / self.sample_time).astype(int)
        rows = np.minimum(wanted, last)
        x, v, a = table.x1d[rows].T.copy(), table.dx1d[rows].T.copy(), table.ddx1d[rows].T  # (a: the last row's past it)
        past = wanted > last
        if past.any():
            ahead = (wanted[past] - last) * self.sample_time
            x[:, past], v[:, past] = _moved(table.x1d[last], table.dx1d[last], table.ddx1d[last], ahead)
        x[:, 0], v[:, 0] = u.ref.x1d, u.ref.dx1d
        return np.vstack([x, v]), a

    def _trim(self, xi, h):
        """The inputs that hold ``F_QM = h`` at the attitude ``xi`` (the pseudo-inverse's): ``u`` (nu,)."""
        wrench, tau = body_wrench(xi, h)
        w, alpha = self.allocation.allocate(wrench)
        return np.concatenate([w**2 / self._problem["s_unit"], alpha, tau])

    def update(self, u):
        P = self._problem
        N, nx, nu, n = P["N"], P["nx"], P["nu"], self.n
        began = time.perf_counter()
        M, h = self.model.mass_and_bias(u.xi, u.dxi)
        ref, acc = self._ahead(u)
        u_ref = self._trim(u.xi, h)
        if self.last is None:  # delivered tilts and speeds: not measured; the model's own, from the last plan
            a_now, s_now, t_now = u_ref[n:2 * n], u_ref[:n], u_ref[2 * n:]
        else:
            a_now, s_now, t_now = self.last
        x_hat = np.concatenate([u.xi, u.dxi, a_now, s_now, t_now])
        # offset-free: the rates measured against what the model predicted from the last update, as a force
        # (M dv / T), folded into a running estimate; it enters the plan as part of h
        beta = self.config.disturbance_gain
        if beta > 0.0 and self.previous is not None:
            x_prev, cmd_prev, Minv_prev, h_prev = self.previous
            predicted = np.asarray(P["F_hold"](x_prev, cmd_prev, Minv_prev, h_prev - self.disturbance)).ravel()
            self.disturbance = self.disturbance + beta * (M @ (u.dxi - predicted[8:16])) / P["hold"]
        h_plan = h - self.disturbance
        # each step's feed-forward: the inputs that give the reference's acceleration there, F_QM = M ddx1d + h
        # (the estimate included), at the reference's attitude (hover's for a set-point): the cost asks the
        # inputs to stay near what the reference itself needs, not near hover
        u_ff = np.stack([self._trim(ref[:8, k], M @ acc[:, k] + h_plan) for k in range(N)], axis=1)
        Minv = np.linalg.inv(M)
        p = np.concatenate([x_hat, Minv.ravel(order="F"), h_plan, ref.ravel(order="F"), u_ff.ravel(order="F")])
        if self.plan is None:
            self.plan = np.concatenate([np.concatenate([x_hat, u_ff[:, k]]) for k in range(N)] + [x_hat])
        z = self.plan.copy()
        z[:nx] = x_hat
        ca = _casadi()
        g, Jg, r, Jr, lin, Jl = P["terms"](z, p)
        H, q = ca.mtimes(Jr.T, Jr), ca.mtimes(Jr.T, r)
        if P["n_lin"]:
            A, lba, uba = ca.vertcat(Jg, Jl), ca.vertcat(-g, -P["rate"] - lin), ca.vertcat(-g, P["rate"] - lin)
        else:
            A, lba, uba = Jg, -g, -g
        sol = P["qp"](h=H, g=q, a=A, lba=lba, uba=uba, lbx=P["z_lo"] - z, ubx=P["z_hi"] - z)
        dz = np.asarray(sol["x"]).ravel()
        stats = P["qp"].stats()
        solved = bool(stats.get("success", False)) and bool(np.all(np.isfinite(dz)))
        self.qp_status = stats.get("return_status", "")
        took = time.perf_counter() - began
        late = self.period is not None and took > self.period
        lo, hi = P["z_lo"][nx:nx + nu], P["z_hi"][nx:nx + nu]
        if not solved or (late and self.config.deadline == "period"):  # the last command held (first: hover)
            fallback = True
            cmd = u_ref.copy() if self.command is None else self.command
            self.plan = np.concatenate([self.plan[nx + nu:], self.plan[-(nx + nu):]])  # a step on, to start from
        else:
            fallback = False
            self.plan = z + dz
            cmd = self.plan[nx:nx + nu].copy()
        cmd = np.clip(cmd, lo, hi)
        self.command = cmd
        self.previous = (x_hat, cmd, Minv, h)
        r = np.asarray(r).ravel()
        # what the actuators will deliver by the next update, by the model's own lags (carried: not measured)
        hold, lim = self.update_time, self.limits
        a_cmd, s_cmd, t_cmd = cmd[n:2 * n], cmd[:n], cmd[2 * n:]
        if self.last is None:  # the loop starts the lag states at the first commands: nothing to lag from
            a_now, s_now, t_now = a_cmd, s_cmd, t_cmd
        self.last = (_lagged(a_now, a_cmd, float(lim.servo_time_constant), hold),
                     _lagged(s_now, s_cmd, float(lim.motor_time_constant), hold),
                     _lagged(t_now, t_cmd, float(lim.joint_time_constant), hold))
        end = self.plan[-nx:][:3] - ref[:3, -1]
        cost = float(0.5 * r @ r)
        signal = np.array([took, float(solved), float(fallback), float(late), cost, float(np.linalg.norm(end)),
                           float(np.linalg.norm(self.disturbance[:3])), float(np.linalg.norm(self.disturbance[3:]))])
        w = np.sqrt(np.maximum(s_cmd, 0.0) * P["s_unit"])
        return ActuatorCommand(w, a_cmd.copy(), cmd[2 * n:].copy(), s=signal)

    def compute(self, t, xi, dxi, ref):  # (the record's law: update)
        from .base import ControlInput

        return self.update(ControlInput(t, xi, dxi, ref))

