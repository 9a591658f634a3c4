"""A compiled controller of your own: it runs inside the compiled loop, as fast as the built-in laws.

The law (``pd_law.py``) is a Numba function of the controller signature (tiltquad.core.kernel);
wrap it in a CompiledController with its parameters, or name it in a scenario file
(``compiled-controller.toml``). Here: computed-torque PD on the paper's tracking scenario.
Run: python examples/compiled_controller.py
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))  # for pd_law.py beside this file

from pd_law import pd_law  # noqa: E402

from tiltquad import scenarios  # noqa: E402
from tiltquad.scenarios.assemble import run_scenario, tabulate_reference  # noqa: E402
from tiltquad.control import CompiledController  # noqa: E402
from tiltquad.model.dynamics import Dynamics  # noqa: E402
from tiltquad.analysis.metrics import rms  # noqa: E402


class ComputedTorquePD(CompiledController):
    """Computed-torque PD with natural frequency ``wn`` (rad/s) and damping ratio ``zeta``."""

    def __init__(self, model, wn=4.0, zeta=1.0):
        super().__init__(model, law=pd_law, params=[wn**2, 2.0 * zeta * wn])


scenario = scenarios.load("paper-tracking")
table = tabulate_reference(scenario)  # the helix through the IK, shared by the runs below
controller = ComputedTorquePD(Dynamics(scenario.robot))
run_scenario(scenario.model_copy(update={"duration": 0.01}), reference=table, controller=controller)  # warm up
start = time.perf_counter()
result = run_scenario(scenario, reference=table, controller=controller)
wall = time.perf_counter() - start
print(f"computed-torque PD ({result.meta['backend']} path): {result.status}, {scenario.duration:g} s simulated in "
      f"{wall:.3f} s = {scenario.duration / wall:.0f}x real time")
for a, b in scenario.rms_windows:
    print(f"  RMS e1 {a:g}-{b:g} s: max {np.max(rms(result.t, result.e1, a, b)):.2e}")
paper = run_scenario(scenario, reference=table)
for a, b in scenario.rms_windows:
    print(f"  BSTSMC, same window: max {np.max(rms(paper.t, paper.e1, a, b)):.2e}")
