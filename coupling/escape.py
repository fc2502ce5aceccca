"""Escape routes over a flood forecast: the route to a safe place and the latest departure.

The forecast gives, at report times t_0 < ... < t_K, the water depth at every node, and
per roadway the mid-length velocity and (when the file has it) the depth of its deepest
cell. Between report times every series is taken as **linear in time** (the forecast's
own interpolation); after the last report the last state is held (a walk that ends
after the forecast is flagged ``beyond_horizon``).

The rule (thresholds default to the file's: D = 0.5 m, H = 0.6 m2/s)
------------------------------------------------------------------------
* A node is **passable** at t when its depth h(t) < D and h(t)·u(t) < H, u the speed of
  its fastest roadway (the largest |v_e| over the roadways that meet there, at each report:
  a walker crossing a junction wades through the stream that passes it, as the model's own
  hazard says). Where the walk's thresholds are the forecast's, a node is also impassable
  from the model's own first impassable time (found at every time step) to the next report:
  the reports' linear interpolation alone crosses a threshold up to a report interval late.
* A roadway e = (a, b) is **passable** at t when both end nodes are, the depth of its
  deepest water h_e(t) < D, and h_e(t)·|v_e(t)| < H (the depth-velocity hazard, judged with
  the roadway's deepest depth and its velocity; a forecast without roadway depths uses
  h_a·|v_e| and h_b·|v_e| instead). **Shafts** (|dz| / L >= 0.7, floodnet's SHAFT_SLOPE)
  are never walked; the nodes that shafts join to a shaft top are **shaft stations**, safe
  places where the cage takes people out.
* A **safe place** (kind outlet, shaft_top or refuge, a shaft station, or the nodes given
  as targets) is safe from the start of its last passable interval, if that lasts to the
  end of the forecast; one that the forecast leaves impassable at its end is not counted
  (a refuge that floods is no refuge), and the answer says so.
* A walker who enters roadway e at time s leaves it at s + L_e / walk_speed, and needs e
  passable throughout [s, s + L_e / walk_speed]. Roadway passability is judged at its ends
  (and its deepest cell) over the whole traversal interval: conservative, the walker must
  not be overtaken by water anywhere on the roadway while in it -- including at the end
  they came from. Every node on the way is therefore passable while the walker is there.
* **Waiting** at a node is allowed, for as long as the node stays passable (a walker can
  stop at a dry junction while a roadway ahead is flooded and later drains) -- at the
  start node too. (Forbidding it would not make the answer safer: walking a loop would
  emulate waiting anyway.)
* **Departure** at t means the walker sets off from the start node at t; the route may
  begin with a wait there. The feasible departures are therefore the times at which
  being at the start still leads to safety; they split into separate windows only where
  the start itself becomes impassable and later passable again. For the fastest route
  the answer also gives its *direct* deadline: the latest departure that walks that
  route straight through, without stopping. Arriving at a safe node (kind outlet,
  shaft_top or refuge, or the nodes given as targets) ends the walk.
* Interval ends count as passable (closed intervals): the deadline is the supremum of the
  departures that get through; leaving exactly at it, the walker meets a threshold at
  the moment they pass. Times closer than TOL = 1e-6 s are the same time.

The algorithm (exact for the piecewise-linear forecast)
---------------------------------------------------------
1. For every node and roadway, the set of times it is passable is a finite union of
   intervals. Each condition is linear (depth - D) or, between two report times, a
   product of two linear functions (h·v = ±H, a quadratic); all are continuous, so their
   truth changes only at their crossings, found in closed form. One pass over the series,
   in slabs of report times (a large file is never held whole), collects the crossings;
   the sets follow from the truth at t_0 and the sorted crossings. (``_Net._stream``;
   ``_passable_set`` is the per-column reference form.)
2. A roadway can be *entered* at s when [s, s + tau] is inside one passable interval:
   the passable set with every interval's end pulled in by tau = L / walk_speed.
3. The set G(n) of times at which a walker standing at node n can still reach a safe
   node is computed exactly by backward propagation on interval sets:
   G(safe) = [its safe time, inf); G(a) = Wait_a( U_e  Enter_e ∩ (G(b) - tau_e) ), where Wait_a
   extends each interval back to the start of the node's passable interval holding it.
   A worklist, latest times first, passes on only what is new at a node until no set
   grows (sets only grow; their ends are crossing times shifted by sums of walk times).
4. The feasible departures are F = G(start): a union of windows (a start that floods and
   drains again reopens, so feasibility is not monotone in the departure time and
   bisection would be wrong). The **latest departure** is the end of the window that
   holds ``now``; later windows are reported as reopenings. The direct deadline of a
   route is exact too: the intersection over its legs of Enter_e shifted back by the
   walking time before that leg.
5. The route for a departure time is an earliest-arrival time-dependent Dijkstra over
   states (node, interval of G(node)). Node by node the network is not FIFO -- arriving
   early at a node that floods before the way on opens is worse than arriving later --
   but within one interval of G(n) the node stays passable, so the walker can wait and
   arriving earlier is never worse: FIFO per state, and the search is exact. Every
   state lies in G, so it never walks into a trap. At the deadline one leg has no slack
   (its slack plus the waits before it is smallest): that roadway and the condition that
   fails on it just after (e.g. "depth at node X reaches 0.5 m") is the hazard that
   closes the route.

Use from Python: ``latest_departure(Forecast.from_netcdf("out.nc"), "N12")`` or build a
:class:`Forecast` with :meth:`Forecast.from_arrays`.
"""
from __future__ import annotations

import heapq
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from mines.model import SAFE_KINDS

from .writers._common import has_clock

INF = math.inf
TOL = 1e-6   # s: times closer than this are the same time (crossing times carry ~1e-10 s round-off)


# ======================================================================================
# Interval sets: sorted lists of disjoint closed intervals (lo, hi), hi may be inf.
# ======================================================================================
def _merge(iv: list[tuple[float, float]]) -> list[tuple[float, float]]:
    iv = sorted((lo, hi) for lo, hi in iv if hi >= lo - TOL)
    out: list[tuple[float, float]] = []
    for lo, hi in iv:
        if out and lo <= out[-1][1] + TOL:
            if hi > out[-1][1]:
                out[-1] = (out[-1][0], hi)
        else:
            out.append((lo, max(lo, hi)))
    return out


def _intersect(a: list, b: list) -> list:
    out = []
    i = j = 0
    while i < len(a) and j < len(b):
        lo = max(a[i][0], b[j][0])
        hi = min(a[i][1], b[j][1])
        if hi >= lo - TOL:
            out.append((lo, max(lo, hi)))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def _shift(a: list, d: float) -> list:
    return [(lo + d, hi + d) for lo, hi in a]


