"""Running a campaign: executors (serial, process pool, Dask), the folder and its lock, resume, progress. The row
log and its table are :mod:`.rows`; the Dask client :mod:`.cluster`."""

import errno
import json
import os
import time
from pathlib import Path
from typing import Optional, Protocol

import numpy as np

from ..core.errors import ConfigError, UserError, interrupted
from ..core.parallel import TaskRunner
from ..sim.result import COORDS
from .rows import accepts_row, read_rows, sealed_line, write_table

#: This process's tabulated references (a :class:`~tiltquad.scenarios.assemble.ReferenceCache`, made at the first run).
_REFERENCES = None
#: Seconds between rewrites of runs.parquet / runs.csv while a campaign runs (rows.jsonl gets every row at once).
TABLE_EVERY_S = 5.0


def run_row(task):
    """Simulate one run and return its row (a flat dict of JSON values). Never raises for a run's failure."""
    from ..scenarios.assemble import run_scenario
    from ..scenarios.measures import measure_run

    global _REFERENCES
    if _REFERENCES is None:
        from ..scenarios.assemble import ReferenceCache

        _REFERENCES = ReferenceCache()  # per process: the workers' own
    run_id, seed, params, scenario, series_dir = task
    row = {"run_id": run_id, "seed": seed, **{f"param:{k}": v for k, v in params.items()}}
    try:
        result = run_scenario(scenario, reference=_REFERENCES.get(scenario), rng=np.random.default_rng(seed))
    except Exception as exc:  # recorded, the campaign goes on
        if interrupted(exc):  # Ctrl-C or SIGTERM: the campaign stops; this run is not a failed one
            raise KeyboardInterrupt from None
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
        return row
    m = measure_run(scenario, result)
    row.update(status=m["status"], message=m["message"], samples=m["samples"])
    if "final_error" in m:
        for c in COORDS:
            row[f"settling_s:{c}"] = m["settling_time_s"][c]
        for c in m.get("settling_na", []):  # it starts on its reference: null here is n/a, not "never settled"
            row[f"settling_na:{c}"] = True
        row["final_abs_error_max"] = float(max(abs(v) for v in m["final_error"].values()))
        for name, values in m["peak"].items():
            row[f"peak:{name}"] = float(max(values))
        for window, values in m.get("rms_e1", {}).items():
            for c, v in zip(COORDS, values):
                row[f"rms:{window}:{c}"] = float(v)
        if m.get("tool_error"):
            row["tool_position_rms_m"] = m["tool_error"]["position_rms_m"]
            row["tool_position_max_m"] = m["tool_error"]["position_max_m"]
            row["tool_orientation_rms_rad"] = m["tool_error"]["orientation_rms_rad"]
    if series_dir is not None:
        result.save_parquet(Path(series_dir) / f"run-{run_id}.parquet")
    return row


#: The files a campaign folder holds (a folder of that name where one goes is refused before any work).
FILES = (".lock", "rows.jsonl", "campaign.json", "checked.json", "source.json", "runs.parquet", "runs.csv")


def _check_layout(out, plan):
    """Refuse (ConfigError naming --out) a campaign folder whose files are folders, or whose ``series``
    is a file: found before any run, where writing them would fail after the work. A plan's own
    outputs (``plan.output_files`` and ``output_folders``: a benchmark's summary and report) too."""
    from ..core.folders import check_places

    owner = "benchmark" if plan.output_files else "campaign"
    try:
        check_places(out, FILES + tuple(plan.output_files),
                     ("series",) * bool(plan.keep_series) + tuple(plan.output_folders), owner)
    except UserError as exc:
        raise ConfigError(str(exc)) from None


class RunsPlan(Protocol):
    """What :func:`run_campaign` reads of a plan: a campaign's (:class:`~tiltquad.campaign.plan.CampaignPlan`)
    or a benchmark's (:class:`~tiltquad.benchmark.plan.BenchmarkPlan`). Each declares every member;
    none is probed for."""

    name: str
    origin: object  #: where it came from, recorded in source.json (None: nothing to record)
    n_runs: int
    keep_series: object  #: the run ids whose series are kept (``in`` and truth tested)
    checked: Optional[int]  #: runs checked so far (:meth:`check_runs`); None: a plan whose runs need no check
    output_files: tuple  #: its own files in the folder beside the campaign's (a benchmark's summary, report)
    output_folders: tuple

    def identity(self): ...

    def check_runs(self, start): ...

    def task(self, i, series_dir): ...

    def not_ok(self, row) -> bool: ...


