"""The Gymnasium environments: the API checker, determinism (single and vector), a zero residual that is
the controller's own run, what each action mode means physically, autoreset, and bad input refused."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import tiltquad.envs  # noqa: E402,F401  (registers the environments)
from tiltquad import scenarios  # noqa: E402
from tiltquad.scenarios.assemble import run_scenario  # noqa: E402
from tiltquad.envs import ENVIRONMENTS, REWARD, TiltquadEnv, TiltquadVectorEnv  # noqa: E402
from tiltquad.envs.spaces import ERROR_SCALES, EnvConfig, RewardWeights  # noqa: E402
from tiltquad.core.errors import ConfigError  # noqa: E402

MODES = ("residual", "wrench", "actuators")
SHORT = {"duration": 1.0}


def rollout(env, actions, seed):
    """Observations and rewards of ``env`` reset with ``seed`` and stepped with ``actions``, to the end."""
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs], []
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        out.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("env_id", sorted(ENVIRONMENTS))
@pytest.mark.parametrize("mode", MODES)
def test_the_gymnasium_checker_passes(env_id, mode):
    from gymnasium.utils.env_checker import check_env

    import warnings

    env = gymnasium.make(env_id, action=mode, changes=SHORT)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert not [w for w in seen if "infinity" in str(w.message)]  # a bounded observation space
    assert env.unwrapped.action_space.shape == ((8,) if mode != "actuators" else (10,))


def test_registered_ids_make_their_scenarios_and_the_vector_entry_point():
    env = gymnasium.make("tiltquad/Hover-v0", changes=SHORT)
    assert env.unwrapped.maker.scenario.name == "paper-stabilization"
    venv = gymnasium.make_vec("tiltquad/TrackHelix-v0", num_envs=3, vectorization_mode="vector_entry_point",
                              changes=SHORT)
    assert isinstance(venv.unwrapped, TiltquadVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, venv.single_observation_space.shape[0]) and obs.dtype == np.float32


def test_same_seeds_same_episodes_single_and_vector_alike():
    """Bit-identical observations and rewards: two single envs, two vector envs, and copy i of a vector
    env reset with seed s against a single env reset with s + i, under random actions and Dryden wind
    with sensor noise (the realistic scenario's)."""
    options = dict(scenario="realistic-stabilization", changes={"duration": 0.5}, action_repeat=5)
    actions = np.random.default_rng(0).uniform(-1, 1, (200, 3, 8)).astype(np.float32)
    one, two = TiltquadEnv(**options), TiltquadEnv(**options)
    o1, r1 = rollout(one, actions[:, 2], seed=12)
    o2, r2 = rollout(two, actions[:, 2], seed=12)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and len(r1) == 100
    o3, _ = rollout(one, actions[:, 2], seed=13)
    assert not np.array_equal(o1, o3)  # the seed reaches the wind and the noise
    venv, venv2 = TiltquadVectorEnv(3, **options), TiltquadVectorEnv(3, **options)
    vo, _ = venv.reset(seed=10)
    vo2, _ = venv2.reset(seed=10)
    assert np.array_equal(vo, vo2) and np.array_equal(vo[2], o1[0])
    for k in range(100):
        vo, vr, *_ = venv.step(actions[k])
        vo2, vr2, *_ = venv2.step(actions[k])
        assert np.array_equal(vo, vo2) and np.array_equal(vr, vr2)
        assert np.array_equal(vo[2], o1[k + 1]) and vr[2] == r1[k]


def test_the_parallel_step_gives_the_serial_steps_results():
    options = dict(scenario="paper-stabilization", changes={"duration": 0.2})
    big = TiltquadVectorEnv(9, **options)  # parallel from 8 copies
    small = TiltquadVectorEnv(2, **options)  # serial
    assert big._batch.PARALLEL_FROM <= 9 and small._batch.PARALLEL_FROM > 2
    from tiltquad.envs.step import ParallelStep

    threads = ParallelStep(9, workers=3)  # three ranges on threads, whatever the machine's cores
    assert len(threads.ranges) == 3
    big._batch._kernel = threads
    bo, _ = big.reset(seed=[5] * 9)  # every copy the same episode: each range must give the serial one's
    so, _ = small.reset(seed=[5, 5])
    actions = np.random.default_rng(1).uniform(-1, 1, (50, 8)).astype(np.float32)
    for a in actions:
        bo, br, *_ = big.step(np.tile(a, (9, 1)))
        so, sr, *_ = small.step(np.tile(a, (2, 1)))
        assert np.array_equal(bo, np.tile(so[1], (9, 1))) and np.all(br == sr[1])


@pytest.mark.parametrize("repeat", [1, 10])
def test_a_zero_residual_is_the_controllers_own_run_exactly(repeat):
    """The realistic tracking scenario (limits, lags, Dryden, sensor noise and delay): the env's true state
    at every step equals run_scenario's with the episode's seed, bit for bit, up to the crash the
    paper's BSTSMC meets under those limits, which terminates the episode at the same sample."""
    scenario = scenarios.load("realistic-tracking").with_changes(  # flown by the paper's plain law, not the
        duration=8.0, rms_windows=[], controller={"kind": "bstsmc", "anti_windup": "none"})  # file's ADRC: it crashes
    env = TiltquadEnv(scenario, action_repeat=repeat, max_position_error=1e3, start_spread=(0.0,) * 8)  # to the crash
    _, info = env.reset(seed=3)
    result = run_scenario(scenario, rng=np.random.default_rng(info["episode_seed"]))
    assert result.status == "crashed"
    xi, dxi = result.signals["xi"], result.signals["dxi"]
    zero = np.zeros(8, np.float32)
    k = 0
    while True:
        _, _, terminated, truncated, step_info = env.step(zero)
        t, state, rate = env.state()
        k = int(round(t / scenario.sample_time))
        if k < len(xi):
            assert np.array_equal(state, xi[k]) and np.array_equal(rate, dxi[k]), k
        if terminated or truncated:
            break
    assert terminated and step_info["outcome"] == "stopped"
    assert k == len(xi)  # the loop stops at the sample after the last one logged
    assert step_info["reward_terms"]["termination"] == -RewardWeights().termination


def test_reward_terms_add_up_and_follow_their_table():
    env = TiltquadEnv("paper-tracking", changes=SHORT)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.full(8, 0.5, np.float32))
    terms = info["reward_terms"]
    assert list(terms) == list(REWARD)
    assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
    assert terms["alive"] == 1.0 and terms["effort"] == pytest.approx(-0.01 * 0.25)
    assert all(terms[name] <= 0 for name in ("position", "attitude", "joints", "limits", "termination"))


