"""Helpers of the sweep tests: the shipped ``quick`` sweep and variants of it, row comparison.

Every sweep in these tests is the shipped ``quick`` sweep (6 runs of 1 s of case 1 in 3 chunks)
or a variant of it. The machinery tests pin ``engine = "python"`` so that their time does not
depend on whether numba's cache of the compiled loop is warm.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np

from mrafsc import sweep as sw

# Columns that measure time, not behaviour: they differ between two runs of the same sweep.
TIMING = {"wall_time_s", "cpu_time_s", "sim_time_s"}


def quick_dict() -> dict:
    return tomllib.loads(sw.sweep_path("quick").read_text())


def spec_from(mod=None, **sweep_keys):
    d = quick_dict()
    d["sweep"].update(sweep_keys)
    if mod is not None:
        mod(d)
    return sw.sweep_from_dict(d, name="t", base_dir=sw.SWEEPS_DIR)


def assert_same_rows(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        if k in TIMING:
            continue
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def python_quick():
    """The quick sweep on the readable loop."""
    return spec_from(engine="python")


def write_toml(path, d):
    def val(v):
        return (
            json.dumps(v)
            if not isinstance(v, dict)
            else "{ " + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + " }"
        )

    lines = []
    for sec, table in d.items():
        lines.append(f"[{sec}]")
        lines += [f"{json.dumps(k) if '.' in k else k} = {val(v)}" for k, v in table.items()]
    path.write_text("\n".join(lines) + "\n")
    return path
