"""``tune.md`` and ``tune.html``: the study's trials, Optuna's plots, and the tuned controller beside the untuned
one on the scored seeds.

Every sentence is computed from the study and the score's summary: nothing here is written by hand about any
controller.
"""

from pathlib import Path

from ..report.render import html_page, markdown
from ..report.tables import Section, Table

FIGURES = "tune-figures"


def _pct(passed, runs):
    return "n/a" if not runs else f"{passed}/{runs} ({100 * passed / runs:.0f} %)"


def _g(v):
    return "n/a" if v is None else f"{v:.4g}"


def _count(n, word):
    return f"{n} {word}" + ("" if n == 1 else "s")


def score_rows(summary):
    """``controller -> (passed, runs)`` on the scored seeds."""
    return {r["controller"]: (r["passed"], r["runs"]) for r in summary["ranking"]}


def score_sentence(tuning, summary):
    """The one sentence the study is for: the tuned controller against the untuned one on the scored seeds."""
    got = score_rows(summary)
    (tp, tn), (up, un) = got[tuning.name], got[tuning.base.name]
    first, n = summary["seed_start"], summary["seeds"]
    seeds = f"seed {first}" if n == 1 else f"seeds {first}-{first + n - 1}"
    if tp > up:
        verdict = "passed more runs than"
    elif tp < up:
        verdict = "passed fewer runs than"
    else:
        verdict = "passed as many runs as"
    return (f"On the scored {seeds}, which the search never ran, the tuned controller {tuning.name} passed "
            f"{_pct(tp, tn)} of its runs and {verdict} the untuned {tuning.base.name}, which passed {_pct(up, un)}.")


def cell_table(tuning, summary):
    """Per (task, tier): each controller's runs passed and median score on the scored seeds."""
    cells = {(c["controller"], c["task"], c["tier"]): c for c in summary["cells"]}
    rows = []
    for task in summary["tasks"]:
        for tier in summary["tiers"]:
            row = [task, tier]
            for name in (tuning.base.name, tuning.name):
                c = cells[(name, task, tier)]
                row.append(f"{_pct(c['pass'], c['runs'])}; median {_g(c['score_median'])}")
            rows.append(row)
    return Table("Scored seeds: runs passed and median score per task and tier",
                 ["task", "tier", f"untuned ({tuning.base.name})", f"tuned ({tuning.name})"], rows)


