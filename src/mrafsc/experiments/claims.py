"""The paper's claims as computed verdicts, under every reading.

Every claim has a metric computed from the runs, a stated threshold and a verdict that
:func:`verdict` derives from the numbers: ``reproduced``, ``partly`` or ``not reproduced``; an
erratum (a printed statement the reproduction finds wrong) is ``confirmed`` or ``not confirmed``
(:func:`erratum_verdict`). Each claim is evaluated under every reading that applies to it
(:mod:`mrafsc.experiments.readings`); :func:`combine_readings` keeps the headline reading's verdict,
lists every reading's values and verdict, marks a claim whose verdict changes across readings
``robust = False`` and, for a claim not (or partly) reproduced, computes the cause lines: the
readings under which it does better, with the number. :func:`markdown_table` renders
``claims.json`` as a Markdown table (for the README). Nothing here is written by hand.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "Claim",
    "verdict",
    "erratum_verdict",
    "VERDICTS",
    "ERRATUM_VERDICTS",
    "KINDS",
    "KEY_VALUES",
    "drift_rate",
    "phase_rms",
    "ee_rms_mm",
    "worst",
    "combine_readings",
    "cause_lines",
    "markdown_table",
    "md_cell",
]

VERDICTS = ("reproduced", "partly", "not reproduced")
ERRATUM_VERDICTS = ("confirmed", "not confirmed")
KINDS = ("claim", "erratum")

#: The values that a cause line quotes for each claim (its decisive numbers).
KEY_VALUES: dict[str, tuple[str, ...]] = {
    "boundary_layer_chattering": ("ratio",),
    "boundary_layer_cost": ("ratio",),
    "emod_bounded": ("ratio",),
    "emod_tracking": ("ratio", "tv_ratio"),
    "mimo_speed_doubling": ("ratio", "tuning_mismatch"),
    "mimo_payload_vs_siso": ("ratio",),
    "mimo_payload_holds": ("r_mimo",),
    "fig5_accuracy": ("max_error_deg",),
    "guaranteed_bound": ("ratio",),
    "erratum_P11_range": ("matches",),
    "erratum_eq27_sign": ("max_error_deg",),
}


def verdict(value: float, *, reproduced: float, partly: float, higher_is_better: bool = True) -> str:
    """Verdict of a metric against two thresholds.

    With ``higher_is_better`` the claim is ``reproduced`` when value >= reproduced,
    ``partly`` when value >= partly, else ``not reproduced`` (mirrored otherwise). A
    NaN (a metric that could not be computed) is ``not reproduced``; infinities compare
    as numbers.
    """
    if higher_is_better and partly > reproduced or (not higher_is_better and partly < reproduced):
        raise ValueError(
            f"The thresholds are inconsistent: reproduced = {reproduced!r}, partly = {partly!r} "
            f"(higher_is_better = {higher_is_better})."
        )
    if np.isnan(value):
        return "not reproduced"
    if higher_is_better:
        return "reproduced" if value >= reproduced else "partly" if value >= partly else "not reproduced"
    return "reproduced" if value <= reproduced else "partly" if value <= partly else "not reproduced"


def erratum_verdict(confirmed: bool) -> str:
    """``confirmed`` / ``not confirmed``: the verdict words of an erratum."""
    return ERRATUM_VERDICTS[0] if confirmed else ERRATUM_VERDICTS[1]


@dataclass
class Claim:
    """One row of ``claims.json``.

    ``values``/``verdict`` are the headline reading's; ``readings`` lists one
    ``{"reading", "label", "values", "verdict"}`` per reading that applies; ``robust`` is False when
    the verdict differs between readings; ``causes`` are the computed cause lines.
    """

    id: str
    claim: str
    metric: str
    values: dict[str, Any]
    threshold: str
    verdict: str
    detail: str = ""
    figures: list[str] = field(default_factory=list)
    kind: str = "claim"
    headline_reading: str = ""
    readings: list[dict[str, Any]] = field(default_factory=list)
    robust: bool = True
    causes: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}. Got {self.kind!r} instead.")
        allowed = VERDICTS if self.kind == "claim" else ERRATUM_VERDICTS
        if self.verdict not in allowed:
            raise ValueError(f"verdict must be one of {allowed} for a {self.kind}. Got {self.verdict!r} instead.")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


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


def _quote(claim_id: str, values: dict[str, Any]) -> str:
    keys = KEY_VALUES.get(claim_id, ())
    return ", ".join(f"{k} = {_num(values.get(k, float('nan')))}" for k in keys)


def cause_lines(c: Claim) -> list[str]:
    """The cause lines of a claim not (or partly) reproduced, computed from its readings.

    One line per better verdict: the readings under which the claim reaches it, each with the
    decisive numbers (:data:`KEY_VALUES`), e.g. ``reproduced with friction off (max_error_deg =
    0.069)``; if no reading does better, those numbers under every reading. Empty for a reproduced
    claim and for errata.
    """
    if c.kind != "claim" or c.verdict == VERDICTS[0]:
        return []
    h = _rank(c.verdict)
    lines = []
    for v in VERDICTS[:h]:
        better = [r for r in c.readings if r["verdict"] == v]
        if better:
            items = "; ".join(f"{r['label']} ({_quote(c.id, r['values'])})" for r in better)
            lines.append(f"{v} with {items}")
    if not lines:
        worded = [f"{r['label']}: {_quote(c.id, r['values'])}" for r in c.readings]
        lines.append(f"no reading does better than {c.verdict} (" + "; ".join(worded) + ")")
    return lines


def combine_readings(by_reading: dict[str, list[Claim]], readings: Any, *, headline: str) -> list[Claim]:
    """One Claim per id: the headline reading's, with every reading's values and verdict attached.

    Parameters
    ----------
    by_reading : dict
        Reading name to the claims computed under it (those that apply).
    readings : sequence of Reading
        In the order of the verdict matrix (``name``, ``label``).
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
                rows.append({"reading": r.name, "label": r.label, "values": c.values, "verdict": c.verdict})
        head.headline_reading = headline
        head.readings = rows
        head.robust = len({r["verdict"] for r in rows}) <= 1
        head.causes = cause_lines(head)
        out.append(head)
    return out


def md_cell(text: Any) -> str:
    """Text for a Markdown table cell: ``|`` escaped, newlines folded."""
    return str(text).replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def markdown_table(path: Any) -> str:
    """The claims table, in Markdown, from a ``claims.json`` written by ``mrafsc reproduce``.

    One row per claim: id, kind, the claim, the headline verdict, whether it is robust across the
    readings, and how many readings reproduce (confirm) it. Cell text has ``|`` escaped.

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
        "| claim | kind | statement | verdict (headline reading) | robust | readings that reproduce it |",
        "|---|---|---|---|---|---|",
    ]
    for c in claims:
        rs = c.get("readings", [])
        best = VERDICTS[0] if c.get("kind", "claim") == "claim" else ERRATUM_VERDICTS[0]
        n_ok = sum(r["verdict"] == best for r in rs)
        cells = [
            f"`{c['id']}`",
            c.get("kind", "claim"),
            c["claim"],
            f"**{c['verdict']}**",
            "yes" if c.get("robust", True) else "no",
            f"{n_ok} of {len(rs)}",
        ]
        lines.append("| " + " | ".join(md_cell(x) for x in cells) + " |")
    return "\n".join(lines) + "\n"
