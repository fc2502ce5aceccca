"""The mine model: nodes, roadways, pumps and inrushes, in SI units.

Plain dataclasses; no physics beyond geometry and hydrograph integrals. ``Mine`` is
what every loader returns and what the network solver and SPH geometry read.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numba as nb
import numpy as np

from . import sections

@nb.njit(cache=True)
def hydrograph_volume(kind, rate, ramp, tau, stop, tt, qq, t0, t1):
    """Exact volume (m^3) of one inflow hydrograph between t0 and t1 (s).
    kind: 0 constant, 1 ramp, 2 decay, 3 table (tt, qq; zero after the table)."""
    a = max(t0, 0.0)
    b = min(t1, stop)
    if b <= a:
        return 0.0
    return _cumulative(kind, rate, ramp, tau, tt, qq, b) - _cumulative(kind, rate, ramp, tau, tt, qq, a)


@nb.njit(cache=True)
def _cumulative(kind, rate, ramp, tau, tt, qq, t):
    if t <= 0.0:
        return 0.0
    if kind == 0:
        return rate * t
    if kind == 1:
        if ramp <= 0.0:
            return rate * t
        if t <= ramp:
            return 0.5 * rate * t * t / ramp
        return 0.5 * rate * ramp + rate * (t - ramp)
    if kind == 2:
        return rate * tau * (-math.expm1(-t / tau))
    v = 0.0
    for k in range(len(tt) - 1):
        t0 = tt[k]
        t1 = tt[k + 1]
        if t <= t0:
            break
        te = min(t, t1)
        qe = qq[k] + (qq[k + 1] - qq[k]) * (te - t0) / (t1 - t0)
        v += 0.5 * (qq[k] + qe) * (te - t0)
    return v



HYDROGRAPH_KINDS = {"constant": 0, "ramp": 1, "decay": 2, "table": 3}
_NO_TABLE = np.zeros(1)

NODE_KINDS = ("junction", "storage", "outlet", "shaft_top", "refuge")
SAFE_KINDS = ("outlet", "shaft_top", "refuge")


@dataclass(frozen=True)
class CrossSection:
    """A roadway profile; see :mod:`mines.sections` for the shapes."""

    shape: str = "arch"
    width: float = 4.0       # m (diameter for a circle)
    height: float = 3.5      # m, floor to crown
    top_width: float | None = None  # m, roof width of a trapezoid

    @property
    def code(self) -> int:
        return sections.SHAPE_CODES[self.shape]

    @property
    def params(self) -> tuple[int, float, float, float]:
        top = self.top_width if self.top_width is not None else self.width
        return self.code, float(self.width), float(self.height), float(top)

    def area(self, depth: float) -> float:
        return sections.wetted_area(*self.params, depth)

    @property
    def full_area(self) -> float:
        c, w, h, t = self.params
        return sections.full_area(c, w, h, t)


@dataclass
class StorageCurve:
    """Plan area (m^2) of a storage chamber against depth above its floor (m).

    Between table rows the area is linear in depth; the last row is the chamber's
    roof (``floodnet`` closes it there: water above it stands under pressure, as in a
    full roadway), so give rows up to the roof.
    """

    depth: np.ndarray
    area: np.ndarray

    def volume(self, y: float) -> float:
        """Stored volume (m^3) at depth ``y`` (exact for the piecewise-linear area); at
        most the volume under the roof (the last row)."""
        d, a = self.depth, self.area
        if y <= d[0]:
            return 0.0
        v = 0.0
        for k in range(len(d) - 1):
            y0, y1 = d[k], d[k + 1]
            if y <= y0:
                break
            top = min(y, y1)
            a0 = a[k]
            a_top = a0 + (a[k + 1] - a0) * (top - y0) / (y1 - y0)
            v += 0.5 * (a0 + a_top) * (top - y0)
        return v


@dataclass
class Node:
    id: str
    x: float
    y: float
    z: float                          # floor (invert) elevation, m
    kind: str = "junction"
    storage: StorageCurve | None = None
    outlet: str = "free"             # for kind == "outlet": "free" or "fixed"
    fixed_level: float | None = None  # m, for a fixed-level outlet
    area: float | None = None         # m^2 plan area of a junction chamber (default from roadways)
    line: int | None = None           # line in the source file, for messages


@dataclass
class Roadway:
    id: str
    from_node: str
    to_node: str
    section: CrossSection
    length: float | None = None       # m; None means the 3D distance between the ends
    manning_n: float = 0.02           # s m^-1/3; blasted rock ~0.03, concrete lining ~0.015
    entry_loss: float = 0.0           # K, local loss u^2/2g at the from end
    exit_loss: float = 0.0            # K, local loss at the to end
    offset_from: float = 0.0          # m, invert above the from node's floor
    offset_to: float = 0.0            # m, invert above the to node's floor
    line: int | None = None


@dataclass
class Pump:
    """A pump lifting water from ``node`` to ``to_node`` (or out of the mine when None).

    ``curve`` holds (head m, flow m^3/s) rows: flow falls as the lift grows. The pump
    runs once the suction depth reaches ``on_depth`` and stops below ``off_depth``.
    """

    id: str
    node: str
    to_node: str | None
    curve: np.ndarray                 # shape (k, 2): head (m), flow (m^3/s)
    on_depth: float = 0.5
    off_depth: float = 0.1
    line: int | None = None

    def flow(self, lift: float) -> float:
        """Flow (m^3/s) against a lift (m): a one-row curve is a constant capacity; a
        longer curve is linear between rows, its first flow below the first head and
        zero beyond the last (the pump cannot lift that high)."""
        h, q = self.curve[:, 0], self.curve[:, 1]
        if len(h) == 1:
            return float(q[0])
        return float(np.interp(lift, h, q, left=q[0], right=0.0))


@dataclass
class Hydrograph:
    """Inflow rate Q(t) in m^3/s for t >= 0 seconds since the inrush.

    kinds: ``constant`` (rate), ``ramp`` (rate reached linearly over ramp_time, then held),
    ``decay`` (rate * exp(-t/tau)), ``table`` (times, rates; linear between, zero after).
    """

    kind: str = "constant"
    rate: float = 1.0
    ramp_time: float = 0.0
    tau: float = 3600.0
    times: np.ndarray | None = None
    rates: np.ndarray | None = None
    stop_time: float = math.inf       # s; no inflow after this

    def q(self, t: float) -> float:
        if t < 0.0 or t >= self.stop_time:
            return 0.0
        if self.kind == "constant":
            return self.rate
        if self.kind == "ramp":
            return self.rate * (min(t / self.ramp_time, 1.0) if self.ramp_time > 0 else 1.0)
        if self.kind == "decay":
            return self.rate * math.exp(-t / self.tau)
        tt, qq = self.times, self.rates
        if t < tt[0] or t > tt[-1]:
            return 0.0   # no inflow outside the table, as volume() counts it
        return float(np.interp(t, tt, qq))

    def volume(self, t0: float, t1: float) -> float:
        """Exact volume (m^3) delivered between t0 and t1 (s); the same kernel the network
        solver integrates each step with."""
        tt = self.times if self.kind == "table" else _NO_TABLE
        qq = self.rates if self.kind == "table" else _NO_TABLE
        return float(hydrograph_volume(HYDROGRAPH_KINDS[self.kind], float(self.rate), float(self.ramp_time),
                                       float(self.tau), float(self.stop_time), np.asarray(tt, dtype=np.float64),
                                       np.asarray(qq, dtype=np.float64), float(t0), float(t1)))

    def describe(self, fmt_time=lambda s: f"{s:g} s") -> str:
        """The inflow in words; ``fmt_time`` writes a duration in seconds for people."""
        if self.kind == "constant":
            s = f"constant {self.rate:g} m3/s"
        elif self.kind == "ramp":
            s = f"rising to {self.rate:g} m3/s over {fmt_time(self.ramp_time)}, then constant"
        elif self.kind == "decay":
            s = f"{self.rate:g} m3/s decaying as exp(-t/{fmt_time(self.tau)})"
        else:
            s = (f"table of {len(self.times)} rows over {fmt_time(float(self.times[-1]))}, "
                 f"peak {float(np.max(self.rates)):g} m3/s")
        if math.isfinite(self.stop_time):
            s += f", stopping after {fmt_time(self.stop_time)}"
        return s

    def to_dict(self) -> dict:
        d = {"kind": self.kind}
        if self.kind in ("constant", "ramp", "decay"):
            d["rate"] = self.rate
        if self.kind == "ramp":
            d["ramp_time"] = self.ramp_time
        if self.kind == "decay":
            d["tau"] = self.tau
        if self.kind == "table":
            d["table"] = [[float(a), float(b)] for a, b in zip(self.times, self.rates)]
        if math.isfinite(self.stop_time):
            d["stop_time"] = self.stop_time
        return d


@dataclass
class Inrush:
    node: str
    hydrograph: Hydrograph
    line: int | None = None


@dataclass
class Mine:
    name: str
    nodes: list[Node] = field(default_factory=list)
    roadways: list[Roadway] = field(default_factory=list)
    pumps: list[Pump] = field(default_factory=list)
    inrushes: list[Inrush] = field(default_factory=list)
    crs: str | None = None
    source: str = "<memory>"          # file name, for messages
    description: str = ""
    files: list[str] = field(default_factory=list)   # every file it was read from (outputs must not replace them)

    # -- lookups -------------------------------------------------------------------
    def node_index(self) -> dict[str, int]:
        return {n.id: i for i, n in enumerate(self.nodes)}

    def node(self, node_id: str) -> Node:
        for n in self.nodes:
            if n.id == node_id:
                return n
        raise KeyError(node_id)

    def roadway_length(self, r: Roadway, index: dict[str, int] | None = None) -> float:
        """Length (m): the given one, else the 3D distance between the roadway's ends."""
        if r.length is not None:
            return float(r.length)
        idx = index or self.node_index()
        a, b = self.nodes[idx[r.from_node]], self.nodes[idx[r.to_node]]
        za, zb = a.z + r.offset_from, b.z + r.offset_to
        # hypot: no overflow of the squares for coordinates that validation will refuse
        return math.hypot(a.x - b.x, a.y - b.y, za - zb)

    def graph(self):
        import networkx as nx

        g = nx.MultiGraph()
        g.add_nodes_from(n.id for n in self.nodes)
        for r in self.roadways:
            g.add_edge(r.from_node, r.to_node, key=r.id)
        for p in self.pumps:
            if p.to_node is not None:
                g.add_edge(p.node, p.to_node, key=p.id)
        return g

    def components(self) -> list[list[str]]:
        import networkx as nx

        comps = [sorted(c) for c in nx.connected_components(self.graph())]
        comps.sort(key=len, reverse=True)
        return comps

    def copy_with(self, **changes) -> "Mine":
        import dataclasses

        return dataclasses.replace(self, **changes)


