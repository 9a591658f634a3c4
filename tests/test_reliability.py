"""Nothing wrong, nothing lost: each input a careless user can give either runs or is refused
before any work (exit 2, one line naming the file and the field); results computed survive a
failed write; campaigns refuse to mix, take a lock, and leave no orphan workers.

Each test's name says the promise it checks: ``test_promise_<promise>_<case>``, the promises being
refused_before_work, refused_not_internal, refused_not_misreported, one_line, no_silent_wrong_number,
no_silent_mix, nothing_lost, no_hang, no_traceback and no_orphans."""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

from tiltquad import scenarios
from tiltquad.cli import main


def _scenario(tmp_path, name="s.toml", base="paper-stabilization", **top):
    import tomli_w

    data = tomllib.loads(scenarios.text(base))
    data.update(top)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def refused(capsys, *argv):
    """Run the command in this process; assert exit 2 with exactly one line; return that line."""
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0], err
    return err[0]


# --- silently wrong results, now refused ---------------------------------------------------------


def test_promise_refused_before_work_api_arrays_that_would_reach_compiled_code():
    from tiltquad.control import BacksteppingController
    from tiltquad.dynamics import Dynamics
    from tiltquad.reference import Setpoint
    from tiltquad.robot import Robot
    from tiltquad.sim import Plant, simulate

    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    with pytest.raises(ValueError, match=r"reference.xi: expected shape \(8,\)"):
        Setpoint([0, 0, -9])  # the example: three values read as eight
    with pytest.raises(ValueError, match="reference.xi: values must be finite"):
        Setpoint([0, 0, -9, 0, 0, 0, 1, np.nan])
    run = lambda **kw: simulate(Plant(r), BacksteppingController(Dynamics(r)), Setpoint(xi0 + 0.1),  # noqa: E731
                                **{"xi0": xi0, "duration": 0.05, "sample_time": 1e-3, **kw})
    for kw, match in [({"xi0": xi0[:5]}, "xi0: need 8 values"), ({"xi0": xi0 * np.nan}, "xi0: values must be finite"),
                      ({"dxi0": np.full(8, np.inf)}, "dxi0: values must be finite"),
                      ({"xi0": xi0.astype(complex)}, "xi0: must be real numbers"),
                      ({"duration": 1e9}, "duration: .* samples, .* GiB; this machine has"),
                      ({"substeps": 2.5}, "substeps: must be a whole number")]:
        with pytest.raises(ValueError, match=match):
            run(**kw)
    assert run().ok


def test_promise_refused_before_work_rms_windows_outside_the_run(tmp_path, capsys):
    path = _scenario(tmp_path, duration=0.5, rms_windows=[[2.0, 3.0]])
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert f"{path}: rms_windows.0: [2.0, 3.0) s ends after the run (duration 0.5 s)" in line
    assert not (tmp_path / "o").exists()
    line = refused(capsys, "run", _scenario(tmp_path, "rev.toml", rms_windows=[[3.0, 2.0]]), "--out", tmp_path / "o")
    assert "rms_windows.0: [3.0, 2.0) must satisfy 0 <= start < end" in line


def test_promise_nothing_lost_export_mat_keeps_runs_whose_files_share_a_name(tmp_path, capsys):
    from scipy.io import loadmat

    for folder, xi in (("A", 0.1), ("B", 0.3)):
        path = _scenario(tmp_path, f"{folder}.toml", duration=0.2)
        assert main(["run", str(path), "--out", str(tmp_path / folder)]) == 0
    capsys.readouterr()
    assert main(["export-mat", str(tmp_path / "A" / "result.parquet"), str(tmp_path / "B" / "result.parquet"),
                 "--out", str(tmp_path / "both.mat")]) == 0
    names = sorted(k for k in loadmat(tmp_path / "both.mat") if not k.startswith("__"))
    assert names == ["A_result", "B_result"]


def test_promise_nothing_lost_matlab_names_never_collide():
    from tiltquad.export import _matlab_name

    taken = {}
    for name in ("a-b", "a_b", "a b", "1x", "x" * 80, "x" * 81):
        taken[_matlab_name(name, taken)] = name
    assert len(taken) == 6 and all(len(k) <= 63 and k[0].isalpha() for k in taken)


def test_promise_refused_not_misreported_a_csv_wind_with_nan_times(tmp_path, capsys):
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,1,0,0\nnan,1,0,0\n2,0,0,0\n")
    path = _scenario(tmp_path, wind={"kind": "csv", "file": "w.csv"})
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert "wind.file" in line and "finite" in line and str(path) in line


# --- tracebacks with exit 1, now one line with exit 2 --------------------------------------------


@pytest.mark.parametrize("content, expected", [
    (b"\x00\x01\x02\xff\xfe binary", "not a text (UTF-8) scenario file"),
    ("duration = 1.0 # caf\u00e9\n".encode("latin-1"), "not a text (UTF-8) scenario file"),
    (scenarios.text("paper-stabilization").replace("duration = ", 'duration = "10**400" #', 1).encode(),
     "duration: cannot read '10**400'"),
])
def test_promise_refused_before_work_unreadable_or_overflowing_files(tmp_path, capsys, content, expected):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    assert expected in refused(capsys, "run", path, "--out", tmp_path / "o")
    if expected.startswith("not a text"):
        camp = tmp_path / "bad-campaign.toml"
        camp.write_bytes(content)
        assert f"{camp}: not a text (UTF-8) campaign file" in refused(capsys, "campaign", camp, "--out", tmp_path / "c")


def test_promise_refused_before_work_an_overflowing_campaign_value(tmp_path, capsys):
    camp = tmp_path / "c.toml"
    camp.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\n'
                    '[[vary]]\nfield = "duration"\nvalues = ["10**400"]\n')
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert str(camp) in line and "10**400" in line


def test_promise_refused_before_work_a_plant_with_another_rotor_count(tmp_path, capsys):
    path = _scenario(tmp_path, plant={"rotors": {"positions": [[0.3, 0, 0], [0, 0.3, 0], [-0.3, 0, 0]]}})
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert "plant" in line and str(path) in line


def test_promise_refused_before_work_bad_out_paths(tmp_path, capsys):
    path = _scenario(tmp_path, duration=0.2)
    (tmp_path / "afile").write_text("x")
    assert "exists and is not a folder" in refused(capsys, "run", path, "--out", tmp_path / "afile")
    assert "cannot write in /proc/tiltquad" in refused(capsys, "run", path, "--out", "/proc/tiltquad")
    assert "--out" in refused(capsys, "campaign", "bc-vs-bstsmc-wind", "--runs", "2", "--out", tmp_path / "afile")
    assert "--out" in refused(capsys, "reproduce", "--out", tmp_path / "afile")
    assert "is a folder" in refused(capsys, "export-urdf", "--out", tmp_path)
    assert "must end in .urdf" in refused(capsys, "export-urdf", "--out", tmp_path / "robot.txt")


