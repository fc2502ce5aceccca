"""Ensemble throughput: scenarios per minute on this machine for the demo mine, one process
against the local Dask cluster.

    python benchmarks/ensemble_bench.py                 # 40 scenarios of 6 h, 1 and 2 workers
    python benchmarks/ensemble_bench.py --samples 100 --workers 1 2 4

What it measures (the table goes to docs/benchmarks.md, section "ensemble"):

* the scenarios: those of ``mineflood ensemble demo --near DH1300E3_1 --within 300
  --rate lognormal:2,0.5 --decay uniform:4h,12h --pump-failure uniform:0,12h --seed 1``,
  6 h each (the forecast's default), reports every 10 min;
* **one process**: :func:`coupling.ensemble.run_serial` in this process, after a warm-up
  (the solver loaded from Numba's cache; its time is printed, not counted);
* **local cluster, N workers**: :func:`coupling.ensemble.local_client` (N worker processes,
  one thread each, loopback) and :func:`coupling.ensemble.run_on_client`. *start* is the
  cluster start-up (processes spawned, scheduler up), *stop* its shut-down; *run* is from the first submit to the
  last result, and includes scattering the mine and each worker's warm-up (what every
  ``mineflood ensemble`` run pays); scenarios per minute are from *run*; *tasks* is the sum
  of the scenarios' own wall times (in the workers), to tell time spent computing from time
  spent waiting for a core;
* every run's reduction is checked equal, bit for bit, to the one-process one.

The machine is shared: the load average is printed before and after. Run it from a fixed
copy of the code (``git archive HEAD | tar -x -C DIR``, then ``python
DIR/benchmarks/ensemble_bench.py``): workers start after this process and import the code
then, so edits in a working tree during the run would be measured too; the workers are
checked to import floodnet from the same place as this process.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mines  # noqa: E402
from coupling import ensemble as E  # noqa: E402


def scenarios(mine, n: int, seed: int):
    centre = mine.node("DH1300E3_1")
    spec = E.EnsembleSpec(tuple(E.nodes_within(mine, centre.x, centre.y, 300.0)),
                          E.Distribution("lognormal", 2.0, 0.5),
                          decay=E.Distribution("uniform", 4 * 3600.0, 12 * 3600.0),
                          pump_failure=E.Distribution("uniform", 0.0, 12 * 3600.0))
    return E.sample_scenarios(spec, n, seed, len(mine.pumps))


def reduce(results, n, n_nodes, times) -> E.EnsembleResult:
    acc = E.Accumulator(n, n_nodes, times)
    for r in results:
        acc.add(r)
    return acc.result()


def same(a: E.EnsembleResult, b: E.EnsembleResult) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in
               ("flood_probability", "arrival_quantiles", "expected_flooded_volume", "scenario_flooded_volume"))


def _floodnet_source() -> str:
    import floodnet
    return floodnet.__file__


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=6 * 3600.0, help="s")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, os.cpu_count() or 1])
    args = ap.parse_args(argv)

    mine = mines.load("demo")
    setup = E.RunSetup(duration=args.duration, report_interval=600.0)
    samples = scenarios(mine, args.samples, args.seed)
    times = setup.report_times()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', '(unset)')}")
    print(f"# load average at the start: {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
    t = time.perf_counter()
    compiled = E.warm_up_solver()
    print(f"# warm-up in this process: {time.perf_counter() - t:.1f} s ({'compiled' if compiled else 'from cache'})")

    rows = []
    t = time.perf_counter()
    ref = reduce(E.run_serial(mine, samples, setup), len(samples), len(mine.nodes), times)
    wall = time.perf_counter() - t
    rows.append(("one process", "-", "- / -", wall, ref.task_wall_s, True))
    print(f"one process: {wall:.1f} s", flush=True)
    for n in args.workers:
        t = time.perf_counter()
        with E.local_client(n) as client:
            start = time.perf_counter() - t
            # the workers must run the code measured here (a shared working tree can change under a run)
            where = set(client.run(_floodnet_source).values())
            if where != {_floodnet_source()}:
                raise SystemExit(f"the workers import floodnet from {where}, this process from {_floodnet_source()}")
            t = time.perf_counter()
            got = reduce(E.run_on_client(client, mine, samples, setup), len(samples), len(mine.nodes), times)
            wall = time.perf_counter() - t
            t = time.perf_counter()
        stop = time.perf_counter() - t
        rows.append(("local cluster", str(n), f"{start:.1f} / {stop:.1f}", wall, got.task_wall_s, same(got, ref)))
        print(f"local cluster, {n} workers: start {start:.1f} s, run {wall:.1f} s, tasks {got.task_wall_s:.1f} s, "
              f"stop {stop:.1f} s", flush=True)
    print(f"# load average at the end: {'/'.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"# {len(samples)} scenarios of {args.duration / 3600:g} h on the demo mine, "
          f"{ref.steps:,} solver steps in all")
    print()
    print("| run | workers | cluster start / stop (s) | run (s) | tasks, sum of their wall times (s) "
          "| scenarios per minute | same result as one process |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, n, start, wall, tasks, ok in rows:
        print(f"| {name} | {n} | {start} | {wall:.1f} | {tasks:.1f} | {60 * len(samples) / wall:.0f} | "
              f"{'yes' if ok else 'NO'} |")
    return 0 if all(r[-1] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