def _shrink_end(a: list, tau: float) -> list:
    """Times s with [s, s + tau] inside one interval of ``a``."""
    return [(lo, hi - tau) for lo, hi in a if hi - tau >= lo - TOL]


def _subset(a: list, b: list) -> bool:
    """Is every interval of ``a`` inside ``b`` (within TOL)?"""
    j = 0
    for lo, hi in a:
        while j < len(b) and b[j][1] < lo - TOL:
            j += 1
        if j == len(b) or b[j][0] > lo + TOL or b[j][1] < hi - TOL:
            return False
    return True


def _find(a: list, t: float) -> int:
    """Index of the interval of ``a`` holding t (within TOL), or -1."""
    for k, (lo, hi) in enumerate(a):
        if lo - TOL <= t <= hi + TOL:
            return k
        if lo > t + TOL:
            break
    return -1


def _wait_closure(s: list, node_ok: list) -> list:
    """Times t from which one can wait at the node (passable all along) until a time in ``s``."""
    out = []
    for lo, hi in s:
        k = _find(node_ok, lo)
        out.append((node_ok[k][0] if k >= 0 else lo, hi))
    return _merge(out)


# ======================================================================================
# Passable sets, exact for piecewise-linear series
# ======================================================================================
# A condition holds where value(t) < 0; "lin": value = a(t) - limit; "prod": value =
# |a(t)·b(t)| - limit, with a and b linear between report times (and held after the last).
# Each is continuous in t, so its truth changes only at its crossings: the set where all
# conditions hold is read off the sorted crossing times.


@dataclass
class _Cond:
    """One condition on one series (the per-column reference form, also used to explain)."""

    label: str
    kind: str
    a: np.ndarray
    limit: float
    b: np.ndarray | None = None


def _prod_roots_flat(h0, h1, v0, v1, dt, limit):
    """Roots s in (0, dt) of (h0 + (h1-h0) s/dt)(v0 + (v1-v0) s/dt) = +-limit, per element.

    Returns (element index, s) arrays; a double (tangent) root comes out twice, so that it
    toggles a condition twice, i.e. not at all."""
    a = (h1 - h0) / dt
    b = (v1 - v0) / dt
    qa = a * b
    qb = a * v0 + b * h0
    idx_out, s_out = [], []
    for c in (limit, -limit):
        qc = h0 * v0 - c
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            disc = qb * qb - 4.0 * qa * qc
            ok = disc >= 0
            sq = np.sqrt(np.where(ok, disc, 0.0))
            q = -0.5 * (qb + np.where(qb >= 0, sq, -sq))     # stable form: no cancellation
            quad = ok & (qa != 0)
            s1 = np.where(quad, q / qa, np.nan)
            s2 = np.where(quad & (q != 0), qc / q, np.where(quad, 0.0, np.nan))
            lin = np.where((qa == 0) & (qb != 0), -qc / qb, np.nan)
        for cand in (s1, s2, lin):
            m = np.isfinite(cand) & (cand > 0) & (cand < dt)
            if m.any():
                i = np.flatnonzero(m)
                idx_out.append(i)
                s_out.append(cand[i])
    if not idx_out:
        return np.empty(0, np.int64), np.empty(0)
    return np.concatenate(idx_out), np.concatenate(s_out)


def _state(kind, a, limit, b=None):
    """Truth of a condition at the report times (rows)."""
    if kind == "lin":
        return a - limit < 0
    return np.abs(a * b) - limit < 0


def _cond_events(t, kind, a, limit, b=None):
    """Toggle events (column, time) of one condition over the rows of a slab.

    ``t`` (R,) report times of the slab rows, ``a``/``b`` (R, C). An event is a time where
    the condition's truth flips. For "prod", flips at the report times themselves (a
    value exactly at the limit there, or a root lost to round-off at an interval end)
    are added where the interior roots' parity does not explain the change."""
    R = len(t)
    if R < 2:
        return np.empty(0, np.int64), np.empty(0)
    S = _state(kind, a, limit, b)
    dt = np.diff(t)
    if kind == "lin":
        g0, g1 = a[:-1] - limit, a[1:] - limit
        k, c = np.nonzero(S[:-1] != S[1:])
        f = g0[k, c] / (g0[k, c] - g1[k, c])
        return c, t[k] + dt[k] * f
    # "prod": only intervals whose endpoint bound max|a|·max|b| reaches the limit can cross.
    amax = np.maximum(np.abs(a[:-1]), np.abs(a[1:]))
    bmax = np.maximum(np.abs(b[:-1]), np.abs(b[1:]))
    k, c = np.nonzero(amax * bmax >= limit)
    cols, times = [np.empty(0, np.int64)], [np.empty(0)]
    parity = np.zeros(S[:-1].shape, dtype=bool)
    if k.size:
        idx, s = _prod_roots_flat(a[k, c], a[k + 1, c], b[k, c], b[k + 1, c], dt[k], limit)
        if idx.size:
            kk, cc = k[idx], c[idx]
            cols.append(cc)
            times.append(t[kk] + s)
            np.logical_xor.at(parity, (kk, cc), True)
    fix_k, fix_c = np.nonzero((S[:-1] ^ parity) != S[1:])
    if fix_k.size:
        cols.append(fix_c)
        times.append(t[fix_k + 1])
    return np.concatenate(cols), np.concatenate(times)


def _sets_from_events(t0, ncols, init, ev_col, ev_time, ev_cond):
    """Per column: None (the conditions hold at all times), or the list of intervals where
    they all hold, from the conditions' truth at t0 (``init``: (n_cond, ncols)) and their
    toggle events."""
    init = np.asarray(init, dtype=bool)
    all_init = init.all(axis=0)
    out: list = [None if all_init[c] else [] for c in range(ncols)]
    if ev_col.size == 0:
        return out
    order = np.lexsort((ev_time, ev_col))
    col, tim, cid = ev_col[order], ev_time[order], ev_cond[order]
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    counts = np.diff(np.r_[starts, col.size])
    gstart = np.repeat(starts, counts)
    state = np.empty((init.shape[0], col.size), dtype=bool)
    for c in range(init.shape[0]):
        m = (cid == c).astype(np.int64)
        cs = np.cumsum(m)
        before = cs[gstart] - m[gstart]
        state[c] = init[c, col] ^ ((cs - before) % 2 == 1)
    ok_after = state.all(axis=0).tolist()
    tim_l = tim.tolist()
    for s, n in zip(starts.tolist(), counts.tolist()):
        c = int(col[s])
        # segments: [t0, e1) with the initial truth, then [e_i, e_i+1) with the truth after e_i
        los = [t0] + tim_l[s:s + n]
        his = tim_l[s:s + n] + [INF]
        oks = [bool(all_init[c])] + ok_after[s:s + n]
        iv = []
        for lo, hi, ok in zip(los, his, oks):
            if not ok or hi <= lo:
                continue
            if iv and lo - iv[-1][1] < TOL:
                iv[-1] = (iv[-1][0], hi)
            else:
                iv.append((lo, hi))
        # Slivers shorter than TOL come from coincident crossings; they are not passable.
        iv = [(lo, hi) for lo, hi in iv if hi - lo >= TOL]
        out[c] = None if iv == [(t0, INF)] else iv
    return out


