"""The paper's claims, computed from the runs of one reading.

Each ``claim_*`` function takes the measured numbers and returns a :class:`~mrafsc.experiments.claims.Claim`
whose parts carry the thresholds as numbers, with where each comes from. The thresholds were set
when the claims were written and reviewed, before the readings existed, and none has moved since:

- :data:`CHATTER_HF` (0.10 of a joint's command power above 20 Hz) is the project's chattering
  criterion (``chattering_hf_fraction``), the same as the tuning protocol's;
- ratios of 2 (1.2) for an attenuation of the command's total variation, 1.2 (1.0) for a worse
  tracking, 1.05 (0.95) for a visible (no measurable) accuracy cost, 5 (1) for a drift, 1.5 (1.1)
  and 1.25 (1.5) for the payload comparisons: "reproduced" where the effect is plainly visible in
  a figure like the paper's, "partly" where it is measurable;
- 0.15 deg (0.5 deg) for Fig. 5: the paper's "about +-0.1 deg" with a 1.5x allowance (5x);
- the bound itself (ratio 1; partly within 2x) for the guaranteed bound;
- 5 % for the equal-error tuning of case 3A; 5 deg over 3 s for the printed law's runaway (the
  printed-law run's "partly" limit from the start, kept when the claim became an erratum).

:func:`compute_claims` reads every parameter a claim needs (Phi, S, beta, ...) from the runs it
scores (``metrics[case][variant]["params"]``), never from a case file.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..simulation import SimulationResult
from .claims import Claim, Part, drift_rate, ee_rms_mm
from .tuning import CHATTER_HF

__all__ = [
    "compute_claims",
    "claim_boundary_layer_chattering",
    "claim_boundary_layer_cost",
    "claim_emod_bounded",
    "claim_emod_tracking",
    "claim_speed",
    "claim_payload",
    "claim_accuracy",
    "claim_error_bound",
    "claim_p11",
    "claim_eq27",
    "run_extras",
    "CHATTER_HF",
]

_NAN = float("nan")
_FIXED = "set with the claim, before the readings existed; unchanged since"
_HF_SOURCE = "the project's chattering criterion (chattering_hf_fraction > 0.10 on some joint)"


def _sum(m: dict[str, Any] | None, key: str) -> float:
    if not m or key not in m:
        return _NAN
    return float(np.sum(m[key]))


def _norm(m: dict[str, Any] | None, key: str) -> float:
    if not m or key not in m:
        return _NAN
    return float(np.linalg.norm(m[key]))


def _max(m: dict[str, Any] | None, key: str) -> float:
    if not m or key not in m:
        return _NAN
    return float(np.nanmax(m[key]))


def _ratio(a: float, b: float) -> float:
    return a / b if np.isfinite(a) and np.isfinite(b) and b > 0 else _NAN


def run_extras(res: SimulationResult) -> dict[str, Any]:
    """Numbers of a run the claims and the report need beyond ``metrics()``.

    ``startup_max_error_deg`` (largest ``|q_des - q|`` per joint before the metrics window, deg: the
    start-up transient the metrics leave out), ``command_peak_ratio`` (largest ``|command|`` / limit per
    joint) and ``near_limit_fraction`` (fraction of the samples after the transient at which some
    joint's command is at 98 % of its limit or more).
    """
    from .. import metrics as _m

    pre = ~res.mask
    err = np.abs(res.tracking_error)
    start = np.degrees(err[pre].max(axis=0)).tolist() if np.any(pre) else [_NAN] * res.n_joints
    lim = np.asarray(res.voltage_limit, dtype=float)
    peak = (np.max(np.abs(res.volts[res.mask]), axis=0) / lim).tolist()
    return {
        "startup_max_error_deg": start,
        "command_peak_ratio": peak,
        "near_limit_fraction": _m.saturation_fraction(res.volts, 0.98 * lim, res.mask),
    }


def claim_boundary_layer_chattering(tv_with: float, tv_without: float, hf_with: float, hf_without: float) -> Claim:
    """The layer claim judged on the project's chattering criterion: without the layer the command must
    chatter, with it not, and its total variation must fall."""
    r = _ratio(tv_without, tv_with)
    return Claim(
        "boundary_layer_chattering",
        "Without the boundary layer the control input chatters; the layer attenuates it (Figs. 5, 6).",
        "largest fraction of a joint's command power above 20 Hz without and with the layer; the command's total "
        "variation (sum over joints, V/s) without / with",
        {
            "hf_without_layer": hf_without,
            "hf_with_layer": hf_with,
            "tv_with_layer": tv_with,
            "tv_without_layer": tv_without,
            "ratio": r,
        },
        f"the weaker of: without the layer the command chatters (hf_without_layer > {CHATTER_HF:g}); with it, it "
        f"does not (hf_with_layer <= {CHATTER_HF:g}); TV ratio reproduced if >= 2, partly if >= 1.2",
        [
            Part("hf_without_layer", CHATTER_HF, CHATTER_HF, inclusive=False, source=_HF_SOURCE),
            Part("hf_with_layer", CHATTER_HF, CHATTER_HF, higher_is_better=False, source=_HF_SOURCE),
            Part("ratio", 2.0, 1.2, source=_FIXED),
        ],
        figures=["fig06", "phi_sweep"],
    )


def claim_boundary_layer_cost(rms_with: float, rms_without: float) -> Claim:
    r = _ratio(rms_with, rms_without)
    return Claim(
        "boundary_layer_cost",
        "The boundary layer costs some tracking accuracy (Fig. 5).",
        "norm of the per-joint RMS error (deg): with / without the layer",
        {"rms_with_layer_deg": rms_with, "rms_without_layer_deg": rms_without, "ratio": r},
        "reproduced if ratio >= 1.05 (a visible cost), partly if >= 0.95 (no measurable change)",
        [Part("ratio", 1.05, 0.95, source=_FIXED)],
        figures=["fig05", "phi_sweep"],
    )


def claim_emod_bounded(
    drift_with: float, drift_without: float, *, diverged_without: bool = False, detail: str = ""
) -> Claim:
    """theta's drift with / without e-modification. A run without e-modification that diverged counts
    as unbounded drift; a missing run gives NaN (not reproduced)."""
    if diverged_without and np.isfinite(drift_with):
        r = float("inf")
    elif np.isfinite(drift_with):
        r = _ratio(drift_without, max(abs(drift_with), 1e-4))
    else:
        r = _NAN
    return Claim(
        "emod_bounded",
        "With e-modification the consequents stay bounded; without it they drift (Fig. 7).",
        "drift of ||theta||_F over the second half of the run, no projection (1/s): without / max(|with|, 1e-4)",
        {
            "drift_with_emod": drift_with,
            "drift_without_emod": drift_without,
            "ratio": r,
            "diverged_without": diverged_without,
        },
        "reproduced if ratio >= 5, partly if >= 1",
        [Part("ratio", 5.0, 1.0, source=_FIXED)],
        detail,
        figures=["fig07"],
    )


def claim_emod_tracking(
    rms_with: float, rms_without: float, tv_with: float, tv_without: float, *, detail: str = ""
) -> Claim:
    """Both parts of the claim: worse tracking (RMS ratio) and chattering (TV ratio)."""
    r = _ratio(rms_without, rms_with)
    r_tv = _ratio(tv_without, tv_with)
    return Claim(
        "emod_tracking",
        "Without e-modification the tracking is worse and the input chatters (Figs. 8, 9).",
        "without / with e-modification, under the reading's projection (headline: none): RMS error ratio (norm of "
        "per-joint RMS) and command total-variation ratio (sum over joints)",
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
        [Part("ratio", 1.2, 1.0, source=_FIXED), Part("tv_ratio", 2.0, 1.2, source=_FIXED)],
        detail,
        figures=["fig08", "fig09"],
    )


def claim_speed(d_mimo: float, d_siso: float, values: dict[str, Any], mismatch: float = 0.0) -> Claim:
    """Degradation after the speed switch. The comparison needs equal first-phase errors: a tuning
    mismatch above 5 % makes the claim untestable (not reproduced)."""
    r = _ratio(d_siso, d_mimo)
    detail = ""
    if not (mismatch <= 0.05):
        detail = f"the equal-error tuning failed (first-phase errors differ by {100 * mismatch:.1f} %)"
    return Claim(
        "mimo_speed_doubling",
        "When the speed doubles, the MIMO MRAFSC's error varies less than the "
        "SISO-based controller's, both tuned to equal errors first (Figs. 10, 11).",
        "degradation d = end-effector RMS error after / before the switch; ratio d_siso / d_mimo",
        {**values, "d_mimo": d_mimo, "d_siso": d_siso, "ratio": r, "tuning_mismatch": mismatch},
        "reproduced if ratio >= 1.2, partly if >= 1.0, and first-phase errors within 5 %",
        [
            Part("ratio", 1.2, 1.0, source=_FIXED),
            Part("tuning_mismatch", 0.05, 0.05, higher_is_better=False, source="the paper's 'tuned to equal errors'"),
        ],
        detail,
        figures=["fig10", "fig11"],
    )


def claim_payload(r_mimo: float, r_siso: float, hf_max: dict[str, float] | None = None) -> list[Claim]:
    """Payload degradation of both controllers. A compared run whose command chatters (the project's
    criterion) makes the comparison about chattering, not the payload: the claims that use it are
    then not reproduced."""
    hf_max = hf_max or {}
    chatter = sorted(k for k, v in hf_max.items() if v > CHATTER_HF)
    r = _ratio(r_siso, r_mimo)
    hf_all = max(hf_max.values()) if hf_max else _NAN
    hf_mimo = max((v for k, v in hf_max.items() if k.startswith("mimo")), default=_NAN)
    note = f"chattering run(s): {', '.join(chatter)} (power above 20 Hz > 10 %)" if chatter else ""
    gate = f"no compared run chatters ({_HF_SOURCE})"
    return [
        Claim(
            "mimo_payload_vs_siso",
            "Under a 10 kg payload the SISO-based controller degrades more than the MIMO MRAFSC (Figs. 12, 13).",
            "payload degradation r = end-effector RMS with / without 10 kg; ratio r_siso / r_mimo",
            {"r_mimo": r_mimo, "r_siso": r_siso, "ratio": r, "hf_max_compared": hf_all},
            "reproduced if ratio >= 1.5, partly if >= 1.1, and no compared run chatters",
            [
                Part("ratio", 1.5, 1.1, source=_FIXED),
                Part("hf_max_compared", CHATTER_HF, CHATTER_HF, higher_is_better=False, source=gate),
            ],
            note,
            figures=["fig12", "fig13"],
        ),
        Claim(
            "mimo_payload_holds",
            "The MIMO MRAFSC holds its accuracy under the 10 kg payload (Fig. 12).",
            "r_mimo = end-effector RMS error with / without the payload",
            {"r_mimo": r_mimo, "hf_max_mimo": hf_mimo},
            "reproduced if r_mimo <= 1.25, partly if <= 1.5, and no MIMO run chatters",
            [
                Part("r_mimo", 1.25, 1.5, higher_is_better=False, source=_FIXED),
                Part("hf_max_mimo", CHATTER_HF, CHATTER_HF, higher_is_better=False, source=gate),
            ],
            figures=["fig12"],
        ),
    ]


def claim_accuracy(max_err_deg: float, time_scale: float | None = None, startup_deg: float = _NAN) -> Claim:
    return Claim(
        "fig5_accuracy",
        "The MRAFSC tracks the case-1 motion within about +-0.1 deg (Fig. 5).",
        "largest |q_d - q| over joints after the 2 s start-up, with boundary layer (deg)",
        {"max_error_deg": max_err_deg, "startup_max_error_deg": startup_deg},
        "reproduced if <= 0.15 deg, partly if <= 0.5 deg",
        [
            Part(
                "max_error_deg",
                0.15,
                0.5,
                higher_is_better=False,
                source="the paper's 'about +-0.1 deg' (Fig. 5) with a 1.5x allowance; partly within 5x",
            )
        ],
        f"on the PUMA 560 at {time_scale if time_scale is not None else '?'} of the printed speed (the printed "
        f"one exceeds its drives); the start-up error, left out of the window, reaches {startup_deg:.3g} deg (the "
        "paper's Fig. 5 starts at t = 0 with theta = 0 and shows no such transient)",
        ["fig05"],
    )


def claim_error_bound(
    max_e_rad: float,
    Phi: float,
    scale: float,
    beta: float,
    ellipse: dict[str, Any],  # noqa: N803
) -> Claim:
    """The testable part of the Sec. 2.3 bound: ``|e|`` <= Phi S / beta, the boundary-layer term, with the
    Phi, S and beta of the run it scores. The ellipse term needs the approximation error eps and a
    bound on G, which the paper does not give; it is reported (with assumed values) but not judged."""
    layer = Phi * scale / beta if beta > 0 else _NAN
    r = _ratio(max_e_rad, layer)
    return Claim(
        "guaranteed_bound",
        "The tracking error converges into the boundary-layer part of the guaranteed bound, "
        "|e| <= Phi / beta (Sec. 2.3, Fig. 2).",
        "largest |e| = |q_m - q| over joints after the start-up / (Phi S / beta), with the run's own Phi, S, beta",
        {
            "max_error_rad": max_e_rad,
            "layer_bound_rad": layer,
            "ratio": r,
            "Phi": Phi,
            "scale": scale,
            "beta": beta,
            **ellipse,
        },
        "reproduced if ratio <= 1, partly if <= 2",
        [Part("ratio", 1.0, 2.0, higher_is_better=False, source="the bound itself; partly within twice it")],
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
        [
            Part(
                "matches",
                2.0,
                2.0,
                higher_is_better=False,
                inclusive=False,
                source="a printed range is right when both bounds are",
            )
        ],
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
        [
            Part(
                "max_error_deg",
                5.0,
                5.0,
                inclusive=False,
                source="the printed-law run's 'partly' limit from the start, kept when it became an erratum",
            )
        ],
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
    time_scale: float | None = None,
) -> list[Claim]:
    """Every claim of the paper, from the runs of one reading (:func:`mrafsc.experiments.reproduce.evaluate_reading`).

    ``metrics[case][variant]`` are the runs' metrics with ``params`` (the MRAFSC's parameters of
    that run) and the :func:`run_extras`; ``results`` the runs themselves where a claim needs their
    time series (case 2's consequents, case 3A's phases). ``time_scale`` is the motion's speed
    relative to the printed one.
    """
    m1, m2, m3b = metrics.get("case1", {}), metrics.get("case2", {}), metrics.get("case3b", {})
    w1, wo1 = m1.get("with_layer", {}), m1.get("without_layer", {})
    claims = [
        claim_boundary_layer_chattering(
            _sum(w1, "chattering_tv"),
            _sum(wo1, "chattering_tv"),
            _max(w1, "chattering_hf_fraction"),
            _max(wo1, "chattering_hf_fraction"),
        ),
        claim_boundary_layer_cost(_norm(w1, "rms_error_deg"), _norm(wo1, "rms_error_deg")),
    ]
    r2 = results.get("case2", {})

    def drift(v: str) -> float:
        r = r2.get(v)
        return _NAN if r is None else drift_rate(r.t, r.theta_norm, 0.5 * r.t[-1])

    det = "; ".join(f"{v}: {m2[v]['diverged']}" for v in m2 if "diverged" in m2[v])
    claims.append(
        claim_emod_bounded(
            drift("emod"), drift("no_emod"), diverged_without="diverged" in m2.get("no_emod", {}), detail=det
        )
    )
    claims.append(
        claim_emod_tracking(
            _norm(m2.get("emod"), "rms_error_deg"),
            _norm(m2.get("no_emod"), "rms_error_deg"),
            _sum(m2.get("emod"), "chattering_tv"),
            _sum(m2.get("no_emod"), "chattering_tv"),
            detail=det,
        )
    )
    r3 = results.get("case3a", {})
    w0, _ = tuning["window_s"]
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
    claims.append(
        claim_accuracy(
            _max(w1, "max_error_deg"),
            None if time_scale is None else round(float(time_scale), 3),
            _max(w1, "startup_max_error_deg"),
        )
    )
    if "max_model_error_deg" in w1 and "params" in w1:
        from ..theory import certify

        p = w1["params"]
        # the layer |s| < Phi S of the joint where it is narrowest, with the largest slope beta
        layer = np.asarray(p["Phi"], dtype=float) * np.asarray(p["scale"], dtype=float)
        j = int(np.argmin(layer))
        beta = float(np.max(np.asarray(p["beta"], dtype=float)))
        rep = certify().to_dict()
        claims.append(
            claim_error_bound(
                float(np.radians(np.max(w1["max_model_error_deg"]))),
                float(np.atleast_1d(p["Phi"])[j] if np.ndim(p["Phi"]) else p["Phi"]),
                float(np.atleast_1d(p["scale"])[j] if np.ndim(p["scale"]) else p["scale"]),
                beta,
                {"ellipse_bound_assumed_rad": float(rep["error_bound"])},
            )
        )
    claims.append(claim_p11())
    claims.append(claim_eq27(printed))
    return claims
