"""Report section: contact and force control (the paper's future work), from :func:`tiltquad.studies.study.contact`."""

import numpy as np

from ..core.variants import colour, label
from .tables import Section, Table, fmt

#: How a force loop is named in the tables and legends.
LOOP_NAMES = {"hybrid": "hybrid", "admittance": "admittance", "none": "alone"}
_STYLE = {"hybrid": "-", "admittance": "--", "none": ":"}
#: The band the hybrid loop must hold the force in after the transient (of the set-point).
FORCE_BAND = 0.10


def run_label(row):
    """'BC + hybrid', 'BC alone': the position controller and its force loop."""
    name = label(row["controller"])
    return f"{name} alone" if row["loop"] == "none" else f"{name} + {LOOP_NAMES[row['loop']]}"


def _n(value, scale=1.0, digits=3):
    return "n/a" if value is None else fmt(scale * value, digits)


def _row(r):
    status = r["status"] if r["status"] == "ok" else f"{r['status']} at {r['t_end_s']:.2f} s"
    losses = "n/a" if r.get("contact_losses") is None else f"{r['contact_losses']} ({r['contact_lost_s']:.3f} s)"
    return [run_label(r), status, _n(r.get("first_contact_s")), _n(r.get("peak_overshoot"), 100, 3),
            losses, _n(r.get("force_mean_n")), _n(r.get("force_rms_error_n")), _n(r.get("force_max_error_n")),
            _n(r.get("tangential_rms_m"), 1e3), _n(r.get("tilt_max_deg")), _n(r.get("yaw_max_deg"))]


def meets_band(row):
    """Whether a run held the force within :data:`FORCE_BAND` of its set-point after the transient, without
    losing contact."""
    return (row["status"] == "ok" and row.get("force_max_error_n") is not None
            and row["force_max_error_n"] <= FORCE_BAND * row["setpoint_n"] and row.get("contact_losses", 1) == 0)


def contact_section(doc, series, fig_dir):
    data = doc.get("contact")
    if not data:
        return None
    rows = data["rows"]
    sec = Section("Contact and force control")
    sp = rows[0]["setpoint_n"]
    sec.paragraphs.append(
        "The paper leaves force control and hybrid position/force control as future work. Two shipped scenarios "
        f"make the tool touch a wall (a compliant plane, Hunt-Crossley normal force and Coulomb friction; docs/contact.md): "
        f"contact-push approaches a vertical wall 10 cm ahead and holds {sp:g} N on it for over 10 s, and "
        f"contact-slide also slides the tool 0.5 m along the wall at {sp:g} N, both in the paper's wind (on for the "
        "whole run). Each is flown with the hybrid loop (force along the wall's normal, position along it) and the "
        "admittance loop around a position controller, and with the position controllers alone, whose push is "
        "whatever their position error gives (the reference puts the tool 1 cm inside the wall). The force "
        "measures are taken from a transient of "
        f"{doc['contact'].get('transient_s', 1.0):g} s after the first contact to the end; the overshoot includes the impact.")
    header = ["run", "status", "first contact [s]", "peak overshoot [%]", "contact losses (time)", "mean force [N]",
              "force RMS error [N]", "largest force error [N]", "tangential RMS [mm]", "largest tilt [deg]",
              "largest yaw error [deg]"]
    for case, title in (("push", "contact-push: hold the force"), ("slide", "contact-slide: slide along the wall")):
        sel = [r for r in rows if r["case"] == case]
        if sel:
            sec.tables.append(Table(title, header, [_row(r) for r in sel]))
    hybrid = [r for r in rows if r["case"] == "push" and r["loop"] == "hybrid"]
    alone = [r for r in rows if r["case"] == "push" and r["loop"] == "none"]
    if hybrid:
        verdicts = []
        for r in hybrid:
            ok = meets_band(r)
            worst = r.get("force_max_error_n")
            verdicts.append(f"{run_label(r)} {'holds' if ok else 'does not hold'} it"
                            + ("" if worst is None else f" (largest error {worst:.3g} N, "
                               f"{r.get('contact_losses', 'n/a')} contact losses)"))
        sec.paragraphs.append(
            f"Within {100 * FORCE_BAND:g} % of the set-point after the transient, never losing contact, in the wind: "
            + "; ".join(verdicts) + ".")
    if alone:
        sec.paragraphs.append(
            "The position controllers alone press with what their position error gives: "
            + "; ".join(f"{run_label(r)} {_n(r.get('force_mean_n'))} N on average"
                        + (f", {r['contact_losses']} contact losses" if r.get("contact_losses") else "")
                        for r in alone)
            + "." + (" The backstepping law is a spring of about 28 N/m at the body (M (1 + K1 K2)); the "
                     "super-twisting law's integral pushes until the position error is gone, that is the reference's "
                     "depth times the wall's stiffness." if doc.get("set", "paper") == "paper" else ""))
    if doc.get("set", "paper") != "paper":
        sec.paragraphs.append(
            "These runs fly the realistic set's robot (its actuators' limits and lags, the constrained allocation) "
            "with the force loops' gains tuned on the ideal actuators: with motors and servos that lag by tens of "
            "milliseconds, the contact's mode (the vehicle on the wall's stiffness, near 9 Hz) is past what the "
            "actuators follow, and the loops bounce off the wall. docs/contact.md says what was tried.")
    if series:
        sec.figures += _figures(rows, series, fig_dir)
    return sec


