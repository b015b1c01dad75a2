"""Tuning the MRAFSC gains on a scenario: ``mrafsc tune`` (Optuna, robust to the plant's variation).

* :mod:`mrafsc.tune.evaluate`: gains run on the plant and on copies with scaled link masses and
  friction, the worst case counts; a held-out reference to judge the result;
* :mod:`mrafsc.tune.margin`: how far the loop gain can grow before the command chatters;
* :mod:`mrafsc.tune.study`: the multi-objective study, where its trials run, its outputs;
* :mod:`mrafsc.tune.storage`: the study file (Optuna's journal, one writer).
"""

from .evaluate import DEFAULT_VARIATIONS, Evaluator, Variation, held_out_trajectory
from .margin import HF_LIMIT, chattering_margin
from .study import TuneSettings, run_tune

__all__ = [
    "DEFAULT_VARIATIONS",
    "Evaluator",
    "Variation",
    "held_out_trajectory",
    "HF_LIMIT",
    "chattering_margin",
    "TuneSettings",
    "run_tune",
]
