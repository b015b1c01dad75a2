"""A seeded mutation fuzzer over the shipped scenario and sweep files and the files they point at.

    python tools/fuzz.py --mutants 1000 --seed 1          # the long mode: a table of outcomes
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

Half the mutants (``--files-fraction``) are of the files a scenario points at
(:data:`FILE_CLASSES`): the URDF and MJCF model files of the shipped scenarios (a number of an
element the dynamics read made NaN, a word, negative or huge; an element deleted; a name
duplicated; a second parent; a zero axis; broken, truncated or entity-declaring XML; a 4 MiB
comment; a 10,000-link chain), a theta0 file (empty, truncated, a bare .npy, complex, strings,
NaN, the wrong shape, an empty history, thousands of members, a forged size, objects, random
bytes), a result's .npz and .json (a list, no meta, a bad period, broken JSON, another file's
digest, truncated, complex, wrong shapes, unknown arrays, a forged size, decreasing time) and a
sweep folder (a manifest that is a list, cut or a link to /dev/zero; a chunk cut, of objects, of a
forged size or of thousands of members). Mutants are checked in a child process, so that a crash
of the interpreter is counted, not fatal.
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

__all__ = [
    "CLASSES",
    "FILE_CLASSES",
    "FILE_KINDS",
    "Mutant",
    "Outcome",
    "seeds",
    "mutants",
    "file_mutants",
    "check",
    "fuzz",
    "table",
    "main",
]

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
    "out_of_range",
    "bad_choice",
)
MUST_REFUSE = {
    "wrong_type",
    "nan_inf",
    "huge",
    "ragged",
    "deep_nesting",
    "unknown_key",
    "broken_syntax",
    "bad_path",
    "out_of_range",
    "bad_choice",
}
#: Tables whose content is free-form (mutations there may be accepted).
_FREE = ("meta",)


@dataclass(frozen=True)
class Mutant:
    """One mutated file: its text, where it came from and what was changed."""

    source: str
    kind: str  # "scenario" or "sweep", or a file a scenario points at: see FILE_KINDS
    cls: str
    where: str  # dotted key path of the mutation, or the element of a file
    text: str  # the TOML file (for "result" and "sweep_folder": empty)
    must_refuse: bool
    files: tuple[tuple[str, bytes], ...] = ()  # further files written beside it: (name, content)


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
    if cls in ("out_of_range", "bad_choice"):
        return _spec_mutation(d, cls, rng)
    raise ValueError(cls)  # pragma: no cover


def _spec_mutation(d: dict[str, Any], cls: str, rng: random.Random) -> tuple[str, str, bool] | None:
    """A value just outside a key's declared bounds, or a string outside its choices
    (:mod:`mrafsc.specs`, read through :func:`mrafsc.config.tables.key_at`)."""
    from mrafsc.config.tables import key_at

    def spec(p: tuple[Any, ...]) -> Any:
        key = key_at(d, p)
        return None if key is None else key.spec

    if cls == "bad_choice":
        cands = [(p, s) for p, v in _leaves(d, lambda p, v: isinstance(v, str)) if (s := spec(p)) and s.choices]
        if not cands:
            return None
        path, s = cands[rng.randrange(len(cands))]
        new: Any = rng.choice([s.choices[0] + "x", s.choices[-1].upper(), "none", ""])
        _get_parent(d, path)[path[-1]] = new
        return dumps(d), ".".join(str(x) for x in path), True
    numeric = _leaves(d, lambda p, v: _is_num(v) or (isinstance(v, list) and v and all(_is_num(x) for x in v)))
    cands = [(p, v, s) for p, v in numeric if (s := spec(p)) and (s.low is not None or s.high is not None)]
    if not cands:
        return None
    path, v, s = cands[rng.randrange(len(cands))]
    step = 1 if s.kind == "int" else rng.choice([1e-3, 0.5, 10.0])
    edges = []
    if s.low is not None:
        edges += [s.low - step] + ([] if s.low_inclusive else [s.low])
    if s.high is not None:
        edges += [s.high + step] + ([] if s.high_inclusive else [s.high])
    bad = rng.choice(edges)
    bad = int(bad) if s.kind == "int" else float(bad)
    if isinstance(v, list):
        v = list(v)
        v[rng.randrange(len(v))] = bad
        bad = v
    _get_parent(d, path)[path[-1]] = bad
    return dumps(d), ".".join(str(x) for x in path), True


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


# ------------------------------------------------------------------------------- the files scenarios point at
#: Kinds of file mutants and their classes. Those in :data:`FILE_MUST_REFUSE` always make the file invalid.
FILE_CLASSES: dict[str, tuple[str, ...]] = {
    "urdf": (
        "xml_nan_inf",
        "xml_word",
        "xml_negative",
        "xml_huge",
        "xml_delete",
        "xml_duplicate_name",
        "xml_second_parent",
        "xml_zero_axis",
        "xml_broken",
        "xml_entity",
        "xml_size_bomb",
        "xml_deep_tree",
        "xml_truncated",
    ),
    "mjcf": (
        "xml_nan_inf",
        "xml_word",
        "xml_negative",
        "xml_huge",
        "xml_delete",
        "xml_duplicate_name",
        "xml_zero_axis",
        "xml_broken",
        "xml_entity",
        "xml_size_bomb",
        "xml_truncated",
    ),
    "theta0": (
        "npz_empty",
        "npz_truncated",
        "npz_bare_npy",
        "npz_complex",
        "npz_strings",
        "npz_nan",
        "npz_shape",
        "npz_empty_history",
        "npz_members",
        "npz_forged_size",
        "npz_object",
        "npz_random_bytes",
    ),
    "result": (
        "json_list",
        "json_no_meta",
        "json_bad_dt",
        "json_broken",
        "json_other_npz",
        "npz_truncated",
        "npz_complex",
        "npz_shape",
        "npz_unknown_member",
        "npz_forged_size",
        "npz_decreasing_t",
        "npz_no_json",
    ),
    "sweep_folder": (
        "manifest_list",
        "manifest_broken",
        "manifest_link_dev_zero",
        "chunk_truncated",
        "chunk_object",
        "chunk_forged_size",
        "chunk_members",
    ),
}
FILE_KINDS = tuple(FILE_CLASSES)
FILE_MUST_REFUSE = {
    "xml_nan_inf",
    "xml_word",
    "xml_duplicate_name",
    "xml_second_parent",
    "xml_zero_axis",
    "xml_broken",
    "xml_entity",
    "xml_size_bomb",
    "xml_deep_tree",
    "xml_truncated",
    *FILE_CLASSES["theta0"],
    *(c for c in FILE_CLASSES["result"] if c != "npz_no_json"),
    *FILE_CLASSES["sweep_folder"],
} - {"npz_no_json"}

# Elements whose numbers the dynamics read (a visual or collision shape's are free-form here).
_URDF_NUMERIC = {
    "origin": ("xyz", "rpy"),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "axis": ("xyz",),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
}
_MJCF_NUMERIC = {
    "body": ("pos", "quat"),
    "inertial": ("pos", "mass", "diaginertia"),
    "joint": ("axis", "pos", "range", "damping", "armature", "frictionloss"),
    "option": ("timestep", "gravity"),
}


def _file_seeds() -> list[tuple[str, str, str, bytes]]:
    """``(name, kind, scenario TOML, model file)`` of the model files the shipped scenarios point at."""
    from importlib import resources

    from mrafsc.plants.mujoco import PUMA560_MJCF
    from mrafsc.plants.puma560 import PUMA560_URDF
    from mrafsc.plants.robots import example_robot_data_path

    cases = Path(str(resources.files("mrafsc.experiments"))) / "cases"
    case1 = (cases / "case1.toml").read_text(encoding="utf-8")
    head, tail = case1.split("[plant]")
    tail = "[sensor]" + tail.split("[sensor]")[1]
    puma_urdf = (
        head
        + (
            '[plant]\nmodel = "urdf"\npath = "model.urdf"\njoints = ["joint1", "joint2", "joint3"]\n'
            "locked_pose = { joint4 = 0.0, joint5 = 0.0, joint6 = 0.0 }\n\n"
        )
        + tail
    )
    puma_mjcf = head + '[plant]\nmodel = "mjcf"\npath = "model.xml"\njoints = ["joint1", "joint2", "joint3"]\n\n' + tail
    ur5_text = (cases / "ur5_3dof.toml").read_text(encoding="utf-8")
    ur5 = ur5_text.replace('path = "example-robot-data:ur_description/urdf/ur5_robot.urdf"', 'path = "model.urdf"')
    return [
        ("plants/data/puma560.urdf", "urdf", puma_urdf, PUMA560_URDF.read_bytes()),
        (
            "example-robot-data:ur5_robot.urdf",
            "urdf",
            ur5,
            example_robot_data_path("ur_description/urdf/ur5_robot.urdf").read_bytes(),
        ),
        ("plants/data/puma560.xml", "mjcf", puma_mjcf, PUMA560_MJCF.read_bytes()),
    ]


def _npz(arrays: dict[str, Any]) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _forge_size(blob: bytes, size: int) -> bytes:
    """The zip ``blob`` with its first member's uncompressed size in the central directory set to ``size``."""
    b = bytearray(blob)
    at = b.find(b"PK\x01\x02")
    b[at + 24 : at + 28] = min(size, 2**32 - 1).to_bytes(4, "little")
    return bytes(b)