def test_the_start_is_drawn_from_the_seed_and_added_to_the_plants():
    """Each reset offsets the plant's start by a uniform draw within start_spread, from the seed: the
    sample the episode starts at is the scenario's start plus info['start_offset']; the same seed the
    same start, other seeds others; zeros give the scenario's start."""
    from tiltquad import scenarios

    sc = scenarios.load("paper-stabilization").with_changes({"duration": 0.5})
    xi0 = np.array(sc.initial.xi)
    spread = np.array(EnvConfig().start_spread)
    env = TiltquadEnv(sc)
    starts = []
    for seed in (0, 1, 2, 0):
        _, info = env.reset(seed=seed)
        t, xi, dxi = env.state()
        assert t == 0.0 and np.all(np.abs(info["start_offset"]) <= spread)
        np.testing.assert_allclose(xi, xi0 + info["start_offset"], rtol=0, atol=1e-12)
        starts.append(xi)
    assert np.array_equal(starts[0], starts[3]) and not np.array_equal(starts[0], starts[1])
    assert np.abs(np.array(starts) - xi0).max(axis=0).min() > 0  # every coordinate is drawn
    still = TiltquadEnv(sc, start_spread=(0.0,) * 8)
    _, info = still.reset(seed=5)
    assert np.array_equal(still.state()[1], xi0) and not info["start_offset"].any()
    with pytest.raises(ConfigError, match="start_spread"):
        TiltquadEnv(sc, start_spread=(-0.1,) + (0.0,) * 7)
    venv = TiltquadVectorEnv(2, scenario=sc)
    _, vinfo = venv.reset(seed=0)
    _, info0 = env.reset(seed=0)
    assert vinfo["start_offset"].shape == (2, 8) and np.array_equal(vinfo["start_offset"][0], info0["start_offset"])


