"""Report section: the paper's claim that position and attitude are controlled decoupled, measured."""

import numpy as np

from ..core.variants import label
from .tables import Section, Table


def _cell(row, scale, unit):
    if row is None:
        return "n/a"
    worst = scale * max(row["held_max"])
    text = f"{worst:.3g} {unit}"
    return text if row["status"] == "ok" else f"{text} ({row['status']} at {row['t_end_s']:.2f} s)"


def _settle(row):
    values = (row or {}).get("moved_settling_s")
    if not values:
        return "n/a"
    return "not settled" if any(v is None for v in values) else f"{max(values):.2f}"


def decoupling_section(doc):
    """Attitude deviation during a 1 m translation and position deviation during a 20 deg turn, per controller."""
    data = doc.get("decoupling")
    if not data:
        return None
    by = {(r["case"], r["controller"]): r for r in data["rows"]}
    controllers = list(dict.fromkeys(r["controller"] for r in data["rows"]))
    sec = Section("Decoupling of position and attitude, measured")
    realistic = doc.get("set") != "paper"
    sec.paragraphs.append(
        "The paper says the decoupled control of position and attitude \"was verified\", with no figure for it. "
        "Two runs per controller put a number on it, without wind so that only the coupling shows: "
        "decoupling-translate steps x by 1 m with the attitude held at zero, and decoupling-rotate turns roll and "
        "pitch by 20 deg with the position held (shipped scenarios). The cross-coupling is the largest deviation "
        "of the held coordinates over the run (the largest of phi, theta, psi; of x, y, z)."
        + (" This set flies them with the realistic actuators (limits, lags, the constrained allocation)."
           if realistic else " This set flies them with the paper's ideal actuators and exact model."))
    rows = []
    for c in controllers:
        t, r = by.get(("translate", c)), by.get(("rotate", c))
        rows.append([label(c), _cell(t, 180 / np.pi, "deg"), _settle(t), _cell(r, 1e3, "mm"), _settle(r)])
    sec.tables.append(Table("Cross-coupling: what strays while the other moves",
                            ["controller", "1 m step in x: attitude deviation", "x settles [s]",
                             "20 deg roll and pitch: position deviation", "phi, theta settle [s]"], rows))
    translate = [by[("translate", c)] for c in controllers if ("translate", c) in by]
    rotate = [by[("rotate", c)] for c in controllers if ("rotate", c) in by]
    att = max((180 / np.pi * max(r["held_max"]) for r in translate if r["status"] == "ok"), default=np.nan)
    pos = max((1e3 * max(r["held_max"]) for r in rotate if r["status"] == "ok"), default=np.nan)
    failed = [f"{label(r['controller'])} ({r['case']}: {r['status']})" for r in translate + rotate if r["status"] != "ok"]
    if not realistic:
        sec.paragraphs.append(
            f"With the exact model and ideal actuators the claim holds: the attitude moves at most {att:.2g} deg "
            f"during the translation and the position at most {pos:.2g} mm during the turn. Both laws cancel the "
            "model's coupling terms, and the tilting rotors give any force at any attitude; what is left is the "
            "zero-order hold between samples.")
    else:
        sec.paragraphs.append(
            f"Under the actuators' limits the claim holds only in part: in the runs that completed, the translation "
            f"tilts the body by up to {att:.3g} deg and the turn moves the position by up to {pos:.3g} mm. With the tilts limited, a "
            "horizontal force the rotors cannot give level is given by tilting the body, and the allocation gives up "
            "force before moment." + (f" Runs that did not complete: {', '.join(failed)}." if failed else ""))
    return sec
