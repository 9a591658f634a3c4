"""The result files: float64 is lossless bit for bit (NaN, inf, -0 included), float32 keeps each
value and each tracking difference to float32 rounding, and plain numpy files still load."""

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.assemble import run_scenario
from tiltquad.metrics import tool_error
from tiltquad.sim import SimResult, load_result
from tiltquad.sim.store import RELATIVE, decode, encode


@pytest.fixture(scope="module")
def run():
    return run_scenario(scenarios.load("paper-tracking").model_copy(update={"duration": 3.0, "rms_windows": []}))


def _bits(a):
    return np.asarray(a).tobytes()


def test_float64_files_give_back_every_bit(run, tmp_path):
    run.save_npz(tmp_path / "r.npz")
    back = load_result(tmp_path / "r.npz")
    assert list(back.signals) == list(run.signals)
    for name, value in run.signals.items():
        assert back.signals[name].dtype == value.dtype and _bits(back.signals[name]) == _bits(value), name
    assert back.status == run.status and back.message == run.message
    assert back.meta["stored_precision"] == "float64"


def test_odd_values_survive_every_coding_step():
    rng = np.random.default_rng(3)
    n = 500
    x1d = np.cumsum(rng.normal(size=(n, 8)), axis=0)
    xi = x1d + 1e-6 * rng.normal(size=(n, 8))
    xi[7, 2], xi[8, 3], xi[9, 4], xi[10, 5] = np.nan, np.inf, -np.inf, -0.0
    signals = {"t": np.arange(n) * 1e-3, "xi": xi, "x1d": x1d, "e1": x1d - xi, "xi_meas": xi.copy(),
               "w": np.full((n, 4), 500.0), "one": np.zeros((n, 1)), "empty": np.zeros((0, 3))}
    arrays, codec = encode(signals)
    assert codec["signals"]["xi_meas"] == {"alias": "xi"} and codec["signals"]["e1"] == {"difference": ["x1d", "xi"]}
    assert codec["signals"]["xi"]["relative"] == "x1d"
    back = decode(arrays, codec)
    assert list(back) == list(signals)
    for name, value in signals.items():
        assert _bits(back[name]) == _bits(value), name


def test_float32_keeps_values_and_tracking_errors_to_float32_rounding(run, tmp_path):
    run.save_npz(tmp_path / "r32.npz", precision="float32")
    back = load_result(tmp_path / "r32.npz")
    assert back.meta["stored_precision"] == "float32"
    def scale(name):  # a value's magnitude and those of the bases it is stored against
        out = np.abs(run.signals[name])
        if name in RELATIVE:
            out = out + scale(RELATIVE[name])
        return out + (scale("x1d") + scale("xi") if name == "e1" else 0)

    for name, value in run.signals.items():
        assert np.all(np.abs(back.signals[name] - value) <= 1.2e-7 * scale(name) + 1e-300), name
    # the tool's error, tiny against the tool's 8.5 m altitude, keeps 7 digits of its own
    pos, ang = tool_error(run.xi_e, run.xi_ed)
    pos_b, ang_b = tool_error(back.xi_e, back.xi_ed)
    big = pos > 1e-9
    assert np.max(np.abs(pos_b - pos)[big] / pos[big]) < 1e-6
    assert (tmp_path / "r32.npz").stat().st_size < 0.6 * _size(run, tmp_path)


def _size(run, tmp_path):
    run.save_npz(tmp_path / "r64.npz")
    return (tmp_path / "r64.npz").stat().st_size


def test_files_are_smaller_than_plain_compressed_numpy(run, tmp_path):
    np.savez_compressed(tmp_path / "plain.npz", **run.signals)
    assert _size(run, tmp_path) < 0.6 * (tmp_path / "plain.npz").stat().st_size


def test_plain_numpy_results_still_load(run, tmp_path):
    import json

    np.savez_compressed(tmp_path / "old.npz", status="ok", message="m", meta=json.dumps({}), **run.signals)
    back = load_result(tmp_path / "old.npz")
    assert _bits(back.xi) == _bits(run.xi)


def test_a_file_that_is_not_a_result_is_refused(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="not a tiltquad result"):
        load_result(tmp_path / "x.npz")
    with pytest.raises(ValueError, match="precision"):
        SimResult("ok", "", {"t": np.zeros(2)}, {}).save_npz(tmp_path / "y.npz", precision="float16")