def test_reset_options_set_the_start_and_anything_else_is_refused_by_name():
    """options={"start_offset": (8,)} starts that episode at the scenario's start plus the offset (zeros:
    the scenario's start), in place of the draw; a vector env takes one row for every copy or one each;
    an unknown key, a wrong shape or a NaN is refused before any episode starts."""
    from tiltquad import scenarios

    sc = scenarios.load("paper-stabilization").with_changes({"duration": 0.5})
    xi0 = np.array(sc.initial.xi)
    env = TiltquadEnv(sc)
    offset = np.array([0.1, -0.2, 0.05, 0.02, -0.03, 0.4, 0.0, 0.1])
    _, info = env.reset(seed=3, options={"start_offset": offset})
    np.testing.assert_allclose(env.state()[1], xi0 + offset, rtol=0, atol=1e-12)
    assert np.array_equal(info["start_offset"], offset)
    env.reset(seed=3, options={"start_offset": np.zeros(8)})
    assert np.array_equal(env.state()[1], xi0)
    env.reset(seed=3)  # no options: drawn again
    assert not np.array_equal(env.state()[1], xi0)
    for bad, named in (({"start": offset}, "unknown key 'start'"), ({"start_offset": offset[:7]}, "start_offset"),
                       ({"start_offset": np.full(8, np.nan)}, "start_offset"), ([1], "options: need a dict")):
        with pytest.raises(ValueError, match=named):
            env.reset(seed=3, options=bad)
    venv = TiltquadVectorEnv(2, scenario=sc)
    _, vinfo = venv.reset(seed=0, options={"start_offset": offset})
    assert np.array_equal(vinfo["start_offset"], [offset, offset])
    rows = np.array([offset, -offset])
    _, vinfo = venv.reset(seed=0, options={"start_offset": rows})
    assert np.array_equal(vinfo["start_offset"], rows)
    with pytest.raises(ValueError, match="start_offset"):
        venv.reset(seed=0, options={"start_offset": np.zeros((3, 8))})


def test_an_error_costs_its_tolerance_term():
    """position = -w (1 - exp(-|e|^2 / s^2)) of the step's position error (no sensor model here: the
    observation's error is the true one), quadratic near zero and the whole weight far off."""
    env = TiltquadEnv("paper-stabilization", changes={"duration": 0.5}, reward={"position_scale": 0.5},
                      start_spread=(0.0,) * 8)
    env.reset(seed=0)
    for _ in range(3):
        obs, _, _, _, info = env.step(np.zeros(8, np.float32))
        e2 = float(np.sum(obs[:3].astype(float) ** 2))
        w = RewardWeights().position
        assert info["reward_terms"]["position"] == pytest.approx(-w * (1 - np.exp(-e2 / 0.25)), rel=1e-5)
    assert e2 > 0.5  # the paper's start is 1.3 m off: far into the term's flat part, not at zero


def test_rewards_are_bounded_and_finite_on_every_step_and_ending_early_never_pays():
    """Wrench mode, no controller, full random wrenches: the vehicle tumbles out of the box. Every step's
    observation is inside its space, its reward finite and within its bounds (a running step earns 0 .. alive; the terminated one at least
    -termination), float32 holds it, and alive below the penalties' sum is refused by name."""
    weights = RewardWeights()
    for seed in range(3):
        env = TiltquadEnv("paper-stabilization", action="wrench", changes={"duration": 5.0})
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        rewards, terminated = [], False
        while True:
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 8).astype(np.float32))
            assert env.observation_space.contains(obs)  # finite and inside its bounds, the last one included
            rewards.append(reward)
            assert np.isfinite(reward) and np.isfinite(np.float32(reward))
            assert all(np.isfinite(v) for v in info["reward_terms"].values())
            if terminated or truncated:
                break
            assert 0.0 <= reward <= weights.alive
        assert terminated and -weights.termination <= rewards[-1] <= weights.alive - weights.termination
    with pytest.raises(ConfigError, match="reward.alive: must be at least the sum"):
        TiltquadEnv("paper-stabilization", reward={"alive": 0.5})
    TiltquadEnv("paper-stabilization", reward={"alive": 0.6, "position": 0.1})  # 0.6 covers 0.1 + 0.25 + 0.1 + 0.01 + 0.1


