"""The hybrid 1D-3D model: SPH patches coupled online into the network.

A patch covers a node and a stub of every roadway that meets it (``mines.pieces``);
the network computes the rest of the mine.  Each such roadway is cut where its stub
ends (``mines.edit.cut_roadway``): the network keeps the node and the stub as a roadway
of its own, closed while the patch runs, and a new junction at the cut -- the
*interface node*, where water crosses between the two models.

Exchange, every coupling interval ``[t0, t1]`` (each side sub-cycles with its own step):

1. The patch runs first.  Its emitter (at the end of the stub that leads towards the
   inrush) injects the water the network holds at that stub's interface node above
   the level the patch keeps there (less one particle layer, so that whole layers of
   particles never overdraw the node); at an inrush node, the inrush hydrograph's
   volume over the interval.  Each outflow stub ends in a ``LevelOutlet``: the
   network's depth and velocity at that interface node hold the water beyond it, so
   backwater reaches the patch.
2. The network then runs over the same interval with what the patch measured: the
   mass each outlet removed flows into its interface node at a constant rate; the
   water the emitter injected (less what backed up over it) is drawn from the inflow
   interface node at a constant rate.  The network keeps its inflow interface node at
   the depth the patch's water stands there when the patch is backed up over its
   emitter (backwater upstream).

So every crossing is counted once by each side: the SPH by the particles' mass (kg,
as m^3 at rho0), the network by its per-node exchange counters (``FloodModel.
node_inflow``), and the two agree to rounding (``Interface.mismatch_m3``).

An online patch that becomes quasi-steady turns its own state into a closure
measurement and goes on as a junction table (``coupling.closure``); a closure patch
does that from the start, with a measurement of its own.  A patch closes when its
wall-time budget is spent or when asked (``close_patch``), or -- if
``on_failure="network"`` -- when it fails: its water goes into the network volumes it
lies in (the node and the interface nodes, by where each particle is), the stub
roadways reopen, and the network carries on alone there.  docs/hybrid.md has the
measurements.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace

import numpy as np

from floodnet.model import FloodModel, Scenario, Settings, SolverError
from floodnet.report import Snapshot, Summary
from mines import Mine
from mines.edit import cut_node_id, cut_roadway, stub_roadway_id
from mines.errors import MineError

from . import detail

RHO0 = detail.RHO0
#: default coupling interval (s): the network's step near a patch is a few seconds, the
#: SPH step ~1e-3 s; 0.5 s keeps the one-interval lag of each exchange below the time
#: water needs to cross a stub (4-10 m at 1-3 m/s)
COUPLING_INTERVAL_S = 0.5
#: default particle spacing of a patch (m): the coarsest a 3.6 m heading allows with a
#: two-row inflow face; a patch at 0.2 m costs ~2x as much (docs/hybrid.md)
PATCH_DX_M = 0.25
#: a closure patch measures again when the conditions have been outside its table this
#: long (s)
REMEASURE_AFTER_S = 30.0
#: exchange interval (s) while only junction tables run: they hold a node's water for
#: one interval, short beside the minutes a front takes between nodes
CLOSURE_INTERVAL_S = 2.0


class CouplingError(SolverError):
    """A patch failed; the message names the patch and the time."""

    def __init__(self, message: str, node: str, time_s: float):
        super().__init__(message, time_s, f"patch at {node!r}")
        self.node = node


@dataclass
class Interface:
    """One stub end: where a roadway's water crosses between patch and network."""

    roadway: str                 # the mine's roadway
    role: str                    # "inflow" (network -> patch) or "outflow" (patch -> network)
    net_node: str                # the interface node (the cut) in the network
    net_index: int
    sph_m3: float = 0.0          # crossed into the network, as the patch counts it (m^3 at rho0)
    net_m3: float = 0.0          # crossed into the network, as the network counts it
    last_rate: float = 0.0       # m^3/s into the network over the last interval
    #: m/s along the roadway, leaving the patch: the mean speed of the water that crossed
    #: the outlet over the last interval (its momentum over its mass), handed to the network
    #: with that water; None where none crossed (and at the inflow stub)
    last_speed: float | None = None
    momentum_kgms: float = 0.0   # momentum along the roadway that crossed into the network (kg m/s)
    series: list = field(default_factory=list)   # (t, rate m^3/s into the network)

    @property
    def mismatch_m3(self) -> float:
        return self.sph_m3 - self.net_m3


@dataclass
class Patch:
    node: str
    piece: object
    layout: object               # online: the SPH patch (None for a closure patch)
    sim: object
    means: object
    interfaces: list
    inrush: object | None        # the Hydrograph fed straight to the patch (an inrush at the node)
    budget_s: float | None
    mode: str = "online"         # "online" or "closure"
    online: bool = True          # still the patch's (False: closed, the network's for good)
    phase: str = "sph"           # closure: "network" (no table yet, or no flow) or "table"
    table: object = None         # closure: coefficients.JunctionTable
    surrogate: object = None     # closure: closure.Surrogate, while phase == "table"
    q_smooth: float = 0.0        # closure: m^3/s reaching the node, smoothed
    q_min: float = 0.0           # closure: the smallest inflow the patch resolves (m^3/s)
    measurements: list = field(default_factory=list)
    measuring_stopped: bool = False   # closure: a measurement showed no split; no more are started
    outside_s: float = 0.0       # closure: how long the conditions have been outside the table
    window: dict = field(default_factory=lambda: {"t": 0.0, "in": 0.0, "out": {}})
    switched_at: float | None = None   # online: when it became quasi-steady and went on as a table
    frames: list = field(default_factory=list)   # (detail.Frame, probe row) at report times, when recorded
    closed_at: float | None = None
    closed_why: str = ""
    carry_m3: float = 0.0        # inrush water owed to the emitter, not yet injected
    inrush_m3: float = 0.0       # inrush volume that has reached the patch
    back_m3: float = 0.0         # water that backed up over the emitter (returned)
    wall_s: float = 0.0
    steps: int = 0
    node_depth: float = 0.0      # m, latest mean depth at the node
    node_speed: float = 0.0      # m/s, latest plan speed of the water there
    probe_depth: list = field(default_factory=list)
    peak_particles: int = 0
    handed_m3: float = 0.0       # water put into the patch node on closing (m^3)
    inflow_keep_m3: float = 0.0  # table after an online patch: water left at the inflow interface node (m^3)
    pending: tuple | None = None  # online: the interval's crossings, judged once the network has run it
    observers: list = field(default_factory=list)   # online: more observers of the SPH run (a study's probes)

    @property
    def water_m3(self) -> float:
        """Water in the patch (m^3 at rho0), and inrush water owed to its emitter; for a
        closure patch, the water its junction table holds."""
        if not self.online:
            return 0.0
        if self.mode == "closure":
            return self.surrogate.stored_m3 if self.phase == "table" else 0.0
        return self.sim.energies()["mass_kg"] / RHO0 + self.carry_m3

    def describe(self) -> dict:
        d = {"node": self.node, "kind": self.piece.kind, "mode": self.mode, "quasi_steady_at_s": self.switched_at,
                "dx_m": self.dx, "online": self.online, "closed_at_s": self.closed_at,
                "closed_because": self.closed_why, "wall_s": self.wall_s, "sph_steps": self.steps,
                "particles_peak": self.peak_particles, "inrush_received_m3": self.inrush_m3,
                "backed_over_emitter_m3": self.back_m3, "handed_to_node_m3": self.handed_m3,
                "interfaces": [{"roadway": i.roadway, "role": i.role, "node": i.net_node,
                                "crossed_sph_m3": i.sph_m3, "crossed_network_m3": i.net_m3,
                                "mismatch_m3": i.mismatch_m3, "crossed_momentum_kg_m_s": i.momentum_kgms}
                               for i in self.interfaces]}
        if self.mode == "closure":
            d["measurements"] = [{"q_in_m3_s": e.q_in, "shares": e.shares, "stored_m3": e.stored_m3,
                                  "transit_s": e.transit_s, "steady": e.steady, "outflow_fraction": e.outflow_fraction, "used": e.usable,
                                  "sim_time_s": e.sim_time_s, "wall_s": e.wall_s,
                                  "from_cache": e.cached} for e in self.measurements]
            d["min_inflow_m3_s"] = self.q_min
        return d

    dx: float = PATCH_DX_M


