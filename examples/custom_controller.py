"""Add your own controller: subclass Controller, implement compute(), pass it to run_scenario.

Here: computed-torque PD, F_QM = M (ddx1d + Kd e2 + Kp e1) + h, against the paper's BSTSMC. The law
runs in Python on the compiled plant (the "stepped" path), called between the compiled loop's samples.
Run: python examples/custom_controller.py
"""

import numpy as np

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.control import ControlOutput, Controller
from tiltquad.model.dynamics import Dynamics
from tiltquad.analysis.metrics import settling_time


class ComputedTorquePD(Controller):
    """Computed-torque PD law with natural frequency ``wn`` (rad/s) and damping ratio ``zeta``."""

    def __init__(self, model, wn=4.0, zeta=1.0):
        super().__init__(model)
        self.kp, self.kd = wn**2, 2 * zeta * wn

    def compute(self, t, xi, dxi, ref):
        e1, e2 = ref.x1d - xi, ref.dx1d - dxi
        M, h = self.model.mass_and_bias(xi, dxi)
        return ControlOutput(M @ (ref.ddx1d + self.kd * e2 + self.kp * e1) + h)


scenario = scenarios.load("paper-stabilization").with_changes(duration=3.0)
mine = run_scenario(scenario, controller=ComputedTorquePD(Dynamics(scenario.robot)))
paper = run_scenario(scenario)
for name, res in (("computed-torque PD", mine), ("BSTSMC", paper)):
    st = settling_time(res.t, res.e1)
    print(f"{name:20s} {res.status} ({res.meta['backend']} path): position settles in {max(st[:3]):.3f} s, final |e1| {np.abs(res.e1[-1]).max():.2e}")
