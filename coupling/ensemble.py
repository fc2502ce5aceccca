"""Ensembles of flood forecasts: many uncertain inrush scenarios, run as independent tasks
(DESIGN.md §8), reduced to flood probabilities and arrival-time quantiles per node.

Pure: no printing, no files. The pieces, in the order a run uses them:

* :class:`Distribution` and :func:`parse_distribution` -- a fixed value, ``uniform:LO,HI``
  or ``lognormal:MEDIAN,SIGMA`` (SIGMA the standard deviation of ln X).
* :class:`EnsembleSpec` -- what is uncertain: the inrush node (chosen uniformly from a list
  of candidates), its rate, decay time constant and inflow duration, and each pump's
  failure time. :func:`sample_scenarios` draws every scenario up front, on the client,
  from one ``numpy.random.Generator`` seeded by the user, scenario after scenario: so the
  ensemble does not depend on which worker runs what or when, and scenario i is the same
  whatever the number of samples (the first 50 of 100 are the 50 of a 50-sample run).
* :func:`run_sample` -- one scenario on the network model, returning only small per-node
  summaries (:class:`SampleResult`); the task function of the Dask run.
* :class:`Accumulator` -- the reduction, fed results in any order as they finish;
  :meth:`Accumulator.result` gives an :class:`EnsembleResult` that is the same whatever
  the order (counts are integers; sums and quantiles are taken in scenario order).
* :func:`run_serial` (one process) and :func:`run_on_client` (Dask distributed: the mine
  scattered once to every worker, the solver warmed up once per worker by
  :class:`WarmUpPlugin`, results collected with ``as_completed``), :func:`local_client`
  and :func:`connect` to get a client.

"Flooded" means a depth of at least ``flood_depth`` (default 0.5 m, the depth at which a
place is impassable on foot, docs/forecast.md); the time it first happens is tracked by the
solver at every time step, so "flooded by report time t" is exact, not sampled at reports.
"""
from __future__ import annotations

import contextlib
import math
import os
import time
import uuid
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np

from floodnet.model import Settings
from mines import Hydrograph, Inrush, Mine, MineError

QUANTILES = (0.1, 0.5, 0.9)   # the arrival-time quantiles written (P10, P50, P90)
MINE_KEY_PREFIX = "mineflood-mine-"   # Dask key of the mine scattered to the workers


# ======================================================================================
# Distributions
# ======================================================================================
@dataclass(frozen=True)
class Distribution:
    """A scalar to sample: ``fixed`` (a), ``uniform`` on [a, b], ``lognormal`` with median a
    and standard deviation b of its logarithm. ``fixed`` may be +inf (never / no decay)."""

    kind: str
    a: float
    b: float = 0.0

    def sample(self, rng: np.random.Generator) -> float:
        if self.kind == "fixed":
            return float(self.a)
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "lognormal":
            return float(rng.lognormal(math.log(self.a), self.b))
        raise ValueError(f"unknown distribution kind {self.kind!r}")

    def describe(self, fmt: Callable[[float], str] = lambda v: f"{v:g}") -> str:
        if self.kind == "fixed":
            return fmt(self.a)
        if self.kind == "uniform":
            return f"uniform on [{fmt(self.a)}, {fmt(self.b)}]"
        return f"lognormal, median {fmt(self.a)}, sigma of ln {self.b:g}"

    def to_dict(self) -> dict:
        return {"kind": self.kind, "a": self.a, "b": self.b}


