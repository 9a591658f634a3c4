"""A controller at a period of its own that commands the actuators directly: the shape an MPC takes.

The law declares three things (tiltquad.control.Controller): ``period`` (s; it runs every 10th sample
of the 1 kHz loop, its command held between), ``output = Output.ACTUATORS`` (it returns rotor speeds,
tilts and joint torques; the loop allocates nothing) and ``reads`` (the optional inputs it is handed:
here ``achieved``, what the last commands achieved, which it logs as its own signal). Inside: a
computed-torque PD and its own pseudo-inverse allocation. It is flown at 100 Hz and 1 kHz on the
paper's stabilization scenario, on the compiled plant.
Run: python examples/actuator_controller.py
"""

import numpy as np

from tiltquad import scenarios
from tiltquad.actuation import Actuation, PseudoInverse
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.control import ActuatorCommand, Controller, Output
from tiltquad.model.dynamics import Dynamics, body_wrench


class DirectPD(Controller):
    """Computed-torque PD (``wn`` rad/s, critically damped) allocated by itself to the actuators."""

    output = Output.ACTUATORS
    reads = ("achieved",)

    def __init__(self, model, wn=4.0, period=None):
        super().__init__(model)
        self.kp, self.kd, self.period = wn**2, 2 * wn, period
        self.allocation = PseudoInverse(Actuation(model.robot.rotors))

    def update(self, u):  # u: tiltquad.control.ControlInput
        M, h = self.model.mass_and_bias(u.xi, u.dxi)
        f_qm = M @ (u.ref.ddx1d + self.kd * (u.ref.dx1d - u.dxi) + self.kp * (u.ref.x1d - u.xi)) + h
        wrench, tau = body_wrench(u.xi, f_qm)
        w, alpha = self.allocation.allocate(wrench)
        seen = np.full(8, np.nan) if u.achieved is None else u.achieved
        return ActuatorCommand(w, alpha, tau, s=seen)


scenario = scenarios.load("paper-stabilization").with_changes(duration=4.0)
for period in (0.01, None):
    res = run_scenario(scenario, controller=DirectPD(Dynamics(scenario.robot), period=period))
    updates = int(res.signals["control_updated"].sum())
    err = np.abs(res.e1[-1, :3]).max()
    print(f"period {'1 ms (every sample)' if period is None else f'{period * 1e3:g} ms':>20s}: {res.status} on the "
          f"{res.meta['backend']} path, {updates} updates in {len(res.t)} samples, final position error {err:.2e} m")
