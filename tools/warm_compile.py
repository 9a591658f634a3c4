"""Compile (or load from the cache) what most of the test suite calls, in two processes at once.

`tools/test.sh` runs this before the tests: on a fresh machine the simulation loop, the environments'
step and the IK each take from 20 s to over a minute to compile, and the test workers would otherwise
compile the same ones at the same time. The environments' step and the stepped path call the simulation
loop's `run_samples` through a first-class pointer (`tiltquad.sim.stepped.loop_pointer`: a kernel that
called it by name linked the whole loop into itself, which LLVM optimised again, 30-50 s a caller), but
they still need it compiled first, so two processes that both began with it would compile it twice.

The first process compiles the loop and says so (a marker file), then what calls it on the compiled
path: the stepped kernels and every shipped law on a wall behind lagged actuators. The second compiles
what needs no loop (the IK, the chain's kernels), waits for the marker, and then compiles the
environments' step on the loop from the cache. Cold on the 2-core machine (`XDG_CACHE_HOME=$(mktemp -d)
python tools/warm_compile.py`): 118 s of wall time and 190 s of CPU, against 138-151 s and 210-234 s
when the steps linked the loop. The vector env's threaded range step (11 s) is left to the one test that
takes it, beside the other worker's tests. Each part prints its steps' times.
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_WAIT = (
    "import os, time\n"
    "marker, began = os.environ['TILTQUAD_WARM_MARKER'], time.monotonic()\n"
    "while not os.path.exists(marker) and time.monotonic() - began < 600:\n"  # (the other part failed: go on)
    "    time.sleep(0.2)\n")

_LAP = (
    "import sys as _sys, time as _time\n"
    "_began = _time.monotonic()\n"
    "def _lap(what):\n"
    "    print(f'warm_compile:   {what}: {_time.monotonic() - _began:.0f} s', file=_sys.stderr, flush=True)\n")

PARTS = {
    "simulation loop, stepped path, laws on a wall": _LAP + (
        "import os\n"
        "from tiltquad import scenarios\n"
        "from tiltquad.scenarios.assemble import run_scenario\n"
        "tiny = scenarios.load('paper-stabilization').with_changes(duration=1e-3, sample_time=1e-3)\n"
        "try:\n"
        "    run_scenario(tiny, backend='compiled')\n"
        "finally:  # the loop is in the cache (or failed: the other part then does not wait for it)\n"
        "    open(os.environ['TILTQUAD_WARM_MARKER'], 'w').close()\n"
        "_lap('the loop')\n"
        "from tiltquad.scenarios.assemble import compile_loop\n"
        "compile_loop()\n"
        "_lap('the stepped path')\n"
        # every shipped law on a wall behind lagged actuators (each law's kernel, the force loop's, the ADRC's
        # capacity table), which the tests would otherwise compile one by one
        "push = {'w_min': 100.0, 'w_max': 900.0, 'motor_time_constant': 0.0942, 'alpha_min': -0.7, 'alpha_max': 0.7,\n"
        "        'tilt_rate_max': 10.9, 'servo_time_constant': 0.048, 'torque_max': [1.7, 1.7],\n"
        "        'joint_time_constant': 0.048}\n"
        "wall = scenarios.load('contact-push')\n"
        "for law in ({'kind': 'bc'}, {'kind': 'bstsmc'}, {'kind': 'bstsmc', 'anti_windup': 'conditioned'},\n"
        "            {'kind': 'smc'}, {'kind': 'adrc'}):\n"
        "    run_scenario(wall.with_changes(duration=0.05, controller=law, robot={'actuators': push},\n"
        "                                   force_control={'reaction_lead': 'auto', 'profile_amplitude': 1.0}))\n"
        "_lap('the laws on a wall')\n"),
    "IK, chain kernels, environments' step": _LAP + (
        "import numpy as np\n"

        "from tiltquad import scenarios\n"
        "from tiltquad.scenarios.assemble import tabulate_reference\n"
        "tabulate_reference(scenarios.load('paper-tracking').with_changes(duration=0.01, rms_windows=[]))\n"
        # the chain's kernels called from Python (tests/test_chain.py holds them to Pinocchio: 30 s there)
        "from tiltquad.model.chain import manipulator as mp, model as fm\n"
        "from tiltquad.core.linalg import cholesky_solve_into\n"
        "from tiltquad.model.robot import Robot\n"
        "m = fm.pack(Robot())\n"
        "par, q, qd = mp.pack_params(m), np.zeros(8), np.zeros(8)\n"
        "M, h = mp.mass_and_bias(par, q, qd)\n"
        "mp.forward_dynamics(par, q, qd, np.zeros(8))\n"
        "fm.tool_jacobian(m.jtype, m.axis, m.R_pl, m.t_pl, m.R_tool, m.t_tool, q, qd, True)\n"
        "mp.tool_coordinates(par, q)\n"
        "cholesky_solve_into(M, np.ones(8), np.zeros((8, 8)), np.zeros(8), np.zeros(8))\n"
        "_lap('the IK and the chain kernels')\n"
        + _WAIT +
        "_lap('waited for the loop')\n"
        "import gymnasium\n"
        "import tiltquad.envs\n"
        "env = gymnasium.make('tiltquad/Hover-v0', changes={'duration': 0.01})\n"
        "env.reset(seed=0)\n"
        "env.step(np.zeros(env.action_space.shape))\n"
        "from tiltquad.envs import TiltquadVectorEnv\n"
        "vec = TiltquadVectorEnv(2, scenario='paper-stabilization', changes={'duration': 0.01})\n"
        "vec.reset(seed=0)\n"
        "vec.step(np.zeros((2, 8), dtype=np.float32))\n"
        "_lap(\"the environments' step\")\n"),
}


def main():
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        env = dict(os.environ, TILTQUAD_WARM_MARKER=str(Path(folder) / "loop-compiled"))
        procs = {name: subprocess.Popen([sys.executable, "-c", code], env=env) for name, code in PARTS.items()}
        failed = 0
        while procs:  # each as it ends, with its wall time
            for name, proc in list(procs.items()):
                code = proc.poll()
                if code is not None:
                    failed += code != 0
                    print(f"warm_compile: {name}: exit {code}, {time.perf_counter() - start:.0f} s", file=sys.stderr)
                    del procs[name]
            time.sleep(0.1)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
