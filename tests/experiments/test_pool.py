"""The reproduction's job pool: results in order, in this process or on workers, each job counted once."""

import os

import pytest

from mrafsc.experiments.pool import Pool


def _square(x):
    return x * x, os.getpid()


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_back_in_order_and_each_job_is_counted_once(workers):
    done = []
    with Pool(workers) as pool:
        batch = pool.start([(_square, (i,)) for i in range(6)], done.append)
        assert batch.get(3)[0] == 9  # one result first, the rest later
        out = batch.all()
    assert [r[0] for r in out] == [0, 1, 4, 9, 16, 25]
    assert done == ["_square"] * 6
    pids = {r[1] for r in out}
    assert (pids == {os.getpid()}) == (workers == 1)


def _boom(x):
    raise ValueError(f"job {x} failed")


def test_a_failed_job_raises_where_its_result_is_taken_and_the_workers_are_stopped():
    with pytest.raises(ValueError, match="job 1 failed"):
        with Pool(2) as pool:
            pool.start([(_square, (0,)), (_boom, (1,))], lambda name: None).all()
    assert pool.mp is None  # terminated and joined


def test_a_planned_progress_total_is_the_work_from_the_start():
    from mrafsc.experiments.pool import Progress

    bar = Progress(True, total=5)
    assert bar.bar.total == 5
    bar.stage("first", 2)
    for _ in range(2):
        bar.step("job")
    bar.stage("second", 3)
    assert bar.bar.total == 5  # not grown by the stage
    for _ in range(3):
        bar.step("job")
    assert (bar.bar.n, bar.bar.total) == (5, 5)
    bar.close()
    grown = Progress(True)
    grown.stage("first", 2)
    grown.step("job")
    grown.stage("second", 3)
    assert grown.bar.total == 4  # without a plan: what is done plus the new stage
    grown.close()
