"""The Gymnasium environments: one episode (:class:`TiltquadEnv`) or many stepped in one call (:class:`TiltquadVectorEnv`).

Both step the same compiled kernel (:func:`tiltquad.envs.step.step_all`) over a typed list of
episodes: the single environment's list holds one. Options: :class:`~tiltquad.envs.spaces.EnvConfig`.
"""

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from ..core.errors import ConfigError
from .episodes import EpisodeMaker, reset_options
from .step import N_REWARD_TERMS, Outcome, first_episode, start_episode, step_all, step_all_parallel, step_range
from .spaces import N_STEP_SIGNALS, env_config
from .tasks import after_task, before_task, check_task, step_data

#: The most copies of a vector environment.
MAX_ENVS = 8192
_TERMINATED = (int(Outcome.STOPPED), int(Outcome.LEFT_BOX), int(Outcome.ENDED_BY_TASK))
_TRUNCATED = (int(Outcome.TIME_UP), int(Outcome.REFERENCE_ENDS))
_RUNNING, _ENDED_BY_TASK = int(Outcome.RUNNING), int(Outcome.ENDED_BY_TASK)


def _spaces(maker):
    action = spaces.Box(-1.0, 1.0, (maker.action_size,), np.float32)
    bound = maker.spec.obs_bound.astype(np.float32)
    observation = spaces.Box(-bound, bound, (maker.observation_size,), np.float32)
    return action, observation


