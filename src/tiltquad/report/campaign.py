"""The report of a campaign folder: distributions, success rates, gain-sweep heat maps, worst runs.

Reads ``runs.parquet`` (and ``campaign.json``, ``source.json``) only.
"""

import html
import json
from pathlib import Path

import numpy as np

from ..core.errors import UserError
from ..core.variants import colour
from ..core.variants import label as controller_label
from .figures import _plt


def _load(out):
    try:
        import pyarrow.parquet as pq
    except ImportError:  # a core dependency: only a broken install lacks it
        raise UserError("campaign-report: pyarrow is missing: reinstall tiltquad") from None
    path = out / "runs.parquet"
    if not path.exists():
        raise UserError(f"campaign-report: {out} has no runs.parquet (run 'tiltquad campaign FILE --out {out}' first)")
    try:
        rows = pq.read_table(path).to_pylist()
    except Exception as exc:  # pyarrow's errors have no common base: any failure to read is the file's
        raise UserError(f"campaign-report: {path} is not a campaign table ({type(exc).__name__}: {exc})") from None
    missing = {"run_id", "status"} - set(rows[0]) if rows else set()
    if missing:  # another table of that name (a benchmark's has other columns): said, not a KeyError
        raise UserError(f"campaign-report: {path} is not a campaign table (no {', '.join(sorted(missing))} column)")
    return rows


def _position_settling(row):
    """The position's settling time (s): the largest of x, y, z's; a coordinate that starts on its
    reference (``settling_na``) counts as settled from the start; inf if one never settled."""
    vals = [0.0 if row.get(f"settling_na:{c}") else row.get(f"settling_s:{c}") for c in "xyz"]
    return max(vals) if all(v is not None for v in vals) else np.inf


def _groups(rows):
    key = "param:controller.kind"
    if any(key in r for r in rows):
        out = {}
        for r in rows:
            out.setdefault(r.get(key), []).append(r)
        return out
    return {None: rows}


#: Units of the fields campaigns vary, by the field's last name (an index such as '.0' skipped).
UNITS = {"mass": "kg", "amplitude": "N", "force": "N", "kf": "N s^2", "kd": "N m s^2", "t_attach": "s",
         "duration": "s", "sample_time": "s", "t_on": "s", "t_off": "s", "start": "s", "length": "s",
         "arm_length": "m", "length_m": "m", "radius": "m", "z0": "m", "climb_rate": "m/s", "angular_rate": "rad/s",
         "k1": "1/s", "k2": "1/s", "rho1": "(m/s)^(1/2)/s", "rho2": "1/s^2", "w_max": "rad/s", "w_min": "rad/s",
         "alpha_max": "rad", "alpha_min": "rad", "tilt_rate_max": "rad/s", "motor_time_constant": "s",
         "servo_time_constant": "s", "mean": "m/s", "altitude": "m", "drag_area": "m^2", "inertia": "kg m^2",
         "delay": "samples", "xi": "m or rad", "dxi": "m/s or rad/s"}


def field_label(param):
    """``param:robot.body.mass`` -> ``robot.body.mass [kg]`` (the unit from :data:`UNITS`)."""
    field = param[len("param:"):] if param.startswith("param:") else param
    names = [p for p in field.split(".") if not p.isdigit()]
    unit = UNITS.get(names[-1]) if names else None
    return f"{field} [{unit}]" if unit else f"{field} [as in the scenario file]"


def _not_settled(group):
    return sum(1 for r in group if r["status"] == "ok" and not np.isfinite(_position_settling(r)))


def _numeric_params(rows):
    names = sorted({k for r in rows for k in r if k.startswith("param:")})
    return [n for n in names if all(isinstance(r.get(n), (int, float)) for r in rows) and
            len({r.get(n) for r in rows}) > 1]


