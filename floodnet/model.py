"""The public API of the network model: a model of one mine and scenario, run to a time
with observers attached, and the results it produces.

    model = FloodModel(mine, Scenario(duration=6 * 3600), Settings())
    results = model.run(observers=[writer])

The model never prints or writes files: observers receive the mesh, one Snapshot per
report time and the Summary at the end (see floodnet.report).
"""
from __future__ import annotations

import copy
import json
import math
import time as _time
from dataclasses import asdict, dataclass, field

import numpy as np

from mines import Inrush, Mine
from mines.model import HYDROGRAPH_KINDS
from mines.errors import MineError
from mines.validate import BOUNDARY_KINDS, boundary_inrush_problem

from . import kernels as K
from .network import BOX, CELL, FIXED, FREE, SHAFT, STORAGE, Network, build_network
from .report import NetworkMesh, Snapshot, Summary


class SolverError(RuntimeError):
    """The solver could not continue; the message names where and when."""

    def __init__(self, message: str, time_s: float, where: str):
        super().__init__(message)
        self.time_s = time_s
        self.where = where


# face-depth reconstructions, in the order of the kernel's codes (floodnet.kernels.tvd_face_depth)
LIMITERS = ("upwind", "minmod", "van-leer")


@dataclass
class Settings:
    """Numerical settings. Defaults are the measured best speed/accuracy trade-off
    (docs/floodnet.md, docs/benchmarks.md)."""

    dx: float = 12.0               # m, target cell length along roadways (height in shafts)
    courant: float = 0.8           # advective Courant number |u| dt / dx
    wave_courant: float = 0.0      # gravity-wave Courant number for free-surface faces; 0 = unlimited (default:
                                   # on the demo mine it triples the cost for no gain, docs/floodnet.md)
    dt_max: float = 30.0           # s, largest step
    dt_min: float = 1e-4           # s, a step below this is a failure
    advection: bool = True         # full Saint-Venant; False = local-inertial approximation
    celerity: float = 1000.0       # m/s, pressure-wave speed in full roadways (slot)
    newton_tol: float = 1e-9       # level increment, relative to 1 m + |level|, at which Newton stops
    limiter: str = "van-leer"      # face depth: "upwind" (first order) or a TVD limiter of the jump downstream
                                   # ("minmod", "van-leer"); van Leer's fronts lead by about half as much at
                                   # equal cost (docs/floodnet.md, docs/benchmarks.md)

    @property
    def scheme(self) -> str:
        return "saint-venant" if self.advection else "local-inertial"

    def validate(self):
        for name in ("dx", "courant", "dt_max", "dt_min", "celerity", "newton_tol"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise MineError(f"setting {name} must be a positive finite number, got {v!r}")
        if not (math.isfinite(self.wave_courant) and self.wave_courant >= 0):
            raise MineError(f"setting wave_courant must be >= 0, got {self.wave_courant!r}")
        if self.dx > 1000.0:
            raise MineError(f"setting dx = {self.dx:g} m: a cell longer than 1 km leaves most roadways one "
                            f"cell; give a cell length in metres (default 12)")
        if self.limiter not in LIMITERS:
            raise MineError(f"setting limiter must be one of {', '.join(LIMITERS)}, got {self.limiter!r}")
        if self.courant > 1.0:
            raise MineError(f"setting courant must be <= 1 (explicit advection), got {self.courant}")
        if self.dt_min >= self.dt_max:
            raise MineError(f"dt_min ({self.dt_min} s) must be below dt_max ({self.dt_max} s)")


@dataclass
class Scenario:
    """What happens: inflows (default: the mine's own inrushes), duration, reporting."""

    duration: float = 6 * 3600.0          # s
    report_interval: float = 600.0        # s
    inrushes: list[Inrush] | None = None  # None: the mine's
    initial_level: dict[str, float] = field(default_factory=dict)  # node id -> level (m): still water
    start_time: str = "1970-01-01T00:00:00"
    arrival_depth: float = 0.05           # m
    impassable_depth: float = 0.5         # m
    impassable_depth_velocity: float = 0.6  # m^2/s
    pumps: bool = True

    def validate(self, mine: Mine):
        for name in ("duration", "report_interval", "arrival_depth", "impassable_depth",
                     "impassable_depth_velocity"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise MineError(f"scenario {name} must be a positive finite number, got {v!r}")
        if self.arrival_depth > self.impassable_depth:
            # water would make a place impassable before it counted as arrived there: the
            # forecast would call an impassable place 'not reached'
            raise MineError(f"scenario arrival_depth {self.arrival_depth:g} m is deeper than impassable_depth "
                            f"{self.impassable_depth:g} m: water must arrive before it can make a place "
                            f"impassable; give an arrival depth at or below the impassable depth")
        ids = set(n.id for n in mine.nodes)
        # the inrushes the run uses: the mine's own unless the scenario gives its own (a
        # mine read without validation, e.g. a SWMM file, went unchecked)
        used = self.inrushes if self.inrushes is not None else mine.inrushes
        for i in used:
            if i.node not in ids:
                raise MineError(f"{mine.source}: inrush node {i.node!r} is not in the mine; name an existing node")
            why = boundary_inrush_problem(mine, i.node)
            if why is not None:
                raise MineError(f"{mine.source}: inrush at {why}")
        for nid, lev in self.initial_level.items():
            if nid not in ids:
                raise MineError(f"{mine.source}: initial level given for node {nid!r}, which is not in the mine")
            if not math.isfinite(lev):
                raise MineError(f"{mine.source}: initial level at {nid!r} must be finite, got {lev!r}")




#: m over the mine's highest roof beyond which a head is named as not a forecast
#: (surge_warnings): a full roadway can carry an inflow under a real head (20 m^3/s
#: through a 4 x 1 m roadway 100 m long: 11 m over its roof), but not hundreds of metres
SURGE_MARGIN_M = 100.0


class FloodModel:
    """A network flood model of one mine under one scenario."""

    def __init__(self, mine: Mine, scenario: Scenario | None = None, settings: Settings | None = None,
                 exchange_nodes=()):
        """``exchange_nodes``: nodes that receive an inflow set from outside while the model
        runs (``set_inflow_rate``): where a coupled SPH patch hands its water over."""
        self.mine = mine
        self.exchange_nodes = list(exchange_nodes)
        self.scenario = scenario or Scenario()
        self.settings = settings or Settings()
        self.settings.validate()
        self.scenario.validate(mine)
        self.net: Network = build_network(mine, self.settings.dx, self.settings.celerity)
        self._build_state()
        self.time = 0.0
        self.steps = 0

    # ------------------------------------------------------------------ set-up
    def _build_state(self):
        net, mine, sc = self.net, self.mine, self.scenario
        nv, nf, nr, nn = net.n_volumes, net.n_faces, net.n_roadways, net.n_nodes
        bc = np.zeros(nn)
        for i, n in enumerate(mine.nodes):
            if n.kind == "outlet" and n.outlet == "fixed":
                bc[i] = n.fixed_level
        self._bc = bc
        is_unknown = np.ones(nv, dtype=np.bool_)
        is_unknown[:nn] = net.vkind[:nn] < FIXED
        self._is_unknown = is_unknown
        self.V = np.zeros(nv)
        self.eta = net.vz0.copy()
        self.eta[:nn] = np.where(net.vkind[:nn] == FIXED, bc, self.eta[:nn])
        self.Q = np.zeros(nf)
        self._Af = np.zeros(nf)
        self._uf = np.zeros(nf)
        self._mode = np.zeros(nf, dtype=np.int64)
        self._sgn = np.zeros(nf)
        self._cf = np.zeros(nf)
        self._df = np.zeros(nf)
        self._r_active = np.zeros(nr, dtype=np.bool_)
        self._node_src = np.zeros(nn)
        # m/s: the speed with which an exchange inflow enters its node's roadway (NaN: none)
        self._node_uin = np.full(nn, np.nan)
        z = lambda n: np.zeros(n)
        self._wk0 = (z(nf), z(nv), z(nv), z(nv), z(nv), z(nv), z(nv), z(nv), z(nr), z(nr), z(nv), z(nv), z(nv),
                     z(nv))
        self._wk1 = (z(nv), z(nv), z(nv), z(nv), z(nv), z(nv), z(nv), z(nv), np.zeros(nr, dtype=np.int64),
                     np.zeros(nn, dtype=np.int64), np.zeros(nn, dtype=np.bool_))
        self.node_inflow = np.zeros(nn)    # m^3 each node's source has put in so far
        self.node_outflow = np.zeros(nn)   # m^3 that has left through each boundary node so far
        self.roadway_closed = np.zeros(nr, dtype=np.bool_)  # closed roadways carry no water (coupled patches)
        self._ymean = np.zeros(nv)
        self._vol_t = net.volume_tuple()
        self._net_t = (self._vol_t,
                       (net.fL, net.fR, net.fz, net.fdx, net.fkind, net.fdrop, net.fshape, net.fw, net.fh,
                        net.ftop, net.fn, net.floss, net.froad),
                       (net.r_cell0, net.r_ncell, net.r_face0, net.r_from, net.r_to),
                       (net.node_adj_ptr, net.node_adj_face), bc, net.node_z, net.vfull, net.vbed)
        self._topo = (net.fL, net.fR, net.r_cell0, net.r_ncell, net.r_face0, net.r_from, net.r_to, is_unknown,
                      nn)
        self._slot_area = np.zeros(nv)
        K.slot_areas(self._net_t, self._slot_area)
        self._confined = None   # when the water stood confined everywhere (_note_confinement)
        self._closed = self._closed_part_masks()
        self._part_confined = [None] * len(self._closed)
        # sources
        inr = sc.inrushes if sc.inrushes is not None else mine.inrushes
        self.inrushes = list(inr)
        idx = mine.node_index()
        s_node, s_kind, s_rate, s_ramp, s_tau, s_stop, s_t0, s_t1, tt, qq = ([] for _ in range(10))
        for i in self.inrushes:
            h = i.hydrograph
            s_node.append(idx[i.node]); s_kind.append(HYDROGRAPH_KINDS[h.kind])
            s_rate.append(h.rate); s_ramp.append(h.ramp_time); s_tau.append(h.tau); s_stop.append(h.stop_time)
            s_t0.append(len(tt))
            if h.kind == "table":
                tt.extend(h.times); qq.extend(h.rates)
            else:
                tt.append(0.0); qq.append(0.0)
            s_t1.append(len(tt))
        self._exchange_k = {}
        for nid in self.exchange_nodes:
            if nid not in idx:
                raise MineError(f"{mine.source}: exchange node {nid!r} is not in the mine")
            # a constant source whose rate is set before each coupling interval
            self._exchange_k[nid] = len(s_node)
            s_node.append(idx[nid]); s_kind.append(HYDROGRAPH_KINDS["constant"])
            s_rate.append(0.0); s_ramp.append(0.0); s_tau.append(1.0); s_stop.append(math.inf)
            s_t0.append(len(tt)); tt.append(0.0); qq.append(0.0); s_t1.append(len(tt))
        i64 = lambda x: np.asarray(x, dtype=np.int64)
        f64 = lambda x: np.asarray(x, dtype=np.float64)
        self._src = (i64(s_node), i64(s_kind), f64(s_rate), f64(s_ramp), f64(s_tau), f64(s_stop), i64(s_t0),
                     i64(s_t1), f64(tt), f64(qq))
        pumps = mine.pumps if sc.pumps else []
        zout = max(n.z for n in mine.nodes)
        p_node, p_to, p_c0, p_c1, ph, pq, pon, poff, p_zout = ([] for _ in range(9))
        for p in pumps:
            p_node.append(idx[p.node])
            dest = mine.nodes[idx[p.to_node]] if p.to_node else None
            if dest is not None and dest.kind in BOUNDARY_KINDS:
                # a boundary holds no water: what a pump delivers there leaves the mine (it
                # was added to the boundary's volume and lost from the balance: 150 m3 of
                # 360 m3 in 30 min), lifted to that boundary's level
                p_to.append(-1)
                p_zout.append(dest.fixed_level if dest.kind == "outlet" and dest.outlet == "fixed" else dest.z)
            else:
                p_to.append(idx[p.to_node] if p.to_node else -1)
                p_zout.append(float(zout))
            p_c0.append(len(ph)); ph.extend(p.curve[:, 0]); pq.extend(p.curve[:, 1]); p_c1.append(len(ph))
            pon.append(p.on_depth); poff.append(p.off_depth)
        self._pmp = (i64(p_node), i64(p_to), i64(p_c0), i64(p_c1), f64(ph), f64(pq), f64(pon), f64(poff),
                     np.zeros(len(p_node), dtype=np.int64), f64(p_zout), np.zeros(len(p_node)))
        st = self.settings
        self._prm = np.array([st.courant, st.wave_courant, st.dt_max, 1.0 if st.advection else 0.0,
                              st.newton_tol, st.dt_min, float(LIMITERS.index(st.limiter))])
        self._acc = np.zeros(9)  # Kahan sums (inflow, outflow, clipped); Newton and CG iterations; cold restarts
        self._thr = np.array([sc.arrival_depth, sc.impassable_depth, sc.impassable_depth_velocity])
        # each roadway's crown (m) at its from and to ends: the water closes its mouth there
        crown_end = np.array([[mine.nodes[idx[r.from_node]].z + r.offset_from + net.r_crown[k],
                               mine.nodes[idx[r.to_node]].z + r.offset_to + net.r_crown[k]]
                              for k, r in enumerate(mine.roadways)], dtype=np.float64).reshape(nr, 2)
        self._hz = (np.zeros(nn), np.full(nn, np.nan), np.full(nn, np.nan), np.zeros(nn),
                    np.full(nr, np.nan), np.zeros(nr), net.vfull, np.full(nn, np.nan), np.full(nn, np.nan), np.zeros(nn),
                    crown_end)
        self._dt_prev = st.dt_max
        for nid, lev in sc.initial_level.items():
            self.fill_to_level(lev, around=nid)
        self.storage0 = self.storage_volume()

    # ------------------------------------------------------------------ state
    def fill_to_level(self, level: float, around: str | None = None):
        """Still water at ``level`` (m): every volume whose floor lies below it, in the
        part of the network connected to node ``around`` through volumes below the
        level (the whole mine when None)."""
        net = self.net
        nv = net.n_volumes
        below = net.vz0 < level
        reach = np.zeros(nv, dtype=bool)
        if around is None:
            reach[:] = below
        else:
            start = self.mine.node_index()[around]
            if not below[start]:
                return
            # flood fill through faces whose invert lies below the level
            adj = [[] for _ in range(nv)]
            for f in range(net.n_faces):
                if net.fz[f] < level:
                    adj[net.fL[f]].append(net.fR[f]); adj[net.fR[f]].append(net.fL[f])
            stack = [start]
            reach[start] = True
            while stack:
                v = stack.pop()
                for w in adj[v]:
                    if not reach[w] and below[w]:
                        reach[w] = True
                        stack.append(w)
        for v in np.nonzero(reach & self._is_unknown)[0]:
            Vv, _ = K._vol(int(v), float(level), self._net_t)
            self.V[v] = Vv
            self.eta[v] = level if Vv > 0 else net.vz0[v]
        for rd in range(net.n_roadways):
            c0, n = net.r_cell0[rd], net.r_ncell[rd]
            if np.any(self.V[c0:c0 + n] > 0):
                self._r_active[rd] = True
        self.storage0 = self.storage_volume()

    def cell_chainage(self) -> tuple[np.ndarray, np.ndarray]:
        """(roadway index, distance from the roadway's from-node in m) of every volume's
        centre; nodes get roadway -1 and distance 0."""
        net = self.net
        road = net.vroad.copy()
        s = np.zeros(net.n_volumes)
        for rd in range(net.n_roadways):
            c0, n = net.r_cell0[rd], net.r_ncell[rd]
            dx = net.r_length[rd] / (n + 1)
            s[c0:c0 + n] = dx * np.arange(1, n + 1)
        return road, s

    def set_levels(self, volumes, level: float):
        """Still water at ``level`` (m) in the given volumes (indices or a mask): an
        initial condition for tests and studies (dam breaks, lakes at rest)."""
        vols = np.nonzero(volumes)[0] if np.asarray(volumes).dtype == bool else np.asarray(volumes, dtype=int)
        for v in vols:
            if not self._is_unknown[v]:
                continue
            Vv, _ = K._vol(int(v), float(level), self._net_t)
            self.V[v] = Vv
            self.eta[v] = level if Vv > 0 else self.net.vz0[v]
        net = self.net
        for rd in range(net.n_roadways):
            c0, n = net.r_cell0[rd], net.r_ncell[rd]
            if np.any(self.V[c0:c0 + n] > 0):
                self._r_active[rd] = True
        self.storage0 = self.storage_volume()

    def storage_volume(self) -> float:
        """Water held in the mine (m^3)."""
        return float(math.fsum(self.V[self._is_unknown]))

    @property
    def inflow_volume(self) -> float:
        return float(self._acc[0])

    @property
    def outflow_volume(self) -> float:
        return float(self._acc[2])

    @property
    def clipped_volume(self) -> float:
        return float(self._acc[4])

    def mass_balance_error(self) -> float:
        """inflow - outflow - storage change (m^3); should be rounding noise."""
        return self.inflow_volume - self.outflow_volume - (self.storage_volume() - self.storage0)

    # ------------------------------------------------------------------ report values
    def _report_fields(self):
        """(node depth, node level, roadway depth, roadway fraction full), see
        kernels.report_fields."""
        net = self.net
        out = (np.empty(net.n_nodes), np.empty(net.n_nodes), np.empty(net.n_roadways), np.empty(net.n_roadways))
        K.report_fields(self._net_t, self.eta, self.V, self._Af, self._mode, self.Q, net.r_crown, *out)
        return out

    def node_depth(self) -> np.ndarray:
        """Water depth at each node (m), see kernels.node_water_depth."""
        return self._report_fields()[0]

    def node_level(self) -> np.ndarray:
        """Water surface at each node (m): floor plus depth; where the node is surcharged,
        the piezometric level of its volume."""
        return self._report_fields()[1]

    def _mid_faces(self):
        net = self.net
        return net.r_face0 + net.r_ncell // 2, net.r_face0 + (net.r_ncell + 1) // 2

    def edge_discharge(self) -> np.ndarray:
        f1, f2 = self._mid_faces()
        return 0.5 * (self.Q[f1] + self.Q[f2])

    def edge_velocity(self) -> np.ndarray:
        f1, f2 = self._mid_faces()
        a = 0.5 * (self._Af[f1] + self._Af[f2])
        q = self.edge_discharge()
        return np.where(a > 1e-6, q / np.maximum(a, 1e-6), 0.0)

    def edge_depth(self) -> np.ndarray:
        """Deepest water in each roadway (m): over its cells, or at its ends."""
        return self._report_fields()[2]

    def edge_filled(self) -> np.ndarray:
        """Fraction of each roadway full to the roof: its cells, or, for a roadway too
        short to hold a cell of its own, whether the water at both ends is over its roof."""
        return self._report_fields()[3]

    def mesh(self) -> NetworkMesh:
        m, net = self.mine, self.net
        idx = m.node_index()
        return NetworkMesh(
            node_id=[n.id for n in m.nodes], node_x=np.array([n.x for n in m.nodes]),
            node_y=np.array([n.y for n in m.nodes]), node_z=np.array([n.z for n in m.nodes]),
            node_kind=[n.kind for n in m.nodes], edge_id=[r.id for r in m.roadways],
            edge_nodes=np.array([[idx[r.from_node], idx[r.to_node]] for r in m.roadways], dtype=np.int64).reshape(-1, 2),
            edge_length=net.r_length.copy(), edge_height=np.array([r.section.height for r in m.roadways]),
            edge_full_area=np.array([r.section.full_area for r in m.roadways]), crs=m.crs, mine_name=m.name)

    def snapshot(self) -> Snapshot:
        depth, lev, edge_depth, edge_filled = self._report_fields()
        return Snapshot(time=self.time, node_depth=depth, node_level=lev, edge_discharge=self.edge_discharge(),
                        edge_velocity=self.edge_velocity(), edge_depth=edge_depth, edge_filled=edge_filled,
                        flooded_volume=self.storage_volume(), inflow_volume=self.inflow_volume,
                        outflow_volume=self.outflow_volume)

    def summary(self) -> Summary:
        d_old, arrival, impassable, maxdepth, filled, maxq, _, imp_depth, imp_dv, _, _ = self._hz
        err = self.mass_balance_error()
        scale = max(self.inflow_volume, self.storage0, 1e-300)
        sc = self.scenario
        return Summary(arrival_time=arrival.copy(), impassable_time=impassable.copy(),
                       impassable_depth_time=imp_depth.copy(), impassable_depth_velocity_time=imp_dv.copy(),
                       max_water_depth=maxdepth.copy(),
                       filled_time=filled.copy(), max_discharge=maxq.copy(), arrival_depth=sc.arrival_depth,
                       impassable_depth=sc.impassable_depth, impassable_depth_velocity=sc.impassable_depth_velocity,
                       mass_balance_error=err, mass_balance_relative_error=abs(err) / scale,
                       extra={"steps": self.steps, "clipped_volume_m3": self.clipped_volume,
                              "confined": None if self._confined is None else dict(self._confined),
                              "confined_parts": [dict(c, part=label) for (label, _, _), c
                                                 in zip(self._closed, self._part_confined) if c is not None],
                              "warnings": self.confinement_warnings() or self.surge_warnings(),
                              "newton_iterations": int(self._acc[6]), "cg_iterations": int(self._acc[7]),
                              "newton_cold_restarts": int(self._acc[8])})

    def scenario_dict(self) -> dict:
        sc = self.scenario
        return {"mine": self.mine.name, "duration_s": sc.duration, "report_interval_s": sc.report_interval,
                "inrushes": [{"node": i.node, **i.hydrograph.to_dict()} for i in self.inrushes],
                "pumps": sc.pumps, "start_time": sc.start_time,
                "settings": {**asdict(self.settings), "scheme": self.settings.scheme}}

    # ------------------------------------------------------------------ stepping
    def fail_pump(self, pump_id: str):
        """Pump ``pump_id`` fails now (power lost, drowned) and stays off for the rest of the
        run: it stops pumping and never restarts, whatever the depth at its suction."""
        ids = [p.id for p in (self.mine.pumps if self.scenario.pumps else [])]
        if pump_id not in ids:
            raise MineError(f"pump {pump_id!r} is not in this run (pumps: {', '.join(ids) or 'none'})")
        k = ids.index(pump_id)
        on_depth, state, flow = self._pmp[6], self._pmp[8], self._pmp[10]
        state[k] = 0
        on_depth[k] = math.inf   # kernels.step starts a pump only at its on-depth
        flow[k] = 0.0

    def set_inflow_rate(self, node_id: str, rate_m3s: float, speed_m_s: float | None = None):
        """From now on, ``rate_m3s`` (m^3/s) flows in at exchange node ``node_id``; a negative
        rate takes water out (a patch's emitter drawing on the network): the caller keeps
        it within what the node holds, since positivity clips the rest (``clipped_volume``).

        ``speed_m_s``: the speed (m/s, >= 0) with which that water enters the roadway that
        leaves the node (a patch's outlet hands over the momentum that crossed it with its
        mass); the node's end face then takes in that momentum, ``rate * speed``, instead
        of passing its own speed on.  ``None`` (and any outflow) hands over none.  Only for
        a node with one open roadway, where the direction of that speed is the roadway's."""
        if node_id not in self._exchange_k:
            raise MineError(f"node {node_id!r} is not an exchange node of this model")
        if not math.isfinite(rate_m3s):
            raise MineError(f"inflow at {node_id!r} must be a finite rate, got {rate_m3s!r}")
        v = self._src[0][self._exchange_k[node_id]]
        if speed_m_s is None or rate_m3s <= 0.0:
            self._node_uin[v] = np.nan
        else:
            if not (math.isfinite(speed_m_s) and speed_m_s >= 0.0):
                raise MineError(f"inflow speed at {node_id!r} must be a finite speed >= 0 m/s, got {speed_m_s!r}")
            net = self.net
            open_roads = [self.mine.roadways[r].id for r in range(net.n_roadways)
                          if v in (net.r_from[r], net.r_to[r]) and not self.roadway_closed[r]]
            if len(open_roads) != 1:
                raise MineError(f"an inflow speed at {node_id!r} needs one open roadway there to enter, not "
                                f"{len(open_roads)} ({', '.join(open_roads) or 'none'}): close the others "
                                f"(close_roadways) or hand the water over without a speed")
            self._node_uin[v] = speed_m_s
        self._src[2][self._exchange_k[node_id]] = rate_m3s

    def close_roadways(self, roadway_ids, closed: bool = True):
        """Close (or reopen) roadways: a closed roadway carries no water, whatever the
        levels at its ends (the part of the mine an SPH patch computes instead)."""
        ids = {r.id: k for k, r in enumerate(self.mine.roadways)}
        for rid in roadway_ids:
            if rid not in ids:
                raise MineError(f"roadway {rid!r} is not in the mine")
            k = ids[rid]
            self.roadway_closed[k] = closed
            if closed:
                net = self.net
                f0, n = net.r_face0[k], net.r_ncell[k]
                if np.any(self.V[net.r_cell0[k]:net.r_cell0[k] + n] > 0):
                    raise MineError(f"roadway {rid!r} holds water: only a dry roadway can be closed")
                self._r_active[k] = False
                for a in (self.Q, self._uf, self._Af):
                    a[f0:f0 + n + 1] = 0.0
                self._mode[f0:f0 + n + 1] = 0

    def deposit(self, volume_index: int, volume_m3: float):
        """Add ``volume_m3`` of still water to network volume ``volume_index`` (a node or a
        cell), booked as inflow there: water handed over from outside (a patch's contents
        when it closes).  The level follows from the new volume."""
        v = int(volume_index)
        if not (math.isfinite(volume_m3) and volume_m3 >= 0.0) or not self._is_unknown[v]:
            raise MineError(f"cannot deposit {volume_m3!r} m3 into {self.describe_volume(v)}")
        if volume_m3 == 0.0:
            return
        self.V[v] += volume_m3
        K._add_kahan(self._acc, 0, volume_m3)
        if v < self.net.n_nodes:
            self.node_inflow[v] += volume_m3
        self.eta[v] = self._level_of(v, self.V[v])
        rd = int(self.net.vroad[v])
        if rd >= 0:
            self._r_active[rd] = True

    def withdraw(self, volume_index: int, volume_m3: float):
        """Take ``volume_m3`` (at most what it holds) out of network volume ``volume_index``,
        booked as negative inflow there: water handed to outside (a patch taking over a
        node)."""
        v = int(volume_index)
        if not (math.isfinite(volume_m3) and 0.0 <= volume_m3 <= self.V[v] * (1 + 1e-12)) or not self._is_unknown[v]:
            raise MineError(f"cannot withdraw {volume_m3!r} m3 from {self.describe_volume(v)} "
                            f"(it holds {self.V[v]:.6g} m3)")
        volume_m3 = min(volume_m3, float(self.V[v]))
        self.V[v] -= volume_m3
        K._add_kahan(self._acc, 0, -volume_m3)
        if v < self.net.n_nodes:
            self.node_inflow[v] -= volume_m3
        self.eta[v] = self._level_of(v, self.V[v])

    def _level_of(self, v: int, volume: float) -> float:
        """The level (m) at which volume v holds ``volume`` m^3 (bisection to 1e-12 m)."""
        lo = float(self.net.vz0[v])
        if volume <= 0.0:
            return lo
        hi = lo + 1.0
        while K._vol(v, hi, self._net_t)[0] < volume:
            hi = lo + 2.0 * (hi - lo)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if K._vol(v, mid, self._net_t)[0] < volume:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-12:
                break
        return hi

    def suspend_inrush(self, node_id: str, suspended: bool = True):
        """Stop (or restart) the network's own inflow at inrush node ``node_id``: while a
        patch there receives the hydrograph itself.  Restarting resumes the hydrograph
        where it stands in time."""
        hits = [k for k, i in enumerate(self.inrushes) if i.node == node_id]
        if not hits:
            raise MineError(f"node {node_id!r} has no inrush in this run")
        for k in hits:
            self._src[5][k] = 0.0 if suspended else self.inrushes[k].hydrograph.stop_time

    def set_boundary_level(self, node_id: str, level_m: float):
        """The water level (m) held at fixed-level outlet ``node_id`` from now on."""
        i = self.mine.node_index()[node_id]
        if self.net.vkind[i] != FIXED:
            raise MineError(f"node {node_id!r} is not a fixed-level outlet")
        if not math.isfinite(level_m):
            raise MineError(f"level at {node_id!r} must be finite, got {level_m!r}")
        self._bc[i] = level_m

    def advance_to(self, t_end: float, max_steps: int = 200_000):
        """Advance the model state to time ``t_end`` (s)."""
        while self.time < t_end:
            status, t, dt, steps, where = K.advance(self.time, self._dt_prev, float(t_end), self._net_t, self._topo,
                                                   self._state_tuple(), (self._wk0, self._wk1, self._ymean, self.node_inflow, self.node_outflow,
                                                    self.roadway_closed), self._src, self._pmp,
                                                   self._prm, self._acc, self._hz, self._thr, max_steps)
            self.time = float(t)
            self._dt_prev = float(dt)
            self.steps += int(steps)
            if status != K.OK:
                self._fail(status, where, dt)
        self._note_confinement()

    def _closed_part_masks(self):
        """``(label, node ids, volume mask)`` of each part of the mine that water cannot
        leave (no outlet, shaft top or pump out: ``mines.validate``), other than the whole
        mine, which ``_confined`` watches."""
        from mines.validate import _closed_parts
        net = self.net
        index = self.mine.node_index()
        out = []
        for comp in _closed_parts(self.mine, reached_only=False):
            if len(comp) == len(self.mine.nodes):
                continue
            mask = np.zeros(net.n_volumes, dtype=bool)
            inside = set(comp)
            for nid in comp:
                mask[index[nid]] = True
            for rd, r in enumerate(self.mine.roadways):
                if r.from_node in inside:
                    c0 = int(net.r_cell0[rd])
                    mask[c0:c0 + int(net.r_ncell[rd])] = True
            label = (f"the closed part of {len(comp)} node{'s' if len(comp) > 1 else ''} "
                     f"({', '.join(comp[:4])}{', ...' if len(comp) > 4 else ''})")
            out.append((label, comp, mask & self._is_unknown))
        return out

    def _note_confinement(self):
        """Note when the mine's water first stands confined everywhere (no volume dry,
        none with a free surface) and, from then on, the water forced in on top and the
        highest level: with nowhere to go, more inflow only compresses the water in the
        roadways' pressure slot (``Settings.celerity``), and the levels that follow are
        the slot's, not a forecast.  The same for each closed part of the mine (one that
        water cannot leave), which fills while the rest of the mine is open.  Checked at
        the end of every ``advance_to``."""
        if self.inflow_volume <= 0.0:
            return
        if self._confined is None and not K.any_open_volume(self._net_t, self.eta, self.V, self._is_unknown,
                                                             self._slot_area):
            self._confined = {"since_s": self.time, "storage_m3": self.storage_volume(), "forced_m3": 0.0,
                              "level_max_m": -math.inf}
        if self._confined is not None:
            c = self._confined
            c["forced_m3"] = max(c["forced_m3"], self.storage_volume() - c["storage_m3"])
            c["level_max_m"] = max(c["level_max_m"], float(self.eta[self._is_unknown].max()))
        for k, (_, _, mask) in enumerate(self._closed):
            held = float(self.V[mask].sum())
            if self._part_confined[k] is None:
                if not mask.any() or K.any_open_volume(self._net_t, self.eta, self.V, mask, self._slot_area):
                    continue
                self._part_confined[k] = {"since_s": self.time, "storage_m3": held, "forced_m3": 0.0,
                                          "level_max_m": -math.inf}
            c = self._part_confined[k]
            c["forced_m3"] = max(c["forced_m3"], held - c["storage_m3"])
            c["level_max_m"] = max(c["level_max_m"], float(self.eta[mask].max()))

    def confinement_warnings(self) -> list[str]:
        """The warnings for water forced into the mine, or into a closed part of it,
        already full everywhere.  Forced water above g 100 m / a^2 of what it held (1e-3
        at the default a = 1000 m/s) is more than a 100 m rise of head compresses into it
        (dV/V = g dH / a^2): past that the levels are the slot's, not the rock's."""
        from mines.measures import highest_roof
        out = []
        if self._confined is not None:
            out.append(self._confinement_text("the mine", self._confined, highest_roof(self.mine),
                                              "Give the mine its way out (an outlet or shaft_top node, or a pump "
                                              "out of the mine), or an inrush that stops"))
        for (label, comp, _), c in zip(self._closed, self._part_confined):
            if c is None:
                continue
            part = copy.copy(self.mine)
            inside = set(comp)
            part.nodes = [n for n in self.mine.nodes if n.id in inside]
            part.roadways = [r for r in self.mine.roadways if r.from_node in inside]
            out.append(self._confinement_text(label, c, highest_roof(part),
                                              "Join it to the rest of the mine if a roadway does, give it its way "
                                              "out, or an inrush that stops"))
        return [w for w in out if w]

    def surge_warnings(self) -> list[str]:
        """A warning when the water's head at some node stood more than ``SURGE_MARGIN_M``
        over the mine's highest roof (``summary`` gives it only where no confinement warning
        says why the levels rose, which has its own text): that is the head
        needed to push an inflow the roadways cannot carry through them, or a surge held in
        their elastic storage after a step they could not pass; either way the depths there
        are not a forecast (1,000 m3/s into the demo read 1,705 m without a word)."""
        from mines.measures import highest_roof
        if self.inflow_volume <= 0.0:
            return []
        roof = highest_roof(self.mine)
        z = np.array([n.z for n in self.mine.nodes], dtype=np.float64)
        level = z + self._hz[3]
        over = level - roof
        k = int(np.argmax(over))
        if not over[k] > SURGE_MARGIN_M:
            return []
        others = int(np.count_nonzero(over > SURGE_MARGIN_M)) - 1
        nid = self.mine.nodes[k].id
        return [f"{self.mine.source}: the water's head at {nid} reached {level[k]:,.1f} m ({self._hz[3][k]:,.1f} m "
                f"over its floor), {over[k]:,.1f} m over the mine's highest roof ({roof:,.1f} m)"
                + (f", and over it by more than {SURGE_MARGIN_M:g} m at {others} other node{'s' if others > 1 else ''}"
                   if others > 0 else "")
                + ": the roadways there ran full, and a head that high is what it would take to push an inflow "
                "they cannot carry through them, or a pressure surge held in their small elastic storage (wave "
                f"speed {self.settings.celerity:g} m/s) after a time step they could not pass; no mine's rock and no "
                "real inrush hold it, so the depths there are not a forecast. Check the inflow's rate and units, "
                "or run with a smaller --dx"]

    def confinement_warning(self) -> str | None:
        """The first of ``confinement_warnings`` (the whole mine's if any), or None."""
        w = self.confinement_warnings()
        return w[0] if w else None

    def _confinement_text(self, label, c, roof_m, fix) -> str | None:
        if c["forced_m3"] <= K.G * 100.0 / self.settings.celerity ** 2 * c["storage_m3"]:
            return None
        t = c["since_s"]
        when = f"t = {t:,.0f} s ({t / 3600:.2f} h)"
        return (f"{self.mine.source}: by {when} {label} was full everywhere (every roadway, node "
                f"and sump full to its roof, no free surface left) and water still flowed in faster than it left: "
                f"{c['forced_m3']:,.0f} m3 more after that. Water cannot be pressed into rock that far; the model "
                f"holds it only in the small elastic storage of full roadways (wave speed "
                f"{self.settings.celerity:g} m/s), so the levels after that (up to "
                f"{c['level_max_m']:,.1f} m; the highest roof is at {roof_m:,.1f} m) are not a "
                f"forecast: a real inrush would slow or stop against that pressure. {fix}")

    def _state_tuple(self):
        return (self.V, self.eta, self.Q, self._Af, self._uf, self._mode, self._sgn, self._cf, self._df,
                self._r_active, self._node_src, self._node_uin)

    def describe_volume(self, v: int) -> str:
        net = self.net
        if v < 0:
            return "the network"
        if v < net.n_nodes:
            return f"node {self.mine.nodes[v].id!r}"
        rd = int(net.vroad[v])
        k = v - int(net.r_cell0[rd])
        return f"roadway {self.mine.roadways[rd].id!r} (cell {k + 1} of {int(net.r_ncell[rd])})"

    def _fail(self, status, where, dt):
        place = self.describe_volume(int(where))
        t = self.time
        if status == K.ERR_NEWTON:
            msg = f"the level solver did not converge at t = {t:.3f} s in {place} (dt = {dt:.3g} s)"
        elif status == K.ERR_NAN:
            msg = f"the solution became non-finite at t = {t:.3f} s in {place}"
        else:
            msg = (f"the time step fell to {dt:.3g} s (below dt_min = {self.settings.dt_min} s) at t = {t:.3f} s "
                   f"near {place}")
        raise SolverError(msg, t, place)

    def run(self, duration: float | None = None, report_interval: float | None = None, observers=(),
            progress=None) -> "Results":
        """Run from the current time to ``duration`` (s), reporting every
        ``report_interval`` (s). Observers get ``open(mesh)``, ``write(snapshot)`` at
        every report time (including t = 0) and ``close(summary)`` at the end.
        ``progress(t, duration, steps, wall_s)`` is called after each report."""
        return run_reporting(self, duration, report_interval, observers, progress)


def run_reporting(model, duration=None, report_interval=None, observers=(), progress=None, on_report=None):
    """The controller of a run: advance ``model`` (a FloodModel, or anything with its
    ``mesh``, ``snapshot``, ``advance_to``, ``summary``, ``scenario``, ``steps`` and
    ``time``) report by report, handing the mesh, each snapshot and the summary to the
    observers; ``on_report()`` runs before each snapshot is taken (t = 0 included)."""
    duration = model.scenario.duration if duration is None else float(duration)
    dtr = model.scenario.report_interval if report_interval is None else float(report_interval)
    if not (math.isfinite(duration) and duration > 0):
        raise MineError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (math.isfinite(dtr) and dtr > 0):
        raise MineError(f"report interval must be a positive number of seconds, got {dtr!r}")
    mesh = model.mesh()
    results = Results(mesh)
    obs = [results, *observers]
    for o in obs:
        o.open(mesh)
    wall0 = _time.perf_counter()
    if on_report is not None:
        on_report()
    snap = model.snapshot()
    for o in obs:
        o.write(snap)
    n_rep = int(math.ceil(duration / dtr - 1e-9))
    for k in range(1, n_rep + 1):
        model.advance_to(min(k * dtr, duration))
        if on_report is not None:
            on_report()
        snap = model.snapshot()
        for o in obs:
            o.write(snap)
        if progress is not None:
            progress(model.time, duration, model.steps, _time.perf_counter() - wall0)
    summ = model.summary()
    summ.extra["wall_s"] = _time.perf_counter() - wall0
    for o in obs:
        o.close(summ)
    return results


class Results:
    """An observer that keeps every report in memory (fine for tests and small mines;
    long forecasts of big mines go straight to a writer)."""

    def __init__(self, mesh: NetworkMesh):
        self.mesh = mesh
        self.snapshots: list[Snapshot] = []
        self.summary: Summary | None = None

    def open(self, mesh):
        self.mesh = mesh

    def write(self, snap: Snapshot):
        self.snapshots.append(snap)

    def close(self, summary: Summary):
        self.summary = summary

    @property
    def times(self) -> np.ndarray:
        return np.array([s.time for s in self.snapshots])

    def series(self, name: str) -> np.ndarray:
        return np.array([getattr(s, name) for s in self.snapshots])

    def node(self, node_id: str, name: str = "node_depth") -> np.ndarray:
        i = self.mesh.node_id.index(node_id)
        return self.series(name)[:, i]

    def edge(self, edge_id: str, name: str = "edge_discharge") -> np.ndarray:
        i = self.mesh.edge_id.index(edge_id)
        return self.series(name)[:, i]

    def arrival(self, node_id: str) -> float:
        return float(self.summary.arrival_time[self.mesh.node_id.index(node_id)])
