"""Progress is shown to a person at a terminal and to nobody else; GIFs keep the frame rate they state."""

import os
import pty
import subprocess
import sys
import time

from tiltquad import scenarios


def _run_with_terminal_stderr(args, cwd):
    """Run the CLI with stderr on a pseudo-terminal; return (exit code, what the terminal got)."""
    import fcntl
    import struct
    import termios

    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a terminal 100 columns wide
    proc = subprocess.Popen([sys.executable, "-m", "tiltquad", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=follower, stdin=subprocess.DEVNULL)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
        _run_with_terminal_stderr.times.append(time.perf_counter())
    proc.wait(timeout=300)
    os.close(leader)
    return proc.returncode, b"".join(chunks).decode(errors="replace")


_run_with_terminal_stderr.times = []  # when each chunk reached the terminal (s, perf_counter)


def test_progress_shows_on_a_terminal_only_and_quiet_silences_it(tmp_path):
    text = scenarios.text("paper-stabilization").replace("duration = 25.0", "duration = 2.0")
    (tmp_path / "s.toml").write_text(text)
    from tiltquad.scenarios.assemble import run_scenario
    from tiltquad.scenarios import load as load_scenario

    result = run_scenario(load_scenario(tmp_path / "s.toml"))
    result.save_parquet(tmp_path / "r.parquet")
    args = ["animate", str(tmp_path / "r.parquet"), "--out", str(tmp_path / "a.gif"), "--jobs", "1", "--end", "0.5"]
    code, seen = _run_with_terminal_stderr(args, tmp_path)
    assert code == 0 and "frame" in seen and "a.gif" in seen  # tqdm's bar: "animation a.gif: ... frame/s"
    code, seen = _run_with_terminal_stderr(["--quiet", *args], tmp_path)
    assert code == 0 and "frame" not in seen
    piped = subprocess.run([sys.executable, "-m", "tiltquad", *args], cwd=tmp_path, capture_output=True, text=True)
    assert piped.returncode == 0 and piped.stderr == ""  # not a terminal: nothing


def test_gif_frame_durations_keep_the_stated_rate():
    from tiltquad.report.animation import gif_durations

    for fps in (15, 8, 10, 12.5, 24, 30):
        d = gif_durations(300, fps)
        assert all(x % 10 == 0 and x >= 10 for x in d)
        elapsed = __import__("numpy").cumsum(d)
        ideal = 1000 * __import__("numpy").arange(1, 301) / fps
        assert abs(elapsed - ideal).max() <= 5.0 + 1e-9, fps


def test_no_wait_on_a_terminal_is_longer_than_two_seconds_without_something_moving(tmp_path):
    """Issue 23: from a command's first output to its end, a terminal sees something new at least every
    2 s (the compiled loop reports after each slice of about 0.2 s; notes and bars redraw their elapsed
    time every second): here a compiled run of 120 s simulated, seconds of wall time."""
    text = scenarios.text("paper-stabilization").replace("duration = 25.0", "duration = 120.0")
    (tmp_path / "long.toml").write_text(text)
    times = _run_with_terminal_stderr.times
    times.clear()
    code, seen = _run_with_terminal_stderr(["run", str(tmp_path / "long.toml"), "--out", str(tmp_path / "o")],
                                           tmp_path)
    assert code == 0, seen
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert "sample" in seen  # the bar of samples
    assert max(gaps) < 2.0, (max(gaps), seen[-500:])
