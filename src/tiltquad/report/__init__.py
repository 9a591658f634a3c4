"""Reports: figures and the Markdown/HTML documents. They read results only.

``write_report(out_dir, doc, results)`` draws the paper's figures from the
runs and writes ``report.md`` and ``report.html`` beside them.
"""


def write_report(out_dir, doc, results, jobs=1, contact_series=None):
    """Write figures, ``report.md`` and ``report.html`` to ``out_dir``; see :mod:`tiltquad.report.document`."""
    from .document import write_report as _write

    return _write(out_dir, doc, results, jobs=jobs, contact_series=contact_series)