def design_rate(mine: Mine, scenario: Scenario) -> float:
    """The largest inflow a patch is sized for (m^3/s): the peak of the run's inrushes."""
    inr = scenario.inrushes if scenario.inrushes is not None else mine.inrushes
    peak = 0.0
    for i in inr:
        h = i.hydrograph
        peak += float(np.max(h.rates)) if h.kind == "table" else float(h.rate)
    return peak


class HybridModel:
    """The network model of ``mine`` with online SPH patches at ``patch_nodes``.

    It offers what ``FloodModel`` offers to the forecast command (``run`` with observers,
    ``summary``, ``time``, ``mine``, ``scenario``, ``settings``, ``inrushes``) on the
    *original* mine's mesh: the interface nodes and stub roadways are internal.
    """

    def __init__(self, mine: Mine, scenario: Scenario | None = None, settings: Settings | None = None,
                 patch_nodes=(), *, dx: float = PATCH_DX_M, scheme: str = "stable", backend: str = "cpu",
                 interval: float = COUPLING_INTERVAL_S, budget_s: float | None = None,
                 on_failure: str = "stop", modes: dict | None = None, closure_cache=None,
                 steady_handoff: bool = True, record_frames: bool = False,
                 patch_wall_manning_n: float | None = None):
        """``patch_nodes``: where the patches go; ``modes``: node -> "online" (default) or
        "closure"; ``budget_s``: wall seconds of SPH each patch may spend (online: it
        closes when they are spent; closure: no new measurement after);
        ``closure_cache``: a folder for closure measurements (None: no cache);
        ``steady_handoff``: an online patch that becomes quasi-steady goes on as a junction
        table measured from its own state (False: it runs on until its budget is spent);
        ``patch_wall_manning_n``: the roughness of every patch's SPH walls instead of its
        roadways' Manning n (a study that changes the network's n alone)."""
        self.steady_handoff = steady_handoff
        self.record_frames = record_frames
        from mines.pieces import build_piece
        from sph import schemes

        self.mine = mine
        self.scenario = scenario or Scenario()
        self.settings = settings or Settings()
        if on_failure not in ("stop", "network"):
            raise MineError(f"on_failure must be 'stop' or 'network', got {on_failure!r}")
        if not (math.isfinite(interval) and interval > 0):
            raise MineError(f"the coupling interval must be a positive number of seconds, got {interval!r}")
        for b in (budget_s.values() if isinstance(budget_s, dict) else [budget_s]):
            if b is not None and not (math.isfinite(b) and b > 0):
                raise MineError(f"--detail-budget {b!r}: give a positive number of seconds")
        self.on_failure = on_failure
        self.interval = float(interval)
        self.warnings: list[str] = []
        inrushes = list(self.scenario.inrushes if self.scenario.inrushes is not None else mine.inrushes)
        q_design = design_rate(mine, self.scenario)
        self._q_design = q_design
        if not q_design > 0:
            raise MineError(f"{mine.source}: the run has no inflow, so a patch has nothing to compute")
        self._scheme = schemes.get(scheme)
        self._scheme_name, self._backend, self.dx = scheme, backend, float(dx)
        from .closure import ClosureCache
        self._cache = ClosureCache(closure_cache)
        self._cache_error_said = False
        nodes = list(dict.fromkeys(patch_nodes))
        modes = dict(modes or {})
        for nid, md in modes.items():
            if md not in ("online", "closure"):
                raise MineError(f"patch mode for {nid!r} must be 'online' or 'closure', got {md!r}")
        # 1. the pieces, on the mine as it is
        pieces = []
        for nid in nodes:
            pc = build_piece(_with_inrushes(mine, inrushes), nid, rate=q_design)
            if patch_wall_manning_n is not None:
                pc.stubs = [replace(st, manning_n=float(patch_wall_manning_n)) for st in pc.stubs]
            left = [r.id for r in mine.roadways if nid in (r.from_node, r.to_node)
                    and r.id not in {st.roadway for st in pc.stubs}]
            if left:
                raise MineError(f"{mine.source}: node {nid!r} has a shaft or a roadway steeper than 45 deg "
                                f"({', '.join(left)}); an online patch needs floor-bound roadways only: choose "
                                f"another node")
            pieces.append(pc)
        for a in pieces:
            for s in a.stubs:
                if s.far_node in {b.node for b in pieces if b is not a}:
                    raise MineError(f"{mine.source}: patches at {a.node!r} and {s.far_node!r} share roadway "
                                    f"{s.roadway}; choose nodes that are not neighbours")
        # 2. the network, with every patch roadway cut at its stub's end
        cut = mine
        for pc in pieces:
            for s in pc.stubs:
                cut = cut_roadway(cut, s.roadway, pc.node, s.length)
        cut.inrushes = inrushes
        self.cut_mine = cut
        exch = [cut_node_id(pc.node, s.roadway) for pc in pieces for s in pc.stubs]
        scen = Scenario(**{**self.scenario.__dict__, "inrushes": inrushes})
        self.net = FloodModel(cut, scen, self.settings, exchange_nodes=exch)
        self.inrushes = self.net.inrushes
        nidx = cut.node_index()
        self.n_nodes, self.n_edges = len(mine.nodes), len(mine.roadways)
        # 3. the patches
        self.patches: list[Patch] = []
        for pc in pieces:
            h = None
            if pc.inflow_at != "stub":
                h = next(i.hydrograph for i in inrushes if i.node == pc.node)
            itf = [Interface(s.roadway, s.role, cut_node_id(pc.node, s.roadway),
                             nidx[cut_node_id(pc.node, s.roadway)]) for s in pc.stubs]
            if modes.get(pc.node, "online") == "closure":
                from .closure import JunctionTable
                try:                    # the spacing must suit the piece before water arrives
                    detail._check_resolution(pc, dx)
                except MineError as e:
                    raise MineError(f"patch at {pc.node!r}: " + str(e).replace("--dx", "--detail-dx")) from None
                # the network runs the node until water reaches it fast enough to measure
                p = Patch(pc.node, pc, None, None, None, itf, h, _budget_of(budget_s, pc.node), mode="closure",
                          phase="network",
                          table=JunctionTable(), q_min=detail.smallest_inflow(pc, dx), dx=self.dx)
                self.patches.append(p)
                continue
            self.net.close_roadways([stub_roadway_id(s.roadway) for s in pc.stubs])
            if h is not None:
                self.net.suspend_inrush(pc.node)
            try:
                lay = detail.layout(pc, dx, self._scheme, outlets="level")
            except MineError as e:      # the option is --detail-dx here, not detail's --dx
                raise MineError(f"patch at {pc.node!r}: " + str(e).replace("--dx", "--detail-dx")) from None
            # the patch starts dry: the start water detail.layout puts before the emitter is
            # for a stand-alone run; here every particle comes through the emitter
            lay.start_fluid = np.zeros((0, 3))
            try:
                sim = detail.build_simulation(lay, self._scheme, backend)
            except ValueError as e:
                raise MineError(f"--backend {backend}: {e}" if "backend" in str(e) else str(e)) from None
            lay.emitter.set_speed(0.0)
            means = detail.ProbeMeans(detail.probe_sections(lay, self._scheme.rc_over_dx * dx))
            p = Patch(pc.node, pc, lay, sim, means, itf, h, _budget_of(budget_s, pc.node), dx=self.dx)
            self.patches.append(p)
        self.time = 0.0
        self._haz = _NodeHazards(self.n_nodes, self.scenario)
        self._inflow_direct = 0.0      # inrush water delivered straight to patches (m^3)
        self._handed_to_nodes = 0.0    # net water put into patch nodes and stubs from patches (m^3)
        self.storage0 = self.storage_volume()

    # ------------------------------------------------------------------ accounting
    @property
    def steps(self) -> int:
        return self.net.steps

    def storage_volume(self) -> float:
        """Water in the mine (m^3): the network's and the patches' (with inrush water owed
        to an emitter)."""
        return self.net.storage_volume() + math.fsum(p.water_m3 for p in self.patches)

    def _exchange_in_network(self) -> float:
        """Net volume the network has received from the patches (m^3)."""
        return math.fsum(float(self.net.node_inflow[i.net_index]) for p in self.patches for i in p.interfaces)

    @property
    def inflow_volume(self) -> float:
        """Water that entered the mine (m^3): the network's own inflow (less the water the
        patches handed it) and the inrush water delivered to patches."""
        return self.net.inflow_volume - self._exchange_in_network() - self._handed_to_nodes + self._inflow_direct

    @property
    def outflow_volume(self) -> float:
        return self.net.outflow_volume

    def mass_balance_error(self) -> float:
        return self.inflow_volume - self.outflow_volume - (self.storage_volume() - self.storage0)

    def balance(self) -> dict:
        return {"inflow_m3": self.inflow_volume, "outflow_m3": self.outflow_volume,
                "network_storage_m3": self.net.storage_volume(),
                "patch_storage_m3": math.fsum(p.water_m3 for p in self.patches),
                "storage_change_m3": self.storage_volume() - self.storage0,
                "imbalance_m3": self.mass_balance_error(),
                "interfaces": [{"patch": p.node, "roadway": i.roadway, "role": i.role, "sph_m3": i.sph_m3,
                                "network_m3": i.net_m3, "mismatch_m3": i.mismatch_m3}
                               for p in self.patches for i in p.interfaces]}

    # ------------------------------------------------------------------ stepping
    def advance_to(self, t_end: float, tick=None):
        """Advance to ``t_end`` (s); ``tick()`` is called after each coupling interval."""
        tick = tick or getattr(self, "_tick", None)
        while self.time < t_end - 1e-9:
            if any(p.online and p.mode == "online" for p in self.patches):
                t1 = min(self.time + self.interval, t_end)
            elif any(p.online for p in self.patches):
                # junction tables need no SPH-scale exchange: their lag is this interval
                t1 = min(self.time + max(self.interval, CLOSURE_INTERVAL_S), t_end)
            else:
                t1 = t_end
            self._interval(self.time, t1)
            self.time = t1
            if tick is not None:
                tick()

    def _record(self):
        """A frame of every online patch's water, for --render."""
        from sph.surface import simulation_surface
        from sph.particles import FLUID
        for p in self.patches:
            if not (p.online and p.mode == "online"):
                continue
            pa = p.sim.particles
            fl = pa.kind == FLUID
            mask = simulation_surface(p.sim)[0][fl] if fl.any() else np.zeros(0, bool)
            fr = detail.Frame(self.time, pa.pos[fl].copy(), pa.vel[fl].copy(), (pa.m / pa.rho)[fl], mask)
            row = [self.time]
            rate = {i.roadway: i.last_rate for i in p.interfaces}
            for st, d in zip(p.piece.stubs, p.probe_depth or [0.0] * len(p.piece.stubs)):
                q = rate.get(st.roadway, 0.0)
                row += [d, -q if st.role == "inflow" else q]
            p.frames.append((fr, row))

    def _interval(self, t0: float, t1: float):
        net = self.net
        rates, resume = {}, []
        for p in self.patches:
            if not p.online:
                continue
            if p.mode == "closure":
                try:
                    rates.update(self._run_closure(p, t0, t1))
                except _PatchFailed as pf:
                    msg = f"closure patch at {p.node!r} failed measuring at t = {t0:.2f} s: {pf.error}"
                    if self.on_failure == "stop":
                        raise CouplingError(msg + "; rerun with --patches none, or let the network take the "
                                                  "patch over with --on-patch-failure network", p.node, t0) from pf
                    self.warnings.append(msg + "; the network took its node over")
                    self._abandon(p, t0)
                continue
            if p.budget_s is not None and p.wall_s >= p.budget_s:
                self.close_patch(p, f"its wall-time budget of {p.budget_s:g} s was spent", t0)
                continue
            try:
                rates.update(self._run_patch(p, t0, t1))
            except _PatchFailed as pf:
                e = pf.error
                msg = f"patch at {p.node!r} failed at t = {p.sim.t:.2f} s: {e}"
                if self.on_failure == "stop":
                    raise CouplingError(msg + "; rerun with --patches none, or let the network take the "
                                              "patch over with --on-patch-failure network", p.node, t0) from e
                self.warnings.append(msg + "; the network took its node over")
                # the patch took this interval's inrush water: the network's inrush there
                # restarts at the interval's end
                self._abandon(p, t0, resume_inrush=False)
                resume.append(p)
                # what crossed before it failed still reaches the network, over this interval
                rates.update(pf.rates)
        # the water an SPH patch's outlet passes on enters the roadway with the momentum it
        # crossed with; a junction table's water (and a failed patch's last) with none
        speeds = {i.net_node: i.last_speed for p in self.patches if p.online and p.mode == "online"
                  for i in p.interfaces}
        for nid, q in rates.items():
            net.set_inflow_rate(nid, q, speeds.get(nid))
        try:
            net.advance_to(t1)
        except SolverError:
            raise
        for p in resume:
            if p.inrush is not None:
                net.suspend_inrush(p.node, False)
            for i in p.interfaces:       # the crossings of its last interval are delivered
                net.set_inflow_rate(i.net_node, 0.0)
        for p in self.patches:
            for i in p.interfaces:
                got = float(net.node_inflow[i.net_index])
                i.net_m3 = got
            if p.pending is not None:
                inrush_vol, intake, v_before, w_out, dt_p, t_p = p.pending
                p.pending = None
                if inrush_vol is not None:
                    delivered = inrush_vol
                else:
                    inflow = next(i for i in p.interfaces if i.role == "inflow")
                    delivered = intake + float(net.V[inflow.net_index]) - v_before
                self._watch_steady(p, delivered, w_out, dt_p, t_p)
            if p.online and p.mode == "online":
                self._network_to_patch(p)
                self._haz.update_node(self.mine.node_index()[p.node], t1, p.node_depth, p.node_speed)
            elif p.online and p.phase == "table":
                _, _, depth, _ = p.table.lookup(p.q_smooth)
                p.node_depth = depth
                self._haz.update_node(self.mine.node_index()[p.node], t1, depth, 0.0)

    def _run_patch(self, p: Patch, t0: float, t1: float) -> dict:
        """Run patch ``p`` over [t0, t1]; returns the network inflow rate (m^3/s) to set
        at each of its interface nodes for the same interval."""
        em, sim = p.layout.emitter, p.sim
        dt = t1 - t0
        inflow = next((i for i in p.interfaces if i.role == "inflow"), None)
        if p.inrush is not None:
            vol = p.inrush.volume(t0, t1)
            owed = p.carry_m3 + vol
        else:
            vol = 0.0
            owed = self._available_at_inflow(p, inflow)
        outlets_all = p.layout.absorbers
        in_patch = em.mass_emitted - sum(a.mass_total for a in outlets_all)
        if owed <= 0.0 and in_patch < 0.5 * em.mass:
            # a dry patch with nothing coming: no SPH step is needed (dry parts cost nothing)
            sim.t = max(sim.t, t1)
            if p.inrush is not None:
                p.inrush_m3 += vol
                self._inflow_direct += vol
                p.carry_m3 += vol
            return {i.net_node: 0.0 for i in p.interfaces}
        # the inflow interface node's water before this interval: with what the emitter
        # took, it gives what the network delivered there (``_watch_steady``)
        v_before = float(self.net.V[inflow.net_index]) if inflow is not None else 0.0
        speed = min(max(owed, 0.0) / (em.face_area * dt), sim.u_max)
        em.set_speed(speed)
        m_em0 = em.mass_emitted
        outlets = [a for a in p.layout.absorbers if hasattr(a, "set_downstream")]
        backs = [a for a in p.layout.absorbers if not hasattr(a, "set_downstream")]
        m_out0 = [a.mass_total for a in outlets]
        p_out0 = [a.momentum_total @ a.n for a in outlets]
        m_back0 = sum(a.mass_total for a in backs)
        w0 = _time.perf_counter()
        steps0 = sim.steps
        from sph.simulation import SimulationUnstable
        failure = None
        try:
            sim.run(max(t1, sim.t), observers=[p.means, *p.observers])
        except (SimulationUnstable, FloatingPointError, ValueError) as e:
            failure = e           # the water that crossed before it is counted all the same
        p.wall_s += _time.perf_counter() - w0
        p.steps += sim.steps - steps0
        p.peak_particles = max(p.peak_particles, int(sim.state.n))
        emitted = (em.mass_emitted - m_em0) / RHO0
        back = (sum(a.mass_total for a in backs) - m_back0) / RHO0
        rates = {}
        if p.inrush is not None:
            # booked once the interval has run (a patch that fails in it leaves the
            # interval's inrush water to the network); water that backed up over the
            # face stays the patch's: it is injected again
            p.inrush_m3 += vol
            self._inflow_direct += vol
            p.carry_m3 += vol + back - emitted
            p.back_m3 += back
        else:
            i = inflow
            i.sph_m3 += back - emitted
            i.last_rate = (back - emitted) / dt
            i.series.append((t1, i.last_rate))
            rates[i.net_node] = i.last_rate
            p.back_m3 += back
        by_name = {a.name: a for a in outlets}
        for i in p.interfaces:
            if i.role != "outflow":
                continue
            a = by_name[i.roadway]
            k = outlets.index(a)
            crossed = (a.mass_total - m_out0[k]) / RHO0
            momentum = a.momentum_total @ a.n - p_out0[k]
            i.sph_m3 += crossed
            i.momentum_kgms += momentum
            i.last_rate = crossed / dt
            i.last_speed = max(momentum, 0.0) / (crossed * RHO0) if crossed > 0.0 else None
            i.series.append((t1, i.last_rate))
            rates[i.net_node] = i.last_rate
        if failure is not None:
            raise _PatchFailed(failure, rates)
        vals = p.means.take()
        p.probe_depth = vals[0::2]
        p.node_depth, p.node_speed = detail.node_water(p.piece, p.sim.fluid())
        p.pending = (vol if p.inrush is not None else None, emitted - back, v_before,
                     {i.roadway: i.last_rate * dt for i in p.interfaces if i.role == "outflow"}, dt, t1)
        return rates

    def _watch_steady(self, p: Patch, w_in: float, w_out: dict, dt: float, t1: float):
        """Windows of the patch's in- and outflow; two quasi-steady windows in a row (each
        passing its inflow on to 5 %, the inflow and the shares unchanged between them) make
        the patch's state a closure measurement, and the node goes on with that junction
        table instead of SPH.

        ``w_in`` (m^3) is the water that reached the patch over the interval: the inrush's
        volume, or what the network delivered to the inflow interface node (what the
        emitter took plus what the node gained). Not what the emitter injected: that comes
        in whole layers of particles (0.375 m^3 at the fork's face at dx 0.25 m: a 5 s
        window of 1 m^3/s read 0.975 or 1.05 m^3/s), and a table started at such a rate
        releases it, draining its water into the roadways beyond for as long as its
        residence time (measured on the fork: 1.06-1.11 m^3/s at the switch, 1.04 over the
        next 20 s, for 1.00 coming in)."""
        from .closure import STEADY_OUTFLOW, STEADY_SHARE, WINDOW_S, ClosureEntry
        if not self.steady_handoff:
            return
        win = p.window
        win["t"] += dt
        win["in"] += w_in
        for r, v in w_out.items():
            win["out"][r] = win["out"].get(r, 0.0) + v
        if win["t"] < WINDOW_S - 1e-9:
            return
        names = sorted(win["out"])
        out = np.array([win["out"][r] for r in names])
        q_in, tot = win["in"] / win["t"], out.sum() / win["t"]
        share = out / out.sum() if out.sum() > 0 else out
        prev = win.get("prev")
        passed = tot / q_in if q_in > 0 else 0.0
        # both windows pass on their inflow: with the inflow counted exactly, the second
        # window alone would call a patch whose outflow is still rising steady (a steep
        # heading's from dry at 10 s, its first window's outflow a part of its inflow)
        steady = (prev is not None and q_in > 0 and abs(passed - 1.0) < STEADY_OUTFLOW
                  and abs(prev["passed"] - 1.0) < STEADY_OUTFLOW
                  and abs(prev["q"] / q_in - 1.0) < STEADY_OUTFLOW
                  and np.max(np.abs(share - prev["share"]), initial=0.0) < STEADY_SHARE)
        p.window = {"t": 0.0, "in": 0.0, "out": {}, "prev": {"q": q_in, "share": share, "passed": passed}}
        if not steady:
            return
        from .closure import JunctionTable, Surrogate, entry_key
        down = self._downstream(p)
        k_in = [s.roadway for s in p.piece.stubs].index(p.piece.inflow_stub.roadway) \
            if p.piece.inflow_stub is not None else None
        # the table holds what the surrogate starts with (the patch's water and what is
        # owed to its emitter: at an inrush, up to a layer of particles more than the fluid
        # that ``closure.measure`` stores), so that it releases q_in from the first interval
        water = p.water_m3
        e = ClosureEntry(q_in=q_in, shares={r: float(x) for r, x in zip(names, share)},
                         stored_m3=water, node_depth_m=p.node_depth,
                         inflow_depth_m=p.probe_depth[k_in] if k_in is not None else p.node_depth,
                         downstream_depth_m={r: d for r, (d, _) in down.items()}, steady=True,
                         sim_time_s=p.sim.t, wall_s=p.wall_s,
                         dx_m=self.dx, scheme=self._scheme_name,
                         key=entry_key(p.piece, self.dx, self._scheme_name, q_in, down),
                         outflow_fraction=float(tot / q_in) if q_in > 0 else 1.0)
        self._cache.put(e)
        self._note_cache_error()
        p.measurements.append(e)
        p.table = JunctionTable()
        p.table.add(e)
        # the patch's water (and inrush water owed to its emitter) stays the node's
        p.surrogate = Surrogate(p.table, stored_m3=water, q_smooth=q_in)
        # the water the patch keeps at its inflow interface node (its backwater there and
        # 1.5 emitter layers, ``_available_at_inflow``) stays there: taken at once by the
        # table, it would lower the end of the roadway feeding the node and drain it into
        # the table. What the emitter would have taken next (the last interval's delivery)
        # is the table's.
        inflow = next((i for i in p.interfaces if i.role == "inflow"), None)
        p.inflow_keep_m3 = float(self.net.V[inflow.net_index]) - self._available_at_inflow(p, inflow) \
            if inflow is not None else 0.0
        p.q_smooth = q_in
        p.q_min = detail.smallest_inflow(p.piece, self.dx)
        p.carry_m3 = 0.0
        p.sim = _ClosedSim(p.sim)
        p.mode, p.phase = "closure", "table"
        p.switched_at = t1

    def _available_at_inflow(self, p: Patch, i: Interface) -> float:
        """Water (m^3) the inflow interface node holds above the level the patch keeps
        there, less 1.5 layers of emitter particles."""
        net = self.net
        v = i.net_index
        keep = 0.0
        k = [s.roadway for s in p.piece.stubs].index(i.roadway)
        h = p.probe_depth[k] if p.probe_depth else 0.0
        face = p.layout.face_height
        if h > face + p.layout.dx:          # backed up over the emitter: backwater upstream
            keep = _volume_at(net, v, net.net.vz0[v] + h)
        layer = p.layout.emitter.face_area * p.layout.dx
        return max(float(net.V[v]) - keep - 1.5 * layer, 0.0)

    def _network_to_patch(self, p: Patch):
        """The network's depth and velocity at each outflow interface node hold the water
        beyond that outlet in the next interval."""
        outlets = {a.name: a for a in p.layout.absorbers if hasattr(a, "set_downstream")}
        for r, (d, u) in self._downstream(p).items():
            outlets[r].set_downstream(d, u)

    # ------------------------------------------------------------------ closure patches
    def _inflow_to_node(self, p: Patch, t0: float) -> float:
        """m^3/s reaching the patch node now: down its inflow stub in the network, or the
        inrush's rate there."""
        if p.inrush is not None:
            return max(p.inrush.q(t0), 0.0)
        net = self.net
        rid = stub_roadway_id(p.piece.inflow_stub.roadway)
        rd = [r.id for r in self.cut_mine.roadways].index(rid)
        r = self.cut_mine.roadways[rd]
        f = int(net.net.r_face0[rd]) if r.to_node == p.node else int(net.net.r_face0[rd] + net.net.r_ncell[rd])
        q = float(net.Q[f])
        return max(q if r.to_node == p.node else -q, 0.0)

    def _downstream(self, p: Patch) -> dict:
        """(depth m, speed m/s away from the patch) of the network's water at each
        outflow interface node."""
        net = self.net
        depth = net.node_depth()
        out = {}
        for i in p.interfaces:
            if i.role != "outflow":
                continue
            rd = [r.id for r in self.cut_mine.roadways].index(i.roadway)
            from_here = self.cut_mine.roadways[rd].from_node == i.net_node
            f = int(net.net.r_face0[rd]) if from_here else int(net.net.r_face0[rd] + net.net.r_ncell[rd])
            a = float(net._Af[f])
            u = (1.0 if from_here else -1.0) * float(net.Q[f]) / a if a > 1e-9 else 0.0
            out[i.roadway] = (float(depth[i.net_index]), max(u, 0.0))
        return out

    def _openings(self, p: Patch) -> dict:
        """``closure.outflow_openings`` of a table-run node against the network's water
        at each outflow interface node. The junction's surface is the highest it is known
        to reach: its floor plus the table's depth at the node or at the inflow stub, or
        the level a measurement held beyond an outflow stub while water still left
        through it (at an inrush face the disc at the node is shallower than the water
        the jet drives into the heading: measured 0.15 m against 0.41 m beyond)."""
        from .closure import outflow_openings
        net = self.net
        nidx = self.cut_mine.node_index()
        depth, level = net.node_depth(), net.node_level()
        _, _, node_d, inflow_d = p.table.lookup(p.surrogate.q_smooth)
        junction = self.cut_mine.nodes[nidx[p.node]].z + max(node_d, inflow_d)
        outs = [i for i in p.interfaces if i.role == "outflow"]
        for e in p.table.entries:
            for i in outs:
                if e.shares.get(i.roadway, 0.0) > 0.0:
                    junction = max(junction, self.cut_mine.nodes[i.net_index].z +
                                   e.downstream_depth_m.get(i.roadway, 0.0))
        return outflow_openings(junction, {i.roadway: (float(depth[i.net_index]), float(level[i.net_index]))
                                           for i in outs})

    def _note_cache_error(self) -> None:
        """Say once that the closure cache could not keep an entry (the run uses it anyway)."""
        err = self._cache.error
        if err is not None and not self._cache_error_said:
            self._cache_error_said = True
            self.warnings.append(f"closure measurements are not kept for later runs: writing the cache failed "
                                 f"({err}); this run uses them all the same")

    def _measure(self, p: Patch, q: float, t: float, design: bool = False) -> bool:
        """A closure measurement at inflow q, within the budget; False when out of it.
        ``design``: with the water beyond the stubs as expected at that inflow
        (``closure.design_downstream``) rather than as the network has it now."""
        from .closure import MAX_RUN_S, MIN_RUN_S, USABLE_OUTFLOW, design_downstream, measure
        if p.measuring_stopped:
            return False
        if p.budget_s is not None:
            # a measurement takes two windows at least: not started unless the budget left
            # pays for them at the cost per simulated second of the patch's last one
            # (started anyway, the demo's auto run spent 410 s of a 400 s budget); with no
            # measurement run here yet, at the cost a cached entry took when it was made
            done = [e for e in reversed(p.measurements) if e.sim_time_s > 0]
            last = next((e for e in done if not e.cached), done[0] if done else None)
            need = 0.0 if last is None else last.wall_s / last.sim_time_s * MIN_RUN_S
            if p.wall_s + need >= p.budget_s:
                return False
        from sph.simulation import SimulationUnstable
        down = design_downstream(self.mine, p.piece, q) if design else self._downstream(p)
        try:
            e = measure(p.piece, q, down, dx=self.dx, scheme=self._scheme_name, backend=self._backend,
                        cache=self._cache,
                        wall_limit_s=None if p.budget_s is None else max(p.budget_s - p.wall_s, 0.0))
        except (SimulationUnstable, FloatingPointError, ValueError) as err:
            raise _PatchFailed(err, {}) from err
        self._note_cache_error()
        if not e.cached:
            p.wall_s += e.wall_s
        p.measurements.append(e)
        if not e.usable:
            # from dry the water was still filling the patch: its shares are no split
            self.warnings.append(f"closure patch at {p.node!r}: the measurement at {e.q_in:.3g} m3/s ended (its "
                                 f"budget or {MAX_RUN_S:.0f} s ran out) after {e.sim_time_s:.0f} s with "
                                 f"{e.outflow_fraction:.0%} of its inflow leaving, under the "
                                 f"{USABLE_OUTFLOW:.0%} that shows a split; it is not used, and the patch "
                                 f"measures no more")
            p.measuring_stopped = True
            return False
        if not e.steady:
            self.warnings.append(f"closure patch at {p.node!r}: not quasi-steady after {e.sim_time_s:.0f} s at "
                                 f"{e.q_in:.3g} m3/s (its budget or {MAX_RUN_S:.0f} s ran out); its last 10 s "
                                 f"are used")
        p.table.add(e)
        return True

    def _run_closure(self, p: Patch, t0: float, t1: float) -> dict:
        from .closure import SMOOTH_S, Surrogate, open_shares
        net, dt = self.net, t1 - t0
        nidx = self.cut_mine.node_index()
        if p.phase == "network":
            q = self._inflow_to_node(p, t0)
            p.q_smooth += dt / (SMOOTH_S + dt) * (q - p.q_smooth)
            # the first measurement at the run's peak inflow (where a split matters most;
            # q_smooth still rises with the front), at least the smallest the patch resolves
            if p.q_smooth < p.q_min or (not p.table.entries and
                                        not self._measure(p, max(self._q_design, p.q_min), t0, design=True)):
                return {}
            # the table takes the node over: the water the network holds there moves in
            taken = 0.0
            vols = [nidx[p.node]]
            for st in p.piece.stubs:
                rd = [r.id for r in self.cut_mine.roadways].index(stub_roadway_id(st.roadway))
                c0, n = int(net.net.r_cell0[rd]), int(net.net.r_ncell[rd])
                vols += list(range(c0, c0 + n))
            for v in vols:
                w = float(net.V[v])
                if w > 0:
                    net.withdraw(v, w)
                    taken += w
            self._handed_to_nodes -= taken
            net.close_roadways([stub_roadway_id(st.roadway) for st in p.piece.stubs])
            if p.inrush is not None:
                net.suspend_inrush(p.node)
            p.surrogate = Surrogate(p.table, stored_m3=taken, q_smooth=p.q_smooth)
            p.phase = "table"
        openings = self._openings(p)
        if openings and open_shares(p.table.lookup(p.surrogate.q_smooth)[0], openings) is None:
            # every outflow roadway the table sends water to is backed up to the
            # junction's surface: a table of free outflows no longer describes it; the
            # network's levels do (held in the table instead, the water would pile up
            # unseen)
            self.warnings.append(f"closure patch at {p.node!r}: every outflow roadway was backed up to the "
                                 f"junction's water level at t = {t0:.0f} s; the network took its node over")
            self.close_patch(p, "its outflow roadways were backed up to its level", t0)
            return {}
        rates = {}
        if p.inrush is not None:
            w_in = p.inrush.volume(t0, t1)
            self._inflow_direct += w_in
        else:
            i = next(i for i in p.interfaces if i.role == "inflow")
            w_in = max(float(net.V[i.net_index]) - p.inflow_keep_m3, 0.0)
            i.sph_m3 -= w_in
            i.last_rate = -w_in / dt
            i.series.append((t1, i.last_rate))
            rates[i.net_node] = i.last_rate
        down = self._downstream(p)
        sg = p.surrogate
        q_next = sg.q_smooth + dt / (SMOOTH_S + dt) * (w_in / dt - sg.q_smooth)
        # measured again only when the conditions stay outside the measured range (a front
        # passing is not a new state of the junction)
        if q_next >= p.q_min and not p.table.covers(q_next, down):
            p.outside_s += dt
        else:
            p.outside_s = 0.0
        if p.outside_s >= REMEASURE_AFTER_S:
            p.outside_s = 0.0
            if not self._measure(p, q_next, t0) and not getattr(p, "_warned", False):
                p._warned = True
                self.warnings.append(f"closure patch at {p.node!r}: conditions left the measured range at "
                                     f"t = {t0:.0f} s and no new measurement could be made (what is left of the "
                                     f"patch's detail budget does not pay for one, or a measurement showed no "
                                     f"split); the nearest measurement is used")
        out = sg.step(w_in, dt, down, openings)
        p.q_smooth = sg.q_smooth
        for i in p.interfaces:
            if i.role == "outflow":
                v = out.get(i.roadway, 0.0)
                i.sph_m3 += v
                i.last_rate = v / dt
                i.series.append((t1, i.last_rate))
                rates[i.net_node] = i.last_rate
        return rates

    # ------------------------------------------------------------------ closing
    def close_patch(self, p: Patch, why: str, t: float, resume_inrush: bool = True):
        """The network takes node ``p.node`` over: the patch's water goes into the network
        volumes it lies in, the stub roadways reopen, an inrush there flows into the
        network again."""
        self._hand_over(p, resume_inrush)
        p.online = False
        p.closed_at = t
        p.closed_why = why

    def _abandon(self, p: Patch, t: float, resume_inrush: bool = True):
        """A failed patch: its state is not trusted, but its water is, by mass."""
        self.close_patch(p, "it failed (see warnings)", t, resume_inrush)

    def _hand_over(self, p: Patch, resume_inrush: bool = True):
        net = self.net
        p.pending = None
        if p.mode == "closure":
            if p.phase == "table":
                v = self.cut_mine.node_index()[p.node]
                net.deposit(v, p.surrogate.stored_m3)
                self._handed_to_nodes += p.surrogate.stored_m3
                p.surrogate.stored_m3 = 0.0
                for i in p.interfaces:
                    net.set_inflow_rate(i.net_node, 0.0)
                net.close_roadways([stub_roadway_id(s.roadway) for s in p.piece.stubs], closed=False)
                if p.inrush is not None and resume_inrush:
                    net.suspend_inrush(p.node, False)
            p.phase = "network"
            return
        fl = p.sim.fluid()
        vol = fl["m"] / RHO0
        lay = p.layout
        _, k = detail.floor_heights(lay.shapes, fl["pos"]) if len(vol) else (None, np.zeros(0, int))
        s_along = np.array([(x - lay.shapes[j].start) @ lay.shapes[j].t for x, j in zip(fl["pos"], k)])
        nidx = self.cut_mine.node_index()
        node_v = nidx[p.node]
        target = {node_v: p.carry_m3}
        for j, st in enumerate(p.piece.stubs):
            mine = k == j
            half = lay.back[j] + 0.5 * st.length
            v_if = nidx[cut_node_id(p.node, st.roadway)]
            target[node_v] += float(vol[mine & (s_along < half)].sum())
            target[v_if] = target.get(v_if, 0.0) + float(vol[mine & (s_along >= half)].sum())
        # each deposit is network inflow there: exchange, not new water; on the interface
        # nodes both ledgers count it, into the patch node it is booked apart
        for v, m3 in target.items():
            net.deposit(v, m3)
        p.handed_m3 = target[node_v]
        self._handed_to_nodes += target[node_v]
        for i in p.interfaces:
            i.sph_m3 += target.get(i.net_index, 0.0)
            net.set_inflow_rate(i.net_node, 0.0)
        p.carry_m3 = 0.0
        net.close_roadways([stub_roadway_id(s.roadway) for s in p.piece.stubs], closed=False)
        if p.inrush is not None and resume_inrush:
            net.suspend_inrush(p.node, False)
        p.sim = _ClosedSim(p.sim)

    # ------------------------------------------------------------------ reporting
    def mesh(self):
        m = _original_mesh(self.mine)
        m.interfaces = [(p.node, i.roadway, i.role) for p in self.patches for i in p.interfaces]
        return m

    def _interface_rates(self):
        """Mean discharge (m^3/s, patch -> network) across each interface since the last
        call, and whether its patch still runs."""
        prev = getattr(self, "_ledger_prev", None)
        now = [(self.time, i.sph_m3) for p in self.patches for i in p.interfaces]
        if prev is None or now[0][0] <= prev[0][0]:
            q = np.array([i.last_rate if self.time > 0 else 0.0 for p in self.patches for i in p.interfaces])
        else:
            q = np.array([(b[1] - a[1]) / (b[0] - a[0]) for a, b in zip(prev, now)])
        self._ledger_prev = now
        on = np.array([(1 if p.mode == "online" else 2) if p.online and (p.mode == "online" or p.phase == "table")
                       else 0 for p in self.patches for i in p.interfaces], dtype=np.int8)
        return q, on

    def snapshot(self) -> Snapshot:
        s = self.net.snapshot()
        n, e = self.n_nodes, self.n_edges
        depth, level = s.node_depth[:n].copy(), s.node_level[:n].copy()
        edepth = s.edge_depth[:e].copy()
        idx = self.mine.node_index()
        eid = {r.id: k for k, r in enumerate(self.mine.roadways)}
        for p in self.patches:
            if not p.online:
                continue
            i = idx[p.node]
            depth[i] = p.node_depth
            level[i] = self.mine.nodes[i].z + p.node_depth
            for st, h in zip(p.piece.stubs, p.probe_depth or [0.0] * len(p.piece.stubs)):
                edepth[eid[st.roadway]] = max(edepth[eid[st.roadway]], h)
        q, on = self._interface_rates()
        return Snapshot(time=self.time, node_depth=depth, node_level=level,
                        edge_discharge=s.edge_discharge[:e], edge_velocity=s.edge_velocity[:e], edge_depth=edepth,
                        edge_filled=s.edge_filled[:e], flooded_volume=self.storage_volume(),
                        inflow_volume=self.inflow_volume, outflow_volume=self.outflow_volume,
                        interface_discharge=q, interface_online=on)

    def summary(self) -> Summary:
        s = self.net.summary()
        n, e = self.n_nodes, self.n_edges
        arr = s.arrival_time[:n].copy()
        imp = s.impassable_time[:n].copy()
        imp_d = s.impassable_depth_time[:n].copy()
        imp_dv = s.impassable_depth_velocity_time[:n].copy()
        maxd = s.max_water_depth[:n].copy()
        self._haz.merge(arr, imp, imp_d, imp_dv, maxd)
        err = self.mass_balance_error()
        scale = max(self.inflow_volume, self.storage0, 1e-300)
        extra = dict(s.extra)
        extra["patches"] = [p.describe() for p in self.patches]
        extra["patch_wall_s"] = math.fsum(p.wall_s for p in self.patches)
        extra["warnings"] = [*s.extra.get("warnings", []), *self.warnings]
        return Summary(arrival_time=arr, impassable_time=imp, impassable_depth_time=imp_d,
                       impassable_depth_velocity_time=imp_dv, max_water_depth=maxd,
                       filled_time=s.filled_time[:e].copy(), max_discharge=s.max_discharge[:e].copy(),
                       arrival_depth=s.arrival_depth, impassable_depth=s.impassable_depth,
                       impassable_depth_velocity=s.impassable_depth_velocity, mass_balance_error=err,
                       mass_balance_relative_error=abs(err) / scale, extra=extra)

    def scenario_dict(self) -> dict:
        d = self.net.scenario_dict()
        d["mine"] = self.mine.name
        d["patches"] = [p.node for p in self.patches]
        d["coupling_interval_s"] = self.interval
        return d

    def run(self, duration: float | None = None, report_interval: float | None = None, observers=(),
            progress=None):
        """As ``FloodModel.run``, on the original mine's mesh; the progress bar also moves
        between reports while patches run."""
        from floodnet.model import run_reporting

        total = self.scenario.duration if duration is None else float(duration)
        wall0, last = _time.perf_counter(), [_time.perf_counter()]

        def tick():
            now = _time.perf_counter()
            if progress is not None and now - last[0] > 1.0:     # at most once a second
                last[0] = now
                progress(self.time, total, self.steps, now - wall0)

        self._tick = tick
        try:
            return run_reporting(self, duration, report_interval, observers, progress,
                                 on_report=self._record if self.record_frames else None)
        finally:
            self._tick = None


