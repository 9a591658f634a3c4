"""The vector environment as Stable-Baselines3 takes it: :class:`TiltquadSB3VecEnv`, an SB3 ``VecEnv``.

SB3 does not take Gymnasium's vector API (``TiltquadVectorEnv`` is refused as "not a Gymnasium
environment"), and its own vector API resets an ended copy in the step that ends it, with the last
observation in that copy's info (``terminal_observation``) and ``TimeLimit.truncated`` saying that the
episode was cut off rather than ended. This adapter runs :class:`~tiltquad.envs.TiltquadVectorEnv` in
Gymnasium's ``SAME_STEP`` autoreset and translates: every copy in one compiled call, as there.

Needs the ``rl`` extra (``pip install 'tiltquad[rl]'``: Stable-Baselines3, and PyTorch with it).
"""

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv
except ImportError as exc:  # the extra is optional: say which one it is
    raise ImportError("tiltquad.envs.sb3 needs Stable-Baselines3: pip install 'tiltquad[rl]'") from exc

from gymnasium.vector import AutoresetMode

from .env import TiltquadVectorEnv


class TiltquadSB3VecEnv(VecEnv):
    """``num_envs`` copies of a scenario's environment for Stable-Baselines3 (``PPO("MlpPolicy", env)``).

    Parameters are :class:`~tiltquad.envs.TiltquadVectorEnv`'s (``scenario``, ``task``, and the options of
    :class:`~tiltquad.envs.spaces.EnvConfig`: ``action_mode``, ``action_repeat``, ``randomize``, ...). Seeds
    as SB3 gives them (``env.seed(s)``: copy ``i`` gets ``s + i`` at the next reset, as the vector env's
    ``reset(seed=s)`` does); ``env.set_options({"start_offset": ...})`` likewise. Observations are float32
    (N, n), rewards float32 (N,), ``dones`` (N,) bool; each info holds ``t`` (s), ``outcome``
    (:class:`~tiltquad.envs.Outcome`) and the task's reward terms by name.
    """

    def __init__(self, num_envs=8, scenario="paper-tracking", task=None, **options):
        self.venv = TiltquadVectorEnv(num_envs, scenario, task=task, autoreset_mode=AutoresetMode.SAME_STEP,
                                      **options)
        super().__init__(self.venv.num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions = None

    def reset(self):
        seeds = self._seeds
        seed = None if seeds[0] is None else [int(s) for s in seeds]
        options = self._options[0] or None  # (the vector env takes one options dict for every copy)
        obs, info = self.venv.reset(seed=seed, options=options)
        self.reset_infos = [{"episode_seed": int(info["episode_seed"][i]), "start_offset": info["start_offset"][i]}
                            for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        terms = info["reward_terms"]
        infos = []
        for i in range(self.num_envs):
            entry = {"t": float(info["t"][i]), "outcome": int(info["outcome"][i]),
                     "reward_terms": {name: float(v[i]) for name, v in terms.items()}}
            if dones[i]:
                entry["terminal_observation"] = info["final_obs"][i]
                entry["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos.append(entry)
        return obs, rewards.astype(np.float32), dones, infos

    def close(self):
        self.venv.close()

    # --- what SB3 asks of the copies: they are one environment here, so attributes are the vector env's ---
    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError(f"set_attr: the copies share one compiled environment; {attr_name!r} cannot be set per "
                             "copy (make a new environment instead)")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"env_method: the copies share one compiled environment; call "
                             f"env.venv.{method_name}(...) on the vector environment instead")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))