def hydrograph_from_spec(spec: dict, where: str) -> Hydrograph:
    """Build a Hydrograph from a mapping as written in mine and scenario files.

    Raises ValueError naming ``where`` (file and item) on a bad value.
    """
    from .errors import MineError

    kind = spec.get("kind", "constant")

    def num(key, default=None, positive=False, nonneg=False):
        v = spec.get(key, default)
        if v is None:
            raise MineError(f"{where}: hydrograph of kind {kind!r} needs '{key}'")
        try:
            if isinstance(v, bool):   # TOML true/false: float(True) would be 1 m^3/s
                raise TypeError
            v = float(v)
        except (TypeError, ValueError):
            shown = repr(v) if isinstance(v, str) else str(v).lower() if isinstance(v, bool) else str(v)
            raise MineError(f"{where}: '{key}' must be a number, got {shown}") from None
        if not math.isfinite(v):
            raise MineError(f"{where}: '{key}' must be finite, got {v!r}")
        if positive and v <= 0:
            raise MineError(f"{where}: '{key}' must be > 0, got {v!r}")
        if nonneg and v < 0:
            raise MineError(f"{where}: '{key}' must be >= 0 (an inflow), got {v!r}")
        return v

    stop = spec.get("stop_time")
    stop_time = num("stop_time", positive=True) if stop is not None else math.inf
    if kind == "constant":
        return Hydrograph("constant", rate=num("rate", nonneg=True), stop_time=stop_time)
    if kind == "ramp":
        return Hydrograph("ramp", rate=num("rate", nonneg=True), ramp_time=num("ramp_time", nonneg=True),
                          stop_time=stop_time)
    if kind == "decay":
        return Hydrograph("decay", rate=num("rate", nonneg=True), tau=num("tau", positive=True),
                          stop_time=stop_time)
    if kind == "table":
        table = spec.get("table")
        if not table or len(table) < 2:
            raise MineError(f"{where}: a 'table' hydrograph needs at least two [time_s, rate_m3s] rows")
        rows_ok = all(isinstance(row, (list, tuple)) and len(row) == 2 and not any(isinstance(x, bool) for x in row)
                      for row in table)
        try:
            arr = np.asarray(table, dtype=float) if rows_ok else None
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.ndim != 2 or arr.shape[1] != 2:
            bad = next((k for k, row in enumerate(table)
                        if not (isinstance(row, (list, tuple)) and len(row) == 2)), None)
            at = f" (row {bad + 1}: {table[bad]!r})" if bad is not None else ""
            raise MineError(f"{where}: hydrograph table rows must be [time_s, rate_m3s] pairs of numbers{at}")
        if not np.all(np.isfinite(arr)):
            raise MineError(f"{where}: hydrograph table holds a NaN or infinite value")
        if np.any(np.diff(arr[:, 0]) <= 0):
            raise MineError(f"{where}: hydrograph table times must increase strictly")
        if arr[0, 0] < 0:
            # the inflow's volume counts from the table's first row, the run from the inrush
            # start: the water of negative times would all arrive in the first step
            raise MineError(f"{where}: hydrograph table starts at t = {arr[0, 0]:g} s, before the inrush start "
                            f"(t = 0 s); shift its times so that the first row is at 0 s or later")
        if np.any(arr[:, 1] < 0):
            raise MineError(f"{where}: hydrograph table rates must be >= 0")
        return Hydrograph("table", times=arr[:, 0].copy(), rates=arr[:, 1].copy(), stop_time=stop_time)
    raise MineError(f"{where}: unknown hydrograph kind {kind!r}; use constant, ramp, decay or table")
