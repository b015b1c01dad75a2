r"""Monte-Carlo and grid sweeps of scenarios, run on Dask, streamed to disk, resumable.

A sweep file says which scenario to start from and which of its keys to vary::

    [sweep]
    base = "case1"          # a shipped case name, or a path to a scenario TOML (relative to this file)
    variant = "with_layer"  # optional: a [variants.NAME] table of a shipped case
    mode = "random"         # "random" (n draws) or "grid" (every combination)
    n = 10000               # random only
    seed = 2026             # seed of the one numpy Generator that draws every parameter
    chunk_size = 50         # runs per task and per file DIR/chunks/chunk_00012.npz
    engine = "auto"         # "auto" (compiled when it can), "python" or "fast"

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

Execution: each chunk of run indices is one Dask task returning one column table; the client
writes it atomically as it arrives. ``DIR/manifest.json`` holds the spec and its SHA-256;
rerunning the same command on the same folder skips the chunks already on disk, and a
different spec into the same folder is refused. A run whose arm runs away (non-finite state
or command) is a row with ``diverged = True`` and NaN metrics, not a crash.

Throughput is counted in *plant steps*: one fixed-step RK4 integration step of the whole arm
(n_control_steps x substeps per run; 12 s at 200 Hz x 5 substeps = 12,000 per run), summed
over the runs that finished and divided by the wall time of the execution phase.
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
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import is_file
from .config import merge, read_toml, reject_unknown, scenario_from_dict, short
from .io import atomic_save_npz, atomic_write_json, atomic_write_text, to_jsonable

__all__ = [
    "PARAMETERS",
    "ParameterInfo",
    "Parameter",
    "SweepSpec",
    "SweepReport",
    "SWEEPS_DIR",
    "sweep_path",
    "load_sweep",
    "sweep_from_dict",
    "apply_parameters",
    "run_sweep",
    "run_chunk",
    "load_results",
    "summarize",
    "run_sweep_cli",
]

FORMAT = "mrafsc-sweep/1"
SWEEPS_DIR = Path(str(resources.files("mrafsc.experiments") / "sweeps"))
MODES = ("random", "grid")
ENGINES = ("auto", "python", "fast")
RANDOM_KINDS = ("uniform", "loguniform", "normal", "choice", "integers")
GRID_KINDS = ("linspace", "geomspace")
MAX_RUNS = 10_000_000
_SWEEP_KEYS = ("base", "variant", "mode", "n", "seed", "chunk_size", "engine", "description")
_TOP_KEYS = ("sweep", "parameters", "overrides")
_DEFAULT_CHUNK = 25
_N_EE = 3  # end-effector position axes X, Y, Z


# --------------------------------------------------------------------------------------------
# Parameters that can be swept
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParameterInfo:
    """A sweepable key: where it goes, its valid range, its unit (for tables and plot axes)."""

    key: str
    low: float
    high: float
    unit: str
    doc: str
    low_inclusive: bool = True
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
        if not lo_ok or v > self.high:
            lb = "[" if self.low_inclusive else "("
            raise ValueError(f"Parameter {self.key!r}: {what} must be in {lb}{self.low:g}, {self.high:g}] "
                             f"({self.unit}). Got {value!r} instead.")
        return int(round(v)) if self.integer else v

    @property
    def label(self) -> str:
        """Axis label: key and unit."""
        return f"{self.key} ({self.unit})"


def _p(key: str, low: float, high: float, unit: str, doc: str, **kw: Any) -> tuple[str, ParameterInfo]:
    return key, ParameterInfo(key, low, high, unit, doc, **kw)


PARAMETERS: dict[str, ParameterInfo] = dict([
    _p("plant.payload_mass", 0.0, 50.0, "kg", "payload point mass carried by the wrist"),
    _p("plant.payload_attach_time", 0.0, 1e6, "s", "time from which the payload is carried"),
    _p("plant.friction_scale", 0.0, 10.0, "x nominal", "factor on the viscous and Coulomb gear friction"),
    _p("controller.eta", 0.0, 1e6, "1/s", "learning rate (one value for every joint)", low_inclusive=False),
    _p("controller.Phi", 0.0, 10.0, "normalized", "boundary-layer width, |s| < Phi S", low_inclusive=False),
    _p("controller.mu", 0.0, 10.0, "-", "e-modification rate"),
    _p("controller.beta", 0.0, 1e3, "1/s", "sliding-surface slope", low_inclusive=False),
    _p("controller.scale", 0.0, 1e2, "rad/s", "normalization S of the sliding variable", low_inclusive=False),
    _p("controller.theta_max", 0.0, 1e3, "-", "consequent bound", low_inclusive=False),
    _p("controller.output_gain", 0.0, 1e2, "V", "volts per unit fuzzy output", low_inclusive=False),
    _p("trajectory.omega", 0.0, 50.0, "rad/s", "sinusoid frequency (kinds paper, sine, flat schedule)"),
    _p("trajectory_speed", 0.0, 10.0, "x base speed", "factor on the base trajectory's speed "
       "(omega for paper/sine, else time_scale)", low_inclusive=False),
    _p("sensor.noise_std", 0.0, 0.1, "rad", "Gaussian encoder angle noise"),
    _p("sensor.delay_samples", 0, 100, "samples", "measurement delay", integer=True),
    _p("simulation.seed", 0, 2**63 - 1, "-", "seed of the run's Generator (sensor noise, faults)",
       integer=True),
])
"""The sweepable keys. A scalar value applies to every joint for per-joint controller gains."""


def _check_key(key: str) -> ParameterInfo:
    if key not in PARAMETERS:
        near = difflib.get_close_matches(key, list(PARAMETERS), n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise ValueError(f"Unknown parameter key {short(key)} in [parameters]{hint} "
                         f"Supported keys: {', '.join(PARAMETERS)}.")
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
            return f"grid [{vals}]" if len(self.values) <= 8 else f"grid of {len(self.values)} values " \
                f"{self.values[0]:g} .. {self.values[-1]:g}"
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
        from . import __version__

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
        near = difflib.get_close_matches(name, names, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise ValueError(f"Unknown sweep {short(name)}{hint} Shipped sweeps: {', '.join(names)}.")
    return path


def _resolve_config(path: str | Path) -> Path:
    p = Path(path)
    if is_file(p):
        return p
    if p.parent == Path(".") and not p.exists():
        try:
            return sweep_path(p.name)
        except ValueError:
            pass
    raise FileNotFoundError(f"Sweep file {str(p)!r} does not exist (nor is it a shipped sweep: "
                            f"{', '.join(sorted(q.stem for q in SWEEPS_DIR.glob('*.toml')))}).")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file (or a shipped sweep by name); ValueError names the bad key."""
    path = _resolve_config(path)
    data = read_toml(path, what="Sweep file")
    return sweep_from_dict(data, name=path.stem, base_dir=path.parent)


