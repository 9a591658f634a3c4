"""Tasks of one's own on the environments: a Python task and a compiled one that recompute the shipped reward
give the kernel's terms (one law, three implementations), a task's ends end episodes in the single and the
vector environment (autoreset after), and a bad task is refused before any step."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from tiltquad.envs import STEP_SIGNALS, CompiledTask, ShippedTask, Task, TiltquadEnv, TiltquadVectorEnv  # noqa: E402
from tiltquad.envs.spaces import RewardWeights  # noqa: E402
from tiltquad.core.errors import ConfigError  # noqa: E402

SHORT = {"duration": 1.0}
W = RewardWeights()


class PositionTask(Task):
    """The shipped reward's position term, recomputed from the step's signals in numpy."""

    terms = ("position",)

    def reward(self, step, out):
        e2 = np.sum((step.x1d[:, :3] - step.xi[:, :3]) ** 2, axis=1)
        out[:, 0] = -W.position * (1.0 - np.exp(-e2 / W.position_scale ** 2))


def position_reward(signals, action, outcome, out):
    for i in range(signals.shape[0]):
        e2 = 0.0
        for j in range(3):
            e2 += (signals[i, 16 + j] - signals[i, j]) ** 2
        out[i, 0] = -0.4 * (1.0 - np.exp(-e2 / 0.04))


def after_half_a_second(signals, action, outcome, ended):
    for i in range(signals.shape[0]):
        ended[i] = abs(signals[i, 16] - signals[i, 0]) > 1e9  # never: the clock is not a signal (see EndsAt)


class EndsAt(Task):
    """Pays 1 a step and ends every episode at ``t_end`` (s)."""

    terms = ("alive",)

    def __init__(self, t_end):
        self.t_end = t_end

    def reward(self, step, out):
        out[:, 0] = 1.0

    def terminated(self, step):
        return step.t >= self.t_end - 1e-12


def test_signals_are_laid_out_as_their_table_says():
    assert list(STEP_SIGNALS) == ["xi", "dxi", "x1d", "dx1d"]
    assert sum(t.size for t in STEP_SIGNALS.values()) == 32


@pytest.mark.parametrize("make", [PositionTask, lambda: CompiledTask(position_reward, terms=("position",))])
def test_a_task_that_recomputes_the_shipped_term_gives_the_kernels_value(make):
    shipped = TiltquadEnv("paper-tracking", changes=SHORT)
    mine = TiltquadEnv("paper-tracking", changes=SHORT, task=make())
    rng = np.random.default_rng(3)
    shipped.reset(seed=5)
    mine.reset(seed=5)
    steps = 0
    while True:
        a = rng.uniform(-1, 1, 8)
        o1, r1, te1, tr1, i1 = shipped.step(a)
        o2, r2, te2, tr2, i2 = mine.step(a)
        assert np.array_equal(o1, o2)  # the flight is the same: a task changes the pay, not the physics
        assert list(i2["reward_terms"]) == ["position"]
        assert r2 == pytest.approx(i1["reward_terms"]["position"], rel=1e-12, abs=1e-15)
        steps += 1
        if te1 or tr1:
            assert (te1, tr1) == (te2, tr2)
            break
    assert steps > 5


def test_a_tasks_end_ends_the_episode_in_both_environments_and_the_vector_one_resets_it():
    env = TiltquadEnv("paper-stabilization", changes=SHORT, task=EndsAt(0.3))
    env.reset(seed=0)
    n, done = 0, False
    while not done:
        _, r, terminated, truncated, info = env.step(np.zeros(8))
        n += 1
        done = terminated or truncated
    assert terminated and not truncated and info["outcome"] == "ended_by_task"
    assert info["t"] == pytest.approx(0.3) and n == 30 and r == 1.0
    venv = TiltquadVectorEnv(3, "paper-stabilization", changes=SHORT, task=EndsAt(0.3))
    venv.reset(seed=0)
    for _ in range(30):
        _, rewards, terminated, _, infos = venv.step(np.zeros((3, 8)))
    assert terminated.all() and np.all(rewards == 1.0)
    assert set(infos["reward_terms"]) == {"alive"} and infos["reward_terms"]["alive"].shape == (3,)
    _, rewards, terminated, _, infos = venv.step(np.zeros((3, 8)))  # the autoreset step
    assert not terminated.any() and np.all(rewards == 0.0) and np.all(infos["t"] == 0.0)


def test_the_shipped_task_is_the_default_and_a_bad_task_is_refused():
    env = TiltquadEnv("paper-stabilization", changes=SHORT)
    assert isinstance(env.task, ShippedTask)
    with pytest.raises(ConfigError, match="task: a tiltquad.envs.Task"):
        TiltquadEnv("paper-stabilization", changes=SHORT, task=lambda step, out: None)
    with pytest.raises(ConfigError, match="does not compile"):
        CompiledTask(lambda signals, action, outcome, out: out.foo())
    with pytest.raises(ConfigError, match="distinct"):
        CompiledTask(position_reward, terms=("a", "a"))
    CompiledTask(position_reward, terminated=after_half_a_second)  # both compile for their signatures

    class NotFinite(Task):
        def reward(self, step, out):
            out[:] = np.nan

    env = TiltquadEnv("paper-stabilization", changes=SHORT, task=NotFinite())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="must be finite"):
        env.step(np.zeros(8))


def test_a_task_that_goes_wrong_says_what_in_one_line():
    def typo(signals, action, outcome, out):
        for i in range(signals.shape[0]):
            out[i, 0] = sigals[i, 0]  # noqa: F821

    with pytest.raises(ConfigError, match="NameError: name 'sigals' is not defined"):
        CompiledTask(typo)

    def returns(signals, action, outcome, out):
        return 1.0

    with pytest.raises(ConfigError, match="it returns a value"):
        CompiledTask(returns)
    with pytest.raises(ConfigError, match="a tuple of names"):
        CompiledTask(position_reward, terms="position")

    def past(signals, action, outcome, out):
        for i in range(signals.shape[0]):
            out[i, 1] = signals[i, 40]  # one term, 32 signals: both past their arrays

    env = TiltquadEnv("paper-stabilization", changes=SHORT, task=CompiledTask(past))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="indexed past an array"):
        env.step(np.zeros(8))

    class NoReward(Task):
        terms = ("a",)

    with pytest.raises(ConfigError, match="defines no reward"):
        TiltquadEnv("paper-stabilization", changes=SHORT, task=NoReward())

    class Returns(Task):
        terms = ("a",)

        def reward(self, step, out):
            return -np.sum(step.xi, axis=1)

    class ListEnds(EndsAt):
        def terminated(self, step):
            return [False]

    for task, words in ((Returns(), "returns None; it returned ndarray"), (ListEnds(1.0), "got a list")):
        env = TiltquadEnv("paper-stabilization", changes=SHORT, task=task)
        env.reset(seed=0)
        with pytest.raises(ValueError, match=words):
            env.step(np.zeros(8))
