"""Every example runs and says what it promises (no example is skipped when it fails)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(*args, cwd):
    out = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, timeout=300,
                         env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", **_pythonpath()})
    assert out.returncode == 0, out.stderr
    return out.stdout


def _pythonpath():
    """What an example's process keeps of ours: the paths, and where the compile cache lies (without them an
    example compiled the loop and the environments again, cold: a minute each, when the cache was chosen
    by XDG_CACHE_HOME or NUMBA_CACHE_DIR)."""
    import os

    keep = ("PYTHONPATH", "HOME", "VIRTUAL_ENV", "XDG_CACHE_HOME", "NUMBA_CACHE_DIR")
    return {k: v for k, v in os.environ.items() if k in keep}


def test_quickstart(tmp_path):
    out = _run(str(EXAMPLES / "quickstart.py"), str(tmp_path), cwd=tmp_path)
    assert "bstsmc: ok" in out and "bc: ok" in out and (tmp_path / "x.png").exists()


def test_custom_controller(tmp_path):
    out = _run(str(EXAMPLES / "custom_controller.py"), cwd=tmp_path)
    assert "computed-torque PD   ok (stepped path)" in out and "BSTSMC               ok (compiled path)" in out


def test_a_controller_at_its_own_period_commanding_the_actuators(tmp_path):
    lines = _run(str(EXAMPLES / "actuator_controller.py"), cwd=tmp_path).strip().splitlines()
    assert len(lines) == 2 and all("ok on the stepped path" in line for line in lines)
    assert "401 updates in 4001 samples" in lines[0] and "4001 updates in 4001 samples" in lines[1]
    errors = [float(line.rsplit("error ", 1)[1].split()[0]) for line in lines]
    assert max(errors) < 0.02  # both fly to the set-point (the wind leaves a PD a few mm off)


def test_a_scenario_with_its_wind_swapped_keeps_its_other_parts(tmp_path):
    lines = _run(str(EXAMPLES / "swap_wind.py"), cwd=tmp_path).strip().splitlines()
    assert len(lines) == 2 and "wind SinusoidalWind" in lines[0] and "wind Breeze" in lines[1]
    assert all("ok on the compiled path" in line for line in lines)  # the Python wind called back from it
    assert all("force loop hybrid, 1 surface(s)" in line for line in lines)


def test_custom_wind_is_seeded(tmp_path):
    lines = _run(str(EXAMPLES / "custom_wind.py"), cwd=tmp_path).strip().splitlines()
    assert len(lines) == 3 and all(": ok," in line for line in lines)
    assert lines[0].split(":", 1)[1] == lines[1].split(":", 1)[1]  # same seed, same result
    assert lines[0].split(":", 1)[1] != lines[2].split(":", 1)[1]


def test_example_scenario_file(tmp_path):
    out = _run("-m", "tiltquad", "run", str(EXAMPLES / "my-scenario.toml"), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert "my-scenario: ok" in out


def test_compiled_controller_runs_on_the_compiled_path(tmp_path):
    out = _run(str(EXAMPLES / "compiled_controller.py"), cwd=tmp_path)
    assert "computed-torque PD (compiled path): ok" in out and "x real time" in out


def test_a_compiled_law_named_in_a_scenario_file(tmp_path):
    out = _run("-m", "tiltquad", "run", str(EXAMPLES / "compiled-controller.toml"), "--out", str(tmp_path / "o"),
               cwd=tmp_path)
    assert "compiled-controller: ok" in out
    from tiltquad.sim import load_result

    assert load_result(tmp_path / "o" / "result.parquet").meta["backend"] == "compiled"


def test_a_bad_law_in_a_scenario_file_is_one_line_and_exit_2(tmp_path):
    import subprocess

    text = (EXAMPLES / "compiled-controller.toml").read_text()
    for law, expected in (("nowhere.py:pd_law", "no such file"), ("pd_law.py:missing", "has no function"),
                          ("math:sqrt", "is not a compiled law of this kind")):
        path = tmp_path / f"bad-{law.replace(':', '-')}.toml"
        path.write_text(text.replace('law = "pd_law.py:pd_law"', f'law = "{str(EXAMPLES / law) if ".py" in law else law}"'))
        out = subprocess.run([sys.executable, "-m", "tiltquad", "run", str(path), "--out", str(tmp_path / "x")],
                             capture_output=True, text=True, cwd=tmp_path, env={"PATH": "/usr/bin:/bin", **_pythonpath()})
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and "controller.law" in lines[0] and expected in lines[0], out.stderr


def test_gym_residual_example_runs_and_draws_its_curve(tmp_path):
    """The example end to end at its smallest (one generation of two, 1 s episodes): it prints its
    comparison and draws the curve; that the search improves is the slow test below (48 s in CI)."""
    out = _run(str(EXAMPLES / "gym_residual.py"), "--generations", "1", "--population", "2", "--duration", "1.0",
               "--out", str(tmp_path / "curve.png"), cwd=tmp_path)
    line = next(line for line in out.splitlines() if line.startswith("best residual PD"))
    assert "for the controller alone" in line and "not tuned on" in line, out
    assert (tmp_path / "curve.png").stat().st_size > 10_000


@pytest.mark.slow
def test_gym_residual_search_improves_on_the_bare_controller(tmp_path):
    """A short search (the full one: 12 generations of 24, 51 s on 2 cores) still finds a residual
    whose return beats the BC alone on the same seed (8 generations of 24, 12.5 s episodes: +1.13
    measured; 8 of 16 found none, +0.000, once the reward's terms were bounded)."""
    out = _run(str(EXAMPLES / "gym_residual.py"), "--generations", "8", "--population", "24", "--duration", "12.5",
               "--out", str(tmp_path / "curve.png"), cwd=tmp_path)
    line = next(line for line in out.splitlines() if line.startswith("best residual PD"))
    gain = float(line.split("alone (")[1].split(")")[0])
    assert gain > 0, out
    assert (tmp_path / "curve.png").stat().st_size > 10_000


def test_force_control_example(tmp_path):
    import re

    out = _run(str(EXAMPLES / "force_control.py"), str(tmp_path), cwd=tmp_path)
    means = {m.group(1): float(m.group(2)) for m in re.finditer(r"^(\w+)\s+ok: .*mean force ([\d.]+) N", out, re.M)}
    assert set(means) == {"hybrid", "admittance", "none"}
    assert abs(means["hybrid"] - 3.0) < 0.1 and abs(means["admittance"] - 3.0) < 0.2
    assert means["none"] < 1.0  # the position controller alone presses what its error gives
    assert (tmp_path / "force.png").exists()


def test_mujoco_replay_example_flies_the_run_again_in_mujoco(tmp_path):
    pytest.importorskip("mujoco")
    out = _run(str(EXAMPLES / "mujoco_replay.py"), str(tmp_path), cwd=tmp_path)
    assert (tmp_path / "robot.xml").exists()
    strays = float(out.split("strays at most ")[1].split(" mm")[0])
    assert strays < 1.0, out  # tests/test_mjcf.py: 0.33 mm measured, 3e-7 mm without the placeholder masses
