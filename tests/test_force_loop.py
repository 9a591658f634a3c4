"""The force loop's set-point profile, its tare and its latch (docs/contact.md), tested as physics: the
series a judge rebuilds against the loop's own kernel, the force swinging with its profile on both paths,
the tare's mean, the latch's count against a sensor's noise."""

import math

import numpy as np
import pytest

from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import ConfigError

from test_contact import _normal, _push


def test_setpoint_series_is_the_set_point_the_loop_followed():
    """The judge's series (from the measured force and the loop's threshold) equals, sample by sample, the
    set-point the loop's own kernel used, through the latch and the profile's start."""
    from tiltquad.control.force import ForceControl, ForceControlConfig, force_setpoint, setpoint_series

    config = ForceControlConfig(kind="hybrid", setpoint=4.0, profile_amplitude=1.5, profile_period=0.05,
                                profile_start=0.02, contact_threshold=0.5)
    fc = ForceControl(config)
    Ts, n = 0.001, 200
    t = np.arange(n) * Ts
    fn = np.clip((t - 0.03) * 40.0, 0.0, None)  # the measured normal force ramps from 0 at 30 ms
    f_meas = np.outer(fn, config.unit_normal)  # the wall pushes the tool along its outward normal: f . n = fn
    used = []
    ref = (np.zeros(8), np.zeros(8), np.zeros(8))
    for k in range(n):
        fc.shape(Ts, np.zeros(8), np.zeros(8), f_meas[k], ref)
        used.append(force_setpoint(fc.params, fc.state))
    series = setpoint_series(config, t, f_meas)
    assert np.max(np.abs(np.array(used) - series)) < 1e-9
    k0 = int(np.argmax(fn >= 0.5))
    assert np.all(series[:k0 + 21] == 4.0) and np.ptp(series[k0 + 21:]) > 2.9  # the swing, 20 ms after the latch
    flat = setpoint_series(config.model_copy(update={"profile_amplitude": 0.0}), t, f_meas)
    assert np.all(flat == 4.0)