def _resolve_base(base: Any, variant: Any, base_dir: Path | None) -> tuple[dict[str, Any], Path | None]:
    if not isinstance(base, str) or not base:
        raise ValueError(f"[sweep] 'base' must be a shipped case name or a scenario TOML path. Got {short(base)}.")
    from .experiments.runner import scenario_path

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
            raise ValueError(f"[sweep] 'variant' {short(variant)} is not a variant of {short(base)}{hint} "
                             f"Variants: {', '.join(variants) or 'none'}.")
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
                raise ValueError(f"Parameter {short(key)}: give one of {', '.join(GRID_KINDS)} "
                                 "or a list of values.")
            (kind, args), = value.items()
            lo, hi, num = _number_list(args, key, kind, 3)
            if num != int(num) or num < 1:
                raise ValueError(f"Parameter {short(key)}: {kind} needs a whole number of points >= 1. "
                                 f"Got {short(num)}.")
            if kind == "geomspace" and (lo <= 0 or hi <= 0):
                raise ValueError(f"Parameter {short(key)}: geomspace needs lo > 0 and hi > 0. Got {short(args)}.")
            fn = np.linspace if kind == "linspace" else np.geomspace
            vals = fn(float(lo), float(hi), int(num)).tolist()
        elif isinstance(value, (list, tuple)):
            vals = _number_list(value, key, "grid values")
        else:
            raise ValueError(f"Parameter {short(key)}: in grid mode give a list of values or "
                             f"{{ linspace = [lo, hi, num] }}. Got {short(value)} instead.")
        return Parameter(key, "grid", values=tuple(info.check(v, "grid value") for v in vals))
    if not isinstance(value, Mapping):
        raise ValueError(f"Parameter {short(key)}: in random mode give a distribution table, one of "
                         f"{', '.join(f'{{ {k} = [...] }}' for k in RANDOM_KINDS)}. Got {short(value)} instead.")
    kinds = [k for k in value if k in RANDOM_KINDS]
    extra = [k for k in value if k not in RANDOM_KINDS and k != "truncate"]
    if extra:
        near = difflib.get_close_matches(str(extra[0]), [*RANDOM_KINDS, "truncate"], n=1, cutoff=0.5)
        hint = f"; did you mean {near[0]!r}?" if near else "."
        raise ValueError(f"Parameter {short(key)}: unknown distribution {short(extra[0])}{hint} "
                         f"Distributions: {', '.join(RANDOM_KINDS)}.")
    if len(kinds) != 1:
        raise ValueError(f"Parameter {short(key)}: give exactly one distribution ({', '.join(RANDOM_KINDS)}). "
                         f"Got {short(value)} instead.")
    kind = kinds[0]
    args = value[kind]
    truncate = value.get("truncate")
    if truncate is not None and kind != "normal":
        raise ValueError(f"Parameter {short(key)}: 'truncate' applies to a normal distribution only.")
    if info.integer and kind not in ("choice", "integers"):
        raise ValueError(f"Parameter {short(key)} takes integers: use {{ integers = [lo, hi] }} or "
                         f"{{ choice = [...] }}, not {kind!r}.")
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
                raise ValueError(f"Parameter {short(key)}: truncate {short(truncate)} lies more than 5 sd "
                                 f"from mu = {mu:g}.")
            kept = 0.5 * (math.erf((b - mu) / (sd * math.sqrt(2.0))) - math.erf((a - mu) / (sd * math.sqrt(2.0))))
            if not kept >= 1e-3:  # rejection sampling would draw more than 1,000 values per kept one
                raise ValueError(f"Parameter {short(key)}: truncate {short(truncate)} keeps {kept:.3g} of "
                                 f"normal = [{mu:g}, {sd:g}]; at least 0.001 is needed (a smaller sd).")
            return Parameter(key, kind, args=(mu, sd), truncate=(float(a), float(b)))
        return Parameter(key, kind, args=(mu, sd))
    lo_v = info.check(lo, f"{kind} lower bound")
    hi_v = info.check(hi, f"{kind} upper bound")
    if kind == "integers":
        if not float(lo).is_integer() or not float(hi).is_integer():
            raise ValueError(f"Parameter {short(key)}: integers = [lo, hi] needs whole numbers. Got {short(args)}.")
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
        out[filled: filled + x.size] = x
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
                f"normal distribution a truncate = [lo, hi] inside the range.")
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
                raise ValueError("Parameter 'trajectory.omega' needs a [trajectory] of kind 'paper', "
                                 f"or 'sine' / 'schedule' with an 'omega' key; the base has kind {kind!r}. "
                                 "Use 'trajectory_speed' instead.")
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