def _passable_set(t: np.ndarray, conds: list[_Cond]) -> tuple[list, dict]:
    """Reference form for one column: the intervals of [t0, inf) where every condition holds,
    read at the midpoints between all crossings, and for each interval end the labels of
    the conditions that fail just after it. Used to explain a hazard and to test the
    streamed computation."""
    t = np.asarray(t, float)
    if not conds:
        return [(float(t[0]), INF)], {}
    pts = [t[:1]]
    for c in conds:
        col, tim = _cond_events(t, c.kind, c.a[:, None], c.limit, None if c.b is None else c.b[:, None])
        pts.append(tim)
    bp = np.unique(np.concatenate(pts))
    mids = np.append(0.5 * (bp[:-1] + bp[1:]), bp[-1] + 1.0)   # last: the state held after tK
    vals = []
    for c in conds:
        a = np.interp(mids, t, c.a)
        vals.append(a - c.limit if c.kind == "lin" else np.abs(a * np.interp(mids, t, c.b)) - c.limit)
    vals = np.array(vals)
    ok = np.all(vals < 0, axis=0)
    hi_seg = np.append(bp[1:], INF)
    intervals, causes = [], {}
    for k in range(len(ok)):
        if not ok[k]:
            continue
        lo, hi = float(bp[k]), float(hi_seg[k])
        if intervals and lo - intervals[-1][1] < TOL:
            causes.pop(intervals[-1][1], None)
            intervals[-1] = (intervals[-1][0], hi)
        else:
            intervals.append((lo, hi))
        if k + 1 < len(ok) and not ok[k + 1]:
            causes[hi] = [c.label for c, bad in zip(conds, vals[:, k + 1] >= 0) if bad]
    kept = [(lo, hi) for lo, hi in intervals if hi - lo >= TOL]
    return kept, {hi: causes[hi] for _, hi in kept if hi in causes}


# ======================================================================================
# The forecast and where its series come from
# ======================================================================================
_FILE_VARS = {"node_depth": "water_depth", "edge_velocity": "velocity", "edge_depth": "edge_water_depth"}


class _ArrayReader:
    """Series held in memory as dense (K, n) arrays."""

    def __init__(self, arrays: dict):
        self.arrays = arrays

    def has(self, name):
        return self.arrays.get(name) is not None

    def slabs(self, names, rows):
        K = self.arrays[names[0]].shape[0]
        for k0 in range(0, K, rows):
            yield k0, [self.arrays[n][k0:k0 + rows] for n in names]

    def column(self, name, j):
        return np.asarray(self.arrays[name][:, j], dtype=float)

    def close(self):
        pass


