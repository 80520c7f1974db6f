"""Sweep workers end with the process that started them: on SIGTERM (cleanup runs) and
on SIGKILL (no cleanup runs; each local worker watches its parent)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import modalbrake as mb

psutil = pytest.importorskip("psutil")

# About 10 s of work on 2 cores: still running when signalled, and bounded if a signal is missed.
MAP = ["-m", "modalbrake.cli", "map", "--samples", "2000", "--workers", "2", "--chunk-size", "1", "--dt", "0.05",
       "--methods", "orthant", "--no-progress"]
# A batch on a LocalCluster whose jobs leave a file each as they start (argv[1]: the directory).
DASK = ["-c", """
import pathlib, sys, time
from dask.distributed import Client, LocalCluster
from modalbrake.sweep import map_jobs

def job(path):
    pathlib.Path(path).touch()
    time.sleep(0.5)

with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \\
        Client(cluster) as client:
    map_jobs(job, [f"{sys.argv[1]}/started-{i}" for i in range(40)], scheduler=client, progress=False)
"""]


def _alive(processes) -> list:
    alive = []
    for p in processes:
        try:
            if p.status() != psutil.STATUS_ZOMBIE:  # an exited orphan may wait long to be reaped
                alive.append(p)
        except psutil.NoSuchProcess:
            pass
    return alive


def _signal_while_running(arguments, signum, running, cwd) -> tuple:
    """Runs python ``arguments``, sends ``signum`` once ``running(descendants)`` holds, and
    returns (exit code, the descendants still alive 30 s after it ended)."""
    package = str(Path(mb.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([package, os.environ.get("PYTHONPATH", "")])}
    main = subprocess.Popen([sys.executable, *arguments], env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    descendants = []
    try:
        deadline = time.monotonic() + 120
        while not running(descendants) and main.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
            descendants = psutil.Process(main.pid).children(recursive=True)
        assert running(descendants) and main.poll() is None, "the run ended, or its batch never started"
        main.send_signal(signum)
        code = main.wait(timeout=60)
        deadline = time.monotonic() + 30
        while _alive(descendants) and time.monotonic() < deadline:
            time.sleep(0.1)
        return code, _alive(descendants)
    finally:
        for p in _alive(descendants):
            p.kill()
        if main.poll() is None:
            main.kill()
            main.wait()


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL])
def test_map_workers_end_with_the_command(tmp_path, signum):
    out = tmp_path / "map.parquet"
    code, alive = _signal_while_running(MAP + ["--out", str(out)], signum, lambda workers: len(workers) >= 2,
                                        tmp_path)
    assert alive == []
    assert code == (128 + signum if signum == signal.SIGTERM else -signum)  # SIGTERM: through SystemExit
    assert list(tmp_path.iterdir()) == []  # neither a map nor a temporary file


def test_dask_local_cluster_shuts_down_on_sigterm(tmp_path):
    pytest.importorskip("dask.distributed")
    code, alive = _signal_while_running(DASK + [str(tmp_path)], signal.SIGTERM,
                                        lambda workers: len(workers) >= 2 and any(tmp_path.iterdir()), tmp_path)
    assert alive == []
    assert code == 128 + signal.SIGTERM  # the batch cancelled and the cluster closed on the way out