class FolderLock:
    """An exclusive lock on a campaign folder for as long as a campaign writes into it: the file
    ``.lock`` (the holder's pid), removed when the campaign ends, however it ends but SIGKILL (a lock
    file left then holds no lock: the next campaign takes it)."""

    def __init__(self, folder, owner="campaign"):
        self.path = Path(folder) / ".lock"
        self._fh = None
        self.owner = owner  # what the refusal says runs there now

    def __enter__(self):
        import fcntl

        while True:
            self._fh = open(self.path, "a+")
            try:
                fcntl.flock(self._fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                self._fh.seek(0)
                holder = self._fh.read().strip() or "another process"
                self._fh.close()
                raise ConfigError(f"--out: {self.path.parent} is in use by a {self.owner} running now ({holder}); "
                                  "wait for it, or give another folder") from None
            try:  # the holder before may have removed the file as we opened it: lock the file that is there
                if os.stat(self.path).st_ino == os.fstat(self._fh.fileno()).st_ino:
                    break
            except FileNotFoundError:
                pass
            self._fh.close()
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(f"pid {os.getpid()}")
        self._fh.flush()
        return self

    def __exit__(self, *exc):
        if self._fh is not None:
            try:
                self.path.unlink()  # while still held: a campaign waiting on it opens a new file
            except OSError:
                pass
            self._fh.close()
        return False


class _Interrupts:
    """SIGINT and SIGTERM during a campaign: a KeyboardInterrupt where the signal lands, and a flag the
    campaign checks after every row. The flag is what makes the stop certain: an exception raised
    while Python runs a finalizer (a ``__del__`` the garbage collector calls at that moment) is
    printed and dropped by CPython, and the campaign would go on to its end."""

    SIGNALS = ("SIGINT", "SIGTERM")

    def __init__(self):
        self.requested = False
        self._previous = {}

    def _handle(self, signum, frame):
        self.requested = True
        raise KeyboardInterrupt

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():  # signals are set in the main thread only
            for name in self.SIGNALS:
                sig = getattr(signal, name)
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def check(self):
        """Raise KeyboardInterrupt if a signal came (even one whose exception was dropped)."""
        if self.requested:
            raise KeyboardInterrupt

    def __exit__(self, *exc):
        import signal

        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        return False


#: The file of a campaign folder that records how many runs were checked, for which campaign and version.
CHECKED = "checked.json"


def _checked_key(ident):
    """What a check of a campaign's runs depends on: the campaign (with its files' hash) and tiltquad's sources."""
    import hashlib

    from ..core.compile_cache import _source_stamp

    return hashlib.sha256((json.dumps(ident, sort_keys=True) + _source_stamp()).encode()).hexdigest()


def runs_checked(out_dir, plan):
    """How many of ``plan``'s first runs a campaign folder records as checked, for this very campaign and
    tiltquad version (0 if none, or another): a resume checks only the runs after them."""
    try:
        held = json.loads((Path(out_dir) / CHECKED).read_text())
        if held.get("key") == _checked_key(plan.identity()):
            return max(0, min(int(held["runs"]), plan.n_runs))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    return 0


def _check_identity(out, ident, force_new):
    """The folder's record of what it holds; refuse to mix campaigns, or (``force_new``) set the old rows aside."""
    ident_path = out / "campaign.json"
    if (out / "tune.json").exists():  # a tuning study's folder (its benchmark is its score/ folder, not this one)
        raise ConfigError(f"--out: {out} holds a tuning study (tune.json); give the runs a folder of their own")
    foreign = [name for name in ("rows.jsonl", "runs.parquet", "runs.csv", CHECKED) if (out / name).exists()]
    if not ident_path.exists() and foreign:  # files of a campaign's names that no campaign record vouches for
        if not force_new:
            raise ConfigError(f"--out: {out} holds {', '.join(foreign)} but no campaign.json: not a campaign's "
                              "folder that this one can resume, and they would be overwritten; give a new folder, or "
                              "--force-new to set them aside")
        stamp = time.strftime("%Y%m%d-%H%M%S")
        for name in foreign:
            (out / name).rename(out / f"{name}.old-{stamp}")
    if ident_path.exists():
        try:
            held = json.loads(ident_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigError(f"{ident_path}: not a campaign record ({exc}); use another folder") from None
        if held != ident:
            if not force_new:
                what = ("its base scenario (or a file it reads, or tiltquad's own code) changed since"
                        if {k: v for k, v in held.items() if k != "base_hash"} == {k: v for k, v in ident.items() if k != "base_hash"}
                        else "it holds another campaign (different base, seed or vary)")
                raise ConfigError(f"--out: {out}: {what}; resuming would mix two campaigns: give a new folder, "
                                  "or --force-new to set the old rows aside")
            stamp = time.strftime("%Y%m%d-%H%M%S")
            for name in ("rows.jsonl", "runs.parquet", "runs.csv", "campaign.json", CHECKED):
                if (out / name).exists():
                    (out / name).rename(out / f"{name}.old-{stamp}")
    ident_path.write_text(json.dumps(ident, indent=1))


def run_campaign(plan, out_dir, jobs=None, client=None, progress=True, force_new=False):
    """Run the campaign's missing runs into ``out_dir``; returns the result table (pyarrow).

    Parameters
    ----------
    plan : CampaignPlan
        Or any plan of seeded runs with the same few members (the benchmark's is one): ``name``,
        ``n_runs``, ``origin`` (what re-runs it, or None), ``keep_series`` (run ids), ``identity()``
        (a JSON mapping: what the folder's rows belong to), ``task(run_id, series_dir)`` (the
        picklable argument of ``row_function``) and ``row_function(task)`` (a module-level function
        returning the run's row: a flat dict of JSON values with ``run_id`` and ``status``).
    out_dir : path
        Holds ``campaign.json``, ``rows.jsonl``, ``runs.parquet``, ``runs.csv`` (and ``series/``).
        The same campaign into the same folder resumes it; a different one (or the same one after
        its base scenario changed) is refused.
    jobs : int, optional
        Local worker processes (default: all cores; 1 runs serially). Ignored with ``client``.
    client : distributed.Client, optional
        Run on this Dask cluster instead.
    progress : bool
        Show a progress bar (runs done, not ok, rate and ETA) on stderr when it is a terminal.
    force_new : bool
        Start afresh in a folder that holds another campaign (its files are renamed ``*.old-<time>``).
    """
    from ..core.folders import OutputError, prepare_dir

    out = prepare_dir(out_dir)
    _check_layout(out, plan)
    ident = plan.identity()
    with FolderLock(out):
        if plan.checked is not None and plan.checked < plan.n_runs:  # before the folder records anything
            plan.check_runs(runs_checked(out, plan))
        try:  # the folder's records before any run: a full disk is said here, naming the folder
            _check_identity(out, ident, force_new)
            if plan.checked is not None:  # a resume of this campaign need not check these runs again
                (out / CHECKED).write_text(json.dumps({"key": _checked_key(ident), "runs": plan.checked}))
            if plan.origin:
                (out / "source.json").write_text(json.dumps({"campaign": plan.origin}))
            series_dir = None
            if plan.keep_series:
                series_dir = out / "series"
                series_dir.mkdir(exist_ok=True)
        except OSError as exc:
            if isinstance(exc, OutputError) or exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS):
                raise
            raise OutputError(f"could not write in {out} ({exc.strerror or exc}) before the first run: no run was "
                              "started, nothing was lost; free space there, or give another --out") from None
        rows_path = out / "rows.jsonl"
        accept = lambda row: accepts_row(plan, row)  # noqa: E731
        rows = read_rows(rows_path, accept)
        todo = [i for i in range(plan.n_runs) if i not in rows]
        tasks = (plan.task(i, series_dir if i in plan.keep_series else None) for i in todo)
        from ..core.progress import bar

        last_table = time.perf_counter()
        failed = 0
        total = len(todo)
        shown = bar(total, plan.name, unit="run", enabled=progress)
        current = lambda: {k: v for k, v in rows.items() if k < plan.n_runs}  # noqa: E731
        not_ok = plan.not_ok
        # SIGTERM ends the campaign as Ctrl-C does: the rows so far are kept and the table written
        if todo and client is None and (jobs is None or jobs > 1):  # once here, not in every worker at once
            from ..scenarios.assemble import compile_loop

            compile_loop()
        stop = _Interrupts()
        lost = None  # the OSError that stopped the campaign's record, if one did
        try:
            with stop, TaskRunner(jobs=jobs, client=client) as runner, open(rows_path, "ab", buffering=0) as fh:
                runner.submit_from((task[0], plan.row_function, (task,)) for task in tasks)
                for _, row in runner.results():
                    if row["run_id"] in rows:
                        continue  # a retried task that finished twice: keep the first
                    try:
                        line = sealed_line(row)
                        if fh.write(line) != len(line):  # unbuffered: nothing left for the close to fail on
                            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                        os.fsync(fh.fileno())
                    except OSError as exc:  # a full disk: stop here; the rows written stay, the table follows
                        lost = exc
                        break
                    rows[row["run_id"]] = row
                    if time.perf_counter() - last_table > TABLE_EVERY_S:
                        try:  # the table follows the runs, not only at the end (the last write reports)
                            write_table(current(), out, fallback=False)
                        except OSError:
                            pass
                        last_table = time.perf_counter()
                    failed += bool(not_ok(row))
                    shown.set_postfix_str(f"{failed} not ok", refresh=False)
                    shown.update(1)
                    stop.check()
        finally:
            shown.close()
            # the file is the record (a signal may land between its write and the dict's update)
            rows = read_rows(rows_path, accept, quiet=lost is not None)  # a row torn by our own failed write
            try:
                table, where = write_table(current(), out), "in the table beside it"
            except OutputError as exc:
                if lost is None:
                    raise
                table, where = None, f"in a table elsewhere ({exc})"
    if lost is not None:
        raise OutputError(f"campaign: could not write {rows_path} ({lost.strerror or lost}), so it stopped; the "
                          f"{len(current())} runs done are kept in it and {where}; make room and run the same command "
                          f"again to resume")
    return table
