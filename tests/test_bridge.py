"""A wind or an allocation of the user's own, in Python, inside the compiled loop (tiltquad.core.bridge).

Held to the compiled part it wraps (a Python subclass that calls the compiled law gives the same run,
bit for bit: the bridge only changes who calls it), to the Python loop (Pinocchio's plant, the oracle),
and a part that raises or gives an unusable output stops the run with its samples and its reason.
"""

import dataclasses

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.actuation import Actuation, Allocator, ExactAllocation, PseudoInverse
from tiltquad.scenarios.assemble import build, run_scenario
from tiltquad.wind import SinusoidalWind, WindModel


def _scenario(name="realistic-stabilization", duration=1.0, **changes):
    return scenarios.load(name).with_changes(duration=duration, **changes)


def _equal(a, b, names=("xi", "dxi", "f_qm", "w", "alpha", "w_act", "alpha_act", "wind", "alloc_status")):
    assert a.status == b.status and len(a.t) == len(b.t)
    for name in names:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)


class WindInPython(WindModel):
    """A compiled wind called from Python: the same law inside, the bridge around it."""

    def __init__(self, inner):
        self.inner = inner

    def reset(self, rng=None):
        self.inner.reset(rng)

    def force(self, t, xi, dxi):
        return self.inner.force(t, xi, dxi)


class AllocationInPython(Allocator):
    """A compiled allocation called from Python, its status passed on."""

    def __init__(self, inner):
        self.inner, self.n, self.status = inner, inner.n, 0

    def allocate(self, wrench_B, w_now=None, alpha_now=None):
        out = self.inner.allocate(wrench_B, w_now, alpha_now)
        self.status = self.inner.status
        return out


@pytest.mark.parametrize("allocation", ["pinv", "scenario's"])
def test_a_python_wind_and_allocation_give_the_compiled_parts_run_bit_for_bit(allocation):
    # lagged and limited actuators, noisy delayed sensing, the paper's wind; the scenario's constrained
    # allocation's status codes logged as its own
    parts = build(_scenario(seed=11))
    parts = dataclasses.replace(parts, wind=SinusoidalWind([1.5, -0.8, 0.5], 4 * np.pi, 0.0, 12.5))
    alloc = PseudoInverse(Actuation(parts.robot.rotors)) if allocation == "pinv" else parts.allocator
    parts = dataclasses.replace(parts, allocator=alloc)
    base = parts.simulate()
    bridged = dataclasses.replace(parts, wind=WindInPython(parts.wind), allocator=AllocationInPython(alloc)).simulate()
    assert base.meta["backend"] == bridged.meta["backend"] == "compiled" and base.ok
    _equal(base, bridged)


class Breeze(WindModel):
    def force(self, t, xi, dxi):
        return np.array([2.0 * np.sin(3.0 * t), 1.0 - 0.3 * dxi[1], 0.5])  # it reads the state too


def test_a_python_wind_on_the_compiled_plant_flies_as_on_the_python_loop():
    parts = dataclasses.replace(build(_scenario("paper-stabilization", duration=1.0)), wind=Breeze())
    fast, slow = parts.simulate(), parts.simulate(backend="python")
    assert fast.meta["backend"] == "compiled" and slow.meta["backend"] == "python"
    for name in ("xi", "dxi", "wind", "w", "alpha"):
        x, y = slow.signals[name], fast.signals[name]
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-8 * max(1.0, float(np.abs(x).max())), err_msg=name)
    np.testing.assert_array_equal(fast.wind[:, 0], 2.0 * np.sin(3.0 * fast.t))


def test_the_exact_allocation_runs_compiled_as_on_the_python_loop():
    sc = _scenario("paper-stabilization", duration=0.3, allocation={"method": "exact"})
    fast, slow = run_scenario(sc), run_scenario(sc, backend="python")
    assert fast.meta["backend"] == "compiled" and slow.meta["backend"] == "python"
    assert isinstance(build(sc).allocator, ExactAllocation)
    for name in ("xi", "w", "alpha", "alloc_status"):
        x, y = slow.signals[name], fast.signals[name]
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-6 * max(1.0, float(np.abs(x).max())), err_msg=name)


class Raises(WindModel):
    def force(self, t, xi, dxi):
        if t >= 0.1:
            return np.array([1.0, 0.0]) if self.kind == "shape" else 1 / 0
        return np.zeros(3)

    def __init__(self, kind):
        self.kind = kind


class BadAllocation(PseudoInverse):
    def allocate(self, wrench_B, w_now=None, alpha_now=None):
        raise RuntimeError("no allocation today")


@pytest.mark.parametrize("kind", ["raise", "shape"])
def test_a_python_wind_that_fails_stops_the_run_with_its_samples_and_its_reason(kind):
    parts = dataclasses.replace(build(_scenario("paper-stabilization", duration=0.5)), wind=Raises(kind))
    res = parts.simulate()
    assert res.meta["backend"] == "compiled" and res.status == "part_failed"
    assert 0.09 <= res.t[-1] <= 0.1 + 1e-9 and np.isfinite(res.xi).all()  # the samples before are kept, whole
    want = "ZeroDivisionError: division by zero at " if kind == "raise" else "not 3 finite numbers"
    assert "the wind failed: its force" in res.message and want in res.message, res.message
    assert __file__ in res.message or kind == "shape"


def test_a_python_allocation_that_raises_stops_the_run_at_once():
    parts = build(_scenario("paper-stabilization", duration=0.2))
    res = dataclasses.replace(parts, allocator=BadAllocation(Actuation(parts.robot.rotors))).simulate()
    assert res.status == "part_failed" and len(res.t) <= 1
    assert "the allocation failed: its allocate raised RuntimeError: no allocation today" in res.message
