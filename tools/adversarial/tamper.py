"""Edit a Parquet file by hand, for the adversarial cases' setup (pyarrow only).

    python tamper.py FILE CODE [CODE ...]

Each CODE is Python run with these names bound, then the file is written back:
  m     the file's ``tiltquad`` metadata, a dict (None if the file has none); edit it in place or rebind it
  cols  the columns, an ordered dict name -> numpy array (float64 or as stored); add, drop, reorder, edit
  rows  a list of row dicts (only when CODE names it: the table is then rebuilt from these rows)
  np    numpy
Field metadata of a column kept under its name is kept. For a ``.jsonl`` file (rows.jsonl): ``rows``
is its lines parsed (a line that is not JSON stays a string), written back one a line. ``truncate:N`` (N bytes) cuts the file instead.
"""

import json
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

KEY = b"tiltquad"


def edit_jsonl(path, code):
    """``rows``: the parsed lines (a line that is not JSON kept as its text); written back one a line."""
    lines = open(path, encoding="utf-8").read().splitlines()
    rows = []
    for line in lines:
        try:
            rows.append(json.loads(line))
        except ValueError:
            rows.append(line)
    scope = {"rows": rows, "json": json, "np": np}
    exec(code, scope)
    with open(path, "w", encoding="utf-8") as fh:
        for row in scope["rows"]:
            fh.write((row if isinstance(row, str) else json.dumps(row)) + "\n")


def main(path, codes):
    for code in codes:
        if path.endswith(".jsonl") and not code.startswith("truncate:"):
            edit_jsonl(path, code)
            continue
        if code.startswith("truncate:"):
            n = int(code.split(":", 1)[1])
            data = open(path, "rb").read()
            open(path, "wb").write(data[:n])  # a negative N cuts N bytes off the end
            continue
        table = pq.read_table(path)
        schema = table.schema
        meta = dict(schema.metadata or {})
        m = json.loads(meta[KEY]) if KEY in meta else None
        cols = {name: np.array(table.column(name).to_numpy(zero_copy_only=False)) for name in table.column_names}
        uses_rows = "rows" in code
        scope = {"m": m, "cols": cols, "rows": table.to_pylist() if uses_rows else None, "np": np}
        exec(code, scope)
        m, cols = scope["m"], scope["cols"]
        if uses_rows:  # the table rebuilt from the rows (columns in first-seen order)
            new = pa.Table.from_pylist(scope["rows"])
        else:
            arrays, fields = [], []
            for name, values in cols.items():
                arr = pa.array(np.asarray(values)) if not isinstance(values, pa.Array) else values
                old = schema.field(name) if name in schema.names else None
                fields.append(pa.field(name, arr.type, metadata=old.metadata if old is not None else None))
                arrays.append(arr)
            new = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
        if m is None:
            meta.pop(KEY, None)
        else:
            meta[KEY] = json.dumps(m).encode()
        new = new.replace_schema_metadata(meta)
        pq.write_table(new, path)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:])
