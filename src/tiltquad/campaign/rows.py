"""A campaign's rows: the sealed log (``rows.jsonl``: one JSON row a line, each with a hash of itself), which
rows a plan accepts back on a resume, and the table of them (``runs.parquet``, ``runs.csv``)."""

import json
import sys
import time
from pathlib import Path

from ..core.errors import ConfigError


#: The key of a logged row's seal: a hash of the row as written, so that a row edited by hand in any
#: value (a status, a measure, which nothing else records) is told from one a run wrote.
SEAL = "row_sha256"


def _seal_of(row):
    """The seal of a row (a JSON mapping without its seal): a short SHA-256 of its canonical JSON."""
    import hashlib

    return hashlib.sha256(json.dumps(row, sort_keys=True).encode()).hexdigest()[:32]


def sealed_line(row):
    """A row's line of ``rows.jsonl``: its JSON with its seal (:data:`SEAL`) added, and a newline."""
    plain = json.loads(json.dumps(row))  # the row as it reads back (a tuple as a list, numpy floats as floats)
    return (json.dumps({**plain, SEAL: _seal_of(plain)}) + "\n").encode()


def _unsealed(row):
    """The row without its seal if the seal is the row's own; None if it is missing or another's."""
    if not isinstance(row, dict):
        return None
    row = dict(row)
    seal = row.pop(SEAL, None)
    return row if isinstance(seal, str) and seal == _seal_of(row) else None


def _is_row(row):
    """Whether a parsed line has a row's shape: a mapping with a whole ``run_id``, text ``status`` and
    ``message`` where present, and plain values (a number, text, a boolean or null) in every column."""
    if not isinstance(row, dict) or not isinstance(row.get("run_id"), int) or isinstance(row["run_id"], bool):
        return False
    if any(key in row and not isinstance(row[key], str) for key in ("status", "message")):
        return False
    return all(isinstance(k, str) and (v is None or isinstance(v, (bool, int, float, str))) for k, v in row.items())


def read_rows(path, accept=None, quiet=False):
    """Rows already logged in ``rows.jsonl`` by run id.

    A last line torn by a crash mid-write (no newline) is cut off the file, so the rows appended next
    start on a line of their own. A line that is not a row (not JSON, or not of a row's shape: :func:`_is_row`)
    elsewhere in the file is set aside in ``rows.jsonl.bad-<time>`` and said on stderr; every good row
    is kept, and the runs of the lines set aside are run again. A row whose seal (:data:`SEAL`, written
    with it) is missing or is not its own was edited by hand: it is set aside too, as is one that
    ``accept(row)``, where given, refuses (:func:`accepts_row`). The rows returned are without their seals.
    """
    rows = {}
    path = Path(path)
    if not path.exists():
        return rows
    data = path.read_bytes()
    lines = data.splitlines(keepends=True)
    torn = b""
    if lines and not lines[-1].endswith(b"\n"):
        torn = lines.pop()
    good, bad = [], []
    for number, line in enumerate(lines, 1):
        try:
            row = _unsealed(json.loads(line))
        except (json.JSONDecodeError, UnicodeDecodeError, ValueError, TypeError):  # (a NaN edited into a key)
            row = None
        if not _is_row(row) or (accept is not None and not accept(row)):
            if line.strip():
                bad.append((number, line))
            continue
        rows.setdefault(row["run_id"], row)
        good.append(line)
    if bad:
        from ..core.folders import write_atomic

        aside = path.with_name(f"{path.name}.bad-{time.strftime('%Y%m%d-%H%M%S')}")
        aside.write_bytes(b"".join(line if line.endswith(b"\n") else line + b"\n" for _, line in bad))
        write_atomic(path, lambda p: Path(p).write_bytes(b"".join(good)))
        where = ", ".join(str(n) for n, _ in bad[:5]) + (" ..." if len(bad) > 5 else "")
        print(f"{path}: set aside {len(bad)} unreadable row(s) or rows not as this campaign wrote them (line {where}) "
              f"in {aside}; every other row is kept "
              "and those runs are done again", file=sys.stderr)
    elif torn:
        with open(path, "r+b") as fh:
            fh.truncate(len(data) - len(torn))
    if torn and not quiet:
        print(f"{path}: cut a torn last row ({len(torn)} bytes) left by an interrupted run", file=sys.stderr)
    return rows


def _same(a, b):
    """Whether two JSON values are the same value of the same type (1 is not 1.0 nor True; NaN is NaN)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return a == b or (a != a and b != b)
    return a == b


def accepts_row(plan, row):
    """Whether a logged row (of :func:`_is_row`'s shape) is one that ``plan`` wrote: the one check of a
    campaign's and a benchmark's resume. ``plan.expected_row(run_id)`` names what a row of that run
    holds (None: no run of the plan has that id): each of those values exactly, as JSON writes it; a
    row's keys of each prefix in ``plan.row_prefixes`` exactly the expected ones; and every column of
    ``plan.row_columns`` present, with a value its check accepts. A row edited by hand, torn into
    another key or written by another plan is not one of them."""
    expected = plan.expected_row(row["run_id"])
    if expected is None:
        return False
    expected = json.loads(json.dumps(expected))  # as the row was written (a tuple reads back as a list)
    for prefix in plan.row_prefixes:
        if {k for k in row if k.startswith(prefix)} != {k for k in expected if k.startswith(prefix)}:
            return False
    if not all(key in row and _same(row[key], value) for key, value in expected.items()):
        return False
    return all(key in row and check(row[key]) for key, check in plan.row_columns.items())


def write_table(rows, out_dir, fallback=True):
    """Write ``runs.parquet`` and ``runs.csv`` (one row per run, sorted by run id), each whole or absent.

    A file that cannot be written there (a full disk) goes to a fallback folder and
    :class:`~tiltquad.core.folders.OutputError` names it (``fallback=False``: the OSError is raised).
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError("campaign: install the 'campaign' extra (pyarrow) to write the results table") from None
    from ..core.folders import save_files, write_atomic

    ordered = [rows[k] for k in sorted(rows)]
    columns = []
    for row in ordered:
        for key in row:
            if key not in columns:
                columns.append(key)
    table = pa.table({c: [row.get(c) for row in ordered] for c in columns}) if ordered else pa.table({})
    writers = {"runs.parquet": lambda path: pq.write_table(table, path),
               "runs.csv": lambda path: _write_csv(columns, ordered, path)}
    if fallback:
        save_files(writers, out_dir)
    else:
        for name, write in writers.items():
            write_atomic(Path(out_dir) / name, write)
    return table


def _csv_value(v):
    """A CSV cell: numbers to 15 significant digits (0.831, not 0.8310000000000001; runs.parquet keeps every bit)."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.15g}"
    return str(v)


def _write_csv(columns, rows, path):
    import csv

    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_csv_value(row.get(c)) for c in columns])