def test_promise_refused_before_work_what_cannot_fit_in_memory(tmp_path, capsys):
    start = time.perf_counter()
    line = refused(capsys, "run", _scenario(tmp_path, duration=1e6), "--out", tmp_path / "o")
    assert "duration" in line and "GiB" in line
    assert "--runs: must be in 1 .. 1000000" in refused(capsys, "campaign", "bc-vs-bstsmc-wind", "--runs",
                                                         "1000000000", "--out", tmp_path / "c")
    assert time.perf_counter() - start < 30


def test_promise_refused_before_work_a_corrupt_campaign_record(tmp_path, capsys):
    out = tmp_path / "c"
    out.mkdir()
    (out / "campaign.json").write_text("{not json")
    line = refused(capsys, "campaign", "bc-vs-bstsmc-wind", "--runs", "2", "--out", out)
    assert "campaign.json: not a campaign record" in line


def test_promise_one_line_a_bad_vary_is_named(tmp_path, capsys):
    camp = tmp_path / "c.toml"
    camp.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\n'
                    '[[vary]]\nfield = "wind.amplitude.0"\ndistribution = "uniform"\nlow = 3.0\nhigh = "x"\n')
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert str(camp) in line and "vary.0.high" in line


def test_promise_refused_before_work_a_campaign_whose_base_has_a_bad_field(tmp_path, capsys):
    base = _scenario(tmp_path, "base.toml", rms_windows=[[3.0, 2.0]])
    camp = tmp_path / "c.toml"
    camp.write_text(f'name = "c"\nbase = "{base}"\nruns = 2\n[[vary]]\nfield = "duration"\nvalues = [0.2]\n')
    assert "rms_windows.0" in refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert not (tmp_path / "o" / "rows.jsonl").exists()


# --- results survive a failed write --------------------------------------------------------------


def test_promise_nothing_lost_a_result_that_cannot_be_written_is_saved_elsewhere(tmp_path, capsys):
    path = _scenario(tmp_path, duration=0.2)
    out = tmp_path / "o"
    (out / "result.parquet").mkdir(parents=True)  # the example: the file's place is a folder
    code = main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and f"could not write {out / 'result.parquet'}" in err[0], err
    saved = err[0].split("saved ")[-1]
    from tiltquad.sim import load_result

    assert load_result(saved).ok and load_result(saved).samples == 201


def test_promise_nothing_lost_on_a_full_disk(tmp_path, monkeypatch):
    import errno

    from tiltquad.outputs import OutputError, save_files

    def full(path):
        raise OSError(errno.ENOSPC, "No space left on device")

    def fine(path):
        path.write_text("kept")

    target = tmp_path / "o"
    target.mkdir()
    calls = {"n": 0}

    def full_only_here(path):
        calls["n"] += 1
        if path.parent == target:
            full(path)
        fine(path)

    with pytest.raises(OutputError) as exc:
        save_files({"a.txt": fine, "b.txt": full_only_here}, target)
    assert (target / "a.txt").read_text() == "kept"
    assert "No space left on device" in str(exc.value)
    assert [p.read_text() for p in exc.value.saved] == ["kept", "kept"]
    assert not list(target.glob(".b.part-*"))  # no half-written temporary left behind


# --- campaigns ---------------------------------------------------------------------------------------

CAMPAIGN = """
name = "rel"
base = "{base}"
runs = {runs}
seed = 3

[[vary]]
field = "controller.kind"
values = ["bc", "bstsmc"]

[[vary]]
field = "duration"
values = [{duration}]
"""


def _campaign(tmp_path, runs=6, duration=0.3):
    base = _scenario(tmp_path, "base.toml", duration=2.0)
    path = tmp_path / "camp.toml"
    path.write_text(CAMPAIGN.format(base=base, runs=runs, duration=duration))
    return path, base


def test_promise_no_silent_mix_resuming_after_the_base_changed(tmp_path, capsys):
    camp, base = _campaign(tmp_path, runs=3)
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 0
    capsys.readouterr()
    import tomli_w

    data = tomllib.loads(base.read_text())
    data["reference"]["xi"][0] += 0.1  # the base edited between two sessions of the campaign
    base.write_text(tomli_w.dumps(data))
    line = refused(capsys, "campaign", camp, "--out", out, "--jobs", "1", "--runs", "6")
    assert "base scenario (or a file it reads) changed" in line and "--force-new" in line
    assert len((out / "rows.jsonl").read_text().splitlines()) == 3  # nothing added to the old rows
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1", "--force-new"]) == 0
    assert len((out / "rows.jsonl").read_text().splitlines()) == 3
    assert len(list(out.glob("rows.jsonl.old-*"))) == 1


def test_promise_no_silent_mix_a_csv_the_base_reads_is_part_of_its_identity(tmp_path, capsys):
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,1,0,0\n2,0,0,0\n")
    base = _scenario(tmp_path, "base.toml", wind={"kind": "csv", "file": "w.csv"})
    camp = tmp_path / "camp.toml"
    camp.write_text(CAMPAIGN.format(base=base, runs=2, duration=0.2))
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 0
    capsys.readouterr()
    (tmp_path / "w.csv").write_text("t,fx,fy,fz\n0,2,0,0\n2,0,0,0\n")
    assert "changed" in refused(capsys, "campaign", camp, "--out", out, "--jobs", "1")


