r"""The sweep file: which scenario to start from, which of its keys to vary, how to lay out the runs.

A sweep file says which scenario to start from and which of its keys to vary::

    [sweep]
    base = "case1"          # a shipped case name, or a path to a scenario TOML (relative to this file)
    variant = "with_layer"  # optional: a [variants.NAME] table of a shipped case
    mode = "random"         # "random" (n draws) or "grid" (every combination)
    n = 10000               # random only
    seed = 2026             # seed of the one numpy Generator that draws every parameter
    chunk_size = 50         # runs per task and per file DIR/chunks/chunk_00012.npz
    engine = "auto"         # "auto" (compiled loop when it can), "compiled" (or fail) or "python"

    [overrides]             # optional: deep-merged into the base scenario first (scenario keys)
    simulation = { duration = 12.0 }

    [parameters]            # dotted scenario key = values
    "plant.payload_mass" = { uniform = [0.0, 5.0] }        # random mode
    "plant.friction_scale" = { normal = [1.0, 0.2], truncate = [0.5, 1.5] }
    "controller.Phi" = { choice = [0.1, 0.3, 1.0] }
    # grid mode: a list, or { linspace = [lo, hi, num] } / { geomspace = [lo, hi, num] }

Distributions (random mode): ``uniform = [lo, hi]``, ``loguniform = [lo, hi]``,
``normal = [mu, sd]`` (optionally ``truncate = [lo, hi]``: rejection sampling),
``choice = [v1, v2, ...]`` (equal weights) and ``integers = [lo, hi]`` (both ends included).
The supported keys and their ranges are :data:`PARAMETERS`; every value is checked (finite,
inside the key's range) before anything runs, and unknown keys are rejected with the nearest
valid one suggested.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import did_you_mean, is_file
from ..config import merge, read_toml, reject_unknown, scenario_from_dict, short
from ..config.tables import all_keys
from ..config.values import MAX_INT, MAX_REAL
from ..errors import InputError
from ..io import to_jsonable
from ..simulation import ENGINES
from ..specs import specs_of
from ..trajectories import Sinusoid

__all__ = [
    "FORMAT",
    "SWEEPS_DIR",
    "MODES",
    "ENGINES",
    "PARAMETERS",
    "ParameterInfo",
    "Parameter",
    "SweepSpec",
    "sweep_path",
    "load_sweep",
    "sweep_from_dict",
    "apply_parameters",
    "parameter_from_dict",
]

FORMAT = "mrafsc-sweep/1"
SWEEPS_DIR = Path(str(resources.files("mrafsc.experiments") / "sweeps"))
MODES = ("random", "grid")
RANDOM_KINDS = ("uniform", "loguniform", "normal", "choice", "integers")
GRID_KINDS = ("linspace", "geomspace")
MAX_RUNS = 10_000_000
_SWEEP_KEYS = ("base", "variant", "mode", "n", "seed", "chunk_size", "engine", "description")
_TOP_KEYS = ("sweep", "parameters", "overrides")
_DEFAULT_CHUNK = 25


@dataclass(frozen=True)
class ParameterInfo:
    """A sweepable key: where it goes, its valid range, its unit (for tables and plot axes)."""

    key: str
    low: float
    high: float
    unit: str
    doc: str
    low_inclusive: bool = True
    high_inclusive: bool = True
    integer: bool = False

    def check(self, value: Any, what: str = "value") -> float | int:
        """``value`` as float (int for integer keys) if finite and in range, else a ValueError."""
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"Parameter {self.key!r}: {what} must be a number. Got {value!r} instead.")
        try:
            v = float(value)
        except OverflowError:
            v = math.inf
        if not math.isfinite(v):
            raise ValueError(f"Parameter {self.key!r}: {what} must be finite. Got {value!r} instead.")
        if self.integer and v != round(v):
            raise ValueError(f"Parameter {self.key!r}: {what} must be an integer. Got {value!r} instead.")
        lo_ok = v >= self.low if self.low_inclusive else v > self.low
        hi_ok = v <= self.high if self.high_inclusive else v < self.high
        if not lo_ok or not hi_ok:
            lb = "[" if self.low_inclusive else "("
            rb = "]" if self.high_inclusive else ")"
            raise ValueError(
                f"Parameter {self.key!r}: {what} must be in {lb}{self.low:g}, {self.high:g}{rb} "
                f"({self.unit}). Got {value!r} instead."
            )
        return int(round(v)) if self.integer else v

    @property
    def label(self) -> str:
        """Axis label: key and unit."""
        return f"{self.key} ({self.unit})"


#: The sections whose numeric keys can be swept (the value replaces the key of the base scenario).
_SWEPT_SECTIONS = ("simulation", "plant", "sensor", "controller")


def _from_key(name: str, key: Any) -> ParameterInfo:
    """The :class:`ParameterInfo` of a declared key: its spec's bounds (unbounded: the largest TOML
    number), unit and description."""
    s = key.spec
    top = MAX_INT if s.kind == "int" else MAX_REAL
    return ParameterInfo(
        name,
        -top if s.low is None else s.low,
        top if s.high is None else s.high,
        s.unit or "-",
        s.doc,
        low_inclusive=s.low_inclusive,
        high_inclusive=s.high_inclusive,
        integer=s.kind == "int",
    )


def _parameters() -> dict[str, ParameterInfo]:
    out = {
        name: _from_key(name, key)
        for name, key in all_keys().items()
        if name.split(".")[0] in _SWEPT_SECTIONS and key.spec.numeric
    }
    # The two keys of the sweep's own: they rewrite the trajectory instead of setting one key.
    omega = all_keys()["trajectory.omega"]
    paper_omega = specs_of(Sinusoid.paper)["omega"]
    out["trajectory.omega"] = dataclasses.replace(
        _from_key("trajectory.omega", dataclasses.replace(omega, spec=paper_omega)),
        doc="sinusoid frequency (kinds paper, sine, flat schedule)",
    )
    out["trajectory_speed"] = ParameterInfo(
        "trajectory_speed",
        0.0,
        MAX_REAL,
        "x base speed",
        "factor on the base trajectory's speed (omega for paper/sine, else time_scale)",
        low_inclusive=False,
    )
    return out


PARAMETERS: dict[str, ParameterInfo] = _parameters()
"""The sweepable keys: every numeric key of ``[simulation]``, ``[plant]``, ``[sensor]`` and
``[controller]`` (their declared specs, :mod:`mrafsc.specs`), and ``trajectory.omega`` and
``trajectory_speed``. A scalar value applies to every joint for per-joint keys."""


def _check_key(key: str) -> ParameterInfo:
    if key not in PARAMETERS:
        near = difflib.get_close_matches(key, list(PARAMETERS), n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise ValueError(
            f"Unknown parameter key {short(key)} in [parameters]{hint} Supported keys: {', '.join(PARAMETERS)}."
        )
    return PARAMETERS[key]


# --------------------------------------------------------------------------------------------
# The spec
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Parameter:
    """One swept key: ``kind`` is ``grid`` (``values``) or a distribution with ``args``."""

    key: str
    kind: str
    args: tuple[Any, ...] = ()
    truncate: tuple[float, float] | None = None
    values: tuple[Any, ...] = ()

    @property
    def info(self) -> ParameterInfo:
        return PARAMETERS[self.key]

    def to_dict(self) -> dict[str, Any]:
        if self.kind == "grid":
            return {"key": self.key, "grid": list(self.values)}
        out: dict[str, Any] = {"key": self.key, self.kind: list(self.args)}
        if self.truncate is not None:
            out["truncate"] = list(self.truncate)
        return out

    def describe(self) -> str:
        if self.kind == "grid":
            vals = ", ".join(f"{v:g}" for v in self.values)
            return (
                f"grid [{vals}]"
                if len(self.values) <= 8
                else f"grid of {len(self.values)} values {self.values[0]:g} .. {self.values[-1]:g}"
            )
        text = f"{self.kind}({', '.join(f'{a:g}' for a in self.args)})"
        if self.truncate is not None:
            text += f" truncated to [{self.truncate[0]:g}, {self.truncate[1]:g}]"
        return text


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the resolved base scenario, the parameter table, the run layout.

    ``table`` maps each parameter key to its values for runs 0 .. n_runs-1 (drawn once, from
    one ``numpy.random.default_rng(seed)``, in the order the keys are written, or the grid's
    Cartesian product with the last key varying fastest).
    """

    name: str
    base: str
    base_data: dict[str, Any]
    base_dir: str | None
    variant: str | None
    mode: str
    n_runs: int
    seed: int
    chunk_size: int
    engine: str
    parameters: tuple[Parameter, ...]
    overrides: dict[str, Any]
    table: dict[str, np.ndarray] = field(repr=False, compare=False)
    n_joints: int = 3
    plant_steps_per_run: int = 0
    simulated_time_s: float = 0.0
    description: str = ""

    @property
    def n_chunks(self) -> int:
        return -(-self.n_runs // self.chunk_size)

    def chunk_indices(self, k: int) -> np.ndarray:
        """Run indices of chunk ``k``."""
        return np.arange(k * self.chunk_size, min((k + 1) * self.chunk_size, self.n_runs), dtype=np.int64)

    def run_parameters(self, i: int) -> dict[str, float | int]:
        """Parameter values of run ``i``."""
        return {k: v[i].item() for k, v in self.table.items()}

    def canonical(self) -> dict[str, Any]:
        """Everything that decides the results (hashed): resolved scenario, layout, parameters."""
        return {
            "format": FORMAT,
            "scenario": self.base_data,
            "mode": self.mode,
            "n_runs": self.n_runs,
            "seed": self.seed,
            "chunk_size": self.chunk_size,
            "engine": self.engine,
            "parameters": [p.to_dict() for p in self.parameters],
        }

    @property
    def hash(self) -> str:
        """SHA-256 of :meth:`canonical` as sorted, compact JSON."""
        text = json.dumps(to_jsonable(self.canonical()), sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def manifest(self) -> dict[str, Any]:
        from .. import __version__

        return {
            "format": FORMAT,
            "spec_hash": self.hash,
            "name": self.name,
            "description": self.description,
            "base": self.base,
            "variant": self.variant,
            "n_runs": self.n_runs,
            "n_chunks": self.n_chunks,
            "chunk_size": self.chunk_size,
            "n_joints": self.n_joints,
            "plant_steps_per_run": self.plant_steps_per_run,
            "simulated_time_s": self.simulated_time_s,
            "parameters": [p.to_dict() for p in self.parameters],
            "spec": self.canonical(),
            "mrafsc_version": __version__,
        }


def sweep_path(name: str) -> Path:
    """Path of a shipped sweep file by name (``example``, ``quick``)."""
    path = SWEEPS_DIR / f"{name.removesuffix('.toml')}.toml"
    if not is_file(path):
        names = sorted(p.stem for p in SWEEPS_DIR.glob("*.toml"))
        raise InputError(f"Unknown sweep {short(name)}{did_you_mean(name, names)} Shipped sweeps: {', '.join(names)}.")
    return path


def _resolve_config(path: str | Path) -> Path:
    p = Path(path)
    if is_file(p):
        return p
    names = sorted(q.stem for q in SWEEPS_DIR.glob("*.toml"))
    hint = "."
    if p.parent == Path(".") and not p.exists():
        try:
            return sweep_path(p.name)
        except ValueError:
            hint = did_you_mean(p.name.removesuffix(".toml"), names)
    raise FileNotFoundError(
        f"Sweep file {str(p)!r} does not exist (nor is it a shipped sweep: {', '.join(names)}){hint}"
    )


def load_sweep(path: str | Path, *, engine: str | None = None) -> SweepSpec:
    """Read and validate a sweep TOML file (or a shipped sweep by name); ValueError names the bad key.

    ``engine`` ({'auto', 'compiled', 'python'}) overrides ``[sweep] engine``.
    """
    path = _resolve_config(path)
    data = read_toml(path, what="Sweep file")
    return sweep_from_dict(data, name=path.stem, base_dir=path.parent, engine=engine)


def _resolve_base(base: Any, variant: Any, base_dir: Path | None) -> tuple[dict[str, Any], Path | None]:
    if not isinstance(base, str) or not base:
        raise ValueError(f"[sweep] 'base' must be a shipped case name or a scenario TOML path. Got {short(base)}.")
    from ..experiments.runner import scenario_path

    if base.endswith(".toml") or "/" in base or os.sep in base:
        p = Path(base)
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        if not is_file(p):
            raise ValueError(f"[sweep] 'base': the scenario file {str(p)!r} does not exist.")
    else:
        p = scenario_path(base)
    try:
        data = read_toml(p, what="The [sweep] 'base' scenario file")
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    variants = data.pop("variants", {})
    if variant is not None:
        if variant not in variants:
            near = difflib.get_close_matches(str(variant), list(variants), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else "."
            raise ValueError(
                f"[sweep] 'variant' {short(variant)} is not a variant of {short(base)}{hint} "
                f"Variants: {', '.join(variants) or 'none'}."
            )
        v = dict(variants[variant])
        v.pop("label", None)
        data = merge(data, v)
    return data, p.parent.resolve()


def _number_list(value: Any, key: str, what: str, length: int | None = None) -> list[Any]:
    if not isinstance(value, (list, tuple)) or (length is not None and len(value) != length) or not value:
        need = f"a list of {length} numbers" if length else "a non-empty list of numbers"
        raise ValueError(f"Parameter {short(key)}: {what} must be {need}. Got {short(value)} instead.")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise ValueError(f"Parameter {short(key)}: {what} must hold finite numbers. Got {short(value)} instead.")
    return list(value)


def _finite(v: float) -> bool:
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def _parse_parameter(key: str, value: Any, mode: str) -> Parameter:
    info = _check_key(key)
    if mode == "grid":
        if isinstance(value, Mapping):
            reject_unknown(value, GRID_KINDS, f"parameters.{short(key)} (grid)")
            if len(value) != 1:
                raise ValueError(f"Parameter {short(key)}: give one of {', '.join(GRID_KINDS)} or a list of values.")
            ((kind, args),) = value.items()
            lo, hi, num = _number_list(args, key, kind, 3)
            if num != int(num) or num < 1:
                raise ValueError(
                    f"Parameter {short(key)}: {kind} needs a whole number of points >= 1. Got {short(num)}."
                )
            if kind == "geomspace" and (lo <= 0 or hi <= 0):
                raise ValueError(f"Parameter {short(key)}: geomspace needs lo > 0 and hi > 0. Got {short(args)}.")
            fn = np.linspace if kind == "linspace" else np.geomspace
            vals = fn(float(lo), float(hi), int(num)).tolist()
        elif isinstance(value, (list, tuple)):
            vals = _number_list(value, key, "grid values")
        else:
            raise ValueError(
                f"Parameter {short(key)}: in grid mode give a list of values or "
                f"{{ linspace = [lo, hi, num] }}. Got {short(value)} instead."
            )
        return Parameter(key, "grid", values=tuple(info.check(v, "grid value") for v in vals))
    if not isinstance(value, Mapping):
        raise ValueError(
            f"Parameter {short(key)}: in random mode give a distribution table, one of "
            f"{', '.join(f'{{ {k} = [...] }}' for k in RANDOM_KINDS)}. Got {short(value)} instead."
        )
    kinds = [k for k in value if k in RANDOM_KINDS]
    extra = [k for k in value if k not in RANDOM_KINDS and k != "truncate"]
    if extra:
        near = difflib.get_close_matches(str(extra[0]), [*RANDOM_KINDS, "truncate"], n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise ValueError(
            f"Parameter {short(key)}: unknown distribution {short(extra[0])}{hint} "
            f"Distributions: {', '.join(RANDOM_KINDS)}."
        )
    if len(kinds) != 1:
        raise ValueError(
            f"Parameter {short(key)}: give exactly one distribution ({', '.join(RANDOM_KINDS)}). "
            f"Got {short(value)} instead."
        )
    kind = kinds[0]
    args = value[kind]
    truncate = value.get("truncate")
    if truncate is not None and kind != "normal":
        raise ValueError(f"Parameter {short(key)}: 'truncate' applies to a normal distribution only.")
    if info.integer and kind not in ("choice", "integers"):
        raise ValueError(
            f"Parameter {short(key)} takes integers: use {{ integers = [lo, hi] }} or "
            f"{{ choice = [...] }}, not {kind!r}."
        )
    if kind == "choice":
        vals = tuple(info.check(v, "choice value") for v in _number_list(args, key, "choice"))
        return Parameter(key, kind, args=vals)
    lo, hi = _number_list(args, key, kind, 2)
    if kind == "normal":
        mu, sd = float(lo), float(hi)
        if sd <= 0:
            raise ValueError(f"Parameter {short(key)}: normal = [mu, sd] needs sd > 0. Got sd = {short(sd)}.")
        if truncate is not None:
            a, b = (info.check(v, "truncate bound") for v in _number_list(truncate, key, "truncate", 2))
            if not a < b:
                raise ValueError(f"Parameter {short(key)}: truncate = [lo, hi] needs lo < hi. Got {short(truncate)}.")
            z = (min(abs(a - mu), abs(b - mu)) / sd) if not (a <= mu <= b) else 0.0
            if z > 5.0:
                raise ValueError(
                    f"Parameter {short(key)}: truncate {short(truncate)} lies more than 5 sd from mu = {mu:g}."
                )
            kept = 0.5 * (math.erf((b - mu) / (sd * math.sqrt(2.0))) - math.erf((a - mu) / (sd * math.sqrt(2.0))))
            if not kept >= 1e-3:  # rejection sampling would draw more than 1,000 values per kept one
                raise ValueError(
                    f"Parameter {short(key)}: truncate {short(truncate)} keeps {kept:.3g} of "
                    f"normal = [{mu:g}, {sd:g}]; at least 0.001 is needed (a smaller sd)."
                )
            return Parameter(key, kind, args=(mu, sd), truncate=(float(a), float(b)))
        return Parameter(key, kind, args=(mu, sd))
    lo_v = info.check(lo, f"{kind} lower bound")
    hi_v = info.check(hi, f"{kind} upper bound")
    if kind == "integers":
        if any(isinstance(x, bool) or not isinstance(x, int) for x in (lo, hi)):
            # as the scenario's own integer keys: 3.0 is a float, not an integer
            raise ValueError(f"Parameter {short(key)}: integers = [lo, hi] needs integers. Got {short(args)}.")
        lo_v, hi_v = int(lo), int(hi)
        if lo_v > hi_v:
            raise ValueError(f"Parameter {short(key)}: integers = [lo, hi] needs lo <= hi. Got {short(args)}.")
        info.check(lo_v, "integers lower bound")
        info.check(hi_v, "integers upper bound")
        return Parameter(key, kind, args=(lo_v, hi_v))
    if not lo_v < hi_v:
        raise ValueError(f"Parameter {short(key)}: {kind} = [lo, hi] needs lo < hi. Got {short(args)}.")
    if kind == "loguniform" and lo_v <= 0:
        raise ValueError(f"Parameter {short(key)}: loguniform needs lo > 0. Got {short(args)}.")
    return Parameter(key, kind, args=(float(lo_v), float(hi_v)))


def _grid_size(value: Any) -> int:
    """The number of points a grid parameter declares (1 where the value is malformed: its
    parsing reports that)."""
    if isinstance(value, (list, tuple)):
        return max(1, len(value))
    if isinstance(value, Mapping) and len(value) == 1:
        ((_, args),) = value.items()
        if isinstance(args, (list, tuple)) and len(args) == 3:
            num = args[2]
            if isinstance(num, (int, float)) and not isinstance(num, bool) and _finite(num) and num >= 1:
                return int(num)
    return 1


def _draw(p: Parameter, n: int, rng: np.random.Generator) -> np.ndarray:
    if p.kind == "uniform":
        return rng.uniform(p.args[0], p.args[1], n)
    if p.kind == "loguniform":
        return np.exp(rng.uniform(math.log(p.args[0]), math.log(p.args[1]), n))
    if p.kind == "choice":
        return np.asarray(p.args)[rng.integers(0, len(p.args), n)]
    if p.kind == "integers":
        return rng.integers(p.args[0], p.args[1], n, endpoint=True, dtype=np.int64)
    mu, sd = p.args
    if p.truncate is None:
        return rng.normal(mu, sd, n)
    a, b = p.truncate
    out = np.empty(n)
    filled = 0
    while filled < n:  # rejection sampling; the acceptance is >= P(|z| < 5 sd) bounded away from 0
        x = rng.normal(mu, sd, max(2 * (n - filled), 16))
        x = x[(x >= a) & (x <= b)][: n - filled]
        out[filled : filled + x.size] = x
        filled += x.size
    return out


def _parameter_table(params: Sequence[Parameter], mode: str, n: int, seed: int) -> dict[str, np.ndarray]:
    if mode == "grid":
        combos = list(itertools.product(*(p.values for p in params)))
        table = {p.key: np.asarray([c[j] for c in combos]) for j, p in enumerate(params)}
    else:
        rng = np.random.default_rng(seed)
        table = {p.key: _draw(p, n, rng) for p in params}
    out = {}
    for p in params:
        info = p.info
        col = np.asarray(table[p.key], dtype=np.int64 if info.integer else float)
        bad = ~np.isfinite(col.astype(float))
        lo_bad = col < info.low if info.low_inclusive else col <= info.low
        bad |= lo_bad | (col > info.high)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"Parameter {p.key!r}: {int(bad.sum())} of {n} drawn values fall outside its range "
                f"[{info.low:g}, {info.high:g}] ({info.unit}), e.g. run {i}: {col[i]!r}; give the "
                f"normal distribution a truncate = [lo, hi] inside the range."
            )
        out[p.key] = col
    return out


def apply_parameters(base: Mapping[str, Any], params: Mapping[str, Any], n_joints: int) -> dict[str, Any]:
    """The scenario dictionary of one run: ``base`` with the swept values set."""
    d = copy.deepcopy(dict(base))
    for key, value in params.items():
        if key == "trajectory_speed":
            continue
        section, name = key.split(".", 1)
        table = d.setdefault(section, {})
        if key == "trajectory.omega":
            kind = table.get("kind")
            if kind == "paper":
                table["omega"] = float(value)
            elif kind in ("sine", "schedule") and "omega" in table:
                table["omega"] = [float(value)] * n_joints
            else:
                raise ValueError(
                    "Parameter 'trajectory.omega' needs a [trajectory] of kind 'paper', "
                    f"or 'sine' / 'schedule' with an 'omega' key; the base has kind {kind!r}. "
                    "Use 'trajectory_speed' instead."
                )
        else:
            table[name] = value
    if "trajectory_speed" in params:
        f = float(params["trajectory_speed"])
        traj = d.setdefault("trajectory", {})
        if traj.get("kind") in ("paper", "sine") and "omega" in traj and "time_scale" not in traj:
            w = traj["omega"]
            traj["omega"] = [float(x) * f for x in w] if isinstance(w, list) else float(w) * f
        else:
            traj["time_scale"] = float(traj.get("time_scale", 1.0)) * f
    return d


def sweep_from_dict(
    data: Mapping[str, Any], *, name: str = "sweep", base_dir: Path | None = None, engine: str | None = None
) -> SweepSpec:
    """Build a :class:`SweepSpec` from a parsed sweep TOML; every error is a ValueError naming its key.

    Each run is ``Scenario.run(engine=spec.engine)``: ``auto`` runs the compiled loop whenever
    the run's scenario has a compiled form and the readable loop otherwise, ``compiled`` makes a
    run without one an error, ``python`` always runs the readable loop. ``engine`` overrides
    ``[sweep] engine`` (default ``auto``).
    """
    reject_unknown(data, _TOP_KEYS, "top level (sections)")
    sw = data.get("sweep")
    if not isinstance(sw, Mapping):
        raise ValueError("The sweep file needs a [sweep] table with at least 'base'.")
    reject_unknown(sw, _SWEEP_KEYS, "sweep")
    if "base" not in sw:
        raise ValueError("The key 'base' in [sweep] is required (a shipped case name or a scenario TOML path).")
    mode = sw.get("mode", "random")
    if mode not in MODES:
        raise ValueError(f"[sweep] 'mode' must be one of {', '.join(MODES)}. Got {short(mode)} instead.")
    engine = sw.get("engine", "auto") if engine is None else engine
    if not isinstance(engine, str) or engine not in ENGINES:
        raise ValueError(
            f"[sweep] 'engine' must be one of {', '.join(map(repr, ENGINES))}. Got {short(engine)} instead."
        )
    seed = sw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**63 - 1:
        raise ValueError(f"[sweep] 'seed' must be an integer in [0, 2**63 - 1]. Got {short(seed)} instead.")
    chunk = sw.get("chunk_size", _DEFAULT_CHUNK)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or not 1 <= chunk <= 2**63 - 1:
        raise ValueError(f"[sweep] 'chunk_size' must be an integer in [1, 2**63 - 1]. Got {short(chunk)} instead.")
    desc = sw.get("description", "")
    if not isinstance(desc, str):
        raise ValueError(f"[sweep] 'description' must be a string. Got {short(desc)} instead.")
    raw = data.get("parameters", {})
    if not isinstance(raw, Mapping) or not raw:
        raise ValueError("The sweep file needs a non-empty [parameters] table (dotted scenario key = values).")
    if mode == "grid":  # the run count from the declared sizes, before any grid is built
        n_declared = math.prod(_grid_size(v) for v in raw.values())
        if n_declared > MAX_RUNS:
            raise ValueError(
                f"[sweep] The grid has {n_declared} runs; at most {MAX_RUNS} are supported (shorten its lists or "
                "the num of linspace / geomspace)."
            )
    params = tuple(_parse_parameter(str(k), v, mode) for k, v in raw.items())
    if mode == "grid":
        if "n" in sw:
            raise ValueError("[sweep] 'n' applies to mode = 'random'; a grid runs every combination of its lists.")
        n = math.prod(len(p.values) for p in params)
    else:
        if "n" not in sw:
            raise ValueError("The key 'n' in [sweep] is required with mode = 'random' (number of runs).")
        n = sw["n"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"[sweep] 'n' must be an integer >= 1. Got {short(n)} instead.")
    if n > MAX_RUNS:
        raise ValueError(
            f"[sweep] The sweep has {short(n)} runs; at most {MAX_RUNS} are supported (lower 'n' or the grid's lists)."
        )
    overrides = data.get("overrides", {})
    if not isinstance(overrides, Mapping):
        raise ValueError("[overrides] must be a table of scenario sections.")
    base_data, scen_dir = _resolve_base(sw["base"], sw.get("variant"), base_dir)
    if overrides:
        base_data = merge(base_data, overrides)
    try:
        scenario = scenario_from_dict(base_data, name=name, base_dir=scen_dir)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"The base scenario ({sw['base']!r} with [overrides]) is invalid: {exc}") from exc
    n_joints = scenario.plant.n_joints
    table = _parameter_table(params, mode, n, seed)
    # Each key at its extremes, the others at the base: a value the scenario refuses is an error now.
    for p in params:
        col = table[p.key]
        for v in {col.min().item(), col.max().item()}:
            try:
                scenario_from_dict(apply_parameters(base_data, {p.key: v}, n_joints), base_dir=scen_dir)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"Parameter {p.key!r} = {short(v)} is refused by the scenario: {exc}") from exc
    sim = scenario.simulation
    return SweepSpec(
        name=name,
        base=str(sw["base"]),
        base_data=base_data,
        base_dir=str(scen_dir) if scen_dir else None,
        variant=sw.get("variant"),
        mode=mode,
        n_runs=int(n),
        seed=int(seed),
        chunk_size=int(chunk),
        engine=engine,
        parameters=params,
        overrides=dict(overrides),
        table=table,
        n_joints=n_joints,
        plant_steps_per_run=int(sim.n_steps * sim.substeps),
        simulated_time_s=float(sim.duration),
        description=desc,
    )


def parameter_from_dict(d: Mapping[str, Any]) -> Parameter:
    """The :class:`Parameter` of one entry of :meth:`Parameter.to_dict` (as the manifest stores it)."""
    d = dict(d)
    key = d.pop("key")
    if "grid" in d:
        return Parameter(key, "grid", values=tuple(d["grid"]))
    tr = d.pop("truncate", None)
    ((kind, args),) = d.items()
    return Parameter(key, kind, args=tuple(args), truncate=tuple(tr) if tr else None)
