"""Baselines on the paper's cases, with the same plant, drives and encoders as the MRAFSC.

The computed-torque baseline is the one a control engineer would field on this arm: the rigid-body
inverse dynamics of the nominal model, the drives' own friction F(qd_d) fed forward (the friction
model it knows, :class:`~mrafsc.plants.actuators.Drives`), and an integral term for what the model
still misses, with the error poles at (l + 20)^2 (l + 5) (kp = 600, kd = 45, ki = 2000). The
rigid-body-only version (no friction, no integral) is kept on case 1 to show what each adds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .claims import ee_rms_mm
from .variants import scenario_dict

__all__ = ["BASELINES", "BASELINE_RUNS", "CT_FAIR", "run_baselines"]

#: The fair computed-torque controller: inverse dynamics, drive friction fed forward, PID poles
#: (l + 20)^2 (l + 5).
CT_FAIR: dict[str, Any] = {
    "kind": "computed_torque",
    "friction_feedforward": True,
    "kp": 600.0,
    "kd": 45.0,
    "ki": 2000.0,
}

# (name, label, [controller] table)
BASELINES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pd", "independent-joint PD (20 rad/s)", {"kind": "pd"}),
    ("computed_torque", "computed torque: nominal model, drive friction fed forward, integral term", CT_FAIR),
    ("smc", "boundary-layer SMC (Slotine & Li)", {"kind": "smc"}),
)
_ON = (("case1", "with_layer"), ("case3a", "mimo"), ("case3b", "mimo_payload"))
#: Every baseline run: (case, variant, name, label, [controller] table).
BASELINE_RUNS: tuple[tuple[str, str, str, str, dict[str, Any]], ...] = (
    *((c, v, name, label, ctrl) for c, v in _ON for name, label, ctrl in BASELINES),
    (
        "case1",
        "with_layer",
        "computed_torque_rigid_body",
        "computed torque, rigid body only (no friction, no integral)",
        {"kind": "computed_torque"},
    ),
    (
        "case3b",
        "mimo_payload",
        "computed_torque_payload_unknown",
        "computed torque (as above), payload unknown to its model",
        {**CT_FAIR, "model_payload_mass": 0.0},
    ),
)


def run_baselines(cases: dict[str, Any], *, quick: bool, on_run: Callable[[str], None]) -> list[dict[str, Any]]:
    """Run every baseline of :data:`BASELINE_RUNS` (cases 1, 3A and 3B, the rigid-body-only computed
    torque on case 1, computed torque with the payload unknown to its model on 3B). Returns one row
    per run with its key metrics."""
    from ..config import scenario_from_dict

    rows = []
    for case, variant, name, label, ctrl in BASELINE_RUNS:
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