# ---------------------------------------------------------------------- helpers
class _PatchFailed(Exception):
    def __init__(self, error, rates):
        super().__init__(str(error))
        self.error = error
        self.rates = rates


class _ClosedSim:
    """What is left of a closed patch's simulation: its counters, no particles."""

    def __init__(self, sim):
        self.t, self.steps, self.dx = sim.t, sim.steps, sim.dx

    def energies(self):
        return {"mass_kg": 0.0}

    def fluid(self):
        return {"pos": np.zeros((0, 3)), "vel": np.zeros((0, 3)), "m": np.zeros(0)}


class _NodeHazards:
    """Arrival, impassable and maximum depth at patch nodes, from the patch's water."""

    def __init__(self, n: int, sc: Scenario):
        self.sc = sc
        self.arr = np.full(n, np.nan)
        self.imp_d = np.full(n, np.nan)
        self.imp_dv = np.full(n, np.nan)
        self.maxd = np.zeros(n)

    def update_node(self, i: int, t: float, depth: float, speed: float):
        sc = self.sc
        self.maxd[i] = max(self.maxd[i], depth)
        if np.isnan(self.arr[i]) and depth >= sc.arrival_depth:
            self.arr[i] = t
        if np.isnan(self.imp_d[i]) and depth >= sc.impassable_depth:
            self.imp_d[i] = t
        if np.isnan(self.imp_dv[i]) and depth * speed >= sc.impassable_depth_velocity:
            self.imp_dv[i] = t

    def merge(self, arr, imp, imp_d, imp_dv, maxd):
        def first(a, b):
            return np.where(np.isnan(a), b, np.where(np.isnan(b), a, np.minimum(a, b)))
        arr[:] = first(arr, self.arr)
        imp_d[:] = first(imp_d, self.imp_d)
        imp_dv[:] = first(imp_dv, self.imp_dv)
        imp[:] = first(imp, first(self.imp_d, self.imp_dv))
        maxd[:] = np.maximum(maxd, self.maxd)


