"""A controller written in Python: the Python loop against the stepped path (the compiled plant), side by side.

Run: python bench/bench_stepped.py [--duration S] [--repeat R]

Prints one table: per scenario (the paper's stabilization; the realistic one, with lagged actuators,
Dryden wind and a payload) and per law (a computed-torque PD that calls the controller's Pinocchio model
at every sample, and a PD with gravity feed-forward that does not), the time per sample on each path
(best of R, after a warm-up run that compiles) and their ratio. The built-in BC on the compiled loop is the
floor: the loop alone. A second table times the parts in Python the compiled loop calls back
(tiltquad.core.bridge) against the Python loop: a wind, the exact allocation, and a law inside a force loop.
"""

import argparse
import time

import numpy as np


def _laws():
    from tiltquad.control import ControlOutput, Controller

    class ComputedTorquePD(Controller):
        def compute(self, t, xi, dxi, ref):
            M, h = self.model.mass_and_bias(xi, dxi)
            return ControlOutput(M @ (ref.ddx1d + 8.0 * (ref.dx1d - dxi) + 16.0 * (ref.x1d - xi)) + h)

    class GravityPD(Controller):
        def reset(self, sample_time):
            super().reset(sample_time)
            # hover's generalized gravity and the inertia's diagonal, once
            self.g, self.m = self.model.gravity(np.zeros(8)), np.diag(self.model.mass_matrix(np.zeros(8)))

        def compute(self, t, xi, dxi, ref):
            return ControlOutput(self.g + self.m * (16.0 * (ref.x1d - xi) + 8.0 * (ref.dx1d - dxi)))

    return {"computed-torque PD (model per sample)": ComputedTorquePD, "PD + gravity (model once)": GravityPD}


def _time(scenario, make, backend, repeat):
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.model.dynamics import Dynamics

    best, res = np.inf, None
    for _ in range(repeat + 1):  # the first compiles or loads the loop
        ctrl = None if make is None else make(Dynamics(scenario.robot))
        began = time.perf_counter()
        res = run_scenario(scenario, controller=ctrl, backend=backend)
        best = min(best, time.perf_counter() - began)
    assert res.ok and res.meta["backend"] == backend, (res.status, res.message, res.meta["backend"])
    return best / len(res.t)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    if not (args.duration > 0 and args.duration < 1e4) or args.repeat < 1:
        parser.error("--duration must be in (0, 1e4) s and --repeat at least 1")
    from tiltquad import scenarios

    rows = []
    for name in ("paper-stabilization", "realistic-stabilization"):
        sc = scenarios.load(name).with_changes(duration=args.duration, controller={"kind": "bc"})
        floor = _time(sc, None, "compiled", args.repeat)
        for label, make in _laws().items():
            py = _time(sc, make, "python", args.repeat)
            st = _time(sc, make, "stepped", args.repeat)
            rows.append((name, label, py, st, floor))
    print(f"{'scenario':24s} {'law (Python)':38s} {'python us':>10s} {'stepped us':>11s} {'ratio':>6s} "
          f"{'compiled BC us':>15s}")
    for name, label, py, st, floor in rows:
        print(f"{name:24s} {label:38s} {py * 1e6:10.1f} {st * 1e6:11.1f} {py / st:6.1f} {floor * 1e6:15.1f}")
    print()
    print(f"{'part in Python, called back':58s} {'python us':>10s} {'bridged us':>11s} {'ratio':>6s} {'path':>8s}")
    for label, py, br, path in _parts(args):
        print(f"{label:58s} {py * 1e6:10.1f} {br * 1e6:11.1f} {py / br:6.1f} {path:>8s}")


def _parts(args):
    """Time per sample of runs with a part in Python: the Python loop against the compiled loop calling it back."""
    import dataclasses

    from tiltquad import scenarios
    from tiltquad.scenarios.assemble import build
    from tiltquad.model.dynamics import Dynamics
    from tiltquad.wind import WindModel

    class PaperWind(WindModel):  # Eq. (37), in Python
        def force(self, t, xi, dxi):
            return np.array([1.5, 0.8, 0.5]) * (np.sin(4 * np.pi * t) + np.cos(4 * np.pi * t)) * (t < 12.5)

    def per_sample(parts, backend):
        best, res = np.inf, None
        for _ in range(args.repeat + 1):
            began = time.perf_counter()
            res = parts.simulate(backend=backend)
            best = min(best, time.perf_counter() - began)
        assert res.ok, (res.status, res.message)
        return best / len(res.t), res.meta["backend"]

    out = []
    paper = build(scenarios.load("paper-stabilization").with_changes(duration=args.duration, controller={"kind": "bc"}))
    windy = dataclasses.replace(paper, wind=PaperWind())
    exact = build(scenarios.load("paper-stabilization").with_changes(duration=min(args.duration, 1.0),
                                                                  controller={"kind": "bc"},
                                                                  allocation={"method": "exact"}))
    push = build(scenarios.load("contact-push").with_changes(duration=max(args.duration, 3.6)))
    law = _laws()["PD + gravity (model once)"]
    pushed = dataclasses.replace(push, controller=law(Dynamics(push.robot)))
    for label, parts in (("paper stabilization, BC, a wind in Python", windy),
                         ("paper stabilization, BC, the exact allocation (SciPy)", exact),
                         ("contact-push, PD + gravity in Python inside the force loop", pushed)):
        py, _ = per_sample(parts, "python")
        br, path = per_sample(parts, "auto")
        out.append((label, py, br, path))
    return out


if __name__ == "__main__":
    main()