class _Batch:
    """N episodes, their typed list and the buffers the compiled step reads and writes."""

    #: From this many episodes on, a step spreads them over the cores.
    PARALLEL_FROM = 8

    def __init__(self, maker, n, task=None):
        self.maker, self.n = maker, n
        parallel = n >= self.PARALLEL_FROM
        self._kernel = step_all_parallel(n) if parallel else step_all
        self._compiled = step_range if parallel else step_all  # (what the first step may compile)
        d, m = maker.action_size, maker.observation_size
        self.actions = np.zeros((n, d))
        self.active = np.ones(n, dtype=np.bool_)
        self.obs = np.zeros((n, m))
        self.rewards = np.zeros(n)
        self.shipped_terms = np.zeros((n, N_REWARD_TERMS))
        self.outcomes = np.zeros(n, dtype=np.int64)
        self.samples = np.zeros(n, dtype=np.int64)
        self.signals = np.zeros((n, N_STEP_SIGNALS))
        self.task = check_task(task)
        # the terms the environment reports: the kernel's own, or the task's (its reward's sum is the reward)
        self.terms = self.shipped_terms if self.task.shipped else np.zeros((n, len(self.task.terms)))
        self.t = np.zeros(n)
        self._none_ended = np.zeros(n, dtype=np.bool_)
        self._ended = np.zeros(n, dtype=np.bool_)  # a compiled task's ends, written by its fused step
        self.data = step_data(self.t, self.signals, self.actions, self.obs, self.outcomes, self.shipped_terms)
        self.works = [None] * n
        self.list = None
        self._stepped = False

    def start(self, i, rng, start_offset=None):
        """A new episode in slot ``i`` (seeds from ``rng``; its start's offset ``start_offset`` (8,) where
        given); its first observation in ``obs[i]``; its info."""
        from ..core.compile_cache import compile_note

        records, info = self.maker.make(rng, start_offset)
        if self.list is None:
            with compile_note(first_episode, "the environment's start"):
                self.list, self.outcomes[i] = first_episode(*records, self.obs[i])
        else:
            with compile_note(start_episode, "the environment's reset"):
                self.outcomes[i] = start_episode(self.list, i, *records, self.obs[i])
        self.works[i] = records[2]  # the episode's Work: the compiled step writes into these very arrays
        self.samples[i] = 0
        return info

    def step(self, actions, what="action"):
        """Check ``actions`` (N, d) and step the active episodes (one compiled call)."""
        a = np.asarray(actions)
        if a.shape != self.actions.shape:
            raise ValueError(f"{what}: need shape {self.actions.shape}, got {a.shape}")
        if a.dtype.kind not in "biuf" or not np.all(np.isfinite(a)):
            raise ValueError(f"{what}: must be finite real numbers, got {a!r}")
        self.actions[:] = a
        if not self._stepped:
            from ..core.compile_cache import compile_note

            with compile_note(self._compiled, "the environment step"):
                self._step()
            self._stepped = True
        else:
            self._step()

    def _step(self):
        self._kernel(self.list, self.actions, self.active, self.obs, self.rewards, self.shipped_terms, self.outcomes,
                     self.samples, self.signals)
        if self.task.shipped:
            return
        task = self.task
        fused = getattr(task, "fused", None)
        if fused is not None:  # a CompiledTask: its whole step in one compiled call
            try:
                bad = fused(self.samples, self.maker.sample_time, self.t, self.actions, self.signals, self.outcomes,
                            self.terms, self.active, self.rewards, self._ended, _ENDED_BY_TASK, _RUNNING)
            except IndexError as exc:  # its bounds checks: an index past signals (N, 32), action, out (N, terms)
                raise ValueError(f"task: its compiled reward or terminated indexed past an array ({exc}); signals has "
                                 f"{self.signals.shape[1]} columns, out {self.terms.shape[1]} (its terms)") from None
            self._check_finite(bad)
            return
        before_task(self.samples, self.maker.sample_time, self.t, self.actions)
        returned = task.reward(self.data, self.terms)
        if returned is not None:  # a reward returned instead of written: it would pay 0 without a word
            raise ValueError(f"task: {type(task).__name__}.reward(step, out) writes its terms into out and returns "
                             f"None; it returned {type(returned).__name__}")
        ended = task.terminated(self.data)
        if ended is None:
            ended = self._none_ended
        elif not (isinstance(ended, np.ndarray) and ended.shape == (self.n,) and ended.dtype == np.bool_):
            what = (f"{ended.dtype} array of shape {ended.shape}" if isinstance(ended, np.ndarray)
                    else type(ended).__name__)
            raise ValueError(f"task: {type(task).__name__}.terminated(step) must return a numpy bool array of shape "
                             f"({self.n},) (or None), got a {what}")
        self._check_finite(after_task(self.terms, self.active, self.rewards, ended, self.outcomes, _ENDED_BY_TASK,
                                      _RUNNING))

    def _check_finite(self, bad):
        """Raise for the term :func:`~tiltquad.envs.tasks.after_task` found not finite (``bad`` >= 0)."""
        if bad >= 0:
            i, j = divmod(bad, self.terms.shape[1])
            raise ValueError(f"task: its reward's term {self.task.terms[j]!r} is {self.terms[i, j]} for episode {i}; "
                             "a reward must be finite (a learner stores it as float32 and its loss turns NaN)")


