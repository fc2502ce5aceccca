"""Closure coupling: an SPH patch run to a quasi-steady state, turned into junction
coefficients the network uses for the rest of the forecast.

For the inflow ``q`` reaching a node and the water levels beyond its stubs, a patch
(``coupling.detail`` geometry, level outlets holding the network's downstream depths)
runs from dry with a constant inflow until it is quasi-steady.  What it measured is a
``ClosureEntry``: the share of the outflow each outflow roadway takes, the water the
junction holds, the depths at the node and at the inflow stub.  Entries are cached on
disk, keyed by the piece's geometry, the SPH settings and the conditions (inflow to two
significant digits, downstream depths to 5 cm), and reused by later runs -- an
ensemble measures a junction once.

A ``JunctionTable`` holds a node's entries and answers for an inflow within the
measured range (linear between entries, held within 30 % beyond the end ones); outside
it, or when the downstream depths have moved, it says so and the caller measures again
or, out of budget, uses the nearest entry and warns.

The node then behaves as a delay and a reservoir with those coefficients
(``Surrogate``): the water that reaches the inflow interface is taken in, crosses in the
transit time the patch measured (when its outflow began to answer its inflow,
``transit_time``) and leaves, split by the measured shares, into the outflow interface
nodes, with the rest of the residence time the patch measured (its storage over its
inflow) as the reservoir's, so a front crosses the junction in the time it took in SPH
and the junction holds the water it held there.  Every transfer is counted on both
sides, like online.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time as _time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import detail

#: quasi-steady: over two consecutive windows of this length (s) ...
WINDOW_S = 5.0
#: ... the outflow is within this fraction of the inflow ...
STEADY_OUTFLOW = 0.05
#: ... and no outflow share moved by more than this
STEADY_SHARE = 0.02
#: a measurement runs at least / at most this long (s, simulated)
MIN_RUN_S = 10.0
MAX_RUN_S = 90.0
#: a measurement whose last two windows passed less than this fraction of its inflow out of
#: the patch saw no split (from dry, the water was still filling it): it is not used. In the
#: demo's auto run, re-measurements cut to 10 s by the budget passed nothing and their
#: split had fallen back to equal shares
USABLE_OUTFLOW = 0.5
#: an entry holds for inflows within this fraction beyond the measured range ...
Q_RANGE = 0.3
#: ... and while each downstream depth stays within this (m) + Q_RANGE of the measured one
DEPTH_SLACK_M = 0.1
#: the inflow is smoothed over this time (s) before the table is read
SMOOTH_S = 5.0
#: s: a measured patch's outflow counts as answering its inflow once it has passed on this
#: many seconds' worth of it; the table's transit delay puts its front there
#: (``transit_time``): a second of inflow is 64 particles at 1 m^3/s and dx 0.25 m, past
#: the first few that run ahead of the front. The hybrid study's pieces measured from dry
#: at 1 m^3/s, dx 0.25 m: 10.1 / 9.9 / 2.8 s (tee, fork, inrush heading), 10.3 / 10.0 / 3.3 s
#: at 0.5 s and 9.9 / 9.7 / 2.1 s at 2 s
TRANSIT_ONSET_S = 1.0
#: m: an outflow roadway is fully open to the junction while its water stands no higher
#: than the junction's surface, and closes linearly as that water rises this much above
#: it (a roadway backed up to the junction, such as a dead-end heading that has filled,
#: takes no more of the junction's water)
BACKED_UP_RAMP_M = 0.05


def default_cache_dir() -> Path:
    env = os.environ.get("MINEFLOOD_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "mineflood"
    return base / "closure"


@dataclass
class ClosureEntry:
    q_in: float                      # m^3/s entering the junction
    shares: dict                     # outflow roadway -> share of the outflow
    stored_m3: float                 # water the patch holds at the quasi-steady state
    node_depth_m: float
    inflow_depth_m: float            # at the inflow stub's probe
    downstream_depth_m: dict         # outflow roadway -> depth held beyond its outlet
    steady: bool
    sim_time_s: float
    wall_s: float
    dx_m: float
    scheme: str
    key: str = ""
    outflow_fraction: float = 1.0    # outflow over the last two windows / inflow
    #: s, the delay before the junction's outflow begins to answer its inflow (``transit_time``):
    #: the front's crossing; the rest of the residence time, stored_m3 / q_in, is storage
    transit_s: float = 0.0
    cached: bool = False

    @property
    def usable(self) -> bool:
        """Whether the patch passed enough of its inflow for its shares to be a split."""
        return self.outflow_fraction >= USABLE_OUTFLOW

    def covers(self, q: float, downstream: dict) -> bool:
        for r, d in downstream.items():
            d = d[0] if isinstance(d, (tuple, list)) else d
            d0 = self.downstream_depth_m.get(r, 0.0)
            if abs(d - d0) > DEPTH_SLACK_M + Q_RANGE * d0:
                return False
        return True


#: bumped whenever what a patch measures changes for the same geometry and settings (its
#: physics, time step or particle sampling), so that a cache never hands back a
#: measurement of older code: 2 = the stable scheme at cfl 0.4 with roadway-aligned walls;
#: 3 = entries carry their outflow fraction; 4 = rock walls with the roadways' Manning n;
#: 5 = the rock walls' film terms (Manning's stress under streams a particle deep) and
#: walls that take no tension; 6 = the rock walls' stress independent of how high above
#: the wall the water rides (per-pair covered wall, sph.walls.wall_cover); 7 = entries carry
#: their transit time
MEASUREMENT_VERSION = 7


def piece_key(piece, dx: float, scheme: str) -> dict:
    """What a measurement depends on, apart from the conditions."""
    return {"stubs": [{"roadway": s.roadway, "role": s.role, "direction": [round(c, 6) for c in s.direction],
                       "slope": round(s.slope, 6), "length": round(s.length, 4), "floor_offset": round(s.floor_offset, 4),
                       "width": s.width, "wall_height": s.wall_height, "arched": s.arched,
                       "manning_n": s.manning_n} for s in piece.stubs],
            "inflow_at": piece.inflow_at, "dx": dx, "scheme": scheme, "version": MEASUREMENT_VERSION}


def entry_key(piece, dx, scheme, q, downstream) -> str:
    cond = {"q": float(f"{q:.2g}"), "down": {r: [round(d / 0.05) * 0.05, round(u / 0.05) * 0.05]
                                             for r, (d, u) in sorted(downstream.items())}}
    text = json.dumps({"piece": piece_key(piece, dx, scheme), "cond": cond}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class ClosureCache:
    """Entries as JSON files, one per key (written atomically)."""

    def __init__(self, folder: Path | None):
        self.folder = Path(folder) if folder is not None else None
        self.error: str | None = None   # why an entry could not be written (then none are)

    def get(self, key: str) -> ClosureEntry | None:
        if self.folder is None:
            return None
        f = self.folder / f"{key}.json"
        if not f.exists():
            return None
        try:
            d = json.loads(f.read_text())
            return ClosureEntry(**{**d, "cached": True})
        except (ValueError, TypeError):
            return None          # a damaged or foreign file: measure again

    def put(self, e: ClosureEntry) -> None:
        """Keep ``e``. A folder that takes no file (full, read-only) must not cost the run
        the measurement it has just paid for: the entry is still used, ``error`` says why
        it was not kept, and no more writes are tried."""
        if self.folder is None or self.error is not None:
            return
        tmp = self.folder / f".{e.key}.{os.getpid()}.tmp"
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps({k: v for k, v in asdict(e).items() if k != "cached"}, indent=1))
            os.replace(tmp, self.folder / f"{e.key}.json")
        except OSError as err:
            self.error = f"{self.folder}: {err.strerror or err}"
            try:
                tmp.unlink()
            except OSError:
                pass


def check_cache_dir(folder: Path) -> str | None:
    """Why closure entries could not be kept in ``folder`` (None: they can): it is made
    if missing and a file is created in it and removed."""
    probe = Path(folder) / f".probe.{os.getpid()}"
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        return f"{folder}: {err.strerror or err}"
    return None


def measure(piece, q: float, downstream: dict, *, dx: float, scheme: str = "stable", backend: str = "cpu",
            cache: ClosureCache | None = None, wall_limit_s: float | None = None) -> ClosureEntry:
    """Run ``piece`` from dry at a constant inflow ``q`` (m^3/s) with the water beyond
    each outflow stub held at ``downstream`` (roadway -> (depth m, speed m/s away from
    the node)) until it is quasi-steady -- or, when the next window would end past
    ``wall_limit_s`` wall seconds (judged by the last window's cost), after at least two
    windows (``steady`` False: the caller warns)."""
    from mines.pieces import Piece
    from sph import schemes

    key = entry_key(piece, dx, scheme, q, downstream)
    if cache is not None:
        hit = cache.get(key)
        if hit is not None:
            return hit
    pc = Piece(**{**piece.__dict__, "inflow_m3s": float(f"{q:.2g}")})
    sch = schemes.get(scheme)
    lay = detail.layout(pc, dx, sch, outlets="level")
    lay.start_fluid = np.zeros((0, 3))
    sim = detail.build_simulation(lay, sch, backend)
    outlets = {a.name: a for a in lay.absorbers if hasattr(a, "set_downstream")}
    for r, (d, u) in downstream.items():
        outlets[r].set_downstream(d, u)
    means = detail.ProbeMeans(detail.probe_sections(lay, sch.rc_over_dx * dx))
    names = [s.roadway for s in pc.outflow_stubs]
    w0 = _time.perf_counter()
    t, prev, hist = 0.0, None, []
    steady = False
    q_real = lay.emitter.discharge
    while t < MAX_RUN_S - 1e-9:
        t = min(t + WINDOW_S, MAX_RUN_S)
        before = {r: outlets[r].mass_total for r in names}
        w_window = _time.perf_counter()
        sim.run(t, observers=[means])
        w_window = _time.perf_counter() - w_window
        out = np.array([(outlets[r].mass_total - before[r]) / detail.RHO0 / WINDOW_S for r in names])
        vals = means.take()
        hist.append(out)
        if t >= MIN_RUN_S and prev is not None:
            tot = out.sum()
            share = out / tot if tot > 0 else out
            pshare = prev / prev.sum() if prev.sum() > 0 else prev
            if abs(tot / q_real - 1.0) < STEADY_OUTFLOW and np.max(np.abs(share - pshare)) < STEADY_SHARE:
                steady = True
        prev = out
        # stopping before a window that would overrun keeps a shared budget (hybrid.Patch)
        # from being overspent by up to a window per measurement (8 % on the demo's auto run)
        if steady or (wall_limit_s is not None and len(hist) > 1 and
                      _time.perf_counter() - w0 + w_window > wall_limit_s):
            break
    last = hist[-1] + (hist[-2] if len(hist) > 1 else 0.0)
    shares = last / last.sum() if last.sum() > 0 else np.full(len(names), 1.0 / max(len(names), 1))
    outflow_fraction = float(last.sum() / min(len(hist), 2) / q_real)
    fl = sim.fluid()
    k_in = [s.roadway for s in pc.stubs].index(pc.inflow_stub.roadway) if pc.inflow_stub is not None else None
    node_depth, _ = detail.node_water(pc, fl)
    stored = float(fl["m"].sum() / detail.RHO0)
    transit = transit_time([outlets[r].records for r in names], q_real, stored / q_real) if steady else 0.0
    e = ClosureEntry(q_in=q_real, shares={r: float(x) for r, x in zip(names, shares)},
                     stored_m3=stored, node_depth_m=node_depth, transit_s=transit,
                     inflow_depth_m=float(vals[2 * k_in]) if k_in is not None else node_depth,
                     downstream_depth_m={r: d for r, (d, _) in downstream.items()}, steady=steady, sim_time_s=sim.t,
                     wall_s=_time.perf_counter() - w0, dx_m=dx, scheme=scheme, key=key,
                     outflow_fraction=outflow_fraction)
    if cache is not None and e.usable:
        cache.put(e)
    return e


def transit_time(outflow_records, q_m3s: float, residence_s: float) -> float:
    """The delay (s) before a junction's outflow answers its inflow, from a measurement run
    from dry at a constant inflow ``q_m3s``: ``outflow_records`` are the outlets'
    ``Absorber.records`` (per interval: start s, end s, mass kg, ...), ``residence_s``
    the mean time water spends in the patch at the steady state (its storage over q).

    The table's junction is a pure delay L followed by a linear reservoir of time constant
    residence - L: mass fixes their sum (a patch filled from dry holds the integral of
    inflow less outflow, q times the mean residence time), and L is the delay with which
    the model's outflow has passed on ``TRANSIT_ONSET_S`` seconds' worth of the inflow when
    the measured one had: the front leaves the junction when it left the patch. A plug
    flow gives L = residence, a well-mixed pool L = 0, and a delay before a pool that
    delay. An outflow that never passed that much on gives 0."""
    if not (q_m3s > 0.0 and residence_s > 0.0) or not any(len(r) for r in outflow_records):
        return 0.0
    t_end = max(r[-1][1] for r in outflow_records if len(r))
    grid = np.linspace(0.0, t_end, max(int(round(t_end / 0.01)), 1) + 1)
    total = np.zeros_like(grid)
    for recs in outflow_records:
        if not len(recs):
            continue
        ends = np.array([0.0] + [r[1] for r in recs])
        cum = np.concatenate(([0.0], np.cumsum([r[2] for r in recs]))) / detail.RHO0
        total += np.interp(grid, ends, cum)
    onset = TRANSIT_ONSET_S * q_m3s
    k = int(np.searchsorted(total, onset))       # the cumulative outflow never falls
    if k >= len(grid):
        return 0.0
    t_c = float(grid[k]) if k == 0 or total[k] == total[k - 1] else \
        float(np.interp(onset, total[k - 1:k + 1], grid[k - 1:k + 1]))

    def passed_on(lag):
        """m^3 the model has passed on by t_c."""
        tau, x = residence_s - lag, t_c - lag
        if x <= 0.0:
            return 0.0
        return q_m3s * (x if tau <= 0.0 else x - tau * -math.expm1(-x / tau))

    lo, hi = 0.0, min(t_c, residence_s)
    if passed_on(lo) <= onset:
        return 0.0              # faster than any pool filled from the start: no delay
    if passed_on(hi) >= onset:
        return hi
    for _ in range(60):          # passed_on falls with the delay: bisection to ~1e-15 s
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passed_on(mid) > onset else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass
class JunctionTable:
    entries: list = field(default_factory=list)

    def add(self, e: ClosureEntry):
        self.entries.append(e)
        self.entries.sort(key=lambda x: x.q_in)

    def covers(self, q: float, downstream: dict) -> bool:
        ok = [e for e in self.entries if e.covers(q, downstream)]
        if not ok:
            return False
        return (1 - Q_RANGE) * ok[0].q_in <= q <= (1 + Q_RANGE) * ok[-1].q_in

    def lookup(self, q: float, downstream: dict | None = None):
        """(shares, stored m^3, node depth m, inflow depth m) at inflow ``q``: linear between
        the entries around it, the end entry's shares beyond them, storage and depths
        scaled as q^(2/3) (critical flow) towards zero."""
        es = [e for e in self.entries if downstream is None or e.covers(q, downstream)] or self.entries
        qs = np.array([e.q_in for e in es])
        if len(es) == 1 or q <= qs[0] or q >= qs[-1]:
            e = es[0] if q <= qs[0] else es[-1]
            f = (max(q, 0.0) / e.q_in) ** (2.0 / 3.0)
            return dict(e.shares), e.stored_m3 * f, e.node_depth_m * f, e.inflow_depth_m * f
        k = int(np.searchsorted(qs, q)) - 1
        a, b = es[k], es[k + 1]
        w = (q - a.q_in) / (b.q_in - a.q_in)
        lerp = lambda x, y: (1 - w) * x + w * y
        sh = {r: lerp(a.shares[r], b.shares[r]) for r in a.shares}
        return sh, lerp(a.stored_m3, b.stored_m3), lerp(a.node_depth_m, b.node_depth_m), \
            lerp(a.inflow_depth_m, b.inflow_depth_m)

    def transit(self, q: float, downstream: dict | None = None) -> float:
        """The junction's transit delay (s) at inflow ``q``: linear between the entries
        around it, the end entry's beyond them."""
        es = [e for e in self.entries if downstream is None or e.covers(q, downstream)] or self.entries
        qs = np.array([e.q_in for e in es])
        return float(np.interp(q, qs, [e.transit_s for e in es]))


def outflow_openings(junction_level_m: float, downstream: dict, ramp_m: float = BACKED_UP_RAMP_M) -> dict:
    """How far each outflow roadway is open to the junction's water, 0 to 1.
    ``downstream``: roadway -> (depth m, water level m) beyond its stub. A roadway with
    less than ``ramp_m`` of water is open (nothing is backed up; a rising roadway's dry
    floor may stand above the junction's surface, and the measured split already says
    how much climbs it); otherwise it is open while its level is at or below
    ``junction_level_m`` and closes as the level rises ``ramp_m`` above it: the table's
    split holds for water that can leave, not for a roadway that is full."""
    out = {}
    for r, (depth, level) in downstream.items():
        out[r] = 1.0 if depth < ramp_m else min(max((junction_level_m + ramp_m - level) / ramp_m, 0.0), 1.0)
    return out


def open_shares(shares: dict, openings: dict) -> dict | None:
    """The measured ``shares`` scaled by ``openings`` and renormalised: the open roadways
    share what a closed one would have taken. None when no open roadway has a share
    (the junction's water has nowhere the table knows to go)."""
    scaled = {r: x * openings.get(r, 1.0) for r, x in shares.items()}
    total = math.fsum(scaled.values())
    return {r: x / total for r, x in scaled.items()} if total > 0.0 else None


class Surrogate:
    """A node run by its junction table: water that reaches it crosses in the measured
    transit time (``JunctionTable.transit``), then a reservoir lets it out, split by the
    measured shares, at the rate that holds the measured storage for the current inflow.

    ``stored_m3`` is all the water the junction holds, in transit and in its reservoir.
    Given at the start, the part a steady inflow ``q_smooth`` keeps in transit (q times
    the transit time) is taken to have arrived at that rate over the transit time, the
    rest to be in the reservoir: a patch that becomes a table holding its measured water
    is then at the table's steady state."""

    def __init__(self, table: JunctionTable, stored_m3: float = 0.0, q_smooth: float = 0.0):
        self.table = table
        self.q_smooth = float(q_smooth)
        #: water in transit, in order of arrival: [age of its oldest water s, the span it
        #: arrived over s, m^3, m^3 of it that has crossed]; it crosses as it ages past the
        #: transit time, evenly over its span, so a steady inflow keeps exactly q times the
        #: transit time in transit whatever the step
        self.transit: list = []
        lag = table.transit(self.q_smooth) if table.entries else 0.0
        moving = min(max(float(stored_m3), 0.0), self.q_smooth * lag)
        if moving > 0.0:
            self.transit.append([lag, lag, moving, 0.0])
        self.reservoir_m3 = float(stored_m3) - moving

    @property
    def stored_m3(self) -> float:
        return self.reservoir_m3 + math.fsum(v - moved for _, _, v, moved in self.transit)

    @stored_m3.setter
    def stored_m3(self, m3: float) -> None:
        # all of it handed over at once (the network takes the node): nothing left in transit
        self.transit = []
        self.reservoir_m3 = float(m3)

    def step(self, inflow_m3: float, dt: float, downstream: dict | None = None,
             openings: dict | None = None) -> dict:
        """Take ``inflow_m3`` over ``dt``; returns the volume (m^3) released into each
        outflow roadway over the same interval. ``openings`` (``outflow_openings``)
        scale the measured shares, and the open roadways share what a closed one would
        have taken; with every roadway closed the junction holds its water."""
        a = dt / (SMOOTH_S + dt)
        self.q_smooth += a * (inflow_m3 / dt - self.q_smooth)
        shares, keep, _, _ = self.table.lookup(self.q_smooth, downstream)
        lag = self.table.transit(self.q_smooth, downstream)
        for parcel in self.transit:
            parcel[0] += dt
        if inflow_m3 != 0.0:
            self.transit.append([dt, dt, inflow_m3, 0.0])     # it arrived over the step
        for parcel in self.transit:
            age, span, m3, moved = parcel
            crossed = m3 * min(max((age - lag) / span, 0.0), 1.0)
            if crossed > moved:
                self.reservoir_m3 += crossed - moved
                parcel[3] = crossed
        while self.transit and self.transit[0][3] >= self.transit[0][2]:
            self.transit.pop(0)
        if openings is not None:
            opened = open_shares(shares, openings)
            if opened is None:
                return {r: 0.0 for r in shares}
            shares = opened
        # a reservoir whose residence time, with the transit, is the measured one, V(q)/q:
        # at the measured state it holds V and passes q on; a front arriving (q still
        # small) is held back as long as the water takes to cross the junction, up to 3x
        # the residence time of the smallest measured inflow (water left when the inflow
        # stops drains). Without the transit a reservoir answers at once: the study's
        # closure tee let its first water out 6 s before full-3D's front came (docs/hybrid.md)
        e0 = self.table.entries[0]
        t_max = 3.0 * e0.stored_m3 / e0.q_in if e0.q_in > 0 else 0.0
        t_res = min(keep / self.q_smooth, t_max) if self.q_smooth > 0 else t_max
        tau = max(t_res - lag, 0.0)
        # implicit in the storage (the release is the storage left after the step over the
        # time constant), so that at the measured state the junction holds V between steps.
        # Released from the storage before the step, it held V less a step's inflow there:
        # a patch that became a table (holding V) then let that step's inflow go on top of
        # its inflow over its residence time (the hybrid study's tee: 0.5 m^3 at 1 m^3/s,
        # its outflow 4.7 % over its inflow 4 s after the switch, 1.7 % over 10-20 s after)
        release = self.reservoir_m3 * dt / (tau + dt) if tau > 0 else self.reservoir_m3
        release = max(release, 0.0)
        names = list(shares)
        out = {r: shares[r] * release for r in names}
        # the shares sum to one up to rounding: the last roadway takes the remainder, so
        # exactly `release` leaves
        if names:
            out[names[-1]] = release - math.fsum(out[r] for r in names[:-1])
        self.reservoir_m3 -= math.fsum(out.values())
        return out


def design_downstream(mine, piece, q: float) -> dict:
    """The water expected beyond each outflow stub when ``q`` flows through the junction:
    an equal share at the roadway's Manning normal depth (critical depth on a level or
    adverse floor), as (depth m, speed m/s) per roadway -- the first measurement's
    conditions, before the network has any water there."""
    from floodnet.geometry import face_area_radius, normal_depth
    from floodnet.geometry import critical_depth

    outs = piece.outflow_stubs
    roads = {r.id: r for r in mine.roadways}
    res = {}
    for st in outs:
        r = roads[st.roadway]
        code, w, h, top = r.section.params
        qr = q / len(outs)
        y = normal_depth(code, w, h, top, r.manning_n, -st.slope, qr)
        if y is None:
            y = float(critical_depth(code, w, h, top, qr))
        a = face_area_radius(code, w, h, top, y)[0]
        res[st.roadway] = (float(y), qr / a if a > 0 else 0.0)
    return res