def test_a_residual_force_pushes_the_vehicle_its_way():
    """+z (down, in the z-down world) residual force: the vehicle ends lower than with no residual, by
    about what F = m a gives over a short time."""
    env = TiltquadEnv("paper-stabilization", changes={"wind": {"kind": "none"}, "duration": 0.2}, action_repeat=1)
    push = np.zeros(8, np.float32)
    push[2] = 1.0  # 2 N down
    ends = []
    for action in (np.zeros(8, np.float32), push):
        env.reset(seed=0)
        for _ in range(50):
            env.step(action)
        ends.append(env.state()[1][2])
    assert ends[1] > ends[0]


def test_wrench_mode_at_zero_holds_the_start_against_gravity():
    """a = 0 in the wrench mode is G(xi0) through the allocation: the robot at rest at its start stays
    there (no wind, no offset at the start), to rounding."""
    env = TiltquadEnv("paper-stabilization", action="wrench", changes={"wind": {"kind": "none"}, "duration": 0.2},
                      action_repeat=1, start_spread=(0.0,) * 8)
    env.reset(seed=0)
    start = env.state()[1]
    for _ in range(100):
        env.step(np.zeros(8, np.float32))
    _, xi, dxi = env.state()
    assert np.max(np.abs(xi - start)) < 1e-9 and np.max(np.abs(dxi)) < 1e-8


def test_actuator_mode_maps_onto_the_scenarios_limits():
    scenario = scenarios.load("realistic-tracking")
    act = scenario.robot.actuators
    env = TiltquadEnv(scenario, action="actuators", changes=SHORT, action_repeat=1)
    offset, scale = env.maker.action_map.offset, env.maker.action_map.scale
    assert np.allclose((offset - scale)[:4], act.w_min) and np.allclose((offset + scale)[:4], act.w_max)
    assert np.allclose((offset - scale)[4:8], act.alpha_min) and np.allclose((offset + scale)[4:8], act.alpha_max)
    assert np.allclose((offset + scale)[8:], act.torque_max)
    # full speed on every rotor, no tilt, no torque: the vehicle climbs (z decreases, z down)
    env.reset(seed=0)
    z0 = env.state()[1][2]
    full = np.concatenate([np.ones(4), np.full(4, -offset[4] / scale[4]), np.zeros(2)]).astype(np.float32)
    for _ in range(200):
        env.step(full)
    assert env.state()[1][2] < z0 - 0.01


def test_vector_autoreset_is_next_step_and_continues_each_copys_generator():
    options = dict(scenario="paper-stabilization", changes={"duration": 0.01}, action_repeat=1)
    venv = TiltquadVectorEnv(2, **options)
    venv.reset(seed=7)
    zero = np.zeros((2, 8), np.float32)
    for _ in range(9):
        _, _, terminated, truncated, _ = venv.step(zero)
        assert not truncated.any()
    _, _, terminated, truncated, infos = venv.step(zero)
    assert truncated.all() and not terminated.any() and np.allclose(infos["t"], 0.01)
    obs, rewards, terminated, truncated, infos = venv.step(zero)  # the reset step
    assert np.all(rewards == 0) and not truncated.any() and np.all(infos["t"] == 0)
    single = TiltquadEnv(**options)
    single.reset(seed=8)
    second, _ = single.reset()
    assert np.array_equal(obs[1], second)


def test_the_registered_environments_draw_the_wind_from_the_seed():
    from tiltquad.envs import WIND_DRAWS

    env = gymnasium.make("tiltquad/Hover-v0", changes=SHORT).unwrapped
    draws = [env.reset(seed=s)[1]["randomized"] for s in (1, 2, 1)]
    assert draws[0] == draws[2] != draws[1]
    for d in draws:
        assert set(d) == set(WIND_DRAWS)
        assert all(WIND_DRAWS[k][0] <= v <= WIND_DRAWS[k][1] for k, v in d.items())
    amplitude = env.maker._draw(env.maker.scenario, draws[0]).wind.amplitude
    assert tuple(amplitude) == tuple(draws[0][f"wind.amplitude.{i}"] for i in range(3))
    assert gymnasium.make("tiltquad/Hover-v0", changes=SHORT, randomize={}).unwrapped.reset(seed=1)[1]["randomized"] == {}


def test_randomized_fields_are_drawn_per_reset_within_their_ranges_and_by_seed():
    options = dict(scenario="realistic-tracking", changes=SHORT, randomize={"payload.mass": (0.05, 0.3)})
    env = TiltquadEnv(**options)
    draws = [env.reset(seed=s)[1]["randomized"]["payload.mass"] for s in (1, 2, 1)]
    assert draws[0] == draws[2] != draws[1] and all(0.05 <= d <= 0.3 for d in draws)


