"""Evaluating MRAFSC gains on a scenario and on varied copies of its plant (the robustness term).

A set of gains is run on the nominal plant and on plants whose link masses and drive friction
are scaled (:data:`DEFAULT_VARIATIONS`: -30 % and +30 % on both, and the two mixed corners);
the worst case over them counts. The controller never sees the variation: its derived gains
come from the nominal plant, as they would on a real arm whose model is off.

Every plant model takes both factors as ``[plant]`` keys: ``mass_scale`` multiplies the mass and
the rotational inertia of every link of the model (centres of mass kept; the rotor inertia and a
payload are not scaled), ``friction_scale`` the drives' viscous and Coulomb coefficients. A
variation multiplies the scenario's own values of those keys.

The tuned gains are judged once more on a reference the search never ran
(:func:`held_out_trajectory`), so that a point fitted to the one motion of the scenario shows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import plant_from_config, scenario_from_dict

__all__ = ["Variation", "DEFAULT_VARIATIONS", "Evaluator", "held_out_trajectory", "HELD_OUT", "roughness"]


def roughness(hf: float, osc: float) -> float:
    """max(hf / HF_LIMIT, osc / OSCILLATION_LIMIT): below 1, the command does not chatter (share of
    its power above 20 Hz) and the error does not oscillate (:func:`mrafsc.metrics.oscillation`)."""
    from ..metrics import OSCILLATION_LIMIT
    from .margin import HF_LIMIT

    return max(float(hf) / HF_LIMIT, float(osc) / OSCILLATION_LIMIT)


@dataclass(frozen=True)
class Variation:
    """Factors on the link masses (and inertias) and on the drive friction of the plant."""

    mass: float = 1.0
    friction: float = 1.0

    @property
    def label(self) -> str:
        return f"mass x{self.mass:g}, friction x{self.friction:g}"


#: Nominal, both -30 %, both +30 %, and the mixed corners.
DEFAULT_VARIATIONS: tuple[Variation, ...] = (
    Variation(1.0, 1.0),
    Variation(0.7, 0.7),
    Variation(1.3, 1.3),
    Variation(1.3, 0.7),
    Variation(0.7, 1.3),
)

#: How :func:`held_out_trajectory` changes the scenario's reference: a sine's amplitudes, angular
#: frequencies and phases (rad); any other kind is played ``speed`` times as fast.
HELD_OUT = {"amplitude": 0.8, "speed": 1.25, "phase": math.pi / 2}


def held_out_trajectory(trajectory: Any) -> dict[str, Any]:
    """A ``[trajectory]`` table the tuner never runs, made from the scenario's ``trajectory``.

    A sinusoid (kinds ``sine`` and ``paper``) keeps its offsets; its amplitudes are multiplied by
    ``HELD_OUT["amplitude"]`` (0.8, so the motion stays inside the joint range it used), its
    angular frequencies by ``HELD_OUT["speed"]`` (1.25: peak accelerations x1.25, peak velocities
    x1) and its phases shifted by ``HELD_OUT["phase"]`` (a quarter period). Every other kind is
    played 1.25 times as fast (``time_scale``).

    Parameters
    ----------
    trajectory : Trajectory
        The scenario's reference (its ``to_dict()`` is read).
    """
    d = dict(trajectory.to_dict())
    if d.get("kind") == "sine":
        d["amplitude"] = [HELD_OUT["amplitude"] * a for a in d["amplitude"]]
        d["omega"] = [HELD_OUT["speed"] * w for w in d["omega"]]
        d["phase"] = [p + HELD_OUT["phase"] for p in d["phase"]]
        return d
    d["time_scale"] = float(d.get("time_scale", 1.0)) * HELD_OUT["speed"]
    return d


class Evaluator:
    """Runs gains on a scenario's plant and its variations (compiled engine where possible).

    Parameters
    ----------
    data : mapping
        The scenario dictionary (a parsed TOML file).
    base_dir : Path, optional
        The scenario file's folder (relative paths).
    variations : sequence of Variation
    duration : float, optional
        Overrides ``[simulation] duration`` (and shortens the transient to a third of it if
        needed).
    """

    def __init__(
        self,
        data: Mapping[str, Any],
        *,
        base_dir: Path | None,
        variations: Sequence[Variation] = DEFAULT_VARIATIONS,
        duration: float | None = None,
    ) -> None:
        data = dict(data)
        if duration is not None:
            sim = dict(data.get("simulation", {}))
            sim["duration"] = float(duration)
            sim["transient"] = min(float(sim.get("transient", 0.0)), float(duration) / 3.0)
            data["simulation"] = sim
        self.data = data
        self.base_dir = base_dir
        self.scenario = scenario_from_dict(data, name="tune", base_dir=base_dir)
        self.variations = tuple(variations)
        self.plants = [self._plant(v) for v in self.variations]

    @property
    def n_joints(self) -> int:
        return self.scenario.plant.n_joints

    def _plant(self, v: Variation) -> Any:
        if v == Variation(1.0, 1.0):
            return self.scenario.plant
        table = dict(self.data.get("plant", {}))
        table["mass_scale"] = float(table.get("mass_scale", 1.0)) * v.mass
        table["friction_scale"] = float(table.get("friction_scale", 1.0)) * v.friction
        return plant_from_config(table, base_dir=self.base_dir)

    def held_out(self) -> Evaluator:
        """The same evaluator on :func:`held_out_trajectory` of the scenario's reference."""
        data = {**self.data, "trajectory": held_out_trajectory(self.scenario.trajectory)}
        return Evaluator(data, base_dir=self.base_dir, variations=self.variations)

    def controller(self, table: Mapping[str, Any]) -> Any:
        """The MRAFSC of a ``[controller]`` table, gains derived from the *nominal* plant."""
        from ..config.controllers import mrafsc_from_table

        sc = self.scenario
        return mrafsc_from_table(
            table,
            sc.plant,
            sc.simulation.dt,
            trajectory=sc.trajectory,
            duration=sc.simulation.duration,
            base_dir=self.base_dir,
            sensor=sc.encoder,
        )

    def run(self, controller: Any, plant: Any) -> dict[str, Any]:
        """One run; a run that diverges counts as 1000 deg RMS, 100 % above 20 Hz and 100 % oscillation."""
        from ..simulation import simulate

        sc = self.scenario
        try:
            res = simulate(plant, controller, sc.trajectory, sc.simulation, encoder=sc.encoder, faults=sc.faults)
        except FloatingPointError:
            n = self.n_joints
            return {
                "rms_error_deg": [1e3] * n,
                "chattering_hf_fraction": [1.0] * n,
                "oscillation_fraction": [1.0] * n,
                "diverged": True,
            }
        m = res.metrics(["rms_error_deg", "chattering_hf_fraction", "oscillation_fraction"])
        rms = [float(x) if np.isfinite(x) else 1e3 for x in m["rms_error_deg"]]
        hf = [float(x) if np.isfinite(x) else 1.0 for x in m["chattering_hf_fraction"]]
        osc = [float(x) if np.isfinite(x) else 1.0 for x in m["oscillation_fraction"]]
        return {"rms_error_deg": rms, "chattering_hf_fraction": hf, "oscillation_fraction": osc, "diverged": False}

    def evaluate(self, table: Mapping[str, Any], *, variations: bool = True) -> dict[str, Any]:
        """Worst case over the variations of the largest per-joint RMS error, HF share and oscillation.

        Returns
        -------
        dict
            ``rms`` (deg), ``hf`` and ``osc`` (fractions): the worst over variations and joints;
            ``rough``: :func:`roughness` of those two shares (< 1: neither chatters nor oscillates);
            ``runs``: per variation its label and the per-joint figures.
        """
        ctrl = self.controller(table)
        runs = []
        for v, plant in zip(self.variations if variations else self.variations[:1], self.plants, strict=False):
            r = self.run(ctrl, plant)
            r["variation"] = v.label
            runs.append(r)
        hf = max(max(r["chattering_hf_fraction"]) for r in runs)
        osc = max(max(r["oscillation_fraction"]) for r in runs)
        return {
            "rms": max(max(r["rms_error_deg"]) for r in runs),
            "hf": hf,
            "osc": osc,
            "rough": roughness(hf, osc),
            "runs": runs,
            "derived_gains": ctrl.info.get("derived_gains"),
        }
