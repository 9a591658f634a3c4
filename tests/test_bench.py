"""The benchmarks' own reference code is right: bench/numpy_model.py against Pinocchio."""

import sys
from pathlib import Path

import numpy as np
import pytest

from tiltquad.model.dynamics import Dynamics
from tiltquad.model.robot import Robot

from conftest import random_states
from test_chain import OTHER

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from numpy_model import NumpyDynamics  # noqa: E402


@pytest.mark.parametrize("robot", [Robot(), OTHER], ids=["table-i", "other"])
def test_numpy_model_of_the_baseline_matches_pinocchio(robot):
    ours, pin = NumpyDynamics(robot), Dynamics(robot)
    rng = np.random.default_rng(3)
    for xi, dxi in random_states(rng, 10):
        M, h = ours.mass_and_bias(xi, dxi)
        np.testing.assert_allclose(M, pin.mass_matrix(xi), rtol=0, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(h, pin.bias(xi, dxi), rtol=0, atol=1e-11 * max(1.0, np.abs(h).max()))
        force = rng.normal(size=8)
        np.testing.assert_allclose(ours.forward(xi, dxi, force), pin.forward(xi, dxi, force), rtol=1e-9, atol=1e-9)
