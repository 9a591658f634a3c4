"""The wheel carries the shipped scenarios and works from a fresh virtual environment."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _wheel(tmp_path):
    """The project's wheel, built from a copy of the files git knows (a developer's build/ folder keeps
    files since renamed, and setuptools would put them in)."""
    dist, source = tmp_path / "dist", tmp_path / "source"
    for name in subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout.split():
        if (ROOT / name).is_file():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(dist), str(source)],
                   check=True, timeout=600)
    (wheel,) = dist.glob("tiltquad-*.whl")
    return wheel


@pytest.mark.slow  # building and installing the wheel: about 30 s of CI's 10 minutes
def test_the_wheel_holds_every_file_of_the_package_and_its_commands_run_from_it(tmp_path):
    """What an install from the wheel needs, proved without a fresh venv or a cold compile: every
    file of the package's source tree is in the wheel (so a run from it reads what a run from the
    source reads), nothing else is, the console script is declared, and the commands that read
    the package's data run from an install of the wheel alone (the dependencies are this venv's;
    that they resolve from pyproject.toml is what the README's setup, run by CI, proves)."""
    wheel = _wheel(tmp_path)
    names = set(zipfile.ZipFile(wheel).namelist())
    tracked = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "src/tiltquad"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.split()
    missing = [n for n in tracked if n.removeprefix("src/") not in names]
    assert tracked and not missing, f"not in the wheel: {missing}"
    package = {n for n in names if not n.startswith("tiltquad-0")}
    assert package == {n.removeprefix("src/") for n in tracked}, package ^ {n.removeprefix("src/") for n in tracked}
    (meta,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    assert "tiltquad = tiltquad.cli:main" in zipfile.ZipFile(wheel).read(meta).decode()

    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--disable-pip-version-check",
                    "--target", str(target), str(wheel)], check=True, timeout=300)
    env = {**__import__("os").environ, "PYTHONPATH": str(target)}
    run = lambda *argv: subprocess.run([sys.executable, *argv], capture_output=True, text=True, cwd=tmp_path,  # noqa: E731
                                       env=env, timeout=300)
    where = run("-c", "import tiltquad; print(tiltquad.__file__)")
    assert where.stdout.strip().startswith(str(target)), where  # the installed copy, not the source
    listing = run("-m", "tiltquad", "scenario", "list")
    assert listing.returncode == 0 and "paper-tracking" in listing.stdout, listing.stderr
    suite = run("-m", "tiltquad", "benchmark", "--show-suite")
    assert suite.returncode == 0 and 'suite = "v1"' in suite.stdout, suite.stderr
    campaigns = run("-m", "tiltquad", "campaign", "list")
    assert campaigns.returncode == 0 and "bc-vs-bstsmc-wind" in campaigns.stdout, campaigns.stderr


