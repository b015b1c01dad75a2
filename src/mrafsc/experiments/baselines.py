"""Baselines on the paper's cases, with the same plant, drives and encoders as the MRAFSC."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .claims import ee_rms_mm
from .variants import scenario_dict

__all__ = ["BASELINES", "run_baselines"]

# (name, label, [controller] table)
BASELINES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pd", "independent-joint PD (20 rad/s)", {"kind": "pd"}),
    ("computed_torque", "computed torque, nominal model", {"kind": "computed_torque"}),
    ("smc", "boundary-layer SMC (Slotine & Li)", {"kind": "smc"}),
)
_ON = (("case1", "with_layer"), ("case3a", "mimo"), ("case3b", "mimo_payload"))


def run_baselines(
    cases: dict[str, Any], *, quick: bool, on_run: Callable[[str], None]
) -> list[dict[str, Any]]:
    """Run every baseline on cases 1, 3A and 3B (plus computed torque with the payload unknown
    to its model on 3B). Returns one row per run with its key metrics."""
    from ..config import scenario_from_dict

    rows = []
    runs = [(c, v, name, label, ctrl) for c, v in _ON for name, label, ctrl in BASELINES]
    runs.append(
        (
            "case3b",
            "mimo_payload",
            "computed_torque_payload_unknown",
            "computed torque, payload unknown to its model",
            {"kind": "computed_torque", "model_payload_mass": 0.0},
        )
    )
    for case, variant, name, label, ctrl in runs:
        # the baseline's [controller] table replaces the MRAFSC's wholesale (no MRAFSC keys leak in)
        d = scenario_dict(cases[case], variant, quick=quick)
        d["controller"] = dict(ctrl)
        try:
            res = scenario_from_dict(d, name=f"{case}/{variant}/{name}").run()
        except FloatingPointError as exc:
            rows.append({"case": case, "controller": name, "label": label, "diverged": str(exc)})
            on_run(f"{case}/{name} (diverged)")
            continue
        m = res.metrics()
        row = {
            "case": case,
            "controller": name,
            "label": label,
            "rms_error_deg": m["rms_error_deg"],
            "max_error_deg": m["max_error_deg"],
            "ee_rms_error_mm": m["ee_rms_error_mm"],
            "chattering_tv": m["chattering_tv"],
            "saturation_fraction": m["saturation_fraction"],
            "ee_norm_rms_mm": ee_rms_mm(res, res.transient, res.t[-1] + 1),
        }
        rows.append(row)
        on_run(f"{case}/{name}")
    return rows