def _figures(rows, series, fig_dir):
    from .figures import _plt

    plt = _plt()
    out = []
    for case in ("push", "slide"):
        sel = [r for r in rows if r["case"] == case and r["id"] in series]
        if not sel:
            continue
        sp = sel[0]["setpoint_n"]
        fig, ax = plt.subplots(figsize=(7.5, 3.4))
        for r in sel:
            s = series[r["id"]]
            ax.plot(s["t"], s["f_n"], _STYLE[r["loop"]], color=colour(r["controller"]), lw=1.0, label=run_label(r))
        ax.axhspan(sp * (1 - FORCE_BAND), sp * (1 + FORCE_BAND), color="0.85", zorder=0,
                   label=f"set-point +-{100 * FORCE_BAND:g} %")
        ax.set_ylim(0, 3 * sp)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("normal force [N]")
        ax.legend(loc="upper left", fontsize=7, ncol=2)
        ax.set_title(f"contact-{case}: normal force at the tool (true)", fontsize=10)
        fig.tight_layout()
        name = f"contact-{case}-force.png"
        fig.savefig(fig_dir / name, dpi=110)
        plt.close(fig)
        out.append((name, f"contact-{case}: the normal force at the tool against time, each loop (the grey band: "
                          f"{sp:g} N +- {100 * FORCE_BAND:g} %; the axis is cut at {3 * sp:g} N)"))
    sel = [r for r in rows if r["case"] == "slide" and r["id"] in series]
    if sel:
        fig, ax = plt.subplots(figsize=(7.5, 3.2))
        first = series[sel[0]["id"]]
        ax.plot(first["tool_ref"][:, 1], np.zeros(len(first["t"])), "k-", lw=2.5, alpha=0.3, label="reference")
        for r in sel:
            s = series[r["id"]]
            touching = s["f_n"] > 0
            off = 1e3 * (s["tool_ref"][:, 2] - s["tool"][:, 2])  # altitude above the reference's (z down), mm
            y, alt = np.where(touching, s["tool"][:, 1], np.nan), np.where(touching, off, np.nan)
            ax.plot(y, alt, _STYLE[r["loop"]], color=colour(r["controller"]), lw=1.0, label=run_label(r))
        ax.set_xlabel("y along the wall [m]")
        ax.set_ylabel("altitude off the reference [mm]")
        ax.legend(loc="best", fontsize=7, ncol=2)
        ax.set_title("contact-slide: the tool's path on the wall (while touching)", fontsize=10)
        fig.tight_layout()
        name = "contact-slide-path.png"
        fig.savefig(fig_dir / name, dpi=110)
        plt.close(fig)
        out.append((name, "contact-slide: the tool tip's path on the wall while it touches, each loop: along the "
                          "wall (y) and its altitude off the reference's (mm)"))
    return out
