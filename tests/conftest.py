import numpy as np
import pytest

from tiltquad.model.robot import Robot

XI0_STAB = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
XID_STAB = np.array([0.6, 0.6, -9, np.pi / 12, np.pi / 12, np.pi / 4, 3 * np.pi / 5, 2 * np.pi / 3])


@pytest.fixture(scope="session")
def robot():
    return Robot()


@pytest.fixture(scope="session")
def dynamics(robot):
    from tiltquad.model.dynamics import Dynamics

    return Dynamics(robot)


@pytest.fixture(scope="session")
def kinematics(robot):
    from tiltquad.model.kinematics import Kinematics

    return Kinematics(robot)


def random_states(rng, n, spread=1.0):
    """Random (xi, dxi) pairs away from the Euler singularity."""
    out = []
    for _ in range(n):
        xi = rng.uniform(-1, 1, 8) * spread
        xi[2] -= 8.0
        xi[4] = rng.uniform(-1.2, 1.2)
        xi[6:] += [3 * np.pi / 4, np.pi / 2]
        out.append((xi, rng.normal(size=8)))
    return out


@pytest.fixture(scope="session")
def study(tmp_path_factory):
    """The full paper study, run once for every test that reads it (about a minute on 2 cores)."""
    from tiltquad.studies.study import reproduce

    out = tmp_path_factory.mktemp("reproduce")
    st = reproduce(out, jobs=2, say=lambda msg: None)
    st.out = out
    return st
