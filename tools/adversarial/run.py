#!/usr/bin/env python3
"""tiltquad's adversarial test set: run every case of cases.toml against the installed ``tiltquad``.

    .venv/bin/python tools/adversarial/run.py [--only PATTERN] [--out DIR] [--list] [--keep]

Each case runs in a fresh temporary folder (its ``files`` written there, its ``setup`` commands run
first), then its ``cmd`` with bash, ``tiltquad`` on PATH from the venv of the Python running this
script. A case *held* when the command kept the promise (the exit codes of docs/cli.md, one-line refusals,
no traceback, no hang, no leftover process, the case's own expectations and checks); it *broke*
when it did not; it is *harness* when its setup failed (or it is marked ``skip``): the case could
not be asked, which says nothing of tiltquad. Writes DIR/results.md and DIR/results.json (and each
case's output under DIR/cases/ID/); exits 0 when nothing broke, 1 otherwise, 2 for a bad case file.
See README.md beside this file for the case format.
"""

import argparse
import fnmatch
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
#: Exit codes the promise allows (docs/cli.md, "Commands").
CODES = {0, 1, 2, 3, 130, 141}
#: Keys a case may hold.
CASE_KEYS = {"id", "class", "why", "use", "files", "setup", "cmd", "timeout", "setup_timeout", "signal",
             "signal_after", "signal_when", "signal_bound", "exit", "stderr_has", "stderr_lacks", "stdout_has",
             "stdout_lacks", "files_exist", "files_absent", "check", "one_line", "skip", "requires", "traceback_ok"}
TEMPLATE_KEYS = {"files", "setup", "check"}
#: A progress bar's line (tqdm): not part of an error's text.
PROGRESS = re.compile(r"\d+%\||\|\s*\d+/\d+ \[|it/s\]|s/it\]|run/s\]|sample/s\]|file/s\]")
SIGNALS = {"TERM": signal.SIGTERM, "INT": signal.SIGINT}
#: Seconds the processes a command started have to end after it did.
LEFTOVER_GRACE_S = 5.0


class CaseFileError(Exception):
    pass


def as_list(value):
    if value is None:
        return []
    return value if isinstance(value, list) else [value]


def load_cases(path):
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise CaseFileError(f"{path}: {exc}") from None
    defaults = data.get("defaults", {})
    templates = data.get("templates", {})
    for name, tpl in templates.items():
        unknown = set(tpl) - TEMPLATE_KEYS
        if unknown:
            raise CaseFileError(f"{path}: templates.{name}: unknown key(s) {sorted(unknown)}")
    cases, seen = [], set()
    for i, raw in enumerate(data.get("case", [])):
        where = f"{path}: case {i + 1} ({raw.get('id', '?')})"
        unknown = set(raw) - CASE_KEYS
        if unknown:
            raise CaseFileError(f"{where}: unknown key(s) {sorted(unknown)}")
        for key in ("id", "class", "why", "cmd"):
            if not isinstance(raw.get(key), str) or not raw[key].strip():
                raise CaseFileError(f"{where}: {key}: required (a string)")
        if raw["id"] in seen:
            raise CaseFileError(f"{where}: id given twice")
        seen.add(raw["id"])
        case = {**defaults, **raw}
        files, setup, check = {}, [], []
        for name in as_list(raw.get("use")):
            if name not in templates:
                raise CaseFileError(f"{where}: use: no template {name!r}")
            files.update(templates[name].get("files", {}))
            setup += as_list(templates[name].get("setup"))
            check += as_list(templates[name].get("check"))
        files.update(raw.get("files", {}))
        case["files"], case["setup"] = files, setup + as_list(raw.get("setup"))
        case["check"] = check + as_list(raw.get("check"))
        if "signal" in case and case["signal"] not in SIGNALS:
            raise CaseFileError(f"{where}: signal: one of {sorted(SIGNALS)}")
        cases.append(case)
    return cases


def selected(case, patterns):
    if not patterns:
        return True
    for p in patterns:
        if fnmatch.fnmatch(case["id"], p) or p in case["id"] or p == case["class"]:
            return True
    return False


class Placeholders:
    def __init__(self, tmp, logs):
        self.values = {"{python}": sys.executable, "{tmp}": str(tmp), "{here}": str(HERE), "{repo}": str(REPO),
                       "{stdout}": str(logs / "stdout"), "{stderr}": str(logs / "stderr")}

    def __call__(self, text):
        for key, value in self.values.items():
            text = text.replace(key, value)
        return text


