"""The paper's Figs. 5-13 redrawn from the reproduced runs (one PNG and one SVG each).

Each figure is one row of :data:`FIGURE_SPECS`: which case, which two variants (drawn solid
and dotted, as in the paper), what is plotted per panel, the time span the paper shows, and
the title. Figures that compare the MIMO and the SISO-based controller in separate figures
(Figs. 12, 13) share their y axes (``y_group``), so that the two can be compared by eye. Each
figure and its caption (:func:`caption`) state the speed at which the motion runs relative to
the printed one. The long-horizon figures (``*_long``) come from the long-horizon reading's runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..simulation import SimulationResult
from .plotting import Series, panel_limits, plot_panels, save_figure

__all__ = ["make_figures", "phi_sweep_figure", "FIGURES", "FIGURE_SPECS", "FigureSpec", "caption", "FIG7_RULE"]

JOINTS = ("(a) joint 1", "(b) joint 2", "(c) joint 3")
AXES = ("(a) x", "(b) y", "(c) z")
ERR, VOLTS, EE = "e = q_m - q (deg)", "command (V)", "ee_d - ee (mm)"


def _deg_err(r: SimulationResult) -> np.ndarray:
    return np.degrees(r.e)


def _volts(r: SimulationResult) -> np.ndarray:
    return r.volts


def _ee_mm(r: SimulationResult) -> np.ndarray:
    return 1e3 * r.ee_error


#: The rule whose consequents Fig. 7 draws: (Z, Z, Z), the centre of the paper's 27-rule grid
#: (rule 13 in :class:`~mrafsc.fuzzy.RuleGrid`'s order), the rule that fires most once s is small.
FIG7_RULE = 13
FIG7_RULE_NAME = "(Z, Z, Z)"


def _theta_centre_rule(r: SimulationResult) -> np.ndarray:
    """theta_{k, j} of rule k = (Z, Z, Z) for every output j, signed, shape (N, n)."""
    if r.theta is None:
        raise ValueError("Fig. 7 needs the consequent history: run with [simulation] record_theta = true.")
    return np.asarray(r.theta[:, FIG7_RULE, :])


@dataclass(frozen=True)
class FigureSpec:
    """One paper figure: ``case``'s variants ``solid`` and ``dotted``, ``signal`` per panel.

    ``t_range`` is the span the paper shows (None: the whole run); ``y_group`` names figures
    whose panels share their y limits; ``source`` is the reading whose runs are drawn.
    """

    name: str
    case: str
    solid: tuple[str, str]  # (variant, legend label)
    dotted: tuple[str, str]
    signal: Callable[[SimulationResult], np.ndarray]
    panels: tuple[str, ...]
    ylabel: str
    title: str
    what: str
    switch_line: bool = False
    t_range: tuple[float, float] | None = None
    y_group: str | None = None
    source: str = "headline"
    options: dict[str, Any] = field(default_factory=dict)


_BL = (("with_layer", "with boundary layer"), ("without_layer", "without (Eq. 26)"))
_EM = (("emod", "with e-modification"), ("no_emod", "without e-modification"))
_3A = (("mimo", "MIMO MRAFSC"), ("siso", "SISO-based (tuned to equal error)"))
_3B_M = (("mimo_payload", "10 kg payload"), ("mimo_no_payload", "no payload"))
_3B_S = (("siso_payload", "10 kg payload"), ("siso_no_payload", "no payload"))
_TH = f"theta of rule {FIG7_RULE_NAME} (-)"

FIGURE_SPECS: tuple[FigureSpec, ...] = (
    FigureSpec(
        "fig05",
        "case1",
        *_BL,
        _deg_err,
        JOINTS,
        ERR,
        "Fig. 5 - joint errors, case 1: boundary layer on (solid) / off (dotted)",
        "joint errors with and without the boundary layer",
    ),
    FigureSpec(
        "fig06",
        "case1",
        *_BL,
        _volts,
        JOINTS,
        VOLTS,
        "Fig. 6 - control voltages, case 1: boundary layer on (solid) / off (dotted)",
        "control voltages with and without the boundary layer",
    ),
    FigureSpec(
        "fig07",
        "case2",
        *_EM,
        _theta_centre_rule,
        JOINTS,
        _TH,
        f"Fig. 7 - consequent of rule {FIG7_RULE_NAME} per output, case 2: e-mod on (solid) / off (dotted)",
        f"the signed consequent theta_(k, j) of rule k = {FIG7_RULE_NAME} feeding each output j, no projection",
        options={"ylim_after": None},
    ),
    FigureSpec(
        "fig08",
        "case2",
        *_EM,
        _deg_err,
        JOINTS,
        ERR,
        "Fig. 8 - joint errors, case 2: e-mod on (solid) / off (dotted)",
        "joint errors with and without e-modification, no projection",
    ),
    FigureSpec(
        "fig09",
        "case2",
        *_EM,
        _volts,
        JOINTS,
        VOLTS,
        "Fig. 9 - control voltages, case 2: e-mod on (solid) / off (dotted)",
        "control voltages with and without e-modification, no projection",
    ),
    FigureSpec(
        "fig10",
        "case3a",
        *_3A,
        _deg_err,
        JOINTS,
        ERR,
        "Fig. 10 - joint errors, case 3A: speed doubles at the dashed line",
        "joint errors of the MIMO and the SISO-based controller, speed doubled at 8 s",
        switch_line=True,
    ),
    FigureSpec(
        "fig11",
        "case3a",
        *_3A,
        _ee_mm,
        AXES,
        EE,
        "Fig. 11 - end-effector errors, case 3A: MIMO (solid) / SISO (dotted)",
        "end-effector (wrist-centre) errors of the MIMO and the SISO-based controller",
        switch_line=True,
    ),
    FigureSpec(
        "fig12",
        "case3b",
        *_3B_M,
        _ee_mm,
        AXES,
        EE,
        "Fig. 12 - MIMO MRAFSC end-effector errors, case 3B: 10 kg (solid) / none (dotted)",
        "MIMO end-effector errors with and without the 10 kg payload (0-6 s as the paper; y axes shared with Fig. 13)",
        t_range=(0.0, 6.0),
        y_group="3b",
    ),
    FigureSpec(
        "fig13",
        "case3b",
        *_3B_S,
        _ee_mm,
        AXES,
        EE,
        "Fig. 13 - SISO-based end-effector errors, case 3B: 10 kg (solid) / none (dotted)",
        "SISO-based end-effector errors with and without the 10 kg payload (0-3 s as the paper; y axes "
        "shared with Fig. 12)",
        t_range=(0.0, 3.0),
        y_group="3b",
    ),
    FigureSpec(
        "fig07_long",
        "case2",
        *_EM,
        _theta_centre_rule,
        JOINTS,
        _TH,
        f"Fig. 7, long horizon - consequent of rule {FIG7_RULE_NAME} per output, case 2: e-mod on / off",
        f"the signed consequent of rule {FIG7_RULE_NAME} feeding each output over the long horizon, no projection",
        source="long_horizon",
        options={"ylim_after": None},
    ),
    FigureSpec(
        "fig08_long",
        "case2",
        *_EM,
        _deg_err,
        JOINTS,
        ERR,
        "Fig. 8, long horizon - joint errors, case 2: e-mod on / off",
        "joint errors with and without e-modification over the long horizon",
        source="long_horizon",
    ),
    FigureSpec(
        "fig09_long",
        "case2",
        *_EM,
        _volts,
        JOINTS,
        VOLTS,
        "Fig. 9, long horizon - control voltages, case 2: e-mod on / off",
        "control voltages with and without e-modification over the long horizon",
        source="long_horizon",
    ),
)
FIGURES = tuple(spec.name for spec in FIGURE_SPECS)
_BY_NAME = {s.name: s for s in FIGURE_SPECS}


def speed_note(case: str, meta: dict[str, Any]) -> str:
    """``"motion at 0.43 of the printed speed (8 rad/s printed)"`` for a case's [meta]."""
    ts, om = meta.get("time_scale"), meta.get("paper_omega")
    if ts is None:
        return "motion at the printed speed"
    return f"{case}'s motion at {ts:g} of the printed speed ({om:g} rad/s printed)"


