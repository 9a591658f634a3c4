"""The promise: no hang: what would wait forever is refused or bounded before any work.

Each test's name says the promise it checks: ``test_promise_<promise>_<case>`` (the promises: refused_before_work,
refused_not_internal, refused_not_misreported, one_line, no_silent_wrong_number, no_silent_mix,
nothing_lost, no_hang, no_traceback and no_orphans)."""

from promises import *  # noqa: F401,F403


def test_promise_no_hang_a_locked_folder_is_refused_at_once(tmp_path):
    from tiltquad.campaign.runner import FolderLock

    camp, _ = _campaign(tmp_path, runs=2)
    out = tmp_path / "o"
    out.mkdir()
    with FolderLock(out):
        other = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(out), "--jobs", "1"],
                               capture_output=True, text=True, timeout=120)
    assert other.returncode == 2 and other.stderr.count("\n") == 1, other.stderr
    assert f"{out} is in use by a campaign running now (pid {os.getpid()})" in other.stderr
    assert not (out / "rows.jsonl").exists()
    assert not (out / ".lock").exists()  # released, its file removed (issue 23: it stayed after a finish)
    (out / ".lock").write_text("pid 1")  # the file a SIGKILLed campaign leaves holds no lock
    done = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(out), "--jobs", "1"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert not (out / ".lock").exists()


def test_promise_no_hang_a_signal_whose_exception_was_dropped_still_stops_the_campaign():
    """CPython drops an exception raised while a finalizer runs; the campaign's flag survives it."""
    from tiltquad.campaign.runner import _Interrupts

    before = signal.getsignal(signal.SIGINT)
    with _Interrupts() as stop:
        assert signal.getsignal(signal.SIGINT) == stop._handle
        stop.check()  # nothing came yet
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.1)
        except KeyboardInterrupt:
            pass  # as if dropped inside a __del__
        with pytest.raises(KeyboardInterrupt):
            stop.check()
    assert signal.getsignal(signal.SIGINT) == before


@pytest.mark.parametrize("reply", [None, b"\xff" * 64 + b"garbage\r\n" * 8], ids=["silent", "garbage"])
def test_promise_no_hang_a_server_that_is_not_a_dask_scheduler_is_refused_in_seconds(tmp_path, reply):
    camp, _ = _campaign(tmp_path, runs=2)
    port = _server(reply)
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(tmp_path / "o"),
                          "--dask-scheduler", f"tcp://127.0.0.1:{port}", "--dask-wait", "2"],
                         capture_output=True, text=True, timeout=90)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "--dask-scheduler" in lines[0] and f"127.0.0.1:{port}" in lines[0], out.stderr
    assert time.perf_counter() - start < 40  # the 2 s asked, 2 s of grace, and the interpreter's start
    assert not (tmp_path / "o").exists()  # refused before --out is made


def test_promise_no_hang_animate_bounds_its_frames_before_any_work(tmp_path, capsys):
    from tiltquad.scenarios.assemble import run_scenario

    sc = scenarios.load("paper-stabilization").with_changes(duration=1.0)
    path = tmp_path / "r.parquet"
    run_scenario(sc).save_parquet(path)
    start = time.perf_counter()
    assert "--fps: at most 100" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--fps", "1e9")
    assert "20000" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--fps", "100", "--speed", "0.001")
    assert "--end" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--start", "0.8", "--end", "0.2")
    assert "--start" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--start", "5")
    assert time.perf_counter() - start < 30 and not (tmp_path / "a.gif").exists()
    # an --end past the run animates to its end (it was passed on unclamped: 2000 s was exit 3, 10 s drew
    # 151 frames where the frames were counted to the run's end)
    from tiltquad.report.animation import frame_count

    for end in ("2000", "1e300"):
        assert main(["animate", str(path), "--out", str(tmp_path / "b.gif"), "--fps", "3", "--end", end]) == 0
        assert f"{frame_count(0.0, 1.0, 3.0, 1.0)} frames" in capsys.readouterr().out


def test_promise_no_hang_a_csv_wind_that_is_a_fifo_is_refused(tmp_path, capsys):
    fifo = tmp_path / "wind.csv"
    os.mkfifo(fifo)
    path = _scenario(tmp_path, wind={"kind": "csv", "file": "wind.csv"})
    assert "wind.file: " in refused(capsys, "run", path, "--out", tmp_path / "o")


def test_promise_no_hang_a_local_dask_cluster_is_bounded_before_any_work(tmp_path, capsys):
    """Issue 22: --dask-local 100000 started 100,000 worker processes and took the machine down (no output
    for over a minute); it is refused at once, as --jobs is."""
    for command in (["campaign", "bc-vs-bstsmc-wind", "--runs", "1"], ["benchmark", "--controller", "bc"]):
        line = refused(capsys, *command, "--out", tmp_path / "o", "--dask-local", "100000")
        assert "--dask-local: must be in 1 .." in line and "got 100000" in line
        assert not (tmp_path / "o").exists()


