"""The environments' step in compiled code: many episodes advanced in one call, each on the simulation's loop.

An :class:`Episode` is a run of the compiled loop (:mod:`tiltquad.sim.compiled`: its records,
its :class:`~tiltquad.sim.workspace.Work`, logs of one step's samples) with what the environment
adds: the action's map (:class:`ActionMap`), the observation's and reward's options
(:class:`StepSpec`), a clock and the last action. Episodes live in a Numba typed list, so one
call steps them all (:func:`step_all`) with no Python per episode; the single environment is a
list of one. The episode's loop is the simulation's own (:func:`~tiltquad.sim.compiled.run_samples`, held as
a first-class function): nothing of the plant, the controller or the actuators is written here again.
"""

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba.typed import List

from ..core.kernel import kernel
from ..core.rotations import euler_matrix
from ..core.status import Stop


class Outcome(IntEnum):
    """How an episode stands after a step (the compiled step's return code)."""

    RUNNING = 0
    TIME_UP = 1       # the scenario's duration reached: truncated
    STOPPED = 2       # the loop stopped (crash, divergence, singularity, failed control): terminated
    LEFT_BOX = 3      # the position error passed max_position_error: terminated
    REFERENCE_ENDS = 4  # the reference ends early: truncated
    ENDED_BY_TASK = 5  # the task's terminated() ended it: terminated (set by the environment, not the kernel)


_RUNNING, _TIME_UP, _STOPPED = int(Outcome.RUNNING), int(Outcome.TIME_UP), int(Outcome.STOPPED)
_LEFT_BOX, _REF_ENDS = int(Outcome.LEFT_BOX), int(Outcome.REFERENCE_ENDS)
_STOP_REFERENCE = int(Stop.REFERENCE_ENDS)
#: Entries of :data:`~tiltquad.envs.spaces.REWARD`, in order (the kernel writes them so).
N_REWARD_TERMS = 7


class ActionMap(NamedTuple):
    """``command = offset + scale * clip(a, -1, 1)`` (d,) and the loop's mode for it."""

    mode: int
    offset: np.ndarray
    scale: np.ndarray


class StepSpec(NamedTuple):
    """A step's samples (``repeat``), the observation's options, the reward's weights (7,), in
    :data:`~tiltquad.envs.spaces.REWARD` order, the scales (3,) of its error terms (m, rad, rad:
    :data:`~tiltquad.envs.spaces.ERROR_SCALES`), the log table's columns of the saturation flags
    (``sat_from .. sat_to``: sat_w, sat_alpha, sat_tau side by side; :func:`~tiltquad.sim.result.log_columns`)
    and the bound (n,) of each observation entry (:func:`~tiltquad.envs.spaces.observation_bounds`)."""

    repeat: int
    horizon: int
    previous_action: bool
    max_position_error: float
    weights: np.ndarray
    scales: np.ndarray
    sat_from: int
    sat_to: int
    obs_bound: np.ndarray


@kernel(inline=True)
def _tolerance_cost(e2, scale):
    """``1 - exp(-e2 / scale^2)`` of a squared error ``e2``: in [0, 1], 1 for an error that is not finite."""
    if not e2 < np.inf:  # inf and NaN: a state that blew up costs the most, never a NaN or an overflow
        return 1.0
    return 1.0 - np.exp(-e2 / (scale * scale))


#: ``Episode.clock`` by name: the current sample, the episode's outcome, the loop's stop code
CLOCK_SAMPLE, CLOCK_OUTCOME, CLOCK_CODE = 0, 1, 2
N_CLOCK = 3


class Episode(NamedTuple):
    """One episode as :func:`step_all` holds it: its :class:`~tiltquad.sim.records.Run`, the log table
    of a step's samples and :class:`~tiltquad.sim.workspace.Work`, the action's map and the step's
    options; ``clock`` int64 (3,): the current sample, the outcome, the loop's stop code
    (``CLOCK_*``); ``action`` (d,): the last action (clipped); ``loop``: the simulation's loop as a
    first-class function (:func:`~tiltquad.sim.stepped.loop_pointer`: called through it, not linked in)."""

    run: tuple
    logs: np.ndarray
    work: tuple
    actions: ActionMap
    spec: StepSpec
    clock: np.ndarray
    action: np.ndarray
    loop: object