def parse_distribution(text: str, option: str, *, parse: Callable[[str], float] = float,
                       never: str | None = None, example: str = "2") -> Distribution:
    """``VALUE``, ``uniform:LO,HI`` or ``lognormal:MEDIAN,SIGMA``; values read by ``parse``
    (``float``, or a duration parser), all finite and >= 0; ``never`` names the word that
    means +inf (e.g. "never" for a time that does not come). Raises MineError naming the
    option and the fix."""
    forms = (f"give {option} {example}, {option} uniform:LO,HI or {option} lognormal:MEDIAN,SIGMA"
             + (f" or {option} {never}" if never else ""))
    t = str(text).strip()
    if never is not None and t.lower() == never:
        return Distribution("fixed", math.inf)

    def value(s: str, what: str) -> float:
        try:
            v = parse(s.strip())
        except (ValueError, TypeError) as e:
            raise MineError(f"{option} {text}: {what} {s.strip()!r} is not a valid value ({e}); {forms}") from None
        if not (math.isfinite(v) and v >= 0):
            raise MineError(f"{option} {text}: {what} must be a finite value >= 0, got {s.strip()!r}; {forms}")
        return float(v)

    kind, sep, rest = t.partition(":")
    if not sep:
        return Distribution("fixed", value(t, "the value"))
    kind = kind.strip().lower()
    parts = rest.split(",")
    if kind not in ("uniform", "lognormal") or len(parts) != 2:
        raise MineError(f"{option} {text}: not a distribution mineflood knows; {forms}")
    if kind == "uniform":
        lo, hi = value(parts[0], "LO"), value(parts[1], "HI")
        if hi < lo:
            raise MineError(f"{option} {text}: LO must not exceed HI; {forms}")
        return Distribution("uniform", lo, hi)
    median = value(parts[0], "MEDIAN")
    try:
        sigma = float(parts[1])
    except ValueError:
        raise MineError(f"{option} {text}: SIGMA {parts[1].strip()!r} is not a number; {forms}") from None
    if not (median > 0 and math.isfinite(sigma) and sigma >= 0):
        raise MineError(f"{option} {text}: a lognormal needs MEDIAN > 0 and SIGMA >= 0 (the standard deviation "
                        f"of the logarithm, e.g. 0.5); {forms}")
    return Distribution("lognormal", median, sigma)


# ======================================================================================
# Sampling
# ======================================================================================
def nodes_within(mine: Mine, x: float, y: float, radius: float) -> list[str]:
    """Ids of the nodes within ``radius`` m (in plan) of the point (x, y), in mine order."""
    return [n.id for n in mine.nodes if math.hypot(n.x - x, n.y - y) <= radius]


@dataclass(frozen=True)
class EnsembleSpec:
    """What is uncertain. Times in s; ``decay`` +inf is a constant inflow, ``stop`` +inf an
    inflow that never stops, ``pump_failure`` +inf a pump that keeps running; the pump
    failure time is drawn for each pump of the mine independently."""

    inrush_nodes: tuple[str, ...]
    rate: Distribution                              # m3/s
    decay: Distribution = Distribution("fixed", math.inf)
    stop: Distribution = Distribution("fixed", math.inf)
    pump_failure: Distribution = Distribution("fixed", math.inf)

    def check(self, mine: Mine) -> None:
        if not self.inrush_nodes:
            raise MineError(f"{mine.source}: no candidate inrush node; name one or more with --inrush NODE, "
                            f"or a point and distance with --near X,Y --within M")
        ids = mine.node_index()
        bad = [n for n in self.inrush_nodes if n not in ids]
        if bad:
            raise MineError(f"{mine.source}: inrush node {bad[0]!r} is not in the mine ({len(ids)} nodes); list "
                            f"them with 'mineflood info MINE --json'")
        if self.decay.kind != "lognormal" and self.decay.a == 0:
            raise MineError(f"--decay {self.decay.describe()}: a decay time constant of 0 is no inflow at all; "
                            f"give times > 0 (or 'none' for a constant inflow)")

    def to_dict(self) -> dict:
        return {"inrush_nodes": list(self.inrush_nodes), "rate_m3s": self.rate.to_dict(),
                "decay_s": self.decay.to_dict(), "stop_s": self.stop.to_dict(),
                "pump_failure_s": self.pump_failure.to_dict()}


@dataclass(frozen=True)
class Sample:
    """One scenario of the ensemble."""

    index: int
    inrush_node: str
    rate: float                        # m3/s at the start
    tau: float                         # s, decay time constant; inf: constant
    stop_time: float                   # s after which no water flows in; inf: never
    pump_failure: tuple[float, ...]    # s, per mine pump (mine order); inf: keeps running

    def inrush(self) -> Inrush:
        h = (Hydrograph("constant", rate=self.rate) if math.isinf(self.tau)
             else Hydrograph("decay", rate=self.rate, tau=self.tau))
        h.stop_time = self.stop_time
        return Inrush(self.inrush_node, h)


