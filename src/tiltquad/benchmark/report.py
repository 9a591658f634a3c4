"""``benchmark.md`` and ``benchmark.html``: the ranked table, success against tier, score distributions, worst runs.

Every sentence is computed from the summary and the rows it is given (``summary.json``,
``runs.parquet``): nothing here is written by hand about any controller.
"""

from pathlib import Path

import numpy as np

from ..report.render import html_page, markdown
from ..report.figures import _plt
from ..report.tables import Section, Table
from .judging import Outcome

FIGURES = "benchmark-figures"


def _pct(x):
    return "n/a" if x is None else f"{100 * x:.0f} %"


def _num(x):
    return "n/a" if x is None else f"{x:.3g}"


def cell_text(cell):
    """A cell of the ranked table: ``success (median score; 95th percentile)``."""
    if not cell["runs"]:
        return "not run"
    if not cell.get("scored"):
        return f"{_pct(cell['success_rate'])} (no run scored)"
    return f"{_pct(cell['success_rate'])} ({_num(cell['score_median'])}; {_num(cell['score_p95'])})"


def _cells(summary):
    return {(c["controller"], c["task"], c["tier"]): c for c in summary["cells"]}


def ranked_tables(summary):
    """One table per tier: controllers (ranked) x tasks, each cell :func:`cell_text`."""
    cells = _cells(summary)
    order = [r["controller"] for r in summary["ranking"]]
    tables = []
    for tier in summary["tiers"]:
        rows = []
        for name in order:
            mine = [cells[(name, t, tier)] for t in summary["tasks"]]
            runs = sum(c["runs"] for c in mine)
            passed = sum(c["pass"] for c in mine)
            rows.append([name, _pct(passed / runs if runs else None)] + [cell_text(c) for c in mine])
        tables.append(Table(f"Tier {tier}: share of runs passed (median score; 95th percentile of the score)",
                            ["controller", "all tasks"] + summary["tasks"], rows))
    return tables


#: What each outcome's count is called in the outcome table.
OUTCOME_WORDS = {Outcome.PASS: "passed", Outcome.FAIL: "completed but failed", Outcome.DIVERGED: "diverged",
                 Outcome.STOPPED: "stopped early", Outcome.ERROR: "could not run"}


def overall_table(summary):
    """The ranking over every task and tier: each controller's runs passed, its relative score and its worst tier."""
    rows = [[str(r["rank"]), r["controller"], f"{r['passed']}/{r['runs']}", _pct(r["success_rate"]),
             _num(r["relative_score"]),
             "n/a" if r.get("worst_tier") is None else f"{r['worst_tier']} ({_pct(r['worst_tier_success_rate'])})"]
            for r in summary["ranking"]]
    return Table("Overall", ["rank", "controller", "passed", "share", "relative score", "worst tier (its share passed)"],
                 rows)


def outcome_table(summary):
    cells = _cells(summary)
    # v1's four counts; 'diverged' where a task of the suite can say it (its count is there and not all 0)
    shown = [o for o in Outcome if o is not Outcome.DIVERGED
             or any(c.get(str(Outcome.DIVERGED)) for c in summary["cells"])]
    rows = []
    for r in summary["ranking"]:
        for tier in summary["tiers"]:
            mine = [cells[(r["controller"], t, tier)] for t in summary["tasks"]]
            rows.append([r["controller"], tier] + ["/".join(str(c.get(str(o), 0)) for o in shown) for c in mine])
    return Table(f"Runs {' / '.join(OUTCOME_WORDS[o] for o in shown)}, per task",
                 ["controller", "tier"] + summary["tasks"], rows)


