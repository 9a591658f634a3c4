"""``report.md`` and ``report.html``: the study's tables and figures, side by side with the paper."""

import math
from pathlib import Path

import numpy as np

from ..sim.result import COORDS
from ..core.variants import label
from . import figures
from .findings import partial_claims_section, tool_error_table, tool_space_figure
from .render import html_page, markdown
from .tables import Section, Table, fmt as _fmt



def _ctrls(doc):
    return doc.get("controllers", ["bc", "bstsmc"])


def _runs_by(doc):
    return {(r["scenario"], r["controller"], r["wind"]): r for r in doc["runs"]}


def _wind_text(doc, scenario):
    """The wind of a scenario's runs with wind, as the runs recorded it."""
    return next((r["wind_description"] for r in doc["runs"] if r["scenario"] == scenario and r["wind"]
                 and r.get("wind_description")), "wind")


def _conditions(doc, scenario):
    """The conditions (:func:`tiltquad.studies.study.run_conditions`) of ``scenario``'s first run with wind, else
    its first run; {} when the runs do not record them."""
    rows = [r for r in doc["runs"] if r["scenario"] == scenario]
    rows.sort(key=lambda r: not r["wind"])
    return (rows[0].get("conditions") or {}) if rows else {}


def window_wind(conditions, window):
    """``"with wind"``, ``"wind off"``, ``"wind on in part"`` or ``"no wind"`` for an RMS window ``"a-b"``
    (s) of runs flown under ``conditions``; None when they do not say."""
    if "wind_on_s" not in conditions:
        return None
    on = conditions["wind_on_s"]
    if on is None:
        return "no wind"
    a, b = (float(v) for v in window.split("-"))
    t_on, t_off = on[0], math.inf if on[1] is None else on[1]
    if t_on <= a and b <= t_off:
        return "with wind"
    if b <= t_on or a >= t_off:
        return "wind off"
    return "wind on in part"


def _drawn(kind, runs):
    """Caption tail naming the runs a figure draws."""
    return f" - runs {', '.join(f'{kind}-{c}-wind' for c in runs)}"


def _stabilization_section(doc, results, fig_dir):
    from ..model.paper import SETTLING_TIME_POSITION

    runs = _runs_by(doc)
    sec = Section("Stabilization (paper Sec. IV-A, Figs. 2-7)")
    sec.paragraphs.append(
        "From hover at 8 m to xi_d = [0.6, 0.6, -9, pi/12, pi/12, pi/4, 3pi/5, 2pi/3]; the runs with wind fly "
        f"the {_wind_text(doc, 'stabilization')}. Settling time: the first sample after the last one whose error "
        "lies outside 2 % of its initial error. The paper reports about 1.7 s (BSTSMC) and 2.3 s (BC) for the "
        "position, with the sinusoidal wind of its Eq. (37) on 0-12.5 s.")
    ctrls = _ctrls(doc)
    header = ["coordinate"] + [f"{label(c)} {'wind' if w else 'no wind'} [s]" for w in (True, False) for c in ctrls]
    rows = []
    for coord in COORDS:
        row = [coord]
        for w in (True, False):
            for c in ctrls:
                r = runs.get(("stabilization", c, w), {})
                row.append(_fmt((r.get("settling_time_s") or {}).get(coord)))
        rows.append(row)
    pos = []
    for w in (True, False):
        for c in ctrls:
            st = runs.get(("stabilization", c, w), {}).get("settling_time_s") or {}
            vals = [st.get(k) for k in ("x", "y", "z")]
            pos.append(_fmt(max(vals)) if all(v is not None for v in vals) else "n/a")
    rows.append(["position (max of x, y, z)"] + pos)
    rows.append(["paper, position"] + [_fmt(SETTLING_TIME_POSITION[c]) if w and c in SETTLING_TIME_POSITION else "-"
                                       for w in (True, False) for c in ctrls])
    sec.tables.append(Table("Settling times (2 % band)", header, rows))
    wind_runs = {c: results.get(f"stabilization-{c}-wind") for c in ctrls}
    wind_runs = {c: r for c, r in wind_runs.items() if r is not None and r.samples > 1}
    if wind_runs:
        wind = _wind_text(doc, "stabilization")
        tail = _drawn("stabilization", wind_runs)
        items = [
            *_state_and_input_figures("stabilization", 2, wind_runs, wind, tail),
        ]
        for name, caption, draw in items:
            draw(fig_dir / name)
            sec.figures.append((name, caption))
    return sec