def sample_scenarios(spec: EnsembleSpec, n: int, seed: int, n_pumps: int) -> list[Sample]:
    """``n`` scenarios drawn from one Generator seeded with ``seed``, scenario after
    scenario (node, rate, decay, stop, then each pump), so scenario i depends only on the
    seed and i."""
    if n < 1:
        raise MineError(f"--samples {n}: an ensemble needs at least 1 scenario (e.g. --samples 100)")
    rng = np.random.default_rng(seed)
    out = []
    nodes = spec.inrush_nodes
    for i in range(n):
        node = nodes[int(rng.integers(len(nodes)))]
        rate = spec.rate.sample(rng)
        tau = spec.decay.sample(rng)
        stop = spec.stop.sample(rng)
        pumps = tuple(spec.pump_failure.sample(rng) for _ in range(n_pumps))
        out.append(Sample(i, node, rate, tau, stop, pumps))
    return out


# ======================================================================================
# One scenario
# ======================================================================================
@dataclass(frozen=True)
class RunSetup:
    """What every scenario shares: horizon, reporting, thresholds, numerics."""

    duration: float                    # s
    report_interval: float             # s
    flood_depth: float = 0.5           # m: "flooded" from this depth
    arrival_depth: float = 0.05        # m: water "arrives" at this depth
    dx: float = Settings.dx            # m (floodnet's default cell length)
    scheme: str = "saint-venant"       # or "local-inertial"

    def report_times(self) -> np.ndarray:
        """0, then every report interval, ending exactly at the duration (as FloodModel.run)."""
        k = int(math.ceil(self.duration / self.report_interval - 1e-9))
        return np.array([0.0] + [min(j * self.report_interval, self.duration) for j in range(1, k + 1)])

    def to_dict(self) -> dict:
        return {"duration_s": self.duration, "report_interval_s": self.report_interval,
                "flood_depth_m": self.flood_depth, "arrival_depth_m": self.arrival_depth, "dx_m": self.dx,
                "scheme": self.scheme}


@dataclass
class SampleResult:
    """A scenario's outcome, per node (mine order) unless said; times in s, inf = never."""

    index: int
    arrival_time: np.ndarray           # first depth >= arrival_depth
    flood_time: np.ndarray             # first depth >= flood_depth
    max_depth: np.ndarray              # m
    flooded_volume: np.ndarray         # m3 of water in the mine at each report time
    inflow_volume: float               # m3 in over the run
    outflow_volume: float              # m3 out (outlets, pumps) over the run
    steps: int
    wall_s: float
    solver_was_warm: bool              # the solver was compiled (or loaded) in this process before the task
    worker: str = ""                   # where it ran (informative)
    confined: bool = False             # water was forced into a mine (or a closed part) full everywhere (FloodModel.confinement_warning)
    surged: bool = False               # a head far over the mine's roofs that no confinement explains (FloodModel.surge_warnings)

    def flooded_by(self, times: np.ndarray) -> np.ndarray:
        """(time, node) True where the node has been flooded at or before each time."""
        return self.flood_time[None, :] <= np.asarray(times)[:, None]


def build_model(mine: Mine, sample: Sample, setup: RunSetup):
    """The network model of one scenario (checks the scenario against the mine)."""
    from floodnet.model import FloodModel, Scenario, Settings

    scenario = Scenario(duration=setup.duration, report_interval=setup.report_interval,
                        inrushes=[sample.inrush()], arrival_depth=setup.arrival_depth,
                        impassable_depth=setup.flood_depth, pumps=True)
    return FloodModel(mine, scenario, Settings(dx=setup.dx, advection=setup.scheme == "saint-venant"))


def solver_compiled() -> bool:
    """Whether this process already holds the solver's compiled time-stepping kernel."""
    from floodnet import kernels

    return len(kernels.advance.signatures) > 0


class ScenarioFailed(RuntimeError):
    """The solver failed in one scenario; the message names the scenario, where and when.
    (floodnet's SolverError takes extra constructor arguments, so it does not survive the
    pickling that carries a task's exception from a worker to the client; this one does.)"""


