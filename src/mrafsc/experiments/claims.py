"""The paper's claims as computed verdicts: thresholds, margins, readings, flips, spread.

Every claim has a metric computed from the runs and one or more *parts* (:class:`Part`): a value of
the claim's ``values`` and its two thresholds. A part's verdict is ``reproduced``, ``partly`` or
``not reproduced`` (:func:`verdict`); the claim's is the weakest of its parts (a gate, e.g. "the
equal-error tuning matched within 5 %", is a part whose two thresholds coincide). An erratum (a
printed statement the reproduction finds wrong) is ``confirmed`` when its part is reproduced.

Around the verdict, computed, never written by hand:

- ``margin`` (:func:`margin`): the distance of the decisive value to the nearest threshold whose
  crossing would change the claim's verdict;
- ``readings`` and ``flips`` (:func:`combine_readings`): the claim under every reading that applies
  (single factors and pairs of factors, :mod:`mrafsc.experiments.readings`), and the readings whose
  verdict differs from the headline's; ``causes``: for a claim not (or partly) reproduced, the
  readings run under which it does better;
- ``spread`` (:func:`spread`): the decisive value and the verdict over the perturbations of
  :mod:`mrafsc.experiments.perturbations`, and whether the threshold lies within that spread.

:func:`markdown_table` renders ``claims.json`` as the README's table.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "Claim",
    "Part",
    "verdict",
    "erratum_verdict",
    "VERDICTS",
    "ERRATUM_VERDICTS",
    "KINDS",
    "drift_rate",
    "phase_rms",
    "ee_rms_mm",
    "worst",
    "margin",
    "spread",
    "combine_readings",
    "cause_lines",
    "markdown_table",
    "md_cell",
]

VERDICTS = ("reproduced", "partly", "not reproduced")
ERRATUM_VERDICTS = ("confirmed", "not confirmed")
KINDS = ("claim", "erratum")


def verdict(
    value: float,
    *,
    reproduced: float,
    partly: float,
    higher_is_better: bool = True,
    inclusive: bool = True,
) -> str:
    """Verdict of a metric against two thresholds.

    With ``higher_is_better`` the claim is ``reproduced`` when value >= reproduced, ``partly``
    when value >= partly, else ``not reproduced`` (mirrored otherwise; ``inclusive = False`` makes
    the comparisons strict). A NaN (a metric that could not be computed) is ``not reproduced``;
    infinities compare as numbers.
    """
    if higher_is_better and partly > reproduced or (not higher_is_better and partly < reproduced):
        raise ValueError(
            f"The thresholds are inconsistent: reproduced = {reproduced!r}, partly = {partly!r} "
            f"(higher_is_better = {higher_is_better})."
        )
    if np.isnan(value):
        return "not reproduced"

    def passes(t: float) -> bool:
        if higher_is_better:
            return value >= t if inclusive else value > t
        return value <= t if inclusive else value < t

    return "reproduced" if passes(reproduced) else "partly" if passes(partly) else "not reproduced"


def erratum_verdict(confirmed: bool) -> str:
    """``confirmed`` / ``not confirmed``: the verdict words of an erratum."""
    return ERRATUM_VERDICTS[0] if confirmed else ERRATUM_VERDICTS[1]


@dataclass(frozen=True)
class Part:
    """One tested value of a claim: ``values[key]`` against the thresholds ``reproduced`` and ``partly``.

    ``source`` says where the thresholds come from. A gate (a condition the comparison needs) has
    ``reproduced == partly``: it passes or it does not.
    """

    key: str
    reproduced: float
    partly: float
    higher_is_better: bool = True
    inclusive: bool = True
    source: str = ""

    def verdict(self, value: float) -> str:
        return verdict(
            value,
            reproduced=self.reproduced,
            partly=self.partly,
            higher_is_better=self.higher_is_better,
            inclusive=self.inclusive,
        )

    def thresholds(self) -> tuple[float, ...]:
        return (self.reproduced,) if self.reproduced == self.partly else (self.reproduced, self.partly)


def _value(values: dict[str, Any], key: str) -> float:
    v = values.get(key, math.nan)
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _combined(parts: list[Part], values: dict[str, Any], kind: str) -> str:
    v = worst(*(p.verdict(_value(values, p.key)) for p in parts)) if parts else VERDICTS[2]
    if kind == "erratum":
        return erratum_verdict(v == VERDICTS[0])
    return v


@dataclass
class Claim:
    """One row of ``claims.json``.

    ``values``/``verdict`` are the headline reading's; the verdict is computed from ``parts`` (the
    thresholds as numbers) and ``values``. ``threshold`` states them in words. ``readings`` lists
    one ``{"reading", "label", "factors", "values", "verdict"}`` per reading that applies;
    ``flips`` those whose verdict differs from the headline's; ``robust`` is True when there are
    none; ``causes`` are computed cause lines; ``margin`` and ``spread`` see :func:`margin` and
    :func:`spread`.
    """

    id: str
    claim: str
    metric: str
    values: dict[str, Any]
    threshold: str
    parts: list[Part]
    detail: str = ""
    figures: list[str] = field(default_factory=list)
    kind: str = "claim"
    verdict: str = ""
    headline_reading: str = ""
    readings: list[dict[str, Any]] = field(default_factory=list)
    flips: list[dict[str, Any]] = field(default_factory=list)
    robust: bool = True
    causes: list[str] = field(default_factory=list)
    margin: dict[str, Any] = field(default_factory=dict)
    spread: dict[str, Any] = field(default_factory=dict)
    threshold_source: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}. Got {self.kind!r} instead.")
        computed = _combined(self.parts, self.values, self.kind)
        if self.verdict and self.verdict != computed:
            raise ValueError(
                f"verdict must be the one the parts give ({computed!r} for {self.id}). Got {self.verdict!r} instead."
            )
        self.verdict = computed
        if not self.margin:
            self.margin = margin(self)
        if not self.threshold_source:
            self.threshold_source = "; ".join(dict.fromkeys(p.source for p in self.parts if p.source))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["parts"] = [asdict(p) for p in self.parts]
        return d


def _across(p: Part, v: float, t: float) -> float:
    """A value just on the other side of threshold ``t`` of part ``p`` from ``v``."""
    eps = max(abs(t), 1.0) * 1e-9
    if v == t:  # on the threshold: which side it counts on depends on the comparison
        return t - eps if p.higher_is_better == p.inclusive else t + eps
    return t - eps if v > t else t + eps


def _rel(v: float, t: float) -> float:
    return abs(v - t) / abs(t) if t != 0 else abs(v - t)


def margin(c: Claim) -> dict[str, Any]:
    """How far the claim's verdict is from changing: the nearest crossing of thresholds that changes it.

    Two ways: *down*, one part's value moved across one of its thresholds to a verdict worse than the
    claim's (any part can spoil it); *up*, every part at the claim's (weakest) verdict moved across its
    next better threshold (all of them must improve). The distance of a crossing is the relative
    ``|value - threshold|`` / ``|threshold|`` (for *up*, the largest over the parts that must cross); the margin
    is the nearer of the two.

    Returns
    -------
    dict
        ``direction`` (``down`` / ``up``), ``key`` (the decisive part's value key), ``value``,
        ``threshold``, ``distance`` (value - threshold), ``relative``, ``flips_to`` (the verdict across
        it) and ``keys`` (every part that must cross); ``relative`` infinite and ``key`` None when no
        finite crossing changes the verdict.
    """
    none: dict[str, Any] = {
        "direction": None,
        "key": None,
        "value": math.nan,
        "threshold": math.nan,
        "distance": math.inf,
        "relative": math.inf,
        "flips_to": None,
        "keys": [],
    }
    rank = _rank(c.verdict)
    best = none
    # down: one part spoils the verdict
    for p in c.parts:
        v = _value(c.values, p.key)
        if not np.isfinite(v):
            continue
        for t in p.thresholds():
            moved = _combined(c.parts, {**c.values, p.key: _across(p, v, t)}, c.kind)
            if _rank(moved) > rank and _rel(v, t) < best["relative"]:
                best = {
                    "direction": "down",
                    "key": p.key,
                    "value": v,
                    "threshold": t,
                    "distance": v - t,
                    "relative": _rel(v, t),
                    "flips_to": moved,
                    "keys": [p.key],
                }
    # up: every part at the weakest verdict improves
    weakest = [
        p
        for p in c.parts
        if p.verdict(_value(c.values, p.key)) == worst(*(q.verdict(_value(c.values, q.key)) for q in c.parts))
    ]
    if weakest and rank > 0:
        moved_values = dict(c.values)
        crossings = []
        for p in weakest:
            v = _value(c.values, p.key)
            here = p.verdict(v)
            better = [
                t
                for t in p.thresholds()
                if p.verdict(_across(p, v, t)) != here and _rank(p.verdict(_across(p, v, t))) < _rank(here)
            ]
            if not np.isfinite(v) or not better:
                crossings = []
                break
            t = min(better, key=lambda x: abs(v - x))
            moved_values[p.key] = _across(p, v, t)
            crossings.append((p.key, v, t))
        if crossings:
            moved = _combined(c.parts, moved_values, c.kind)
            key, v, t = max(crossings, key=lambda x: _rel(x[1], x[2]))
            if _rank(moved) < rank and _rel(v, t) < best["relative"]:
                best = {
                    "direction": "up",
                    "key": key,
                    "value": v,
                    "threshold": t,
                    "distance": v - t,
                    "relative": _rel(v, t),
                    "flips_to": moved,
                    "keys": [k for k, _, _ in crossings],
                }
    return best


def spread(c: Claim, samples: list[tuple[str, Claim]], set_text: str) -> dict[str, Any]:
    """The spread of ``c`` over perturbed evaluations ``samples`` (name, the claim under it).

    The decisive value is the one of ``c``'s margin (its ``key``). ``within`` is True when the
    margin's threshold lies strictly inside the range of that value over the headline and the
    samples, or when some sample's verdict differs from the headline's: the verdict is then not
    settled by one run.
    """
    key = c.margin.get("key")
    rows = [
        {"perturbation": name, "verdict": s.verdict, "value": _value(s.values, key) if key else math.nan}
        for name, s in samples
    ]
    vals = np.array([r["value"] for r in rows] + [_value(c.values, key) if key else math.nan], dtype=float)
    fin = vals[np.isfinite(vals)]
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    t = c.margin.get("threshold", math.nan)
    inside = bool(fin.size and np.isfinite(t) and fin.min() < t < fin.max())
    changed = any(r["verdict"] != c.verdict for r in rows)
    return {
        "set": set_text,
        "n": len(rows),
        "key": key,
        "min": float(fin.min()) if fin.size else math.nan,
        "max": float(fin.max()) if fin.size else math.nan,
        "mean": float(fin.mean()) if fin.size else math.nan,
        "std": float(fin.std(ddof=1)) if fin.size > 1 else math.nan,
        "verdicts": counts,
        "within": inside or changed,
        "samples": rows,
    }


def drift_rate(t: np.ndarray, y: np.ndarray, start: float) -> float:
    """Slope (units per second) of a least-squares line through y(t) for t >= start."""
    m = t >= start
    if np.count_nonzero(m) < 2:
        return float("nan")
    slope, _ = np.polyfit(t[m], y[m], 1)
    return float(slope)


def phase_rms(t: np.ndarray, err: np.ndarray, t0: float, t1: float) -> float:
    """RMS of the Euclidean norm of an error (rows of ``err``) over t0 <= t < t1."""
    m = (t >= t0) & (t < t1)
    return float(np.sqrt(np.mean(np.sum(err[m] ** 2, axis=1))))


def ee_rms_mm(res: Any, t0: float, t1: float) -> float:
    """RMS of the end-effector error norm (mm) of a result over t0 <= t < t1."""
    return 1e3 * phase_rms(res.t, res.ee_error, t0, t1)


def worst(*verdicts: str) -> str:
    """The weakest of several verdicts (for a claim with several parts)."""
    return max(verdicts, key=VERDICTS.index)


def _rank(v: str) -> int:
    """0 best: reproduced / confirmed."""
    return VERDICTS.index(v) if v in VERDICTS else ERRATUM_VERDICTS.index(v)


def _num(x: Any) -> str:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    if not np.isfinite(x):
        return str(float(x))
    return f"{x:.3g}"


def _quote(c: Claim, values: dict[str, Any]) -> str:
    keys = list(dict.fromkeys(p.key for p in c.parts))
    return ", ".join(f"{k} = {_num(values.get(k, float('nan')))}" for k in keys)


def cause_lines(c: Claim) -> list[str]:
    """The cause lines of a claim not (or partly) reproduced, computed from the readings run.

    One line per better verdict: the readings under which the claim reaches it, each with its
    parts' values, e.g. ``reproduced with friction off (max_error_deg = 0.069)``; if none of the
    readings run does better, a line that says so and how many were run. Empty for a reproduced
    claim and for errata.
    """
    if c.kind != "claim" or c.verdict == VERDICTS[0]:
        return []
    h = _rank(c.verdict)
    lines = []
    for v in VERDICTS[:h]:
        better = [r for r in c.readings if r["verdict"] == v]
        if better:
            items = "; ".join(f"{r['label']} ({_quote(c, r['values'])})" for r in better)
            lines.append(f"{v} with {items}")
    if not lines:
        lines.append(
            f"none of the {len(c.readings)} readings run (the headline, single factors and pairs of factors) "
            f"does better than {c.verdict}"
        )
    return lines


def combine_readings(by_reading: dict[str, list[Claim]], readings: Any, *, headline: str) -> list[Claim]:
    """One Claim per id: the headline reading's, with every reading's values and verdict attached.

    Parameters
    ----------
    by_reading : dict
        Reading name to the claims computed under it (those that apply).
    readings : sequence of Reading
        In the order of the verdict matrix (``name``, ``label``, optionally ``factors()``).
    headline : str
        The headline reading's name; every claim must have been computed under it.
    """
    order = [c.id for c in by_reading[headline]]
    out = []
    for cid in order:
        head = next(c for c in by_reading[headline] if c.id == cid)
        rows = []
        for r in readings:
            c = next((c for c in by_reading.get(r.name, []) if c.id == cid), None)
            if c is not None:
                factors = r.factors() if hasattr(r, "factors") else {}
                rows.append(
                    {"reading": r.name, "label": r.label, "factors": factors, "values": c.values, "verdict": c.verdict}
                )
        head.headline_reading = headline
        head.readings = rows
        head.flips = [
            {"reading": r["reading"], "label": r["label"], "verdict": r["verdict"], "values": r["values"]}
            for r in rows
            if r["verdict"] != head.verdict
        ]
        head.robust = not head.flips
        head.causes = cause_lines(head)
        out.append(head)
    return out


def md_cell(text: Any) -> str:
    """Text for a Markdown table cell: ``|`` escaped, newlines folded."""
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def margin_text(m: dict[str, Any]) -> str:
    """A claim's margin in words: ``max_error_deg = 0.222 vs 0.15 (48 % away; across: partly)``."""
    if not m or m.get("key") is None:
        return "no finite threshold crossing changes it"
    rel = m["relative"]
    others = [k for k in m.get("keys", []) if k != m["key"]]
    also = f"; {', '.join(others)} too" if others else ""
    return (
        f"{m['key']} = {_num(m['value'])} vs {_num(m['threshold'])} "
        f"({100 * rel:.3g} % away{also}; across: {m['flips_to']})"
    )


def spread_text(s: dict[str, Any]) -> str:
    """A claim's spread in words: the value's range and the verdict counts."""
    if not s or not s.get("n"):
        return "no runs (algebra)"
    counts = ", ".join(f"{n} {v}" for v, n in s["verdicts"].items())
    rng = f"{s['key']} {_num(s['min'])}-{_num(s['max'])}" if s.get("key") else "-"
    return f"{rng}; {counts} of {s['n']}" + ("; threshold within the spread" if s.get("within") else "")


def markdown_table(path: Any) -> str:
    """The claims table, in Markdown, from a ``claims.json`` written by ``mrafsc reproduce``.

    One row per claim: id, kind, the claim, the headline verdict, its margin, how many readings flip
    it (of how many run) and its spread over the perturbations. Cell text has ``|`` escaped.

    Parameters
    ----------
    path : str or Path
        The ``claims.json`` file.

    Returns
    -------
    str
        The table, ending in a newline.
    """
    import json
    from pathlib import Path

    claims = json.loads(Path(path).read_text())
    lines = [
        "| claim | kind | statement | verdict (headline) | margin | readings that flip it | spread |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in claims:
        rs = c.get("readings", [])
        cells = [
            f"`{c['id']}`",
            c.get("kind", "claim"),
            c["claim"],
            f"**{c['verdict']}**",
            margin_text(c.get("margin", {})),
            f"{len(c.get('flips', []))} of {len(rs)}",
            spread_text(c.get("spread", {})),
        ]
        lines.append("| " + " | ".join(md_cell(x) for x in cells) + " |")
    return "\n".join(lines) + "\n"
