"""The wheel carries the shipped scenarios and works from a fresh virtual environment."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installs_into_a_fresh_venv_and_runs(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(dist), str(ROOT)],
                   check=True, timeout=600)
    (wheel,) = dist.glob("tiltquad-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "tiltquad/scenarios/paper-stabilization.toml" in names and "tiltquad/scenarios/paper-tracking.toml" in names
    assert not any(n.startswith("tests/") for n in names)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                    str(wheel)], check=True, timeout=900)
    exe = str(venv / "bin" / "tiltquad")
    listing = subprocess.run([exe, "scenario", "list"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert listing.returncode == 0 and "paper-tracking" in listing.stdout

    text = subprocess.run([exe, "scenario", "show", "paper-stabilization"], capture_output=True, text=True,
                          cwd=tmp_path, check=True).stdout
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 25.0", "duration = 0.3"))
    run = subprocess.run([exe, "run", str(short), "--out", str(tmp_path / "o")], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "paper-stabilization: ok" in run.stdout and (tmp_path / "o" / "result.npz").exists()