def run_sample(mine: Mine, sample: Sample, setup: RunSetup) -> SampleResult:
    """Run one scenario: report times as FloodModel.run, each pump switched off for good at
    its failure time (the model is advanced exactly to it first). A solver failure is
    raised as :class:`ScenarioFailed`."""
    from floodnet.model import SolverError

    try:
        return _run_sample(mine, sample, setup)
    except SolverError as e:
        failure = f"scenario {sample.index}: the solver failed: {e}"
    # raised outside the except block, so that the SolverError is not its context (which
    # distributed's traceback pickling would carry along, and fail on)
    raise ScenarioFailed(failure)


def _run_sample(mine: Mine, sample: Sample, setup: RunSetup) -> SampleResult:
    warm = solver_compiled()
    wall0 = time.perf_counter()
    model = build_model(mine, sample, setup)
    times = setup.report_times()
    failures = sorted((t, k) for k, t in enumerate(sample.pump_failure) if t < setup.duration)
    volume = np.empty(len(times))
    volume[0] = model.storage_volume()
    for j in range(1, len(times)):
        while failures and failures[0][0] <= times[j]:
            t_fail, k = failures.pop(0)
            model.advance_to(t_fail)
            model.fail_pump(mine.pumps[k].id)
        model.advance_to(times[j])
        volume[j] = model.storage_volume()
    s = model.summary()
    confined = model.confinement_warning() is not None
    never = lambda a: np.where(np.isfinite(a), a, np.inf)   # NaN (never) -> +inf: orders after any time
    return SampleResult(index=sample.index, arrival_time=never(s.arrival_time),
                        flood_time=never(s.impassable_depth_time), max_depth=np.asarray(s.max_water_depth, float),
                        flooded_volume=volume, inflow_volume=model.inflow_volume,
                        outflow_volume=model.outflow_volume, steps=model.steps,
                        wall_s=time.perf_counter() - wall0, solver_was_warm=warm, worker=_where(),
                        confined=confined, surged=not confined and bool(model.surge_warnings()))


def _where() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"pid {os.getpid()}"


# ======================================================================================
# Reduction
# ======================================================================================
def quantiles_with_never(values: np.ndarray, probs: Sequence[float]) -> np.ndarray:
    """Quantiles along axis 0 of ``values`` (scenario, node), +inf meaning "never": numpy's
    default (linear) definition, with any interpolation towards +inf giving +inf. (numpy's own
    quantile gives NaN there: inf - inf.) Returns (len(probs), node)."""
    s = np.sort(values, axis=0)
    n = s.shape[0]
    out = []
    for p in probs:
        h = (n - 1) * p
        lo, hi = int(math.floor(h)), int(math.ceil(h))
        g = h - lo
        a, b = s[lo], s[hi]
        with np.errstate(invalid="ignore"):
            q = np.where(np.isinf(b), np.where(g > 0, np.inf, a), a + g * (b - a))
        out.append(q)
    return np.array(out)


@dataclass
class EnsembleResult:
    """The reduced ensemble. Arrays per node in mine order; times in s; inf = never."""

    times: np.ndarray                  # report times
    n_samples: int
    flood_probability: np.ndarray      # (time, node): fraction of scenarios flooded by each time
    arrival_probability: np.ndarray    # (node): fraction of scenarios in which water arrives
    arrival_quantiles: np.ndarray      # (len(QUANTILES), node); inf where the quantile is "never"
    expected_flooded_volume: np.ndarray  # (time,) m3
    scenario_flooded_volume: np.ndarray  # (scenario,) m3 at the end
    scenario_nodes_flooded: np.ndarray   # (scenario,) nodes flooded by the end
    scenario_inflow_volume: np.ndarray   # (scenario,) m3
    most_likely: int                   # the scenario closest to the majority map (see Accumulator.result)
    worst: int                         # the scenario flooding the most nodes (then the most water)
    steps: int                         # solver steps, all scenarios
    task_wall_s: float                 # sum of the tasks' own wall times
    all_warm: bool                     # every task found the solver compiled in its process
    workers: tuple[str, ...] = ()
    confined: tuple[int, ...] = ()     # scenarios that forced water into a mine already full everywhere
    surged: tuple[int, ...] = ()       # scenarios whose head stood far over the mine's roofs, not confined

    @property
    def quantile(self) -> dict[float, np.ndarray]:
        return dict(zip(QUANTILES, self.arrival_quantiles))


