"""Report sections on the super-twisting controller's variants: discretization, anti-windup, actuator lag."""

import numpy as np

from ..core.variants import label
from .tables import Section, Table
from .tables import fmt as _fmt


def _runs(doc):
    return {(r["scenario"], r["controller"], r["wind"]): r for r in doc["runs"]}


def _status(r):
    if not r:
        return "n/a"
    if r["status"] == "ok":
        return "ok"
    kind = r["status"].split(":")[0]
    return f"{kind} at {r['samples'] * 1e-3:.2f} s"


def _max(values):
    values = [v for v in values if v is not None and np.isfinite(v)]
    return max(values) if values else None


def _jitter_pct(r):
    lc = r.get("limit_cycle") if r else None
    worst = _max(lc["w_jitter_rms_over_hover"]) if lc else None
    return None if worst is None else 100 * worst


def _input(r, name, key):
    m = ((r or {}).get("inputs") or {}).get(name)
    return None if not m else _max(m[key])


def implicit_section(doc):
    """The paper's law beside the implicit one on the paper's own scenarios."""
    runs = _runs(doc)
    if "bstsmc-implicit" not in doc.get("variants", []):
        return None
    sec = Section("The implicit discretization of the super-twisting law, on the paper's scenarios")
    starts = sorted({(r.get("limit_cycle") or {}).get("from_s") for (_, name, _), r in runs.items()
                     if name in ("bstsmc", "bstsmc-implicit")} - {None})
    window = ", ".join(f"{t:g}" for t in starts)
    sec.paragraphs.append(
        "The paper samples its super-twisting law with explicit Euler; at 1 kHz that keeps a limit cycle "
        "around S = 0. The implicit discretization (per channel of S, predicted with the disturbance estimate "
        "its integral holds; docs/supertwisting.md) reaches S = 0 exactly without disturbance and keeps "
        "|S| within L T^2 under a disturbance of slope L. Same gains (K1 = 8, rho1 = 14.5, rho2 = 100), same runs. "
        f"Jitter: RMS sample-to-sample change of the rotor speeds over each run's steady window (from {window} s "
        "to the end: the last 10 s, from no earlier than 1 s after a switch of the wind), largest rotor, in % of the "
        "hover speed; TV: total variation per second of the rotor speeds (largest rotor); > 50 Hz: share of the "
        "rotor speeds' power above 50 Hz (largest rotor).")
    header = ["scenario", "law", "status", "position settling [s]", "RMS 2.5-12.5 (max)", "RMS 12.5-22.5 (max)",
              "jitter w [% hover]", "TV w [rad/s per s]", "> 50 Hz"]
    rows = []
    for scen in ("stabilization", "tracking"):
        for wind in (True, False):
            for name in ("bstsmc", "bstsmc-implicit"):
                r = runs.get((scen, name, wind), {})
                st = r.get("settling_time_s") or {}
                pos = [st.get(k) for k in "xyz"]
                rms = r.get("rms_e1") or {}
                rows.append([f"{scen}, {'wind' if wind else 'no wind'}", label(name), _status(r),
                             _fmt(max(pos)) if st and None not in pos else "n/a",
                             _fmt(max(rms["2.5-12.5"])) if "2.5-12.5" in rms else "-",
                             _fmt(max(rms["12.5-22.5"])) if "12.5-22.5" in rms else "-",
                             _fmt(_jitter_pct(r), 3), _fmt(_input(r, "w", "tv_per_s"), 3),
                             _fmt(_input(r, "w", "hf_share"), 2)])
    sec.tables.append(Table("The paper's law and the implicit one", header, rows))
    ratio_rows = []
    for wind in (True, False):
        a = (runs.get(("tracking", "bstsmc", wind), {}).get("rms_e1") or {})
        b = (runs.get(("tracking", "bstsmc-implicit", wind), {}).get("rms_e1") or {})
        if a and b:
            ratio_rows.append([("with wind" if wind else "no wind")]
                              + [_fmt(max(y / x for x, y in zip(a[w], b[w])), 3) for w in a])
    if ratio_rows:
        sec.tables.append(Table("Table III, implicit / explicit: the worst ratio over the 8 components",
                                ["tracking"] + list(a), ratio_rows))
    return sec