@kernel(inline=True)
def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@kernel(inline=True)
def observe_into(ep, obs):
    """The observation of ``ep`` at its current sample into ``obs`` (n,): see
    :data:`~tiltquad.envs.spaces.OBSERVATION`."""
    work, ref, spec = ep.work, ep.run.ref, ep.spec
    xm, dxm = work.xm, work.dxm
    k = ep.clock[CLOCK_SAMPLE]
    last = ref.valid - 1
    kr = min(k, last)
    x1d, dx1d = ref.x1d, ref.dx1d
    R = euler_matrix(xm[3], xm[4], xm[5])
    n = 0
    for i in range(3):  # the position and velocity errors in F_W
        obs[n] = x1d[kr, i] - xm[i]
        obs[n + 3] = dx1d[kr, i] - dxm[i]
        n += 1
    n += 3
    for block in range(2):  # the same in F_B: R^T (d - m)
        src, dst = (xm, x1d) if block == 0 else (dxm, dx1d)
        for i in range(3):
            v = 0.0
            for j in range(3):
                v += R[j][i] * (dst[kr, j] - src[j])
            obs[n] = v
            n += 1
    for i in range(3, 6):
        obs[n] = _wrap(x1d[kr, i] - xm[i]) if i == 5 else x1d[kr, i] - xm[i]
        n += 1
    for i in range(3, 6):
        obs[n] = dx1d[kr, i] - dxm[i]
        n += 1
    for i in range(3):
        obs[n] = R[2][i]
        n += 1
    for i in range(6, 8):
        obs[n] = x1d[kr, i] - xm[i]
        n += 1
    for i in range(6, 8):
        obs[n] = dx1d[kr, i] - dxm[i]
        n += 1
    for j in range(1, spec.horizon + 1):
        ka = min(k + j * spec.repeat, last)
        for i in range(3):
            v = 0.0
            for m in range(3):
                v += R[m][i] * (x1d[ka, m] - x1d[kr, m])
            obs[n] = v
            n += 1
        for i in range(3, 8):
            obs[n] = x1d[ka, i] - x1d[kr, i]
            n += 1
    if spec.previous_action:
        for i in range(ep.action.shape[0]):
            obs[n] = ep.action[i]
            n += 1
    bound = spec.obs_bound
    for i in range(n):  # inside the space, and finite: a NaN of a state that blew up is 0
        v = obs[i]
        obs[i] = 0.0 if v != v else min(max(v, -bound[i]), bound[i])


@kernel(inline=True)
def _begin(run, logs, work, actions, spec, loop, obs):
    """A new :class:`Episode` of these records (``work`` fresh: :func:`~tiltquad.sim.workspace.new_work`),
    sample 0 sensed and observed into ``obs``; returns it and its :class:`Outcome` (RUNNING unless the
    initial state already stops the loop)."""
    ep = Episode(run, logs, work, actions, spec, np.zeros(N_CLOCK, dtype=np.int64), np.zeros(actions.offset.shape[0]),
                 loop)
    code, done = loop(run, logs, work, np.int64(0), np.int64(0), np.bool_(True), actions.mode, actions.offset)
    observe_into(ep, obs)
    if code != 0:
        ep.clock[CLOCK_OUTCOME], ep.clock[CLOCK_CODE] = _STOPPED, code
    return ep, ep.clock[CLOCK_OUTCOME]


@kernel
def first_episode(run, logs, work, actions, spec, loop, obs):
    """Begin an episode (:func:`_begin`) in a new typed list: ``(list, outcome)``. The list is made in
    compiled code, so its methods are compiled once and cached."""
    ep, outcome = _begin(run, logs, work, actions, spec, loop, obs)
    episodes = List()
    episodes.append(ep)
    return episodes, outcome


@kernel
def start_episode(episodes, i, run, logs, work, actions, spec, loop, obs):
    """Begin an episode in slot ``i`` of ``episodes`` (appended when ``i`` is its length): its outcome."""
    ep, outcome = _begin(run, logs, work, actions, spec, loop, obs)
    if i == len(episodes):
        episodes.append(ep)
    else:
        episodes[i] = ep
    return outcome