def _with_inrushes(mine: Mine, inrushes) -> Mine:
    import copy
    m = copy.copy(mine)
    m.inrushes = list(inrushes)
    return m


def _budget_of(budget_s, node):
    return budget_s.get(node) if isinstance(budget_s, dict) else budget_s


def _volume_at(model: FloodModel, v: int, level: float) -> float:
    from floodnet import kernels as K
    return float(K._vol(int(v), float(level), model._net_t)[0])


def _original_mesh(mine: Mine):
    """The UGRID mesh of the mine as given (no interface nodes, roadways whole)."""
    from floodnet.report import NetworkMesh
    idx = mine.node_index()
    return NetworkMesh(
        node_id=[n.id for n in mine.nodes], node_x=np.array([n.x for n in mine.nodes]),
        node_y=np.array([n.y for n in mine.nodes]), node_z=np.array([n.z for n in mine.nodes]),
        node_kind=[n.kind for n in mine.nodes], edge_id=[r.id for r in mine.roadways],
        edge_nodes=np.array([[idx[r.from_node], idx[r.to_node]] for r in mine.roadways],
                            dtype=np.int64).reshape(-1, 2),
        edge_length=np.array([mine.roadway_length(r, idx) for r in mine.roadways]),
        edge_height=np.array([r.section.height for r in mine.roadways]),
        edge_full_area=np.array([r.section.full_area for r in mine.roadways]), crs=mine.crs, mine_name=mine.name)


def render_patches(model: "HybridModel", out) -> list:
    """Images of every patch's water at the report times it ran online, under
    ``out/NODE/images``; returns the image paths."""
    from pathlib import Path

    from .detail_cmd import draw_frames
    paths = []
    out = Path(out)
    for p in model.patches:
        if not p.frames or p.layout is None:
            continue
        d = out / p.node
        d.mkdir(parents=True, exist_ok=True)
        frames, rows = [f for f, _ in p.frames], [r for _, r in p.frames]
        _, _, pngs, _ = draw_frames(p.layout, frames, rows, d, title=f"{model.mine.name}: patch at {p.node}")
        paths += pngs
    return paths