def _hist(rows, value, label, path, log=False, count_unsettled=False):
    """A histogram per controller of ``value`` over the completed runs; with ``count_unsettled`` each
    legend entry says how many completed runs never settled (they have no value to draw)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for ctrl, group in _groups(rows).items():
        vals = np.array([value(r) for r in group if r["status"] == "ok"], dtype=float)
        vals = vals[np.isfinite(vals)]
        name = controller_label(ctrl) if ctrl else "runs"
        if count_unsettled:
            name += f" ({_not_settled(group)} of {len(group)} not settled, {len(group) - sum(r['status'] == 'ok' for r in group)} failed)"
        if vals.size:
            lo, hi = vals.min(), vals.max()
            bins = np.logspace(np.log10(max(lo, 1e-300)), np.log10(max(hi, lo * 1.01, 1e-299)), 30) if log else 30
            ax.hist(vals, bins=bins, alpha=0.6, color=colour(ctrl), label=name)
        else:  # nothing to draw: the legend still names the controller and why
            ax.plot([], [], color=colour(ctrl), label=name + ": none to draw")
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(label)
    ax.set_ylabel("runs")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _success(rows, param, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    vals = np.array([r[param] for r in rows], dtype=float)
    edges = np.linspace(vals.min(), vals.max(), 9)
    for ctrl, group in _groups(rows).items():
        x = np.array([r[param] for r in group], dtype=float)
        ok = np.array([r["status"] == "ok" and np.isfinite(_position_settling(r)) for r in group])
        idx = np.clip(np.digitize(x, edges) - 1, 0, len(edges) - 2)
        rate = [ok[idx == b].mean() if np.any(idx == b) else np.nan for b in range(len(edges) - 1)]
        ax.plot(0.5 * (edges[1:] + edges[:-1]), rate, "o-", color=colour(ctrl), label=controller_label(ctrl) if ctrl else "runs")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(field_label(param))
    ax.set_ylabel("share of runs completed\nand settled (0-1)")  # two lines: one was cut at the figure's top
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _heatmap(rows, px, py, path):
    plt = _plt()
    xs = sorted({r[px] for r in rows})
    ys = sorted({r[py] for r in rows})
    grid = np.full((len(ys), len(xs)), np.nan)
    for j, yv in enumerate(ys):
        for i, xv in enumerate(xs):
            vals = [_position_settling(r) for r in rows if r[px] == xv and r[py] == yv and r["status"] == "ok"]
            vals = [v for v in vals if np.isfinite(v)]
            if vals:
                grid[j, i] = np.mean(vals)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys])
    ax.set_xlabel(field_label(px))
    ax.set_ylabel(field_label(py))
    fig.colorbar(im, label="mean position settling time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _unsettled_notes(rows):
    """A sentence for each controller with completed runs that never settled, most or all of them: how
    many, and how far from the reference they ended (a column of 'not settled' says why)."""
    notes = []
    for ctrl, group in _groups(rows).items():
        ok = [r for r in group if r["status"] == "ok"]
        never = [r for r in ok if not np.isfinite(_position_settling(r))]
        if not ok or 2 * len(never) < len(ok):
            continue
        final = np.array([r.get("final_abs_error_max", np.nan) for r in never], dtype=float)
        final = final[np.isfinite(final)]
        name = controller_label(ctrl) if ctrl else "The runs"
        spread = (f": at the end their largest |e1| is {final.min():.3g} to {final.max():.3g} m or rad (median "
                  f"{np.median(final):.3g})" if final.size else "")
        notes.append(f"{name}: {len(never)} of its {len(ok)} completed runs never settled, that is, their position "
                     f"error did not stay within 2 % of its initial value to the end{spread}. They completed (no "
                     "divergence, no crash), but did not hold the set-point that tightly; the worst runs below re-run "
                     "alone with their full series.")
    return notes


def write_campaign_report(out):
    """Write ``campaign-report.html`` and ``campaign-report.md`` (with figures) into the campaign folder ``out``."""
    out = Path(out)
    rows = _load(out)
    if not rows:
        raise UserError(f"campaign-report: {out}/runs.parquet holds no runs")
    ident = json.loads((out / "campaign.json").read_text()) if (out / "campaign.json").exists() else {}
    source = json.loads((out / "source.json").read_text())["campaign"] if (out / "source.json").exists() else "CAMPAIGN.toml"
    fig_dir = out / "campaign-figures"
    from ..core.folders import check_places

    check_places(out, ("campaign-report.html", "campaign-report.md"), ("campaign-figures",), "report",
                 "campaign-report")
    fig_dir.mkdir(exist_ok=True)
    figs = []
    _hist(rows, _position_settling, "position settling time [s] (2 % band, max of x, y, z)", fig_dir / "settling.png",
          count_unsettled=True)
    figs.append(("settling.png", "Position settling time per controller, over the runs that settled (the legend counts "
                                 "those that did not)"))
    if any(r.get("tool_position_rms_m") is not None for r in rows):
        _hist(rows, lambda r: 1e3 * r.get("tool_position_rms_m", np.nan), "RMS of the tool's position error [mm]",
              fig_dir / "tool.png", log=True)
        figs.append(("tool.png", "RMS of the tool's position error per run (task space; the worst runs are ranked by it)"))
    rms_cols = sorted({k for r in rows for k in r if k.startswith("rms:")})
    if rms_cols:
        _hist(rows, lambda r: max((r.get(c) or 0.0) for c in rms_cols), "max RMS of e1 over windows and components [m, rad]",
              fig_dir / "rms.png", log=True)
        figs.append(("rms.png", "Largest RMS error per run"))
    _hist(rows, lambda r: r.get("final_abs_error_max", np.nan), "max |e1| at the end [m, rad]", fig_dir / "final.png", log=True)
    figs.append(("final.png", "Final error per run"))
    numeric = _numeric_params(rows)
    for p in numeric:
        name = f"success-{p[len('param:'):].replace('.', '_')}.png"
        _success(rows, p, fig_dir / name)
        figs.append((name, f"Share of runs completed and settled against {field_label(p)} (8 bins)"))
    grid = [p for p in numeric if len({r[p] for r in rows}) <= 12]
    if len(grid) >= 2:
        _heatmap(rows, grid[0], grid[1], fig_dir / "heatmap.png")
        figs.append(("heatmap.png", f"Mean settling time over {field_label(grid[0])} and {field_label(grid[1])}"))

    measure = "tool_position_rms_m"
    def badness(r):  # failed runs first, then the largest RMS of the tool's position error, then the final error
        if r["status"] != "ok":
            return (1, 0.0, 0.0)
        return (0, r.get(measure) if r.get(measure) is not None else np.inf, r.get("final_abs_error_max", 0.0))

    worst = sorted(rows, key=badness, reverse=True)[:10]
    summary = []
    for ctrl, group in _groups(rows).items():
        ok = [r for r in group if r["status"] == "ok"]
        st = np.array([_position_settling(r) for r in ok])
        st = st[np.isfinite(st)]
        tool = np.array([r[measure] for r in ok if r.get(measure) is not None])
        summary.append([controller_label(ctrl) if ctrl else "all", str(len(group)), str(len(group) - len(ok)),
                        str(_not_settled(group)), f"{np.median(st):.3f}" if st.size else "n/a",
                        f"{np.percentile(st, 95):.3f}" if st.size else "n/a",
                        f"{1e3 * np.median(tool):.3g}" if tool.size else "n/a"])
    notes = _unsettled_notes(rows)
    summary_head = ("controller", "runs", "failed", "completed, not settled", "median settling [s]",
                    "95th percentile [s]", "median tool position RMS [mm]")
    worst_head = ("run", "status", "tool position RMS [mm]", "settling [s]", "final max |e1| [m, rad]", "re-run it alone")
    name = ident.get("name", out.name)
    ranking = ("Worst runs: the failed ones first, then by the RMS of the tool's position error over the run "
               "(largest first), ties by the final error.")
    sweep = ("The varied fields with at most 12 distinct values form a grid: with two of them, a heat map of the mean "
             "settling time. Random draws get the share of runs that completed and settled in 8 bins of each field.")
    md = [f"# Campaign {name}", "", ident.get("description", ""), "", sweep, "",
          "| " + " | ".join(summary_head) + " |", "|" + "---|" * len(summary_head)]
    md += ["| " + " | ".join(row) + " |" for row in summary]
    md += [""] + notes
    md += ["", "## Worst runs", "", ranking, "", "| " + " | ".join(worst_head) + " |", "|" + "---|" * len(worst_head)]
    worst_rows = []
    for r in worst:
        cmd = f"tiltquad campaign {source} --run-id {r['run_id']} --out {out}/rerun"
        tool = r.get(measure)
        worst_rows.append([str(r["run_id"]), r["status"], f"{1e3 * tool:.3g}" if tool is not None else "n/a",
                           f"{_position_settling(r):.3f}" if np.isfinite(_position_settling(r)) else "not settled",
                           f"{r.get('final_abs_error_max', float('nan')):.3g}", cmd])
        md.append("| " + " | ".join(worst_rows[-1][:-1]) + f" | `{cmd}` |")
    md += [""] + [f"![{c}](campaign-figures/{f})\n\n*{c}*\n" for f, c in figs]
    (out / "campaign-report.md").write_text("\n".join(md))
    e = html.escape
    page = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Campaign {e(name)}</title>",
            "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #bbb;padding:3px 6px}td{white-space:nowrap}code{font-size:0.85em}</style></head><body>",
            f"<h1>Campaign {e(name)}</h1><p>{e(ident.get('description', ''))}</p><p>{e(sweep)}</p><table><tr>"
            + "".join(f"<th>{e(h)}</th>" for h in summary_head)
            + "</tr>" + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in summary) + "</table>"
            + "".join(f"<p>{e(n)}</p>" for n in notes),
            f"<h2>Worst runs</h2><p>{e(ranking)}</p><table><tr>" + "".join(f"<th>{e(h)}</th>" for h in worst_head) + "</tr>"]
    page += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row[:-1]) + f"<td><code>{e(row[-1])}</code></td></tr>" for row in worst_rows]
    page.append("</table>")
    page += [f"<figure><img src=\"campaign-figures/{e(f)}\" alt=\"{e(c)}\"><figcaption>{e(c)}</figcaption></figure>" for f, c in figs]
    page.append("</body></html>")
    (out / "campaign-report.html").write_text("\n".join(page))
    return out / "campaign-report.html"