class Accumulator:
    """Collects :class:`SampleResult` s in any order. The flooded counts are kept up to date
    as results come (integers: exact in any order); per-scenario arrays go to their
    scenario's row, so sums and quantiles at :meth:`result` are taken in scenario order and
    the result does not depend on the order the results came in."""

    def __init__(self, n_samples: int, n_nodes: int, times: np.ndarray):
        self.times = np.asarray(times, float)
        self.n = int(n_samples)
        self.flooded_count = np.zeros((len(self.times), n_nodes), dtype=np.int64)
        self.arrival = np.full((self.n, n_nodes), np.inf)
        self.flood_time = np.full((self.n, n_nodes), np.inf)
        self.volume = np.zeros((self.n, len(self.times)))
        self.inflow = np.zeros(self.n)
        self.done = np.zeros(self.n, dtype=bool)
        self.confined = np.zeros(self.n, dtype=bool)
        self.surged = np.zeros(self.n, dtype=bool)
        self.steps = 0
        self.task_wall = 0.0
        self.all_warm = True
        self.workers: set[str] = set()

    @property
    def n_done(self) -> int:
        return int(self.done.sum())

    def add(self, r: SampleResult) -> None:
        if self.done[r.index]:
            # a retried task must not count twice: that would bias every probability
            raise ValueError(f"scenario {r.index} was reduced twice")
        self.done[r.index] = True
        self.flooded_count += r.flooded_by(self.times)
        self.arrival[r.index] = r.arrival_time
        self.flood_time[r.index] = r.flood_time
        self.volume[r.index] = r.flooded_volume
        self.inflow[r.index] = r.inflow_volume
        self.confined[r.index] = bool(r.confined)
        self.surged[r.index] = bool(r.surged)
        self.steps += int(r.steps)
        self.task_wall += float(r.wall_s)
        self.all_warm &= bool(r.solver_was_warm)
        self.workers.add(r.worker)

    def probability_so_far(self) -> np.ndarray:
        """(time, node) flood probability over the scenarios reduced so far."""
        return self.flooded_count / max(self.n_done, 1)

    def result(self) -> EnsembleResult:
        """The reduction. Most likely case: the scenario whose set of nodes flooded by the
        end differs from the majority map (nodes flooded in at least half the scenarios) in
        the fewest nodes; worst: the scenario that floods the most nodes by the end, then
        holds the most water. Ties go to the lower scenario index."""
        if not self.done.all():
            missing = np.nonzero(~self.done)[0]
            raise ValueError(f"{len(missing)} of {self.n} scenarios have no result (first: {missing[0]})")
        prob = self.flooded_count / self.n
        flooded_end = np.isfinite(self.flood_time) & (self.flood_time <= self.times[-1])
        majority = prob[-1] >= 0.5
        distance = (flooded_end != majority[None, :]).sum(axis=1)
        counts = flooded_end.sum(axis=1)
        end_volume = self.volume[:, -1]
        worst = int(np.lexsort((np.arange(self.n), -end_volume, -counts))[0])
        return EnsembleResult(
            times=self.times, n_samples=self.n, flood_probability=prob,
            arrival_probability=np.isfinite(self.arrival).mean(axis=0),
            arrival_quantiles=quantiles_with_never(self.arrival, QUANTILES),
            expected_flooded_volume=self.volume.mean(axis=0), scenario_flooded_volume=end_volume.copy(),
            scenario_nodes_flooded=counts, scenario_inflow_volume=self.inflow.copy(),
            most_likely=int(np.argmin(distance)), worst=worst, steps=self.steps, task_wall_s=self.task_wall,
            all_warm=self.all_warm, workers=tuple(sorted(self.workers)),
            confined=tuple(int(k) for k in np.nonzero(self.confined)[0]),
            surged=tuple(int(k) for k in np.nonzero(self.surged)[0]))


# ======================================================================================
# Execution
# ======================================================================================
def run_serial(mine: Mine, samples: Iterable[Sample], setup: RunSetup) -> Iterator[SampleResult]:
    """The scenarios one after another in this process (the reference for the Dask run)."""
    for s in samples:
        yield run_sample(mine, s, setup)