def test_bad_input_is_refused_with_the_field_named():
    env = TiltquadEnv("paper-tracking", changes=SHORT)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(8))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: need shape \(8,\), got \(7,\)"):
        env.step(np.zeros(7))
    with pytest.raises(ValueError, match="action: must be finite"):
        env.step(np.full(8, np.nan))
    with pytest.raises(ValueError, match="action: must be finite"):
        env.step(np.array(["a"] * 8))
    with pytest.raises(ConfigError, match="scenario: no-such: no such scenario file, nor a shipped scenario"):
        TiltquadEnv("no-such")
    with pytest.raises(ConfigError, match="action"):
        TiltquadEnv("paper-tracking", action="torques")
    with pytest.raises(ConfigError, match="action_repeat"):
        TiltquadEnv("paper-tracking", action_repeat=0)
    with pytest.raises(ConfigError, match="randomize: .*payload.mas"):
        TiltquadEnv("realistic-tracking", randomize={"payload.mas": (0.1, 0.2)})
    with pytest.raises(ConfigError, match="randomize.payload.mass: need low <= high"):
        TiltquadEnv("realistic-tracking", randomize={"payload.mass": (0.3, 0.2)})
    with pytest.raises(ConfigError, match="compiled"):
        TiltquadEnv("paper-tracking", changes={"allocation": {"method": "exact"}})
    with pytest.raises(ConfigError, match="num_envs: at most 8192"):
        TiltquadVectorEnv(100_000, scenario="paper-tracking", changes=SHORT)  # refused before any work
    venv = TiltquadVectorEnv(2, scenario="paper-tracking", changes=SHORT)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: need shape \(2, 8\)"):
        venv.step(np.zeros(8))


def test_the_docs_give_every_observation_block_and_reward_term_with_its_weight():
    from pathlib import Path

    from tiltquad.envs import OBSERVATION

    text = (Path(__file__).resolve().parents[1] / "docs" / "envs.md").read_text()
    for name, term in OBSERVATION.items():
        row = next(line for line in text.splitlines() if line.startswith(f"| `{name}` |"))
        bound = "2 x max_position_error" if term.bound == "box" else f"{term.bound:g}"
        assert f"| {bound} |" in row, name
    weights = RewardWeights()
    for name in REWARD:
        assert f"| `{name}` | {getattr(weights, name)}" in text, name
    for name, field in ERROR_SCALES.items():
        assert f"`{field}` {getattr(weights, field)}" in text, name


def test_an_episode_that_ends_at_reset_reports_it_on_its_first_step():
    """A start below the ground ends the episode at its first sample: reset says so (info['outcome']),
    the first step returns that ending (no raise), and only a step after it raises."""
    from tiltquad import scenarios
    from tiltquad.envs import TiltquadEnv

    sc = scenarios.load("paper-stabilization").with_changes({"initial.xi.2": 0.5, "duration": 2.0})
    env = TiltquadEnv(sc)
    obs, info = env.reset(seed=1)
    assert info["outcome"] == "stopped" and obs.shape == env.observation_space.shape
    obs2, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert terminated and not truncated and reward == 0.0 and info["outcome"] == "stopped"
    assert np.array_equal(obs2, obs)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))


def test_a_vector_env_reports_an_episode_that_ends_at_reset_as_the_single_env_does():
    """Copy i of a vector env is the single env's episode: one that ends at its first sample is reported
    terminated by the first step (reward 0), then autoreset by the next (NEXT_STEP mode), and so on."""
    from tiltquad import scenarios

    sc = scenarios.load("paper-stabilization").with_changes({"initial.xi.2": 0.5, "duration": 2.0})
    single, vector = TiltquadEnv(sc), TiltquadVectorEnv(2, sc)
    single.reset(seed=1)
    _, r1, t1, *_ = single.step(np.zeros(single.action_space.shape, dtype=np.float32))
    vector.reset(seed=1)
    zeros = np.zeros((2, *single.action_space.shape), dtype=np.float32)
    ended = []
    for _ in range(4):
        _, rewards, terminated, truncated, _ = vector.step(zeros)
        assert np.all(rewards == 0.0) and not truncated.any()
        ended.append(terminated.tolist())
    assert t1 and r1 == 0.0 and ended == [[True, True], [False, False], [True, True], [False, False]]