def _missing_note(runs, window):
    """Why a column of Table III is empty (n/a): the run that gives it stopped, and where the set's other
    laws that completed are compared. None when both columns are there."""
    gone = []
    for c in ("bc", "bstsmc"):
        r = runs.get(("tracking", c, True))
        if not (r or {}).get("rms_e1", {}).get(window):
            gone.append(f"{label(c)} ({r['status']})" if r else f"{label(c)} (not in this set)")
    if not gone:
        return None
    others = sorted({label(c) for (scen, c, w), r in runs.items() if scen == "tracking" and w
                     and (r.get("rms_e1") or {}).get(window) and c not in ("bc", "bstsmc")})
    tail = f"; the laws of this set that completed it ({', '.join(others)}) are in the table of every controller below" \
        if others else ""
    return f"n/a: no RMS from {', '.join(gone)}{tail}."


def _tracking_section(doc, results, fig_dir, jobs=1):
    from ..model.paper import TABLE_III

    runs = _runs_by(doc)
    sec = Section("Trajectory tracking (paper Sec. IV-B, Table III, Figs. 8-14)")
    sec.paragraphs.append(
        "The tool hovers at [0.7, 0, -8.5] for 2.5 s, then follows the helix of Table II (with tau = t - 2.5); "
        "the joint-space reference comes from the LM inverse kinematics (Eq. 9, lambda = 1) iterated to "
        "|eps| < 1e-12 at each sample, warm-started. The runs with wind fly the "
        f"{_wind_text(doc, 'tracking')}. RMS of e1 (Eq. 43) over each window. "
        "Our geometry is not the authors' (theirs is unpublished), so equal numbers are not expected; the claims "
        "are the orderings.")
    ik = doc.get("reference") or {}
    if ik.get("ik_wall_s") is not None:
        sec.paragraphs.append(f"Inverse kinematics: {ik['ik_mean_iterations']:.1f} LM steps per sample on average, "
                              f"{ik['ik_wall_s']:.1f} s in all.")
    for window in ("2.5-12.5", "12.5-22.5"):
        header = ["RMS", "BC ours", "BC paper", "ratio", "BSTSMC ours", "BSTSMC paper", "ratio", "BSTSMC < BC"]
        rows = []
        bc = (runs.get(("tracking", "bc", True), {}).get("rms_e1") or {}).get(window)
        st = (runs.get(("tracking", "bstsmc", True), {}).get("rms_e1") or {}).get(window)
        for i in range(8):
            row = [f"e1({i + 1}) {COORDS[i]}"]
            for c, ours in (("bc", bc), ("bstsmc", st)):
                paper = TABLE_III[c][window][i]
                v = ours[i] if ours else None
                row += [_fmt(v), _fmt(paper), _fmt(v / paper if v is not None else None, 3)]
            row.append(("yes" if st[i] < bc[i] else "NO") if bc and st else "n/a")
            rows.append(row)
        wind = window_wind(_conditions(doc, "tracking"), window)
        note = _missing_note(runs, window)
        sec.tables.append(Table(f"Table III, {window} s{f' ({wind})' if wind else ''}: ours beside the paper's "
                                "(its wind on until 12.5 s), ratio = ours / paper", header, rows,
                                note=note or ""))
    ctrls = _ctrls(doc)
    header = ["RMS"] + [f"{label(c)} {w}" for c in ctrls for w in ("2.5-12.5", "12.5-22.5")]
    rows = []
    for i in range(8):
        row = [f"e1({i + 1}) {COORDS[i]}"]
        for c in ctrls:
            r = runs.get(("tracking", c, False), {}).get("rms_e1") or {}
            for w in ("2.5-12.5", "12.5-22.5"):
                row.append(_fmt(r[w][i]) if w in r else "n/a")
        rows.append(row)
    sec.tables.append(Table("The same runs without any wind (not in the paper)", header, rows))
    if set(ctrls) != {"bc", "bstsmc"}:
        rows = []
        for i in range(8):
            row = [f"e1({i + 1}) {COORDS[i]}"]
            for c in ctrls:
                r = runs.get(("tracking", c, True), {}).get("rms_e1") or {}
                for w in ("2.5-12.5", "12.5-22.5"):
                    row.append(_fmt(r[w][i]) if w in r else "n/a")
            rows.append(row)
        sec.tables.append(Table("RMS of e1 with wind, every controller of this set", header, rows))
    rows = []
    for c in ctrls:
        a = (runs.get(("tracking", c, True), {}).get("rms_e1") or {}).get("2.5-12.5")
        b = (runs.get(("tracking", c, False), {}).get("rms_e1") or {}).get("2.5-12.5")
        if a and b:
            rows.append([label(c)] + [_fmt(x / y, 3) for x, y in zip(a, b)])
    if rows:
        sec.tables.append(Table("How much the wind raises the RMS in 2.5-12.5 s: RMS(wind) / RMS(no wind)",
                                ["controller"] + [f"e1({i + 1})" for i in range(8)], rows))
    wind_runs = {c: results.get(f"tracking-{c}-wind") for c in ctrls}
    wind_runs = {c: r for c, r in wind_runs.items() if r is not None and r.samples > 1}
    if wind_runs:
        target = next(iter(wind_runs.values())).xi_ed[:, :3]
        paths = {c: r.xi_e[:, :3] for c, r in wind_runs.items()}
        wind = _wind_text(doc, "tracking")
        tail = _drawn("tracking", wind_runs)
        items = [
            ("fig08-tracking-tool-path.png", "Fig. 8: the tool's path in 3-D against the helix it should follow "
             "(the paths overlap at this scale: the next figure shows the error)" + tail, lambda p: figures.path_figure(wind_runs, paths, target, f"Tracking: tool path ({wind})", p)),
            ("fig08b-tracking-tool-error.png", "The tool's error in task space, position and orientation (log scale; "
             "what Fig. 8 shows at full scale, where the paths overlap)" + tail,
             lambda p: tool_space_figure(wind_runs, p, t_mark=2.5)),
            *_state_and_input_figures("tracking", 9, wind_runs, wind, tail),
            ("fig15-tracking-errors.png", "Tracking errors |e1| per coordinate against time (log scale; the data "
             "of Table III): at each time the lower line is the smaller error" + tail,
             lambda p: figures.error_figure(wind_runs, f"Tracking: |e1| ({wind})", p)),
        ]
        for name, caption, draw in items:
            draw(fig_dir / name)
            sec.figures.append((name, caption))
        table = tool_error_table(doc)
        if table is not None:
            sec.tables.append(table)
        from .animation import animate

        for ctrl, res in wind_runs.items():
            name = f"anim-tracking-{ctrl}-wind.gif"
            animate(res, fig_dir / name, fps=8, speed=3.0, camera="follow", jobs=jobs,
                    title=f"tracking-{ctrl}-wind ({label(ctrl)}), 3x real time")
            sec.figures.append((name, f"Animation: run tracking-{ctrl}-wind, {label(ctrl)}, {wind}, 3x real time, "
                                      "the camera following the vehicle"))
    return sec