def caption(name: str, cases: dict[str, dict[str, Any]]) -> str:
    """The caption of figure ``name``: what it shows, the span, and the speed scale of the motion."""
    if name == "phi_sweep":
        return (
            "case 1's RMS error and command total variation (after the 2 s start-up) against the boundary-layer "
            "width Phi, the headline law at its tuned rates, Eq. (26) without the layer for reference; "
            f"{speed_note('case1', cases.get('case1', {}))}"
        )
    spec = _BY_NAME[name]
    span = "the whole run" if spec.t_range is None else f"{spec.t_range[0]:g}-{spec.t_range[1]:g} s"
    src = "the long-horizon reading" if spec.source == "long_horizon" else "the headline reading"
    return f"{spec.what}; {span}, {src}; {speed_note(spec.case, cases.get(spec.case, {}))}."


def make_figures(
    results: dict[str, dict[str, SimulationResult]],
    out: Path,
    *,
    switch: float = 8.0,
    time_scales: dict[str, Any] | None = None,
    long: dict[str, dict[str, SimulationResult]] | None = None,
    cases: dict[str, dict[str, Any]] | None = None,
) -> list[Path]:
    """Draw every figure whose two runs are present; returns the written paths (PNG and SVG).

    ``results`` are the headline reading's runs, ``long`` the long-horizon reading's;
    ``time_scales`` (case to speed scale) or ``cases`` (case to [meta]) give the speed notes.
    """
    sources = {"headline": results, "long_horizon": long or {}}
    metas = dict(cases or {})
    for c, ts in (time_scales or {}).items():
        metas.setdefault(c, {})["time_scale"] = ts
    from .variants import load_case

    for c in {s.case for s in FIGURE_SPECS}:
        if "paper_omega" not in metas.get(c, {}):
            metas[c] = {**load_case(c).meta, **metas.get(c, {})}

    def series_of(spec: FigureSpec) -> list[Series] | None:
        runs = sources[spec.source].get(spec.case, {})
        if spec.solid[0] not in runs or spec.dotted[0] not in runs:
            return None
        try:
            return [Series(runs[v].t, spec.signal(runs[v]), label) for v, label in (spec.solid, spec.dotted)]
        except ValueError:
            return None

    drawn = {spec.name: series_of(spec) for spec in FIGURE_SPECS}
    groups: dict[str, list[tuple[float, float]]] = {}
    for spec in FIGURE_SPECS:
        ser = drawn[spec.name]
        if spec.y_group and ser is not None:
            lim = panel_limits(
                ser, len(spec.panels), t_range=spec.t_range, ylim_after=spec.options.get("ylim_after", 1.0)
            )
            old = groups.get(spec.y_group)
            groups[spec.y_group] = (
                lim if old is None else [(min(a[0], b[0]), max(a[1], b[1])) for a, b in zip(old, lim, strict=True)]
            )
    paths: list[Path] = []
    for spec in FIGURE_SPECS:
        ser = drawn[spec.name]
        if ser is None:
            continue
        paths += plot_panels(
            ser,
            panel_labels=spec.panels,
            ylabel=spec.ylabel,
            title=spec.title,
            out_dir=out,
            name=spec.name,
            vlines=(switch,) if spec.switch_line else (),
            t_range=spec.t_range,
            ylims=groups.get(spec.y_group) if spec.y_group else None,
            note=speed_note(spec.case, metas.get(spec.case, {})),
            **spec.options,
        )
    return paths


