"""Where SPH patches go: ``--patches auto|none|NODE[:MODE],...``.

``auto`` runs the network alone first (seconds) and places a patch only where the
network's own physics is known to be short, within the detail budget:

* the inrush point (online): water bursts in as a jet the network has no term for,
  and where it spreads in the first minutes decides the first arrivals;
* junctions (closure) that a fast flow reaches, where the network splits the flow by
  the water levels alone: where the branches leave at different angles to the
  incoming flow (momentum favours the straight-on branch) or the incoming flow is
  supercritical (Froude > 1, a jump or a run-up at the junction).

A node whose peak inflow is below what a patch resolves at its spacing, or that water
never reaches, gets none: there the network is enough.  Candidates are ranked by
peak inflow x (1 + Froude) x (angle spread / 90 deg) -- the inrush point first -- and
taken while their estimated SPH cost fits the budget.  The summary states each choice,
why, and its cost, and each node left out and why.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mines import Mine
from mines.errors import MineError

#: a junction is a candidate when its outflow branches' directions, measured from the
#: incoming flow's, spread over at least this angle (deg) ...
MIN_ANGLE_SPREAD_DEG = 30.0
#: ... or when the flow arriving is faster than critical by this much
MIN_FROUDE = 1.0
#: measured SPH throughput of a patch on this kind of machine (particle-steps per wall
#: second, one thread below sph's parallel threshold; docs/benchmarks.md): the cost
#: estimate behind the budget
PATCH_THROUGHPUT = 1.0e6
#: simulated seconds an online patch at the inrush runs before it is quasi-steady, and
#: one closure measurement, as measured on the study scenes (docs/hybrid.md)
ONLINE_SIM_S = 40.0
CLOSURE_SIM_S = 30.0


@dataclass
class PatchChoice:
    node: str
    mode: str                    # "online" or "closure"
    reason: str
    estimated_wall_s: float
    score: float = 0.0

    def to_dict(self) -> dict:
        return {"node": self.node, "mode": self.mode, "reason": self.reason,
                "estimated_wall_s": self.estimated_wall_s}


def parse(spec: str, mine: Mine) -> list[tuple[str, str]] | str:
    """``none`` -> [], ``auto`` -> "auto", else [(node, mode)] from NODE[:online|closure],..."""
    text = spec.strip()
    if text.lower() == "none" or not text:
        return []
    if text.lower() == "auto":
        return "auto"
    out = []
    ids = mine.node_index()
    for part in text.split(","):
        part = part.strip()
        node, _, mode = part.partition(":")
        mode = (mode or "online").strip().lower()
        if mode not in ("online", "closure"):
            raise MineError(f"--patches {spec}: mode {mode!r} for node {node!r}; give NODE, NODE:online or "
                            f"NODE:closure")
        if node not in ids:
            import difflib
            close = difflib.get_close_matches(node, list(ids), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise MineError(f"--patches {spec}: node {node!r} is not in mine {mine.name!r}{hint}")
        out.append((node, mode))
    return out


def _angle_spread(piece) -> float:
    """Spread (deg) of the outflow stubs' directions seen from the incoming flow."""
    inflow = piece.inflow_stub
    if inflow is None:
        return 0.0
    ux, uy = -inflow.direction[0], -inflow.direction[1]     # the incoming flow's direction
    angles = []
    for s in piece.outflow_stubs:
        c = max(-1.0, min(1.0, ux * s.direction[0] + uy * s.direction[1]))
        angles.append(math.degrees(math.acos(c)))
    return max(angles) - min(angles) if len(angles) > 1 else 0.0


def estimate_wall_s(piece, dx: float, sim_s: float, scheme: str = "stable") -> float:
    """Wall seconds for ``sim_s`` simulated seconds of a patch of ``piece`` at ``dx``: its
    particles (walls as laid out, water at a third of the roadways' wall height over the
    stubs) x steps (the time-step limit of its fastest water) / PATCH_THROUGHPUT."""
    from sph import schemes
    from sph.simulation import cfl_time_step

    from . import detail
    sch = schemes.get(scheme)
    lay = detail.layout(piece, dx, sch, outlets="level")
    water = sum(s.width * s.length * 0.3 for s in piece.stubs) / dx ** 3
    n = len(lay.walls) + water
    c0 = sch.c0_factor * lay.u_max
    dt = cfl_time_step(sch, dx, c0, lay.u_max)
    return n * (sim_s / dt) / PATCH_THROUGHPUT