def _figures(study, tuning, folder):
    """Optuna's plots (matplotlib): the history, the parameters' importance (two or more fields, three or more
    finished trials) and the intermediate values; returns ``(file, caption)`` pairs."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import optuna.visualization.matplotlib as ov
    from optuna.importance import PedAnovaImportanceEvaluator
    from optuna.trial import TrialState

    from .records import quiet_optuna

    quiet_optuna()
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    made = []

    def save(name, caption, draw):
        import warnings

        with warnings.catch_warnings():  # a colour bar's axes: tight_layout says it may not fit them exactly
            warnings.simplefilter("ignore", UserWarning)
            ax = draw()
            fig = ax.figure if hasattr(ax, "figure") else ax.flat[0].figure
            fig.set_size_inches(7, 4)
            fig.tight_layout()
        fig.savefig(folder / name, dpi=90)
        plt.close(fig)
        made.append((name, caption))

    save("history.png", f"The objective of each of the {len(complete)} completed trials (dots) and the best so far "
         "(line), by trial number; pruned trials are not drawn (their values after each block are below)",
         lambda: ov.plot_optimization_history(study))
    if len(tuning.params) > 1 and len(complete) >= 3:
        # PED-ANOVA: how much each field's values in the best tenth of the trials differ from all of them (Optuna's
        # own estimator; fANOVA would need scikit-learn, and a seed for its forest)
        rough = ": so few that it is a rough guide" if len(complete) < 10 else ""
        save("importance.png", f"Each field's importance to the objective (PED-ANOVA over the {len(complete)} "
             f"completed trials{rough})",
             lambda: ov.plot_param_importances(study, evaluator=PedAnovaImportanceEvaluator()))
    if tuning.spec.steps > 1:
        save("intermediate.png", "The objective after each block of tuning seeds, one line per trial (pruned trials "
             "stop early)", lambda: ov.plot_intermediate_values(study))
    if len(tuning.params) <= 4:
        save("slice.png", "The objective against each field's value, one dot per finished trial",
             lambda: ov.plot_slice(study))
    return made


def write_tune_report(out, tuning, study, best, summary):
    """Write ``out/tune.md`` and ``out/tune.html`` (figures in ``out/tune-figures``); returns the HTML's path."""
    from .records import BEST_FILE, SCORE_DIR, trial_rows

    out = Path(out)
    spec = tuning.spec
    rows = trial_rows(study, tuning)
    states = {}
    for r in rows:
        states[r["state"]] = states.get(r["state"], 0) + 1
    untuned = next((r for r in rows if r["untuned"] and r["state"] == "complete"), None)
    if untuned is None:  # (the search always finishes trial 0 first; a report without it would say nothing true)
        raise RuntimeError("the study has no completed untuned trial to compare with")
    fields = ", ".join(f"{q.path} in [{q.low:g}, {q.high:g}]" + (" (log)" if q.log else "") for q in tuning.params)
    intro = Section("What was searched", paragraphs=[
        f"{tuning.base.name} on suite {tuning.suite.version}, tasks {', '.join(tuning.tasks)}, tiers "
        f"{', '.join(tuning.tiers)}: {fields}. The search ran tuning seeds {spec.seed_start}-"
        f"{spec.seed_start + spec.seeds - 1} only ({untuned['runs']} runs a trial); "
        f"{_count(len(rows), 'trial')}: " + ", ".join(f"{n} {s}" for s, n in sorted(states.items())) + ".",
        "A trial's objective is the benchmark's ranking rule made one number: its share of tuning runs passed, "
        "ties broken by r, the mean over cells of its median score over the untuned controller's (trial 0's): one "
        "more run passed outweighs any score. "
        + ("A trial was pruned after a block of seeds once it could not win: even passing every run it had left, it "
           "would have fallen below the best trial so far." if spec.steps > 1 else
           "Every trial ran all its tuning runs (steps = 1: no pruning)."),
        f"The best trial, {best.number}, passed {_pct(best.user_attrs['passed'], best.user_attrs['runs'])} of the "
        f"tuning runs against the untuned controller's {_pct(untuned['passed'], untuned['runs'])}."
        + (" No trial did better than the untuned controller on them, so the tuned controller is the untuned one."
           if best.user_attrs.get("untuned") else ""),
    ], tables=[Table("The best trial's values", ["field", "untuned", "tuned"],
                     [[q.path, f"{q.untuned:.6g}", f"{best.params[q.path]:.6g}"] for q in tuning.params])])
    scored = Section("On the scored seeds", paragraphs=[
        score_sentence(tuning, summary),
        f"The tuned controller is {BEST_FILE} (tiltquad benchmark --controller {out / BEST_FILE}); the score's "
        f"full report is {SCORE_DIR}/benchmark.html."], tables=[cell_table(tuning, summary)])
    folder = out / FIGURES
    folder.mkdir(exist_ok=True)
    figs = Section("The study", figures=_figures(study, tuning, folder))
    top = sorted((r for r in rows if r["state"] == "complete"), key=lambda r: (-r["value"], r["trial"]))[:10]
    table = Table("The ten best completed trials (pruned ones ran only part of the seeds)", ["trial", "objective", "passed", "r (scores / untuned)"]
                  + [q.path for q in tuning.params],
                  [[str(r["trial"]), f"{r['value']:.4f}", _pct(r["passed"], r["runs"]), _g(r["ratio"])]
                   + [_g(r[q.path]) for q in tuning.params] for r in top])
    trials = Section("Trials", paragraphs=["Every trial is in trials.parquet, and the study in study.sqlite3 "
                                           "(optuna.load_study(study_name='tune', storage='sqlite:///study.sqlite3'))."],
                     tables=[table])
    sections = [intro, scored, figs, trials]
    title = f"tiltquad tune: {tuning.base.name}"
    (out / "tune.md").write_text(markdown(title, sections).replace("](figures/", f"]({FIGURES}/"))
    (out / "tune.html").write_text(html_page(title, sections).replace("src=\"figures/", f"src=\"{FIGURES}/"))
    return out / "tune.html"
