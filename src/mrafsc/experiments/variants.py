"""A shipped case as data: its base scenario, its named variants, and the scenario of one variant.

A case file (``experiments/cases/<name>.toml``) is a scenario table plus a ``[variants]``
table of named overrides (each with a ``label``) and a ``[meta]`` table. :func:`load_case`
reads one; :func:`scenario_dict` merges a variant (and, for ``--quick``, the shortened
settings of :data:`QUICK`) over the base into the table that
:func:`mrafsc.config.scenario_from_dict` builds. The reproduction and the baselines both
start from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..config import merge, read_toml
from .runner import CASES_DIR

__all__ = ["QUICK", "Case", "load_case", "scenario_dict"]

# Shortened settings for --quick (tests): (duration, transient) per case
QUICK = {"case1": (3.0, 1.0), "case2": (6.0, 1.0), "case3a": (10.0, 8.0), "case3b": (3.0, 1.0), "tuning": (3.0, 1.0)}


@dataclass(frozen=True)
class Case:
    """One shipped case file.

    Attributes
    ----------
    name : str
        The file's stem (``case1``, ``case3a``, ...).
    base : dict
        The scenario tables (``[simulation]``, ``[plant]``, ...) and ``[meta]``.
    variants : dict of str to (str, dict)
        Variant name to (label, overrides of ``base``).
    meta : dict
        The ``[meta]`` table (paper values, scaling, tuning window).
    """

    name: str
    base: dict[str, Any]
    variants: dict[str, tuple[str, dict[str, Any]]]
    meta: dict[str, Any]


def load_case(name: str) -> Case:
    """Read a shipped case: its base scenario, its variants (label, overrides) and its [meta]."""
    path = CASES_DIR / f"{name}.toml"
    data = read_toml(path, what="Case file")
    variants_raw = data.pop("variants", {})
    variants = {}
    for vname, v in variants_raw.items():
        v = dict(v)
        label = str(v.pop("label", vname))
        variants[vname] = (label, v)
    return Case(name, data, variants, dict(data.get("meta", {})))


def scenario_dict(
    case: Case,
    variant: str,
    *,
    quick: bool,
    extra: dict[str, Any] | None = None,
    under: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The scenario table of one variant of a case.

    Parameters
    ----------
    case : Case
        A case from :func:`load_case`.
    variant : str
        Name of one of ``case.variants``.
    quick : bool
        Whether to shorten ``[simulation]`` to the (duration, transient) of ``QUICK[case.name]``,
        in s.
    extra : dict, optional
        Overrides merged last, over the variant and the quick settings.
    under : dict, optional
        Overrides merged over the base *before* the variant, so that the variant's own settings
        win (a reading's adaptive law and learning rates under the variant that sets
        ``law = "gradient"``).

    Returns
    -------
    dict
        ``case.base`` deep-merged with ``under``, the variant's overrides, the quick settings,
        then ``extra``; a new dictionary (the case is not modified).
    """
    d = merge(merge(case.base, under or {}), case.variants[variant][1])
    if quick:
        dur, tr = QUICK[case.name]
        d = merge(d, {"simulation": {"duration": dur, "transient": tr}})
    if extra:
        d = merge(d, extra)
    return d
