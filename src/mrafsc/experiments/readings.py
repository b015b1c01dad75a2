"""The readings under which every claim is evaluated: factors of the paper's open choices, and their combinations.

The paper leaves several things open (which sign-correct form of Eq. 27, the boundary-layer width in
its units, what "without boundary layer" means, whether the consequents are projected) and the
simulated PUMA 560 differs from the paper's arm (friction, speed). Each is a *factor* with a few
*levels* (:data:`FACTORS`); the first level of each is the headline's. A *reading* is one level per
factor; the reproduction evaluates every claim under the headline, under every single-factor change
and under every pair of factor changes (:func:`all_readings`), so that a verdict that depends on a
choice, or on two choices together, says so.

The headline (:data:`HEADLINE`) is the reading closest to the printed text:

- the ``sign_fix`` law, :math:`\\eta |s| w\\,\\mathrm{sat}(s/\\Phi)`: the minimal change that makes
  Eq. (27) sign-correct (its ``s`` replaced by ``|s|``) and the only layer law here that tends to
  Eq. (26) as Phi -> 0, which the paper's "with / without boundary layer" comparison presupposes;
- the printed Phi = 0.1 (normalized; the reproduction checks that the headline law does not chatter
  at it, :data:`mrafsc.experiments.tuning.CHATTER_HF`);
- "without boundary layer" = Eq. (26) at the same learning rates;
- no projection of the consequents (the paper has no projection step; its Fig. 7 axis reaches
  +-10 against theta_max = 2): projection onto ``|theta|`` <= theta_max is the labelled deviation
  ``projection_on``;
- the nominal PUMA 560 (Coulomb friction as Robotics Toolbox encodes it), the shipped speed scales,
  the paper's 12 s.

Each law's learning rates at each Phi come from one protocol (:mod:`mrafsc.experiments.tuning`) on a
held-out motion; the plant readings keep the law's rates (tuned once, then the conditions change, as
in the paper). The shipped case files carry the headline's law, Phi and rates, so that
``mrafsc run case1`` runs the headline and ``mrafsc run case1 --reading NAME`` any reading.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import merge
from ..errors import InputError
from .variants import QUICK, Case, load_case, scenario_dict

__all__ = [
    "Factor",
    "FACTORS",
    "Reading",
    "HEADLINE",
    "CLAIM_CASES",
    "LAYER_CLAIMS",
    "make_reading",
    "reading",
    "all_readings",
    "applies",
    "why_not",
    "law_keys",
    "case_overrides",
    "reading_overrides",
    "PAPER_CASES",
    "fastest_speed",
    "speed_override",
    "eta_base",
]

#: Which case's runs each claim reads (the errata: the printed law on case 1, or none).
CLAIM_CASES: dict[str, tuple[str, ...]] = {
    "boundary_layer_chattering": ("case1",),
    "boundary_layer_cost": ("case1",),
    "fig5_accuracy": ("case1",),
    "guaranteed_bound": ("case1",),
    "emod_bounded": ("case2",),
    "emod_tracking": ("case2",),
    "mimo_speed_doubling": ("case3a",),
    "mimo_payload_vs_siso": ("case3a", "case3b"),  # 3B reuses the multipliers tuned in 3A
    "mimo_payload_holds": ("case3a", "case3b"),
    "erratum_eq27_sign": ("printed",),
    "erratum_P11_range": (),
}
#: The claims about the boundary layer (they need a layer: not under Eq. 26).
LAYER_CLAIMS = ("boundary_layer_chattering", "boundary_layer_cost", "guaranteed_bound")
#: The claims that compare the run with and without the layer.
_WITHOUT_CLAIMS = ("boundary_layer_chattering", "boundary_layer_cost")
_CASE12 = (
    "boundary_layer_chattering",
    "boundary_layer_cost",
    "fig5_accuracy",
    "guaranteed_bound",
    "emod_bounded",
    "emod_tracking",
)


@dataclass(frozen=True)
class Factor:
    """One open choice: its levels (the first is the headline's), their tokens and labels.

    ``tokens[i]`` names level i in a reading's name (unique over all factors); ``labels[i]`` says it
    in words.
    """

    name: str
    levels: tuple[str, ...]
    tokens: tuple[str, ...]
    labels: tuple[str, ...]


FACTORS: tuple[Factor, ...] = (
    Factor(
        "law",
        ("sign_fix", "saturated", "gradient", "deadzone"),
        ("sign_fix", "saturated", "gradient", "deadzone"),
        ("law sign_fix", "law saturated (eta w sat(s/Phi))", "law gradient (Eq. 26)", "law deadzone"),
    ),
    Factor("Phi", ("0.1", "0.3"), ("phi_0.1", "phi_0.3"), ("Phi = 0.1 (printed)", "Phi = 0.3")),
    Factor(
        "without",
        ("eq26", "limit"),
        ("without_eq26", "without_limit"),
        ("without = Eq. 26", "without = the law's Phi -> 0 limit (Phi = 0.001)"),
    ),
    Factor(
        "friction",
        ("nominal", "half", "off"),
        ("friction_nominal", "friction_half", "friction_off"),
        ("nominal friction", "friction halved", "friction off"),
    ),
    Factor("speed", ("shipped", "fastest"), ("speed_shipped", "fastest"), ("shipped speed", "fastest feasible speed")),
    Factor("horizon", ("paper", "long"), ("horizon_paper", "long_horizon"), ("12 s", "long horizon (60 s)")),
    Factor(
        "projection",
        ("off", "on"),
        ("projection_off", "projection_on"),
        ("no projection (as printed)", "projection on (deviation)"),
    ),
)
_FACTOR = {f.name: f for f in FACTORS}
_TOKEN = {tok: (f.name, lvl) for f in FACTORS for lvl, tok in zip(f.levels, f.tokens, strict=True)}


@dataclass(frozen=True)
class Reading:
    """One level per factor; ``changes`` are the factors that differ from the headline.

    Attributes
    ----------
    changes : tuple of (str, str)
        (factor, level) of every factor not at its headline level, in :data:`FACTORS` order.
    """

    changes: tuple[tuple[str, str], ...] = ()

    def level(self, factor: str) -> str:
        """This reading's level of ``factor``."""
        for f, lvl in self.changes:
            if f == factor:
                return lvl
        return _FACTOR[factor].levels[0]

    @property
    def name(self) -> str:
        """``headline``, or the changed levels' tokens joined by ``+`` (``saturated+friction_off``)."""
        if not self.changes:
            return "headline"
        return "+".join(_FACTOR[f].tokens[_FACTOR[f].levels.index(lvl)] for f, lvl in self.changes)

    @property
    def label(self) -> str:
        """The changed levels in words (``headline`` for the headline)."""
        if not self.changes:
            return "headline"
        return ", ".join(_FACTOR[f].labels[_FACTOR[f].levels.index(lvl)] for f, lvl in self.changes)

    @property
    def law(self) -> str:
        return self.level("law")

    @property
    def Phi(self) -> float:  # noqa: N802 - the paper's symbol
        return float(self.level("Phi"))

    @property
    def without(self) -> str:
        return self.level("without")

    @property
    def friction(self) -> str:
        return self.level("friction")

    @property
    def speed(self) -> str:
        return self.level("speed")

    @property
    def horizon(self) -> str:
        return self.level("horizon")

    @property
    def projection(self) -> bool:
        return self.level("projection") == "on"

    def factors(self) -> dict[str, str]:
        """Every factor's level (JSON-able)."""
        return {f.name: self.level(f.name) for f in FACTORS}


def make_reading(**levels: str) -> Reading:
    """The reading with the given levels (others at the headline's), e.g. ``make_reading(law="saturated")``."""
    for f, lvl in levels.items():
        if f not in _FACTOR:
            raise InputError(f"Unknown factor {f!r}. Factors: {', '.join(_FACTOR)}.")
        if lvl not in _FACTOR[f].levels:
            raise InputError(f"Unknown level {lvl!r} of factor {f!r}. Levels: {', '.join(_FACTOR[f].levels)}.")
    changes = tuple((f.name, levels[f.name]) for f in FACTORS if levels.get(f.name, f.levels[0]) != f.levels[0])
    return Reading(changes)


HEADLINE: Reading = Reading()


def reading(name: str) -> Reading:
    """The reading called ``name`` (``headline`` or tokens joined by ``+``, e.g. ``saturated+friction_off``)."""
    if name == "headline":
        return HEADLINE
    levels: dict[str, str] = {}
    for tok in name.split("+"):
        if tok not in _TOKEN:
            tokens = ", ".join(t for f in FACTORS for t in f.tokens[1:])
            raise InputError(
                f"Unknown reading {name!r}: {tok!r} is not a level. A reading is 'headline' or levels joined by "
                f"'+' (at most one per factor): {tokens}."
            )
        f, lvl = _TOKEN[tok]
        if f in levels:
            raise InputError(f"Unknown reading {name!r}: it gives two levels of the factor {f!r}.")
        levels[f] = lvl
    return make_reading(**levels)


def why_not(r: Reading, claim_id: str) -> str | None:
    """Why claim ``claim_id`` is not evaluated under reading ``r`` (None: it is)."""
    if claim_id == "erratum_P11_range":
        return None if not r.changes else "pure algebra: one reading"
    if r.law == "gradient" and claim_id in LAYER_CLAIMS:
        return "Eq. (26) has no boundary layer"
    if r.without != "eq26" and claim_id not in _WITHOUT_CLAIMS:
        return "the meaning of 'without boundary layer' enters only the with/without comparisons"
    if r.horizon == "long" and claim_id not in _CASE12:
        return "the long horizon is a reading of cases 1 and 2"
    if r.projection and claim_id == "emod_bounded":
        return "with projection theta is bounded by theta_max by construction, with or without e-modification"
    if claim_id == "erratum_eq27_sign" and r.law != HEADLINE.law:
        return "the printed law is the same under every law reading"
    return None


def applies(r: Reading, claim_id: str) -> bool:
    """Whether claim ``claim_id`` is evaluated under reading ``r`` (:func:`why_not` is None)."""
    return why_not(r, claim_id) is None


def _redundant(r: Reading) -> bool:
    # Eq. (26) has no Phi: its Phi readings repeat the plain gradient reading
    return r.law == "gradient" and r.level("Phi") != _FACTOR["Phi"].levels[0]


#: The pairs of levels ``--quick`` evaluates (the law saturated with each friction level).
_QUICK_PAIRS = (("law", "saturated"), ("friction", "half"), ("friction", "off"))


def all_readings(*, quick: bool = False, pairs: bool = True) -> tuple[Reading, ...]:
    """The headline, every single-factor change and (``pairs``) every pair of factor changes.

    Readings under which no claim applies, and the Phi readings of Eq. (26) (which has no Phi), are
    left out. ``quick`` keeps two pairs (the law saturated with friction halved and off).
    """
    out = [HEADLINE]
    alts = [(f.name, lvl) for f in FACTORS for lvl in f.levels[1:]]
    out += [Reading(((f, lvl),)) for f, lvl in alts]
    if pairs:
        for (f1, l1), (f2, l2) in itertools.combinations(alts, 2):
            if f1 == f2 or (quick and not ((f1, l1) == _QUICK_PAIRS[0] and (f2, l2) in _QUICK_PAIRS[1:])):
                continue
            out.append(Reading(((f1, l1), (f2, l2))))
    return tuple(r for r in out if not _redundant(r) and any(applies(r, cid) for cid in CLAIM_CASES))


def law_keys(readings: Any) -> list[tuple[str, float]]:
    """The (law, Phi) pairs whose learning rates the readings need (Eq. 26 once, at the headline Phi)."""
    keys = {(r.law, HEADLINE.Phi if r.law == "gradient" else r.Phi) for r in readings}
    return sorted(keys)


def eta_base(case: Case) -> list[float]:
    """The case's base learning rates (1/s) that the tuned multiplier k scales (``[meta] eta_base``)."""
    return [float(x) for x in case.meta.get("eta_base", case.base["controller"]["eta"])]


def case_overrides(
    case: Case,
    r: Reading,
    *,
    rates: dict[tuple[str, float], dict[str, Any]],
    speeds: dict[str, dict[str, Any]],
    quick: bool,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(under, extra)`` overrides that put ``case`` under reading ``r`` (see :func:`scenario_dict`).

    ``under`` (merged before the variant, so that a variant's own law wins) sets the law, Phi and
    learning rates; ``extra`` (merged last) the plant, projection, speed and horizon. Under the
    headline both are empty unless the rates differ from the case file's: the headline scenario is
    the case file itself.

    Parameters
    ----------
    rates : dict
        (law, Phi) -> :func:`mrafsc.experiments.tuning.tune` result (``multiplier``), or ``{"eta": [...]}``:
        this case's rates as they are.
    speeds : dict
        Case name -> :func:`fastest_speed` result (for ``r.speed == "fastest"``).
    """
    key = (r.law, HEADLINE.Phi if r.law == "gradient" else r.Phi)
    if "eta" in rates[key]:
        eta = [float(x) for x in rates[key]["eta"]]
    else:
        eta = (rates[key]["multiplier"] * np.asarray(eta_base(case), dtype=float)).tolist()
    ctrl = case.base["controller"]
    under: dict[str, Any] = {}
    want = {"law": r.law, "Phi": r.Phi, "eta": eta}
    if any(ctrl.get(key_) != v for key_, v in want.items()):
        under = {"controller": want}
    extra: dict[str, Any] = {}
    if r.friction == "half":
        extra = merge(extra, {"plant": {"friction_scale": 0.5}})
    elif r.friction == "off":
        extra = merge(extra, {"plant": {"friction": False}})
    if r.projection != bool(ctrl.get("projection", True)):
        extra = merge(extra, {"controller": {"projection": r.projection}})
    if r.speed == "fastest":
        extra = merge(extra, speed_override(case, speeds[case.name]["factor"]))
    if r.horizon == "long" and "long_duration" in case.meta:
        dur = 2.0 * QUICK[case.name][0] if quick else float(case.meta["long_duration"])
        extra = merge(extra, {"simulation": {"duration": dur}})
    return under, extra


#: The paper's cases, and the variant whose scenario is the case file's base (``mrafsc run CASE``).
PAPER_CASES: dict[str, str] = {"case1": "with_layer", "case2": "emod", "case3a": "mimo", "case3b": "mimo_payload"}


def reading_overrides(case_name: str, name: str, *, quick: bool = False) -> tuple[dict[str, Any], str]:
    """Overrides that put the case file ``case_name`` under the reading ``name``, and the reading's label.

    The learning rates come from the tuning protocol (:func:`mrafsc.experiments.tuning.tune_family`,
    nine 8 s runs on the held-out motion, three short ones with ``quick``) unless the reading keeps the
    case file's law and Phi; the fastest feasible speed is bisected when the reading asks for it. The
    result is the run ``mrafsc reproduce`` makes of the case's base scenario under that reading (case
    3A's equal-error tuning aside).

    Raises
    ------
    InputError
        For an unknown reading, or a case that is not one of the paper's (:data:`PAPER_CASES`).
    """
    r = reading(name)
    if case_name not in PAPER_CASES:
        raise InputError(
            f"--reading applies to the paper's cases ({', '.join(PAPER_CASES)}). Got {case_name!r} instead."
        )
    from .tuning import mrafsc_family, tune_family

    case = load_case(case_name)
    key = (r.law, HEADLINE.Phi if r.law == "gradient" else r.Phi)
    ctrl = case.base["controller"]
    if (ctrl.get("law"), float(ctrl.get("Phi", math.nan))) == key:
        rates = {key: {"eta": list(ctrl["eta"])}}  # the case file's own rates
    else:
        rates = {key: tune_family(mrafsc_family(r.law, key[1], eta_base(case)), quick=quick)}
    speeds: dict[str, dict[str, Any]] = {}
    if r.speed == "fastest":
        from ..config import scenario_from_dict
        from .runner import feasibility_of

        def ratio(d: dict[str, Any]) -> float:
            return float(np.max(feasibility_of(scenario_from_dict(d, name="feasibility"))["feasibility_ratio"]))

        speeds[case_name] = fastest_speed(case, PAPER_CASES[case_name], ratio=ratio, iterations=2 if quick else 6)
    under, extra = case_overrides(case, r, rates=rates, speeds=speeds, quick=quick)
    return merge(under, extra), r.label


def speed_override(case: Case, factor: float) -> dict[str, Any]:
    """``[trajectory]`` overrides that play ``case``'s motion ``factor`` times faster than shipped."""
    tr = case.base["trajectory"]
    if tr.get("kind") == "schedule":
        return {"trajectory": {"base": {"omega": factor * float(tr["base"]["omega"])}}}
    return {"trajectory": {"omega": factor * float(tr["omega"])}}


def fastest_speed(
    case: Case,
    variant: str,
    *,
    ratio: Callable[[dict[str, Any]], float],
    iterations: int = 6,
) -> dict[str, Any]:
    """The fastest speed scale at which ``case``'s motion needs at most the drives' torque limits.

    Bisects the factor f on [1, 1 / time_scale] (shipped speed to the printed one) on the peak
    torque ratio ``ratio(scenario_dict)`` (inverse dynamics with payload and friction against the
    limits, :func:`mrafsc.feasibility.feasibility`) for ratio <= 1, the margin 0.8 of the shipped
    scales removed.

    Returns
    -------
    dict
        ``factor`` (relative to the shipped speed), ``time_scale`` (relative to the printed one),
        ``ratio`` (peak torque / limit at that factor), ``shipped_time_scale``.
    """
    ts = float(case.meta.get("time_scale", 1.0))
    lo, hi = 1.0, 1.0 / ts
    r_lo = ratio(scenario_dict(case, variant, quick=False))
    r_hi = ratio(scenario_dict(case, variant, quick=False, extra=speed_override(case, hi)))
    if r_hi <= 1.0:
        lo, r_lo = hi, r_hi
    else:
        for _ in range(iterations):
            mid = math.sqrt(lo * hi)
            r = ratio(scenario_dict(case, variant, quick=False, extra=speed_override(case, mid)))
            if r <= 1.0:
                lo, r_lo = mid, r
            else:
                hi = mid
    return {"factor": lo, "time_scale": lo * ts, "ratio": r_lo, "shipped_time_scale": ts}
