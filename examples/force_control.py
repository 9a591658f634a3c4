"""Force control at the tool, from Python: the wall of contact-push made softer and tilted, flown with the
hybrid loop, the admittance loop and the position controller alone; prints each one's force measures and
plots the normal force.

Run: python examples/force_control.py [OUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.analysis.metrics import contact_metrics

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/force_control")
out.mkdir(parents=True, exist_ok=True)

# A softer wall (2000 N/m) turned 10 deg about z, pressed with 3 N; the task's normal is the wall's.
normal = [-np.cos(np.radians(10)), -np.sin(np.radians(10)), 0.0]
base = scenarios.load("contact-push").with_changes({
    "contact.surfaces.0.stiffness": 2000.0, "contact.surfaces.0.normal": normal,
    "force_control.normal": normal, "force_control.setpoint": 3.0, "duration": 10.0})
runs = {}
for loop in ("hybrid", "admittance", "none"):
    scenario = base.with_changes({"force_control.kind": loop})
    result = run_scenario(scenario)
    m = contact_metrics(scenario, result)
    runs[loop] = (result, scenario)
    print(f"{loop:10s} {result.status}: first contact {m['first_contact_s']:.2f} s, mean force "
          f"{m['force_mean_n']:.3f} N (set-point {m['setpoint_n']:g} N), RMS error {m['force_rms_error_n']:.3f} N, "
          f"{m['contact_losses']} contact losses")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(7, 3))
for loop, (result, scenario) in runs.items():
    ax.plot(result.t, result.f_contact @ scenario.force_control.unit_normal, lw=1, label=loop)
ax.axhline(3.0, color="k", ls="--", lw=0.8)
ax.set(xlabel="t [s]", ylabel="normal force [N]", ylim=(0, 9))
ax.legend()
fig.tight_layout()
fig.savefig(out / "force.png", dpi=100)
print(f"figure: {out / 'force.png'}")
