"""Baselines on the paper's cases, tuned by the MRAFSC's own protocol, on the same plant, drives and encoders.

Every baseline takes its gains from :func:`mrafsc.experiments.tuning.tune` (the held-out motion, the
same objective and the same nine-run budget as the MRAFSC), along a stated one-parameter family
(:data:`FAMILIES`):

- independent-joint PD: bandwidth 20 k rad/s, critically damped (no model);
- computed torque with integral action: error poles (l + 20 k)^2 (l + 5 k), i.e. kp = 600 k^2,
  kd = 45 k, ki = 2000 k^3 (conditional integration);
- boundary-layer sliding mode (Slotine & Li): switching gain K_s = 5 V, layer phi = 1 / k rad/s (the
  gain inside the layer, K_s / phi = 5 k V s/rad, is what k scales: the sampled loop bounds it), slope
  lambda = 10 1/s (the MRAFSC's beta), with the model's equivalent control.

The model-based two are *fielded* with the nominal model and a stated model error
(:data:`MODEL_ERROR`): every inertial parameter (link masses, first moments, inertias, rotor
inertias) and the friction 30 % low, i.e. M_hat = 0.7 M, N_hat = 0.7 N and, for computed torque,
the drives' friction model at 0.7 fed forward at the desired velocity. Their *oracle* versions, with
the plant's exact rigid body (and, for computed torque, its exact friction model), are tuned the same
way and shown apart: no engineer has them.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from .tuning import Family

__all__ = [
    "MODEL_ERROR",
    "FAMILIES",
    "JUDGED",
    "ScaledModel",
    "baseline_scenario",
    "judged_runs",
    "compare",
]

#: Factor on the fielded model's inertial parameters and friction (the stated model error: 30 % low).
MODEL_ERROR = 0.7


class ScaledModel:
    """A rigid-body model whose every inertial parameter is ``factor`` times another's.

    M(q) and N(q, qd) (Coriolis, centripetal and gravity torques) are linear in the inertial
    parameters, so scaling all of them scales both: ``mass_matrix = factor M``, ``bias = factor N``.
    Its :meth:`compiled_chain` is the same model for the compiled engine.

    Parameters
    ----------
    model : object
        With ``mass_matrix(q)`` (n, n) kg m^2, ``bias(q, qd)`` (n,) N m and ``n_joints``.
    factor : float
        > 0.
    """

    def __init__(self, model: Any, factor: float) -> None:
        if not factor > 0:
            raise ValueError(f"The 'factor' parameter of ScaledModel must be > 0. Got {factor!r} instead.")
        self.model = model
        self.factor = float(factor)
        self.n_joints = int(model.n_joints)

    def mass_matrix(self, q: Any) -> np.ndarray:
        return self.factor * np.asarray(self.model.mass_matrix(q), dtype=float)

    def bias(self, q: Any, qd: Any) -> np.ndarray:
        return self.factor * np.asarray(self.model.bias(q, qd), dtype=float)

    def compiled_chain(self) -> Any:
        """The scaled model as a compiled chain (:class:`~mrafsc.plants.dynamics.ChainData`), so that
        computed torque and sliding mode on it run on the compiled engine: the model's chain with every
        link's mass and rotational inertia and every joint's armature times ``factor`` (centres of
        mass, placements, axes and gravity unchanged, so that the spatial inertias, and with them M
        and N, scale by ``factor``). None when the model has no compiled chain."""
        from ..controllers.pd import model_chain

        chain = model_chain(self.model)
        if chain is None:
            return None
        f = self.factor
        return chain._replace(mass=f * chain.mass, inertia=f * chain.inertia, armature=f * chain.armature)


def _pd(k: float) -> dict[str, Any]:
    return {"kind": "pd", "bandwidth": 20.0 * k, "damping_ratio": 1.0}


def _ct(k: float) -> dict[str, Any]:
    return {"kind": "computed_torque", "kp": 600.0 * k * k, "kd": 45.0 * k, "ki": 2000.0 * k**3}


def _ct_oracle(k: float) -> dict[str, Any]:
    return {**_ct(k), "friction_feedforward": True}


def _smc(k: float) -> dict[str, Any]:
    return {"kind": "smc", "k_s": 5.0, "phi": 1.0 / k, "lam": 10.0, "use_model": True}


_ERR = f"model: inertial parameters and friction x{MODEL_ERROR:g}"
#: The baselines' gain families, fielded first, oracles last.
FAMILIES: tuple[Family, ...] = (
    Family("pd", "independent-joint PD", _pd, replace=True, gains="bandwidth 20 k rad/s, damping ratio 1"),
    Family(
        "computed_torque",
        f"computed torque, nominal {_ERR}",
        _ct,
        replace=True,
        model_scale=MODEL_ERROR,
        gains="poles (l + 20 k)^2 (l + 5 k): kp = 600 k^2, kd = 45 k, ki = 2000 k^3",
    ),
    Family(
        "smc",
        f"sliding mode, nominal {_ERR}",
        _smc,
        replace=True,
        model_scale=MODEL_ERROR,
        gains="K_s = 5 V, phi = 1 / k rad/s (in-layer gain 5 k V s/rad), lambda = 10 1/s",
    ),
    Family(
        "computed_torque_oracle",
        "computed torque, oracle: the plant's exact rigid body and friction",
        _ct_oracle,
        replace=True,
        gains="as computed torque",
    ),
    Family(
        "smc_oracle",
        "sliding mode, oracle: the plant's exact rigid body",
        _smc,
        replace=True,
        gains="as sliding mode",
    ),
)
#: The judged runs: (case, variant whose plant and motion are used), as the MRAFSC's headline runs.
JUDGED: tuple[tuple[str, str], ...] = (("case1", "with_layer"), ("case3a", "mimo"), ("case3b", "mimo_payload"))


def baseline_scenario(d: dict[str, Any], family: Family, name: str = "baseline") -> Any:
    """The :class:`~mrafsc.config.scenario.Scenario` of scenario table ``d`` (whose ``[controller]``
    is the family's), with the fielded model error applied when the family has one."""
    from ..config import scenario_from_dict

    sc = scenario_from_dict(d, name=name)
    if family.model_scale is None:
        return sc
    from ..controllers import ComputedTorque, SlidingModeController
    from ..plants import scale_friction

    c = sc.controller
    model = ScaledModel(c.model, family.model_scale)
    if isinstance(c, ComputedTorque):
        new: Any = ComputedTorque(
            c.params, model, dt=c.dt, friction_model=scale_friction(sc.plant.drives, family.model_scale)
        )
    elif isinstance(c, SlidingModeController):
        new = SlidingModeController(c.params, dt=c.dt, model=model)
    else:
        raise TypeError(f"A model error applies to computed torque and sliding mode. Got {type(c).__name__}.")
    return dataclasses.replace(sc, controller=new)


def judged_runs(
    families: Any, tuned: dict[str, dict[str, Any]], *, payload_unknown: bool = True, cases: Any = None
) -> list[dict[str, Any]]:
    """The judged baseline runs, each with its family's tuned multiplier k.

    One per (judged case, family): ``case``, ``variant``, ``row`` (its name), ``family`` (the family's
    name), ``k``, ``label`` and ``table_extra`` (keys merged into the family's table). With
    ``payload_unknown``, the fielded computed torque also runs case 3B with a model that does not know
    the payload (``model_payload_mass = 0``). ``cases`` limits the judged cases (default: all of
    :data:`JUDGED`).
    """
    out = []
    for case, variant in JUDGED:
        if cases is not None and case not in cases:
            continue
        for f in families:
            out.append(
                {
                    "case": case,
                    "variant": variant,
                    "row": f.name,
                    "family": f.name,
                    "k": tuned[f.name]["multiplier"],
                    "label": f.label,
                    "table_extra": {},
                }
            )
    if payload_unknown and (cases is None or "case3b" in cases):
        f = next(f for f in families if f.name == "computed_torque")
        out.append(
            {
                "case": "case3b",
                "variant": "mimo_payload",
                "row": "computed_torque_payload_unknown",
                "family": f.name,
                "k": tuned[f.name]["multiplier"],
                "label": f"{f.label}, payload unknown to its model",
                "table_extra": {"model_payload_mass": 0.0},
            }
        )
    return out


def compare(rows: list[dict[str, Any]], mrafsc: dict[str, dict[str, Any]], hf_limit: float) -> list[dict[str, Any]]:
    """Per judged case: the MRAFSC's headline run against every tuned baseline.

    ``rows`` are the baselines' judged runs (``case``, ``controller``, ``label``, metrics);
    ``mrafsc[case]`` the MRAFSC's headline metrics. A baseline *beats* the MRAFSC on a case when
    its RMS error (norm of the per-joint RMS) is lower and its command does not chatter (largest
    fraction of power above 20 Hz <= ``hf_limit``).

    Returns
    -------
    list of dict
        One per case with baseline runs: ``case``, ``mrafsc_rms_deg``, ``beaten_by`` (names with their
        RMS and largest high-frequency fraction, best first).
    """
    out = []
    for case, _ in JUDGED:
        m = mrafsc.get(case)
        if m is None or "rms_error_deg" not in m or not any(r["case"] == case for r in rows):
            continue
        ref = float(np.linalg.norm(m["rms_error_deg"]))
        beaten = []
        for r in rows:
            if r["case"] != case or "diverged" in r:
                continue
            rms = float(np.linalg.norm(r["rms_error_deg"]))
            hf = float(np.nanmax(r["chattering_hf_fraction"]))
            if rms < ref and hf <= hf_limit:
                beaten.append({"controller": r["controller"], "label": r["label"], "rms_deg": rms, "hf_max": hf})
        beaten.sort(key=lambda b: b["rms_deg"])
        out.append({"case": case, "mrafsc_rms_deg": ref, "beaten_by": beaten})
    return out
