"""`mineflood ensemble` on Dask distributed: a LocalCluster through the command, a real
`dask scheduler` with two `dask worker` processes on loopback, and a worker killed in the
middle of a run. Each gives exactly the result of running the same scenarios one by one in
this process: the solver is deterministic and the reduction does not depend on the order
results arrive (test_ensemble.py), so equality is asserted bit for bit.

Kept short: the demo mine for 20 min to 1 h, a handful of scenarios. The workers load the
compiled solver from Numba's on-disk cache, which this process fills first (a cold compile
would cost ~50 s per worker process).
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys

import netCDF4
import numpy as np
import pytest
from click.testing import CliRunner

import mines
from coupling import ensemble as E
from coupling.cli import main

pytest.importorskip("distributed")

WORKERS = 2


@pytest.fixture(scope="module", autouse=True)
def compiled_solver():
    """Fill Numba's on-disk cache before any worker process starts."""
    E.warm_up_solver()


@pytest.fixture(scope="module")
def demo():
    return mines.load("demo")


def spec_for(mine):
    return E.EnsembleSpec(tuple(E.nodes_within(mine, 1300.0, -460.0, 200.0)), E.Distribution("lognormal", 2.0, 0.5),
                          decay=E.Distribution("uniform", 3600.0, 8 * 3600.0),
                          pump_failure=E.Distribution("uniform", 0.0, 3600.0))


def serial(mine, samples, setup) -> E.EnsembleResult:
    acc = E.Accumulator(len(samples), len(mine.nodes), setup.report_times())
    for r in E.run_serial(mine, samples, setup):
        acc.add(r)
    return acc.result()


def assert_same(a: E.EnsembleResult, b: E.EnsembleResult):
    for name in ("flood_probability", "arrival_probability", "arrival_quantiles", "expected_flooded_volume",
                 "scenario_flooded_volume", "scenario_nodes_flooded"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.most_likely, a.worst, a.steps) == (b.most_likely, b.worst, b.steps)


# ----------------------------------------------------------------------- LocalCluster
def test_command_on_a_local_cluster_matches_the_scenarios_run_one_by_one(tmp_path, demo):
    out, png = tmp_path / "ens.nc", tmp_path / "ens.png"
    args = ["ensemble", "demo", "--samples", "6", "--seed", "4", "--duration", "20min", "--report", "5min",
            "--near", "1300,-460", "--within", "200", "--rate", "lognormal:2,0.5", "--decay", "uniform:1h,8h",
            "--pump-failure", "uniform:0,1h", "--workers", str(WORKERS), "-o", str(out), "--plot", str(png), "--json"]
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert "scenario/s" not in r.stderr                     # no progress bar off a terminal
    assert d["ensemble"]["samples"] == 6 and d["run"]["workers"] == WORKERS
    # worker processes, listening on the loopback interface only
    assert all(a.startswith("tcp://127.0.0.1:") for a in d["run"]["worker_addresses"])
    assert d["run"]["solver_warm_in_every_task"]          # the warm-up ran in each worker before its tasks
    setup = E.RunSetup(duration=1200.0, report_interval=300.0)
    samples = E.sample_scenarios(spec_for(demo), 6, seed=4, n_pumps=1)
    ref = serial(demo, samples, setup)
    with netCDF4.Dataset(out) as ds:
        np.testing.assert_array_equal(ds["flood_probability"][:], ref.flood_probability)
        np.testing.assert_array_equal(np.ma.filled(ds["arrival_time_p50"][:], np.inf), ref.quantile[0.5])
        np.testing.assert_array_equal(ds["scenario_rate"][:], [s.rate for s in samples])
    assert d["worst"]["scenario"] == ref.worst and d["most_likely"]["scenario"] == ref.most_likely
    assert png.stat().st_size > 10_000
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]   # no temporary left


# ----------------------------------------------------------------------- a real cluster
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


