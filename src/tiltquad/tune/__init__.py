"""Tuning a controller's gains with Optuna on the benchmark's tuning seeds, scored on seeds it never saw.

``tiltquad tune STUDY.toml --out DIR`` (or :func:`tune`): the study's fields and ranges
(:mod:`.spec`), the search and its objective (:mod:`.search`), its report (:mod:`.report`).
Needs the ``tune`` extra (Optuna); ``docs/tune.md`` shows a study from start to end.
"""

from .spec import Param, TuneSpec, parse_param, read_spec
from .search import Tuning, objective, tune

__all__ = ["Param", "TuneSpec", "Tuning", "objective", "parse_param", "read_spec", "tune"]