@pytest.mark.slow
def test_wheel_installs_into_a_fresh_venv_and_runs(tmp_path):
    wheel = _wheel(tmp_path)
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
    suite = subprocess.run([exe, "benchmark", "--show-suite"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert suite.returncode == 0 and 'suite = "v1"' in suite.stdout  # the suite file ships in the wheel

    text = subprocess.run([exe, "scenario", "show", "paper-stabilization"], capture_output=True, text=True,
                          cwd=tmp_path, check=True).stdout
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 25.0", "duration = 0.3"))
    run = subprocess.run([exe, "run", str(short), "--out", str(tmp_path / "o")], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "paper-stabilization: ok" in run.stdout and (tmp_path / "o" / "result.parquet").exists()


def _copy_of_the_project(dest):
    """The project's files as a clone would have them (tracked and new, not ignored), without .venv or outputs."""
    import shutil

    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.splitlines()
    for name in files:
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def test_the_readme_commands_run_in_the_test_environment(tmp_path, capsys, monkeypatch):
    """The README's campaign, report, re-run and animation commands as it writes them (smaller sizes),
    in this environment; the slow test below runs them in a fresh clone after the README's setup."""
    from tiltquad.cli import main

    readme = (ROOT / "README.md").read_text()
    for command in ("tiltquad campaign bc-vs-bstsmc-wind --out camp --runs 200", "tiltquad campaign-report camp",
                    "tiltquad benchmark --controller bc --rerun push:fast:7 --out one",
                    "tiltquad animate DIR/runs/tracking-bstsmc-wind.parquet --out fly.gif"):
        assert command in readme, f"the README no longer shows: {command}"
    monkeypatch.chdir(tmp_path)
    assert main(["campaign", "bc-vs-bstsmc-wind", "--out", "camp", "--runs", "3", "--jobs", "1"]) == 0
    assert main(["campaign-report", "camp"]) == 0 and (tmp_path / "camp" / "campaign-report.html").exists()
    assert main(["benchmark", "--controller", "bc", "--rerun", "push:fast:7", "--out", "one"]) in (0, 1)
    assert "bc on push, tier fast, seed 7" in capsys.readouterr().out and (tmp_path / "one" / "result.parquet").exists()
    assert main(["animate", "one/result.parquet", "--out", "fly.gif", "--end", "0.5", "--fps", "10"]) == 0
    assert (tmp_path / "fly.gif").stat().st_size > 0


@pytest.mark.slow
def test_the_readme_commands_work_after_its_setup_command(tmp_path):
    """The README's quick start sets up a fresh .venv; its campaign, report and animation commands then
    work in it, the MP4 included (the extras come with the setup)."""
    import time

    readme = (ROOT / "README.md").read_text()
    setup = "tools/reproduce.sh results"
    campaign = "tiltquad campaign bc-vs-bstsmc-wind --out camp --runs 200"
    report = "tiltquad campaign-report camp"
    animate = "tiltquad animate DIR/runs/tracking-bstsmc-wind.parquet --out fly.gif"
    gym = "python examples/gym_residual.py"
    rerun = "tiltquad benchmark --controller bc --rerun push:fast:7 --out one"
    for command in (setup, campaign, report, animate, gym, rerun):
        assert command in readme, f"the README no longer shows: {command}"
    project = _copy_of_the_project(tmp_path / "clone")
    env = {k: v for k, v in __import__("os").environ.items() if not k.startswith("VIRTUAL_ENV")}
    env["PYTHON"] = sys.executable
    walls = {}

    def run(command, timeout=900):
        start = time.perf_counter()
        out = subprocess.run(command, shell=True, cwd=project, env=env, capture_output=True, text=True, timeout=timeout)
        walls[command] = time.perf_counter() - start
        assert out.returncode == 0, f"{command}: exit {out.returncode}\n{out.stderr[-2000:]}"
        return out

    run(setup, timeout=1500)
    assert (project / "results" / "report.html").exists()
    exe = project / ".venv" / "bin" / "tiltquad"
    run(f"{exe} {campaign.removeprefix('tiltquad ')}")
    import pyarrow.parquet as pq

    assert pq.read_table(project / "camp" / "runs.parquet").num_rows == 200
    run(f"{exe} {report.removeprefix('tiltquad ')}")
    assert (project / "camp" / "campaign-report.html").exists()
    out = run(f"{exe} {rerun.removeprefix('tiltquad ')}")
    assert "bc on push, tier fast, seed 7" in out.stdout and (project / "one" / "result.parquet").exists()
    run(f"{exe} animate results/runs/tracking-bstsmc-wind.parquet --out x.mp4 --end 4")
    import imageio_ffmpeg

    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(project / "x.mp4"))
    assert frames == 61
    # the learning example (a short search) in the fresh .venv: its gym extra came with the setup
    out = run(f"{project / '.venv' / 'bin' / 'python'} examples/gym_residual.py --generations 2 --population 8 "
              "--duration 3 --out curve.png")
    assert "best residual PD" in out.stdout and (project / "curve.png").exists()
    size = sum(p.stat().st_size for p in (project / "results").rglob("*") if p.is_file())
    print("\n".join(f"{w:7.1f} s  {c}" for c, w in walls.items()) + f"\nresults/: {size / 1e6:.1f} MB")
