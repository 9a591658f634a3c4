"""Learning tasks: what an environment pays and when it ends an episode, on top of its scenario's flight.

A task reads one record of the step just taken, :class:`StepData`, batched over the episodes the call
stepped (the single environment: one row), and writes its reward's terms; their sum is the reward. It may
end episodes of its own (``terminated``), beside the ends the loop itself reports (a crash, leaving the
box, the scenario's time up). Three ways to write one, one rule for all:

- :class:`ShippedTask`: the reward of :data:`~tiltquad.envs.spaces.REWARD`, computed inside the compiled
  step (the default; no Python runs per step).
- a subclass of :class:`Task` with Python methods on the batch's numpy arrays (vectorised over episodes);
- :class:`CompiledTask`: plain functions of a declared signature (:data:`REWARD_SIGNATURE`) that Numba
  compiles when the environment is made, called once per step for every episode at once.

``gymnasium.make("tiltquad/Hover-v0", task=MyTask())``; ``examples/env_task.py`` adds one.
"""

from typing import NamedTuple

import numpy as np

from ..core.errors import ConfigError
from ..core.kernel import kernel
from .spaces import REWARD, STEP_SIGNALS


class StepData(NamedTuple):
    """The step just taken, batched: N rows, one per episode of the call (views of the environment's own
    buffers: read them, do not keep them past the step).

    ``t`` (N,) s: the time at the step's end; ``signals`` (N, S): :data:`~tiltquad.envs.spaces.STEP_SIGNALS`
    side by side (the true state ``xi``, ``dxi`` (m, rad; m/s, rad/s) and the reference ``x1d``, ``dx1d`` at
    that sample), also as named views ``xi``, ``dxi``, ``x1d``, ``dx1d`` (N, 8); ``action`` (N, d) the
    action as applied (clipped to [-1, 1]); ``observation`` (N, n) the observation after the step;
    ``outcome`` (N,) int64 :class:`~tiltquad.envs.step.Outcome` codes of the loop; ``shipped`` (N, 7) the
    shipped reward's terms (:data:`~tiltquad.envs.spaces.REWARD`)."""

    t: np.ndarray
    signals: np.ndarray
    xi: np.ndarray
    dxi: np.ndarray
    x1d: np.ndarray
    dx1d: np.ndarray
    action: np.ndarray
    observation: np.ndarray
    outcome: np.ndarray
    shipped: np.ndarray


@kernel
def before_task(samples, dt, t, actions):
    """What a task reads besides the kernel's buffers: the time (N,) s of each episode's sample, and the
    actions (N, d) as applied (clipped in place: the step clipped its own copy)."""
    for i in range(samples.shape[0]):
        t[i] = samples[i] * dt
        for j in range(actions.shape[1]):
            actions[i, j] = min(max(actions[i, j], -1.0), 1.0)


@kernel
def after_task(terms, active, rewards, ended, outcomes, ended_code, running_code):
    """Sum each stepped episode's terms (N, T) into its reward and end those of ``ended`` (N,) bool still
    running (outcome ``ended_code``); returns the flat index of the first term that is not finite (-1: none)."""
    for i in range(terms.shape[0]):
        if not active[i]:
            continue
        total = 0.0
        for j in range(terms.shape[1]):
            v = terms[i, j]
            if not np.isfinite(v):
                return i * terms.shape[1] + j
            total += v
        rewards[i] = total
        if ended[i] and outcomes[i] == running_code:
            outcomes[i] = ended_code
    return -1


def step_data(t, signals, action, observation, outcome, shipped):
    """A :class:`StepData` of the environment's buffers (views: made once, valid for every step)."""
    cols, at = {}, 0
    for name, term in STEP_SIGNALS.items():
        cols[name] = signals[:, at:at + term.size]
        at += term.size
    return StepData(t, signals, cols["xi"], cols["dxi"], cols["x1d"], cols["dx1d"], action, observation, outcome,
                    shipped)


class Task:
    """A learning task: the template. A subclass names its reward's terms and fills them.

    Attributes
    ----------
    terms : tuple of str
        The reward's terms, in order (``info["reward_terms"]`` names them); the reward is their sum.
    shipped : bool
        True only for :class:`ShippedTask`, whose terms the compiled step computes itself.
    """

    terms = ("reward",)
    shipped = False

    def reward(self, step, out):
        """Write the reward's terms of every row of ``step`` (:class:`StepData`) into ``out`` (N, len(terms)).
        Rows of episodes that did not step this call are ignored. Keep ending an episode early unrewarding:
        a running step that can pay less than 0 teaches a policy to end its episodes."""
        raise NotImplementedError

    def terminated(self, step):
        """``(N,)`` bool: the episodes this task ends now (beside the loop's own ends), or None for none."""
        return None


class ShippedTask(Task):
    """The reward of :data:`~tiltquad.envs.spaces.REWARD` (weights: the ``reward`` option), computed in the
    compiled step, and no ends of its own: every environment's default."""

    terms = tuple(REWARD)
    shipped = True

    def reward(self, step, out):
        out[:] = step.shipped