def sweep_from_dict(data: Mapping[str, Any], *, name: str = "sweep",
                    base_dir: Path | None = None) -> SweepSpec:
    """Build a :class:`SweepSpec` from a parsed sweep TOML; every error is a ValueError naming its key."""
    reject_unknown(data, _TOP_KEYS, "top level (sections)")
    sw = data.get("sweep")
    if not isinstance(sw, Mapping):
        raise ValueError("The sweep file needs a [sweep] table with at least 'base'.")
    reject_unknown(sw, _SWEEP_KEYS, "sweep")
    if "base" not in sw:
        raise ValueError("The key 'base' in [sweep] is required (a shipped case name or a scenario "
                         "TOML path).")
    mode = sw.get("mode", "random")
    if mode not in MODES:
        raise ValueError(f"[sweep] 'mode' must be one of {', '.join(MODES)}. Got {short(mode)} instead.")
    engine = sw.get("engine", "auto")
    if engine not in ENGINES:
        raise ValueError(f"[sweep] 'engine' must be one of {', '.join(ENGINES)}. Got {short(engine)} instead.")
    seed = sw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**63 - 1:
        raise ValueError(f"[sweep] 'seed' must be an integer in [0, 2**63 - 1]. Got {short(seed)} instead.")
    chunk = sw.get("chunk_size", _DEFAULT_CHUNK)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"[sweep] 'chunk_size' must be an integer >= 1. Got {short(chunk)} instead.")
    desc = sw.get("description", "")
    if not isinstance(desc, str):
        raise ValueError(f"[sweep] 'description' must be a string. Got {short(desc)} instead.")
    raw = data.get("parameters", {})
    if not isinstance(raw, Mapping) or not raw:
        raise ValueError("The sweep file needs a non-empty [parameters] table "
                         "(dotted scenario key = values).")
    params = tuple(_parse_parameter(str(k), v, mode) for k, v in raw.items())
    if mode == "grid":
        if "n" in sw:
            raise ValueError("[sweep] 'n' applies to mode = 'random'; a grid runs every combination "
                             "of its lists.")
        n = math.prod(len(p.values) for p in params)
    else:
        if "n" not in sw:
            raise ValueError("The key 'n' in [sweep] is required with mode = 'random' (number of runs).")
        n = sw["n"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"[sweep] 'n' must be an integer >= 1. Got {short(n)} instead.")
    if n > MAX_RUNS:
        raise ValueError(f"The sweep has {n} runs; at most {MAX_RUNS} are supported.")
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
        name=name, base=str(sw["base"]), base_data=base_data, base_dir=str(scen_dir) if scen_dir else None,
        variant=sw.get("variant"), mode=mode, n_runs=int(n), seed=int(seed), chunk_size=int(chunk),
        engine=engine, parameters=params, overrides=dict(overrides), table=table, n_joints=n_joints,
        plant_steps_per_run=int(sim.n_steps * sim.substeps), simulated_time_s=float(sim.duration),
        description=desc,
    )


# --------------------------------------------------------------------------------------------
# Running one chunk (in a Dask worker or in-process)
# --------------------------------------------------------------------------------------------
_FAST: dict[str, Any] = {}


def _fast_module() -> tuple[Any, str]:
    """``(mrafsc.fast.closed_loop or None, reason)``, imported once per process."""
    if "mod" not in _FAST:
        try:
            import importlib

            mod = importlib.import_module("mrafsc.fast.closed_loop")
            if not all(hasattr(mod, f) for f in ("run_fast", "simulate_fast", "supports_fast")):
                raise ImportError("mrafsc.fast.closed_loop has no run_fast/simulate_fast/supports_fast")
            _FAST["mod"], _FAST["reason"] = mod, ""
        except ImportError as exc:
            _FAST["mod"], _FAST["reason"] = None, f"fast path not importable ({exc})"
    return _FAST["mod"], _FAST["reason"]


def _choose_engine(scenario: Any, mode: str) -> tuple[str, str, Any]:
    if mode == "python":
        return "python", "engine = 'python' requested", None
    mod, reason = _fast_module()
    if mod is not None:
        ok, why = mod.supports_fast(scenario)
        if ok:
            return "fast", "", mod
        reason = f"not supported by the fast path: {why}"
    if mode == "fast":
        raise ValueError(f"[sweep] engine = 'fast' was requested but {reason}.")
    return "python", reason, None


_SCALAR_METRICS = ("saturation_fraction", "theta_max_abs", "final_theta_norm")
# The metrics a chunk stores (SimulationResult.metrics computes only these).
_CHUNK_METRICS = ("rms_error_deg", "max_error_deg", "ee_rms_error_mm", "ee_max_error_mm", "chattering_tv",
                  *_SCALAR_METRICS, "joint_limit_violation", "wall_time_s")


def _empty_columns(k: int, n: int, keys: Sequence[str]) -> dict[str, np.ndarray]:
    cols: dict[str, np.ndarray] = {
        "index": np.zeros(k, dtype=np.int64),
        "rms_error_deg": np.full((k, n), np.nan), "max_error_deg": np.full((k, n), np.nan),
        "ee_rms_error_mm": np.full((k, _N_EE), np.nan), "ee_max_error_mm": np.full((k, _N_EE), np.nan),
        "chattering_tv": np.full((k, n), np.nan),
        **{m: np.full(k, np.nan) for m in _SCALAR_METRICS},
        "joint_limit_violation": np.zeros(k, dtype=bool), "diverged": np.zeros(k, dtype=bool),
        "wall_time_s": np.zeros(k), "cpu_time_s": np.zeros(k), "sim_time_s": np.full(k, np.nan),
        "plant_steps": np.zeros(k, dtype=np.int64),
    }
    for key in keys:
        cols[f"param.{key}"] = np.zeros(k, dtype=np.int64 if PARAMETERS[key].integer else float)
    return cols