MEASURES = [
    "peak: the largest |u| of the run.",
    "RMS (effort): the root mean square of u over the run; what the actuator spends.",
    "TV per s (total variation per second): the sum of |u[k+1] - u[k]| over the run divided by its "
    "duration; a chattering input moves a lot without going anywhere, and this counts every move.",
    "share > 50 Hz: the fraction of the input's power (its variance after removing each 1 s segment's trend) "
    "at frequencies above 50 Hz, from a Welch estimate over 1 s Hann segments; 0 for a smooth input, near 1 "
    "for one that is all chattering. A sustained oscillation counts in every segment, a transient in one.",
    "limit cycle: over a run's steady window (its last 10 s, from no earlier than 1 s after the wind "
    "switches or the payload is picked up: a window that opens at a switch measures the step's transient; "
    "the table names each run's start), the RMS sample-to-sample change of the rotor speeds and the "
    "peak-to-peak of their fast part (the signal minus its 21-sample moving average), both relative to the "
    "hover rotor speed: the small oscillation the sampled super-twisting law keeps around S = 0 at 1 kHz.",
]


def _percent(fraction, run):
    """A fraction as a percentage, or why there is none (a run that stopped before its steady window)."""
    if fraction is not None and np.isfinite(fraction):
        return f"{100 * fraction:.3f} %"
    return "n/a (stopped before the window)" if run.get("status") != "ok" else "n/a (window too short)"


