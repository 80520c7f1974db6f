#!/usr/bin/env python3
"""Benchmark of the braking map: sweep throughput on one process and on a 2-worker Dask cluster, query time.

One command (see docs/braking_map.md)::

    PYTHONPATH=python python -m bench.braking_map [--samples 96] [--queries 1000]

Steps, all in the same run so that the machine load is shared:

1. the sweep on one process (``workers=1``): configurations per second;
2. the same sweep on a ``dask.distributed.LocalCluster`` with 2 worker processes (one
   thread each), the workers warmed first (imports, robot), in chunks of
   ``--chunk-size`` configurations per task; speed-up over step 1 (target >= 1.7x), and
   whether the table is identical; then the same with 2 local processes
   (``workers=2``). The three sweeps run interleaved ``--repeats`` times; the fastest
   run of each counts (other load only ever slows a run down);
3. a calibration in the same loop: fixed pure-Python CPU work in 1 and in 2 fresh
   processes, the speed-up two processes can get on this machine at the time, whatever
   the code (other jobs on a shared machine lower it);
4. ``BrakingMap.query`` at ``--queries`` seeded random configurations in each mode:
   median, 99th percentile and worst per call, beside what the map replaces: the core's
   modal limits computed at q, and the worst-case stop over the velocity vertices
   (planner + prediction) computed at q.

Nothing asserts on time.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from .common import machine_context, phase_timer, print_header


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--samples", type=int, default=384,
                   help="configurations of the sweep (384: some 3 s per parallel run, so Dask's fixed cost is small)")
    p.add_argument("--moving-joints", default="1,2,4", help="Panda joints that move (1,2,4)")
    p.add_argument("--speed", type=float, default=1.0, help="fraction of dq_max (1.0)")
    p.add_argument("--dt", type=float, default=1e-2, help="prediction grid [s] (0.01)")
    p.add_argument("--chunk-size", type=int, default=4,
                   help="configurations per task (4: 24 tasks for 96 samples, 0.1-0.2 s each)")
    p.add_argument("--repeats", type=int, default=3,
                   help="each sweep is run this many times, interleaved; the fastest run counts (3)")
    p.add_argument("--queries", type=int, default=1000, help="random query configurations (1000)")
    p.add_argument("--direct", type=int, default=50, help="configurations for the direct worst-case stop (50)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if min(args.samples, args.chunk_size, args.queries, args.direct, args.repeats) < 1:
        p.error("counts must be positive")
    return args


def _warm():
    """Runs on each Dask worker before timing: the imports (Pinocchio, the core) and the robot."""
    import modalbrake.map  # noqa: F401
    return True


def spin(count: int) -> int:
    """Fixed pure-Python CPU work (no I/O, no memory traffic): the calibration job."""
    total = 0
    for i in range(count):
        total += i * i % 7
    return total


def calibration_seconds(workers: int, jobs: int = 8, count: int = 5_000_000) -> float:
    """Wall time of ``jobs`` spin jobs in ``workers`` fresh processes (1: in this process):
    the speed-up two processes get on this machine right now, whatever the code."""
    from concurrent.futures import ProcessPoolExecutor

    started = time.perf_counter()
    if workers == 1:
        [spin(count) for _ in range(jobs)]
    else:
        with ProcessPoolExecutor(workers) as pool:
            list(pool.map(spin, [count] * jobs))
    return time.perf_counter() - started


def cpu_seconds(client=None) -> float:
    """CPU seconds used so far by this process, its finished child processes (the local
    process pool, reaped after each sweep) and, with a Dask ``client``, its workers."""
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    total = own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime
    if client is not None:
        total += sum(client.run(time.process_time).values())
    return total


def percentiles(times_s: list) -> tuple[float, float, float]:
    us = np.asarray(times_s) * 1e6
    return float(np.median(us)), float(np.percentile(us, 99)), float(us.max())


def main() -> None:
    args = parse_args()
    import dask
    from dask.distributed import Client, LocalCluster

    import modalbrake as mb
    from modalbrake import map as bm

    phase = phase_timer()
    print(machine_context(f"Dask {dask.__version__}"))
    moving = [int(j) for j in args.moving_joints.split(",")]
    spec = bm.RobotRecipe.panda(moving)
    settings = dict(samples=args.samples, speed=args.speed, dt=args.dt, chunk_size=args.chunk_size, progress=False)
    bm.build_map(spec, samples=2, speed=args.speed, dt=args.dt, workers=1, progress=False)  # imports, robot

    # The sweeps run interleaved, --repeats times each, and the fastest run of each counts:
    # other jobs on the machine slow single runs down, never speed them up.
    names = ("one process (workers=1)", "Dask LocalCluster, 2 workers", "local processes (workers=2)")
    seconds = {name: [] for name in names}
    cpu = {name: [] for name in names}
    calibration = {1: [], 2: []}
    same = {name: True for name in names[1:]}
    phase("starting a LocalCluster with 2 worker processes")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.run(_warm)
        bm.build_map(spec, scheduler=client, **{**settings, "samples": 4, "chunk_size": 1})  # robots built
        for repeat in range(args.repeats):
            for name, where in zip(names, (dict(workers=1), dict(scheduler=client), dict(workers=2))):
                phase(f"{name}, run {repeat + 1} of {args.repeats}")
                cpu0 = cpu_seconds(client if "scheduler" in where else None)
                started = time.perf_counter()
                result = bm.build_map(spec, **where, **settings)
                seconds[name].append(time.perf_counter() - started)
                cpu[name].append(cpu_seconds(client if "scheduler" in where else None) - cpu0)
                if name == names[0]:
                    serial = result
                else:
                    same[name] &= result.table.equals(serial.table)
            phase(f"calibration, run {repeat + 1} of {args.repeats}")
            for workers in (1, 2):
                calibration[workers].append(calibration_seconds(workers))

    n = serial.robot.dofs
    ceiling = min(calibration[1]) / min(calibration[2])
    print(f"\ncalibration: fixed pure-Python CPU work, 8 jobs, 1 process {min(calibration[1]):.2f} s, 2 processes "
          f"{min(calibration[2]):.2f} s: 2 processes get {ceiling:.2f}x on this machine now (fastest of "
          f"{args.repeats} runs each)")
    print(f"braking map sweep: Panda, moving joints {moving}, {args.samples} configurations (Halton), "
          f"{2 ** n} velocity vertices at {100 * args.speed:g} % of dq_max, {len(serial.methods)} methods, "
          f"dt {args.dt:g} s, {args.chunk_size} configurations per task")
    print(f"fastest of {args.repeats} interleaved runs each (every run in the last column); load average now "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print("CPU s: all the CPU time the sweep used (workers and this process); efficiency = CPU s of one process "
          "/ CPU s here; ceiling = 2 x efficiency, the speed-up on 2 otherwise idle cores")
    print_header(f"{'execution':<32}{'seconds':>9}{'configs/s':>11}{'speed-up':>10}{'CPU s':>8}{'efficiency':>12}"
                 f"{'ceiling':>9}  same table  runs [s]")
    base = min(seconds[names[0]])
    base_cpu = min(cpu[names[0]])
    for name in names:
        best = min(seconds[name])
        used = min(cpu[name])
        mark = "-" if name == names[0] else ("yes" if same[name] else "NO")
        runs = " ".join(f"{t:.2f}" for t in seconds[name])
        workers = 1 if name == names[0] else 2
        print(f"{name:<32}{best:9.2f}{args.samples / best:11.1f}{base / best:9.2f}x{used:8.2f}"
              f"{base_cpu / used:12.2f}{workers * base_cpu / used:8.2f}x  {mark:<10}  {runs}")
    print(f"the Dask sweep reaches {base / min(seconds[names[1]]) / ceiling:.0%} of the calibration's speed-up")

    # Queries, beside what the map replaces.
    robot = serial.robot
    L = robot.limits
    rng = np.random.default_rng(args.seed)
    qs = rng.uniform(L.q_min, L.q_max, size=(args.queries, n))
    for q in qs[:20]:  # warm-up
        serial.query(q)
    phase(f"{args.queries} queries per mode")
    timings = {}
    for mode in bm.QUERY_MODES:
        t, scaled = [], 0
        for q in qs:
            t0 = time.perf_counter()
            r = serial.query(q, mode=mode)
            t.append(time.perf_counter() - t0)
            scaled += min(r.scale["optimized"]) < 1
        timings[f"query, {mode}" + ("" if mode == "nearest" else f" (k = {n + 1})")] = (t, scaled)
    t = []
    for q in qs:
        t0 = time.perf_counter()
        M = robot.mass_matrix(q)
        mb.modal_limits(M, L, "optimized", Mdot=np.zeros((n, n)), n=robot.gravity(q))
        t.append(time.perf_counter() - t0)
    timings["direct: core modal limits at q (optimized, rest)"] = (t, None)
    phase(f"direct worst-case stops at {args.direct} configurations")
    t = []
    planners = {m: mb.BrakePlanner(L, m) for m in serial.methods}
    for q in qs[:args.direct]:
        t0 = time.perf_counter()
        for planner in planners.values():
            for dq in bm.velocity_vertices(L.dq_max, args.speed):
                robot.predict(robot.plan(planner, robot.state(q, dq)), args.dt)
        t.append(time.perf_counter() - t0)
    timings[f"direct: worst-case stop at q ({2 ** n} vertices x {len(planners)} methods, planner + predict)"] = \
        (t, None)

    print(f"\nqueries of the {args.samples}-configuration map at {args.queries} random configurations "
          f"(direct stop: first {args.direct}); microseconds per call")
    print_header(f"{'operation':<78}{'median':>10}{'p99':>10}{'worst':>10}  optimized limits scaled")
    for name, (t, scaled) in timings.items():
        med, p99, worst = percentiles(t)
        share = "" if scaled is None else f"{100 * scaled / len(t):.0f} %"
        print(f"{name:<78}{med:10.1f}{p99:10.1f}{worst:10.1f}  {share}")
    phase("done")


if __name__ == "__main__":
    main()
