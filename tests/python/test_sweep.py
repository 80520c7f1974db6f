"""map_jobs: the same ordered results in this process, in local processes and on Dask."""

import time

import pytest

from modalbrake.errors import InvalidInputError
from modalbrake.sweep import map_jobs


def slow_square(x):
    # Early jobs take longest, so jobs complete out of order wherever they run in parallel.
    time.sleep(0.02 * (x % 4 == 0))
    return x * x, type(x).__name__


def fail_on_seven(x):
    if x == 7:
        raise ArithmeticError(f"job {x} failed")
    return x


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield cluster, client


JOBS = list(range(17)) + [3, 3]  # repeated jobs must each run (pure=False)
EXPECTED = [(x * x, "int") for x in JOBS]


def test_serial_processes_and_dask_agree(cluster):
    local_cluster, client = cluster
    serial = map_jobs(slow_square, JOBS, workers=1, progress=False)
    assert serial == EXPECTED
    assert map_jobs(slow_square, JOBS, workers=2, progress=False) == EXPECTED
    assert map_jobs(slow_square, JOBS, scheduler=client, progress=False) == EXPECTED
    # An address: map_jobs opens (and closes) its own client.
    assert map_jobs(slow_square, JOBS, scheduler=local_cluster.scheduler_address, progress=False) == EXPECTED
    assert not client.status == "closed"


def test_empty_and_single_job():
    assert map_jobs(slow_square, [], progress=False) == []
    assert map_jobs(slow_square, [5], workers=2, progress=False) == [(25, "int")]


@pytest.mark.parametrize("where", ["serial", "processes", "dask"])
def test_exception_in_a_job_propagates(where, cluster):
    kwargs = dict(serial=dict(workers=1), processes=dict(workers=2), dask=dict(scheduler=cluster[1]))[where]
    with pytest.raises(ArithmeticError, match="job 7 failed"):
        map_jobs(fail_on_seven, range(12), progress=False, **kwargs)


def test_client_usable_after_a_failed_batch(cluster):
    client = cluster[1]
    with pytest.raises(ArithmeticError):
        map_jobs(fail_on_seven, range(10), scheduler=client, progress=False)
    assert map_jobs(slow_square, [1, 2], scheduler=client, progress=False) == [(1, "int"), (4, "int")]


@pytest.mark.parametrize("workers", [0, -3, 2.5, "2", True])
def test_bad_workers_raises(workers):
    with pytest.raises(InvalidInputError, match="workers"):
        map_jobs(slow_square, [1, 2], workers=workers, progress=False)
    with pytest.raises(ValueError):  # InvalidInputError is a ValueError
        map_jobs(slow_square, [1, 2], workers=workers, progress=False)