def phi_sweep_figure(sweep: dict[str, Any], out: Path) -> list[Path]:
    """The boundary-layer trade-off: case 1's RMS error and command total variation against Phi.

    ``sweep`` is the reproduction's ``phi_sweep`` (``law``, ``rows`` with ``Phi``, ``rms_deg``, ``tv``,
    ``hf_max``; ``eq26``: the same numbers without the layer). Log-scaled Phi; Eq. (26) drawn as a
    dashed line, the printed Phi = 0.1 as a dotted one. Returns the PNG and SVG paths (none when the
    sweep has no finished run).
    """
    from matplotlib.figure import Figure

    rows = [r for r in sweep.get("rows", []) if "rms_deg" in r]
    if not rows:
        return []
    phi = np.array([r["Phi"] for r in rows])
    fig = Figure(figsize=(7.5, 5.0))
    axes = fig.subplots(2, 1, sharex=True)
    eq26 = sweep.get("eq26", {})
    for ax, key, label in (
        (axes[0], "rms_deg", "RMS error, norm over joints (deg)"),
        (axes[1], "tv", "command total variation,\nsum over joints (V/s)"),
    ):
        y = np.array([r[key] for r in rows])
        ax.plot(phi, y, "o-", color="#1f3b73", label=f"law {sweep.get('law', '?')} with the layer")
        chat = np.array([r["hf_max"] > 0.1 for r in rows])
        if chat.any():
            ax.plot(phi[chat], y[chat], "x", color="#c0392b", ms=9, label="chatters (> 10 % above 20 Hz)")
        if key in eq26:
            ax.axhline(eq26[key], color="#2e7d32", ls="--", lw=1.0, label="without the layer (Eq. 26)")
        ax.axvline(0.1, color="0.5", ls=":", lw=0.9, label="printed Phi = 0.1")
        ax.set_xscale("log")
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3, alpha=0.6, which="both")
    axes[0].legend(loc="best", fontsize=8, framealpha=0.9)
    axes[1].set_xlabel("boundary-layer width Phi (normalized, layer |s| < Phi S)")
    fig.suptitle("Boundary-layer sweep, case 1: accuracy against smoothness (headline law and rates)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, out, "phi_sweep")
