import subprocess
import sys
import tomllib

import numpy as np

from tiltquad import scenarios
from tiltquad.sim import load_result


def tiltquad(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tiltquad", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def _write(tmp_path, name, edit, base="paper-stabilization"):
    import tomli_w

    data = tomllib.loads(scenarios.text(base))
    edit(data)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def test_scenario_list_and_show():
    out = tiltquad("scenario", "list")
    assert out.returncode == 0 and "paper-stabilization" in out.stdout and "paper-tracking" in out.stdout
    show = tiltquad("scenario", "show", "paper-tracking")
    assert show.returncode == 0 and tomllib.loads(show.stdout)["reference"]["kind"] == "helix"
    bad = tiltquad("scenario", "show", "nope")
    assert bad.returncode == 2 and "no shipped scenario named 'nope'" in bad.stderr and "Traceback" not in bad.stderr


def test_run_a_short_scenario(tmp_path):
    path = _write(tmp_path, "short.toml", lambda d: d.update(duration=0.5))
    out = tiltquad("run", str(path), "--out", str(tmp_path / "o"), "--csv")
    assert out.returncode == 0, out.stderr
    res = load_result(tmp_path / "o" / "result.parquet")
    assert res.ok and res.samples == 501
    # "ok" is that it completed; the final error is printed beside it (issue 23)
    line = next(x for x in out.stdout.splitlines() if x.startswith("final error [m, rad]: "))
    assert f"q2 {res.e1[-1, 7]:.3g}" in line and f"x {res.e1[-1, 0]:.3g}" in line
    assert tiltquad("run", str(path), "--out", str(tmp_path / "parquet-only")).returncode == 0
    assert [p.name for p in (tmp_path / "parquet-only").iterdir()] == ["result.parquet"]  # CSV only on request
    header = (tmp_path / "o" / "result.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "xi_theta" in header and "w_4" in header and "tau_tau2" in header


def test_run_takes_a_shipped_scenario_by_name_and_refuses_an_unknown_one(tmp_path):
    out = tiltquad("run", "decoupling-rotate", "--out", str(tmp_path / "o"))
    assert out.returncode == 0 and "decoupling-rotate: ok" in out.stdout, out.stderr
    bad = tiltquad("run", "no-such-scenario", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip() == ("error: no-such-scenario: no such scenario file, nor a shipped scenario ("
                                  + ", ".join(scenarios.names()) + ")")


def test_user_error_is_one_line_without_traceback(tmp_path):
    path = _write(tmp_path, "neg.toml", lambda d: d.setdefault("robot", {}).setdefault("body", {}).update(mass=-1.0))
    out = tiltquad("run", str(path), "--out", str(tmp_path / "o"))
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [f"error: {path}: robot.body.mass: must be greater than 0"]
    assert not (tmp_path / "o").exists()


def test_singular_run_exits_nonzero_and_keeps_its_samples(tmp_path):
    def edit(d):
        d["controller"] = {"kind": "bc"}
        d["reference"]["xi"][4] = 2.0
        d["duration"] = 5.0

    out = tiltquad("run", str(_write(tmp_path, "sing.toml", edit)), "--out", str(tmp_path / "o"))
    assert out.returncode == 1 and "singularity" in out.stdout and "Traceback" not in out.stderr
    res = load_result(tmp_path / "o" / "result.parquet")
    assert res.status == "singularity" and 10 < res.samples < 5001 and np.all(np.isfinite(res.xi))


def test_unreachable_reference_exits_nonzero_and_keeps_its_samples(tmp_path):
    def edit(d):
        d["reference"]["attitude_amplitude"] = [0.0, 1.7, 0.0]
        d["reference"]["attitude_rate"] = 50.0
        d["reference"]["t_start"] = 0.0
        d["duration"] = 0.2
        d["rms_windows"] = []

    out = tiltquad("run", str(_write(tmp_path, "unr.toml", edit, base="paper-tracking")), "--out", str(tmp_path / "o"))
    assert out.returncode == 1 and "unreachable_reference" in out.stdout and "Euler chart" in out.stdout
    res = load_result(tmp_path / "o" / "result.parquet")
    assert res.status == "unreachable_reference" and 0 < res.samples < 201


def test_nan_in_a_file_is_rejected(tmp_path):
    path = _write(tmp_path, "nan.toml", lambda d: d["controller"].update(rho1=float("nan")))
    out = tiltquad("run", str(path))
    assert out.returncode == 2 and "controller.rho1: must be a finite number" in out.stderr


def test_import_tiltquad_stays_light():
    code = "import sys, tiltquad; bad = [m for m in ('pinocchio', 'matplotlib', 'pydantic', 'scipy') if m in sys.modules]; print(bad)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "[]"


def test_reproduce_exits_0_when_the_study_was_made_whatever_its_runs_did(monkeypatch, tmp_path, capsys):
    import tiltquad.studies.study
    from tiltquad.cli import main

    doc = {"runs": [{"id": "stabilization-bstsmc-wind", "scenario": "stabilization", "controller": "bstsmc", "wind": True,
                     "status": "crashed: stopped at t = 4.0 s: ...", "samples": 4000,
                     "message": "stopped at t = 4.0 s", "wall_s": 0.1}]}
    monkeypatch.setattr(tiltquad.studies.study, "reproduce", lambda *a, **k: type("S", (), {"doc": doc})())
    assert main(["reproduce", "--out", str(tmp_path), "--set", "realistic"]) == 0
    assert "crashed" in capsys.readouterr().out


def test_every_command_s_help_prints(capsys):
    """`tiltquad COMMAND --help` for every command (issue 22: a '%' in one help text was a traceback)."""
    import argparse

    import pytest

    from tiltquad.cli import build_parser, main

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert len(commands) >= 9
    for name in commands:
        with pytest.raises(SystemExit) as stop:
            main([name, "--help"])
        assert stop.value.code == 0, name
        assert capsys.readouterr().out.startswith("usage: tiltquad " + name), name


def test_a_signal_after_the_command_is_done_does_not_kill_the_process():
    """Issue 22: a SIGTERM in a command's last moments killed it by the signal (143, no word): the default
    handler was put back before the process ended. As the process's command, main leaves both ignored."""
    code = ("import os, signal, sys\n"
            "sys.argv = ['tiltquad', 'scenario', 'list']\n"
            "from tiltquad.cli import main\n"
            "code = main()\n"
            "os.kill(os.getpid(), signal.SIGTERM)\n"
            "os.kill(os.getpid(), signal.SIGINT)\n"
            "print('alive', code, file=sys.stderr)\n"
            "sys.exit(code)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "alive 0" in out.stderr, (out.returncode, out.stderr)