def run_chunk(task: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Run the runs of one chunk and return their rows as columns (the content of one chunk file).

    ``task`` holds ``base`` (scenario dict), ``base_dir``, ``indices``, ``params`` (key -> values,
    aligned with indices), ``engine`` and ``n_joints``. Runs that diverge are rows with
    ``diverged = True`` and NaN metrics.
    """
    base, base_dir = task["base"], Path(task["base_dir"]) if task.get("base_dir") else None
    idx = list(task["indices"])
    keys = list(task["params"])
    n = int(task["n_joints"])
    cols = _empty_columns(len(idx), n, keys)
    engines, reasons, messages = [], [], []
    for r, i in enumerate(idx):
        values = {k: task["params"][k][r] for k in keys}
        t0, c0 = time.perf_counter(), time.process_time()
        data = apply_parameters(base, values, n)
        try:
            scenario = scenario_from_dict(data, name=f"run{i}", base_dir=base_dir)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"Run {i} with {values} is not a valid scenario: {exc}") from exc
        engine, reason, mod = _choose_engine(scenario, task["engine"])
        msg = ""
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore", RuntimeWarning)
                # _choose_engine has run supports_fast: run_fast would run it again
                result = mod.simulate_fast(scenario) if engine == "fast" else scenario.run(engine="python")
            m = result.metrics(keys=_CHUNK_METRICS)
            finite = all(np.all(np.isfinite(np.asarray(m[k], dtype=float)))
                         for k in ("rms_error_deg", "max_error_deg", "ee_rms_error_mm"))
            if not finite:
                raise FloatingPointError("non-finite tracking error in the result")
        except (FloatingPointError, np.linalg.LinAlgError) as exc:
            m, msg = None, (str(exc) or type(exc).__name__)[:300]
        cols["index"][r] = i
        for k in keys:
            cols[f"param.{k}"][r] = values[k]
        if m is None:
            cols["diverged"][r] = True
        else:
            for k in ("rms_error_deg", "max_error_deg", "chattering_tv"):
                cols[k][r] = m[k]
            for k in ("ee_rms_error_mm", "ee_max_error_mm"):
                cols[k][r] = m[k]
            for k in _SCALAR_METRICS:
                cols[k][r] = m[k]
            cols["joint_limit_violation"][r] = bool(m["joint_limit_violation"])
            cols["sim_time_s"][r] = float(m["wall_time_s"])
            cols["plant_steps"][r] = scenario.simulation.n_steps * scenario.simulation.substeps
        cols["wall_time_s"][r] = time.perf_counter() - t0
        cols["cpu_time_s"][r] = time.process_time() - c0
        engines.append(engine)
        reasons.append(reason)
        messages.append(msg)
    cols["engine"] = np.asarray(engines, dtype="<U6")
    cols["engine_reason"] = np.asarray(reasons, dtype=str)
    cols["message"] = np.asarray(messages, dtype=str)
    return cols


# --------------------------------------------------------------------------------------------
# The output folder
# --------------------------------------------------------------------------------------------
def _chunk_name(k: int, n_chunks: int) -> str:
    return f"chunk_{k:0{max(5, len(str(n_chunks - 1)))}d}.npz"


def _read_manifest(out: Path) -> dict[str, Any] | None:
    p = out / "manifest.json"
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{str(p)!r} is not a readable sweep manifest ({exc}); "
                         "use a new --out folder.") from None


def _prepare(spec: SweepSpec, out: Path) -> Path:
    """Write or check the manifest; return the chunks folder."""
    out.mkdir(parents=True, exist_ok=True)
    chunks = out / "chunks"
    old = _read_manifest(out)
    if old is None:
        if chunks.is_dir() and any(chunks.glob("chunk_*.npz")):
            raise ValueError(f"{str(chunks)!r} holds chunk files but {str(out / 'manifest.json')!r} is "
                             "missing; cannot tell which sweep they belong to. Use a new --out folder.")
        atomic_write_json(out / "manifest.json", spec.manifest())
    elif old.get("spec_hash") != spec.hash:
        raise ValueError(
            f"The folder {str(out)!r} holds a different sweep (spec hash {str(old.get('spec_hash'))[:12]}, "
            f"{old.get('name')!r}); this spec hashes to {spec.hash[:12]}. A sweep resumes only with the "
            "same spec: use a new --out folder, or restore the original sweep file.")
    chunks.mkdir(exist_ok=True)
    for tmp in chunks.glob(".chunk_*.tmp"):  # left by a process killed mid-write
        tmp.unlink(missing_ok=True)
    return chunks


def _load_chunk(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _done_chunks(spec: SweepSpec, chunks: Path) -> set[int]:
    done = set()
    for k in range(spec.n_chunks):
        p = chunks / _chunk_name(k, spec.n_chunks)
        if not p.is_file():
            continue
        try:
            c = _load_chunk(p)
            ok = str(c["spec_hash"]) == spec.hash and np.array_equal(c["index"], spec.chunk_indices(k))
        except Exception:  # noqa: BLE001 - an unreadable chunk is rerun
            ok = False
        if ok:
            done.add(k)
        else:
            warnings.warn(f"{p} is unreadable or belongs to another spec; it will be rerun.", stacklevel=2)
            p.unlink()
    return done


def _task(spec: SweepSpec, k: int) -> dict[str, Any]:
    idx = spec.chunk_indices(k)
    return {"base": spec.base_data, "base_dir": spec.base_dir, "indices": idx.tolist(),
            "params": {key: col[idx].tolist() for key, col in spec.table.items()},
            "engine": spec.engine, "n_joints": spec.n_joints}


def _write_chunk(spec: SweepSpec, chunks: Path, k: int, cols: dict[str, np.ndarray]) -> Path:
    arrays = dict(cols)
    arrays["spec_hash"] = np.asarray(spec.hash)
    arrays["chunk"] = np.asarray(k)
    return atomic_save_npz(chunks / _chunk_name(k, spec.n_chunks), arrays)


def load_results(out_dir: str | Path) -> dict[str, np.ndarray]:
    """Every finished run of the sweep in ``out_dir``, as columns sorted by run index.

    Columns: ``index``, ``param.<key>`` per swept key, ``rms_error_deg`` / ``max_error_deg`` /
    ``chattering_tv`` (runs, joints; deg, deg, V/s), ``ee_rms_error_mm`` / ``ee_max_error_mm``
    (runs, 3; mm), ``saturation_fraction``, ``theta_max_abs``, ``final_theta_norm``,
    ``joint_limit_violation``, ``diverged``, ``message``, ``engine``, ``engine_reason``,
    ``wall_time_s`` and ``cpu_time_s`` (the run in its worker, scenario build included),
    ``sim_time_s`` (the loop only, wall), ``plant_steps``.
    """
    out = Path(out_dir)
    man = _read_manifest(out)
    if man is None:
        raise FileNotFoundError(f"{str(out)!r} has no manifest.json: not a sweep folder.")
    parts = [_load_chunk(p) for p in sorted((out / "chunks").glob("chunk_*.npz"))]
    parts = [p for p in parts if str(p["spec_hash"]) == man["spec_hash"]]
    if not parts:
        return {}
    keys = [k for k in parts[0] if k not in ("spec_hash", "chunk")]
    cols = {k: np.concatenate([p[k] for p in parts]) for k in keys}
    order = np.argsort(cols["index"], kind="stable")
    return {k: v[order] for k, v in cols.items()}


# --------------------------------------------------------------------------------------------
# Execution
# --------------------------------------------------------------------------------------------
@dataclass
class SweepReport:
    """What one invocation of :func:`run_sweep` did."""

    out_dir: Path
    n_runs: int
    n_chunks: int
    chunks_skipped: int
    chunks_executed: int
    runs_executed: int
    runs_diverged: int
    engines: dict[str, int]
    executor: str
    workers: int
    startup_s: float
    execution_s: float
    plant_steps: int
    worker_seconds: float
    cpu_seconds: float
    complete: bool

    @property
    def runs_per_s(self) -> float:
        return self.runs_executed / self.execution_s if self.execution_s > 0 else float("nan")

    @property
    def plant_steps_per_s(self) -> float:
        return self.plant_steps / self.execution_s if self.execution_s > 0 else float("nan")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["out_dir"] = str(self.out_dir)
        d["runs_per_s"] = self.runs_per_s
        d["plant_steps_per_s"] = self.plant_steps_per_s
        return d


def _serial_results(tasks: dict[int, dict[str, Any]]) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    for k, task in tasks.items():
        yield k, run_chunk(task)


def _dask_results(client: Any, tasks: dict[int, dict[str, Any]], token: str
                  ) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    from distributed import as_completed

    futures = {client.submit(run_chunk, task, key=f"mrafsc-sweep-{token}-{k}", pure=False): k
               for k, task in tasks.items()}
    try:
        for fut in as_completed(list(futures)):
            cols = fut.result()
            k = futures[fut]
            fut.release()
            yield k, cols
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)


def _worker_env() -> dict[str, str]:
    # One thread per worker process for every numeric library: two cores run two simulations.
    return {name: "1" for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                   "MKL_NUM_THREADS")}


def _warm_worker(base: dict[str, Any], base_dir: str | None, engine: str) -> str:
    """Import the simulation stack in this process and, unless the engine is 'python', run the
    base scenario for three control periods on the fast path, so that its numba kernels are
    compiled (or loaded from numba's cache) before the clock starts. Never raises: a real run
    reports any problem."""
    if engine == "python":
        return "python"
    mod, reason = _fast_module()
    if mod is None:
        return reason
    try:
        rate = float(base["simulation"].get("control_rate", 200.0))
        short = merge(base, {"simulation": {"duration": 3.0 / rate, "transient": 0.0}})
        sc = scenario_from_dict(short, base_dir=Path(base_dir) if base_dir else None)
        ok, why = mod.supports_fast(sc)
        if not ok:
            return why
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            mod.run_fast(sc)
    except Exception as exc:  # noqa: BLE001 - warm-up only
        return f"warm-up failed: {exc}"
    return "fast"


def _warm(client: Any, spec: SweepSpec) -> int:
    """Wait for a worker, warm one (it compiles and fills numba's cache), then the others
    (they load it); return the number of workers."""
    try:
        client.wait_for_workers(1, timeout=60)
    except TimeoutError:
        raise ValueError("The Dask scheduler has no workers (waited 60 s); start some with "
                         "'dask worker ADDRESS'.") from None
    args = (spec.base_data, spec.base_dir, spec.engine)
    addrs = sorted(client.scheduler_info().get("workers", {}))
    client.run(_warm_worker, *args, workers=addrs[:1])
    return len(client.run(_warm_worker, *args))


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Any | None = None,
    progress: bool = True,
    max_chunks: int | None = None,
    on_chunk: Callable[[int, dict[str, np.ndarray]], None] | None = None,
) -> SweepReport:
    """Run the chunks of ``spec`` not yet in ``out_dir`` and write each as it completes.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path
        Output folder; holds ``manifest.json`` and ``chunks/``. A rerun resumes.
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://host:8786``).
    workers : int, optional
        Without ``scheduler``: number of local worker processes of a ``LocalCluster``
        (default: the cores this process may use); 0 runs the chunks serially in this process.
    client : distributed.Client, optional
        An existing client to submit to (it is not closed).
    progress : bool
        A tqdm bar (runs) on stderr.
    max_chunks : int, optional
        Stop after this many chunks have been written (to test resuming).
    on_chunk : callable, optional
        Called with (chunk number, columns) after each chunk is written.
    """
    out = Path(out_dir)
    if workers is not None and (isinstance(workers, bool) or int(workers) < 0):
        raise ValueError(f"--workers must be >= 0. Got {workers!r} instead.")
    if workers is not None and (scheduler or client is not None):
        raise ValueError("Give --workers (a local cluster, 0 = in-process) or --scheduler, not both: "
                         "the scheduler's cluster has its own workers.")
    if spec.engine == "fast" and _fast_module()[0] is None:
        raise ValueError(f"[sweep] engine = 'fast' was requested but the {_fast_module()[1]}; "
                         "use engine = 'auto' to fall back to the Python loop.")
    chunks = _prepare(spec, out)
    done = _done_chunks(spec, chunks)
    todo = [k for k in range(spec.n_chunks) if k not in done]
    if max_chunks is not None:
        todo = todo[: max(0, int(max_chunks))]
    tasks = {k: _task(spec, k) for k in todo}
    n_workers = _default_workers() if workers is None else int(workers)
    own_client = own_cluster = None
    t_start = time.perf_counter()
    if not tasks:
        executor, n_workers = "none", 0
    elif client is not None:
        executor = f"dask client {getattr(client.scheduler, 'address', '?')}"
        n_workers = _warm(client, spec)
    elif scheduler:
        from distributed import Client

        own_client = client = Client(scheduler)
        executor = f"dask scheduler {scheduler}"
        n_workers = _warm(client, spec)
    elif n_workers == 0:
        executor = "serial (in-process)"
        _warm_worker(spec.base_data, spec.base_dir, spec.engine)
    else:
        import logging

        from distributed import Client, LocalCluster

        n_workers = min(n_workers, len(tasks))
        # No dashboard; the scheduler's small HTTP server (health, metrics) on a free port, so a
        # cluster already on 8787 causes no warning.
        own_cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                                   silence_logs=logging.ERROR, env=_worker_env())
        own_client = client = Client(own_cluster)
        _warm(client, spec)
        executor = f"dask LocalCluster ({n_workers} processes x 1 thread)"
    t_exec = time.perf_counter()
    bar = None
    n_todo = sum(len(t["indices"]) for t in tasks.values())
    if progress and tasks:
        from tqdm import tqdm

        bar = tqdm(total=n_todo, unit="run", desc=f"mrafsc sweep {spec.name}", dynamic_ncols=True,
                   file=sys.stderr)
    runs = diverged = steps = 0
    wsec = csec = 0.0
    engines: dict[str, int] = {}
    n_written = 0
    stream = _serial_results(tasks) if client is None else _dask_results(client, tasks, spec.hash[:10])
    try:
        for k, cols in stream:
            _write_chunk(spec, chunks, k, cols)
            n_written += 1
            runs += len(cols["index"])
            diverged += int(cols["diverged"].sum())
            steps += int(cols["plant_steps"][~cols["diverged"]].sum())
            wsec += float(cols["wall_time_s"].sum())
            csec += float(cols["cpu_time_s"].sum())
            for e in cols["engine"].tolist():
                engines[e] = engines.get(e, 0) + 1
            if on_chunk is not None:
                on_chunk(k, cols)
            if bar is not None:
                el = time.perf_counter() - t_exec
                bar.set_postfix_str(f"{runs / el:.2f} runs/s, {diverged} diverged, {','.join(engines)}",
                                    refresh=False)
                bar.update(len(cols["index"]))
    finally:
        t_end = time.perf_counter()
        stream.close()  # cancels the futures not gathered yet, while the client is still open
        if bar is not None:
            bar.close()
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
    complete = len(done) + n_written == spec.n_chunks
    return SweepReport(out, spec.n_runs, spec.n_chunks, len(done), n_written, runs, diverged, engines,
                       executor, n_workers, t_exec - t_start, t_end - t_exec, steps, wsec, csec, complete)


# --------------------------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------------------------
def _quantiles(x: np.ndarray) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {k: float("nan") for k in ("min", "p05", "p25", "p50", "p75", "p95", "p99", "max", "mean")}
    q = np.quantile(x, [0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 1.0])
    return {**dict(zip(("min", "p05", "p25", "p50", "p75", "p95", "p99", "max"), q.tolist(), strict=True)),
            "mean": float(x.mean())}


def _bins(values: np.ndarray, kind: str) -> list[tuple[str, np.ndarray]]:
    """(label, mask) per bin: each value of a grid or choice (or of few integers), else up to 5
    equal-width bins over the drawn range."""
    u = np.unique(values)
    if kind in ("grid", "choice") or (kind == "integers" and u.size <= 12) or u.size == 1:
        return [(f"{v:g}", values == v) for v in u]
    edges = np.linspace(values.min(), values.max(), min(5, u.size) + 1)
    out = []
    for a, b in itertools.pairwise(edges):
        last = b == edges[-1]
        m = (values >= a) & ((values <= b) if last else (values < b))
        out.append((f"[{a:.4g}, {b:.4g}{']' if last else ')'}", m))
    return out


def _score(cols: dict[str, np.ndarray]) -> np.ndarray:
    """Worst-joint RMS error (deg) per run; +inf for a run that diverged."""
    s = np.nanmax(np.where(np.isfinite(cols["rms_error_deg"]), cols["rms_error_deg"], -np.inf), axis=1)
    return np.where(cols["diverged"] | ~np.isfinite(s), np.inf, s)


def _stats(cols: dict[str, np.ndarray], m: np.ndarray) -> dict[str, Any]:
    ok = m & ~cols["diverged"]
    s = _score(cols)[ok]
    rms = cols["rms_error_deg"][ok]
    return {
        "runs": int(m.sum()), "diverged": int((m & cols["diverged"]).sum()),
        "median_rms_error_deg": (np.median(rms, axis=0).tolist() if rms.size
                                 else [float("nan")] * rms.shape[1]),
        "median_worst_rms_deg": float(np.median(s)) if s.size else float("nan"),
        "p95_worst_rms_deg": float(np.quantile(s, 0.95)) if s.size else float("nan"),
        "max_worst_rms_deg": float(np.max(s)) if s.size else float("nan"),
    }


def _fmt(v: Any, digits: int = 4) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    f = float(v)
    if not math.isfinite(f):
        return "inf" if f > 0 else ("-" if math.isnan(f) else "-inf")
    return f"{f:.{digits}g}"


def _plots(spec_params: Sequence[Parameter], cols: dict[str, np.ndarray], out: Path, title: str,
           worst: np.ndarray) -> list[Path]:
    from matplotlib.ticker import MaxNLocator

    from .experiments.plotting import plt, save_figure

    written: list[Path] = []
    ok = ~cols["diverged"]
    rms = cols["rms_error_deg"][ok]
    n = cols["rms_error_deg"].shape[1]
    fig, axes = plt.subplots(1, n, figsize=(3.4 * n, 3.2), squeeze=False)
    for j, ax in enumerate(axes[0]):
        x = rms[:, j]
        x = x[np.isfinite(x)]
        if x.size:
            pos = x[x > 0]
            if pos.size > 1 and pos.max() / pos.min() > 30.0:  # a wide spread: log bins
                bins = np.geomspace(pos.min(), pos.max() * 1.0001, 31)
                ax.set_xscale("log")
            else:
                bins = min(30, max(5, int(np.sqrt(x.size))))
            ax.hist(x, bins=bins, color="#1f3b73", alpha=0.85)
            med = float(np.median(x))
            ax.axvline(med, color="#c0392b", ls="--", lw=1.2, label=f"median {med:.3g} deg")
            ax.legend(fontsize=8)
        ax.set_xlabel(f"joint {j + 1} RMS error q_d - q (deg)")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("runs")
    nd = int(cols["diverged"].sum())
    fig.suptitle(f"{title}: RMS tracking error after the transient, {ok.sum()} runs"
                 + (f" ({nd} diverged, not shown)" if nd else ""), fontsize=10)
    written += save_figure(fig, out, "error_distribution")

    k = len(spec_params)
    ncol = min(3, k)
    nrow = -(-k // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.0 * ncol, 3.2 * nrow), squeeze=False)
    score = _score(cols)
    finite = np.isfinite(score)
    top = float(score[finite].max()) * 1.15 if finite.any() else 1.0
    worst_mask = np.zeros(score.size, dtype=bool)
    worst_mask[worst] = True
    for a, p in enumerate(spec_params):
        ax = axes[a // ncol, a % ncol]
        x = cols[f"param.{p.key}"].astype(float)
        ax.scatter(x[finite & ~worst_mask], score[finite & ~worst_mask], s=8, color="#1f3b73", alpha=0.5,
                   label="runs", rasterized=bool(score.size > 2000))  # keeps the SVG small
        ax.scatter(x[finite & worst_mask], score[finite & worst_mask], s=28, facecolors="none",
                   edgecolors="#c0392b", label="10 worst")
        if (~finite).any():
            ax.scatter(x[~finite], np.full((~finite).sum(), top), marker="x", color="#c0392b", s=30,
                       label="diverged (drawn at top)")
        if p.kind == "loguniform" or (p.kind == "grid" and x.min() > 0 and x.max() / x.min() >= 50):
            ax.set_xscale("log")
        ax.set_xlabel(p.info.label)
        ax.set_ylabel("worst-joint RMS error (deg)")
        ax.grid(alpha=0.3)
        if a == 0:
            ax.legend(fontsize=7)
    for a in range(k, nrow * ncol):
        axes[a // ncol, a % ncol].set_visible(False)
    fig.suptitle(f"{title}: worst-joint RMS tracking error vs each swept parameter", fontsize=10)
    fig.tight_layout()
    written += save_figure(fig, out, "worst_cases")
    return written


def summarize(out_dir: str | Path, *, spec: SweepSpec | None = None, report: SweepReport | None = None,
              plots: bool = True) -> dict[str, Any]:
    """Write ``summary.json``, ``summary.md``, ``error_distribution.png`` and ``worst_cases.png``.

    The ranking score is the worst joint's RMS error (deg, after the transient); a diverged run
    ranks above every finished one.
    """
    out = Path(out_dir)
    man = _read_manifest(out)
    if man is None:
        raise FileNotFoundError(f"{str(out)!r} has no manifest.json: not a sweep folder.")
    params = spec.parameters if spec is not None else tuple(
        _parameter_from_dict(d) for d in man["parameters"])
    cols = load_results(out)
    n_done = int(cols["index"].size) if cols else 0
    summary: dict[str, Any] = {
        "name": man["name"], "spec_hash": man["spec_hash"], "n_runs": man["n_runs"], "runs_done": n_done,
        "complete": n_done == man["n_runs"], "plant_steps_per_run": man["plant_steps_per_run"],
        "simulated_time_s": man["simulated_time_s"],
        "parameters": {p.key: p.describe() for p in params},
    }
    log = out / "invocations.jsonl"
    if report is not None:
        inv = {"finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **report.to_dict()}
        if report.runs_executed:
            inv["extrapolated_10000_runs_s"] = 10_000 / report.runs_per_s
        old = log.read_text(encoding="utf-8") if log.is_file() else ""
        atomic_write_text(log, old + json.dumps(to_jsonable(inv), allow_nan=False) + "\n")
    invocations = [json.loads(line) for line in (log.read_text(encoding="utf-8").splitlines()
                                                 if log.is_file() else []) if line.strip()]
    summary["invocations"] = invocations
    ran = [i for i in invocations if i.get("runs_executed")]
    if ran:
        summary["last_invocation"] = ran[-1]
    if not cols:
        atomic_write_json(out / "summary.json", summary)
        atomic_write_text(out / "summary.md", f"# Sweep {man['name']}\n\nNo finished runs yet.\n")
        return summary
    div = cols["diverged"]
    ok = ~div
    n = cols["rms_error_deg"].shape[1]
    engines, counts = np.unique(cols["engine"], return_counts=True)
    summary["diverged"] = int(div.sum())
    summary["engines"] = dict(zip(engines.tolist(), counts.tolist(), strict=True))
    reasons = {r: int((cols["engine_reason"] == r).sum()) for r in np.unique(cols["engine_reason"]) if r}
    summary["python_engine_reasons"] = reasons
    summary["joint_limit_violations"] = int(cols["joint_limit_violation"][ok].sum())
    summary["worker_seconds_per_run"] = float(np.mean(cols["wall_time_s"]))
    summary["cpu_seconds_per_run"] = float(np.mean(cols["cpu_time_s"]))
    summary["quantiles"] = {
        **{f"rms_error_deg_joint{j + 1}": _quantiles(cols["rms_error_deg"][ok, j]) for j in range(n)},
        **{f"max_error_deg_joint{j + 1}": _quantiles(cols["max_error_deg"][ok, j]) for j in range(n)},
        "worst_joint_rms_deg": _quantiles(_score(cols)[ok]),
        "ee_rms_error_mm_norm": _quantiles(np.linalg.norm(cols["ee_rms_error_mm"][ok], axis=1)),
        "saturation_fraction": _quantiles(cols["saturation_fraction"][ok]),
    }
    summary["bins"] = {p.key: [{"bin": label, **_stats(cols, m)}
                               for label, m in _bins(cols[f"param.{p.key}"], p.kind)] for p in params}
    score = _score(cols)
    worst = np.argsort(-score, kind="stable")[:10]
    summary["worst"] = [{
        "index": int(cols["index"][i]),
        "parameters": {p.key: cols[f"param.{p.key}"][i].item() for p in params},
        "rms_error_deg": cols["rms_error_deg"][i].tolist(),
        "max_error_deg": cols["max_error_deg"][i].tolist(),
        "diverged": bool(div[i]), "message": str(cols["message"][i]), "engine": str(cols["engine"][i]),
    } for i in worst]
    atomic_write_json(out / "summary.json", summary)
    atomic_write_text(out / "summary.md", _markdown(summary, params, n))
    if plots:
        _plots(params, cols, out, man["name"], worst)
    return summary


def _parameter_from_dict(d: Mapping[str, Any]) -> Parameter:
    d = dict(d)
    key = d.pop("key")
    if "grid" in d:
        return Parameter(key, "grid", values=tuple(d["grid"]))
    tr = d.pop("truncate", None)
    (kind, args), = d.items()
    return Parameter(key, kind, args=tuple(args), truncate=tuple(tr) if tr else None)


def _markdown(s: dict[str, Any], params: Sequence[Parameter], n: int) -> str:
    L = [f"# Sweep `{s['name']}`", ""]
    L.append(f"{s['runs_done']} of {s['n_runs']} runs finished"
             + ("" if s["complete"] else " (**incomplete**: rerun the same command to resume)")
             + f"; {s['diverged']} diverged; {s['joint_limit_violations']} left the joint limits. "
             f"Engines: {', '.join(f'{k} {v}' for k, v in s['engines'].items())}. "
             f"Spec hash `{s['spec_hash'][:12]}`.")
    if s.get("python_engine_reasons"):
        L.append("")
        L += [f"- python engine because {r} ({c} runs)" for r, c in s["python_engine_reasons"].items()]
    L += ["", "Parameters:", ""]
    L += [f"- `{p.key}` ({p.info.unit}): {p.describe()}" for p in params]
    inv = s.get("last_invocation")
    if inv:
        L += ["", "## Throughput (last invocation that ran anything)", ""]
        if inv["runs_executed"]:
            L.append(f"Finished {inv['finished']}. "
                     f"{inv['runs_executed']} runs in {inv['execution_s']:.1f} s on {inv['executor']} "
                     f"(+ {inv['startup_s']:.1f} s start-up): **{inv['runs_per_s']:.3g} runs/s**, "
                     f"**{inv['plant_steps_per_s']:.3g} plant steps/s** (one RK4 step of the whole arm; "
                     f"{s['plant_steps_per_run']} per {s['simulated_time_s']:g} s run); "
                     f"{inv['worker_seconds'] / max(inv['runs_executed'], 1):.3g} worker wall-s and "
                     f"{inv['cpu_seconds'] / max(inv['runs_executed'], 1):.3g} CPU-s per run. "
                     f"At this rate 10,000 runs take {inv['extrapolated_10000_runs_s'] / 60:.1f} min.")
        else:
            L.append(f"Nothing to run: all {inv['n_chunks']} chunks were already on disk.")
    L += ["", "## RMS tracking error quantiles (deg, after the transient, finished runs)", ""]
    qs = ("min", "p05", "p25", "p50", "p75", "p95", "p99", "max", "mean")
    L.append("| quantity | " + " | ".join(qs) + " |")
    L.append("|---|" + "---|" * len(qs))
    rows = [(f"RMS joint {j + 1}", f"rms_error_deg_joint{j + 1}") for j in range(n)]
    rows += [(f"max joint {j + 1}", f"max_error_deg_joint{j + 1}") for j in range(n)]
    rows += [("worst-joint RMS", "worst_joint_rms_deg"), ("EE RMS norm (mm)", "ee_rms_error_mm_norm"),
             ("saturation fraction", "saturation_fraction")]
    for label, key in rows:
        L.append(f"| {label} | " + " | ".join(_fmt(s["quantiles"][key][q]) for q in qs) + " |")
    L += ["", "## Per-parameter bins", "",
          "Worst-joint RMS = the largest of the joints' RMS errors (deg); diverged runs are counted, "
          "not averaged.", ""]
    for p in params:
        L += [f"### `{p.key}` ({p.info.unit})", ""]
        L.append("| bin | runs | diverged | " + " | ".join(f"median RMS j{j + 1}" for j in range(n))
                 + " | median worst | p95 worst | max worst |")
        L.append("|---|---|---|" + "---|" * (n + 3))
        for b in s["bins"][p.key]:
            L.append(f"| {b['bin']} | {b['runs']} | {b['diverged']} | "
                     + " | ".join(_fmt(v) for v in b["median_rms_error_deg"])
                     + f" | {_fmt(b['median_worst_rms_deg'])} | {_fmt(b['p95_worst_rms_deg'])} | "
                     f"{_fmt(b['max_worst_rms_deg'])} |")
        L.append("")
    L += ["## The 10 worst runs", ""]
    L.append("| rank | run | " + " | ".join(f"`{p.key}`" for p in params) + " | "
             + " | ".join(f"RMS j{j + 1}" for j in range(n)) + " | max err (deg) | diverged |")
    L.append("|---|---|" + "---|" * (len(params) + n + 2))
    for r, w in enumerate(s["worst"], 1):
        mx = max((v for v in w["max_error_deg"] if v is not None and math.isfinite(v)), default=float("nan"))
        L.append(f"| {r} | {w['index']} | " + " | ".join(_fmt(w["parameters"][p.key]) for p in params) + " | "
                 + " | ".join(_fmt(v if v is not None else float("nan")) for v in w["rms_error_deg"])
                 + f" | {_fmt(mx)} | {'yes: ' + w['message'][:60] if w['diverged'] else 'no'} |")
    L += ["", "Plots: `error_distribution.png` (RMS error per joint), `worst_cases.png` (worst-joint RMS "
          "error vs each parameter, the 10 worst circled).", ""]
    return "\n".join(L)


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
def run_sweep_cli(config_path: str | Path, out_dir: str | Path, *, scheduler: str | None = None,
                  workers: int | None = None, progress: bool = True) -> int:
    """``mrafsc sweep``: validate, run (or resume), summarize, print one report; returns 0."""
    spec = load_sweep(config_path)
    out = Path(out_dir)
    report = run_sweep(spec, out, scheduler=scheduler, workers=workers, progress=progress)
    summary = summarize(out, spec=spec, report=report)
    eng = ", ".join(f"{k} {v}" for k, v in summary.get("engines", {}).items())
    print(f"sweep {spec.name}: {summary['runs_done']}/{spec.n_runs} runs ({report.runs_executed} run now, "
          f"{report.chunks_skipped} chunks resumed) on {report.executor}; engine {eng}; "
          f"{summary.get('diverged', 0)} diverged")
    if report.runs_executed:
        print(f"throughput: {report.runs_per_s:.3g} runs/s, {report.plant_steps_per_s:.3g} plant steps/s "
              f"(RK4 steps of the arm), execution {report.execution_s:.1f} s "
              f"+ start-up {report.startup_s:.1f} s; "
              f"10,000 runs would take {10_000 / report.runs_per_s / 60:.1f} min at this rate; "
              f"{report.cpu_seconds / report.runs_executed:.3g} CPU-s per run")
    q = summary.get("quantiles", {}).get("worst_joint_rms_deg")
    if q:
        print(f"worst-joint RMS error: median {q['p50']:.4g} deg, p95 {q['p95']:.4g} deg, "
              f"max {q['max']:.4g} deg")
    print(f"wrote {out / 'summary.md'}, {out / 'summary.json'}, {out / 'error_distribution.png'}, "
          f"{out / 'worst_cases.png'}")
    return 0