def _inputs_section(doc):
    sec = Section("Inputs: chattering, effort and the sampled limit cycle")
    sec.paragraphs.append("Per actuator (rotors 1-4, tilts 1-4, joints 1-2), one row each. The measures:")
    sec.paragraphs += MEASURES
    header = ["run", "actuator", "peak", "RMS (effort)", "TV per s", "share > 50 Hz"]
    units = {"w": ("w", "rad/s"), "alpha": ("alpha", "rad"), "tau": ("tau", "N m")}
    rows = []
    for r in doc["runs"]:
        for name in ("w", "alpha", "tau"):
            m = (r.get("inputs") or {}).get(name)
            if not m:
                continue
            sym, unit = units[name]
            for i in range(len(m["peak"])):
                rows.append([r["id"], f"{sym}{i + 1} [{unit}]", _fmt(m["peak"][i], 3), _fmt(m["rms"][i], 3),
                             _fmt(m["tv_per_s"][i], 3), _fmt(m["hf_share"][i], 2)])
    sec.tables.append(Table("Input measures, per actuator", header, rows))
    header = ["run", "from [s]", "rotor", "RMS sample-to-sample change / hover speed",
              "fast part peak-to-peak / hover speed"]
    rows = []
    for r in doc["runs"]:
        lc = r.get("limit_cycle")
        if lc:
            for i, (j, pp) in enumerate(zip(lc["w_jitter_rms_over_hover"], lc["w_pp_over_hover"])):
                rows.append([r["id"], f"{lc['from_s']:g}", f"w{i + 1}", _percent(j, r), _percent(pp, r)])
    if rows:
        hover = doc["runs"][0].get("limit_cycle", {}).get("hover_rotor_speed", float("nan"))
        sec.tables.append(Table(f"Rotor-speed limit cycle over each run's steady window (hover speed {hover:.1f} "
                                "rad/s)", header, rows))
    return sec


def orderings(doc):
    """The paper's two orderings on this set's runs with wind: ``{"settling": (holds, BSTSMC s, BC s),
    "rms": (holds, wins, of)}``, each None when a run it needs stopped or is missing."""
    runs = _runs_by(doc)
    s_bc = (runs.get(("stabilization", "bc", True), {}).get("settling_time_s") or {})
    s_st = (runs.get(("stabilization", "bstsmc", True), {}).get("settling_time_s") or {})
    pos_bc = [s_bc.get(k) for k in "xyz"]
    pos_st = [s_st.get(k) for k in "xyz"]
    out = {"settling": None, "rms": None}
    if None not in pos_bc + pos_st and pos_bc and pos_st:
        out["settling"] = (max(pos_st) < max(pos_bc), max(pos_st), max(pos_bc))
    bc = runs.get(("tracking", "bc", True), {}).get("rms_e1") or {}
    st = runs.get(("tracking", "bstsmc", True), {}).get("rms_e1") or {}
    if bc and st:
        wins = sum(st[w][i] < bc[w][i] for w in bc for i in range(8))
        out["rms"] = (wins == 8 * len(bc), wins, 8 * len(bc))
    return out