def test_promise_nothing_lost_a_torn_last_row_is_cut_and_the_run_redone(tmp_path):
    from tiltquad.campaign import load_campaign, run_campaign

    camp, _ = _campaign(tmp_path, runs=4)
    out = tmp_path / "o"
    whole = run_campaign(load_campaign(camp), tmp_path / "whole", jobs=1, progress=False).to_pylist()
    run_campaign(load_campaign(camp, runs=2), out, jobs=1, progress=False)
    rows = out / "rows.jsonl"
    lines = rows.read_text().splitlines(keepends=True)
    rows.write_text(lines[0] + lines[1][: len(lines[1]) // 2])  # a crash in the middle of row 1
    again = run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist()
    assert again == whole
    ids = [json.loads(line)["run_id"] for line in rows.read_text().splitlines()]
    assert sorted(ids) == [0, 1, 2, 3]


def _children(pid):
    """PIDs whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _start_campaign(camp, out, *extra):
    proc = subprocess.Popen([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rows = out / "rows.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline and not (rows.exists() and rows.read_text().count("\n") >= 1):
        time.sleep(0.05)
    assert rows.exists(), proc.stderr.read() if proc.poll() is not None else "no row in 240 s"
    return proc


@pytest.mark.parametrize("sig, jobs", [(signal.SIGTERM, 2), (signal.SIGKILL, 2), (signal.SIGINT, 1), (signal.SIGTERM, 1)])
def test_promise_no_orphans_workers_die_with_the_campaign_and_no_run_is_lost(tmp_path, sig, jobs):
    camp, _ = _campaign(tmp_path, runs=400, duration=6.0)
    out = tmp_path / "o"
    proc = _start_campaign(camp, out, "--jobs", str(jobs))
    time.sleep(0.5)  # let it be inside a run (a signal mid compiled loop must not be taken for a failure)
    workers = _children(proc.pid)
    assert proc.poll() is None, "the campaign ended before it could be signalled"
    assert jobs == 1 or workers, "no worker processes"
    proc.send_signal(sig)
    proc.wait(timeout=60)
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers), "orphan workers left running"
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert rows and all(r["status"] == "ok" for r in rows), [r for r in rows if r["status"] != "ok"][:1]
    if sig != signal.SIGKILL:
        assert proc.returncode == 130 and proc.stderr.read().strip().endswith("interrupted")
        import pyarrow.parquet as pq

        assert pq.read_table(out / "runs.parquet").num_rows == len(rows)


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


def test_promise_no_silent_mix_a_second_writer_is_refused_at_once(tmp_path):
    camp, _ = _campaign(tmp_path, runs=400, duration=6.0)
    out = tmp_path / "o"
    first = _start_campaign(camp, out, "--jobs", "1")
    try:
        assert first.poll() is None, "the first campaign ended before the second started"
        start = time.perf_counter()
        second = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(out), "--jobs", "1"],
                                capture_output=True, text=True, timeout=120)
        assert second.returncode == 2 and "in use by a campaign running now" in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1 and time.perf_counter() - start < 60
        assert first.poll() is None  # the refusal came while the first one held the folder
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=60)
    ids = [json.loads(line)["run_id"] for line in (out / "rows.jsonl").read_text().splitlines()]
    assert len(ids) == len(set(ids))  # no run done twice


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


# --- round two (issue 22): silent wrong results, hangs ---------------------------------------------


def test_promise_no_silent_wrong_number_contact_is_measured_on_the_surface_touched():
    """A wall facing +y with the force loop's default normal (-x) left as it is: the measures must see
    the push on the wall touched, not report that the tool never touched."""
    from types import SimpleNamespace

    from tiltquad.metrics import contact_metrics

    sc = scenarios.load("contact-push").with_changes({"force_control.kind": "none",
                                                      "contact.surfaces.0.normal": [0.0, 1.0, 0.0]})
    assert sc.force_control.normal == (-1.0, 0.0, 0.0)
    t = np.arange(0.0, 3.0, 0.001)
    f = np.zeros((t.size, 3))
    f[t >= 1.0, 1] = 3.2  # the wall pushes the tool along its own outward normal, +y
    run = SimpleNamespace(t=t, f_contact=f, xi_e=np.zeros((t.size, 6)), xi_ed=np.zeros((t.size, 6)),
                          xi=np.zeros((t.size, 8)), x1d=np.zeros((t.size, 8)))
    m = contact_metrics(sc, run)
    assert m["first_contact_s"] == pytest.approx(1.0) and m["peak_force_n"] == pytest.approx(3.2)
    assert m["normal"] == [0.0, 1.0, 0.0] and m["force_mean_n"] == pytest.approx(3.2)


@pytest.mark.parametrize("normal", [[-1e200, 0.0, 0.0], [-1e-300, 0.0, 0.0], [-3e307, 0.0, 3e307]])
def test_promise_no_silent_wrong_number_a_huge_or_tiny_normal_keeps_its_direction(normal):
    from tiltquad.contact import SurfaceConfig, pack_surfaces
    from tiltquad.control.force import ForceControlConfig
    from tiltquad.numbers import unit_vector

    expected = np.array(normal) / np.max(np.abs(normal))
    expected /= np.linalg.norm(expected)
    surface = SurfaceConfig(point=[0.5, 0.0, -8.0], normal=normal, stiffness=5000.0)
    packed = pack_surfaces([SimpleSurface(surface)])
    np.testing.assert_allclose(packed[0, 3:6], expected, rtol=1e-15)
    np.testing.assert_allclose(ForceControlConfig(normal=normal).unit_normal, expected, rtol=1e-15)
    with pytest.raises(ValueError, match="zero"):
        unit_vector([0.0, 0.0, 0.0])


def SimpleSurface(config):  # noqa: N802 - the record pack_surfaces reads
    from types import SimpleNamespace

    return SimpleNamespace(point=config.point, normal=config.normal, stiffness=config.stiffness,
                           dissipation=config.dissipation, friction=config.friction, slip_speed=0.05)


def test_promise_no_silent_wrong_number_rms_of_a_window_not_inside_the_run_is_refused():
    from tiltquad.metrics import rms

    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    e = np.column_stack([np.sin(t), np.ones_like(t)])
    np.testing.assert_allclose(rms(t, e, 0.0, 10.0)[1], 1.0)
    for a, b in ((11.0, 12.0), (5.0, 12.0), (-1.0, 2.0), (3.0, 3.0)):
        with pytest.raises(ValueError, match="not inside this run"):
            rms(t, e, a, b)


def test_promise_nothing_lost_a_corrupt_row_mid_log_is_set_aside_and_the_rest_kept(tmp_path, capsys):
    from tiltquad.campaign import load_campaign, run_campaign

    camp, _ = _campaign(tmp_path, runs=4)
    whole = run_campaign(load_campaign(camp), tmp_path / "whole", jobs=1, progress=False).to_pylist()
    out = tmp_path / "o"
    run_campaign(load_campaign(camp), out, jobs=1, progress=False)
    rows = out / "rows.jsonl"
    lines = rows.read_text().splitlines(keepends=True)
    rows.write_text(lines[0] + "{not json at all\n" + "".join(lines[2:]))  # row 1 corrupted, rows 2, 3 after it
    capsys.readouterr()
    again = run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist()
    err = capsys.readouterr().err
    assert again == whole and "set aside 1 unreadable row" in err
    (aside,) = out.glob("rows.jsonl.bad-*")
    assert aside.read_text() == "{not json at all\n"
    ids = [json.loads(line)["run_id"] for line in rows.read_text().splitlines()]
    assert sorted(ids) == [0, 1, 2, 3]  # rows 2 and 3 kept (not run again), row 1 run again
    # valid JSON of the wrong shape (a number for the status) is set aside too, not an internal error
    lines = rows.read_text().splitlines(keepends=True)
    bad = json.loads(lines[2])
    bad["status"] = 123
    rows.write_text(lines[0] + lines[1] + json.dumps(bad) + "\n" + "".join(lines[3:]))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 1 unreadable row" in capsys.readouterr().err
    # ... and so is one whose varied field's name was garbled (valid JSON, the right types)
    lines = rows.read_text().splitlines(keepends=True)
    bad = json.loads(lines[1])
    key = next(k for k in bad if k.startswith("param:"))
    bad[key.replace("param:", "param:x#")] = bad.pop(key)
    rows.write_text(lines[0] + json.dumps(bad) + "\n" + "".join(lines[2:]))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 1 unreadable row" in capsys.readouterr().err
    # ... and rows no run of this campaign can have written: a run id out of the file's range, a seed
    # that is not its run id's (the adversarial rerun: they were kept, and an edited seed was an internal error)
    lines = rows.read_text().splitlines(keepends=True)
    extra = []
    for run_id, seed in ((-1, None), (10**9, None), (2, 10**30)):
        row = json.loads(lines[0])
        row["run_id"] = run_id
        if seed is not None:
            row["seed"] = seed
        extra.append(json.dumps(row) + "\n")
    rows.write_text(extra[2] + "".join(lines[:2]) + extra[0] + extra[1] + "".join(line for line in lines[2:]
                                                                                  if json.loads(line)["run_id"] != 2))
    assert run_campaign(load_campaign(camp), out, jobs=1, progress=False).to_pylist() == whole
    assert "set aside 3 unreadable row" in capsys.readouterr().err
    assert sorted(json.loads(line)["run_id"] for line in rows.read_text().splitlines()) == [0, 1, 2, 3]


def test_promise_no_silent_mix_a_law_s_helper_module_is_in_the_campaign_s_hash(tmp_path):
    """The adversarial rerun: a law module importing a helper of its folder; the helper edited, then a
    resume mixed rows of two laws. The hash now covers the modules of its folder a law imports."""
    from tiltquad.campaign import load_campaign

    (tmp_path / "helper.py").write_text("GAIN = 1.0\n")
    (tmp_path / "mylaw.py").write_text("import numpy\nfrom helper import GAIN\n")
    (tmp_path / "camp.toml").write_text('name = "h"\nbase = "paper-stabilization"\nruns = 2\nseed = 1\n')
    from tiltquad.campaign.plan import _module_sources

    assert [p.name for p in _module_sources(tmp_path / "mylaw.py")] == ["mylaw.py", "helper.py"]
    plan = load_campaign(tmp_path / "camp.toml")
    plan._base_dict = dict(plan._base_dict, controller={"kind": "compiled", "law": f"{tmp_path / 'mylaw.py'}:law"})
    before = plan.content_hash()
    (tmp_path / "helper.py").write_text("GAIN = 2.0\n")
    assert plan.content_hash() != before  # a resume is refused on a changed hash (tested with the CSV wind)


GRID_CAMPAIGN = """
name = "grid-files"
base = "{base}"
runs = 2
seed = 1

[[vary]]
field = "wind.file"
values = ["a.csv", "b.csv"]
"""


def test_promise_no_silent_mix_files_a_grid_names_are_read_from_its_folder_hashed_and_checked(tmp_path, capsys,
                                                                                             monkeypatch):
    folder = tmp_path / "camp"
    folder.mkdir()
    for name in ("a.csv", "b.csv"):
        (folder / name).write_text("t,fx,fy,fz\n0,1,0,0\n2,0,0,0\n")
    base = _scenario(folder, "base.toml", duration=0.2, wind={"kind": "csv", "file": "a.csv"})
    camp = folder / "camp.toml"
    camp.write_text(GRID_CAMPAIGN.format(base=base))
    monkeypatch.chdir(tmp_path)  # not the campaign's folder: its grid's files are still found
    out = tmp_path / "o"
    assert main(["campaign", str(camp), "--out", str(out), "--jobs", "1"]) == 0
    rows = [json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    capsys.readouterr()
    (folder / "b.csv").write_text("t,fx,fy,fz\n0,5,0,0\n2,0,0,0\n")  # a file only the grid names
    assert "changed" in refused(capsys, "campaign", camp, "--out", out, "--jobs", "1")
    (folder / "b.csv").write_text("t,fx,fy,fz\n0,1,0,0\nnan,0,0,0\n")
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o2", "--jobs", "1")
    assert "run 1" in line and "wind.file" in line and not (tmp_path / "o2" / "rows.jsonl").exists()


def _server(reply):
    """A TCP server on the loopback that accepts and then stays silent (``reply`` None) or sends ``reply``;
    returns its port. It serves a few connections and ends by itself."""
    import socket
    import threading

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    sock.settimeout(30.0)

    def serve():
        held = []
        try:
            for _ in range(8):
                conn, _ = sock.accept()
                held.append(conn)
                if reply is not None:
                    conn.sendall(reply)
        except OSError:
            pass
        finally:
            time.sleep(5.0)
            for c in held:
                c.close()
            sock.close()

    threading.Thread(target=serve, daemon=True).start()
    return sock.getsockname()[1]


@pytest.mark.parametrize("reply", [None, b"\xff" * 64 + b"garbage\r\n" * 8], ids=["silent", "garbage"])
def test_promise_no_hang_a_server_that_is_not_a_dask_scheduler_is_refused_in_seconds(tmp_path, reply):
    camp, _ = _campaign(tmp_path, runs=2)
    port = _server(reply)
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(tmp_path / "o"),
                          "--dask-scheduler", f"tcp://127.0.0.1:{port}"], capture_output=True, text=True, timeout=90)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "--dask-scheduler" in lines[0] and f"127.0.0.1:{port}" in lines[0], out.stderr
    assert time.perf_counter() - start < 60
    assert not (tmp_path / "o").exists()  # refused before --out is made


@pytest.mark.parametrize("url", ["foo://x", "tcp://", "not a url", "tcp://host:notaport"])
def test_promise_refused_not_internal_a_malformed_scheduler_address(tmp_path, capsys, url):
    camp, _ = _campaign(tmp_path, runs=2)
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o", "--dask-scheduler", url)
    assert "--dask-scheduler" in line and "tcp://HOST:PORT" in line
    assert not (tmp_path / "o").exists()  # refused before any work: no empty output folder left behind
    line = refused(capsys, "benchmark", "--controller", "bc", "--out", tmp_path / "b", "--dask-scheduler", url)
    assert "--dask-scheduler" in line and not (tmp_path / "b").exists()


def test_promise_no_hang_animate_bounds_its_frames_before_any_work(tmp_path, capsys):
    from tiltquad.assemble import run_scenario

    sc = scenarios.load("paper-stabilization").with_changes(duration=1.0)
    path = tmp_path / "r.parquet"
    run_scenario(sc).save_parquet(path)
    start = time.perf_counter()
    assert "--fps: at most 100" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--fps", "1e9")
    assert "20000" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--fps", "100", "--speed", "0.001")
    assert "--end" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--start", "0.8", "--end", "0.2")
    assert "--start" in refused(capsys, "animate", path, "--out", tmp_path / "a.gif", "--start", "5")
    assert time.perf_counter() - start < 30 and not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize("changes, named", [
    ({"duration": 1e300}, "duration: 1e+300 s at sample_time 0.001 s"),
    ({"duration": 0.5, "sample_time": 0.2}, "not a whole number of samples"),
])
def test_promise_refused_not_internal_a_run_length_that_overflows_or_is_not_whole(tmp_path, capsys, changes, named):
    assert named in refused(capsys, "run", _scenario(tmp_path, **changes), "--out", tmp_path / "o")


def test_promise_refused_not_internal_waypoints_closer_than_a_sample(tmp_path, capsys):
    data = tomllib.loads(scenarios.text("contact-push"))
    data["reference"]["times"] = [0.0, 1e-300, 4.0]
    import tomli_w

    path = tmp_path / "w.toml"
    path.write_text(tomli_w.dumps(data))
    assert "reference.times.1" in refused(capsys, "run", path, "--out", tmp_path / "o")


@pytest.mark.parametrize("change, named", [
    ({"contact": {"surfaces": []}}, "force_control.kind: a 'hybrid' force loop needs a surface"),
    ({"force_control": {"normal": [1.0, 0.0, 0.0]}}, "force_control.normal: [1.0, 0.0, 0.0] points against"),
])
def test_promise_refused_before_work_an_inconsistent_force_task(tmp_path, capsys, change, named):
    import tomli_w

    data = tomllib.loads(scenarios.text("contact-push"))
    for key, value in change.items():
        data[key] = {**data.get(key, {}), **value}
    path = tmp_path / "f.toml"
    path.write_text(tomli_w.dumps(data))
    assert named in refused(capsys, "run", path, "--out", tmp_path / "o")


def test_promise_no_traceback_a_closed_output_pipe():
    proc = subprocess.Popen([sys.executable, "-m", "tiltquad", "scenario", "show", "paper-tracking"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away at once, as `| head -0` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141) and "Traceback" not in err and "internal error" not in err, err


def test_promise_one_line_a_law_module_that_exits_or_is_mistyped(tmp_path, capsys):
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(0)\n")
    (tmp_path / "exits_hard.py").write_text("import os\nos._exit(0)\n")  # would end the process: exit 0, no word
    (tmp_path / "mistyped.py").write_text(
        "from tiltquad.kernel import controller_law\n\n@controller_law\ndef law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, "
        "achieved, params, state, f_qm, s):\n    f_qm[0] = xi  # an array into a float\n    return 0\n")
    for module, named in (("exits.py", "sys.exit(0) on import"), ("exits_hard.py", "os._exit(0) on import"),
                          ("mistyped.py", "TypingError")):
        path = _scenario(tmp_path, f"{module}.toml", controller={"kind": "compiled", "law": f"{module}:law"})
        line = refused(capsys, "run", path, "--out", tmp_path / "o")
        assert named in line and "controller.law" in line and not (tmp_path / "o").exists()


def test_promise_refused_not_internal_a_utf8_bom_and_absurd_contact_numbers(tmp_path, capsys):
    text = scenarios.text("paper-stabilization").replace("duration = 25.0", "duration = 0.01")
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())  # as Windows' Notepad writes it
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    for field, value in (("stiffness", 1e300), ("friction", 1e300), ("dissipation", 1e300)):
        data = tomllib.loads(scenarios.text("contact-push"))
        data["contact"]["surfaces"][0][field] = value
        import tomli_w

        bad = tmp_path / f"{field}.toml"
        bad.write_text(tomli_w.dumps(data))
        assert f"contact.surfaces.0.{field}: must be less than or equal to" in refused(capsys, "run", bad, "--out",
                                                                                       tmp_path / "c")


def test_promise_refused_not_internal_run_scenario_takes_a_name_and_names_what_it_cannot_take():
    from tiltquad.assemble import run_scenario
    from tiltquad.errors import ConfigError

    with pytest.raises(TypeError, match="need a tiltquad.config.Scenario.*got NoneType"):
        run_scenario(None)
    with pytest.raises(ConfigError, match="no such scenario file, nor a shipped scenario"):
        run_scenario("paper-stabilisation")


def test_promise_no_traceback_unless_debug_which_keeps_the_internal_errors_code(tmp_path, monkeypatch, capsys):
    import tiltquad.cli as cli

    def broken(args):
        raise ZeroDivisionError("a bug of ours")

    monkeypatch.setattr(cli, "cmd_scenario", broken)
    monkeypatch.setattr(cli, "build_parser", _parser_with(cli, broken))
    assert main(["scenario", "list", "--debug"]) == 3
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError: a bug of ours" in err


def _parser_with(cli, func):
    real = cli.build_parser

    def build():
        parser = real()
        for action in parser._subparsers._group_actions:
            action.choices["scenario"].set_defaults(func=func)
        return parser

    return build


_RAISING_LAW = '''import numpy as np
from tiltquad.kernel import controller_law


@controller_law
def law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
    if params[0] == 1.0 and t >= 0.02:
        raise ValueError("a law that raises")
    if params[0] == 2.0 and t >= 0.02:
        f_qm[int(params[1])] = 0.0  # past the end of f_qm (8,)
    return 0
'''


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_promise_no_silent_wrong_number_a_user_law_that_raises_or_writes_out_of_bounds_stops(tmp_path, backend):
    from tiltquad.assemble import make_controller, run_scenario
    from tiltquad.config import load_scenario
    from tiltquad.dynamics import Dynamics
    from tiltquad.robot import Robot

    module = f"raising_{backend}"  # one module name per test: a name is imported once per process
    (tmp_path / f"{module}.py").write_text(_RAISING_LAW)
    for params, ends in (([1.0, 0.0], "raised"), ([2.0, 1e6], "raised"), ([0.0, 0.0], "ok")):
        path = _scenario(tmp_path, "law.toml", duration=0.05,
                         controller={"kind": "compiled", "law": f"{module}.py:law", "params": params})
        result = run_scenario(load_scenario(path), backend=backend)
        if ends == "ok":
            assert result.status == "ok", result.message
        else:  # stopped at the first sample at or after 0.02 s, and saying why
            assert result.status == "control_failed" and "law raised an exception" in result.message, result.message
            assert result.message.startswith("stopped at t = 0.0200 s")
    # a trusted law, unchecked: compiled without bounds checks, still guarded (a raise still stops it)
    data = tomllib.loads(path.read_text())
    data["controller"]["checked"] = False
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    scenario = load_scenario(path)
    controller = make_controller(scenario.controller, Dynamics(Robot()), base_dir=tmp_path)
    assert hasattr(controller.law, "guarded_law") and run_scenario(scenario, backend=backend).ok
    data["controller"]["params"] = [1.0, 0.0]
    path.write_text(tomli_w.dumps(data))
    result = run_scenario(load_scenario(path), backend=backend)
    assert result.status == "control_failed" and "law raised an exception" in result.message


def test_promise_nothing_lost_an_interrupted_run_keeps_its_samples_on_both_paths(monkeypatch):
    from tiltquad.control import BacksteppingController, Controller
    from tiltquad.dynamics import Dynamics
    from tiltquad.errors import RunInterrupted
    from tiltquad.reference import Setpoint
    from tiltquad.robot import Robot
    from tiltquad.sim import Plant, compiled, simulate

    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    inner = BacksteppingController(Dynamics(r))

    class Stopped(Controller):  # a Python controller: Ctrl-C lands at 0.05 s
        def reset(self, sample_time):
            super().reset(sample_time)
            inner.reset(sample_time)

        def compute(self, t, xi, dxi, ref):
            if t >= 0.05:
                raise KeyboardInterrupt
            return inner.compute(t, xi, dxi, ref)

    args = {"xi0": xi0, "duration": 0.2, "sample_time": 1e-3}
    with pytest.raises(RunInterrupted) as caught:
        simulate(Plant(r), Stopped(Dynamics(r)), Setpoint(xi0 + 0.1), **args)
    result = caught.value.result
    assert result.status == "interrupted" and result.samples == 50 and np.all(np.isfinite(result.xi))
    assert "stopped at t = 0.0500 s: interrupted" in result.message

    # The compiled loop runs in slices; a SIGINT that comes during one (sent here from the progress
    # call after the first slice, as a Ctrl-C would come at any time) stops the run after the next slice.
    slices = []

    def progress(k, n):
        slices.append(k)
        if len(slices) == 1:
            signal.raise_signal(signal.SIGINT)

    long = dict(args, duration=200.0, sample_time=1e-2)
    with pytest.raises(RunInterrupted) as caught:
        simulate(Plant(r), BacksteppingController(Dynamics(r)), Setpoint(xi0 + 0.1), progress=progress, **long)
    result = caught.value.result
    assert result.status == "interrupted" and "the samples before are kept" in result.message
    assert len(slices) == 1 and slices[0] < result.samples < 20001 and np.all(np.isfinite(result.xi))
    assert result.meta["backend"] == "compiled"


def test_promise_same_seed_same_result_the_compiled_loop_s_slices_do_not_change_a_run(monkeypatch):
    """Where the compiled loop's slices fall (sized by wall time, so by the machine's load) changes
    no bit of a run: contact, lags, sensing noise and delay, a payload, a force loop and Dryden wind."""
    from tiltquad.assemble import run_scenario
    from tiltquad.sim import loop

    real = scenarios.load("realistic-tracking")
    scenario = scenarios.load("contact-push").with_changes(
        duration=1.5, seed=5, robot={"actuators": real.robot.actuators}, wind=real.wind,
        payload={"mass": 0.1, "inertia": [1e-5] * 3, "t_attach": 0.7},
        sensing={"noise_xi": 1e-4, "noise_dxi": 1e-3, "delay": 3, "noise_force": 0.05})
    runs = []
    for wall in (1e-9, 1e9):  # slices of 64 samples, then one slice of all the rest
        monkeypatch.setattr(loop, "SLICE_WALL", wall)
        runs.append(run_scenario(scenario, backend="compiled"))
    a, b = runs
    assert a.status == b.status and a.samples == b.samples == 1501
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name


def test_promise_nothing_lost_run_saves_an_interrupted_run_and_sigterm_is_an_interrupt(tmp_path, monkeypatch, capsys):
    import tiltquad.assemble as assemble
    import tiltquad.cli as cli
    from tiltquad.errors import RunInterrupted

    real = assemble.run_scenario

    def interrupted_run(scenario, **kw):
        result = real(scenario, **kw)
        result.status = "interrupted"
        raise RunInterrupted(result)

    monkeypatch.setattr(assemble, "run_scenario", interrupted_run)
    path = _scenario(tmp_path, duration=0.05)
    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 130
    assert "is saved" in capsys.readouterr().err and (tmp_path / "o" / "result.parquet").exists()
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers  # given back
    # a second Ctrl-C while it saves (an impatient user) still ends in 130 with the run saved
    script = tmp_path / "twice.py"
    script.write_text("import os, signal, sys\n"
                      "import tiltquad.assemble as a, tiltquad.cli as cli\n"
                      "from tiltquad.errors import RunInterrupted\n"
                      "real = a.run_scenario\n"
                      "def run(scenario, **kw):\n"
                      "    result = real(scenario, **kw); result.status = 'interrupted'\n"
                      "    raise RunInterrupted(result)\n"
                      "a.run_scenario = run\n"
                      "from tiltquad.sim import SimResult\n"
                      "real_save = SimResult.save_parquet\n"
                      "def again(self, path, **kw):\n"
                      "    os.kill(os.getpid(), signal.SIGINT)\n"
                      "    return real_save(self, path, **kw)\n"
                      "SimResult.save_parquet = again\n"
                      "sys.exit(cli.main(sys.argv[1:]))\n")
    out = subprocess.run([sys.executable, str(script), "run", str(path), "--out", str(tmp_path / "o2")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 130 and (tmp_path / "o2" / "result.parquet").exists(), out.stderr

    def terminated(args):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
        return 0

    monkeypatch.setattr(cli, "build_parser", _parser_with(cli, terminated))
    before = signal.getsignal(signal.SIGTERM)
    assert main(["scenario", "list"]) == 130 and "interrupted" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before  # the test process's own handler is back


@pytest.mark.parametrize("changes, named", [
    ({"duration": True}, "duration: expected a number, got the boolean true"),
    ({"controller": {"kind": "bstsmc", "k1": True}}, "controller.k1: expected a number, got the boolean true"),
    ({"integrator": {"method": "rk4", "substeps": True}}, "integrator.substeps: expected a whole number"),
    ({"controller": {"kind": "bstsmc", "k1": -1.0}}, "controller.k1: must be greater than 0"),  # one line, not two
    ({"controller": {"kind": "bstsmc", "k1": [1.0, 2.0, 3.0]}}, "controller.k1: too few values (no item 3)"),
    ({"name": "../../escape"}, "name: '../../escape' cannot name an output folder"),
    ({"name": ""}, "cannot name an output folder"),
    ({"name": "a\nb"}, "cannot name an output folder"),  # a newline made a folder "a<newline>b"
    ({"sensing": {"delay": 10 ** 9}}, "sensing.delay: 1000000000 samples is longer than the run"),
])
def test_promise_refused_before_work_values_of_the_wrong_type_or_beyond_the_run(tmp_path, capsys, changes, named):
    import tomli_w

    path = _scenario(tmp_path)
    data = tomllib.loads(path.read_text())
    data.update(changes)  # (``name`` too, which _scenario takes as the file's name)
    path.write_text(tomli_w.dumps(data))
    line = refused(capsys, "run", path, "--out", tmp_path / "o")
    assert named in line and not (tmp_path / "o").exists()


def test_promise_no_silent_wrong_number_files_are_read_beside_the_scenario_not_in_the_working_folder(
        tmp_path, monkeypatch):
    from tiltquad.config import load_scenario

    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    (tmp_path / "there" / "w.csv").write_text("t,fx,fy,fz\n0,0,0,0\n1,0,0,0\n")  # beside the scenario: no wind
    (tmp_path / "here" / "w.csv").write_text("t,fx,fy,fz\n0,30,0,0\n1,30,0,0\n")  # the working folder's: 30 N
    path = _scenario(tmp_path / "there", wind={"kind": "csv", "file": "w.csv"})
    monkeypatch.chdir(tmp_path / "here")
    assert load_scenario(path).wind.file == str(tmp_path / "there" / "w.csv")


def test_promise_no_silent_wrong_number_a_campaign_kind_grid_keeps_the_values_varied_before_it(tmp_path):
    from tiltquad.campaign import load_campaign

    path = tmp_path / "c.toml"
    path.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\n[[vary]]\nfield = "controller.k1"\n'
                    'values = [3.0]\n[[vary]]\nfield = "controller.kind"\nvalues = ["bstsmc"]\n')
    plan = load_campaign(path)
    assert plan.params_of(0)["controller.k1"] == 3.0 and plan.scenario_of(0).controller.k1 == 3.0


def test_promise_one_line_argument_errors_and_a_law_that_is_not_one(tmp_path):
    for argv, named in ((["campaign", "x", "--runs", "abc"], "argument --runs: invalid int value"),
                        ([], "the following arguments are required"), (["frobnicate"], "invalid choice")):
        out = subprocess.run([sys.executable, "-m", "tiltquad", *argv], capture_output=True, text=True, timeout=120)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], lines
    (tmp_path / "plain.py").write_text("def law(*args):\n    return 0\n")
    path = _scenario(tmp_path, controller={"kind": "compiled", "law": "plain.py:law"})
    out = subprocess.run([sys.executable, "-m", "tiltquad", "run", str(path), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=300)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and str(path) in lines[0], lines
    assert "is not a compiled law of this kind" in lines[0] and len(lines[0]) < 300, lines


def test_promise_refused_not_internal_a_full_standard_output():
    with open("/dev/full", "w") as full:
        out = subprocess.run([sys.executable, "-m", "tiltquad", "scenario", "show", "paper-tracking"], stdout=full,
                             stderr=subprocess.PIPE, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 3 and len(lines) == 1 and "No space left on device" in lines[0], lines
    assert "internal error" not in lines[0]


# --- the adversarial rerun of this session: each case refused in one line, or saved ----------------


def test_promise_refused_not_internal_absurd_jobs_long_paths_and_folders_where_files_go(tmp_path, capsys):
    camp, base = _campaign(tmp_path, runs=2)
    assert "--jobs: must be in 1 .. 1024" in refused(capsys, "reproduce", "--out", tmp_path / "r", "--jobs", str(10**30))
    line = refused(capsys, "run", base, "--out", tmp_path / ("d" * 5000))
    assert "--out: " in line and "File name too long" in line
    for name, make in ((".lock", "mkdir"), ("rows.jsonl", "mkdir"), ("runs.parquet", "mkdir")):
        out = tmp_path / f"camp-{name}"
        getattr(out / name, make)(parents=True)
        line = refused(capsys, "campaign", camp, "--out", out, "--jobs", "1")
        assert f"{out / name} is a folder where the campaign keeps a file" in line
    bench = tmp_path / "foreign"
    bench.mkdir()
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"controller": ["bc"], "score": [1.0]}), bench / "runs.parquet")
    assert "is not a campaign table (no run_id, status column)" in refused(capsys, "campaign-report", bench)


def test_promise_refused_not_internal_results_animate_cannot_draw(tmp_path, capsys):
    from tiltquad.assemble import run_scenario
    from tiltquad.sim import SimResult, load_result
    from tiltquad.sim.store import save

    run = run_scenario(scenarios.load("paper-stabilization").with_changes(duration=0.05))
    bare = tmp_path / "bare.parquet"
    save(bare, {"t": run.t}, "ok", "m", {})
    assert "holds no xi, xi_e" in refused(capsys, "animate", bare, "--out", tmp_path / "a.gif")
    signals = {k: v.copy() for k, v in run.signals.items()}
    signals["xi"][20:] = np.nan
    broken = tmp_path / "nan.parquet"
    SimResult("diverged", "m", signals, {}).save_parquet(broken)
    line = refused(capsys, "animate", broken, "--out", tmp_path / "b.gif")
    assert "not finite from t = 0.02 s (sample 20)" in line and "--end 0.019" in line
    odd = tmp_path / "odd.parquet"
    save(odd, run.signals, "ok", "m", ["a", "list"])
    with pytest.raises(ValueError, match="odd.parquet: not a tiltquad result"):
        load_result(odd)


def test_promise_nothing_lost_a_single_file_that_cannot_be_written_is_saved_in_a_named_folder(tmp_path, capsys,
                                                                                              monkeypatch):
    import errno
    from pathlib import Path

    real = Path.write_text

    def full(self, *a, **k):  # the disk of --out is full; the system's temporary folder is not
        if self.suffix == ".urdf" and str(self).startswith(str(tmp_path)):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    code = main(["export-urdf", "--out", str(tmp_path / "robot.urdf")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and f"could not write {tmp_path / 'robot.urdf'}" in err[0], err
    assert "No space left on device" in err[0]
    saved = Path(err[0].split("saved ")[-1].split(";")[0].split()[0].rstrip(",."))
    assert saved.name == "robot.urdf" and saved.exists() and "<robot" in saved.read_text()  # named, and whole


@pytest.mark.parametrize("top, named", [
    ({"robot": {"actuators": {"motor_time_constant": 2e-4}}},
     "robot.actuators.motor_time_constant: 0.0002 s is too short for the plant's step of 0.001 s"),
    ({"plant": {"actuators": {"servo_time_constant": 1e-4}}}, "set integrator.substeps >= 6"),
    ({"wind": {"kind": "dryden", "dt": 1e-9}}, "wind.dt: must be greater than or equal to 0.0001"),
    ({"wind": {"kind": "dryden", "min_speed": 1e-300}}, "wind.min_speed: must be greater than or equal to 0.1"),
    ({"name": "n" * 300}, "name: 300 bytes is too long to name an output folder"),
    ({"ground": {"enabled": 1}}, "ground.enabled: must be a valid boolean"),
])
def test_promise_refused_before_work_what_made_the_integrator_diverge_hang_or_misname(tmp_path, capsys, top, named):
    """The adversarial rerun: a lag shorter than the step diverged the integrator (not the vehicle), a
    gust grid of 1e-9 s hung, a floor of 1e-300 m/s was an internal error, a 300-character name was
    refused as an --out problem, a number was read as a boolean."""
    import tomli_w

    top = dict(top)
    run_name = top.pop("name", None)  # (the helper's own parameter is the file's name)
    path = _scenario(tmp_path, **top)
    if run_name is not None:
        path.write_text(tomli_w.dumps(dict(tomllib.loads(path.read_text()), name=run_name)))
    assert named in refused(capsys, "run", path, "--out", tmp_path / "o")


def test_promise_no_hang_a_csv_wind_that_is_a_fifo_is_refused(tmp_path, capsys):
    fifo = tmp_path / "wind.csv"
    os.mkfifo(fifo)
    path = _scenario(tmp_path, wind={"kind": "csv", "file": "wind.csv"})
    assert "wind.file: " in refused(capsys, "run", path, "--out", tmp_path / "o")


def test_promise_refused_in_one_line_a_grid_value_of_neither_kind(tmp_path, capsys):
    camp = tmp_path / "camp.toml"
    camp.write_text('name = "c"\nbase = "paper-stabilization"\nruns = 2\nseed = 1\n\n[[vary]]\n'
                    'field = "robot.body.mass"\nvalues = [{ a = 1 }]\n')
    line = refused(capsys, "campaign", camp, "--out", tmp_path / "o")
    assert line.endswith("vary.0.values.0: must be a valid number or a valid string"), line


_WRITING_LAW = '''from tiltquad.kernel import controller_law


@controller_law
def law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, params, state, f_qm, s):
    for i in range(8):  # a computed-torque PD, then (params[0] = 1) a write to every input it reads
        f_qm[i] = h[i]
        for j in range(8):
            f_qm[i] += M[i, j] * (25.0 * (x1d[j] - xi[j]) + 10.0 * (dx1d[j] - dxi[j]) + ddx1d[j])
    if params[0] == 1.0:
        for i in range(8):
            xi[i] = dxi[i] = x1d[i] = dx1d[i] = ddx1d[i] = h[i] = achieved[i] = 0.0
            for j in range(8):
                M[i, j] = 0.0
        params[1] += 1.0
    return 0
'''


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_promise_no_silent_wrong_number_a_law_that_writes_to_its_inputs_changes_nothing(tmp_path, backend):
    """The adversarial rerun: a law that wrote to xi or x1d after computing f_qm changed the logged run
    (the loop's own arrays); a user's law now gets copies of what it reads."""
    from tiltquad.assemble import run_scenario
    from tiltquad.config import load_scenario

    module = f"writing_{backend}"
    (tmp_path / f"{module}.py").write_text(_WRITING_LAW)
    runs = []
    for params in ([0.0, 0.0], [1.0, 0.0]):
        path = _scenario(tmp_path, "law.toml", duration=0.3,
                         controller={"kind": "compiled", "law": f"{module}.py:law", "params": params})
        runs.append(run_scenario(load_scenario(path), backend=backend))
    clean, writing = runs
    assert clean.ok and writing.ok
    for name in clean.signals:
        assert np.array_equal(clean.signals[name], writing.signals[name], equal_nan=True), name


def test_promise_no_silent_wrong_number_the_api_refuses_what_the_files_refuse():
    """The adversarial rerun's API cases: a band of -1 read "never settled" and NaN "settled at once";
    simulate ran 0.6 s for a duration of 0.55 s at 0.1 s samples; changing a section's kind by its dotted
    path failed on the old kind's keys; changes that are not a mapping were a TypeError deep inside."""
    from tiltquad.control import BacksteppingController
    from tiltquad.dynamics import Dynamics
    from tiltquad.errors import ConfigError
    from tiltquad.metrics import settling_time
    from tiltquad.reference import Setpoint
    from tiltquad.robot import Robot
    from tiltquad.sim import Plant, simulate

    t = np.linspace(0.0, 1.0, 11)
    for band in (-1.0, float("nan"), 0.0, 1.5):
        with pytest.raises(ValueError, match="band: must be in"):
            settling_time(t, np.ones((11, 2)), band=band)
    for e in (np.ones(11), np.ones((10, 2)), np.zeros((0, 2))):
        with pytest.raises(ValueError, match="t \\(N,\\) and error \\(N, m\\)"):
            settling_time(t if len(e) else t[:0], e)
    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    with pytest.raises(ValueError, match="not a whole number of 0.1 s samples"):
        simulate(Plant(r), BacksteppingController(Dynamics(r)), Setpoint(xi0), xi0=xi0, duration=0.55, sample_time=0.1)
    sc = scenarios.load("paper-stabilization")
    assert sc.with_changes({"controller.kind": "smc"}).controller.kind == "smc"
    assert sc.with_changes({"controller.k1": 5.0, "controller.kind": "bc"}).controller.k1 == 5.0
    with pytest.raises(ConfigError, match="changes must map dotted fields to values"):
        sc.with_changes(5)


def test_promise_refused_before_work_a_campaign_report_into_a_folder_it_cannot_write(tmp_path, capsys):
    from tiltquad.campaign import load_campaign, run_campaign

    if os.geteuid() == 0:  # root writes anywhere: a read-only folder is simulated by a file in the way
        camp, _ = _campaign(tmp_path, runs=2)
        run_campaign(load_campaign(camp), tmp_path / "o", jobs=1, progress=False)
        (tmp_path / "o" / "campaign-figures").write_text("not a folder")
        code = main(["campaign-report", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "is a file where the report keeps its figures" in err[0], err
        return
    camp, _ = _campaign(tmp_path, runs=2)
    run_campaign(load_campaign(camp), tmp_path / "o", jobs=1, progress=False)
    (tmp_path / "o").chmod(0o555)
    try:
        assert "campaign-report: cannot write in" in refused(capsys, "campaign-report", tmp_path / "o")
    finally:
        (tmp_path / "o").chmod(0o755)


def test_promise_refused_not_internal_api_arguments_of_the_wrong_type_are_named():
    """The adversarial rerun's A006-A008, A052, A053, A063-A065: an AttributeError from deep inside
    named neither the argument nor what it needs."""
    from tiltquad.assemble import run_scenario
    from tiltquad.control import BacksteppingController
    from tiltquad.dynamics import Dynamics
    from tiltquad.metrics import measure_run
    from tiltquad.reference import Setpoint
    from tiltquad.robot import Robot
    from tiltquad.sim import Plant, simulate

    sc = scenarios.load("paper-stabilization").with_changes(duration=0.01)
    for kwargs, named in (({"rng": "seed"}, "rng: need a numpy.random.Generator or None, got str"),
                          ({"controller": "bc"}, "controller: need a tiltquad.control.Controller or None, got str"),
                          ({"reference": 5}, "reference: need a ReferenceTable or None, got int")):
        with pytest.raises(TypeError, match=named):
            run_scenario(sc, **kwargs)
    result = run_scenario(sc)
    with pytest.raises(TypeError, match="result: need a tiltquad.sim.SimResult, got str"):
        measure_run(sc, "not a result")
    with pytest.raises(TypeError, match="scenario: need a tiltquad.config.Scenario, got NoneType"):
        measure_run(None, result)
    r = Robot()
    xi0 = np.array([0, 0, -8, 0, 0, 0, 3 * np.pi / 4, np.pi / 2])
    args = {"xi0": xi0, "duration": 0.01, "sample_time": 1e-3}
    with pytest.raises(TypeError, match="controller: need a tiltquad.control.Controller"):
        simulate(Plant(r), "bc", Setpoint(xi0), **args)
    with pytest.raises(TypeError, match="reference: need a tiltquad.reference.JointReference"):
        simulate(Plant(r), BacksteppingController(Dynamics(r)), None, **args)
    with pytest.raises(TypeError, match="wind: need a tiltquad.wind.WindModel"):
        Plant(r, wind="sinusoid")