def environment():
    env = dict(os.environ)
    bindir = str(Path(sys.executable).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    env["VIRTUAL_ENV"] = str(Path(bindir).parent)
    env.pop("PYTHONPATH", None)
    env["COLUMNS"] = "200"
    env["PYTHONWARNINGS"] = env.get("PYTHONWARNINGS", "")
    return env


def processes_of(pgid, tmp):
    """Live processes in process group ``pgid`` or working inside ``tmp`` (a worker left behind)."""
    found = {}
    tmp = os.path.realpath(tmp)
    me = os.getpid()
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == me:
            continue
        pid = int(entry)
        try:
            with open(f"/proc/{pid}/stat") as fh:
                stat = fh.read()
            fields = stat[stat.rindex(")") + 2:].split()
            state, group = fields[0], int(fields[2])
            if state == "Z":
                continue
            cwd = ""
            try:
                cwd = os.readlink(f"/proc/{pid}/cwd")
            except OSError:
                pass
            if group == pgid or cwd == tmp or cwd.startswith(tmp + "/"):
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    found[pid] = fh.read().replace(b"\0", b" ").decode(errors="replace").strip()[:120]
        except (OSError, ValueError, IndexError):
            continue
    return found


def kill_all(pgid, tmp):
    for pid in processes_of(pgid, tmp):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    try:
        os.killpg(pgid, signal.SIGKILL)
    except OSError:
        pass


def run_shell(command, cwd, env, timeout):
    """``(returncode or None on a timeout, output)`` of a setup or check command."""
    proc = subprocess.Popen(["bash", "-c", command], cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        return proc.returncode, out.decode(errors="replace")
    except subprocess.TimeoutExpired:
        kill_all(proc.pid, cwd)
        out, _ = proc.communicate()
        return None, out.decode(errors="replace")


def last_line(text):
    lines = [line for line in text.replace("\r", "\n").splitlines() if line.strip()]
    return lines[-1].strip()[:200] if lines else "(no output)"


def error_lines(stderr):
    """stderr's lines of text: a progress bar's redraws and blank lines left out."""
    out = []
    for line in stderr.splitlines():
        line = line.split("\r")[-1].strip()
        if line and not PROGRESS.search(line):
            out.append(line)
    return out


def run_case(case, logs):
    """Run one case; returns its result (verdict held/broke/harness, reasons, exit, times)."""
    res = {"id": case["id"], "class": case["class"], "why": case["why"], "verdict": "held", "reasons": [],
           "exit": None, "seconds": None}
    if case.get("skip"):
        res.update(verdict="harness", reasons=[f"skipped: {case['skip']}"])
        return res
    for module in as_list(case.get("requires")):
        import importlib.util

        if importlib.util.find_spec(module) is None:
            res.update(verdict="harness", reasons=[f"needs the module {module!r}, not installed"])
            return res
    env = environment()
    tmp = Path(tempfile.mkdtemp(prefix=f"tq-adv-{case['id'][:40]}-"))
    logs.mkdir(parents=True, exist_ok=True)
    fill = Placeholders(tmp, logs)
    started = time.monotonic()
    try:
        for rel, text in case["files"].items():
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(fill(text))
        setup_log = []
        for command in case["setup"]:
            code, out = run_shell(fill(command), tmp, env, case.get("setup_timeout", 300))
            setup_log.append(f"$ {command}\n{out}")
            if code != 0:
                (logs / "setup").write_text("\n".join(setup_log))
                why = "timed out" if code is None else f"exit {code}"
                res.update(verdict="harness", reasons=[f"setup `{command[:70]}` {why}: {last_line(out)}"])
                return res
        if setup_log:
            (logs / "setup").write_text("\n".join(setup_log))
        return _run_command(case, res, tmp, logs, env, fill)
    except Exception as exc:  # the harness's own failure: never counted as tiltquad's
        res.update(verdict="harness", reasons=[f"harness: {type(exc).__name__}: {exc}"])
        return res
    finally:
        res["seconds"] = round(time.monotonic() - started, 2)
        shutil.rmtree(tmp, ignore_errors=True)


def _run_command(case, res, tmp, logs, env, fill):
    timeout = float(case.get("timeout", 120))
    command = fill(case["cmd"])
    (logs / "cmd").write_text(command + "\n")
    with open(logs / "stdout", "wb") as out, open(logs / "stderr", "wb") as err:
        proc = subprocess.Popen(["bash", "-c", command], cwd=tmp, env=env, stdin=subprocess.DEVNULL, stdout=out,
                                stderr=err, start_new_session=True)
        pgid = proc.pid
        t0 = time.monotonic()
        sent_at, timed_out = None, False
        try:
            if case.get("signal"):
                when = case.get("signal_when")
                if when:  # first wait for the file that says the work is under way
                    while not list(tmp.glob(fill(when))) and proc.poll() is None and time.monotonic() - t0 < timeout:
                        time.sleep(0.05)
                deadline = time.monotonic() + float(case.get("signal_after", 0))
                while proc.poll() is None and time.monotonic() < deadline:
                    time.sleep(0.02)
                if proc.poll() is not None:
                    res.update(verdict="harness", exit=proc.returncode,
                               reasons=[f"the command ended (exit {proc.returncode}) before the signal was sent"])
                    return res
                os.killpg(pgid, SIGNALS[case["signal"]])
                sent_at = time.monotonic()
            proc.wait(timeout=max(1.0, timeout - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            timed_out = True
            kill_all(pgid, tmp)
            proc.wait()
        ended = time.monotonic()
    # processes the command left behind (its workers), given a moment to end
    left = processes_of(pgid, tmp)
    deadline = time.monotonic() + LEFTOVER_GRACE_S
    while left and time.monotonic() < deadline:
        time.sleep(0.2)
        left = processes_of(pgid, tmp)
    if left:
        kill_all(pgid, tmp)
    stdout = (logs / "stdout").read_text(errors="replace")
    stderr = (logs / "stderr").read_text(errors="replace")
    code = proc.returncode
    res["exit"] = code
    res["wall_s"] = round(ended - t0, 2)
    reasons = res["reasons"]
    if timed_out:
        reasons.append(f"hang: no exit within {timeout:g} s" + (" (signal sent)" if sent_at else ""))
    if left:
        reasons.append(f"left {len(left)} process(es) running after it ended: " +
                       "; ".join(f"{pid} {cmd}" for pid, cmd in list(left.items())[:3]))
    if sent_at is not None and not timed_out:
        bound = float(case.get("signal_bound", 20))
        took = ended - sent_at
        res["after_signal_s"] = round(took, 2)
        if took > bound:
            reasons.append(f"exited {took:.1f} s after the signal (bound {bound:g} s)")
    if not timed_out:
        _judge(case, res, code, stdout, stderr, tmp, env, fill)
    if reasons:
        res["verdict"] = "broke"
    return res


def _judge(case, res, code, stdout, stderr, tmp, env, fill):
    reasons = res["reasons"]
    lines = error_lines(stderr)
    first = lines[0][:160] if lines else "(stderr empty)"
    allowed = [int(c) for c in as_list(case.get("exit"))]
    if "Traceback (most recent call last)" in stderr and not case.get("traceback_ok"):
        tb_last = [line for line in lines if not line.startswith(("File ", "Traceback", "^", "~"))]
        reasons.append(f"a traceback on stderr (exit {code}): {tb_last[-1][:150] if tb_last else ''}")
    if code < 0 or code not in CODES:
        reasons.append(f"exit {code}, not one of the promised codes {sorted(CODES)}" +
                       (f" (killed by signal {-code})" if code < 0 else "") + f": {first}")
    if allowed and code not in allowed:
        want = allowed[0] if len(allowed) == 1 else allowed
        reasons.append(f"exit {code}, expected {want}: {first}")
    if code not in (0, 141) and not lines and not (code == 1 and stdout.strip()):
        reasons.append(f"exit {code} with nothing said on stderr")
    if code == 2 and case.get("one_line", True):
        if len(lines) != 1:
            reasons.append(f"refused with {len(lines)} lines on stderr, not one: " + " | ".join(l[:80] for l in lines[:3]))
        elif not lines[0].startswith("error: "):
            reasons.append(f"refusal not of the form 'error: ...': {lines[0][:120]}")
    elif code == 2:  # an input of several problems: one line each (the README's promise), each 'error: ...'
        odd = [line for line in lines if not line.startswith("error: ")]
        if odd or not lines:
            reasons.append("refusal lines not of the form 'error: ...': " + " | ".join(l[:80] for l in odd[:3]))
    for text in as_list(case.get("stderr_has")):
        if fill(text).lower() not in stderr.lower():
            reasons.append(f"stderr lacks {text!r}: {first}")
    for text in as_list(case.get("stderr_lacks")):
        if fill(text).lower() in stderr.lower():
            reasons.append(f"stderr says {text!r}: {first}")
    for text in as_list(case.get("stdout_has")):
        if fill(text).lower() not in stdout.lower():
            reasons.append(f"stdout lacks {text!r}: {last_line(stdout)}")
    for text in as_list(case.get("stdout_lacks")):
        if fill(text).lower() in stdout.lower():
            reasons.append(f"stdout says {text!r}")
    for pattern in as_list(case.get("files_exist")):
        if not list(tmp.glob(fill(pattern))):
            reasons.append(f"no {pattern} after it")
    for pattern in as_list(case.get("files_absent")):
        found = list(tmp.glob(fill(pattern)))
        if found:
            reasons.append(f"{found[0].relative_to(tmp)} is there after it")
    for command in as_list(case.get("check")):
        rc, out = run_shell(fill(command).replace("{exit}", str(code)), tmp, env, case.get("setup_timeout", 300))
        if rc != 0:
            reasons.append(f"check failed: {last_line(out)}")


def markdown(results, seconds):
    counts = {v: sum(r["verdict"] == v for r in results) for v in ("held", "broke", "harness")}
    lines = ["# tiltquad adversarial set: results", "",
             f"{len(results)} cases in {seconds:.0f} s, "
             f"{time.strftime('%Y-%m-%d %H:%M:%S')}", "",
             "| held | broke | harness |", "|---|---|---|",
             f"| {counts['held']} | {counts['broke']} | {counts['harness']} |", ""]
    classes = sorted({r["class"] for r in results})
    lines += ["| class | held | broke | harness |", "|---|---|---|---|"]
    for c in classes:
        mine = [r for r in results if r["class"] == c]
        lines.append(f"| {c} | " + " | ".join(str(sum(r['verdict'] == v for r in mine))
                                             for v in ("held", "broke", "harness")) + " |")
    for verdict in ("broke", "harness"):
        mine = [r for r in results if r["verdict"] == verdict]
        if not mine:
            continue
        lines += ["", f"## {verdict}", ""]
        for r in mine:
            lines.append(f"- `{r['id']}` ({r['class']}): {'; '.join(r['reasons'])}")
    lines += ["", "## every case", "", "| id | class | verdict | exit | s |", "|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['id']} | {r['class']} | {r['verdict']} | {r['exit']} | {r['seconds']} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", help="run only cases whose id matches (glob or substring) "
                        "or whose class is PATTERN (repeat for more)")
    parser.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "tiltquad-adversarial"),
                        help="folder for results.md, results.json and each case's output (default: %(default)s)")
    parser.add_argument("--cases", default=str(HERE / "cases.toml"), help="the case file (default: cases.toml here)")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    args = parser.parse_args(argv)
    try:
        cases = [c for c in load_cases(args.cases) if selected(c, args.only)]
    except CaseFileError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.list:
        for c in cases:
            print(f"{c['id']:48s} {c['class']:14s} {c['why']}")
        return 0
    if not cases:
        print("error: --only: no case matches", file=sys.stderr)
        return 2
    if shutil.which("tiltquad", path=str(Path(sys.executable).parent)) is None:
        print(f"error: no tiltquad beside {sys.executable}: run this with the venv's python (.venv/bin/python)",
              file=sys.stderr)
        return 2
    out = Path(args.out)
    if (out / "cases").is_dir():
        shutil.rmtree(out / "cases")
    out.mkdir(parents=True, exist_ok=True)
    results = []
    t0 = time.monotonic()
    width = max(len(c["id"]) for c in cases)
    for n, case in enumerate(cases, 1):
        r = run_case(case, out / "cases" / case["id"])
        results.append(r)
        print(f"[{n:3d}/{len(cases)}] {r['verdict']:7s} {case['id']:{width}s} {r['seconds']:6.1f} s"
              + (f"  {r['reasons'][0][:110]}" if r["verdict"] != "held" and r["reasons"] else ""), flush=True)
    seconds = time.monotonic() - t0
    counts = {v: sum(r["verdict"] == v for r in results) for v in ("held", "broke", "harness")}
    (out / "results.json").write_text(json.dumps({"seconds": round(seconds, 1), "counts": counts,
                                                  "cases": results}, indent=1))
    (out / "results.md").write_text(markdown(results, seconds))
    print()
    print(f"{'held':>8s} {'broke':>8s} {'harness':>8s}   ({len(results)} cases, {seconds:.0f} s)")
    print(f"{counts['held']:8d} {counts['broke']:8d} {counts['harness']:8d}")
    broken = [r for r in results if r["verdict"] == "broke"]
    if broken:
        print("\nbroke:")
        for r in broken:
            print(f"  {r['id']} ({r['class']}): {r['reasons'][0][:160]}")
    harness = [r for r in results if r["verdict"] == "harness"]
    if harness:
        print("\nharness (not counted against tiltquad):")
        for r in harness:
            print(f"  {r['id']}: {r['reasons'][0][:160]}")
    print(f"\nwrote {out / 'results.md'} and {out / 'results.json'}")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