class _FileReader:
    """Series read from the forecast file slab by slab (rows of time), in the order the
    file was written, so that a large mine's file is never held whole in memory."""

    def __init__(self, path):
        from .writers.ncread import ForecastFile
        self.ff = ForecastFile(path)

    def has(self, name):
        return self.ff.has(_FILE_VARS[name])

    def slabs(self, names, rows):
        vs = [self.ff._ds[_FILE_VARS[n]] for n in names]
        chunk_t = (vs[0].chunking() or [1])[0] if vs[0].chunking() != "contiguous" else 1
        rows = max(int(chunk_t), (rows // max(int(chunk_t), 1)) * int(chunk_t))   # whole time chunks
        K = vs[0].shape[0]
        for k0 in range(0, K, rows):
            yield k0, [np.ma.filled(v[k0:k0 + rows, :].astype(float), np.nan) for v in vs]

    def column(self, name, j):
        return self.ff.series(_FILE_VARS[name], [j])[:, 0]

    def close(self):
        self.ff.close()


class Forecast:
    """What escape needs from a forecast: times (s since the inrush start), the network, and
    access to the series (node depth, roadway velocity and deepest-cell depth).

    Build with :meth:`from_arrays` (dense in-memory arrays) or :meth:`from_netcdf` (reads
    the file when a question is asked, in slabs of report times).
    """

    def __init__(self, times, node_id, node_kind, edge_nodes, edge_length, *, edge_id=None,
                 impassable_depth: float = 0.5, impassable_depth_velocity: float = 0.6,
                 start_iso: str | None = None, source: str = "<memory>", reader_factory=None,
                 node_z=None, impassable_time=None):
        self.times = np.asarray(times, dtype=float)
        if self.times.ndim != 1 or self.times.size == 0:
            raise ValueError("Forecast.times must be a non-empty 1-D array (s)")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("Forecast.times must increase strictly")
        self.node_id = [str(s) for s in node_id]
        self.node_kind = [str(s) for s in node_kind]
        if len(self.node_kind) != len(self.node_id):
            raise ValueError("Forecast.node_kind needs one kind per node")
        self.edge_nodes = np.asarray(edge_nodes, dtype=np.int64).reshape(-1, 2)
        self.edge_length = np.asarray(edge_length, dtype=float).reshape(-1)
        if self.edge_length.shape != (len(self.edge_nodes),):
            raise ValueError("Forecast.edge_length needs one length per roadway")
        self.edge_id = [str(s) for s in edge_id] if edge_id is not None else [f"e{j}" for j in range(len(self.edge_nodes))]
        self.impassable_depth = float(impassable_depth)
        self.impassable_depth_velocity = float(impassable_depth_velocity)
        self.start_iso = start_iso
        self.source = source
        self._reader_factory = reader_factory
        self._index = {s: i for i, s in enumerate(self.node_id)}
        # node floors (m), for the shafts no one walks; None: every roadway is walkable
        self.node_z = None if node_z is None else np.asarray(node_z, dtype=float).reshape(-1)
        if self.node_z is not None and self.node_z.shape != (len(self.node_id),):
            raise ValueError("Forecast.node_z needs one floor level per node")
        # the model's first impassable time at each node (s, NaN never), found at every time
        # step with the forecast's own thresholds: between two reports it is exact where the
        # reports' linear interpolation comes late
        self.impassable_time = None if impassable_time is None else \
            np.asarray(impassable_time, dtype=float).reshape(-1)
        if self.impassable_time is not None and self.impassable_time.shape != (len(self.node_id),):
            raise ValueError("Forecast.impassable_time needs one time per node")

    @classmethod
    def from_arrays(cls, times, node_id, node_kind, edge_nodes, edge_length, node_depth, edge_velocity,
                    edge_depth=None, **kw) -> "Forecast":
        """From dense arrays: node_depth (K, N) m, edge_velocity (K, E) m/s, edge_depth (K, E) m
        (the roadway's deepest water) or None; ``node_z`` and ``impassable_time`` as keywords."""
        K = len(np.asarray(times))
        N = len(node_id)
        E = len(np.asarray(edge_nodes).reshape(-1, 2))
        arrays = {}
        for name, arr, n in (("node_depth", node_depth, N), ("edge_velocity", edge_velocity, E),
                             ("edge_depth", edge_depth, E)):
            if arr is None:
                continue
            a = np.asarray(arr, dtype=float)
            if a.shape != (K, n):
                raise ValueError(f"{name} has shape {a.shape}, expected ({K}, {n})")
            arrays[name] = a
        return cls(times, node_id, node_kind, edge_nodes, edge_length,
                   reader_factory=lambda: _ArrayReader(arrays), **kw)

    @classmethod
    def from_netcdf(cls, path: str | os.PathLike) -> "Forecast":
        """A forecast file written by :class:`coupling.writers.NetCDFWriter` (series read on demand)."""
        from .writers.ncread import ForecastFile

        with ForecastFile(path) as f:
            # the start as the forecast was given it (with its UTC offset, or the mine's clock),
            # so that escape's clock times are the forecast summary's; the file's CF start is UTC
            start = str(f.attrs.get("inrush_start") or "") or None
            if has_clock(start):
                start += "+00:00"       # the file's CF start is UTC (coupling.writers.cf_time_units)
            try:
                given = json.loads(str(f.attrs.get("scenario") or "{}")).get("start_time")
            except (ValueError, AttributeError):
                given = None
            if given:
                start = str(given)
            return cls(f.times, f.node_id, f.node_kind, f.edge_nodes, f.edge_length, edge_id=f.edge_id,
                       impassable_depth=f.impassable_depth, impassable_depth_velocity=f.impassable_depth_velocity,
                       start_iso=start, source=str(path),
                       reader_factory=lambda: _FileReader(path), node_z=f.node_z,
                       impassable_time=f.impassable_time)

    def shafts(self) -> np.ndarray:
        """Roadways no one walks (bool per roadway): shafts, as steep as floodnet's SHAFT_SLOPE
        (|dz| / L >= 0.7, about 35 degrees) or steeper. Without node floors, none."""
        from floodnet.network import SHAFT_SLOPE
        if self.node_z is None or not len(self.edge_nodes):
            return np.zeros(len(self.edge_nodes), dtype=bool)
        dz = np.abs(self.node_z[self.edge_nodes[:, 1]] - self.node_z[self.edge_nodes[:, 0]])
        return (self.edge_length > 0) & (dz >= SHAFT_SLOPE * self.edge_length)

    def shaft_stations(self) -> list[int]:
        """Nodes where the cage takes people out: the nodes, other than shaft tops, that shafts
        alone join to a node of kind shaft_top."""
        shaft = self.shafts()
        adj: dict[int, list[int]] = {}
        for j in np.nonzero(shaft)[0]:
            a, b = (int(x) for x in self.edge_nodes[j])
            adj.setdefault(a, []).append(b)
            adj.setdefault(b, []).append(a)
        out, seen = set(), set()
        for top in (i for i, k in enumerate(self.node_kind) if k == "shaft_top" and i in adj):
            stack = [top]
            while stack:
                n = stack.pop()
                if n in seen:
                    continue
                seen.add(n)
                if self.node_kind[n] != "shaft_top":
                    out.add(n)
                stack.extend(adj.get(n, []))
        return sorted(out)

    def index(self, node: str) -> int:
        try:
            return self._index[node]
        except KeyError:
            import difflib
            near = difflib.get_close_matches(str(node), self.node_id, n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise KeyError(f"{self.source}: no node {node!r} in this forecast{hint}") from None

    def reader(self):
        if self._reader_factory is None:
            raise ValueError("this Forecast has no series; build it with from_arrays or from_netcdf")
        return self._reader_factory()


# ======================================================================================
# Results
# ======================================================================================
@dataclass
class Leg:
    """One roadway of a route: wait at ``from_node`` from ``arrive`` until ``depart``, then walk."""

    edge: str
    from_node: str
    to_node: str
    arrive: float        # s, when the walker reached from_node
    depart: float        # s, when the walker enters the roadway (>= arrive: waiting)
    exit: float          # s, when the walker reaches to_node
    closes: float        # s, when this roadway's passable interval ends (inf: never)


@dataclass
class EscapeResult:
    """Answer of :func:`latest_departure`. Times in s since the inrush start.

    ``feasible``: some departure at or after ``now`` gets through. ``deadline``: the latest
    departure in the window holding ``now`` (inf: still open when the forecast ends; None:
    no window holds ``now``). ``windows``: every feasible departure interval ending at or
    after ``now``. ``route``/``legs``/``arrival``/``destination``: the earliest-arrival
    route leaving at the deadline (at ``now`` when the deadline is inf; at the next
    window's start when ``now`` is in none). ``hazard``: what closes that route just after
    the deadline, on roadway ``hazard_edge`` at ``hazard_time``. ``reopens``: start of
    the next window. ``now_route``/``now_arrival``: the fastest route leaving at ``now``.
    """

    origin: str
    targets: list[str]
    walk_speed: float
    now: float
    feasible: bool
    deadline: float | None
    windows: list[tuple[float, float]]
    route: list[str]
    legs: list[Leg]
    arrival: float | None
    destination: str | None
    hazard: str | None = None
    hazard_edge: str | None = None
    hazard_time: float | None = None
    reopens: float | None = None
    now_route: list[str] = field(default_factory=list)
    now_arrival: float | None = None
    now_direct_deadline: float | None = None
    beyond_horizon: bool = False
    horizon: float = 0.0
    impassable_depth: float = 0.5
    impassable_depth_velocity: float = 0.6
    start_iso: str | None = None
    message: str = ""
    notes: list[str] = field(default_factory=list)
    last_deadline: float | None = None      # the end of the last window before ``now``
    shaft_stations: list[str] = field(default_factory=list)   # targets where the cage takes people out

    def to_dict(self) -> dict:
        def num(x):
            if x is None:
                return None
            return None if math.isnan(x) else ("inf" if math.isinf(x) else round(float(x), 6))

        return {
            "origin": self.origin, "targets": self.targets, "walk_speed_m_s": self.walk_speed,
            "now_s": num(self.now), "feasible": self.feasible, "deadline_s": num(self.deadline),
            "windows_s": [[num(a), num(b)] for a, b in self.windows],
            "route": self.route, "destination": self.destination, "arrival_s": num(self.arrival),
            "legs": [{"edge": l.edge, "from": l.from_node, "to": l.to_node, "arrive_s": num(l.arrive),
                      "wait_s": num(l.depart - l.arrive), "depart_s": num(l.depart), "exit_s": num(l.exit),
                      "closes_s": num(l.closes)} for l in self.legs],
            "hazard": self.hazard, "hazard_edge": self.hazard_edge, "hazard_time_s": num(self.hazard_time),
            "reopens_s": num(self.reopens), "now_route": self.now_route, "now_arrival_s": num(self.now_arrival),
            "now_direct_deadline_s": num(self.now_direct_deadline),
            "beyond_horizon": self.beyond_horizon, "forecast_end_s": num(self.horizon),
            "impassable_depth_m": self.impassable_depth,
            "impassable_depth_velocity_m2_s": self.impassable_depth_velocity,
            "inrush_start": self.start_iso, "message": self.message, "notes": self.notes,
            "last_deadline_s": num(self.last_deadline), "shaft_stations": self.shaft_stations,
        }


# ======================================================================================
# The solver
# ======================================================================================
SLAB_VALUES = 2_000_000   # values per slab read (rows x columns): bounds the memory of a pass


class _Net:
    """Passable and enterable sets of one forecast, for one walk speed and thresholds."""

    def __init__(self, fc: Forecast, walk_speed: float, depth: float, hazard: float, reader):
        self.fc = fc
        self.D = depth
        self.H = hazard
        self.reader = reader
        self.t0 = float(fc.times[0])
        self.always = [(self.t0, INF)]
        n = len(fc.node_id)
        self.adj: list[list[tuple[int, int]]] = [[] for _ in range(n)]
        for j, (a, b) in enumerate(fc.edge_nodes.tolist()):
            self.adj[a].append((j, b))
            if b != a:
                self.adj[b].append((j, a))
        self.tau = fc.edge_length / walk_speed
        self.shaft = fc.shafts()
        self.has_edge_depth = reader.has("edge_depth")
        a_idx, b_idx = fc.edge_nodes[:, 0], fc.edge_nodes[:, 1]

        def node_speed(v):
            """The fastest roadway at each node (m/s): its depth x that speed is the node's
            hazard, as the model's (which takes its faces' speeds). Linear in time between
            reports the max of the reports' values lies above the max of the roadways'
            interpolated speeds (max is convex), so the hazard is never read low."""
            u = np.zeros((v.shape[0], n))
            av = np.abs(v)
            np.maximum.at(u.T, a_idx, av.T)
            np.maximum.at(u.T, b_idx, av.T)
            return u

        self._node_sets = self._stream(["node_depth", "edge_velocity"], n,
                                       lambda blk: [("lin", blk[0], self.D, None),
                                                    ("prod", blk[0], self.H, node_speed(blk[1]))])
        self._apply_model_impassable(fc)
        if self.has_edge_depth:
            build = lambda blk: [("lin", blk[0], self.D, None), ("prod", blk[0], self.H, blk[1])]  # noqa: E731
            self._edge_conds = self._stream(["edge_depth", "edge_velocity"], len(a_idx), build)
        else:   # no roadway depth: the depth-velocity hazard is judged with the end nodes' depths
            build = lambda blk: [("prod", blk[0][:, a_idx], self.H, blk[1]),  # noqa: E731
                                 ("prod", blk[0][:, b_idx], self.H, blk[1])]
            self._edge_conds = self._stream(["node_depth", "edge_velocity"], len(a_idx), build)
        self._edge: dict[int, list] = {}
        self._enter: dict[int, list] = {}

    def _stream(self, names, ncols, build):
        """Exact passable sets of ``ncols`` columns, from one pass over the series in time slabs."""
        t = self.fc.times
        width = max(ncols, len(self.fc.node_id)) if "node_depth" in names else ncols
        rows = max(2, SLAB_VALUES // max(width, 1))
        cols, times, cids = [], [], []
        init = None
        prev = None
        for k0, blocks in self.reader.slabs(names, rows):
            if prev is not None:       # carry the last row: the report interval across slabs
                blocks = [np.vstack([p, b]) for p, b in zip(prev, blocks)]
                tk = t[k0 - 1:k0 - 1 + blocks[0].shape[0]]
            else:
                tk = t[k0:k0 + blocks[0].shape[0]]
            conds = build(blocks)
            if init is None:
                init = np.array([_state(kind, a[:1], lim, None if b is None else b[:1])[0]
                                 for kind, a, lim, b in conds])
            for ci, (kind, a, lim, b) in enumerate(conds):
                c, tm = _cond_events(tk, kind, a, lim, b)
                if c.size:
                    cols.append(c)
                    times.append(tm)
                    cids.append(np.full(c.size, ci, dtype=np.int64))
            prev = [b[-1:] for b in blocks]
        if init is None:
            return [None] * ncols
        if cols:
            ev = np.concatenate(cols), np.concatenate(times), np.concatenate(cids)
        else:
            ev = np.empty(0, np.int64), np.empty(0), np.empty(0, np.int64)
        return _sets_from_events(self.t0, ncols, init, *ev)

    def _apply_model_impassable(self, fc: Forecast):
        """Where the forecast's thresholds are this walk's, a node is impassable from the
        model's own first impassable time (found at every time step) to the next report:
        the reports' linear interpolation crosses a threshold late by up to a report
        interval (a node the model closes at 0:02:56 read closed at 0:04:59 from reports
        every 10 min, and a walker was sent through it)."""
        T = fc.impassable_time
        if T is None or not (abs(self.D - fc.impassable_depth) <= 1e-12
                             and abs(self.H - fc.impassable_depth_velocity) <= 1e-12):
            return
        t = fc.times
        for i in np.nonzero(np.isfinite(T))[0]:
            ti = float(T[i])
            k = int(np.searchsorted(t, ti, side="right"))
            t_next = float(t[k]) if k < len(t) else INF
            cur = self._node_sets[i] if self._node_sets[i] is not None else self.always
            self._node_sets[i] = _difference(cur, [(ti, t_next)])

    def node_ok(self, i: int) -> list:
        s = self._node_sets[i]
        return self.always if s is None else s

    def edge_ok(self, j: int) -> list:
        """Times at which roadway j is passable: both end nodes, its depth, its depth-velocity."""
        if j not in self._edge:
            a, b = (int(x) for x in self.fc.edge_nodes[j])
            parts = [s for s in (self._node_sets[a], self._node_sets[b], self._edge_conds[j]) if s is not None]
            out = self.always
            for s in parts:
                out = _intersect(out, s)
            self._edge[j] = out
        return self._edge[j]

    def enter(self, j: int) -> list:
        """Times s at which roadway j can be entered: passable over [s, s + tau_j]; never for
        a shaft (the cage at its station is the way out, ``Forecast.shaft_stations``)."""
        if j not in self._enter:
            self._enter[j] = [] if self.shaft[j] else _shrink_end(self.edge_ok(j), float(self.tau[j]))
        return self._enter[j]

    def safe_from(self, i: int) -> float | None:
        """From when a walker at safe node i is safe: the start of its last passable
        interval if that lasts to the end of the forecast; None if the forecast floods it
        at its end (a refuge that floods is no refuge)."""
        ok = self.node_ok(i)
        if not ok or ok[-1][1] != INF:
            return None
        return max(ok[-1][0], self.t0)

    def explain(self, j: int, t_end: float) -> list[str]:
        """Which conditions of roadway j fail just after ``t_end`` (labels for the planner)."""
        fc, rd = self.fc, self.reader
        t = fc.times
        a, b = (int(x) for x in fc.edge_nodes[j])
        eid = fc.edge_id[j]
        checks = []
        for i in (a, b):
            checks.append((f"water at node {fc.node_id[i]} reaches {self.D:g} m deep or {self.H:g} m2/s depth x "
                           f"velocity", self.node_ok(i)))
        v = rd.column("edge_velocity", j)
        if self.has_edge_depth:
            he = rd.column("edge_depth", j)
            checks.append((f"depth in roadway {eid} reaches {self.D:g} m",
                           _passable_set(t, [_Cond("", "lin", he, self.D)])[0]))
            checks.append((f"depth x velocity in roadway {eid} reaches {self.H:g} m2/s",
                           _passable_set(t, [_Cond("", "prod", he, self.H, v)])[0]))
        else:
            for i in (a, b):
                h = rd.column("node_depth", i)
                checks.append((f"depth x velocity at the {fc.node_id[i]} end of roadway {eid} reaches {self.H:g} m2/s",
                               _passable_set(t, [_Cond("", "prod", h, self.H, v)])[0]))
        after = t_end + 10 * TOL
        return [label for label, ok in checks if _find(ok, after) < 0]

    # -- step 3: backward sets ----------------------------------------------------------
    def reach_sets(self, targets: set[int]) -> dict[int, list]:
        """G(n) for every node: times at which a walker at n can still reach a target.

        Worklist on interval sets, latest times first (like a backward Dijkstra), passing
        on only what is new at each node, so that the common case -- a node reached once
        with its final set -- costs one visit."""
        G: dict[int, list] = {}
        pending: dict[int, list] = {}
        heap: list = []
        count = 0
        for tg in targets:
            t_safe = self.safe_from(tg)
            if t_safe is None:      # flooded at the end of the forecast: no refuge
                continue
            G[tg] = [(t_safe, INF)]
            pending[tg] = G[tg]
            heap.append((-INF, count, tg))
            count += 1
        heapq.heapify(heap)
        pops = 0
        limit = 100 * (len(self.adj) + 10)
        while heap:
            _, _, b = heapq.heappop(heap)
            delta = pending.pop(b, None)
            if not delta:
                continue
            pops += 1
            if pops > limit:
                raise RuntimeError("escape: the backward search did not settle; report this forecast")
            for j, a in self.adj[b]:
                if a in targets:
                    continue
                old = G.get(a)
                if old is not None and old[0][0] <= self.t0 and old[0][1] == INF:
                    continue            # already "always": nothing can be added
                c = _intersect(self.enter(j), _shift(delta, -float(self.tau[j])))
                if c and c[0][0] < self.t0:
                    c = _intersect(c, self.always)
                if not c:
                    continue
                c = _wait_closure(c, self.node_ok(a))
                old = old or []
                new = _difference(c, old)
                if not new:
                    continue
                G[a] = _merge(old + new)
                pending[a] = _merge(pending.get(a, []) + new)
                heapq.heappush(heap, (-max(hi for _, hi in new), count, a))
                count += 1
        return G

    def direct_windows(self, legs_raw) -> list:
        """Departures at which the route of ``legs_raw`` can be walked straight through."""
        out = self.always
        offset = 0.0
        for j, *_ in legs_raw:
            out = _intersect(out, _shift(self.enter(j), -offset))
            offset += float(self.tau[j])
        return out

    # -- step 5: forward earliest arrival -----------------------------------------------
    def earliest_arrival(self, origin: int, t_dep: float, targets: set[int], G: dict[int, list]):
        """Earliest arrival at a target from ``origin`` at t_dep, over states (node, piece of G).

        A node's passable time splits into intervals, and an earlier arrival is not always
        better (the node may flood before the walker could go on: waiting is not always
        possible, so the network is not FIFO node by node). Within one piece of G(n) the
        node stays passable, so the walker can wait there: arriving earlier in the same
        piece is never worse, and Dijkstra over (node, piece) states is exact. Every state
        lies in G, so every state reached leads on to safety.

        Returns (target, legs) or None; legs are (edge, from node, arrival there, entry, exit)."""
        gs = G.get(origin)
        p0 = _find(gs, t_dep) if gs else -1
        if p0 < 0:
            return None
        start = (origin, p0)
        best = {start: t_dep}
        pred: dict[tuple, tuple] = {}
        heap = [(t_dep, origin, p0)]
        done = set()
        while heap:
            t, a, p = heapq.heappop(heap)
            if (a, p) in done:
                continue
            done.add((a, p))
            if a in targets:
                legs = []
                st = (a, p)
                while st != start:
                    legs.append(pred[st][:5])
                    st = pred[st][5]
                return a, legs[::-1]
            hi_p = G[a][p][1]            # the walker may wait at a until the end of this piece
            for j, b in self.adj[a]:
                gb = G.get(b)
                if not gb:
                    continue
                tau = float(self.tau[j])
                ent = self.enter(j)
                for q, (qlo, qhi) in enumerate(gb):
                    if qhi - tau < t - TOL:
                        continue
                    if qlo - tau > hi_p + TOL:
                        break
                    lo, hi = max(t, qlo - tau), min(hi_p, qhi - tau)
                    s_in = None
                    for elo, ehi in ent:
                        if ehi < lo - TOL:
                            continue
                        if elo > hi + TOL:
                            break
                        s_in = max(lo, elo)
                        break
                    if s_in is None:
                        continue
                    arr = s_in + tau
                    if arr < best.get((b, q), INF) - 1e-12:
                        best[(b, q)] = arr
                        pred[(b, q)] = (j, a, t, s_in, arr, (a, p))
                        heapq.heappush(heap, (arr, b, q))
        return None


def _difference(a: list, b: list) -> list:
    """Parts of interval set ``a`` not covered by ``b``, dropping pieces shorter than TOL."""
    out = []
    for lo, hi in a:
        cur = lo
        for blo, bhi in b:
            if bhi < cur - TOL:
                continue
            if blo > hi + TOL:
                break
            if blo > cur + TOL:
                out.append((cur, min(blo, hi)))
            cur = max(cur, bhi)
            if cur >= hi - TOL:
                break
        if hi - cur >= TOL:
            out.append((cur, hi))
    return [(lo, hi) for lo, hi in out if hi - lo >= TOL]


def _legs(net: _Net, legs_raw) -> list[Leg]:
    fc = net.fc
    out = []
    for j, a, t_arr, s, arr in legs_raw:
        ok = net.edge_ok(j)
        k = _find(ok, s)
        closes = ok[k][1] if k >= 0 else s
        b = int(fc.edge_nodes[j][1]) if int(fc.edge_nodes[j][0]) == a else int(fc.edge_nodes[j][0])
        out.append(Leg(fc.edge_id[j], fc.node_id[a], fc.node_id[b], t_arr, s, arr, closes))
    return out


def _binding(net: _Net, legs_raw) -> tuple[int, float] | None:
    """The leg that a later departure breaks first: argmin over legs of slack + waits before it."""
    best = None
    waited = 0.0
    for k, (j, a, t_arr, s, arr) in enumerate(legs_raw):
        waited += s - t_arr
        ok = net.edge_ok(j)
        m = _find(ok, s)
        end = ok[m][1] if m >= 0 else s
        slack = end - arr + waited
        if best is None or slack < best[1]:
            best = (k, slack)
    return best


def latest_departure(forecast: Forecast, from_node: str, to_nodes=None, walk_speed: float = 1.0, *,
                     now: float | None = None, impassable_depth: float | None = None,
                     impassable_depth_velocity: float | None = None) -> EscapeResult:
    """Route to safety from ``from_node`` and the latest departure that still gets through.

    ``to_nodes``: target node ids (default: every node of kind outlet, shaft_top, refuge).
    ``walk_speed`` in m/s (> 0). ``now`` (s since the inrush start, default the first report
    time): the deadline is that of the feasible window holding ``now``. Thresholds default
    to the forecast's. See the module docstring for the rule and the algorithm.
    """
    fc = forecast
    if not (walk_speed > 0 and math.isfinite(walk_speed)):
        raise ValueError(f"walk speed must be a positive number of m/s, got {walk_speed!r}")
    D = float(impassable_depth if impassable_depth is not None else fc.impassable_depth)
    H = float(impassable_depth_velocity if impassable_depth_velocity is not None else fc.impassable_depth_velocity)
    if not (D > 0 and H > 0):
        raise ValueError("the impassable depth and depth-velocity thresholds must be > 0")
    origin = fc.index(from_node)
    if to_nodes:
        targets = {fc.index(n) for n in to_nodes}
    else:
        targets = {i for i, k in enumerate(fc.node_kind) if k in SAFE_KINDS} | set(fc.shaft_stations())
    tnames = sorted(fc.node_id[i] for i in targets)
    t_now = float(fc.times[0]) if now is None else float(now)
    horizon = float(fc.times[-1])
    if not (math.isfinite(t_now) and 0.0 <= t_now <= horizon):
        raise ValueError(f"now = {t_now:g} s is outside the forecast, which covers {float(fc.times[0]):g} to "
                         f"{horizon:g} s after the inrush start; give a time (--now) within it")
    # before the first report nothing is known to have changed: that report's state holds
    t_now = max(t_now, float(fc.times[0]))
    reader = fc.reader()
    try:
        net = _Net(fc, float(walk_speed), D, H, reader)
        stations = set(fc.shaft_stations())
        flooded = sorted(i for i in targets if net.safe_from(i) is None)
        targets = targets - set(flooded)
        base_notes = [f"{fc.node_id[i]} is not counted as a safe place: the forecast has it impassable at its "
                      f"end ({fmt_time(horizon)})" for i in flooded]
        return _solve(net, fc, origin, targets, t_now, horizon, base_notes,
                      dict(origin=fc.node_id[origin], targets=tnames, walk_speed=float(walk_speed), now=t_now,
                           horizon=horizon, impassable_depth=D, impassable_depth_velocity=H, start_iso=fc.start_iso,
                           shaft_stations=sorted(fc.node_id[i] for i in stations & targets)))
    finally:
        reader.close()


def _solve(net: _Net, fc: Forecast, origin: int, targets: set[int], t_now: float, horizon: float, notes: list,
           base: dict):
    base = dict(base, notes=list(notes))
    if _find(net.node_ok(origin), t_now) < 0:
        base["notes"].append(f"{fc.node_id[origin]} itself is impassable at {fmt_time(t_now)} (water at least "
                             f"{net.D:g} m deep or {net.H:g} m2/s depth x velocity): the forecast has no walk out "
                             f"of it then")
    if not targets:
        return EscapeResult(**base, feasible=False, deadline=None, windows=[], route=[], legs=[], arrival=None,
                            destination=None, message="no safe node: the forecast has no outlet, shaft top, shaft "
                                                      "station or refuge that stays passable, and no --to was given")
    if origin in targets and net.safe_from(origin) <= t_now + TOL:
        return EscapeResult(**base, feasible=True, deadline=INF, windows=[(net.t0, INF)], route=[fc.node_id[origin]],
                            legs=[], arrival=t_now, destination=fc.node_id[origin],
                            message=f"{fc.node_id[origin]} is itself a safe place, passable to the end of the forecast")

    G = net.reach_sets(targets)
    past = [(lo, hi) for lo, hi in G.get(origin, []) if hi < t_now - TOL]
    if past:
        base["last_deadline"] = past[-1][1]
    windows = [(lo, hi) for lo, hi in G.get(origin, []) if hi >= t_now - TOL]
    k = _find(windows, t_now)
    reopens = None
    if k >= 0:
        deadline = windows[k][1]
        later = windows[k + 1:]
        reopens = later[0][0] if later else None
        t_route = deadline if math.isfinite(deadline) else max(t_now, windows[k][0])
    else:
        deadline = None
        reopens = windows[0][0] if windows else None
        t_route = reopens
    result = EscapeResult(**base, feasible=bool(windows), deadline=deadline, windows=windows, route=[],
                          legs=[], arrival=None, destination=None, reopens=reopens)
    if t_route is not None:
        found = net.earliest_arrival(origin, t_route, targets, G)
        if found is None:       # round-off at the exact deadline: step back a hair
            found = net.earliest_arrival(origin, t_route - 10 * TOL, targets, G)
        if found is not None:
            dest, raw = found
            result.legs = _legs(net, raw)
            result.route = [fc.node_id[origin]] + [l.to_node for l in result.legs]
            result.arrival = result.legs[-1].exit if result.legs else t_route
            result.destination = fc.node_id[dest]
            result.beyond_horizon = result.arrival > horizon + TOL
            if deadline is not None and math.isfinite(deadline) and raw:
                kb, _ = _binding(net, raw)
                j = raw[kb][0]
                ok = net.edge_ok(j)
                m = _find(ok, raw[kb][3])
                end = ok[m][1] if m >= 0 else None
                labels = net.explain(j, end) if end is not None and math.isfinite(end) else None
                result.hazard_edge = fc.edge_id[j]
                result.hazard_time = end
                result.hazard = "; ".join(labels) if labels else f"roadway {fc.edge_id[j]} becomes impassable"
    if k >= 0:
        now_found = net.earliest_arrival(origin, t_now, targets, G)
        if now_found is not None:
            legs_now = _legs(net, now_found[1])
            result.now_route = [fc.node_id[origin]] + [l.to_node for l in legs_now]
            result.now_arrival = legs_now[-1].exit if legs_now else t_now
            direct = net.direct_windows(now_found[1])
            m = _find(direct, t_now)
            result.now_direct_deadline = direct[m][1] if m >= 0 else None
    result.message = _message(result)
    return result


# ======================================================================================
# Text
# ======================================================================================
def clock_zone(clock) -> str:
    """`` UTC``, `` UTC+02:00`` for a clock time with an offset; nothing for the mine's clock
    (a start given without one)."""
    off = clock.utcoffset()
    if off is None:
        return ""
    if not off:
        return " UTC"
    z = clock.strftime("%z")
    return f" UTC{z[:3]}:{z[3:]}"


def fmt_time(t: float | None, start_iso: str | None = None, deadline: bool = False) -> str:
    """``T+hh:mm:ss`` after the inrush start (and the clock time when the start is known),
    to the nearest second; a ``deadline`` to the second before it (91.8 s is T+00:01:31:
    leaving at 1:32 would be too late), the clock time the same second."""
    if t is None:
        return "-"
    if math.isinf(t):
        return "never (open at the end of the forecast)" if t > 0 else "-inf"
    sign = "-" if t < 0 else "+"
    s = int(math.floor(abs(t) + 1e-9)) if deadline and t >= 0 else int(round(abs(t)))
    text = f"T{sign}{s // 3600:02d}:{s % 3600 // 60:02d}:{s % 60:02d}"
    if has_clock(start_iso):
        from datetime import datetime, timedelta
        try:
            clock = datetime.fromisoformat(start_iso) + timedelta(seconds=(s if t >= 0 else -s))
            text += f" ({clock.strftime('%Y-%m-%d %H:%M:%S')}{clock_zone(clock)})"
        except ValueError:
            pass
    return text


def _message(r: EscapeResult) -> str:
    if not r.feasible and r.last_deadline is not None:
        return (f"no route from {r.origin} to a safe place gets through when leaving at {fmt_time(r.now)} or later "
                f"in the forecast: the last departure that got through was {fmt_time(r.last_deadline, deadline=True)}")
    if not r.feasible:
        return f"no route from {r.origin} to a safe place gets through at any departure time in the forecast"
    if r.deadline is None:
        return f"no route gets through when leaving at {fmt_time(r.now)}; the next window opens at {fmt_time(r.reopens)}"
    if math.isinf(r.deadline):
        return "a route stays open to the end of the forecast"
    return f"leave {r.origin} by {fmt_time(r.deadline, deadline=True)}"


def format_text(r: EscapeResult) -> str:
    """The answer as a planner reads it."""
    st = r.start_iso
    lines = [f"Escape from {r.origin} (walking at {r.walk_speed:g} m/s; impassable at depth >= "
             f"{r.impassable_depth:g} m or depth x velocity >= {r.impassable_depth_velocity:g} m2/s)"]
    notes = [f"Note: {n}" for n in r.notes]
    if not r.feasible:
        lines.append("NO ROUTE: " + r.message)
        return "\n".join(lines + notes)
    if r.deadline is None:
        lines.append(f"NO ROUTE when leaving at {fmt_time(r.now, st)}.")
        lines.append(f"Next departure window opens at {fmt_time(r.reopens, st)}.")
    elif math.isinf(r.deadline):
        lines.append("Departure deadline: none within the forecast -- a route is still open at its end "
                     f"({fmt_time(r.horizon, st)}); after that nothing is forecast: for a later deadline run a "
                     f"longer forecast.")
    else:
        lines.append(f"Departure deadline: {fmt_time(r.deadline, st, deadline=True)}  (leave {r.origin} before this)")
    if r.route:
        cage = ", a shaft station: the cage takes people out" if r.destination in r.shaft_stations else ""
        lines.append(f"Route: {' -> '.join(r.route)}  (to {r.destination}{cage})")
        lines.append(f"Arrival: {fmt_time(r.arrival, st)}" + ("  [after the end of the forecast: the last "
                                                             "forecast state is assumed to hold]"
                                                             if r.beyond_horizon else ""))
        waits = [l for l in r.legs if l.depart - l.arrive > 1.0]
        for l in waits:
            lines.append(f"  wait at {l.from_node} from {fmt_time(l.arrive)} to {fmt_time(l.depart)}")
    if r.hazard:
        lines.append(f"Closed after the deadline by: {r.hazard} (roadway {r.hazard_edge}, at "
                     f"{fmt_time(r.hazard_time, st)})")
    if r.reopens is not None and r.deadline is not None:
        lines.append(f"A route reopens for departures from {fmt_time(r.reopens, st)}.")
    if r.now_route:
        lines.append(f"Fastest route leaving at {fmt_time(r.now, st)}: {' -> '.join(r.now_route)}, "
                     f"arriving {fmt_time(r.now_arrival, st)}")
        if r.now_direct_deadline is not None and r.now_direct_deadline != r.deadline:
            lines.append(f"  to walk it straight through without stopping, leave by "
                         f"{fmt_time(r.now_direct_deadline, st, deadline=True)}")
    if len(r.windows) > 1:
        lines.append("Feasible departure windows: " + ", ".join(
            f"[{fmt_time(a)}, {fmt_time(b) if math.isfinite(b) else 'end'}]" for a, b in r.windows))
    return "\n".join(lines + notes)