def _success_figure(summary, path):
    plt = _plt()
    cells = _cells(summary)
    tasks, tiers = summary["tasks"], summary["tiers"]
    cols = min(4, len(tasks))
    nrows = int(np.ceil(len(tasks) / cols))
    fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols, 2.6 * nrows), squeeze=False, sharey=True)
    for ax, task in zip(axes.flat, tasks):
        for r in summary["ranking"]:
            y = [100 * (cells[(r["controller"], task, t)]["success_rate"] or 0.0) for t in tiers]
            ax.plot(range(len(tiers)), y, marker="o", label=r["controller"])
        ax.set_title(task)
        ax.set_xticks(range(len(tiers)), tiers)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(tasks):]:
        ax.axis("off")
    axes[0, 0].set_ylabel("runs passed [%]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(1, min(4, len(labels))), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _score_figure(summary, rows, path):
    plt = _plt()
    tasks, tiers = summary["tasks"], summary["tiers"]
    names = [r["controller"] for r in summary["ranking"]]
    cols = min(4, len(tasks))
    nrows = int(np.ceil(len(tasks) / cols))
    fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols, 2.8 * nrows), squeeze=False)
    width = 0.8 / max(1, len(names))
    for ax, task in zip(axes.flat, tasks):
        positive = True
        for j, name in enumerate(names):
            for i, tier in enumerate(tiers):
                vals = [r["score"] for r in rows if r["task"] == task and r["tier"] == tier and r["controller"] == name
                        and r.get("score") is not None]
                if not vals:
                    continue
                positive &= min(vals) > 0
                x = i - 0.4 + width * (j + 0.5)
                colour = f"C{j}"
                ax.scatter(np.full(len(vals), x), vals, s=6, color=colour, alpha=0.6,
                           label=name if i == 0 else None)
                ax.hlines(np.median(vals), x - width / 2, x + width / 2, color=colour)
        if positive:
            ax.set_yscale("log")
        ax.set_title(task, fontsize=9)
        ax.set_xticks(range(len(tiers)), tiers)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(tasks):]:
        ax.axis("off")
    # every controller in the legend: one with no completed run anywhere says so, not nothing
    scored = {r["controller"] for r in rows if r.get("score") is not None}
    handles = [plt.Line2D([], [], marker="o", linestyle="none", color=f"C{j}") for j in range(len(names))]
    labels = [name if name in scored else f"{name} (no run scored)" for name in names]
    fig.legend(handles, labels, loc="lower center", ncol=max(1, min(4, len(labels))), fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def impact_table(summary, rows):
    """The contact tasks' impact peaks per controller and tier: the median and the largest normal force
    from the first contact on (N), and the same as multiples of the run's drawn set-point; None where no
    run of the suite's tasks touched a wall."""
    tasks = [t for t in summary["tasks"] if any(r["task"] == t and r.get("m:peak_force_n") is not None for r in rows)]
    if not tasks:
        return None
    out = []
    for r in summary["ranking"]:
        for tier in summary["tiers"]:
            cells = []
            for task in tasks:
                mine = [x for x in rows if (x["controller"], x["task"], x["tier"]) == (r["controller"], task, tier)
                        and x.get("m:peak_force_n") is not None]
                if not mine:
                    cells.append("no contact")
                    continue
                peak = np.array([x["m:peak_force_n"] for x in mine], dtype=float)
                ratio = np.array([x["m:peak_force_n"] / x["draw:setpoint_n"] for x in mine], dtype=float)
                cells.append(f"{np.median(peak):.3g} N, {peak.max():.3g} N ({np.median(ratio):.2g}x, "
                             f"{ratio.max():.2g}x; {len(mine)} runs)")
            out.append([r["controller"], tier] + cells)
    return Table("Impact peaks: the median and the largest normal force from the first contact on (and as multiples "
                 "of the run's set-point), over the runs that touched", ["controller", "tier"] + tasks, out)


_BADNESS = {str(Outcome.ERROR): 4, str(Outcome.STOPPED): 3, str(Outcome.DIVERGED): 2, str(Outcome.FAIL): 1,
            str(Outcome.PASS): 0}


def worst_runs(rows, per_task=2):
    """The worst runs of each task: could not run, then stopped earliest, then failed with the largest score."""
    out = []
    for task in dict.fromkeys(r["task"] for r in rows):
        mine = [r for r in rows if r["task"] == task and r["outcome"] != str(Outcome.PASS)]
        mine.sort(key=lambda r: (-_BADNESS[r["outcome"]], r.get("m:stopped_at_s") or 0.0,
                                 -(r.get("score") if r.get("score") is not None else 0.0)))
        out += mine[:per_task]
    return out


def _score_words(plan, summary):
    """How the report's scores were taken: over the completed runs (v1), or over every run where a task states
    a censored worst score (and, where a task states them, its divergence bounds and score resolution)."""
    configs = {t: plan.suite.tasks[t].config for t in summary["tasks"]}
    censored = [t for t, c in configs.items() if c.worst_score is not None]
    bounded = [t for t, c in configs.items() if c.diverged_m is not None or c.diverged_deg is not None]
    words = []
    if bounded:
        words.append(f"A run of {', '.join(bounded)} that leaves its task's stated bounds (body position or roll and "
                     "pitch error) is diverged, whatever else it did.")
    if censored:
        rest = [t for t in configs if t not in censored]
        words.append("The score is the task's one number (lower is better), over every run: a run with no score of "
                     f"its own (stopped, diverged, could not run) counts as its task's worst score ({', '.join(censored)})"
                     + (f"; over the completed runs for {', '.join(rest)}." if rest else ".")
                     + " The 95th percentile is of the same runs.")
    else:
        words.append("The score is the task's one number (lower is better), over the runs that completed; the 95th "
                     "percentile is of the same runs.")
    return " ".join(words)


def write_benchmark_report(out, plan, summary, rows):
    """Draw the figures into ``out/benchmark-figures`` and write ``benchmark.md`` and ``benchmark.html``."""
    out = Path(out)
    fig_dir = out / FIGURES
    fig_dir.mkdir(parents=True, exist_ok=True)
    n = len(rows)
    intro = Section("What was run", paragraphs=[
        f"Suite {summary['suite']} (tiltquad {summary['tiltquad']}): {len(summary['controllers'])} controller(s) x "
        f"{len(summary['tasks'])} task(s) x {len(summary['tiers'])} tier(s) x {summary['seeds']} seed(s) from seed index "
        f"{summary['seed_start']}: {n} of {plan.n_runs} runs done"
        + ("." if summary["complete"] else " (the benchmark was stopped: run the same command again to finish it)."),
        "A run passes when it completes and meets its task's criterion; it fails when it completes and misses it "
        "(the row's reasons say which part); it stops early when the simulation ends before its time "
        "(diverged, Euler singularity, crashed: the row's status says which). " + _score_words(plan, summary)],
        tables=[Table("Each task's score", ["task", "score"], [[t, summary["scores"][t]] for t in summary["tasks"]])])
    ranked = Section("Ranking", paragraphs=[
        "Controllers ranked by the share of all their runs that passed, ties broken by the mean, over the "
        "(task, tier) cells, of their median score over the best median score of that cell (1: the best in every cell)."],
        tables=[overall_table(summary), *ranked_tables(summary), outcome_table(summary)])
    _success_figure(summary, fig_dir / "success.png")
    _score_figure(summary, rows, fig_dir / "scores.png")
    figs = Section("Success against tier, and the scores", figures=[
        ("success.png", "Share of runs passed per task against the actuator tier, one line per controller"),
        ("scores.png", "Each completed run's score (dots; lines: medians) per task, tier and controller")])
    worst = worst_runs(rows)
    worst_rows = [[r["controller"], r["task"], r["tier"], str(r["seed_index"]), r["outcome"], r["status"],
                   _num(r.get("score")), (r.get("reasons") or "")[:160], plan.rerun_command(r, str(out / "rerun"))]
                  for r in worst]
    bad = Section("Worst runs", paragraphs=[
        "Per task, the two worst runs that did not pass: those that could not run first, then those that stopped "
        "earliest, then the failed ones with the largest score. Each command re-runs one alone with its full series "
        "(DIR/result.parquet, and DIR/scenario.toml for tiltquad run)."
        if worst else "Every run passed."],
        tables=[Table("Worst runs", ["controller", "task", "tier", "seed", "outcome", "status", "score", "why",
                                     "re-run it alone"], worst_rows)] if worst else [])
    impacts = impact_table(summary, rows)
    contact = Section("Impact peaks", paragraphs=[
        "What the tool and the wall took on contact: a peak many times the set-point breaks a probe or a tool "
        "tip, whatever the force's RMS afterwards."], tables=[impacts]) if impacts is not None else None
    tiers = Section("The tiers", tables=[Table("Actuator tiers", ["tier", "what", "sources"],
                                               [[name, t.description, "; ".join(t.sources)]
                                                for name, t in plan.suite.tiers.items() if name in summary["tiers"]])])
    sections = [intro, ranked, figs, bad] + ([contact] if contact is not None else []) + [tiers]
    title = f"tiltquad benchmark {summary['suite']}"
    (out / "benchmark.md").write_text(markdown(title, sections).replace("](figures/", f"]({FIGURES}/"))
    (out / "benchmark.html").write_text(html_page(title, sections).replace("src=\"figures/", f"src=\"{FIGURES}/"))
    return out / "benchmark.html"
