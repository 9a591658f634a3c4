"""Compile (or load from the cache) what most of the test suite calls, in two processes at once.

`tools/test.sh` runs this before the tests: on a fresh machine the simulation loop, the IK and
the environments' step each take a minute or more to compile, and the test workers would
otherwise compile the same ones at the same time. With two cores, loop and IK in one process and
the environments in the other take about as long as the longest of them. Each part prints
its wall time.
"""

import subprocess
import sys
import time

PARTS = {
    "simulation loop and IK": (
        "from tiltquad import scenarios\n"
        "from tiltquad.assemble import compile_loop, tabulate_reference\n"
        "compile_loop()\n"
        "tabulate_reference(scenarios.load('paper-tracking').with_changes(duration=0.01, rms_windows=[]))\n"),
    "environments' step": (
        "import gymnasium, numpy as np\n"
        "import tiltquad.envs\n"
        "env = gymnasium.make('tiltquad/Hover-v0', changes={'duration': 0.01})\n"
        "env.reset(seed=0)\n"
        "env.step(np.zeros(env.action_space.shape))\n"
        "from tiltquad.envs import TiltquadVectorEnv\n"
        "vec = TiltquadVectorEnv(8, scenario='paper-stabilization', changes={'duration': 0.01})  # the parallel step\n"
        "vec.reset(seed=0)\n"
        "vec.step(np.zeros((8, 8), dtype=np.float32))\n"),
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
