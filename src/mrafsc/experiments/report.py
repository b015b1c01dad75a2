"""Claims computed from the reproduced runs, and the Markdown/HTML report."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_text
from ..simulation import SimulationResult
from .claims import Claim, drift_rate, ee_rms_mm, erratum_verdict, md_cell, verdict, worst

__all__ = ["compute_claims", "write_report", "claim_boundary_layer_chattering"]

_NAN = float("nan")


def _sum(m: dict[str, Any] | None, key: str) -> float:
    if not m or key not in m:
        return _NAN
    return float(np.sum(m[key]))


def _norm(m: dict[str, Any] | None, key: str) -> float:
    if not m or key not in m:
        return _NAN
    return float(np.linalg.norm(m[key]))


def _ratio(a: float, b: float) -> float:
    return a / b if np.isfinite(a) and np.isfinite(b) and b > 0 else _NAN


def claim_boundary_layer_chattering(tv_with: float, tv_without: float) -> Claim:
    r = _ratio(tv_without, tv_with)
    return Claim(
        "boundary_layer_chattering",
        "The boundary layer attenuates the chattering of the control input (Figs. 5, 6).",
        "total variation of the command, summed over joints (V/s): without / with",
        {"tv_with_layer": tv_with, "tv_without_layer": tv_without, "ratio": r},
        "reproduced if ratio >= 2, partly if >= 1.2",
        verdict(r, reproduced=2.0, partly=1.2),
        figures=["fig06"],
    )


def claim_boundary_layer_cost(rms_with: float, rms_without: float) -> Claim:
    r = _ratio(rms_with, rms_without)
    return Claim(
        "boundary_layer_cost",
        "The boundary layer costs some tracking accuracy (Fig. 5).",
        "norm of the per-joint RMS error (deg): with / without the layer",
        {"rms_with_layer_deg": rms_with, "rms_without_layer_deg": rms_without, "ratio": r},
        "reproduced if ratio >= 1.05 (a visible cost), partly if >= 0.95 (no measurable change)",
        verdict(r, reproduced=1.05, partly=0.95),
        figures=["fig05"],
    )


def claim_emod_bounded(
    drift_with: float, drift_without: float, *, diverged_without: bool = False, detail: str = ""
) -> Claim:
    """theta's drift with / without e-modification (projection off). A run without e-modification
    that diverged counts as unbounded drift; a missing run gives NaN (not reproduced)."""
    if diverged_without and np.isfinite(drift_with):
        r = float("inf")
    elif np.isfinite(drift_with):
        r = _ratio(drift_without, max(abs(drift_with), 1e-4))
    else:
        r = _NAN
    return Claim(
        "emod_bounded",
        "With e-modification the consequents stay bounded; without it they drift (Fig. 7).",
        "drift of ||theta||_F over the second half of the run, projection off (1/s): without / max(|with|, 1e-4)",
        {
            "drift_with_emod": drift_with,
            "drift_without_emod": drift_without,
            "ratio": r,
            "diverged_without": diverged_without,
        },
        "reproduced if ratio >= 5, partly if >= 1",
        verdict(r, reproduced=5.0, partly=1.0),
        detail,
        figures=["fig07"],
    )


def claim_emod_tracking(rms_with: float, rms_without: float, tv_with: float, tv_without: float) -> Claim:
    """Both parts of the claim: worse tracking (RMS ratio) and chattering (TV ratio)."""
    r = _ratio(rms_without, rms_with)
    r_tv = _ratio(tv_without, tv_with)
    v = worst(verdict(r, reproduced=1.2, partly=1.0), verdict(r_tv, reproduced=2.0, partly=1.2))
    return Claim(
        "emod_tracking",
        "Without e-modification the tracking is worse and the input chatters (Figs. 8, 9).",
        "projection on, without / with e-modification: RMS error ratio (norm of per-joint RMS) and "
        "command total-variation ratio (sum over joints)",
        {
            "rms_with_deg": rms_with,
            "rms_without_deg": rms_without,
            "ratio": r,
            "tv_with": tv_with,
            "tv_without": tv_without,
            "tv_ratio": r_tv,
        },
        "the weaker of: RMS ratio reproduced if >= 1.2, partly if >= 1.0; TV ratio reproduced if >= 2, "
        "partly if >= 1.2",
        v,
        figures=["fig08", "fig09"],
    )


def claim_speed(d_mimo: float, d_siso: float, values: dict[str, Any], mismatch: float = 0.0) -> Claim:
    """Degradation after the speed switch. The comparison needs equal first-phase errors: a
    tuning mismatch above 5 % makes the claim untestable (not reproduced)."""
    r = _ratio(d_siso, d_mimo)
    v = verdict(r, reproduced=1.2, partly=1.0)
    detail = ""
    if not (mismatch <= 0.05):
        v = "not reproduced"
        detail = f"the equal-error tuning failed (first-phase errors differ by {100 * mismatch:.1f} %)"
    return Claim(
        "mimo_speed_doubling",
        "When the speed doubles, the MIMO MRAFSC's error varies less than the "
        "SISO-based controller's, both tuned to equal errors first (Figs. 10, 11).",
        "degradation d = end-effector RMS error after / before the switch; ratio d_siso / d_mimo",
        {**values, "d_mimo": d_mimo, "d_siso": d_siso, "ratio": r, "tuning_mismatch": mismatch},
        "reproduced if ratio >= 1.2, partly if >= 1.0, and first-phase errors within 5 %",
        v,
        detail,
        figures=["fig10", "fig11"],
    )


def claim_payload(r_mimo: float, r_siso: float, hf_max: dict[str, float] | None = None) -> list[Claim]:
    """Payload degradation of both controllers. A compared run whose command chatters (more than
    10 % of its power above 20 Hz) makes the comparison about chattering, not the payload: the
    claims that use it are then not reproduced."""
    hf_max = hf_max or {}
    chatter = sorted(k for k, v in hf_max.items() if v > 0.1)
    r = _ratio(r_siso, r_mimo)
    v_vs = verdict(r, reproduced=1.5, partly=1.1)
    v_holds = verdict(r_mimo, reproduced=1.25, partly=1.5, higher_is_better=False)
    note = f"chattering run(s): {', '.join(chatter)} (power above 20 Hz > 10 %)" if chatter else ""
    if chatter:
        v_vs = "not reproduced"
        if any(k.startswith("mimo") for k in chatter):
            v_holds = "not reproduced"
    return [
        Claim(
            "mimo_payload_vs_siso",
            "Under a 10 kg payload the SISO-based controller degrades more than the MIMO MRAFSC (Figs. 12, 13).",
            "payload degradation r = end-effector RMS with / without 10 kg; ratio r_siso / r_mimo",
            {"r_mimo": r_mimo, "r_siso": r_siso, "ratio": r, **{f"hf_{k}": v for k, v in hf_max.items()}},
            "reproduced if ratio >= 1.5, partly if >= 1.1, and no compared run chatters",
            v_vs,
            note,
            figures=["fig12", "fig13"],
        ),
        Claim(
            "mimo_payload_holds",
            "The MIMO MRAFSC holds its accuracy under the 10 kg payload (Fig. 12).",
            "r_mimo = end-effector RMS error with / without the payload",
            {"r_mimo": r_mimo},
            "reproduced if r_mimo <= 1.25, partly if <= 1.5",
            v_holds,
            figures=["fig12"],
        ),
    ]


def claim_accuracy(max_err_deg: float, time_scale: float | None = None) -> Claim:
    return Claim(
        "fig5_accuracy",
        "The MRAFSC tracks the case-1 motion within about +-0.1 deg (Fig. 5).",
        "largest |q_d - q| over joints after the transient, with boundary layer (deg)",
        {"max_error_deg": max_err_deg},
        "reproduced if <= 0.15 deg, partly if <= 0.5 deg",
        verdict(max_err_deg, reproduced=0.15, partly=0.5, higher_is_better=False),
        f"on the PUMA 560 at {time_scale if time_scale is not None else '?'} of the printed speed (the printed "
        "one exceeds its drives)",
        ["fig05"],
    )


def claim_error_bound(max_e_rad: float, layer_rad: float, ellipse: dict[str, Any]) -> Claim:
    """The testable part of the Sec. 2.3 bound: |e| <= Phi S / beta, the boundary-layer term, with the
    case's own Phi, S and beta. The ellipse term needs the approximation error eps and a bound on G,
    which the paper does not give; it is reported (with assumed values) but not used for the verdict."""
    r = _ratio(max_e_rad, layer_rad)
    return Claim(
        "guaranteed_bound",
        "The tracking error converges into the boundary-layer part of the guaranteed bound, "
        "|e| <= Phi / beta (Sec. 2.3, Fig. 2).",
        "largest |e| = |q_m - q| over joints after the transient / (Phi S / beta) with case 1's Phi, S, beta",
        {"max_error_rad": max_e_rad, "layer_bound_rad": layer_rad, "ratio": r, **ellipse},
        "reproduced if ratio <= 1, partly if <= 2",
        verdict(r, reproduced=1.0, partly=2.0, higher_is_better=False),
        "the ellipse part phi sqrt((P^-1)_11) of Eq. (30) is not testable here: the paper gives neither eps "
        "nor a bound on G; with the assumed eps = 0.1, |sum g| <= 1 it is the value shown, dominated by the "
        "e-modification term 2 mu ||c|| m theta_max^2",
    )


def claim_p11() -> Claim:
    """Erratum: the printed P11 range against the one computed from Eq. (35)."""
    from ..theory import PAPER_PRINTED_P11_RANGE, admissible_P11_range, companion_realization

    A, b, c = companion_realization((1.0, 10.0), (1.0, 40.0, 400.0))
    lo, hi = admissible_P11_range(A, b, c)
    plo, phi_ = PAPER_PRINTED_P11_RANGE
    matches = int(abs(plo - lo) <= 0.01 * abs(lo)) + int(abs(phi_ - hi) <= 0.01 * abs(hi))
    return Claim(
        "erratum_P11_range",
        "Erratum: the printed range 107.2 < P11 < 907.2 for Q > 0 (Sec. 3, Eq. 36) is not the one Eq. (35) gives.",
        "printed bounds that match the computed range within 1 % (of 2)",
        {"computed": [lo, hi], "printed": [plo, phi_], "matches": matches},
        "confirmed if fewer than 2 printed bounds match",
        erratum_verdict(matches < 2),
        f"computed from Eq. (35): P11 in ({lo:.2f}, {hi:.2f}) = 800 -+ sqrt(480000); the printed upper "
        "bound 907.2 = 800 + 107.2 looks like a slip; P11 = 1000 still gives P, Q > 0",
        kind="erratum",
    )


def claim_eq27(printed: dict[str, Any]) -> Claim:
    """Erratum: Eq. (27) as printed runs away (a diverged run counts as an unbounded error)."""
    mx = float(np.max(printed["max_error_deg"])) if "max_error_deg" in printed else float("inf")
    return Claim(
        "erratum_eq27_sign",
        "Erratum: Eq. (27) as printed, eta s w sat(s/Phi) - mu eta |s| theta, is not a stable adaptive law "
        "(its first term never changes sign).",
        "largest joint error in a 3 s case-1 run with the printed law (deg)",
        {"max_error_deg": mx, "theta_max_abs": printed.get("theta_max_abs", _NAN)},
        "confirmed if the largest error exceeds 5 deg (or the run diverges)",
        erratum_verdict(not (mx <= 5.0)),
        "s sat(s/Phi) >= 0, so the first term pushes every consequent up whatever the error's sign; "
        "the sign-correct readings are the laws sign_fix, saturated and deadzone",
        kind="erratum",
    )


def compute_claims(
    results: dict[str, dict[str, SimulationResult]],
    metrics: dict[str, dict[str, dict[str, Any]]],
    *,
    tuning: dict[str, Any],
    printed: dict[str, Any],
    switch: float,
    duration: float,
    case1: Any = None,
    time_scale: float | None = None,
) -> list[Claim]:
    """Every claim of the paper, from the runs of one reading (:func:`mrafsc.experiments.reproduce.evaluate_reading`).

    ``time_scale`` (the motion's speed relative to the printed one) defaults to case 1's.
    """
    m1, m2, m3b = metrics.get("case1", {}), metrics.get("case2", {}), metrics.get("case3b", {})
    claims = [
        claim_boundary_layer_chattering(
            _sum(m1.get("with_layer"), "chattering_tv"), _sum(m1.get("without_layer"), "chattering_tv")
        ),
        claim_boundary_layer_cost(
            _norm(m1.get("with_layer"), "rms_error_deg"), _norm(m1.get("without_layer"), "rms_error_deg")
        ),
    ]
    r2 = results.get("case2", {})

    def drift(v: str) -> float:
        r = r2.get(v)
        return _NAN if r is None else drift_rate(r.t, r.theta_norm, 0.5 * r.t[-1])

    det = "; ".join(f"{v}: {m2[v]['diverged']}" for v in m2 if "diverged" in m2[v])
    claims.append(
        claim_emod_bounded(
            drift("emod_no_projection"),
            drift("no_emod_no_projection"),
            diverged_without="diverged" in m2.get("no_emod_no_projection", {}),
            detail=det,
        )
    )
    claims.append(
        claim_emod_tracking(
            _norm(m2.get("emod_projection"), "rms_error_deg"),
            _norm(m2.get("no_emod_projection"), "rms_error_deg"),
            _sum(m2.get("emod_projection"), "chattering_tv"),
            _sum(m2.get("no_emod_projection"), "chattering_tv"),
        )
    )
    r3 = results.get("case3a", {})
    w0, w1 = tuning["window_s"]
    d = {}
    vals: dict[str, Any] = {
        "siso_eta_multiplier": tuning["siso_eta_multiplier"],
        "mimo_eta_multiplier": tuning["mimo_eta_multiplier"],
    }
    for v in ("mimo", "siso"):
        if v in r3:
            before = ee_rms_mm(r3[v], w0, switch)
            after = ee_rms_mm(r3[v], switch, duration + 1)
            d[v] = _ratio(after, before)
            vals[f"{v}_ee_rms_before_mm"], vals[f"{v}_ee_rms_after_mm"] = before, after
    claims.append(
        claim_speed(d.get("mimo", _NAN), d.get("siso", _NAN), vals, mismatch=float(tuning.get("mismatch", _NAN)))
    )

    def ee(v: str) -> float:
        return _norm(m3b.get(v), "ee_rms_error_mm")

    hf = {v: float(np.nanmax(m3b[v]["chattering_hf_fraction"])) for v in m3b if "chattering_hf_fraction" in m3b[v]}
    claims += claim_payload(
        _ratio(ee("mimo_payload"), ee("mimo_no_payload")),
        _ratio(ee("siso_payload"), ee("siso_no_payload")),
        hf,
    )
    meta1 = case1.meta if case1 is not None else {}
    w1 = m1.get("with_layer", {})
    claims.append(
        claim_accuracy(
            float(np.max(w1["max_error_deg"])) if "max_error_deg" in w1 else _NAN,
            meta1.get("time_scale") if time_scale is None else round(float(time_scale), 3),
        )
    )
    if "max_model_error_deg" in w1 and case1 is not None:
        from ..theory import certify

        c = {**case1.base["controller"], **case1.variants["with_layer"][1].get("controller", {})}
        phi_s = float(np.min(np.asarray(c.get("Phi", 0.3)) * np.asarray(c.get("scale", 0.3))))
        beta = float(np.max(np.asarray(c.get("beta", 10.0))))
        rep = certify().to_dict()
        ellipse = {"ellipse_bound_assumed_rad": float(rep["error_bound"])}
        claims.append(claim_error_bound(float(np.radians(np.max(w1["max_model_error_deg"]))), phi_s / beta, ellipse))
    claims.append(claim_p11())
    claims.append(claim_eq27(printed))
    return claims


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

#: Where the deviations are documented (relative to the repository root).
DEVIATIONS = "docs/deviations.md"


def _deviations_link() -> str:
    """A link to docs/deviations.md: the file in this checkout if there is one, else the repository path."""
    path = Path(__file__).resolve().parents[3] / DEVIATIONS
    return f"[{DEVIATIONS}]({path.as_uri()})" if path.is_file() else f"`{DEVIATIONS}` in the repository"


def _caption(name: str, summary: dict[str, Any]) -> str:
    from .figures import caption

    return caption(name, summary["cases"])


def _reinterpretations(summary: dict[str, Any]) -> list[str]:
    laws = summary.get("laws", {})
    head = next((r for r in summary.get("readings", []) if r["name"] == summary.get("headline")), {})
    hl = head.get("law", "sign_fix")
    k = laws.get(hl, {})
    ks = ", ".join(f"{law} k = {t['multiplier']:.3g}" for law, t in laws.items())
    c1 = summary["cases"].get("case1", {})
    return [
        f"**Adaptive law.** Eq. (27) as printed is sign-wrong (see Errata). The headline reading uses `{hl}`, "
        "eta |s| w sat(s/Phi) - mu eta |s| theta: the printed law with its s replaced by |s|, the only layer law "
        "here that tends to Eq. (26) as Phi -> 0. `saturated` (eta w sat(s/Phi), the library's default law), "
        "`gradient` (Eq. 26) and `deadzone` are readings; the printed law is run only for its erratum.",
        f"**Learning rates.** eta = k [1000, 300, 300] 1/s in normalized units, k tuned per law by one protocol "
        f"({k.get('protocol', 'see Readings')}): {ks}. The paper's eta = 0.01 does nothing in these units "
        "(theta reaches 0.02 in 12 s).",
        "**Boundary-layer width.** Phi = 0.3 in normalized units (the paper prints Phi = 0.1 in unstated units; "
        "at 0.1 joints 2-3 chatter on the simulated arm).",
        "**Normalization.** s_j is divided by S = 0.3 rad/s and clipped to [-1, 1] before the rule base and the "
        "law; the fuzzy output is scaled by 5 V per unit (theta_max = 2 gives the drives' 10 V).",
        "**Projection.** theta is projected onto |theta_kj| <= theta_max = 2 after every step (Eq. 17's box); "
        "the paper has no projection step, so `projection off` is a reading (case 2's boundedness claim is "
        "tested with projection off throughout).",
        "**Without boundary layer.** Eq. (26), the law the paper derives before adding the layer, at the same "
        "learning rates as the run with the layer. The Phi -> 0 limit of `saturated`, a relay eta w sign(s), is "
        "the extra reading `relay`.",
        "**End-effector point.** The wrist centre (the first three PUMA 560 joints place it; the wrist is locked "
        "at 0); the 10 kg payload is a point 0.1 m beyond it.",
        f"**Case 2's horizon.** The paper's 12 s; the long horizon "
        f"({summary['cases'].get('case2', {}).get('long_duration', 60):g} s) is a reading.",
        "**The SISO-based controller's rule base.** Joint j has its own rule base over its own s_j only (3 rules, "
        "3 per joint in all, against the MIMO controller's 27 over all three s); the coupling acts on it as a "
        "disturbance. The paper does not print it.",
        "**Metric window.** Errors, chattering and saturation are measured after a 2 s start-up transient (the "
        "paper's figures start at 0); case 3A compares 2-8 s with 8-12 s (its runs' metrics are after 8 s).",
        f"**Speed.** The printed motions exceed the PUMA 560's drives; they run at {c1.get('time_scale', '?')} "
        "(cases 1, 2), {s3a} (3A) and {s3b} (3B) of the printed speed; the fastest feasible speed is a reading.".format(
            s3a=summary["cases"].get("case3a", {}).get("time_scale", "?"),
            s3b=summary["cases"].get("case3b", {}).get("time_scale", "?"),
        ),
        "**Plant.** The paper's 5-DOF arm is replaced by the first three PUMA 560 joints with Robotics Toolbox's "
        "viscous and asymmetric Coulomb friction (smoothed over 0.05 rad/s); friction halved and off are readings.",
    ]


def _markdown(summary: dict[str, Any], claims: list[Claim], figs: list[Path]) -> str:
    L: list[str] = []
    readings = summary.get("readings", [])
    head = next((r for r in readings if r["name"] == summary.get("headline")), {"label": "?"})
    tm = summary.get("timing", {})
    L.append("# mrafsc reproduce: Chiou & Huang (2004) on a simulated PUMA 560\n")
    L.append(
        f"Wall time {summary['wall_time_s']:.1f} s, {tm.get('n_runs', '?')} runs"
        f"{' (quick mode: shortened runs)' if summary['quick'] else ''}. Every verdict below is computed from "
        "the measured numbers against the stated threshold, under every reading that applies "
        f"({len(readings)} readings).\n"
    )
    L.append(
        f"**Headline reading:** {head['label'].replace(' (headline)', '')}, the shipped speeds, the paper's 12 s, "
        "projection on. It is the "
        "reading closest to the printed text: the minimal sign fix of Eq. (27), which tends to Eq. (26) as "
        "Phi -> 0, as the paper's with/without-layer comparison presupposes, with Eq. (26) as 'without'. "
        "A claim is *robust* when every reading gives it the same verdict.\n"
    )
    ordinary = [c for c in claims if c.kind == "claim"]
    errata = [c for c in claims if c.kind == "erratum"]
    L.append("## Claims (headline reading)\n")
    L.append(_row("id", "claim", "metric", "values", "threshold", "verdict", "robust"))
    L.append(_sep(7))
    for c in ordinary:
        L.append(
            _row(c.id, c.claim, c.metric, _fmt(c.values), c.threshold, f"**{c.verdict}**", "yes" if c.robust else "no")
        )
    L.append("")
    L.append("### Why a claim is not, or only partly, reproduced (computed from the readings)\n")
    for c in ordinary:
        for line in c.causes:
            L.append(f"- *{c.id}* ({c.verdict}): {line}")
    for c in ordinary:
        if c.detail:
            L.append(f"- *{c.id}*, note: {c.detail}")
    L.append("\n## Errata\n")
    L.append(
        "A printed statement the reproduction finds wrong; *confirmed* means the computation agrees that it is wrong.\n"
    )
    L.append(_row("id", "erratum", "metric", "values", "threshold", "verdict", "robust"))
    L.append(_sep(7))
    for c in errata:
        L.append(
            _row(c.id, c.claim, c.metric, _fmt(c.values), c.threshold, f"**{c.verdict}**", "yes" if c.robust else "no")
        )
    L.append("")
    for c in errata:
        if c.detail:
            L.append(f"- *{c.id}*: {c.detail}")
    L.append("\n## Verdict matrix (claims x readings)\n")
    L.append(
        "yes = reproduced, partly, no = not reproduced; errata: confirmed / not confirmed; n/a = the reading "
        "does not apply (e.g. the layer claims under Eq. 26, which has no layer). Column 1 is the headline.\n"
    )
    L.append(_row("claim", *[r["name"] for r in readings], "robust"))
    L.append(_sep(len(readings) + 2))
    for c in claims:
        by = {r["reading"]: r["verdict"] for r in c.readings}
        L.append(_row(c.id, *[_SHORT.get(by.get(r["name"], ""), "n/a") for r in readings], "yes" if c.robust else "no"))
    L.append("\n## Readings\n")
    laws = summary.get("laws", {})
    speeds = summary.get("speeds", {})
    L.append(
        _row(
            "reading",
            "what it is",
            "law",
            "eta multiplier k",
            "without layer",
            "plant / controller",
            "speed",
            "horizon",
        )
    )
    L.append(_sep(8))
    for r in readings:
        k = laws.get(r["law"], {}).get("multiplier", float("nan"))
        cond = _fmt({**r["plant"], **r["controller"]}) or "as shipped"
        L.append(
            _row(
                r["name"],
                r["label"],
                r["law"],
                f"{k:.3g}",
                "Eq. 26" if r["without"] == "without_layer" else r["without"],
                cond,
                r["speed"],
                r["horizon"],
            )
        )
    if laws:
        first = next(iter(laws.values()))
        L.append(
            f"\n**Tuning protocol (the same for every law):** {first['protocol']}. Grid results "
            "(k: RMS error in deg / largest fraction of command power above 20 Hz):\n"
        )
        L.append(_row("law", "chosen k", "eta (1/s)", "RMS error (deg)", "power > 20 Hz", "grid"))
        L.append(_sep(6))
        for law, t in laws.items():
            grid = ", ".join(f"{h[0]:.3g}: {h[1]:.3g}/{h[2]:.2f}" for h in t["history"])
            L.append(
                _row(
                    law,
                    f"{t['multiplier']:.3g}" + ("" if t["feasible"] else " (every k chatters)"),
                    _fmt(t["eta"]),
                    f"{t['rms_deg']:.3g}",
                    f"{t['hf_max']:.3f}",
                    grid,
                )
            )
    if speeds:
        L.append(
            "\n**Fastest feasible speed** (peak torque of the motion, inverse dynamics with friction and "
            "payload, at most the drives' limits; bisection between the shipped and the printed speed):\n"
        )
        L.append(_row("case", "shipped scale", "fastest scale", "peak torque / limit"))
        L.append(_sep(4))
        for name, sp in speeds.items():
            L.append(_row(name, _fmt(sp["shipped_time_scale"]), f"{sp['time_scale']:.3f}", f"{sp['ratio']:.3f}"))
    L.append("\n## Reinterpretations\n")
    L.append(f"Every departure from the printed paper, with its reason, is in {_deviations_link()}. In short:\n")
    for item in _reinterpretations(summary):
        L.append(f"- {item}")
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
        _row(
            "case",
            "variant",
            "RMS error (deg)",
            "max error (deg)",
            "EE RMS (mm)",
            "chattering TV (V/s)",
            "saturation",
            "max theta",
            "torque needed / limit",
        )
    )
    L.append(_sep(9))
    for case, vs in summary["metrics"].items():
        for v, m in vs.items():
            if "diverged" in m:
                L.append(_row(case, v, f"diverged: {m['diverged']}", "", "", "", "", "", ""))
                continue
            L.append(
                _row(
                    case,
                    v,
                    _fmt(m["rms_error_deg"]),
                    _fmt(m["max_error_deg"]),
                    _fmt(m["ee_rms_error_mm"]),
                    _fmt(m["chattering_tv"]),
                    f"{m['saturation_fraction']:.3f}",
                    f"{m['theta_max_abs']:.3g}",
                    _fmt(m.get("feasibility_ratio", "")),
                )
            )
    t = summary.get("tuning_case3a") or {}
    if "siso_history" in t:
        L.append(
            f"\nCase 3A tuning (first phase, {t['window_s']} s, {t['error_metric']}): learning-rate multipliers "
            f"SISO-based {t['siso_eta_multiplier']:.4g} (error {t['siso_error']:.4g} mm), MIMO "
            f"{t['mimo_eta_multiplier']:.4g} (error {t['mimo_error']:.4g} mm); the {t['tuned']} controller was "
            f"tuned to the other's error (mismatch {100 * t['mismatch']:.1f} %). The same multipliers are used in "
            "case 3B. Scan: " + ", ".join(f"SISO k = {k:.3g}: {e:.3g} mm" for k, e in t["siso_history"]) + ".\n"
        )
    L.append("## Baselines (same plant, drives, encoders)\n")
    L.append(
        "The computed-torque baseline is the one a control engineer would field: the nominal rigid-body inverse "
        "dynamics, the drives' own friction model F(qd_d) fed forward, and an integral term (conditional "
        "integration), error poles (l + 20)^2 (l + 5). The rigid-body-only version (no friction, no integral) "
        "is shown on case 1. The baselines run on the compiled engine, like the MRAFSC.\n"
    )
    L.append(_row("case", "controller", "RMS error (deg)", "EE RMS (mm)", "chattering TV (V/s)", "saturation"))
    L.append(_sep(6))
    for r in summary["baselines"]:
        if "diverged" in r:
            L.append(_row(r["case"], r["label"], f"diverged: {r['diverged']}", "", "", ""))
            continue
        L.append(
            _row(
                r["case"],
                r["label"],
                _fmt(r["rms_error_deg"]),
                _fmt(r["ee_rms_error_mm"]),
                _fmt(r["chattering_tv"]),
                f"{r['saturation_fraction']:.3f}",
            )
        )
    if summary.get("as_printed"):
        L.append("\n## As printed (infeasible on the PUMA 560)\n")
        for r in summary["as_printed"]:
            L.append(
                f"- {r['case']}: torque needed / limit {_fmt(r.get('feasibility_ratio'))}, saturation "
                f"{r.get('saturation_fraction', float('nan')):.3f}, within joint limits: "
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