def variants_section(doc):
    """The realistic set's controllers side by side: survival, the payload, the limits, the limit cycle."""
    runs = _runs(doc)
    ctrls = doc.get("controllers", [])
    sec = Section("Flying with real actuators: survival, the payload pick-up, time at the limits")
    sec.paragraphs.append(
        "Each controller on the realistic scenarios (actuator limits and lags, Dryden turbulence, a payload "
        "picked up at the tool, unknown to the controller). Status: how the run ended (a crash, a divergence "
        "or the Euler singularity stops it). After pick-up: seconds from the pick-up until the position error "
        "stays within 2 cm (n/a: it never does). At limits: the longest time any rotor-speed, tilt or joint-torque "
        "command spent at a limit. Short: share of samples whose achieved generalized force missed the demand "
        "by more than 1 %. The conditioned BSTSMC keeps the paper's explicit law and gains and conditions its "
        "integral with the force the actuators achieved (docs/supertwisting.md).")
    header = ["scenario", "controller", "status", "after pick-up [s]", "at limits w / alpha / tau [s]", "short",
              "RMS max [m, rad]", "jitter w [% hover]"]
    rows = []
    for scen in ("stabilization", "tracking"):
        for wind in (True, False):
            for name in ctrls:
                r = runs.get((scen, name, wind), {})
                sat = r.get("saturated_s") or {}
                limits = " / ".join(_fmt(_max(sat.get(k, [])), 3) for k in ("w", "alpha", "tau")) if sat else "n/a"
                rms = r.get("rms_e1") or {}
                rms_txt = " / ".join(_fmt(max(v), 3) for v in rms.values()) if rms else "-"
                short = (r.get("shortfall") or {}).get("fraction")
                rows.append([f"{scen}, {'wind' if wind else 'no wind'}", label(name), _status(r),
                             _fmt(r.get("settling_after_payload_s")) if r.get("payload_band_m") else "-", limits,
                             f"{100 * short:.1f} %" if short is not None else "n/a", rms_txt, _fmt(_jitter_pct(r), 3)])
    sec.tables.append(Table("The realistic runs, controller by controller (RMS: 2.5-12.5 / 12.5-22.5 s, tracking)",
                            header, rows))
    survived = {name: sum(runs.get((s, name, w), {}).get("status") == "ok" for s in ("stabilization", "tracking")
                          for w in (True, False)) for name in ctrls}
    sec.paragraphs.append("Runs completed (of 4): " + ", ".join(f"{label(n)} {k}" for n, k in survived.items()) + ".")
    return sec


def lag_sweep_section(doc):
    """The lag sweep: where each discretization of the super-twisting law stops paying."""
    sweep = doc.get("lag_sweep")
    if not sweep:
        return None
    sec = Section("Actuator lag: where the implicit super-twisting law stops paying")
    sec.paragraphs.append(
        "The realistic stabilization (Dryden wind, no payload) with equal motor and servo time constants from "
        "0 to 30 ms, flown by the paper's explicit law and by the implicit one: first without any actuator "
        "limit (the pseudo-inverse allocation, no anti-windup), then with the realistic limits (the constrained "
        "allocation, both laws conditioned; no tilt-rate limit at 0 ms, where there is no servo lag). Jitter: "
        "RMS sample-to-sample change of the rotor speeds after 15 s, largest rotor [rad/s].")
    by = {(r["tau_s"], r["limits"], r["discretization"]): r for r in sweep["rows"]}
    header = ["lag [ms]", "explicit", "implicit", "explicit, limits, conditioned", "implicit, limits, conditioned"]
    rows = []

    def cell(r):
        if r is None:
            return "n/a"
        if r["status"] != "ok":
            return f"{r['status']} at {r['t_end_s']:.1f} s"
        return f"ok, jitter {r['w_jitter_rms']:.3g}"

    for tau in sweep["lags_s"]:
        rows.append([f"{1e3 * tau:g}"] + [cell(by.get((tau, lim, disc))) for lim in (False, True)
                                          for disc in ("explicit", "implicit")])
    sec.tables.append(Table("Survival and rotor-speed jitter against the actuator lag", header, rows))
    sec.paragraphs.append(_lag_finding(by, sweep["lags_s"]))
    return sec


def _lag_finding(by, lags):
    """One paragraph, from the numbers: where the implicit law beats the explicit one, and which flies the set."""
    better, worse, lost = [], [], []
    for tau in lags:
        e, i = by.get((tau, False, "explicit")), by.get((tau, False, "implicit"))
        if not (e and i):
            continue
        if i["status"] != "ok":
            lost.append(tau)
        elif e["status"] == "ok":
            (better if i["w_jitter_rms"] < e["w_jitter_rms"] else worse).append((tau, i["w_jitter_rms"] / e["w_jitter_rms"]))
    parts = []
    if better:
        parts.append("Without limits the implicit law has the lower rotor-speed jitter at "
                     + ", ".join(f"{1e3 * t:g} ms ({r:.2g}x the explicit law's)" for t, r in better))
    if worse:
        parts.append("a higher one at " + ", ".join(f"{1e3 * t:g} ms ({r:.2g}x)" for t, r in worse))
    if lost:
        parts.append("and it does not survive " + ", ".join(f"{1e3 * t:g} ms" for t in lost))
    cond = [(tau, by.get((tau, True, d))) for tau in lags for d in ("explicit", "implicit")]
    ok_e = [t for t, r in cond if r and r["discretization"] == "explicit" and r["status"] == "ok"]
    ok_i = [t for t, r in cond if r and r["discretization"] == "implicit" and r["status"] == "ok"]
    text = "; ".join(parts) + "." if parts else ""
    text += (f" With the limits, the conditioned explicit law completes {len(ok_e)} of {len(lags)} lags and the "
             f"conditioned implicit law {len(ok_i)}.")
    text += (" Inside its band the implicit law acts like dead-beat control (its gain there is about 2/T), which "
             "an actuator lag of even a few samples turns into oscillation; the explicit law's limit cycle is "
             "small by comparison. This is why the realistic set's conditioned BSTSMC keeps the paper's explicit "
             "discretization and gains.")
    return text