def _claims_section(doc):
    runs = _runs_by(doc)
    sec = Section("The paper's claims, checked on our model")
    items = []
    found = orderings(doc)
    if found["settling"] is not None:
        ok, st_s, bc_s = found["settling"]
        items.append(f"BSTSMC position settles faster than BC: {'yes' if ok else 'NO'} "
                     f"({st_s:.3f} s against {bc_s:.3f} s; paper 1.7 s against 2.3 s).")
    else:
        items.append("BSTSMC position settles faster than BC: n/a (a stabilization run with wind did not settle "
                     "or stopped).")
    bc = runs.get(("tracking", "bc", True), {}).get("rms_e1") or {}
    st = runs.get(("tracking", "bstsmc", True), {}).get("rms_e1") or {}
    if found["rms"] is not None:
        ok, wins, of = found["rms"]
        items.append(f"BSTSMC RMS below BC in every component and window: {'yes' if ok else 'NO'} ({wins} of {of}).")
    else:
        items.append("BSTSMC RMS below BC in every component and window: n/a (a tracking run with wind stopped).")
    bcn = runs.get(("tracking", "bc", False), {}).get("rms_e1") or {}
    stn = runs.get(("tracking", "bstsmc", False), {}).get("rms_e1") or {}
    if bc and st and bcn and stn:
        w = "2.5-12.5"
        rise_bc = np.array(bc[w]) / np.array(bcn[w])
        rise_st = np.array(st[w]) / np.array(stn[w])
        items.append("Wind raises the RMS in 2.5-12.5 s by a factor (median over components) of "
                     f"{np.median(rise_bc):.2f} for BC and {np.median(rise_st):.2f} for BSTSMC.")
    bad = [r["id"] for r in doc["runs"] if r["status"] != "ok"]
    items.append("All runs completed." if not bad else f"Runs that failed: {', '.join(bad)}.")
    sec.paragraphs += items
    return sec


#: The conventions of docs/model.md every set shares.
CONVENTIONS = [
    "World frame z down, gravity +9.81 m/s^2 along z_W; Z-Y-X Euler angles R_WB = Rz(psi) Ry(theta) Rx(phi); "
    "generalized force of a body torque T(eta)^T tau_B (exact, not the identity of Eq. 3).",
    "Rotor i at L [cos g_i, sin g_i, 0], g_i = pi/4 + (i-1) pi/2; thrust along sin(a_i) t_i - cos(a_i) e_z; "
    "drag torque s_i K_d w_i^2 n_i, s = (+1, -1, +1, -1); the resulting A_c equals Eq. (5).",
    "Arm base F_0 at the body centre, x0 = -z_B, y0 = x_B, z0 = -y_B; planar two-link arm, centres of mass at mid-link; "
    "tool frame aligned with F_B at q1 + q2 = 5pi/4. L2 = 0.2 m (Table I's 'kg m^2' read as m).",
    "Dynamics from Pinocchio (prismatic x, y, z; revolute psi, theta, phi; two arm joints), M and V dxi + G in the paper's order.",
    "BC: F_QM = M (e1 + K1 e2 + K2 S + ddx1d) + h, K1 = 8, K2 = 2 (Eq. 38 with ddx1d). BSTSMC: F_QM = M (K1 e2 + ddx1d + "
    "rho1 S/||S||^(1/2) + rho2 z) + h, z_{k+1} = z_k + T_s S_k/||S_k||, K1 = 8, rho1 = 14.5, rho2 = 100.",
]

#: How each allocation method maps the wrench to the rotors, in the conventions' words.
_ALLOCATION_TEXT = {
    "pinv": "F_w = pinv(A_c) F_Q; w_i^2 = hypot(F_w[2i-1], F_w[2i]), alpha_i = atan2(F_w[2i-1], F_w[2i]) "
            "(Eqs. 34-36 mended)",
    "constrained": "the constrained allocation: the rotor speeds and tilts within their limits whose wrench is "
                   "closest, weighted, to the demanded one (a compiled quadratic program; docs/allocation.md), "
                   "in place of the paper's pseudo-inverse",
    "exact": "the exact constrained allocation (Clarabel), in place of the paper's pseudo-inverse",
}