@kernel
def step_episode(ep, action, obs, terms, signals):
    """One environment step of ``ep``: the action (d,) mapped and held over ``spec.repeat`` samples of
    the loop, then the observation (n,), the reward's terms (7,) and the signals a task reads (32,:
    :data:`~tiltquad.envs.spaces.STEP_SIGNALS`). Returns the :class:`Outcome`."""
    amap, spec, work, clock = ep.actions, ep.spec, ep.work, ep.clock
    d = action.shape[0]
    command = np.empty(d)
    effort = 0.0
    for i in range(d):
        a = min(max(action[i], -1.0), 1.0)
        ep.action[i] = a
        command[i] = amap.offset[i] + amap.scale[i] * a
        effort += a * a
    k0 = clock[CLOCK_SAMPLE]
    n_steps = ep.run.step.n_steps
    k1 = min(k0 + spec.repeat, n_steps)
    code, done = ep.loop(ep.run, ep.logs, work, k0, k1, np.bool_(True), amap.mode, command)
    # the fraction of actuator commands at a limit over the samples this step controlled
    logs = ep.logs
    n_rows = logs.shape[0]
    at_limit = 0.0
    for k in range(k0, done):
        row = k % n_rows
        for i in range(spec.sat_from, spec.sat_to):
            at_limit += logs[row, i]
    limit_fraction = at_limit / max(1, done - k0) / (spec.sat_to - spec.sat_from)
    outcome = _RUNNING
    if code == 0:
        clock[CLOCK_SAMPLE] = k1
        if k1 >= n_steps:
            outcome = _TIME_UP
    else:
        clock[CLOCK_SAMPLE] = done
        clock[CLOCK_CODE] = code
        outcome = _REF_ENDS if code == _STOP_REFERENCE else _STOPPED
    observe_into(ep, obs)
    # the reward's errors: the true state (work.xi, dxi of the last sample sensed) against the reference
    xi, x1d, kr = work.xi, ep.run.ref.x1d, min(clock[CLOCK_SAMPLE], ep.run.ref.valid - 1)
    dx1d = ep.run.ref.dx1d
    for i in range(8):  # STEP_SIGNALS' order: xi, dxi, x1d, dx1d
        signals[i] = xi[i]
        signals[8 + i] = work.dxi[i]
        signals[16 + i] = x1d[kr, i]
        signals[24 + i] = dx1d[kr, i]
    e_pos = 0.0
    for i in range(3):
        e_pos += (x1d[kr, i] - xi[i]) ** 2
    e_att = (x1d[kr, 3] - xi[3]) ** 2 + (x1d[kr, 4] - xi[4]) ** 2 + _wrap(x1d[kr, 5] - xi[5]) ** 2
    e_q = (x1d[kr, 6] - xi[6]) ** 2 + (x1d[kr, 7] - xi[7]) ** 2
    if outcome == _RUNNING and (not np.isfinite(e_pos) or e_pos > spec.max_position_error ** 2):
        outcome = _LEFT_BOX
    wt, sc = spec.weights, spec.scales
    terms[0] = wt[0]
    terms[1] = -wt[1] * _tolerance_cost(e_pos, sc[0])
    terms[2] = -wt[2] * _tolerance_cost(e_att, sc[1])
    terms[3] = -wt[3] * _tolerance_cost(e_q, sc[2])
    terms[4] = -wt[4] * effort / max(1, d)
    terms[5] = -wt[5] * min(1.0, limit_fraction)
    terms[6] = -wt[6] if (outcome == _STOPPED or outcome == _LEFT_BOX) else 0.0
    clock[CLOCK_OUTCOME] = outcome
    return outcome


@kernel(inline=True)
def _step_one(episodes, i, actions, obs, rewards, terms, outcomes, samples, signals):
    ep = episodes[i]
    outcomes[i] = step_episode(ep, actions[i], obs[i], terms[i], signals[i])
    total = 0.0
    for j in range(terms.shape[1]):
        total += terms[i, j]
    rewards[i] = total
    samples[i] = ep.clock[CLOCK_SAMPLE]


@kernel
def step_all(episodes, actions, active, obs, rewards, terms, outcomes, samples, signals):
    """:func:`step_episode` for every episode ``i`` with ``active[i]``: actions (N, d), observations
    (N, n), rewards (N,), reward terms (N, 7), outcomes (N,), current samples (N,) int64 and the signals
    a task reads (N, 32)."""
    for i in range(len(episodes)):
        if active[i]:
            _step_one(episodes, i, actions, obs, rewards, terms, outcomes, samples, signals)


@kernel(nogil=True)
def step_range(episodes, lo, hi, actions, active, obs, rewards, terms, outcomes, samples, signals):
    """:func:`step_all` for the episodes ``lo .. hi - 1``, the interpreter released: threads step disjoint
    ranges at once (:func:`step_all_parallel`; each episode is independent: the same results)."""
    for i in range(lo, hi):
        if active[i]:
            _step_one(episodes, i, actions, obs, rewards, terms, outcomes, samples, signals)


class ParallelStep:
    """:func:`step_all` with the episodes spread over ``workers`` threads, each stepping a range of them
    (:func:`step_range`). A Numba parfor did this before; it compiled the whole step again under its own
    flags (28-42 s cold) where threads reuse the one compiled range step."""

    def __init__(self, n, workers=None):
        import os
        from concurrent.futures import ThreadPoolExecutor

        workers = max(1, min(int(workers or os.cpu_count() or 1), n))
        edges = [n * j // workers for j in range(workers + 1)]
        self.ranges = [(edges[j], edges[j + 1]) for j in range(workers)]
        self._pool = ThreadPoolExecutor(workers - 1, thread_name_prefix="tiltquad-env") if workers > 1 else None

    def __call__(self, episodes, *arrays):
        futures = [self._pool.submit(step_range, episodes, lo, hi, *arrays) for lo, hi in self.ranges[1:]]
        lo, hi = self.ranges[0]
        step_range(episodes, lo, hi, *arrays)  # (this thread takes the first range)
        for future in futures:
            future.result()


def step_all_parallel(n, workers=None):
    """A :class:`ParallelStep` for ``n`` episodes: called as :func:`step_all` is."""
    return ParallelStep(n, workers)
