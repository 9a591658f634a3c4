"""Every example runs and says what it promises (no example is skipped when it fails)."""

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(*args, cwd):
    out = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, timeout=300,
                         env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", **_pythonpath()})
    assert out.returncode == 0, out.stderr
    return out.stdout


def _pythonpath():
    import os

    return {k: v for k, v in os.environ.items() if k in ("PYTHONPATH", "HOME", "VIRTUAL_ENV")}


def test_quickstart(tmp_path):
    out = _run(str(EXAMPLES / "quickstart.py"), str(tmp_path), cwd=tmp_path)
    assert "bstsmc: ok" in out and "bc: ok" in out and (tmp_path / "x.png").exists()


def test_custom_controller(tmp_path):
    out = _run(str(EXAMPLES / "custom_controller.py"), cwd=tmp_path)
    assert "computed-torque PD   ok" in out and "BSTSMC               ok" in out


def test_custom_wind_is_seeded(tmp_path):
    lines = _run(str(EXAMPLES / "custom_wind.py"), cwd=tmp_path).strip().splitlines()
    assert len(lines) == 3 and all(": ok," in line for line in lines)
    assert lines[0].split(":", 1)[1] == lines[1].split(":", 1)[1]  # same seed, same result
    assert lines[0].split(":", 1)[1] != lines[2].split(":", 1)[1]


def test_example_scenario_file(tmp_path):
    out = _run("-m", "tiltquad", "run", str(EXAMPLES / "my-scenario.toml"), "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert "my-scenario: ok" in out
