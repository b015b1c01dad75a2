"""Sweep files read through the configuration layer: defects the fuzzer found stay fixed."""

from __future__ import annotations

import time

import pytest

from mrafsc.sweep import load_sweep

QUICK = """\
[sweep]
base = "case1"
mode = "random"
n = 6
seed = 7
chunk_size = 2

[overrides]
simulation = {{ duration = 1.0, transient = 0.2 }}

[parameters]
{param}
"""


@pytest.mark.parametrize(
    ("param", "seed", "needle"),
    [
        ('"simulation.seed" = { integers = [0, ' + "9" * 400 + "] }", "7", "finite"),
        ('"plant.payload_mass" = { uniform = [0.0, ' + "1" * 400 + "] }", "7", "finite"),
        ('"plant.friction_scale" = { normal = [1.0, 1e300], truncate = [0.5, 1.5] }', "7", "keeps"),
        ('"plant.payload_mass" = { uniform = [0.0, 5.0] }', "1" + "0" * 30, "2**63 - 1"),
    ],
)
def test_refused_quickly_in_one_line(tmp_path, param, seed, needle):
    f = tmp_path / "s.toml"
    f.write_text(QUICK.format(param=param).replace("seed = 7", f"seed = {seed}"))
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as info:
        load_sweep(f)
    assert time.perf_counter() - t0 < 10.0
    msg = str(info.value)
    assert needle in msg and "\n" not in msg and len(msg) < 500, msg


def test_a_base_name_the_file_system_refuses(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        QUICK.format(param='"plant.payload_mass" = { uniform = [0.0, 5.0] }').replace(
            'base = "case1"', 'base = "' + "x" * 5000 + '"'
        )
    )
    with pytest.raises(ValueError) as info:
        load_sweep(f)
    msg = str(info.value)
    assert "Unknown case" in msg and len(msg) < 500, msg