class TiltquadEnv(gymnasium.Env):
    """The tilt-rotor aerial manipulator of a scenario as a Gymnasium environment.

    A step holds the action for ``action_repeat`` samples of the scenario's loop. ``info`` at reset:
    ``episode_seed`` (the run's seed: with ``start_spread`` zero, ``run_scenario(scenario,
    rng=np.random.default_rng(seed))`` is this episode under the scenario's own controller),
    ``randomized`` (the drawn fields) and ``start_offset`` (8,) (the offset added to the plant's start,
    m and rad); at each step: ``t`` (s), ``outcome`` (:class:`~tiltquad.envs.step.Outcome` name) and
    ``reward_terms`` (the task's terms by name).

    Parameters
    ----------
    scenario : str, path or tiltquad.config.Scenario
        A shipped scenario's name, a TOML file, or a scenario.
    render_mode : None
        No rendering (the episode's states are in :meth:`state`).
    task : tiltquad.envs.tasks.Task, optional
        What the environment pays and when it ends an episode (default
        :class:`~tiltquad.envs.tasks.ShippedTask`).
    **options
        :class:`~tiltquad.envs.spaces.EnvConfig`'s fields (``action``, ``action_repeat`` ...).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="paper-tracking", render_mode=None, task=None, **options):
        if render_mode is not None:
            raise ConfigError(f"render_mode: these environments do not render, got {render_mode!r}")
        self.config = env_config(**options)
        self.maker = EpisodeMaker(scenario, self.config)
        self.action_space, self.observation_space = _spaces(self.maker)
        self._batch = _Batch(self.maker, 1, task)
        self.task = self._batch.task
        self._done = True
        self._ended_at_reset = None

    def reset(self, *, seed=None, options=None):
        """Gymnasium's reset; ``options={"start_offset": (8,)}`` starts this episode at the scenario's start
        plus that offset (m, rad) in place of a draw within ``start_spread`` (:func:`reset_options`)."""
        offset = reset_options(options)
        super().reset(seed=seed)
        info = self._batch.start(0, self.np_random, offset)
        outcome = int(self._batch.outcomes[0])
        # an episode that ends at its first sample (a drawn start below the ground, say) is still an
        # episode: its first step reports how it ended, as the vector env's autoreset does
        self._ended_at_reset = outcome if outcome != int(Outcome.RUNNING) else None
        self._done = False
        info["outcome"] = Outcome(outcome).name.lower()
        return self._batch.obs[0].astype(np.float32), info

    def step(self, action):
        if self._done:
            raise RuntimeError("step: the episode has ended (or not begun); call reset()")
        batch = self._batch
        a = np.asarray(action)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action: need shape {self.action_space.shape}, got {a.shape}")
        if self._ended_at_reset is not None:
            outcome, self._ended_at_reset, self._done = self._ended_at_reset, None, True
            info = {"t": float(batch.samples[0]) * self.maker.sample_time, "outcome": Outcome(outcome).name.lower(),
                    "reward_terms": dict.fromkeys(batch.task.terms, 0.0)}
            return batch.obs[0].astype(np.float32), 0.0, outcome in _TERMINATED, outcome in _TRUNCATED, info
        batch.step(a[None], "action")
        outcome = int(batch.outcomes[0])
        self._done = outcome != int(Outcome.RUNNING)
        info = {"t": float(batch.samples[0]) * self.maker.sample_time, "outcome": Outcome(outcome).name.lower(),
                "reward_terms": dict(zip(batch.task.terms, batch.terms[0].tolist()))}
        return (batch.obs[0].astype(np.float32), float(batch.rewards[0]), outcome in _TERMINATED,
                outcome in _TRUNCATED, info)

    def state(self):
        """``(t, xi, dxi)``: the time (s) and the true state (8,) + (8,) (m, rad; m/s, rad/s) of the
        current sample (copies)."""
        work = self._batch.works[0]
        return float(self._batch.samples[0]) * self.maker.sample_time, work.xi.copy(), work.dxi.copy()


class TiltquadVectorEnv(VectorEnv):
    """``num_envs`` episodes of one scenario stepped in one compiled call (Gymnasium's vector API).

    Autoreset is Gymnasium's ``NEXT_STEP`` by default: the step after an episode ends resets it (that
    copy's action is ignored, its reward is 0), drawing its start. With ``autoreset_mode=AutoresetMode.SAME_STEP``
    (Gymnasium's ``SAME_STEP``, what Stable-Baselines3 expects: :mod:`tiltquad.envs.sb3`) the step that
    ends an episode resets it at once: its observation is the new episode's first, and
    ``infos["final_obs"]`` (N, n) holds the last observation of each ended one (``infos["_final_obs"]``
    marks them). ``reset(options={"start_offset": ...})``
    sets the starts of that reset only ((8,) for every copy, or (N, 8)). ``reset(seed=s)`` seeds copy ``i`` with ``s + i``, as
    Gymnasium's own vector environments do, so copy ``i`` runs the episodes of a
    :class:`TiltquadEnv` reset with seed ``s + i``. Randomised fields (``randomize``) are drawn
    per copy and per episode. ``infos``: ``t`` (N,) s, ``outcome`` (N,) and ``reward_terms`` (the task's terms by
    name, (N,) each). ``task`` as :class:`TiltquadEnv`'s: called once per step for every copy at once.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs=16, scenario="paper-tracking", render_mode=None, task=None,
                 autoreset_mode=AutoresetMode.NEXT_STEP, **options):
        if render_mode is not None:
            raise ConfigError(f"render_mode: these environments do not render, got {render_mode!r}")
        modes = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            mode = None
        if mode not in modes:
            raise ConfigError(f"autoreset_mode: one of {', '.join(repr(m.value) for m in modes)}, got {autoreset_mode!r}")
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self._same_step = mode == AutoresetMode.SAME_STEP
        if int(num_envs) != num_envs or num_envs < 1:
            raise ConfigError(f"num_envs: must be a whole number >= 1, got {num_envs!r}")
        if num_envs > MAX_ENVS:
            raise ConfigError(f"num_envs: at most {MAX_ENVS} copies in one vector env (each holds its own loop state "
                              f"and logs; measured: 100,000 took 6 GB and 8 minutes to reset), got {num_envs}")
        self.num_envs = int(num_envs)
        self.config = env_config(**options)
        self.maker = EpisodeMaker(scenario, self.config)
        self.single_action_space, self.single_observation_space = _spaces(self.maker)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self._batch = _Batch(self.maker, self.num_envs, task)
        self.task = self._batch.task
        self._rngs = None
        self._ended = np.zeros(self.num_envs, dtype=np.bool_)
        self._pending = np.zeros(self.num_envs, dtype=np.bool_)

    def reset(self, *, seed=None, options=None):
        from gymnasium.utils import seeding

        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: need {self.num_envs} seeds, got {len(seeds)}")
        offsets = reset_options(options, self.num_envs)  # checked before any copy starts
        if self._rngs is None or seed is not None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        infos = [self._batch.start(i, self._rngs[i], None if offsets is None else offsets[i])
                 for i in range(self.num_envs)]
        # an episode that ends at its first sample is reported by the first step (as TiltquadEnv does),
        # and autoreset at the step after
        self._ended[:] = False
        self._pending[:] = self._batch.outcomes != int(Outcome.RUNNING)
        info = {"episode_seed": np.array([i["episode_seed"] for i in infos], dtype=np.int64),
                "start_offset": np.array([i["start_offset"] for i in infos])}
        return self._batch.obs.astype(np.float32), info

    def step(self, actions):
        batch = self._batch
        if batch.list is None:
            raise RuntimeError("step: call reset() first")
        restart = np.flatnonzero(self._ended)
        pending = np.flatnonzero(self._pending)  # ended at their start: this step reports how
        batch.active[:] = ~(self._ended | self._pending)
        batch.step(actions, "actions")
        for i in pending:
            batch.rewards[i] = 0.0
            batch.terms[i] = 0.0
        for i in restart:
            batch.start(i, self._rngs[i])
            batch.rewards[i] = 0.0
            batch.terms[i] = 0.0
        outcomes = batch.outcomes
        terminated, truncated = np.isin(outcomes, _TERMINATED), np.isin(outcomes, _TRUNCATED)
        terminated[restart] = truncated[restart] = False
        self._pending[:] = False
        self._pending[restart] = outcomes[restart] != int(Outcome.RUNNING)  # restarted into an end: next step
        self._ended[:] = terminated | truncated
        infos = {"t": batch.samples * self.maker.sample_time, "outcome": outcomes.copy(),
                 "reward_terms": {name: batch.terms[:, j].copy() for j, name in enumerate(batch.task.terms)}}
        if self._same_step:  # the ended copies start again now; their last observations go in the infos
            ended = np.flatnonzero(self._ended)
            infos["final_obs"], infos["_final_obs"] = batch.obs.astype(np.float32), self._ended.copy()
            for i in ended:
                batch.start(i, self._rngs[i])
            self._pending[ended] = outcomes[ended] != int(Outcome.RUNNING)  # restarted into an end: next step
            self._ended[:] = False
        return batch.obs.astype(np.float32), batch.rewards.copy(), terminated, truncated, infos