def conventions(doc):
    """The conventions paragraph of a set: :data:`CONVENTIONS`, then what its own runs recorded (the
    allocation, the sampling and integrator, the wind, the actuators)."""
    out = list(CONVENTIONS)
    conds = [r.get("conditions") for r in doc["runs"] if r.get("conditions")]
    if not conds:
        return out
    methods = sorted({c["allocation"] for c in conds})
    out.append("Allocation: " + "; ".join(_ALLOCATION_TEXT.get(m, m) for m in methods) + ".")
    steps = sorted({(c["sample_time_s"], c["integrator"], c["substeps"]) for c in conds})
    out.append("Digital control with zero-order hold of (w, alpha, tau), the plant rebuilding its wrench from (w, alpha) "
               "between samples: " + "; ".join(f"T_s = {1e3 * ts:g} ms, {method.upper()} with {n} step(s) per sample"
                                               for ts, method, n in steps) + ".")
    winds = sorted({r["wind_description"] for r in doc["runs"] if r["wind"] and r.get("wind_description")})
    if winds:
        out.append("The runs with wind: " + "; ".join(winds) + ".")
    if doc.get("set", "paper") == "paper":
        out.append("Halving the plant's step changes the RMS table by far less than 1 % (tests/test_study.py "
                   "checks it on these runs).")
    if not all(c["ideal_actuators"] for c in conds):
        out.append("Actuators: limited and lagged as the set's files give them (the limits table below).")
    else:
        out.append("Actuators: ideal (no limits, no lags), as in the paper.")
    return out


def _saturation_section(doc, results, fig_dir):
    sec = Section("Actuator limits: when and how long they were active")
    sec.paragraphs.append("Seconds each command spent at or beyond its limit (rotor speeds, tilts, joint torques), "
                          "and, for the runs with wind, the timeline of the saturated actuators.")
    rows = []
    for r in doc["runs"]:
        sat = r.get("saturated_s")
        if sat:
            rows.append([r["id"], r["status"], " ".join(f"{v:.2f}" for v in sat["w"]),
                         " ".join(f"{v:.2f}" for v in sat["alpha"]), " ".join(f"{v:.2f}" for v in sat["tau"])])
    sec.tables.append(Table("Time at a limit [s], per actuator", ["run", "status", "w", "alpha", "tau"], rows))
    runs = {k: v for k, v in results.items() if k.endswith("-wind") and v.samples > 1}
    if runs:
        figures.saturation_figure(runs, fig_dir / "saturation-timeline.png")
        sec.figures.append(("saturation-timeline.png", "Saturation timeline of the runs with wind, a panel per run and "
                                                       "a row per actuator: dark where its command was at a limit "
                                                       "(a long dark bar: a command the hardware cannot follow)"))
    return sec


#: The paper's six state and input figures of a scenario, in its order: (file suffix, caption, what it draws).
_STATE_AND_INPUT = (("position", "position", ("state", "position")), ("orientation", "orientation", ("state", "orientation")),
                    ("joints", "joint angles", ("state", "joints")), ("rotor-speed", "rotor speeds", ("input", "w", "rad/s", 1.0)),
                    ("tilt", "tilt angles", ("input", "alpha", "deg", 180 / np.pi)),
                    ("torque", "joint torques", ("input", "tau", "N m", 1.0)))
#: What to look at in each of them (the caption's second sentence).
_LOOK = {"state": "one panel per coordinate, a line per controller, the reference dashed: compare how soon "
                  "each line reaches the dashed one and how far it strays while the wind blows",
         "input": "one panel per actuator, a line per controller: look for a step at the start, spikes where the "
                  "reference turns, and a band of fast oscillation (the sampled law's limit cycle; its size is in "
                  "the inputs section)"}


def _state_and_input_figures(scenario, first, runs, wind, tail):
    """The figure items (file, caption, draw) of :data:`_STATE_AND_INPUT` for ``scenario``, numbered from
    the paper's figure ``first`` (Figs. 2-7 for the stabilization, 9-14 for the tracking)."""
    items = []
    for i, (suffix, what, how) in enumerate(_STATE_AND_INPUT):
        title = f"{scenario.capitalize()}: {what} ({wind})"
        if how[0] == "state":
            def draw(p, part=how[1], title=title):
                return figures.state_figure(runs, part, title, p)
        else:
            def draw(p, signal=how[1], unit=how[2], scale=how[3], title=title):
                return figures.input_figure(runs, signal, unit, title, p, scale=scale)
        items.append((f"fig{first + i:02d}-{scenario}-{suffix}.png",
                      f"Fig. {first + i}: {what} against time ({_LOOK[how[0]]})" + tail, draw))
    return items


