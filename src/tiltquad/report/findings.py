"""What the runs show beyond the paper's tables: the tool's error in task space, and the places where
the paper's claims hold only in part (each finding computed from the runs, with its figure)."""

import numpy as np

from ..analysis.metrics import tool_error
from ..core.variants import colour, label
from .tables import Section, Table, fmt


def tool_space_figure(runs, path, t_mark=None):
    """The tool's position error (mm) and orientation error (deg) against time, log scale, one
    line per controller (``runs``: controller -> SimResult); a dotted line at ``t_mark`` (s)."""
    from .figures import _plt

    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    for ctrl, res in runs.items():
        pos, ang = tool_error(res.xi_e, res.xi_ed)
        axes[0].semilogy(res.t, 1e3 * pos + 1e-6, color=colour(ctrl), lw=0.8, label=label(ctrl))
        axes[1].semilogy(res.t, np.degrees(ang) + 1e-6, color=colour(ctrl), lw=0.8, label=label(ctrl))
    axes[0].set_ylabel("|p_e - p_ed| [mm]")
    axes[1].set_ylabel("orientation error [deg]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        if t_mark is not None:
            ax.axvline(t_mark, color="0.5", ls=":", lw=0.8)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("t [s]")
    fig.suptitle("Tracking: the tool's error in task space (log scale)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tool_error_table(doc):
    """Max and RMS of the tool's position and orientation error of every tracking run."""
    rows = []
    for r in doc["runs"]:
        te = r.get("tool_error")
        if r["scenario"] != "tracking" or not te:
            continue
        rows.append([r["id"], fmt(1e3 * te["position_max_m"], 3), fmt(1e3 * te["position_rms_m"], 3),
                     fmt(np.degrees(te["orientation_max_rad"]), 3), fmt(np.degrees(te["orientation_rms_rad"]), 3)])
    if not rows:
        return None
    start = next(r["tool_error"]["from_s"] for r in doc["runs"] if r["scenario"] == "tracking" and r.get("tool_error"))
    return Table(f"The tool's error in task space from t = {start:g} s (the helix's start)",
                 ["run", "position max [mm]", "position RMS [mm]", "orientation max [deg]", "orientation RMS [deg]"],
                 rows)


def _run(results, run_id):
    res = results.get(run_id)
    return res if res is not None and res.samples > 1 else None


def _orderings_text(found):
    """How many of the paper's two orderings (:func:`tiltquad.report.document.orderings`) hold here."""
    verdicts = [v[0] for v in (found or {}).values() if v is not None]
    if not found:
        return "The runs show more than the paper's tables: "
    if len(verdicts) == 2 and all(verdicts):
        return "The orderings of the paper's tables hold on our model (see above), but the runs show more than the tables: "
    missing = 2 - len(verdicts)
    return (f"Of the paper's two orderings, {sum(verdicts)} hold{'s' if sum(verdicts) == 1 else ''} on these runs"
            + (f" and {missing} cannot be checked (a run it needs stopped)" if missing else "")
            + " (see above); the runs show more than the tables: ")


def partial_claims_section(doc, results, hover_speed, w_max_real=None, found=None):
    """'Where the paper's claims hold only in part': findings computed from the runs, each naming its figure;
    ``found``: the orderings' verdicts the paragraph opens with."""
    sec = Section("Where the paper's claims hold only in part")
    sec.paragraphs.append(
        _orderings_text(found) + "what the allocation asks of the rotors, and what the reference and the gains "
        "do. Each item below is computed from the runs of this report.")
    items = []
    entries = {r["id"]: r for r in doc["runs"]}
    for ctrl in doc.get("controllers", []):
        res = _run(results, f"stabilization-{ctrl}-wind")
        limits = (entries.get(f"stabilization-{ctrl}-wind") or {}).get("limits") or {}
        if res is None or limits.get("w_max") is not None:
            continue  # with actuator limits the commands stay in range: these items are about the ideal actuators
        deg = np.degrees(res.alpha)
        beyond = np.abs(deg).max(axis=1) > 90.0
        k_hi, i_hi = np.unravel_index(deg.argmax(), deg.shape)
        k_lo, i_lo = np.unravel_index(deg.argmin(), deg.shape)
        if beyond.any():
            t_in = res.t[beyond]
            items.append(
                f"Stabilization, {label(ctrl)}: the pseudo-inverse allocation tilts rotor {i_hi + 1} to "
                f"{deg[k_hi, i_hi]:+.0f} deg at t = {res.t[k_hi]:.3f} s and rotor {i_lo + 1} to {deg[k_lo, i_lo]:+.0f} deg "
                f"at {res.t[k_lo]:.3f} s; beyond 90 deg (from {t_in[0]:.3f} to {t_in[-1]:.3f} s) a rotor's thrust points "
                "down the body's z axis, pushing the vehicle down while the others hold it up. The paper's Eqs. (34)-(36) "
                "leave the tilt unbounded (the realistic set's servos stop at +-40 deg). Fig. 6 shows it.")
        w0 = float(res.w[0].max())
        if w0 > 1.5 * hover_speed:
            items.append(
                f"Stabilization, {label(ctrl)}: at t = 0 the allocation asks {w0:.0f} rad/s of a rotor, "
                f"{w0 / hover_speed:.2f} times the hover speed ({hover_speed:.0f} rad/s), that is "
                f"{(w0 / hover_speed) ** 2:.1f} times the hover thrust: the step to the set-point arrives as a step of "
                "F_QM" + (f", and no motor of this size delivers it (the realistic set's motors stop at {w_max_real:.0f} rad/s, "
                f"{w_max_real / hover_speed:.1f}x hover)" if w_max_real else "") + ". Fig. 5 shows it.")
    tracking = {c: _run(results, f"tracking-{c}-wind") for c in doc.get("controllers", [])}
    tracking = {c: r for c, r in tracking.items() if r is not None}
    if tracking:
        first = next(iter(tracking.values()))
        jumps = np.abs(np.diff(first.dx1d, axis=0)).max(axis=1)
        k = int(jumps.argmax())
        typical = float(np.median(jumps))
        if jumps[k] > 100 * max(typical, 1e-12):
            answers = ", ".join(f"{r.w[k].max():.0f} to {r.w[k + 1: k + 20].max():.0f} rad/s ({label(c)})"
                                for c, r in tracking.items() if len(r.t) > k + 1)
            items.append(
                f"Tracking: the helix reference's velocity jumps at t = {first.t[k + 1]:.3f} s, the end of the hover "
                f"(the largest change of dx1d between two samples is {jumps[k]:.3f} m/s or rad/s, against {typical:.1e} "
                f"typically). Each controller answers within a sample: the largest rotor speed goes from {answers}. "
                "These are the one-sample spikes of Figs. 12-14; a reference that enters the helix with a continuous "
                "velocity would remove them.")
    gains = next((r["gain_conditions"] for r in doc["runs"] if r.get("gain_conditions")), None)
    if gains:
        c = next(r for r in doc["runs"] if r.get("gain_conditions"))
        items.append(
            f"Gains: with the paper's estimate ||dZ|| < {gains['d']:g}, rho2 = 100 meets the relaxed condition (33) "
            f"(rho2 > d) but not the finite-time condition (27) (rho2 > 4 d = {4 * gains['d']:g}); rho1 = 14.5 meets "
            f"rho1 > sqrt(2 rho2) = {gains['rho1_min']:.2f} by 2.5 %. The paper's convergence proof is for (27): "
            f"its gains rest on the relaxed argument ({c['id']} and every BSTSMC run use them).")
    if not items:
        return None
    sec.paragraphs += items
    return sec
