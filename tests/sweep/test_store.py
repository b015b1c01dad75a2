"""Tests for mrafsc.sweep.store: resume, and folders that hold another sweep or no manifest."""

from __future__ import annotations

import pytest

from mrafsc import sweep as sw

from .helpers import assert_same_rows, python_quick, spec_from


def test_resume_runs_only_missing_chunks_and_equals_uninterrupted(tmp_path, reference):
    _, _, ref = reference
    spec = python_quick()
    ran: list[int] = []
    rec = lambda k, cols: ran.append(k)  # noqa: E731
    r1 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, max_chunks=1, on_chunk=rec)  # "interrupted"
    assert (r1.runs_executed, r1.complete, ran) == (2, False, [0])
    r2 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, on_chunk=rec)
    assert (r2.chunks_skipped, r2.runs_executed, r2.complete, ran) == (1, 4, True, [0, 1, 2])
    (tmp_path / "chunks" / "chunk_00001.npz").unlink()
    ran.clear()
    r3 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, on_chunk=rec)
    assert (r3.chunks_skipped, r3.runs_executed, ran) == (2, 2, [1])
    r4 = sw.run_sweep(spec, tmp_path, workers=0, progress=False, on_chunk=rec)
    assert (r4.runs_executed, r4.chunks_executed, r4.executor) == (0, 0, "none")
    assert_same_rows(sw.load_results(tmp_path), ref)


def test_a_different_spec_into_the_same_folder_is_refused(tmp_path):
    sw.run_sweep(python_quick(), tmp_path, workers=0, progress=False, max_chunks=1)
    with pytest.raises(ValueError, match="different sweep"):
        sw.run_sweep(spec_from(seed=99), tmp_path, workers=0, progress=False)


def test_chunks_without_manifest_are_refused(tmp_path):
    (tmp_path / "chunks").mkdir()
    (tmp_path / "chunks" / "chunk_00000.npz").write_bytes(b"x")
    with pytest.raises(ValueError, match="manifest"):
        sw.run_sweep(sw.load_sweep("quick"), tmp_path, workers=0, progress=False)


def test_another_engine_into_the_same_folder_is_named(tmp_path):
    sw.run_sweep(python_quick(), tmp_path, workers=0, progress=False, max_chunks=1)
    with pytest.raises(ValueError, match="run with engine 'python'; this invocation asks for engine 'compiled'"):
        sw.run_sweep(spec_from(engine="compiled"), tmp_path, workers=0, progress=False)


def test_an_interrupted_invocation_writes_its_line(tmp_path):
    """Ctrl-C after the first chunk: the chunk is kept and invocations.jsonl says what ran and why it stopped."""

    def interrupt(k, cols):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(python_quick(), tmp_path, workers=0, progress=False, on_chunk=interrupt)
    (line,) = sw.store.read_invocations(tmp_path)
    assert line["interrupted"] == "SIGINT" and line["chunks_executed"] == 1 and line["runs_executed"] == 2
    assert not line["complete"] and len(list((tmp_path / "chunks").glob("chunk_*.npz"))) == 1
    rep = sw.run_sweep(python_quick(), tmp_path, workers=0, progress=False)
    sw.summarize(tmp_path, spec=python_quick(), report=rep)
    first, second = sw.store.read_invocations(tmp_path)
    assert first["interrupted"] == "SIGINT" and second["interrupted"] == "" and second["complete"]