def _sections(doc, results, fig_dir, jobs=1, contact_series=None):
    conv = Section("Conventions and integrator", paragraphs=conventions(doc))
    runs = Section("Runs")
    runs.tables.append(Table("Runs, status and cost", ["run", "status", "samples", "wall [s]", "real-time factor"],
                             [[r["id"], r["status"], str(r["samples"]), _fmt(r.get("wall_s"), 3),
                               _fmt(r.get("real_time_factor"), 3)] for r in doc["runs"]]))
    series = doc.get("series") or {}
    runs.paragraphs.append(
        "Every signal of every run (the study's, the decoupling and the contact runs"
        + ("; the lag sweep's runs keep their measures only" if doc.get("lag_sweep") else "")
        + f") is in runs/<run>.parquet ({series.get('precision', 'float64')}, a column "
        "per signal component: pandas, polars, DuckDB and MATLAB read it as it is; tiltquad.sim.load_result "
        "gives the arrays back, and `tiltquad export-mat` writes them for MATLAB)"
        + ("; runs/<run>.csv holds the same, one column per component" if series.get("csv") else
           " (CSV copies with `tiltquad reproduce --csv`)") + ". results.json holds the measures, computed in float64.")
    from .. import scenarios
    from ..core.progress import bar
    from ..model.robot import Robot
    from .contact import contact_section
    from .decoupling import decoupling_section
    from .supertwisting import implicit_section, lag_sweep_section, variants_section

    w_max = scenarios.load("realistic-stabilization").robot.actuators.w_max
    builders = [("claims", lambda: _claims_section(doc)),
                ("findings", lambda: partial_claims_section(doc, results, Robot().hover_rotor_speed, w_max,
                                                            orderings(doc)))]
    if doc.get("set") == "realistic":
        builders += [("controllers", lambda: variants_section(doc)), ("lag sweep", lambda: lag_sweep_section(doc))]
    builders += [("stabilization figures", lambda: _stabilization_section(doc, results, fig_dir)),
                 ("tracking figures and animations", lambda: _tracking_section(doc, results, fig_dir, jobs)),
                 ("implicit law", lambda: implicit_section(doc)), ("decoupling", lambda: decoupling_section(doc)),
                 ("contact figures", lambda: contact_section(doc, contact_series, fig_dir)),
                 ("inputs", lambda: _inputs_section(doc))]
    if any(any(any(v) for v in (r.get("saturated_s") or {}).values()) for r in doc["runs"]) or doc.get("set") == "realistic":
        builders.append(("saturation figure", lambda: _saturation_section(doc, results, fig_dir)))

    out = []
    shown = bar(len(builders), "report", unit="section")
    try:
        for name, build in builders:
            shown.set_postfix_str(name, refresh=True)
            out.append(build())
            shown.update(1)
    finally:
        shown.close()
    return [sec for sec in out if sec is not None] + [conv, runs]


def write_report(out_dir, doc, results, jobs=1, contact_series=None):
    """Draw the figures into ``out_dir/figures`` and write ``report.md`` and ``report.html``.

    Parameters
    ----------
    out_dir : path
    doc : dict
        The ``results.json`` document.
    results : dict of str to SimResult
        The runs by id (for the figures).
    jobs : int
        Processes drawing the animations' frames.
    contact_series : dict, optional
        The contact runs' decimated series by id (:func:`tiltquad.studies.study.contact`), for their figures.
    """
    out = Path(out_dir)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    sections = _sections(doc, results, fig_dir, jobs, contact_series)
    title = ("tiltquad: the BSTSMC paper's simulation study, re-done" if doc.get("set", "paper") == "paper" else
             f"tiltquad: the paper's study, {doc['set']} set (limits, lags, Dryden wind, payload; "
             + ", ".join(label(c) for c in doc.get("controllers", [])) + ")")
    (out / "report.md").write_text(markdown(title, sections))
    (out / "report.html").write_text(html_page(title, sections))
    return out / "report.html"