@pytest.mark.parametrize("env_id", sorted(ENVIRONMENTS))
def test_a_flight_of_the_shipped_tasks_stays_well_inside_the_observation_bounds(env_id):
    """Under the scenario's own controller (a zero residual), from a drawn start, a whole episode's
    observations stay under half of their bounds (measured: 0.27 at most, Hover-v0's altitude error at
    the start): the clipping is for states that blow up, not for flights. gravity_B is a unit vector:
    its z entry is 1, its bound, when level."""
    from tiltquad.envs.spaces import observation_names

    env = gymnasium.make(env_id)
    obs, _ = env.reset(seed=1)
    bound = env.observation_space.high
    keep = np.array([not n.startswith("gravity_B") for n in observation_names(env.unwrapped.config, 8)])
    worst = np.abs(obs) / bound
    while True:
        obs, _, terminated, truncated, _ = env.step(np.zeros(8, np.float32))
        worst = np.maximum(worst, np.abs(obs) / bound)
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert worst[keep].max() < 0.5, worst[keep].max()


def test_same_step_autoreset_resets_in_the_step_that_ends_and_keeps_the_last_observation():
    from gymnasium.vector import AutoresetMode

    """Gymnasium's SAME_STEP (what Stable-Baselines3 expects) is NEXT_STEP without its extra step: the
    observation that NEXT_STEP returns when an episode ends is SAME_STEP's ``final_obs``, and the one it
    returns at the step after (the new episode's first) is what SAME_STEP returns at once."""
    kw = dict(scenario="paper-stabilization", changes={"duration": 0.3})  # 30 steps of 10 ms: time up, all at once
    nxt = TiltquadVectorEnv(3, autoreset_mode=AutoresetMode.NEXT_STEP, **kw)
    same = TiltquadVectorEnv(3, autoreset_mode="SameStep", **kw)  # (a member or its value)
    assert same.metadata["autoreset_mode"].value == "SameStep" and nxt.metadata["autoreset_mode"].value == "NextStep"
    a, b = nxt.reset(seed=5)[0], same.reset(seed=5)[0]
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(1)
    for k in range(1, 31):
        action = 0.3 * rng.uniform(-1, 1, (3, 8))
        a, ra, ta, ua, _ = nxt.step(action)
        b, rb, tb, ub, info = same.step(action)
        np.testing.assert_array_equal(ra, rb)
        assert np.array_equal(ta, tb) and np.array_equal(ua, ub)
        if k < 30:
            np.testing.assert_array_equal(a, b)
            assert not info["_final_obs"].any()
    assert ua.all() and not ta.any()  # the 30th step: time up for every copy
    np.testing.assert_array_equal(info["final_obs"], a)  # SAME_STEP keeps what NEXT_STEP returned
    assert info["_final_obs"].all() and not np.array_equal(b, a)
    a, r, _, _, _ = nxt.step(np.zeros((3, 8)))  # NEXT_STEP's restart: the new episode's first observation
    np.testing.assert_array_equal(a, b)
    assert not r.any()
    action = rng.uniform(-1, 1, (3, 8))
    np.testing.assert_array_equal(nxt.step(action)[0], same.step(action)[0])
    with pytest.raises(ConfigError, match="autoreset_mode: one of 'NextStep', 'SameStep'"):
        TiltquadVectorEnv(2, autoreset_mode="Disabled", **kw)


def test_stable_baselines3_takes_the_vector_env_through_its_adapter():
    pytest.importorskip("stable_baselines3")  # the 'rl' extra
    from tiltquad.envs.sb3 import TiltquadSB3VecEnv

    env = TiltquadSB3VecEnv(4, "paper-stabilization", changes={"duration": 0.3})
    env.seed(5)
    first = env.reset()
    assert first.shape == (4, env.observation_space.shape[0]) and first.dtype == np.float32
    for k in range(30):
        obs, rewards, dones, infos = env.step(np.zeros((4, 8)))
    assert dones.all() and rewards.dtype == np.float32
    assert all(i["TimeLimit.truncated"] and i["terminal_observation"].shape == obs.shape[1:] for i in infos)
    env.seed(5)
    np.testing.assert_array_equal(env.reset(), first)  # SB3's seeding: the same seed, the same starts
