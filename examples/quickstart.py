"""Load a shipped scenario, change it, simulate it, measure it and plot it.

Run: python examples/quickstart.py [OUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import BCConfig
from tiltquad.analysis.metrics import settling_time
from tiltquad.model.robot import Robot

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/quickstart")
out.mkdir(parents=True, exist_ok=True)

# The paper's stabilization scenario, shortened, with a heavier body.
base = scenarios.load("paper-stabilization")
heavy = Robot(body={"mass": 1.5, "inertia": (0.02, 0.02, 0.022)})
runs = {}
for name, controller in (("bstsmc", base.controller), ("bc", BCConfig())):
    scenario = base.model_copy(update={"duration": 4.0, "robot": heavy, "controller": controller})
    result = run_scenario(scenario)
    print(f"{name}: {result.status} ({result.message})")
    st = settling_time(result.t, result.e1)
    print("  settling time [s]:", np.round(st, 3))
    result.save_parquet(out / f"{name}.parquet")
    runs[name] = result

import matplotlib  # noqa: E402  (plotting reads results only)

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, ax = plt.subplots(figsize=(6, 3))
for name, res in runs.items():
    ax.plot(res.t, res.xi[:, 0], label=name)
ax.plot(res.t, res.x1d[:, 0], "k--", label="reference")
ax.set_xlabel("t [s]")
ax.set_ylabel("x [m]")
ax.legend()
fig.tight_layout()
fig.savefig(out / "x.png", dpi=100)
print("wrote", out / "x.png")
