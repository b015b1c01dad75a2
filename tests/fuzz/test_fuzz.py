"""The project's own fuzzer over every shipped scenario and sweep file and the files they point at.

CI mode: 150 seeded mutants (half of them URDF, MJCF, theta0, result and sweep-folder files), every
15th scenario, model or theta0 mutant also run with ``mrafsc run --quick`` (about a minute). Long
mode: ``MRAFSC_FUZZ_LONG=1`` runs 1,000 mutants and prints the table of mutants per file, class and
outcome (or ``python tools/fuzz.py --mutants 1000``).
"""

from __future__ import annotations

import os

import pytest
from tools import fuzz as _fuzz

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
    n = sum(len(c) for c in _fuzz.FILE_CLASSES.values())
    fa, fb = _fuzz.file_mutants(n, seed=5), _fuzz.file_mutants(n, seed=5)
    assert [(m.text, m.files) for m in fa] == [(m.text, m.files) for m in fb]
    assert {(m.kind, m.cls) for m in fa} == {(k, c) for k, cls in _fuzz.FILE_CLASSES.items() for c in cls}


def test_the_unmutated_files_are_accepted():
    """Each file seed as shipped loads (so a refusal of a mutant is the mutation's doing)."""
    seeds = {m.kind: m for m in _fuzz.file_mutants(55, seed=1)}
    for name, kind, scenario, data in _fuzz._file_seeds():
        fname = "model.urdf" if kind == "urdf" else "model.xml"
        m = _fuzz.Mutant(name, kind, "none", "", scenario, False, ((fname, data),))
        assert _fuzz.check(m).result == "accepted", name
    blob, side = _fuzz._result_seed()
    files = (("result.npz", blob), ("result.json", __import__("json").dumps(side).encode()))
    assert _fuzz.check(_fuzz.Mutant("r", "result", "none", "", "", False, files)).result == "accepted"
    assert seeds.keys() == set(_fuzz.FILE_KINDS)


def test_a_crash_of_the_checker_process_is_an_outcome_not_the_end():
    """A segmentation fault in a parser killed the fuzzer with it; the isolated checker counts it."""
    import signal
    import threading

    worker = _fuzz._Isolated()
    try:
        m = next(m for m in _fuzz.mutants(20, seed=3) if m.kind == "scenario")
        threading.Timer(0.5, lambda: os.kill(worker.proc.pid, signal.SIGKILL)).start()
        out = worker.check(m, run=True, time_limit=30.0)
        assert out.result == "crash" and "-9" in out.message
        again = worker.check(m, run=False, time_limit=30.0)  # a new checker takes the next mutant
        assert again.result in _fuzz.GOOD
    finally:
        worker.close()


def test_the_oracle_catches_what_it_should():
    """A traceback-like failure, a multi-line message and an invalid file accepted are failures."""
    _, kind, text = _fuzz.seeds()[0]
    # an unknown-key mutant of the same kind of file as the first seed (which it then pretends to be)
    good = next(m for m in _fuzz.mutants(40, seed=2) if m.cls == "unknown_key" and m.kind == kind)
    assert _fuzz.check(good).result == "refused"
    accepted = _fuzz.Mutant(good.source, good.kind, "unknown_key", "x", text, must_refuse=True)
    assert _fuzz.check(accepted).result == "accepted_invalid"
    name, kind, scenario, data = _fuzz._file_seeds()[0]  # a model file accepted where it must be refused
    model = _fuzz.Mutant(name, kind, "xml_nan_inf", "x", scenario, True, (("model.urdf", data),))
    assert _fuzz.check(model).result == "accepted_invalid"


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
