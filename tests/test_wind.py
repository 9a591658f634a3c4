import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.scenarios.assemble import run_scenario
from tiltquad.config import scenario_from_dict
from tiltquad.core.errors import ConfigError
from tiltquad.wind.turbulence import DrydenComponent, low_altitude_parameters, psd
from tiltquad.wind import ConstantWind, DrydenWind, OneMinusCosineGust, TabulatedWind


def test_constant_and_gust_shapes():
    c = ConstantWind((1.0, -2.0, 0.5), t_on=1.0, t_off=2.0)
    assert np.all(c.force(0.5, None, None) == 0) and np.all(c.force(1.5, None, None) == [1.0, -2.0, 0.5])
    g = OneMinusCosineGust((4.0, 0.0, 2.0), start=1.0, length=2.0)
    np.testing.assert_allclose(g.force(2.0, None, None), [4.0, 0.0, 2.0])  # peak at mid-gust
    np.testing.assert_allclose(g.force(1.5, None, None), [2.0, 0.0, 1.0])
    assert np.all(g.force(0.99, None, None) == 0) and np.all(g.force(3.0, None, None) == 0)


def test_csv_wind(tmp_path):
    path = tmp_path / "w.csv"
    path.write_text("t,fx,fy,fz\n0,0,0,0\n1,2,0,-1\n2,0,4,0\n")
    w = TabulatedWind.from_csv(path)
    np.testing.assert_allclose(w.force(0.5, None, None), [1, 0, -0.5])
    np.testing.assert_allclose(w.force(1.5, None, None), [1, 2, -0.5])
    assert np.all(w.force(2.5, None, None) == 0)
    for name, text, match in (
            ("bad.csv", "t,fx\n0,1\n1,2\n", "header is t,fx, expected t,fx,fy,fz"),
            # columns are read by position, so a header in another order is refused, not flown as it stands
            ("swapped.csv", "fx,fy,fz,t\n0,0,0,0\n1,0,0,1\n", "header is fx,fy,fz,t"),
            ("rows.csv", "t,fx,fy,fz\n0,1\n1,2\n", "expected 4"),
            ("empty.csv", "t,fx,fy,fz\n", "cannot read")):
        (tmp_path / name).write_text(text)
        with pytest.raises(ValueError, match=match):
            TabulatedWind.from_csv(tmp_path / name)


@pytest.mark.parametrize("order, axis", [(1, 0), (2, 2)])
def test_dryden_variance_and_spectrum_match_the_model(order, axis):
    from scipy.signal import welch

    sigma, length = low_altitude_parameters(8.0, "moderate")
    speed, dt, n = 5.0, 0.05, 400_000
    c = DrydenComponent(sigma[axis], length[axis], speed, order, dt, np.random.default_rng(123))
    c.at(dt * n)
    x = c.values[:n]
    # correlation time tau = L/V: about n dt / (2 tau) independent pieces; allow 4 standard errors
    tau = length[axis] / speed
    rel_err = 4 * np.sqrt(2 / (n * dt / (2 * tau)))
    assert abs(x.var() / sigma[axis] ** 2 - 1) < rel_err, (x.var(), sigma[axis] ** 2, rel_err)
    f, P = welch(x, fs=1 / dt, nperseg=8192)
    band = (f > 2 / (8192 * dt)) & (f < 0.2 / dt)
    ratio = P[band] / (2 * np.pi * psd(2 * np.pi * f[band], sigma[axis], length[axis], speed, order))
    assert abs(np.median(ratio) - 1) < 0.05 and np.percentile(ratio, 90) < 1.6


def test_dryden_is_seeded_and_its_levels_are_ordered():
    a, b, c = DrydenWind("moderate"), DrydenWind("moderate"), DrydenWind("moderate")
    a.reset(np.random.default_rng(5))
    b.reset(np.random.default_rng(5))
    c.reset(np.random.default_rng(6))
    ts = np.linspace(0, 20, 301)
    ga = np.array([a.gust(t) for t in ts])
    assert np.array_equal(ga, np.array([b.gust(t) for t in ts]))
    assert not np.array_equal(ga, np.array([c.gust(t) for t in ts]))
    s = [low_altitude_parameters(8.0, lvl)[0] for lvl in ("light", "moderate", "severe")]
    assert np.all(s[0] < s[1]) and np.all(s[1] < s[2])


