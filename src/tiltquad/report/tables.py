"""The report's building blocks: tables and sections (rendered to Markdown and HTML by the documents)."""

import math
from dataclasses import dataclass, field


@dataclass
class Table:
    """A table rendered both as Markdown and HTML."""

    caption: str
    header: list
    rows: list
    note: str = ""


@dataclass
class Section:
    """A titled part of the report: paragraphs, tables and figures (file name, caption)."""

    title: str
    paragraphs: list = field(default_factory=list)
    tables: list = field(default_factory=list)
    figures: list = field(default_factory=list)


def fmt(v, digits=4):
    """A number for a table: 4 significant digits, scientific outside [0.1, 1e4); 'n/a' for None or not finite."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, str):
        return v
    if v == 0:
        return "0"
    if abs(v) >= 1e4 or abs(v) < 0.1:
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"