@pytest.fixture(scope="module")
def cluster(request):
    """`dask scheduler` and two `dask worker` processes (no nanny: a killed worker stays dead)
    on 127.0.0.1 at free ports: (client, {worker name: process}); all stopped after the module."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    procs: list[subprocess.Popen] = []
    request.addfinalizer(lambda: [_stop(p) for p in reversed(procs)])
    procs.append(subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
                                   str(port), "--no-dashboard"], **quiet))
    workers = {}
    for k in range(WORKERS):
        name = f"w{k}"
        workers[name] = subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1",
                                          "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name], **quiet)
        procs.append(workers[name])
    client = E.connect(address, timeout=30.0)
    request.addfinalizer(client.close)
    client.wait_for_workers(WORKERS, timeout=60)
    return client, workers


def test_scheduler_and_two_workers_match_the_scenarios_run_one_by_one(cluster, demo):
    client, _ = cluster
    setup = E.RunSetup(duration=1800.0, report_interval=300.0)
    samples = E.sample_scenarios(spec_for(demo), 8, seed=11, n_pumps=1)
    acc = E.Accumulator(len(samples), len(demo.nodes), setup.report_times())
    gen = E.run_on_client(client, demo, samples, setup)
    acc.add(next(gen))
    # While the run goes on: every worker holds the mine once, under the run's one key.
    held = client.run(lambda dask_worker: [k for k in dask_worker.data if str(k).startswith(E.MINE_KEY_PREFIX)])
    assert len(held) == WORKERS and all(len(keys) == 1 for keys in held.values())
    assert len({keys[0] for keys in held.values()}) == 1
    for r in gen:
        acc.add(r)
    got = acc.result()
    assert_same(got, serial(demo, samples, setup))
    assert len(got.workers) == WORKERS and got.all_warm
    # loaded from the on-disk cache in every worker, not compiled there
    assert all(rep["compiled"] and rep["cache_misses"] == 0 for rep in client.run(E.worker_jit_report).values())


def test_a_failing_task_stops_the_run_naming_its_scenario(cluster, demo):
    client, _ = cluster
    setup = E.RunSetup(duration=600.0, report_interval=300.0)
    good = E.sample_scenarios(spec_for(demo), 3, seed=1, n_pumps=1)
    bad = E.Sample(3, "NOT_A_NODE", 1.0, np.inf, np.inf, (np.inf,))   # the worker's model refuses it
    with pytest.raises(mines.MineError, match="NOT_A_NODE") as info:
        list(E.run_on_client(client, demo, [*good, bad], setup))
    assert info.value.sample == bad


def test_a_worker_killed_mid_run_loses_no_scenario(cluster, demo):
    client, workers = cluster
    # 6 h scenarios (~0.5 s each) so that both workers are in the middle of one when one is killed
    setup = E.RunSetup(duration=6 * 3600.0, report_interval=1800.0)
    samples = E.sample_scenarios(spec_for(demo), 8, seed=5, n_pumps=1)
    acc = E.Accumulator(len(samples), len(demo.nodes), setup.report_times())
    ran_on = {}
    gen = E.run_on_client(client, demo, samples, setup)
    first = next(gen)
    acc.add(first)
    ran_on[first.index] = first.worker
    names = {addr: w["name"] for addr, w in client.scheduler_info()["workers"].items()}
    processing = {addr: keys for addr, keys in client.processing().items() if keys}
    assert processing, "no task in flight when the worker was to be killed"
    victim = next(iter(processing))
    in_flight = {int(str(k).rsplit("-", 1)[1]) for k in processing[victim]}
    workers[names[victim]].kill()                            # SIGKILL: no goodbye to the scheduler
    workers[names[victim]].wait(10)
    for r in gen:
        acc.add(r)                                           # raises if a scenario came twice
        ran_on[r.index] = r.worker
    got = acc.result()                                       # raises if a scenario is missing
    assert_same(got, serial(demo, samples, setup))
    # The scenarios the victim was running were run again, on the other worker. (The victim
    # could finish one in the milliseconds between the look and the kill; not all of them.)
    redone = [i for i in in_flight if ran_on[i] != victim]
    assert redone, f"every scenario in flight on {victim} finished there before the kill"
    assert len(client.scheduler_info()["workers"]) == WORKERS - 1


# ----------------------------------------------------------------------- the progress bar
def test_progress_bar_counts_scenarios_on_a_terminal():
    """The command with stderr on a pseudo-terminal (off one there is no bar: the LocalCluster
    test above)."""
    import pty

    cmd = [sys.executable, "-m", "coupling.cli", "ensemble", "demo", "--samples", "3", "--duration", "10min",
           "--workers", "1"]
    master, slave = pty.openpty()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=slave, env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:                  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert p.wait(120) == 0
    on_tty = b"".join(chunks).decode(errors="replace")
    # the bar starts at 0 of 3 scenarios; later updates are drawn at most every 0.1 s (tqdm's
    # mininterval), so which of them show in a 1-second run is not fixed
    assert "ensemble:" in on_tty and "0/3 [" in on_tty and "scenario/s" in on_tty
