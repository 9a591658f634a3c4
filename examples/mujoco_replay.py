"""Fly a tiltquad run again in MuJoCo: export the robot as MJCF, replay the run's delivered commands.

Run: python examples/mujoco_replay.py [OUT_DIR]   (needs MuJoCo: the 'mujoco' or 'test' extra, pip install -e '.[mujoco]')

tiltquad flies the paper's stabilization (no wind) for 2 s under its BSTSMC; the same vehicle, exported
with `tiltquad export-mjcf`, is given the run's thrusts (K_f w^2 of the delivered speeds), tilts and joint
torques, sample by sample, open loop, in MuJoCo. It prints how far MuJoCo's flight strays from tiltquad's.
"""

import sys
from pathlib import Path

import numpy as np

try:
    import mujoco
except ImportError:
    print("error: mujoco_replay.py needs MuJoCo: pip install -e '.[mujoco]' (or the test extra)", file=sys.stderr)
    sys.exit(2)
from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.cli import main as tiltquad
from tiltquad.config import save_scenario
from tiltquad.model.export import mjcf_state, xi_of_mjcf

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)
scenario = scenarios.load("paper-stabilization").with_changes(
    {"duration": 2.0, "wind": {"kind": "none"}, "rms_windows": [], "name": "hover-no-wind"})
run = run_scenario(scenario).signals
save_scenario(scenario, out / "hover.toml")  # the file the export reads
assert tiltquad(["export-mjcf", "--scenario", str(out / "hover.toml"), "--out", str(out / "robot.xml")]) == 0

model = mujoco.MjModel.from_xml_path(str(out / "robot.xml"))
data = mujoco.MjData(model)
n = scenario.robot.rotors.count
tilts = slice(7, 7 + n)  # qpos: the free joint (7), the tilts, q1, q2
model.actuator_gainprm[n:2 * n, 0] = 0.0  # tilts set from the run, not servoed (tiltquad's are massless)
model.actuator_biasprm[n:2 * n, :] = 0.0
data.qpos[:], data.qvel[:] = mjcf_state(run["xi"][0], run["dxi"][0], run["alpha_act"][0])
kf = scenario.plant_robot.rotors.kf
worst = 0.0
for k in range(len(run["t"]) - 1):
    data.qpos[tilts] = run["alpha_act"][k]
    data.qvel[6:6 + n] = 0.0
    data.ctrl[:n] = kf * run["w_act"][k] ** 2  # thrust_i (N)
    data.ctrl[2 * n:] = run["tau_act"][k]      # tau_1, tau_2 (N m)
    mujoco.mj_step(model, data)
    worst = max(worst, np.abs(xi_of_mjcf(data.qpos)[:3] - run["xi"][k + 1, :3]).max())
print(f"wrote {out / 'robot.xml'} (MuJoCo {mujoco.__version__})")
print(f"MuJoCo replay of {run['t'][-1]:.1f} s: strays at most {worst * 1e3:.3f} mm from tiltquad's flight "
      f"(the rotors' placeholder masses, 1e-6 kg each, make most of it)")
