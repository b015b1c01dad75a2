"""The Markdown/HTML report of ``mrafsc reproduce``, rendered from the summary and the combined claims.

Nothing here computes a verdict: the claims arrive with their verdict, margin, readings, flips and
spread (:mod:`mrafsc.experiments.claims`); the report lays them out, with the tuning, the baselines,
the boundary-layer sweep, every headline run, the deviations and the figures. Links are relative
(the report's folder holds its figures and a copy of ``deviations.md``).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_text
from .claims import Claim, margin_text, md_cell, spread_text

__all__ = ["write_report"]

_NAN = float("nan")


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items() if not isinstance(x, (list, dict)))
    return str(v)


def _row(*cells: Any) -> str:
    return "| " + " | ".join(md_cell(c) for c in cells) + " |"


def _sep(n: int) -> str:
    return "|" + "---|" * n


_SHORT = {
    "reproduced": "yes",
    "partly": "partly",
    "not reproduced": "no",
    "confirmed": "confirmed",
    "not confirmed": "not confirmed",
}


def _caption(name: str, summary: dict[str, Any]) -> str:
    from .figures import caption

    return caption(name, summary["cases"])


def _norm(v: Any) -> float:
    return float(np.linalg.norm(v)) if v is not None else _NAN


def _reinterpretations(summary: dict[str, Any]) -> list[str]:
    hr = summary.get("headline_rates", {})
    laws = summary.get("laws", {})
    ks = ", ".join(f"{name} k = {t['multiplier']:.3g}" for name, t in laws.items())
    c1 = summary["cases"].get("case1", {})
    return [
        "**Adaptive law.** Eq. (27) as printed is sign-wrong (see Errata). The headline uses `sign_fix`, "
        "eta |s| w sat(s/Phi) - mu eta |s| theta: the printed law with its s replaced by |s|, the only layer law "
        "here that tends to Eq. (26) as Phi -> 0. `saturated` (eta w sat(s/Phi), the library's default law), "
        "`gradient` (Eq. 26) and `deadzone` are readings; the printed law is run only for its erratum.",
        f"**Learning rates.** eta = k [1000, 300, 300] 1/s in normalized units, k from the one tuning protocol on "
        f"the held-out motion (headline k = {hr.get('multiplier', float('nan')):.4g}; {ks}). The paper's "
        "eta = 0.01 does nothing in these units (theta reaches 0.02 in 12 s).",
        "**Boundary-layer width.** The printed Phi = 0.1 in normalized units in the headline (the layer "
        "|s| < Phi S); Phi = 0.3 is a reading.",
        "**Normalization.** s_j is divided by S = 0.3 rad/s and clipped to [-1, 1] before the rule base and the "
        "law; the fuzzy output is scaled by 5 V per unit (theta_max = 2 gives the drives' 10 V).",
        "**Projection (a deviation).** The paper has no projection step (its Fig. 7 axis reaches +-10 against "
        "theta_max = 2), so the headline has none; projection onto |theta_kj| <= theta_max after every step "
        "(Eq. 17's box) is the reading `projection_on`.",
        "**Without boundary layer.** Eq. (26), the law the paper derives before adding the layer, at the same "
        "learning rates as the run with the layer; the law's own Phi -> 0 limit (Phi = 0.001; a relay for "
        "`saturated`) is the reading `without_limit`.",
        "**End-effector point.** The wrist centre (the first three PUMA 560 joints place it; the wrist is locked "
        "at 0); the 10 kg payload is a point 0.1 m beyond it.",
        f"**Case 2's horizon.** The paper's 12 s; the long horizon "
        f"({summary['cases'].get('case2', {}).get('long_duration', 60):g} s) is a reading.",
        "**The SISO-based controller's rule base.** Joint j has its own rule base over its own s_j only (3 rules, "
        "3 per joint in all, against the MIMO controller's 27 over all three s); the coupling acts on it as a "
        "disturbance. The paper does not print it.",
        "**Metric window.** Errors, chattering and saturation are measured after a 2 s start-up transient (the "
        "paper's figures start at 0); the start-up error is reported beside them. Case 3A compares 2-8 s with "
        "8-12 s (its runs' metrics are after 8 s).",
        f"**Speed.** The printed motions exceed the PUMA 560's drives; they run at {c1.get('time_scale', '?')} "
        "(cases 1, 2), {s3a} (3A) and {s3b} (3B) of the printed speed; the fastest feasible speed is a reading.".format(
            s3a=summary["cases"].get("case3a", {}).get("time_scale", "?"),
            s3b=summary["cases"].get("case3b", {}).get("time_scale", "?"),
        ),
        "**Plant.** The paper's 5-DOF arm is replaced by the first three PUMA 560 joints with Robotics Toolbox's "
        "viscous and asymmetric Coulomb friction (smoothed over 0.05 rad/s); friction halved and off are readings.",
    ]


def _tuning_table(L: list[str], tuned: dict[str, dict[str, Any]]) -> None:
    L.append(_row("controller", "gain family", "chosen k", "RMS error (deg)", "power > 20 Hz", "grid (k: RMS / HF)"))
    L.append(_sep(6))
    for t in tuned.values():
        grid = ", ".join(f"{h[0]:.3g}: {h[1]:.3g}/{h[2]:.2f}" for h in t["history"])
        L.append(
            _row(
                t["label"],
                t["gains"],
                f"{t['multiplier']:.3g}" + ("" if t["feasible"] else " (every k chatters or diverges)"),
                f"{t['rms_deg']:.3g}",
                f"{t['hf_max']:.3f}",
                grid,
            )
        )


def _run_cells(m: dict[str, Any]) -> list[str]:
    return [
        _fmt(m["rms_error_deg"]),
        _fmt(m["max_error_deg"]),
        _fmt(m.get("startup_max_error_deg", "")),
        _fmt(m["ee_rms_error_mm"]),
        _fmt(m["chattering_tv"]),
        _fmt(m["chattering_hf_fraction"]),
        _fmt(m.get("command_peak_ratio", "")),
        f"{m['near_limit_fraction']:.3f}" if "near_limit_fraction" in m else "",
    ]


_RUN_HEAD = (
    "RMS error (deg)",
    "max error (deg)",
    "start-up max error (deg)",
    "EE RMS x, y, z (mm)",
    "chattering TV (V/s)",
    "power > 20 Hz",
    "peak command / limit",
    "time at >= 98 % of limit",
)


def _markdown(summary: dict[str, Any], claims: list[Claim], figs: list[Path]) -> str:
    L: list[str] = []
    readings = summary.get("readings", [])
    tm = summary.get("timing", {})
    ordinary = [c for c in claims if c.kind == "claim"]
    errata = [c for c in claims if c.kind == "erratum"]
    L.append("# mrafsc reproduce: Chiou & Huang (2004) on a simulated PUMA 560\n")
    L.append(
        f"Wall time {summary['wall_time_s']:.1f} s on {summary.get('workers', 1)} worker processes, "
        f"{tm.get('n_runs', '?')} runs{' (quick mode: shortened runs, fewer readings)' if summary['quick'] else ''}. "
        f"Every verdict below is computed from the measured numbers against the stated threshold, under "
        f"{len(readings)} readings (the headline, {summary.get('n_single', '?')} single-factor changes and "
        f"{summary.get('n_pairs', '?')} pairs of factor changes) and over {len(summary.get('perturbations', []))} "
        "perturbations of the headline.\n"
    )
    hf = summary.get("headline_factors", {})
    L.append(
        "**Headline reading:** " + ", ".join(f"{k} {v}" for k, v in hf.items()) + ". It is the reading closest to "
        "the printed text: the minimal sign fix of Eq. (27), which tends to Eq. (26) as Phi -> 0, as the paper's "
        "with/without-layer comparison presupposes, Eq. (26) as 'without', the printed Phi = 0.1, no projection. "
        "The case files carry it: `mrafsc run case1` runs the headline's case 1, and "
        "`mrafsc run case1 --reading NAME` any reading of the matrix below.\n"
    )
    ch = summary.get("checks", {})
    rc = ch.get("run_case1", {})
    if rc:
        rms = ", ".join(f"{v:.4f}" for v in rc["rms_error_deg"])
        mx = ", ".join(f"{v:.4f}" for v in rc["max_error_deg"])
        L.append(
            f"- `mrafsc run case1`{' (quick settings)' if summary['quick'] else ''}: RMS joint error [{rms}] deg, "
            f"max [{mx}] deg; the headline's case 1 run below is "
            + (
                "**identical** (every digit)."
                if rc["equal"]
                else "**not identical**: the report's headline is not the case file's."
            )
        )
    cf = ch.get("case_files", {})
    if cf:
        bad = [n for n, v in cf.items() if not v["matches"]]
        L.append(
            "- The case files' law, Phi, projection and learning rates "
            + (
                "equal the headline's and the tuning protocol's pick."
                if not bad
                else f"**differ** from the protocol's pick in {', '.join(bad)}; the readings use the protocol's."
            )
        )
    hm = summary.get("metrics", {}).get("case1", {}).get("with_layer", {})
    if "chattering_hf_fraction" in hm:
        h = max(hm["chattering_hf_fraction"])
        L.append(
            f"- The headline law at the printed Phi = 0.1 {'does not chatter' if h <= 0.1 else '**chatters**'} on "
            f"case 1 (largest fraction of command power above 20 Hz {h:.3f}; the criterion is 0.10).\n"
        )
    L.append("## Claims (headline reading)\n")
    L.append(
        "*margin*: the decisive value against the nearest threshold whose crossing changes the verdict; "
        "*flips*: readings (single factors and pairs) whose verdict differs from the headline's; *spread*: the "
        f"decisive value and the verdicts over the perturbations ({summary.get('spread_set', '')}).\n"
    )
    L.append(_row("id", "claim", "verdict", "margin", "readings that flip it", "spread"))
    L.append(_sep(6))
    for c in ordinary:
        L.append(
            _row(
                c.id,
                c.claim,
                f"**{c.verdict}**",
                margin_text(c.margin),
                f"{len(c.flips)} of {len(c.readings)}",
                spread_text(c.spread),
            )
        )
    L.append("")
    L.append("### Metrics, values and thresholds\n")
    L.append(_row("id", "metric", "values (headline)", "threshold", "where the threshold comes from"))
    L.append(_sep(5))
    for c in claims:
        L.append(_row(c.id, c.metric, _fmt(c.values), c.threshold, c.threshold_source))
    L.append("")
    L.append("### Why a claim is not, or only partly, reproduced (computed from the readings run)\n")
    for c in ordinary:
        for line in c.causes:
            L.append(f"- *{c.id}* ({c.verdict}): {line}")
    for c in claims:
        if c.detail:
            L.append(f"- *{c.id}*, note: {c.detail}")
        if c.spread.get("within"):
            L.append(
                f"- *{c.id}*: its threshold lies within its spread over the perturbations ({spread_text(c.spread)}): "
                "one run does not settle this verdict."
            )
    L.append("\n### Readings that flip a verdict\n")
    for c in claims:
        if not c.flips:
            L.append(f"- *{c.id}* ({c.verdict}): no reading flips it ({len(c.readings)} run).")
            continue
        items = "; ".join(f"{f['reading']}: {f['verdict']}" for f in c.flips)
        L.append(f"- *{c.id}* ({c.verdict}): {len(c.flips)} of {len(c.readings)}: {items}")
    L.append("\n## Errata\n")
    L.append(
        "A printed statement the reproduction finds wrong; *confirmed* means the computation agrees that it is wrong.\n"
    )
    L.append(_row("id", "erratum", "metric", "values", "threshold", "verdict"))
    L.append(_sep(6))
    for c in errata:
        L.append(_row(c.id, c.claim, c.metric, _fmt(c.values), c.threshold, f"**{c.verdict}**"))
    L.append("")
    for c in errata:
        if c.detail:
            L.append(f"- *{c.id}*: {c.detail}")
    L.append("\n## Verdict matrix (readings x claims)\n")
    L.append(
        "yes = reproduced, partly, no = not reproduced; errata: confirmed / not confirmed; n/a = the claim does "
        "not apply under the reading (e.g. the layer claims under Eq. 26, which has no layer). Row 1 is the "
        "headline; a reading's name lists the levels it changes, joined by +.\n"
    )
    L.append(_row("reading", *[c.id for c in claims]))
    L.append(_sep(len(claims) + 1))
    for r in readings:
        cells = []
        for c in claims:
            v = next((x["verdict"] for x in c.readings if x["reading"] == r["name"]), None)
            cells.append("n/a" if v is None else _SHORT[v] + ("" if v == c.verdict else " *"))
        L.append(_row(r["name"], *cells))
    L.append("\n(* the verdict differs from the headline's.)\n")
    L.append("## Spread over the perturbations\n")
    L.append(f"The set: {summary.get('spread_set', '')}.\n")
    L.append(_row("id", "decisive value", "headline", "min", "max", "mean +- std", "verdicts", "threshold within"))
    L.append(_sep(8))
    for c in claims:
        s = c.spread
        if not s.get("n"):
            L.append(_row(c.id, "-", "-", "-", "-", "-", "no runs (algebra)", "-"))
            continue
        counts = ", ".join(f"{n} {v}" for v, n in s["verdicts"].items())
        L.append(
            _row(
                c.id,
                s["key"] or "-",
                _fmt(c.margin.get("value")),
                _fmt(s["min"]),
                _fmt(s["max"]),
                f"{_fmt(s['mean'])} +- {_fmt(s['std'])}",
                counts,
                "yes" if s["within"] else "no",
            )
        )
    L.append("\n## Tuning: one protocol, one budget, for every controller\n")
    bt = summary.get("baseline_tuning", {})
    first = next(iter(summary.get("laws", {}).values()), None)
    if first:
        L.append(f"**Protocol:** {first['protocol']}. Budget: {first['budget']} runs per controller.\n")
    _tuning_table(L, {**summary.get("laws", {}), **bt})
    L.append("\n## Baselines against the MRAFSC (same plant, drives, encoders; gains by the same protocol)\n")
    L.append(
        "The model-based baselines are fielded with the nominal model and a stated model error: every inertial "
        "parameter and the friction 30 % low (M_hat = 0.7 M, N_hat = 0.7 N, friction fed forward at 0.7); their "
        "oracle versions (the plant's exact rigid body and friction) are tuned the same way and shown apart.\n"
    )
    for cmp_ in summary.get("comparison", []):
        if cmp_["beaten_by"]:
            names = "; ".join(f"{b['label']} ({b['rms_deg']:.4g} deg)" for b in cmp_["beaten_by"])
            L.append(
                f"- **{cmp_['case']}: a tuned baseline beats the MRAFSC** (RMS error {cmp_['mrafsc_rms_deg']:.4g} deg, "
                f"norm over joints): {names}."
            )
        else:
            L.append(
                f"- {cmp_['case']}: no tuned baseline beats the MRAFSC (RMS error {cmp_['mrafsc_rms_deg']:.4g} deg, "
                "norm over joints) without chattering."
            )
    L.append("")
    L.append(_row("case", "controller", "k", *_RUN_HEAD, "engine"))
    L.append(_sep(4 + len(_RUN_HEAD)))
    hm_all = summary.get("metrics", {})
    for case, variant in (("case1", "with_layer"), ("case3a", "mimo"), ("case3b", "mimo_payload")):
        m = hm_all.get(case, {}).get(variant)
        if m and "rms_error_deg" in m:
            k = summary.get("headline_rates", {}).get("multiplier", _NAN)
            L.append(_row(case, "MRAFSC (headline)", f"{k:.3g}", *_run_cells(m), m.get("engine", "")))
        for r in summary.get("baselines", []):
            if r["case"] != case:
                continue
            if "diverged" in r:
                L.append(_row(case, r["label"], f"{r['multiplier']:.3g}", f"diverged: {r['diverged']}", *[""] * 8))
                continue
            L.append(_row(case, r["label"], f"{r['multiplier']:.3g}", *_run_cells(r), r.get("engine", "")))
    ps = summary.get("phi_sweep", {})
    if ps.get("rows"):
        L.append("\n## Boundary-layer sweep (case 1, headline law and rates)\n")
        L.append(
            "The paper's trade-off, a smoother command for a larger error, as Phi grows. Eq. (26) is the run "
            "without the layer.\n"
        )
        L.append(_row("Phi", "RMS error (deg, norm)", "max error (deg)", "chattering TV (V/s)", "power > 20 Hz"))
        L.append(_sep(5))
        for r in ps["rows"]:
            if "diverged" in r:
                L.append(_row(f"{r['Phi']:g}", f"diverged: {r['diverged']}", "", "", ""))
            else:
                L.append(
                    _row(
                        f"{r['Phi']:g}", _fmt(r["rms_deg"]), _fmt(r["max_error_deg"]), _fmt(r["tv"]), _fmt(r["hf_max"])
                    )
                )
        e = ps.get("eq26", {})
        if e:
            L.append(_row("Eq. (26)", _fmt(e["rms_deg"]), "", _fmt(e["tv"]), _fmt(e["hf_max"])))
    L.append("\n## Reinterpretations\n")
    link = summary.get("deviations_link")
    where = f"[deviations.md]({link})" if link else "`docs/deviations.md` in the repository"
    L.append(f"Every departure from the printed paper, with its reason, is in {where}. In short:\n")
    for item in _reinterpretations(summary):
        L.append(f"- {item}")
    speeds = summary.get("speeds", {})
    if speeds:
        L.append(
            "\n**Fastest feasible speed** (peak torque of the motion, inverse dynamics with friction and "
            "payload, at most the drives' limits; bisection between the shipped and the printed speed):\n"
        )
        L.append(_row("case", "shipped scale", "fastest scale", "peak torque / limit"))
        L.append(_sep(4))
        for name, sp in speeds.items():
            L.append(_row(name, _fmt(sp["shipped_time_scale"]), f"{sp['time_scale']:.3f}", f"{sp['ratio']:.3f}"))
    L.append("\n## Scaling into the PUMA 560's envelope\n")
    L.append(_row("case", "printed omega (rad/s)", "time scale", "home pose (rad)", "description"))
    L.append(_sep(5))
    for name, meta in summary["cases"].items():
        L.append(
            _row(
                name,
                meta.get("paper_omega", ""),
                meta.get("time_scale", ""),
                _fmt(meta.get("home", "")),
                meta.get("description", ""),
            )
        )
    L.append("\n## Runs (headline reading)\n")
    L.append(
        "*peak command / limit*: the largest |command| over the limit per joint; *time at >= 98 % of limit*: the "
        "fraction of samples at which some joint's command is within 2 % of its limit (the MRAFSC's own output "
        "bound, theta_max times the output gain, equals the drives' 10 V, so its command reaches the limit only "
        "when every firing consequent is at theta_max); *torque needed / limit*: the desired motion's peak torque "
        "(inverse dynamics) over the drives' limit.\n"
    )
    L.append(_row("case", "variant", *_RUN_HEAD, "max theta", "torque needed / limit"))
    L.append(_sep(12))
    for case, vs in summary["metrics"].items():
        for v, m in vs.items():
            if "diverged" in m:
                L.append(_row(case, v, f"diverged: {m['diverged']}", *[""] * 9))
                continue
            L.append(_row(case, v, *_run_cells(m), f"{m['theta_max_abs']:.3g}", _fmt(m.get("feasibility_ratio", ""))))
    t = summary.get("tuning_case3a") or {}
    if "siso_history" in t:
        L.append(
            f"\nCase 3A tuning (first phase, {t['window_s']} s, {t['error_metric']}): learning-rate multipliers "
            f"SISO-based {t['siso_eta_multiplier']:.4g} (error {t['siso_error']:.4g} mm), MIMO "
            f"{t['mimo_eta_multiplier']:.4g} (error {t['mimo_error']:.4g} mm); the {t['tuned']} controller was "
            f"tuned to the other's error (mismatch {100 * t['mismatch']:.1f} %). The same multipliers are used in "
            "case 3B. Scan: " + ", ".join(f"SISO k = {k:.3g}: {e:.3g} mm" for k, e in t["siso_history"]) + ".\n"
        )
    if summary.get("as_printed"):
        L.append("\n## As printed (infeasible on the PUMA 560)\n")
        for r in summary["as_printed"]:
            if "diverged" in r:
                L.append(f"- {r['case']}: diverged: {r['diverged']}")
                continue
            L.append(
                f"- {r['case']}: torque needed / limit {_fmt(r.get('feasibility_ratio'))}, peak command / limit "
                f"{_fmt(r.get('command_peak_ratio'))}, time at >= 98 % of the limit "
                f"{r.get('near_limit_fraction', float('nan')):.3f}, within joint limits: "
                f"{r.get('trajectory_within_joint_limits')}, RMS error {_fmt(r.get('rms_error_deg'))} deg"
            )
    L.append("\n## Figures\n")
    L.append("Drawn from the headline reading's runs (the `_long` figures from the long-horizon reading's).\n")
    for p in figs:
        if p.suffix == ".png":
            L.append(f"![{p.stem}]({p.name})\n")
            L.append(f"*{p.stem}*: {_caption(p.stem, summary)}\n")
    for p in figs:
        if p.suffix == ".gif":
            L.append("\n## Animation\n")
            L.append(f"![{p.stem}]({p.name})\n")
            L.append(
                f"*{p.stem}*: the arm (stick figure from the forward kinematics) following its reference, "
                "desired end-effector path dashed, actual solid, and the end-effector error in mm below "
                "(`mrafsc animate` draws any saved run).\n"
            )
    return "\n".join(L) + "\n"


def _split_row(line: str) -> list[str]:
    """Cells of a Markdown table row, split on unescaped ``|`` and unescaped."""
    cells, cur, i = [], [], 0
    body = line.strip()
    body = body[1:] if body.startswith("|") else body
    body = body[:-1] if body.endswith("|") and not body.endswith("\\|") else body
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body):
            cur.append(body[i + 1])
            i += 2
            continue
        if ch == "|":
            cells.append("".join(cur).strip())
            cur = []
        else:
            cur.append(ch)
        i += 1
    cells.append("".join(cur).strip())
    return cells


def _inline(text: str) -> str:
    """Escaped HTML of one line with **bold**, *emphasis*, `code` and [links](url)."""
    import re

    out = html.escape(text, quote=False)
    out = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", lambda m: f'<a href="{m.group(2)}">{m.group(1)}</a>', out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)
    out = re.sub(r"(?<![*\w])\*([^*]+)\*(?![*\w])", r"<i>\1</i>", out)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return out


_CELL_CLASS = {
    "yes": "ok",
    "reproduced": "ok",
    "confirmed": "ok",
    "partly": "part",
    "no": "bad",
    "not reproduced": "bad",
    "not confirmed": "bad",
}


def _td(cell: str) -> str:
    """A table cell; a verdict cell (yes / partly / no, confirmed / not confirmed) is coloured."""
    cls = _CELL_CLASS.get(cell.replace("**", "").strip())
    return f"<td class='{cls}'>{_inline(cell)}</td>" if cls else f"<td>{_inline(cell)}</td>"


def _html(md: str, out: Path) -> str:
    """A small, dependency-free Markdown-to-HTML rendering with the PNGs embedded.

    Every table row has as many cells as its header (a row with fewer is padded, one with more is
    an error: the Markdown escaped its ``|``).
    """
    body: list[str] = []
    n_head = 0
    in_table = False
    for line in md.splitlines():
        if line.startswith("|"):
            cells = _split_row(line)
            if all(c and set(c) <= {"-"} for c in cells):
                continue
            if not in_table:
                body.append("<table>")
                in_table = True
                n_head = len(cells)
                body.append("<tr>" + "".join(f"<th>{_inline(c)}</th>" for c in cells) + "</tr>")
            else:
                if len(cells) > n_head:
                    raise ValueError(f"A table row has {len(cells)} cells, its header {n_head}: {line!r}")
                cells += [""] * (n_head - len(cells))
                body.append("<tr>" + "".join(_td(c) for c in cells) + "</tr>")
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("!["):
            name = line[line.index("(") + 1 : line.index(")")]
            data = base64.b64encode((out / name).read_bytes()).decode()
            mime = "image/gif" if name.endswith(".gif") else "image/png"
            body.append(f'<figure><img src="data:{mime};base64,{data}" alt="{html.escape(name)}"/></figure>')
        elif line.startswith("### "):
            body.append(f"<h3>{_inline(line[4:])}</h3>")
        elif line.startswith("## "):
            body.append(f"<h2>{_inline(line[3:])}</h2>")
        elif line.startswith("# "):
            body.append(f"<h1>{_inline(line[2:])}</h1>")
        elif line.startswith("- "):
            body.append(f"<p class='item'>&bull; {_inline(line[2:])}</p>")
        elif line.strip():
            body.append(f"<p>{_inline(line)}</p>")
    if in_table:
        body.append("</table>")
    style = (
        "body{font-family:sans-serif;max-width:1250px;margin:auto;padding:0 12px}"
        "table{border-collapse:collapse;font-size:12px;margin:6px 0}"
        "td,th{border:1px solid #bbb;padding:3px 6px;vertical-align:top}th{background:#eee}"
        "img{max-width:100%}p.item{margin:3px 0 3px 12px}code{font-size:90%}"
        "td.ok{background:#dff0d8}td.part{background:#fcf8e3}td.bad{background:#f2dede}"
    )
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>mrafsc report</title><style>{style}</style>"
        f"</head><body>{''.join(body)}</body></html>\n"
    )


def write_report(out: Path, summary: dict[str, Any], claims: list[Claim], figs: list[Path]) -> None:
    """Write ``report.md`` and ``report.html`` (figures embedded) atomically."""
    md = _markdown(summary, claims, figs)
    atomic_write_text(out / "report.md", md)
    atomic_write_text(out / "report.html", _html(md, out))