def _many_members(n: int) -> bytes:
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for i in range(n):
            z.writestr(zipfile.ZipInfo(f"m{i}.npy", date_time=(1980, 1, 1, 0, 0, 0)), b"")
    return buf.getvalue()


def _xml_mutant(text: str, kind: str, cls: str, rng: random.Random) -> tuple[str, str] | None:
    """``(mutated text, where)`` of one mutation of a URDF or MJCF file, or None if none applies."""
    import xml.etree.ElementTree as ET

    if cls == "xml_broken":
        lines = text.splitlines()
        outside, inside = [], False  # lines between elements, not within a comment
        for k, ln in enumerate(lines):
            if k > 0 and not inside:
                outside.append(k)
            inside = (inside or "<!--" in ln) and "-->" not in ln.split("<!--")[-1]
        i = outside[rng.randrange(len(outside))]
        lines.insert(i, rng.choice(["<link", "</robot>", "<joint name=", "&", "<<", "\x00", "<a></b>"]))
        return "\n".join(lines), f"line {i + 1}"
    if cls == "xml_truncated":
        cut = rng.randrange(len(text) // 4, len(text) - 10)
        return text[:cut], f"byte {cut}"
    if cls == "xml_entity":
        return (
            '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>\n'
            + text.split("?>", 1)[-1],
            "DOCTYPE",
        )
    if cls == "xml_size_bomb":
        close = "</robot>" if kind == "urdf" else "</mujoco>"
        pad = "<!-- " + "x" * (4 * 2**20 + rng.randrange(1000)) + " -->"
        return text.replace(close, pad + close), "a 4 MiB comment"
    root = ET.fromstring(text)
    if cls == "xml_deep_tree":
        last = root.findall("link")[-1].get("name")
        for i in range(rng.choice([600, 2000, 10_000])):
            ET.SubElement(root, "link", {"name": f"fz{i}"})
            j = ET.SubElement(root, "joint", {"name": f"fzj{i}", "type": "fixed"})
            ET.SubElement(j, "parent", {"link": last if i == 0 else f"fz{i - 1}"})
            ET.SubElement(j, "child", {"link": f"fz{i}"})
        return ET.tostring(root, encoding="unicode"), "a fixed chain after the last link"
    numeric = _URDF_NUMERIC if kind == "urdf" else _MJCF_NUMERIC
    skip = ("visual", "collision", "geom", "site", "light", "camera", "material", "texture", "mesh")
    parent_of = {c: p for p in root.iter() for c in p}

    def relevant(el: Any) -> bool:
        p = parent_of.get(el)
        while p is not None:
            if p.tag in skip:
                return False
            p = parent_of.get(p)
        return el.tag not in skip

    if cls in ("xml_nan_inf", "xml_word", "xml_negative", "xml_huge"):
        cands = [
            (el, a) for el in root.iter() if el.tag in numeric and relevant(el) for a in numeric[el.tag] if el.get(a)
        ]
        if not cands:
            return None
        el, attr = cands[rng.randrange(len(cands))]
        parts = el.get(attr).split()
        k = rng.randrange(len(parts))
        if cls == "xml_nan_inf":
            parts[k] = rng.choice(["nan", "inf", "-inf", "NaN"])
        elif cls == "xml_word":
            parts[k] = rng.choice(["heavy", "1,5", "", "0x10", "1e"])
        elif cls == "xml_negative":
            parts[k] = repr(-abs(float(parts[k])) - rng.choice([1.0, 0.5, 1000.0]))
        else:
            parts[k] = rng.choice(["1e300", "1e30", "-1e300", "1e13"])
        el.set(attr, " ".join(parts) if parts != [""] else "")
        name = el.get("name") or (parent_of[el].get("name") if el in parent_of else "")
        return ET.tostring(root, encoding="unicode"), f"<{el.tag} {attr}> of {name or el.tag}"
    if cls == "xml_delete":
        cands = [
            (p, c) for p in root.iter() for c in p if relevant(c) and c.tag in (*numeric, "inertial", "link", "joint")
        ]
        if not cands:
            return None
        p, c = cands[rng.randrange(len(cands))]
        p.remove(c)
        return ET.tostring(root, encoding="unicode"), f"<{c.tag}> {c.get('name') or ''}".strip()
    if cls == "xml_duplicate_name":
        tag = "joint" if kind == "mjcf" or rng.random() < 0.5 else "link"
        els = [el for el in root.iter(tag) if el.get("name") and (kind == "mjcf" or el in list(root))]
        if len(els) < 2:
            return None
        a, b = rng.sample(els, 2)
        old = b.get("name")
        b.set("name", a.get("name"))
        if tag == "link":  # the joints that named it now name the duplicate
            for ref in root.iter():
                if ref.tag in ("parent", "child") and ref.get("link") == old:
                    ref.set("link", a.get("name"))
        return ET.tostring(root, encoding="unicode"), f"{tag} {old!r} renamed {a.get('name')!r}"
    if cls == "xml_second_parent":
        links = [el.get("name") for el in root.findall("link")]
        child = rng.choice(links[1:])
        parent = rng.choice([ln for ln in links if ln != child])
        j = ET.SubElement(root, "joint", {"name": "fz_second", "type": "fixed"})
        ET.SubElement(j, "parent", {"link": parent})
        ET.SubElement(j, "child", {"link": child})
        return ET.tostring(root, encoding="unicode"), f"link {child!r} given a second parent"
    if cls == "xml_zero_axis":
        tag = "axis" if kind == "urdf" else "joint"
        els = [el for el in root.iter(tag) if relevant(el) and (kind == "urdf" or el.get("axis"))]
        if kind == "urdf":
            els = [el for el in els if parent_of[el].get("type") in ("revolute", "continuous", "prismatic")]
        if not els:
            return None
        el = rng.choice(els)
        el.set("xyz" if kind == "urdf" else "axis", "0 0 0")
        return ET.tostring(
            root, encoding="unicode"
        ), f"axis of {(parent_of.get(el) if kind == 'urdf' else el).get('name')}"
    raise ValueError(cls)  # pragma: no cover


def _theta0_mutant(cls: str, rng: random.Random) -> tuple[bytes, str]:
    """A mutated theta0 file for case 1 (27 rules x 3 joints) and where."""
    import numpy as np

    good = np.random.default_rng(rng.randrange(2**32)).uniform(-2, 2, (27, 3))
    if cls == "npz_empty":
        return b"", "empty file"
    if cls == "npz_truncated":
        blob = _npz({"theta_final": good})
        return blob[: rng.randrange(10, len(blob) - 5)], "truncated"
    if cls == "npz_bare_npy":
        buf = io.BytesIO()
        np.save(buf, good)
        return buf.getvalue(), "a bare .npy"
    if cls == "npz_complex":
        return _npz({"theta_final": good + 1j}), "theta_final complex"
    if cls == "npz_strings":
        return _npz({"theta_final": good.astype(str)}), "theta_final strings"
    if cls == "npz_nan":
        bad = good.copy()
        bad[rng.randrange(27), rng.randrange(3)] = rng.choice([np.nan, np.inf, -np.inf])
        return _npz({"theta": bad}), "theta with a NaN or inf"
    if cls == "npz_shape":
        shape = rng.choice([(27,), (9, 3), (27, 2), (27, 3, 1, 1), (3, 27)])
        return _npz({"theta_final": np.zeros(shape)}), f"theta_final of shape {shape}"
    if cls == "npz_empty_history":
        return _npz({"theta": np.zeros((0, 27, 3))}), "an empty history"
    if cls == "npz_members":
        return _many_members(rng.choice([2000, 20_000])), "thousands of members"
    if cls == "npz_forged_size":
        return _forge_size(_npz({"theta_final": good}), rng.choice([2**30, 2**32 - 1, 3 * 2**28])), "forged size"
    if cls == "npz_object":
        return _npz({"theta_final": np.array([{"a": 1}] * 3, dtype=object)}).replace(b"", b""), "object array"
    return bytes(rng.randrange(256) for _ in range(rng.choice([10, 1000, 5000]))), "random bytes"


def _result_seed() -> tuple[bytes, dict[str, Any]]:
    """A small valid result (arrays and sidecar) built directly: N = 40 samples of 3 joints, 27 rules."""
    import numpy as np

    from mrafsc.io import npz_bytes

    rng = np.random.default_rng(0)
    N, n = 40, 3
    arrays: dict[str, Any] = {"t": np.arange(N) * 0.005}
    for k in ("q", "qd", "q_meas", "q_des", "q_m", "e", "s", "volts", "torque"):
        arrays[k] = rng.normal(size=(N, n))
    arrays.update(theta_norm=rng.random(N), theta_max_abs=rng.random(N))
    arrays.update(ee=rng.normal(size=(N, 3)), ee_d=rng.normal(size=(N, 3)), theta_final=rng.normal(size=(27, n)))
    arrays.update(voltage_limit=np.full(n, 10.0), q_lower=np.full(n, -3.0), q_upper=np.full(n, 3.0))
    blob = npz_bytes(arrays)
    import hashlib

    side = {
        "meta": {"transient": 0.05, "dt": 0.005, "scenario": "fuzz"},
        "metrics": {},
        "npz_sha256": hashlib.sha256(blob).hexdigest(),
    }
    return blob, side


def _result_mutant(cls: str, rng: random.Random) -> tuple[tuple[tuple[str, bytes], ...], str]:
    import hashlib

    import numpy as np

    blob, side = _result_seed()
    arrays = dict(np.load(io.BytesIO(blob)))

    def pair(b: bytes, s: Any, digest: bool = True) -> tuple[tuple[str, bytes], ...]:
        if digest and isinstance(s, dict):
            s = {**s, "npz_sha256": hashlib.sha256(b).hexdigest()}
        return (("result.npz", b), ("result.json", json.dumps(s).encode()))

    if cls == "json_list":
        return pair(blob, [1, 2, 3], digest=False), "result.json a list"
    if cls == "json_no_meta":
        return pair(blob, {"metrics": {}}), "result.json without meta"
    if cls == "json_bad_dt":
        v = rng.choice([-0.005, 0, "fast", None, 1e400])
        return pair(blob, {**side, "meta": {**side["meta"], "dt": v}}), f"meta.dt = {v!r}"
    if cls == "json_broken":
        return (("result.npz", blob), ("result.json", json.dumps(side).encode()[: rng.randrange(2, 40)])), "broken JSON"
    if cls == "json_other_npz":
        return (("result.npz", blob), ("result.json", json.dumps({**side, "npz_sha256": "0" * 64}).encode())), "digest"
    if cls == "npz_truncated":
        return pair(blob[: rng.randrange(10, len(blob) - 5)], side, digest=rng.random() < 0.5), "truncated"
    if cls == "npz_no_json":  # a valid result without its sidecar: accepted (the arrays are enough to animate)
        return (("result.npz", blob),), "no result.json"
    k = rng.choice(["q", "t", "ee", "theta_final", "q_lower"])
    if cls == "npz_complex":
        arrays[k] = arrays[k] + 1j
    elif cls == "npz_shape":  # a sample, or for theta_final a joint, fewer than the others have
        arrays[k] = arrays[k][:, :-1] if k == "theta_final" else arrays[k][:-1]
    elif cls == "npz_unknown_member":
        k = rng.choice(["volts2", "__class__", "transient"])
        arrays[k] = np.zeros(3)
    elif cls == "npz_forged_size":
        return pair(_forge_size(blob, 2**32 - 1), side), "forged size"
    elif cls == "npz_decreasing_t":
        k = "t"
        arrays["t"] = arrays["t"][::-1].copy()
    return pair(_npz(arrays), side), f"{cls} {k}"


def _sweep_folder_mutant(cls: str, rng: random.Random) -> tuple[tuple[tuple[str, bytes], ...], str]:
    """A mutated sweep output folder (manifest and one chunk of the shipped quick sweep)."""
    import numpy as np

    from mrafsc.io import npz_bytes
    from mrafsc.sweep import load_sweep, sweep_path

    spec = load_sweep(sweep_path("quick"))
    manifest = json.dumps(spec.manifest()).encode()
    cols = {"index": np.asarray(spec.chunk_indices(0)), "spec_hash": np.asarray(spec.hash), "chunk": np.asarray(0)}
    cols["rms_error_deg"] = np.ones((cols["index"].size, 3))
    chunk = npz_bytes(cols)
    name = "chunks/chunk_00000.npz"
    if cls == "manifest_list":
        return (("manifest.json", b"[1, 2]"), (name, chunk)), "manifest a list"
    if cls == "manifest_broken":
        return (("manifest.json", manifest[: rng.randrange(1, len(manifest) - 1)]), (name, chunk)), "manifest cut"
    if cls == "manifest_link_dev_zero":
        return (("manifest.json", b"->/dev/zero"), (name, chunk)), "manifest a link to /dev/zero"
    if cls == "chunk_truncated":
        return (("manifest.json", manifest), (name, chunk[: rng.randrange(10, len(chunk) - 5)])), "chunk cut"
    if cls == "chunk_object":
        return (
            ("manifest.json", manifest),
            (name, _npz({**cols, "message": np.array([{"a": 1}], dtype=object)})),
        ), "object"
    if cls == "chunk_forged_size":
        return (("manifest.json", manifest), (name, _forge_size(chunk, 2**32 - 1))), "forged size"
    return (("manifest.json", manifest), (name, _many_members(rng.choice([2000, 5000])))), "members"


def file_mutants(n: int, seed: int) -> list[Mutant]:
    """``n`` mutants of the files scenarios point at (URDF, MJCF, theta0, result files, sweep folders),
    the kinds and their classes taken in turn, the file and the place drawn from ``seed``."""
    rng = random.Random(seed)
    models = _file_seeds()
    from importlib import resources

    cases = Path(str(resources.files("mrafsc.experiments"))) / "cases"
    case1 = (cases / "case1.toml").read_text(encoding="utf-8")
    theta0_scenario = case1.replace("[controller]\n", '[controller]\ntheta0 = "theta0.npz"\n', 1)
    order = [(kind, cls) for kind in FILE_KINDS for cls in FILE_CLASSES[kind]]
    out: list[Mutant] = []
    i = 0
    while len(out) < n:
        kind, cls = order[i % len(order)]
        i += 1
        must = cls in FILE_MUST_REFUSE
        if kind in ("urdf", "mjcf"):
            choices = [m for m in models if m[1] == kind]
            name, _, scenario, data = choices[rng.randrange(len(choices))]
            got = _xml_mutant(data.decode("utf-8"), kind, cls, rng)
            if got is None:
                continue
            fname = "model.urdf" if kind == "urdf" else "model.xml"
            out.append(Mutant(name, kind, cls, got[1], scenario, must, ((fname, got[0].encode("utf-8")),)))
        elif kind == "theta0":
            data, where = _theta0_mutant(cls, rng)
            out.append(Mutant("theta0 of case1", kind, cls, where, theta0_scenario, must, (("theta0.npz", data),)))
        elif kind == "result":
            files, where = _result_mutant(cls, rng)
            out.append(Mutant("result of a run", kind, cls, where, "", must, files))
        else:
            files, where = _sweep_folder_mutant(cls, rng)
            out.append(Mutant("sweep folder of quick", kind, cls, where, "", must, files))
    return out


# ------------------------------------------------------------------------------- the oracle
class _Timeout(BaseException):
    """The alarm of :func:`_time_limit`; a BaseException, as KeyboardInterrupt is, so that the command
    line's answer to an unexpected exception (a bug report, exit 1) does not swallow it."""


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


def _write(folder: Path, files: tuple[tuple[str, bytes], ...]) -> None:
    for name, data in files:
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if data.startswith(b"->"):  # a planted link
            p.symlink_to(data[2:].decode())
        else:
            p.write_bytes(data)


def check(m: Mutant, *, run: bool = False, time_limit: float = 30.0) -> Outcome:
    """Load (and with ``run``, run with ``--quick`` through the command line) one mutant.

    Scenario, sweep, URDF, MJCF and theta0 mutants are loaded as a scenario (or sweep) file with the
    mutated file beside it; a result is read as ``mrafsc animate`` reads it
    (:func:`mrafsc.viz.load_motion_record`, and :meth:`SimulationResult.load` with its .json); a sweep
    folder as its results are read (:func:`mrafsc.sweep.load_results`).
    """
    from mrafsc.cli import main
    from mrafsc.config import load_scenario
    from mrafsc.sweep import load_sweep

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / "mutant.toml"
        if m.text:
            path.write_text(m.text, encoding="utf-8")
        data_dir = folder / ("r" if m.kind == "result" else "out" if m.kind == "sweep_folder" else "")
        _write(data_dir, m.files)
        t0 = time.perf_counter()
        msg = ""
        try:
            with _time_limit(time_limit):
                if m.kind == "result":
                    from mrafsc.simulation import SimulationResult
                    from mrafsc.viz import load_motion_record

                    load_motion_record(data_dir / "result.npz")
                    if (data_dir / "result.json").exists():
                        SimulationResult.load(data_dir / "result.npz")
                    result = "accepted"
                elif m.kind == "sweep_folder":
                    from mrafsc.sweep import load_results

                    load_results(data_dir)
                    result = "accepted"
                elif run and m.kind != "sweep":
                    err = io.StringIO()
                    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                        code = main(["run", "--config", str(path), "--out", str(folder / "out"), "--quick"])
                    msg = err.getvalue().strip()
                    result = {0: "accepted", 2: "refused"}.get(code, f"exit {code}")
                    if result == "refused" and "Traceback" in msg:
                        result = "crash"
                    msg = msg.removeprefix("mrafsc run: error: ")
                else:
                    (load_sweep if m.kind == "sweep" else load_scenario)(path)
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


def _serve(conn: Any) -> None:  # pragma: no cover - runs in the child process
    """The isolated checker: one mutant per message, until the parent closes the pipe."""
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        m, run, limit = job
        conn.send(check(m, run=run, time_limit=limit))


class _Isolated:
    """Mutants checked in a child process, so that a crash of the interpreter (a segmentation fault
    in a parser) or a hang past the time limit is an outcome, not the end of the fuzzer; a child
    that dies is replaced for the next mutant."""

    def __init__(self) -> None:
        import multiprocessing as mp

        self._ctx = mp.get_context("spawn")
        self._start()

    def _start(self) -> None:
        self.conn, child = self._ctx.Pipe()
        self.proc = self._ctx.Process(target=_serve, args=(child,), daemon=True)
        self.proc.start()
        child.close()

    def check(self, m: Mutant, *, run: bool, time_limit: float) -> Outcome:
        t0 = time.perf_counter()
        self.conn.send((m, run, time_limit))
        got = self.conn.poll(time_limit + 60.0)  # the child's own alarm fires first; this is the backstop
        if got:
            try:
                return self.conn.recv()
            except EOFError:
                pass
        self.proc.join(timeout=1.0)
        code = self.proc.exitcode
        if code is None:
            self.proc.kill()
            self.proc.join()
        self._start()
        what = "hang" if code is None else "crash"
        return Outcome(m, what, f"the checker process ended with exit code {code}", time.perf_counter() - t0)

    def close(self) -> None:
        self.conn.close()
        self.proc.join(timeout=10.0)
        if self.proc.exitcode is None:
            self.proc.kill()


def fuzz(
    n: int,
    seed: int,
    *,
    run_fraction: float = 0.1,
    time_limit: float = 30.0,
    files_fraction: float = 0.5,
    isolate: bool = True,
) -> list[Outcome]:
    """Check ``n`` mutants: ``files_fraction`` of them of the files scenarios point at
    (:func:`file_mutants`), the others of the scenario and sweep files (:func:`mutants`); every
    ``1 / run_fraction``-th scenario, URDF, MJCF or theta0 mutant is also run. ``isolate`` checks
    them in a child process (:class:`_Isolated`), so that an interpreter crash is counted."""
    n_files = int(round(n * files_fraction))
    every = max(int(round(1 / run_fraction)), 1) if run_fraction > 0 else 0
    todo = [*mutants(n - n_files, seed), *file_mutants(n_files, seed)]
    worker = _Isolated() if isolate else None
    out = []
    try:
        for i, m in enumerate(todo):
            run = bool(every) and i % every == 0 and m.kind not in ("sweep", "result", "sweep_folder")
            if worker is not None:
                out.append(worker.check(m, run=run, time_limit=time_limit))
            else:
                out.append(check(m, run=run, time_limit=time_limit))
    finally:
        if worker is not None:
            worker.close()
    return out


GOOD = ("accepted", "refused")


def table(outcomes: list[Outcome]) -> str:
    """Mutants per kind and class and their outcomes, as a Markdown table."""
    results = ["refused", "accepted", "accepted_invalid", "bad_message", "crash", "hang"]
    extra = sorted({o.result for o in outcomes} - set(results))
    results += extra

    def group(o: Outcome) -> str:
        return "scenario/sweep" if o.mutant.kind in ("scenario", "sweep") else o.mutant.kind

    count = Counter((group(o), o.mutant.cls, o.result) for o in outcomes)
    per = Counter((group(o), o.mutant.cls) for o in outcomes)
    lines = [
        "| file | class | mutants | " + " | ".join(results) + " |",
        "|---|---|---|" + "---|" * len(results),
    ]
    rows = [("scenario/sweep", c) for c in CLASSES] + [(k, c) for k in FILE_KINDS for c in FILE_CLASSES[k]]
    for g, cls in rows:
        if per[(g, cls)]:
            lines.append(
                f"| {g} | {cls} | {per[(g, cls)]} | " + " | ".join(str(count[(g, cls, r)]) for r in results) + " |"
            )
    tot = Counter(o.result for o in outcomes)
    lines.append(f"| **all** | | {len(outcomes)} | " + " | ".join(str(tot[r]) for r in results) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the fuzzer, print the table and the failures; exit 1 if the oracle failed."""
    ap = argparse.ArgumentParser(prog="python tools/fuzz.py", description=__doc__.split("\n")[0])
    ap.add_argument("--mutants", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--run-fraction", type=float, default=0.1, help="scenario mutants also run with --quick")
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per mutant")
    ap.add_argument("--files-fraction", type=float, default=0.5, help="mutants of the files scenarios point at")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    outcomes = fuzz(
        args.mutants,
        args.seed,
        run_fraction=args.run_fraction,
        time_limit=args.time_limit,
        files_fraction=args.files_fraction,
    )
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
