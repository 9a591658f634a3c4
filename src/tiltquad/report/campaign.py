"""The report of a campaign folder: distributions, success rates, gain-sweep heat maps, worst runs.

Reads ``runs.parquet`` (and ``campaign.json``, ``source.json``) only.
"""

import html
import json
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..variants import colour
from ..variants import label as controller_label
from .figures import _plt


def _load(out):
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise UserError("campaign-report: install the 'campaign' extra (pyarrow)") from None
    path = out / "runs.parquet"
    if not path.exists():
        raise UserError(f"campaign-report: {out} has no runs.parquet (run 'tiltquad campaign FILE --out {out}' first)")
    try:
        return pq.read_table(path).to_pylist()
    except Exception as exc:  # pyarrow's errors have no common base: any failure to read is the file's
        raise UserError(f"campaign-report: {path} is not a campaign table ({type(exc).__name__}: {exc})") from None


def _position_settling(row):
    vals = [row.get(f"settling_s:{c}") for c in "xyz"]
    return max(vals) if all(v is not None for v in vals) else np.inf


def _groups(rows):
    key = "param:controller.kind"
    if any(key in r for r in rows):
        out = {}
        for r in rows:
            out.setdefault(r.get(key), []).append(r)
        return out
    return {None: rows}


def _numeric_params(rows):
    names = sorted({k for r in rows for k in r if k.startswith("param:")})
    return [n for n in names if all(isinstance(r.get(n), (int, float)) for r in rows) and
            len({r.get(n) for r in rows}) > 1]


def _hist(rows, value, label, path, log=False):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for ctrl, group in _groups(rows).items():
        vals = np.array([value(r) for r in group if r["status"] == "ok"], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            bins = np.logspace(np.log10(vals.min() + 1e-300), np.log10(vals.max() + 1e-300), 30) if log else 30
            ax.hist(vals, bins=bins, alpha=0.6, color=colour(ctrl), label=controller_label(ctrl) if ctrl else "runs")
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
    ax.set_xlabel(param[len("param:"):])
    ax.set_ylabel("share completed and settled")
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
    ax.set_xlabel(px[len("param:"):])
    ax.set_ylabel(py[len("param:"):])
    fig.colorbar(im, label="mean position settling time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_campaign_report(out):
    """Write ``campaign-report.html`` and ``campaign-report.md`` (with figures) into the campaign folder ``out``."""
    out = Path(out)
    rows = _load(out)
    if not rows:
        raise UserError(f"campaign-report: {out}/runs.parquet holds no runs")
    ident = json.loads((out / "campaign.json").read_text()) if (out / "campaign.json").exists() else {}
    source = json.loads((out / "source.json").read_text())["campaign"] if (out / "source.json").exists() else "CAMPAIGN.toml"
    fig_dir = out / "campaign-figures"
    fig_dir.mkdir(exist_ok=True)
    figs = []
    _hist(rows, _position_settling, "position settling time [s] (2 % band, max of x, y, z)", fig_dir / "settling.png")
    figs.append(("settling.png", "Position settling time per controller"))
    rms_cols = sorted({k for r in rows for k in r if k.startswith("rms:")})
    if rms_cols:
        _hist(rows, lambda r: max((r.get(c) or 0.0) for c in rms_cols), "max RMS of e1 over windows and components",
              fig_dir / "rms.png", log=True)
        figs.append(("rms.png", "Largest RMS error per run"))
    _hist(rows, lambda r: r.get("final_abs_error_max", np.nan), "max |e1| at the end [m, rad]", fig_dir / "final.png", log=True)
    figs.append(("final.png", "Final error per run"))
    numeric = _numeric_params(rows)
    for p in numeric:
        name = f"success-{p[len('param:'):].replace('.', '_')}.png"
        _success(rows, p, fig_dir / name)
        figs.append((name, f"Share of runs completed and settled against {p[len('param:'):]}"))
    grid = [p for p in numeric if len({r[p] for r in rows}) <= 12]
    if len(grid) >= 2:
        _heatmap(rows, grid[0], grid[1], fig_dir / "heatmap.png")
        figs.append(("heatmap.png", f"Mean settling time over {grid[0][6:]} and {grid[1][6:]}"))

    def badness(r):
        if r["status"] != "ok":
            return (2, 0.0)
        s = _position_settling(r)
        return (1, float("inf")) if not np.isfinite(s) else (0, r.get("final_abs_error_max", 0.0) + s)

    worst = sorted(rows, key=badness, reverse=True)[:10]
    summary = []
    for ctrl, group in _groups(rows).items():
        ok = [r for r in group if r["status"] == "ok"]
        st = np.array([_position_settling(r) for r in ok])
        st = st[np.isfinite(st)]
        summary.append([controller_label(ctrl) if ctrl else "all", str(len(group)), str(len(group) - len(ok)),
                        f"{np.median(st):.3f}" if st.size else "n/a", f"{np.percentile(st, 95):.3f}" if st.size else "n/a"])
    name = ident.get("name", out.name)
    md = [f"# Campaign {name}", "", ident.get("description", ""), "",
          "| controller | runs | failed | median settling [s] | 95th percentile [s] |", "|---|---|---|---|---|"]
    md += ["| " + " | ".join(row) + " |" for row in summary]
    md += ["", "## Worst runs", "", "| run | status | settling [s] | final max abs e1 | re-run it alone |", "|---|---|---|---|---|"]
    worst_rows = []
    for r in worst:
        cmd = f"tiltquad campaign {source} --run-id {r['run_id']} --out {out}/rerun"
        worst_rows.append([str(r["run_id"]), r["status"], f"{_position_settling(r):.3f}",
                           f"{r.get('final_abs_error_max', float('nan')):.3g}", cmd])
        md.append("| " + " | ".join(worst_rows[-1][:-1]) + f" | `{cmd}` |")
    md += [""] + [f"![{c}](campaign-figures/{f})\n\n*{c}*\n" for f, c in figs]
    (out / "campaign-report.md").write_text("\n".join(md))
    e = html.escape
    page = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>Campaign {e(name)}</title>",
            "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto}table{border-collapse:collapse}"
            "td,th{border:1px solid #bbb;padding:3px 6px}code{font-size:0.85em}</style></head><body>",
            f"<h1>Campaign {e(name)}</h1><p>{e(ident.get('description', ''))}</p><table><tr>"
            + "".join(f"<th>{h}</th>" for h in ("controller", "runs", "failed", "median settling [s]", "95th percentile [s]"))
            + "</tr>" + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in summary) + "</table>",
            "<h2>Worst runs</h2><table><tr>" + "".join(f"<th>{h}</th>" for h in ("run", "status", "settling [s]", "final max abs e1", "re-run it alone")) + "</tr>"]
    page += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row[:-1]) + f"<td><code>{e(row[-1])}</code></td></tr>" for row in worst_rows]
    page.append("</table>")
    page += [f"<figure><img src=\"campaign-figures/{e(f)}\" alt=\"{e(c)}\"><figcaption>{e(c)}</figcaption></figure>" for f, c in figs]
    page.append("</body></html>")
    (out / "campaign-report.html").write_text("\n".join(page))
    return out / "campaign-report.html"