def test_dryden_discrete_gust_adds_a_one_minus_cosine_air_velocity_to_the_drag():
    """The drag is 0.5 rho CdA |v| v of the air's velocity relative to the body; the discrete gust adds
    peak (1 - cos(2 pi (t - t0) / T)) / 2 to that velocity on [t0, t0 + T), nothing outside it."""
    peak, t0, T = np.array([6.0, -2.0, 0.0]), 1.0, 2.0
    plain, gusty = DrydenWind("light"), DrydenWind("light", gust_peak=peak, gust_start=t0, gust_length=T)
    for w in (plain, gusty):
        w.reset(np.random.default_rng(3))
    dxi = np.zeros(8)
    dxi[:3] = [0.5, 0.2, -0.1]  # the body moves: the drag is of the relative velocity
    k = 0.5 * 1.225 * 0.05
    for t in (0.5, 1.0, 1.5, 2.0, 2.7, 3.0, 4.0):
        air = plain.gust(t) - dxi[:3]  # mean wind 0
        inside = t0 <= t < t0 + T
        v = air + (peak * 0.5 * (1 - np.cos(2 * np.pi * (t - t0) / T)) if inside else 0.0)
        np.testing.assert_allclose(gusty.force(t, np.zeros(8), dxi), k * np.linalg.norm(v) * v, rtol=1e-12, atol=1e-15)
        if not inside:
            assert np.array_equal(gusty.force(t, np.zeros(8), dxi), plain.force(t, np.zeros(8), dxi))
    with pytest.raises(ValueError, match="gust_length"):
        DrydenWind("light", gust_length=0.0)


def _scenario(wind, **extra):
    import tomllib

    data = tomllib.loads(scenarios.text("paper-stabilization"))
    data.update(duration=2.0, wind=wind, **extra)
    return scenario_from_dict(data)


def test_scenarios_with_each_wind_run_and_a_seed_repeats_bit_for_bit(tmp_path):
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,0,0,0\n2,2,1,0\n")
    for wind in ({"kind": "constant", "force": [1.0, 0.0, 0.0]}, {"kind": "gust", "start": 0.5, "length": 0.5},
                 {"kind": "csv", "file": str(tmp_path / "w.csv")}, {"kind": "dryden", "intensity": "severe", "mean": [3.0, 0, 0]}):
        res = run_scenario(_scenario(wind, seed=3))
        assert res.ok and np.max(np.abs(res.wind)) > 0.05, wind
    one = run_scenario(_scenario({"kind": "dryden", "intensity": "severe", "mean": [3.0, 0, 0]}, seed=11))
    two = run_scenario(_scenario({"kind": "dryden", "intensity": "severe", "mean": [3.0, 0, 0]}, seed=11))
    assert np.array_equal(one.xi, two.xi) and np.array_equal(one.wind, two.wind)


@pytest.mark.parametrize("wind, expected", [
    ({"kind": "gust", "length": -1.0}, "wind.length: must be greater than 0"),
    ({"kind": "dryden", "intensity": "hurricane"}, "wind.intensity"),
    ({"kind": "dryden", "drag_area": 0.0}, "wind.drag_area: must be greater than 0"),
    ({"kind": "tornado"}, "wind: unknown kind 'tornado'"),
])
def test_bad_wind_names_the_field(wind, expected):
    with pytest.raises(ConfigError) as info:
        _scenario(wind)
    assert expected in str(info.value), str(info.value)


def test_missing_csv_is_a_clear_error():
    with pytest.raises(ConfigError, match="wind.file: cannot read"):
        run_scenario(_scenario({"kind": "csv", "file": "/nonexistent/wind.csv"}))
