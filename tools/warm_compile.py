"""Compile (or load from the cache) what most of the test suite calls, in two processes at once.

`tools/test.sh` runs this before the tests: on a fresh machine the simulation loop, the IK and
the environments' step each take a minute or more to compile, and the test workers would
otherwise compile the same ones at the same time. With two cores, loop and IK in one process and
the environments in the other take about as long as the longest of them; the first then compiles
every shipped law on a wall while the other still works. What one test alone calls is left to it. Each part prints its wall time.
"""

import subprocess
import sys
import time

PARTS = {
    "simulation loop and IK": (
        "from tiltquad import scenarios\n"
        "from tiltquad.scenarios.assemble import compile_loop, tabulate_reference\n"
        "compile_loop()\n"
        "tabulate_reference(scenarios.load('paper-tracking').with_changes(duration=0.01, rms_windows=[]))\n"
        # then, while the other process still compiles the environments, every shipped law on a wall behind
        # lagged actuators (each law's kernel, the force loop's, the ADRC's capacity table), which the tests
        # would otherwise compile one by one
        "from tiltquad.scenarios.assemble import run_scenario\n"
        "push = {'w_min': 100.0, 'w_max': 900.0, 'motor_time_constant': 0.0942, 'alpha_min': -0.7, 'alpha_max': 0.7,\n"
        "        'tilt_rate_max': 10.9, 'servo_time_constant': 0.048, 'torque_max': [1.7, 1.7],\n"
        "        'joint_time_constant': 0.048}\n"
        "wall = scenarios.load('contact-push')\n"
        "for law in ({'kind': 'bc'}, {'kind': 'bstsmc'}, {'kind': 'bstsmc', 'anti_windup': 'conditioned'},\n"
        "            {'kind': 'smc'}, {'kind': 'adrc'}):\n"
        "    run_scenario(wall.with_changes(duration=0.05, controller=law, robot={'actuators': push},\n"
        "                                   force_control={'reaction_lead': 'auto', 'profile_amplitude': 1.0}))\n"
        # and the chain's kernels called from Python (tests/test_chain.py holds them to Pinocchio: 30 s there)
        "import numpy as np\n"
        "from tiltquad.model.chain import manipulator as mp, model as fm\n"
        "from tiltquad.core.linalg import cholesky_solve_into\n"
        "from tiltquad.model.robot import Robot\n"
        "m = fm.pack(Robot())\n"
        "par, q, qd = mp.pack_params(m), np.zeros(8), np.zeros(8)\n"
        "M, h = mp.mass_and_bias(par, q, qd)\n"
        "mp.forward_dynamics(par, q, qd, np.zeros(8))\n"
        "fm.tool_jacobian(m.jtype, m.axis, m.R_pl, m.t_pl, m.R_tool, m.t_tool, q, qd, True)\n"
        "mp.tool_coordinates(par, q)\n"
        "cholesky_solve_into(M, np.ones(8), np.zeros((8, 8)), np.zeros(8), np.zeros(8))\n"),
    "environments' step": (
        "import gymnasium, numpy as np\n"
        "import tiltquad.envs\n"
        "env = gymnasium.make('tiltquad/Hover-v0', changes={'duration': 0.01})\n"
        "env.reset(seed=0)\n"
        "env.step(np.zeros(env.action_space.shape))\n"
        # the vector env's reset; not its parallel step (from 8 copies), which one test alone calls: compiled
        # there (46 s) beside the other worker's tests, not here on the path every test waits for
        "from tiltquad.envs import TiltquadVectorEnv\n"
        "vec = TiltquadVectorEnv(2, scenario='paper-stabilization', changes={'duration': 0.01})\n"
        "vec.reset(seed=0)\n"
        "vec.step(np.zeros((2, 8), dtype=np.float32))\n"),
}


def main():
    start = time.perf_counter()
    procs = {name: subprocess.Popen([sys.executable, "-c", code]) for name, code in PARTS.items()}
    failed = 0
    for name, proc in procs.items():
        code = proc.wait()
        failed += code != 0
        print(f"warm_compile: {name}: exit {code}, {time.perf_counter() - start:.0f} s", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