def test_promise_no_hang_the_dask_wait_is_bounded_and_only_with_a_scheduler(tmp_path, capsys):
    """--dask-wait: the seconds a scheduler has to answer; an endless or absurd wait is refused before any work."""
    for command in (["campaign", "bc-vs-bstsmc-wind", "--runs", "1"], ["benchmark", "--controller", "bc"]):
        for wait in ("0", "-1", "nan", "inf", "1e9"):
            line = refused(capsys, *command, "--out", tmp_path / "o", "--dask-scheduler", "tcp://127.0.0.1:9",
                           "--dask-wait", wait)
            assert "--dask-wait: must be in (0, 600] s" in line, line
        assert "only with --dask-scheduler" in refused(capsys, *command, "--out", tmp_path / "o", "--dask-wait", "5")
        assert not (tmp_path / "o").exists()


def test_promise_no_hang_a_compiled_law_that_does_not_return_is_stopped_by_a_signal(tmp_path, monkeypatch, capsys):
    """The adversarial rerun's known hang: a compiled law that never returns held the interpreter, so
    Ctrl-C and SIGTERM did nothing. The compiled loop now runs off the main thread, whose handler sees
    the signal; it waits ``SLICE_GRACE`` s for the slice, then keeps the samples logged before the law
    stuck and exits 130. (The law here is stuck for a few seconds, not for ever, so that its thread
    ends with the test.)"""
    import threading

    from tiltquad.sim import load_result, slices

    (tmp_path / "stuck_law.py").write_text(_STUCK_LAW)
    law = {"kind": "compiled", "law": "stuck_law.py:law"}
    warm = _scenario(tmp_path, "warm.toml", duration=0.05, controller={**law, "params": [1.0, 0.0]})
    assert main(["run", str(warm), "--out", str(tmp_path / "warm")]) == 0  # compiled: the run below starts at once
    path = _scenario(tmp_path, "stuck.toml", duration=5.0, controller={**law, "params": [0.0495, 3e9]})
    monkeypatch.setattr(slices, "SLICE_GRACE", 0.5)
    monkeypatch.setattr(slices, "ABANDONED", [])

    def interrupt():  # once the loop's thread runs (stuck at its 51st sample within milliseconds)
        while not any(t.name == "tiltquad-compiled-slice" for t in threading.enumerate()):
            time.sleep(0.01)
        time.sleep(0.3)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt, daemon=True).start()
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    said = capsys.readouterr()
    assert code == 130, said.err
    assert "had not returned 0.5 s later (a compiled law that never returns?)" in said.out
    assert "(50 samples) is saved" in said.err
    result = load_result(tmp_path / "out" / "result.parquet")
    assert result.status == "interrupted" and len(result.t) == 50 and np.isfinite(result.xi).all()
    assert len(slices.ABANDONED) == 1
    slices.ABANDONED[0].join(300)  # the stuck sample ends, then its slice
    assert not slices.ABANDONED[0].is_alive()


def test_promise_no_hang_a_campaign_stopped_does_not_wait_for_a_run_that_never_ends(tmp_path):
    """A campaign's stop waited for its workers' runs in flight (``shutdown(wait=True)``): a worker held
    by a compiled law that never returns kept the command for ever after SIGTERM. The workers are
    now killed on a stop (their runs in flight are dropped either way)."""
    (tmp_path / "stuck_law.py").write_text(_STUCK_LAW)
    # runs of 0.03 s end before the law sticks (at 0.05 s); runs of 5 s stick (1e12 additions: hours)
    base = _scenario(tmp_path, "base.toml", duration=5.0,
                     controller={"kind": "compiled", "law": "stuck_law.py:law", "params": [0.0495, 1e12]})
    camp = tmp_path / "camp.toml"
    camp.write_text(f'name = "stuck"\nbase = "{base}"\nruns = 6\n[[vary]]\nfield = "duration"\nvalues = [0.03, 5.0]\n')
    out = tmp_path / "o"
    proc = _start_campaign(camp, out, "--jobs", "2")  # once a first run is done
    workers = _children(proc.pid)
    assert proc.poll() is None and workers
    time.sleep(1.0)  # the other worker is stuck in its run
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode == 130 and proc.stderr.read().strip().endswith("interrupted")
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "workers left running"
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert rows and all(r["status"] == "ok" and r["param:duration"] == 0.03 for r in rows), rows


def test_promise_no_hang_an_interrupted_exit_is_bounded_even_when_a_thread_never_ends():
    """Issue 37 (the adversarial set's int-reproduce-term, once in about ten tries of it): reproduce under
    SIGTERM said 'interrupted', its files written, and was alive 180 s later: the interpreter's exit
    joined a pool thread that never ended. An interrupted command's process now ends within its grace."""
    script = ("import threading, time\n"
              "from tiltquad.cli import exit_within\n"
              "threading.Thread(target=time.sleep, args=(600,)).start()  # a thread the exit would join\n"
              "print('saved', flush=True)\n"
              "exit_within(0.5, 130)\n")
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 130 and done.stdout == "saved\n", done
    assert time.perf_counter() - start < 30
    quick = subprocess.run([sys.executable, "-c", "import sys\nfrom tiltquad.cli import exit_within\n"
                            "exit_within(30.0, 130)\nsys.exit(0)"], capture_output=True, text=True, timeout=60)
    assert quick.returncode == 0  # a process that ends by itself ends with its own code
