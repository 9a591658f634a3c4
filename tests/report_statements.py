"""What a study's report says, checked against the results.json it was written from (tests/test_study.py,
tests/test_report_statements.py and the realistic set's tests use it): every verdict, wind, window and
method the report's sentences and captions state must be the one its runs recorded."""

import re

from tiltquad.report.document import _ALLOCATION_TEXT, orderings, window_wind


def tables(md):
    """``{caption: (header, rows)}`` of the Markdown tables of a report."""
    out = {}
    lines = md.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("**") and line.endswith("**") and i + 2 < len(lines) and lines[i + 2].startswith("| "):
            header = [c.strip() for c in lines[i + 2].strip("|").split("|")]
            rows = []
            for row in lines[i + 4:]:
                if not row.startswith("| "):
                    break
                rows.append([c.strip() for c in row.strip("|").split("|")])
            out[line.strip("*")] = (header, rows)
    return out


def check_statements(doc, md):
    """Assert that the report ``md`` (report.md) states what ``doc`` (results.json) holds."""
    runs = {(r["scenario"], r["controller"], r["wind"]): r for r in doc["runs"]}
    assert not re.search(r"\bnan\b", md, re.IGNORECASE), "a NaN printed as a number"
    found = tables(md)
    # Table III: the verdict column and the wind of each window
    tracking = next((r.get("conditions") for r in doc["runs"] if r["scenario"] == "tracking" and r["wind"]), {})
    bc = (runs.get(("tracking", "bc", True)) or {}).get("rms_e1") or {}
    st = (runs.get(("tracking", "bstsmc", True)) or {}).get("rms_e1") or {}
    seen = 0
    for caption, (header, rows) in found.items():
        m = re.match(r"Table III, (\d+(?:\.\d+)?-\d+(?:\.\d+)?) s(?: \(([^)]*)\))?:", caption)
        if not m:
            continue
        seen += 1
        window = m.group(1)
        assert m.group(2) == window_wind(tracking, window), caption
        col = header.index("BSTSMC < BC")
        for i, row in enumerate(rows):
            want = ("yes" if st[window][i] < bc[window][i] else "NO") if window in bc and window in st else "n/a"
            assert row[col] == want, (caption, row)
    assert seen == 2, "both windows of Table III"
    # the claims
    verdicts = orderings(doc)
    settling = verdicts["settling"]
    said = "n/a" if settling is None else ("yes" if settling[0] else "NO")
    assert f"BSTSMC position settles faster than BC: {said}" in md
    rms = verdicts["rms"]
    assert f"BSTSMC RMS below BC in every component and window: {'n/a' if rms is None else ('yes' if rms[0] else 'NO')}" in md
    holds = all(v is not None and v[0] for v in verdicts.values())
    assert ("The orderings of the paper's tables hold on our model" in md) == holds
    # the wind each scenario's runs flew, and the conventions' allocation and sampling
    for scenario in ("stabilization", "tracking"):
        wind = next(r["wind_description"] for r in doc["runs"] if r["scenario"] == scenario and r["wind"])
        assert f"the runs with wind fly the {wind}" in md.replace("The runs with wind", "the runs with wind"), scenario
    methods = {r["conditions"]["allocation"] for r in doc["runs"]}
    for method, words in _ALLOCATION_TEXT.items():
        assert (words in md) == (method in methods), method
    for r in doc["runs"]:
        ts = r["conditions"]["sample_time_s"]
        assert f"T_s = {1e3 * ts:g} ms" in md
    # the limit cycle's window per run
    lc = next((rows for caption, (_, rows) in found.items() if caption.startswith("Rotor-speed limit cycle")), [])
    starts = {r["id"]: r["limit_cycle"]["from_s"] for r in doc["runs"] if r.get("limit_cycle")}
    for row in lc:
        assert float(row[1]) == starts[row[0]], row
