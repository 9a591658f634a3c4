"""What a tuning study keeps in its folder: the files' names and the trials as rows (read by the search and the report)."""

import math
import warnings

#: The files and folders a study writes into its ``--out`` folder.
STUDY_FILE = "study.sqlite3"
RECORD_FILE = "tune.json"
TRIALS_FILE = "trials.parquet"
BEST_FILE = "best.toml"
SCORE_DIR = "score"
FILES = (STUDY_FILE, RECORD_FILE, TRIALS_FILE, BEST_FILE, "tune.md", "tune.html")
FOLDERS = (SCORE_DIR, "tune-figures")


def quiet_optuna():
    """Optuna says only warnings (its per-trial lines would bury the progress bar), and not that the multivariate
    TPE sampler is experimental."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def trial_rows(study, tuning):
    """One row per trial: number, state, value, passes, runs, score ratio, time and each searched field."""
    out = []
    for t in study.get_trials(deepcopy=False):
        a = t.user_attrs
        value = t.value if t.value is not None and math.isfinite(t.value) else None
        # a trial still running when the table is written is one a stop cut short (the search runs one at a time,
        # and writes the table after its loop): a resume marks it failed and asks its parameters again
        state = "stopped" if t.state.name == "RUNNING" else t.state.name.lower()
        out.append({"trial": t.number, "state": state, "value": value,
                    "passed": a.get("passed"), "runs": a.get("runs"), "ratio": a.get("ratio"),
                    "seconds": a.get("seconds"), "untuned": bool(a.get("untuned", False)),
                    **{q.path: t.params.get(q.path) for q in tuning.params}})
    return out