def test_the_force_follows_its_profile_on_both_paths():
    """Physics: the hybrid loop makes the normal force swing with the profile (its component at the profile's
    frequency has the profile's amplitude, within 30 %), the same on both paths."""
    from tiltquad.control.force import setpoint_series

    start = [0.095, 0.0, -8.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0]  # the tool 5 mm from the wall: it touches at once
    changes = {"duration": 3.0, "force_control.profile_amplitude": 2.0, "force_control.profile_period": 0.8,
               "force_control.profile_start": 0.3, "wind": {"kind": "none"}, "initial": {"xi": start},
               "reference": {"kind": "setpoint", "xi": [0.11, *start[1:]]}}
    sc = _push(**changes)
    a = run_scenario(sc, backend="compiled")
    b = run_scenario(sc, backend="python")
    for name in ("xi", "f_qm", "f_contact", "f_contact_meas"):
        assert np.max(np.abs(getattr(a, name) - getattr(b, name))) < 1e-7, name
    fd = setpoint_series(sc.force_control, a.t, a.f_contact_meas)
    swinging = fd != sc.force_control.setpoint
    assert swinging.sum() > 1600  # two periods or more of the swing
    w = np.flatnonzero(swinging)
    k = slice(w[0] + 200, w[-1])  # after its first quarter second
    t, fn = a.t[k], _normal(sc, a)[k]
    phase = 2 * np.pi * t / 0.8
    basis = np.column_stack([np.sin(phase), np.cos(phase), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, fn, rcond=None)[0]
    assert np.hypot(coef[0], coef[1]) == pytest.approx(2.0, rel=0.3)
    assert coef[2] == pytest.approx(5.0, rel=0.1)  # about the mean set-point


def test_a_profile_that_would_pull_the_tool_off_is_refused():
    with pytest.raises(ConfigError, match=r"force_control.*profile_amplitude"):
        _push(**{"force_control.profile_amplitude": 6.0})  # the shipped set-point is 5 N


def test_the_tare_learns_the_sensors_zero_in_free_flight_and_holds_it_after_the_latch():
    from tiltquad.control.force import STATE, ForceControl, ForceControlConfig

    rng = np.random.default_rng(3)
    bias = np.array([0.15, -0.1, 0.05])
    config = ForceControlConfig(kind="hybrid", tare=True, latch_samples=10, contact_threshold=0.5)
    fc = ForceControl(config)
    ref = (np.zeros(8), np.zeros(8), np.zeros(8))
    fc.shape(0.001, np.zeros(8), np.zeros(8), bias + 5.0 * config.unit_normal, ref)
    assert not fc.active  # the tare's 0.5 s do not latch (the tool starts free: this is the sensor's zero)
    fc.reset()
    for _ in range(2000):  # 2 s free: the bias and 0.3 N of noise
        fc.shape(0.001, np.zeros(8), np.zeros(8), bias + 0.3 * rng.standard_normal(3), ref)
    assert not fc.active  # 1500 samples of noise at 0.6 times the threshold after the tare: no latch
    learnt = fc.state[STATE.bias:STATE.bias + 3].copy()
    assert np.allclose(learnt, bias, atol=0.04)  # the mean of 500 samples: 0.3 N / sqrt(500) = 0.013 N, three of it
    for _ in range(200):  # a light touch below the threshold: not the sensor's zero, the tare holds
        fc.shape(0.001, np.zeros(8), np.zeros(8), bias + 0.3 * config.unit_normal, ref)
    assert np.array_equal(fc.state[STATE.bias:STATE.bias + 3], learnt) and not fc.active
    wall = config.unit_normal * 3.0  # then the wall: 3 N on the tool along its outward normal
    for k in range(12):
        fc.shape(0.001, np.zeros(8), np.zeros(8), bias + wall, ref)
        assert fc.active == (k >= 9)  # the tenth sample in a row latches
    fc.shape(0.001, np.zeros(8), np.zeros(8), bias + wall, ref)
    assert np.allclose(fc.state[STATE.bias:STATE.bias + 3], learnt, atol=0.01)  # held: the wall is not the zero
    J = np.zeros((3, 8))
    J[:, :3] = np.eye(3)
    assert np.allclose(fc.balanced(bias + wall, J)[:3], wall, atol=0.05)  # what a law is told: the tared force


def test_a_biased_noisy_sensor_latches_the_plain_loop_in_free_flight_and_not_the_tared_one():
    """Physics (v2's noisy tier): with the plain latch the loop closes before the wall and drives the tool into
    it; tared, and latched on as many samples in a row as the sensor's noise asks ("auto"), it latches at the
    wall, and the tool meets it slowly."""
    from tiltquad.benchmark.tasks import _approach_speed
    from tiltquad.control.force import latch_index, pack_force

    noisy = {"duration": 4.0, "seed": 11, "wind": {"kind": "none"},
             "sensing": {"noise_xi": 0.003, "noise_dxi": 0.03, "delay": 5, "noise_force": 0.3, "bias_force": 0.15}}
    runs = {}
    for name, extra in (("plain", {}), ("tared", {"force_control.tare": True, "force_control.latch_samples": "auto"})):
        sc = _push(**noisy, **extra)
        r = run_scenario(sc)
        fn = _normal(sc, r)
        touch = int(np.argmax(fn > 0.0)) if np.any(fn > 0.0) else None
        loop = sc.force_control.resolved(sc.sensing.noise_force)  # "auto": 6 samples for 0.3 N
        assert loop.latch_samples == (1 if name == "plain" else 6)
        latch = int(latch_index(pack_force(loop), sc.sample_time, np.ascontiguousarray(r.f_contact_meas)))
        runs[name] = (touch, latch, _approach_speed(r, np.asarray(sc.force_control.unit_normal), touch or 0))
    touch, latch, _ = runs["plain"]
    assert latch >= 0 and (touch is None or latch < touch)  # closed on the sensor, before the wall
    touch, latch, speed = runs["tared"]
    assert touch is not None and touch <= latch <= touch + 60  # at the wall (10 samples, and the 5-sample delay)
    assert speed < runs["plain"][2] or runs["plain"][0] is None


def test_auto_latch_is_the_fewest_samples_that_keep_a_false_latch_that_unlikely():
    from scipy.stats import norm

    from tiltquad.control.force import ForceControlConfig, latch_samples_for, pack_force

    assert latch_samples_for(0.5, 0.0) == 1  # an exact sensor waits for nothing
    for sigma in (0.05, 0.1, 0.2, 0.3, 0.6, 1.0):
        n = latch_samples_for(0.5, sigma)
        p = norm.sf(0.5 / sigma)
        assert 1e4 * p ** n <= 1e-3 and (n == 1 or 1e4 * p ** (n - 1) > 1e-3), sigma
    assert [latch_samples_for(0.5, s) for s in (0.1, 0.3)] == [2, 6]
    auto = ForceControlConfig(kind="hybrid", latch_samples="auto")
    assert auto.resolved([0.1, 0.3, 0.2]).latch_samples == 6  # the noisiest axis counts
    assert auto.resolved().latch_samples == 1
    with pytest.raises(ValueError, match="auto"):
        pack_force(auto)


def test_a_tare_that_covers_the_whole_run_is_refused():
    from tiltquad.config import preflight

    long_tare = _push(**{"duration": 4.0, "force_control.tare": True, "force_control.tare_time": 100.0})
    with pytest.raises(ConfigError, match="force_control.tare_time: 100 s covers the whole"):
        preflight(long_tare)
    with pytest.raises(ConfigError, match="force_control.tare_time: 100 s covers the whole"):
        run_scenario(long_tare)  # every run is checked before it starts
