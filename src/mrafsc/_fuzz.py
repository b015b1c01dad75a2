"""A seeded mutation fuzzer over the shipped scenario and sweep files.

    python -m mrafsc._fuzz --mutants 1000 --seed 1          # the long mode: a table of outcomes
    MRAFSC_FUZZ_LONG=1 pytest tests/fuzz                     # the same through the test suite

Each mutant is one shipped file (``experiments/cases/*.toml``, ``experiments/sweeps/*.toml``)
with one mutation of one of the classes in :data:`CLASSES`: a deleted key, a value of the
wrong type, NaN or infinity, a huge or negative number, a list of the wrong length, a ragged
list, deep nesting, an unknown key, a long string, broken syntax, a bad path. The mutant is
loaded (``load_scenario`` / ``load_sweep``) and, for a fraction of the scenarios, run with
``mrafsc run --quick`` in-process. The oracle: the answer is acceptance or one error line of
fewer than 500 characters naming a table, key or file (the command's exit code 2), never
another exception, never longer than the time limit; mutations that always make a file
invalid (wrong types, NaN, huge numbers, unknown keys, nesting, broken syntax, bad paths) must
be refused.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import math
import random
import signal
import tempfile
import time
import tomllib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["CLASSES", "Mutant", "Outcome", "seeds", "mutants", "check", "fuzz", "table", "main"]

#: Mutation classes. Those in :data:`MUST_REFUSE` always make the file invalid.
CLASSES = (
    "delete_key",
    "wrong_type",
    "nan_inf",
    "huge",
    "negative",
    "wrong_length",
    "ragged",
    "deep_nesting",
    "unknown_key",
    "long_string",
    "broken_syntax",
    "bad_path",
)
MUST_REFUSE = {"wrong_type", "nan_inf", "huge", "ragged", "deep_nesting", "unknown_key", "broken_syntax", "bad_path"}
#: Tables whose content is free-form (mutations there may be accepted).
_FREE = ("meta",)


@dataclass(frozen=True)
class Mutant:
    """One mutated file: its text, where it came from and what was changed."""

    source: str
    kind: str  # "scenario" or "sweep"
    cls: str
    where: str  # dotted key path of the mutation
    text: str
    must_refuse: bool


@dataclass(frozen=True)
class Outcome:
    """The answer to one mutant: ``accepted``, ``refused`` or a failure of the oracle
    (``accepted_invalid``, ``bad_message``, ``crash``, ``hang``)."""

    mutant: Mutant
    result: str
    message: str
    seconds: float


def seeds() -> list[tuple[str, str, str]]:
    """``(name, kind, text)`` of every shipped scenario and sweep file."""
    from importlib import resources

    root = Path(str(resources.files("mrafsc.experiments")))
    out = []
    for kind, folder in (("scenario", "cases"), ("sweep", "sweeps")):
        for p in sorted((root / folder).glob("*.toml")):
            out.append((f"{folder}/{p.name}", kind, p.read_text(encoding="utf-8")))
    return out


# ------------------------------------------------------------------------------- TOML writer
def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_scalar(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v).__name__)  # pragma: no cover


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "_-" for c in k) else json.dumps(k)


def dumps(d: dict[str, Any]) -> str:
    """TOML text of a parsed dictionary (tables as headers, deeper dicts inline)."""
    lines: list[str] = []
    top = {k: v for k, v in d.items() if not isinstance(v, dict)}
    for k, v in top.items():
        lines.append(f"{_key(k)} = {_scalar(v)}")

    def emit(prefix: str, t: dict[str, Any]) -> None:
        flat = {k: v for k, v in t.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in t.items() if isinstance(v, dict)}
        lines.append("")
        lines.append(f"[{prefix}]")
        for k, v in flat.items():
            lines.append(f"{_key(k)} = {_scalar(v)}")
        for k, v in subs.items():
            emit(f"{prefix}.{_key(k)}", v)

    for k, v in d.items():
        if isinstance(v, dict):
            emit(_key(k), v)
    return "\n".join(lines).lstrip("\n") + "\n"


# ------------------------------------------------------------------------------- mutations
def _paths(d: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    if isinstance(d, dict):
        for k, v in d.items():
            yield (*prefix, k), v
            yield from _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            if isinstance(v, dict):
                yield from _paths(v, (*prefix, i))


def _get_parent(d: Any, path: tuple[Any, ...]) -> Any:
    for k in path[:-1]:
        d = d[k]
    return d


def _leaves(d: dict[str, Any], pred: Any) -> list[tuple[tuple[Any, ...], Any]]:
    return [(p, v) for p, v in _paths(d) if p[0] not in _FREE and pred(p, v)]


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _mutate(data: dict[str, Any], text: str, cls: str, rng: random.Random) -> tuple[str, str, bool] | None:
    """``(text, where, must_refuse)`` of one mutation of class ``cls``, or None if none applies."""
    d = copy.deepcopy(data)

    def pick(cands: list[Any]) -> Any:
        return cands[rng.randrange(len(cands))] if cands else None

    def dotted(p: tuple[Any, ...]) -> str:
        return ".".join(str(x) for x in p)

    def put(p: tuple[Any, ...], value: Any) -> None:
        _get_parent(d, p)[p[-1]] = value

    if cls == "broken_syntax":
        lines = text.splitlines()
        i = rng.randrange(len(lines))
        breakers = ["[", "x = ", "= 1", '"unterminated', "a = [1, 2", "[[", "k = 1 2", "\x00"]
        lines.insert(i, rng.choice(breakers))
        return "\n".join(lines) + "\n", f"line {i + 1}", True
    if cls == "delete_key":
        p = pick(_leaves(d, lambda p, v: True))
        if p is None:
            return None
        del _get_parent(d, p[0])[p[0][-1]]
        return dumps(d), dotted(p[0]), False
    if cls == "unknown_key":
        tables = [p for p, v in _paths(d) if isinstance(v, dict) and p[0] not in _FREE and p[0] != "parameters"]
        tables.append(())
        p = pick(tables)
        target = d
        for k in p:
            target = target[k]
        base = rng.choice(list(target) or ["key"])
        name = rng.choice([base + "x", base[:-1] if len(base) > 1 else "zz", "colour", base.upper() + "_"])
        if name in target:
            name += "_unknown"
        target[name] = 1.0
        return dumps(d), dotted((*p, name)), True
    if cls == "wrong_type":
        p = pick(_leaves(d, lambda p, v: p[-1] not in ("label", "description")))
        if p is None:
            return None
        path, v = p
        if isinstance(v, bool):
            new = rng.choice(["yes", 1, [True]])
        elif _is_num(v):
            new = rng.choice(["fast", True, {"a": 1}, str(v)])
        elif isinstance(v, str):
            new = rng.choice([3, [v], {"v": v}, True])
        elif isinstance(v, list):
            new = rng.choice(["list", True, {"a": 1}])
        else:  # a table
            new = rng.choice([5, "table", [1, 2]])
        put(path, new)
        return dumps(d), dotted(path), True
    if cls in ("nan_inf", "huge", "negative"):
        nums = _leaves(d, lambda p, v: _is_num(v) or (isinstance(v, list) and v and all(_is_num(x) for x in v)))
        p = pick(nums)
        if p is None:
            return None
        path, v = p
        if cls == "nan_inf":
            new_v: Any = rng.choice([math.nan, math.inf, -math.inf])
        elif cls == "huge":
            new_v = rng.choice([1e300, 10**400, -(10**30), 1e13])
        else:
            new_v = -abs(v if _is_num(v) else v[0]) - rng.choice([1, 0.5, 1000])
        if isinstance(v, list):
            v = list(v)
            v[rng.randrange(len(v))] = new_v
            put(path, v)
        else:
            put(path, new_v)
        return dumps(d), dotted(path), cls != "negative"
    if cls in ("wrong_length", "ragged"):
        p = pick(_leaves(d, lambda p, v: isinstance(v, list) and v and all(_is_num(x) for x in v)))
        if p is None:
            return None
        path, v = p
        if cls == "wrong_length":
            new = v[:-1] if len(v) > 1 and rng.random() < 0.5 else [*v, v[-1]]
        else:
            new = [[v[0]], list(v)]
        put(path, new)
        return dumps(d), dotted(path), cls == "ragged"
    if cls == "deep_nesting":
        p = pick(_leaves(d, lambda p, v: not isinstance(v, dict)))
        if p is None:
            return None
        depth = rng.choice([10, 100, 1000])
        key = p[0][-1]
        out = text.splitlines()
        nest = "[" * depth + "1.0" + "]" * depth
        for i, ln in enumerate(out):
            if ln.split("=")[0].strip() == key and "=" in ln:
                out[i] = f"{key} = {nest}"
                return "\n".join(out) + "\n", dotted(p[0]), True
        return None
    if cls == "long_string":
        p = pick(_leaves(d, lambda p, v: isinstance(v, str)))
        if p is None:
            return None
        put(p[0], "x" * rng.choice([300, 5000, 100_000]))
        return dumps(d), dotted(p[0]), False
    if cls == "bad_path":
        p = pick(_leaves(d, lambda p, v: p[-1] in ("path", "base") and isinstance(v, str)))
        if p is None:
            return None
        put(
            p[0],
            rng.choice(
                [
                    "/proc/self/mem",
                    "/nonexistent/robot.urdf",
                    "/tmp",
                    "no_such_case",
                    "missing.toml",
                    "example-robot-data:nope.urdf",
                    "",
                ]
            ),
        )
        return dumps(d), dotted(p[0]), True
    raise ValueError(cls)  # pragma: no cover


def mutants(n: int, seed: int) -> list[Mutant]:
    """``n`` mutants, the classes taken in turn, the file and the place drawn from ``seed``."""
    rng = random.Random(seed)
    src = [(name, kind, text, tomllib.loads(text)) for name, kind, text in seeds()]
    out: list[Mutant] = []
    i = 0
    while len(out) < n:
        cls = CLASSES[i % len(CLASSES)]
        i += 1
        name, kind, text, data = src[rng.randrange(len(src))]
        m = _mutate(data, text, cls, rng)
        if m is None:
            continue
        out.append(Mutant(name, kind, cls, m[1], m[0], m[2]))
    return out


# ------------------------------------------------------------------------------- the oracle
class _Timeout(Exception):
    pass


@contextlib.contextmanager
def _time_limit(seconds: float) -> Iterator[None]:
    def on_alarm(signum: int, frame: Any) -> None:
        raise _Timeout

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _names_something(msg: str) -> bool:
    return ("[" in msg and "]" in msg) or "'" in msg or "file" in msg.lower()


def check(m: Mutant, *, run: bool = False, time_limit: float = 30.0) -> Outcome:
    """Load (and with ``run``, run with ``--quick`` through the command line) one mutant."""
    from .cli import main
    from .config import load_scenario
    from .sweep import load_sweep

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mutant.toml"
        path.write_text(m.text, encoding="utf-8")
        t0 = time.perf_counter()
        msg = ""
        try:
            with _time_limit(time_limit):
                if run and m.kind == "scenario":
                    err = io.StringIO()
                    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                        code = main(["run", "--config", str(path), "--out", str(Path(tmp) / "out"), "--quick"])
                    msg = err.getvalue().strip()
                    result = {0: "accepted", 2: "refused"}.get(code, f"exit {code}")
                    if result == "refused" and "Traceback" in msg:
                        result = "crash"
                    msg = msg.removeprefix("mrafsc run: error: ")
                else:
                    (load_scenario if m.kind == "scenario" else load_sweep)(path)
                    result = "accepted"
        except _Timeout:
            result, msg = "hang", f"more than {time_limit:g} s"
        except (ValueError, TypeError, OSError, KeyError, MemoryError) as exc:
            result, msg = "refused", str(exc)
        except Exception as exc:  # noqa: BLE001 - the oracle: anything else is a defect
            result, msg = "crash", f"{type(exc).__name__}: {exc}"[:300]
        seconds = time.perf_counter() - t0
    if result == "refused" and ("\n" in msg or len(msg) >= 500 or not msg or not _names_something(msg)):
        result = "bad_message"
    if result == "accepted" and m.must_refuse:
        result = "accepted_invalid"
    return Outcome(m, result, msg, seconds)


def fuzz(n: int, seed: int, *, run_fraction: float = 0.1, time_limit: float = 30.0) -> list[Outcome]:
    """Check ``n`` mutants; every ``1 / run_fraction``-th scenario mutant is also run."""
    every = max(int(round(1 / run_fraction)), 1) if run_fraction > 0 else 0
    out = []
    for i, m in enumerate(mutants(n, seed)):
        out.append(check(m, run=bool(every) and i % every == 0, time_limit=time_limit))
    return out


GOOD = ("accepted", "refused")


def table(outcomes: list[Outcome]) -> str:
    """Mutants per class and their outcomes, as a Markdown table."""
    results = ["refused", "accepted", "accepted_invalid", "bad_message", "crash", "hang"]
    extra = sorted({o.result for o in outcomes} - set(results))
    results += extra
    count = Counter((o.mutant.cls, o.result) for o in outcomes)
    per = Counter(o.mutant.cls for o in outcomes)
    lines = ["| class | mutants | " + " | ".join(results) + " |", "|---|---|" + "---|" * len(results)]
    for cls in CLASSES:
        lines.append(f"| {cls} | {per[cls]} | " + " | ".join(str(count[(cls, r)]) for r in results) + " |")
    tot = Counter(o.result for o in outcomes)
    lines.append(f"| **all** | {len(outcomes)} | " + " | ".join(str(tot[r]) for r in results) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the fuzzer, print the table and the failures; exit 1 if the oracle failed."""
    ap = argparse.ArgumentParser(prog="python -m mrafsc._fuzz", description=__doc__.split("\n")[0])
    ap.add_argument("--mutants", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--run-fraction", type=float, default=0.1, help="scenario mutants also run with --quick")
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per mutant")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    outcomes = fuzz(args.mutants, args.seed, run_fraction=args.run_fraction, time_limit=args.time_limit)
    print(table(outcomes))
    bad = [o for o in outcomes if o.result not in GOOD]
    for o in bad[:50]:
        print(f"- {o.result}: {o.mutant.source} {o.mutant.cls} {o.mutant.where}: {o.message[:300]}")
    slowest = max(outcomes, key=lambda o: o.seconds)
    print(
        f"{len(outcomes)} mutants in {time.perf_counter() - t0:.0f} s (slowest {slowest.seconds:.1f} s: "
        f"{slowest.mutant.cls} {slowest.mutant.where}); {len(bad)} failures of the oracle"
    )
    return 1 if bad else 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
