"""Evaluating MRAFSC gains on a scenario and on varied copies of its plant (the robustness term).

A set of gains is run on the nominal plant and on plants whose link masses and drive friction
are scaled (:data:`DEFAULT_VARIATIONS`: -30 % and +30 % on both, and the two mixed corners);
the worst case over them counts. The controller never sees the variation: its derived gains
come from the nominal plant, as they would on a real arm whose model is off.

Link masses are varied by writing a copy of the URDF whose every ``<mass>`` and ``<inertia>``
is multiplied by the factor (same geometry, so the centres of mass stay); friction through the
``[plant] friction_scale`` key. The PUMA 560 model (``model = "puma560"``) takes the friction
variation only (its link masses come from its packaged URDF, not from the scenario).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import plant_from_config, scenario_from_dict

__all__ = ["Variation", "DEFAULT_VARIATIONS", "Evaluator", "scaled_urdf", "roughness"]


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


_MASS = re.compile(r'(<mass\b[^>]*\bvalue\s*=\s*")([^"]+)(")')
_INERTIA = re.compile(r"<inertia\b[^>]*>")
_ATTR = re.compile(r'(\bi(?:xx|xy|xz|yy|yz|zz)\s*=\s*")([^"]+)(")')


def scaled_urdf(text: str, factor: float) -> str:
    """URDF text with every link's mass and inertia tensor multiplied by ``factor``."""

    def mul(m: re.Match[str]) -> str:
        return f"{m.group(1)}{float(m.group(2)) * factor!r}{m.group(3)}"

    text = _MASS.sub(mul, text)
    return _INERTIA.sub(lambda m: _ATTR.sub(mul, m.group(0)), text)


class Evaluator:
    """Runs gains on a scenario's plant and its variations (compiled engine where possible).

    Parameters
    ----------
    data : mapping
        The scenario dictionary (a parsed TOML file).
    base_dir : Path, optional
        The scenario file's folder (relative paths).
    workdir : Path
        Where the mass-scaled URDF copies are written.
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
        workdir: Path,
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
        self.plants = [self._plant(v, Path(workdir)) for v in self.variations]

    @property
    def n_joints(self) -> int:
        return self.scenario.plant.n_joints

    def _plant(self, v: Variation, workdir: Path) -> Any:
        table = dict(self.data["plant"])
        if v.friction != 1.0:
            table["friction_scale"] = float(table.get("friction_scale", 1.0)) * v.friction
        if v.mass != 1.0:
            if table.get("model", "puma560") != "urdf":
                return plant_from_config({**table}, base_dir=self.base_dir)  # friction only (see module notes)
            from ..plants.robots import resolve_urdf_path

            src = resolve_urdf_path(table["path"], base_dir=self.base_dir)
            workdir.mkdir(parents=True, exist_ok=True)
            dst = workdir / f"{src.stem}_mass{v.mass:g}.urdf"
            text = scaled_urdf(src.read_text(encoding="utf-8"), v.mass)
            if not dst.exists() or dst.read_text(encoding="utf-8") != text:
                tmp = dst.with_suffix(f".tmp{id(self)}")
                tmp.write_text(text, encoding="utf-8")
                tmp.replace(dst)
            table["path"] = str(dst)
        if v == Variation(1.0, 1.0):
            return self.scenario.plant
        return plant_from_config(table, base_dir=self.base_dir)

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