#: A compiled task's reward: ``reward(signals (N, 32), action (N, d), outcome (N,) int64, out (N, T))``, and
#: its termination: ``terminated(signals, action, outcome, ended (N,) bool)`` (set ``ended[i]`` to end
#: episode ``i``). ``signals``' columns: :data:`~tiltquad.envs.spaces.STEP_SIGNALS` (xi 0-7, dxi 8-15,
#: x1d 16-23, dx1d 24-31).
REWARD_SIGNATURE = "void(float64[:, ::1], float64[:, ::1], int64[::1], float64[:, ::1])"
TERMINATED_SIGNATURE = "void(float64[:, ::1], float64[:, ::1], int64[::1], boolean[::1])"


class CompiledTask(Task):
    """A task of plain functions that Numba compiles for the declared signatures (:data:`REWARD_SIGNATURE`,
    :data:`TERMINATED_SIGNATURE`) when the task is made; each call covers every episode of the step.

    Parameters
    ----------
    reward : callable
        ``reward(signals, action, outcome, out)``, written as Numba's ``nopython`` mode takes it (loops over
        rows, numpy's functions), or already a Numba function. It writes ``out`` and returns nothing.
    terms : tuple of str
        Its terms' names (``out``'s columns).
    terminated : callable, optional
        ``terminated(signals, action, outcome, ended)``.
    checked : bool
        Bounds checks (default): an index past an array raises, and the step says so, where unchecked code
        would read or write the memory beside it. They cost nothing measurable here (``bench/bench_env.py``).
    """

    def __init__(self, reward, terms=("reward",), terminated=None, checked=True):
        import numba

        if not callable(reward) or (terminated is not None and not callable(terminated)):
            raise ConfigError("task: CompiledTask needs functions for reward (and terminated)")
        self.terms = check_terms(terms)
        self.checked = bool(checked)

        def compiled(fn, signature, what):
            py = getattr(fn, "py_func", fn)  # a Numba function: compiled again for the declared signature
            try:  # bounds checked (an index past an array raises, as a compiled controller's does), 1/0 is inf
                return numba.njit(signature, cache=False, boundscheck=self.checked, error_model="numpy")(py)
            except Exception as exc:  # Numba's typing errors: the user's function, named, with Numba's reason
                raise ConfigError(f"task: {what} ({getattr(py, '__name__', py)!r}) does not compile for "
                                  f"{signature}: {_numba_reason(exc)}") from None

        self._reward = compiled(reward, REWARD_SIGNATURE, "reward")
        self._terminated = None if terminated is None else compiled(terminated, TERMINATED_SIGNATURE, "terminated")
        self._ended = None
        self.fused = _fuse(self._reward, self._terminated)

    def reward(self, step, out):
        self._reward(step.signals, step.action, step.outcome, out)

    def terminated(self, step):
        if self._terminated is None:
            return None
        if self._ended is None or self._ended.shape[0] != step.outcome.shape[0]:
            self._ended = np.zeros(step.outcome.shape[0], dtype=np.bool_)
        self._ended.fill(False)
        self._terminated(step.signals, step.action, step.outcome, self._ended)
        return self._ended


def _fuse(reward, terminated):
    """One compiled call for a compiled task's whole step (:func:`before_task`, its functions, :func:`after_task`):
    the environment's step then dispatches once, not four times (a single environment's step rate with a
    compiled task, over the shipped reward's: 0.74 with numpy around the calls, 0.90 with four compiled calls,
    0.99-1.02 fused, bounds checks included; ``bench/bench_env.py``)."""
    import numba

    ends = terminated is not None
    end = terminated if ends else reward  # (not called without ends: any function of the right name)

    @numba.njit(cache=False, error_model="numpy")
    def fused(samples, dt, t, actions, signals, outcomes, terms, active, rewards, ended, ended_code, running_code):
        before_task(samples, dt, t, actions)
        reward(signals, actions, outcomes, terms)
        ended[:] = False
        if ends:
            end(signals, actions, outcomes, ended)
        return after_task(terms, active, rewards, ended, outcomes, ended_code, running_code)

    return fused


def _numba_reason(exc):
    """The line of a Numba compile error that says what is wrong (``NameError: name 'sigals' is not defined``,
    ``Unknown attribute 'foo' ...``): the one after its pipeline's banner."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip() and not line.startswith("Failed in")]
    reason = lines[0][:200] if lines else type(exc).__name__
    if "to none" in reason:  # a value returned from a function of a void signature
        reason += " (it returns a value: it must write into its last argument and return nothing)"
    return reason


def check_terms(terms):
    """A task's terms: a tuple or list of distinct non-empty names (a string alone is refused: ``"alive"`` would be
    five terms named a, l, i, v, e)."""
    if isinstance(terms, str) or not isinstance(terms, (tuple, list)):
        raise ConfigError(f"task: terms must be a tuple of names, e.g. ('alive',), got {terms!r}")
    terms = tuple(terms)
    if not terms or not all(isinstance(t, str) and t for t in terms) or len(set(terms)) != len(terms):
        raise ConfigError(f"task: terms must be distinct non-empty names, got {terms!r}")
    return terms


def check_task(task):
    """The task of an environment's ``task`` option (None: :class:`ShippedTask`); ConfigError otherwise."""
    if task is None:
        return ShippedTask()
    if not isinstance(task, Task):
        raise ConfigError(f"task: a tiltquad.envs.Task (a subclass with reward(step, out), or a CompiledTask), got "
                          f"{type(task).__name__}")
    if type(task).reward is Task.reward:
        raise ConfigError(f"task: {type(task).__name__} defines no reward(self, step, out), the method a task writes "
                          "its terms with")
    check_terms(task.terms)
    return task