def warm_up_solver() -> bool:
    """Compile (or load from Numba's on-disk cache) the solver in this process by a short run
    of a small generated mine. Returns whether the kernels had to be compiled, not loaded."""
    import mines
    from floodnet import kernels
    from floodnet.model import FloodModel, Scenario

    if solver_compiled():
        return False
    FloodModel(mines.synthetic(30, 1), Scenario(duration=60.0, report_interval=60.0)).run()
    return sum(kernels.advance.stats.cache_misses.values()) > 0


try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:          # distributed is an optional extra; only the Dask run needs it
    _WorkerPlugin = object


class WarmUpPlugin(_WorkerPlugin):
    """Warms the solver up once in every worker, those that join later (a restarted worker)
    included, so that no task pays for compiling or loading the Numba kernels."""

    name = "mineflood-warm-up"

    def setup(self, worker):
        worker.mineflood_compiled_solver = warm_up_solver()


def worker_jit_report() -> dict:
    """Run on a worker: whether it holds the compiled solver and whether it had to compile."""
    from floodnet import kernels

    return {"compiled": solver_compiled(), "cache_misses": int(sum(kernels.advance.stats.cache_misses.values())),
            "cache_hits": int(sum(kernels.advance.stats.cache_hits.values()))}


def run_on_client(client, mine: Mine, samples: Sequence[Sample], setup: RunSetup) -> Iterator[SampleResult]:
    """The scenarios as Dask tasks on ``client``'s cluster, yielded as they finish.

    The mine is scattered once to every worker (each task gets a reference, not a copy);
    the solver is warmed up once per worker by :class:`WarmUpPlugin`. A task whose worker
    dies is run again elsewhere by the scheduler (up to its ``allowed-failures``). A task
    that raises (a solver failure) cancels the rest and the exception propagates, with
    ``.sample`` set to the failed scenario."""
    from distributed import as_completed

    client.register_plugin(WarmUpPlugin())
    token = uuid.uuid4().hex[:8]
    # one key per run, on every worker: tasks refer to it and never carry the mine themselves
    mine_f = client.scatter({f"{MINE_KEY_PREFIX}{token}": mine}, broadcast=True)[f"{MINE_KEY_PREFIX}{token}"]
    futures = [client.submit(run_sample, mine_f, s, setup, key=f"mineflood-scenario-{token}-{s.index}")
               for s in samples]
    by_key = {f.key: s for f, s in zip(futures, samples)}
    try:
        for fut in as_completed(futures, loop=client.loop):
            try:
                r = fut.result()
            except Exception as e:
                e.sample = by_key[fut.key]
                raise
            fut.release()
            yield r
    finally:
        client.cancel([f for f in futures if not f.done()])
        client.cancel(mine_f)


def connect(address: str, timeout: float = 10.0):
    """A Client of the Dask scheduler at ``address``; MineError (bad input, exit 2) when none
    answers within ``timeout`` s."""
    from distributed import Client

    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as e:
        raise MineError(f"--scheduler {address}: no Dask scheduler answered within {timeout:g} s ({e}); start one "
                        f"with 'dask scheduler' and workers with 'dask worker {address}', or leave --scheduler "
                        f"out to run on a local cluster") from None


@contextlib.contextmanager
def local_client(n_workers: int | None = None):
    """A LocalCluster on this machine -- worker processes (one per core by default), one
    thread each (the solver is serial), listening on the loopback interface only, no
    dashboard -- and a Client of it; both closed on exit."""
    import logging

    from distributed import Client, LocalCluster

    n = int(n_workers or os.cpu_count() or 1)
    # No dashboard; the scheduler's small HTTP server (health, metrics) still starts, so it is
    # put on a free loopback port rather than 8787, which another cluster may hold (a warning).
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                      silence_logs=logging.ERROR) as cluster:
        with Client(cluster, set_as_default=False) as client:
            yield client


__all__ = ["Distribution", "parse_distribution", "nodes_within", "EnsembleSpec", "Sample", "sample_scenarios",
           "RunSetup", "SampleResult", "build_model", "ScenarioFailed", "run_sample", "quantiles_with_never", "EnsembleResult",
           "Accumulator", "run_serial", "warm_up_solver", "WarmUpPlugin", "worker_jit_report", "run_on_client",
           "connect", "local_client", "QUANTILES"]
