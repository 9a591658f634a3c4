"""Assertions on a file a case's command wrote, for a case's ``check`` (exit 0: all hold).

    python check.py FILE EXPR [EXPR ...]

Each EXPR is a Python expression that must be true, with these names bound by FILE's kind:
  .json     d      the parsed value
  .jsonl    rows   a list of the parsed lines (None for a line that is not JSON)
  .parquet  rows   the table's rows (dicts); cols: name -> list; m: its 'tiltquad' metadata (or None)
  other     text   the file's text
and always: path (FILE), exists(p), glob(p), json, math, md_tables_ok(text) (every Markdown table keeps\nits columns).
A false or failing EXPR prints one line saying which and exits 1.
"""

import glob as _glob
import json
import math
import os
import sys


def md_tables_ok(text):
    """Whether every Markdown table of ``text`` keeps its shape: each row ends with '|' and has as many
    cells (unescaped '|') as its header."""
    import re

    width = None
    for line in text.splitlines():
        if line.startswith("|"):
            cells = len(re.findall(r"(?<!\\)\|", line))
            if not line.rstrip().endswith("|"):
                return False
            if width is None:
                width = cells
            elif cells != width:
                return False
        else:
            width = None
    return True


def load(path):
    if path.endswith(".json"):
        with open(path) as fh:
            return {"d": json.load(fh)}
    if path.endswith(".jsonl"):
        rows = []
        with open(path) as fh:
            for line in fh:
                try:
                    rows.append(json.loads(line))
                except ValueError:
                    rows.append(None)
        return {"rows": rows}
    if path.endswith(".parquet"):
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        meta = (table.schema.metadata or {}).get(b"tiltquad")
        return {"rows": table.to_pylist(), "cols": table.to_pydict(), "m": json.loads(meta) if meta else None}
    with open(path, errors="replace") as fh:
        return {"text": fh.read()}


def main(path, exprs):
    try:
        scope = load(path)
    except Exception as exc:  # noqa: BLE001
        print(f"{path}: cannot read ({type(exc).__name__}: {exc})")
        return 1
    scope.update(path=path, exists=os.path.exists, glob=_glob.glob, json=json, math=math, md_tables_ok=md_tables_ok)
    for expr in exprs:
        try:
            value = eval(expr, scope)
        except Exception as exc:  # noqa: BLE001
            print(f"{path}: {expr} raised {type(exc).__name__}: {exc}")
            return 1
        if not value:
            print(f"{path}: not so: {expr}")
            return 1
    return 0


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2:]))
