"""The project's own fuzzer over every shipped scenario and sweep file.

CI mode: 150 seeded mutants, every 15th scenario mutant also run with ``mrafsc run --quick``
(about a minute). Long mode: ``MRAFSC_FUZZ_LONG=1`` runs 1,000 mutants and prints the table of
mutants per class and outcomes (or ``python -m mrafsc._fuzz --mutants 1000``).
"""

from __future__ import annotations

import os

import pytest

from mrafsc import _fuzz

LONG = os.environ.get("MRAFSC_FUZZ_LONG") == "1"


def test_every_shipped_file_is_a_seed_and_loads_unmutated():
    from mrafsc.config import load_scenario, parse_toml
    from mrafsc.sweep import load_sweep

    seeds = _fuzz.seeds()
    assert {k for _, k, _ in seeds} == {"scenario", "sweep"}
    assert len(seeds) >= 8
    for name, _kind, text in seeds:
        assert parse_toml(_fuzz.dumps(parse_toml(text))) == parse_toml(text), name  # the writer round-trips
    for name, kind, _ in seeds:
        from importlib import resources

        path = resources.files("mrafsc.experiments") / name
        (load_scenario if kind == "scenario" else load_sweep)(str(path))


def test_mutants_are_seeded_and_cover_every_class():
    a, b = _fuzz.mutants(60, seed=5), _fuzz.mutants(60, seed=5)
    assert [m.text for m in a] == [m.text for m in b]
    assert {m.cls for m in a} == set(_fuzz.CLASSES)


def test_the_oracle_catches_what_it_should():
    """A traceback-like failure, a multi-line message and an invalid file accepted are failures."""
    _, kind, text = _fuzz.seeds()[0]
    # an unknown-key mutant of the same kind of file as the first seed (which it then pretends to be)
    good = next(m for m in _fuzz.mutants(40, seed=2) if m.cls == "unknown_key" and m.kind == kind)
    assert _fuzz.check(good).result == "refused"
    accepted = _fuzz.Mutant(good.source, good.kind, "unknown_key", "x", text, must_refuse=True)
    assert _fuzz.check(accepted).result == "accepted_invalid"


@pytest.mark.parametrize("n", [1000 if LONG else 150])
def test_fuzz(n, capsys):
    outcomes = _fuzz.fuzz(n, seed=2026, run_fraction=0.1 if LONG else 1 / 15, time_limit=30.0)
    with capsys.disabled():
        print()
        print(_fuzz.table(outcomes))
    bad = [o for o in outcomes if o.result not in _fuzz.GOOD]
    assert not bad, "\n".join(
        f"{o.result}: {o.mutant.source} {o.mutant.cls} {o.mutant.where}: {o.message[:200]}" for o in bad[:20]
    )
    assert max(o.seconds for o in outcomes) < 30.0