def choose(mine: Mine, scenario, settings, *, budget_s: float, dx: float, pre_run=None):
    """(choices, notes): the patches for ``auto`` and, in words, every node left out."""
    from floodnet.model import FloodModel, Scenario
    from mines.pieces import build_piece

    from .detail import smallest_inflow
    from .hybrid import design_rate

    notes = []
    inrushes = scenario.inrushes if scenario.inrushes is not None else mine.inrushes
    m = _with(mine, inrushes)
    if pre_run is None:
        rep = max(min(60.0, scenario.duration / 50.0), 1.0)
        sc = Scenario(**{**scenario.__dict__, "report_interval": rep})
        pre_run = FloodModel(mine, sc, settings).run()
    res = pre_run
    q_edge = np.abs(res.series("edge_discharge"))
    u_edge = np.abs(res.series("edge_velocity"))
    y_edge = res.series("edge_depth")
    arrival = res.summary.arrival_time
    eid = {r.id: k for k, r in enumerate(mine.roadways)}
    nid = mine.node_index()
    q_design = design_rate(mine, scenario)
    cands = []
    inrush_nodes = {i.node for i in inrushes}
    degree = {}
    for r in mine.roadways:
        for n in (r.from_node, r.to_node):
            degree[n] = degree.get(n, 0) + 1
    for node in [n.id for n in mine.nodes]:
        is_inrush = node in inrush_nodes
        if not is_inrush and degree.get(node, 0) < 3:
            continue
        if not is_inrush and not math.isfinite(arrival[nid[node]]):
            continue
        try:
            pc = build_piece(m, node, rate=q_design)
        except MineError as e:
            if is_inrush:
                notes.append(f"{node}: no patch at the inrush ({e})")
            continue
        left = [r.id for r in mine.roadways if node in (r.from_node, r.to_node)
                and r.id not in {s.roadway for s in pc.stubs}]
        if left:
            notes.append(f"{node}: no patch (shaft or steep roadway {', '.join(left)} meets it)")
            continue
        q_min = smallest_inflow(pc, dx)
        if is_inrush:
            try:
                cost = estimate_wall_s(pc, dx, ONLINE_SIM_S)
            except MineError as e:
                notes.append(f"{node}: no patch at the inrush ({e})")
                continue
            cands.append(PatchChoice(node, "online", f"the inrush jet: {q_design:.3g} m3/s bursts in there and "
                                     f"the network has no jet; the patch runs until quasi-steady and goes on as "
                                     f"a junction table", cost, score=math.inf))
            continue
        k = eid[pc.inflow_stub.roadway] if pc.inflow_stub is not None else None
        if k is None:
            continue
        q_peak = float(q_edge[:, k].max())
        if q_peak < q_min:
            notes.append(f"{node}: no patch (peak inflow {q_peak:.3g} m3/s is below the {q_min:.3g} m3/s a patch "
                         f"resolves at dx {dx:g} m: the network is enough)")
            continue
        j = int(np.argmax(q_edge[:, k]))
        froude = float(u_edge[j, k] / math.sqrt(9.81 * max(y_edge[j, k], 1e-3)))
        spread = _angle_spread(pc)
        if spread < MIN_ANGLE_SPREAD_DEG and froude < MIN_FROUDE:
            notes.append(f"{node}: no patch (branches within {spread:.0f} deg of each other seen from the "
                         f"inflow, Froude {froude:.2f}: the network's split by levels holds)")
            continue
        why = []
        if spread >= MIN_ANGLE_SPREAD_DEG:
            why.append(f"its branches leave {spread:.0f} deg apart seen from the incoming flow (momentum favours "
                       f"the straighter one; the network splits by levels only)")
        if froude >= MIN_FROUDE:
            why.append(f"the flow arrives supercritical (Froude {froude:.2f})")
        cost = estimate_wall_s(pc, dx, CLOSURE_SIM_S)
        cands.append(PatchChoice(node, "closure", f"a junction reached at {arrival[nid[node]]:.0f} s with "
                                 f"{q_peak:.3g} m3/s: " + "; ".join(why), cost,
                                 score=q_peak * (1 + froude) * max(spread, 1.0) / 90.0))
    cands.sort(key=lambda c: -c.score)
    chosen, used = [], 0.0
    chosen_nodes, chosen_nbrs = set(), set()
    for c in cands:
        pc = build_piece(m, c.node, rate=q_design)
        nbrs = {s.far_node for s in pc.stubs}
        # two patches may not share a roadway (each cuts its stubs out of it)
        if c.node in chosen_nbrs or nbrs & chosen_nodes:
            notes.append(f"{c.node}: no patch (a neighbour of the patch at "
                         f"{', '.join(sorted(nbrs & chosen_nodes) or sorted(chosen_nodes & set()))})"
                         if nbrs & chosen_nodes else f"{c.node}: no patch (next to a chosen patch)")
            continue
        if used + c.estimated_wall_s > budget_s:
            notes.append(f"{c.node}: no patch (about {c.estimated_wall_s:.0f} s of SPH would exceed the "
                         f"--detail-budget of {budget_s:g} s; {used:.0f} s already given)")
            continue
        chosen.append(c)
        used += c.estimated_wall_s
        chosen_nodes.add(c.node)
        chosen_nbrs |= nbrs
    if not cands:
        notes.append("no node needs a patch: the network is enough for this scene")
    return chosen, notes


def _with(mine, inrushes):
    import copy
    m = copy.copy(mine)
    m.inrushes = list(inrushes)
    return m
