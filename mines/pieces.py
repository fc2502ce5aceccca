"""Roadway pieces: the 3D description of the mine around one node, for an SPH detail run.

A piece is the node and a short *stub* of every roadway that meets it, taken from the
mine's own geometry: each stub leaves the node along its roadway's plan direction, at
its floor slope (from the node floors and the roadway offsets), with its cross-section.
Coordinates are local: metres from the node's floor point, x east, y north, z up.

One stub brings the water in (``role == "inflow"``): the one that leads towards the
inrush (first roadway of the shortest path through the network), or, at an inrush
node, the water enters at the node itself -- through the dead end of a heading, or from
the roof of a junction.  Every other stub end lets water out.  The inflow is the
inrush's rate at its start (an upper bound for a node downstream of it: the network
splits and stores water on the way) unless a rate is given.

Only geometry and bookkeeping here; ``coupling.detail`` turns a piece into SPH
shapes and particles (``sph.geometry``).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field

from .errors import MineError
from .model import Mine

#: a stub is this many roadway widths long (2 widths give the flow room to turn and
#: settle past a junction), within the bounds below and never longer than its roadway
STUB_WIDTHS = 2.0
STUB_MIN_M = 4.0
STUB_MAX_M = 10.0
#: roadways steeper than this (rise over run) are shafts, not part of a floor-bound piece
MAX_STUB_SLOPE = 1.0
#: a floor slope below this counts as level when the node is classified
LEVEL_SLOPE = 0.005


@dataclass(frozen=True)
class Stub:
    roadway: str
    far_node: str               # the node at the roadway's other end
    role: str                   # "inflow" or "outflow"
    direction: tuple            # unit plan direction (x, y) away from the node
    slope: float                # floor rise per horizontal metre away from the node
    length: float               # horizontal length of the stub (m)
    floor_offset: float         # m, the roadway's invert above the node floor at the node
    width: float                # m, floor width of the (equivalent) section
    wall_height: float          # m, height of the vertical walls
    arched: bool                # a semicircular roof of radius width/2 above the walls
    section: str                # the mine's section, in words
    manning_n: float | None = None  # s m^-1/3, the roadway's roughness (its walls' in SPH)

    @property
    def start(self) -> tuple:
        return (0.0, 0.0, self.floor_offset)

    @property
    def end(self) -> tuple:
        dx, dy = self.direction
        return (dx * self.length, dy * self.length, self.floor_offset + self.slope * self.length)

    @property
    def clear_height(self) -> float:
        return self.wall_height + (0.5 * self.width if self.arched else 0.0)


@dataclass
class Piece:
    mine: str
    node: str
    kind: str                   # "junction", "dead end", "dip", "crest", "slope", "roadway"
    origin: tuple               # world (x, y, z) of the node floor (m)
    stubs: list
    inflow_m3s: float
    inflow_at: str              # "stub" (through the inflow stub's end), "dead end" or "roof"
    inflow_source: str          # in words, for the summary
    notes: list = field(default_factory=list)

    @property
    def inflow_stub(self) -> Stub | None:
        return next((s for s in self.stubs if s.role == "inflow"), None)

    @property
    def outflow_stubs(self) -> list:
        return [s for s in self.stubs if s.role == "outflow"]

    @property
    def wall_manning_n(self) -> float | None:
        """The roughness of the piece's walls in SPH: the mean of its roadways' Manning n
        (one value for the piece; the mine's roadways at a node rarely differ); None
        when a stub has none (then the scheme's artificial viscosity acts at the walls)."""
        if any(s.manning_n is None for s in self.stubs):
            return None
        return sum(s.manning_n for s in self.stubs) / len(self.stubs)

    def describe(self) -> dict:
        return {"mine": self.mine, "node": self.node, "kind": self.kind, "origin_m": list(self.origin),
                "inflow_m3_s": self.inflow_m3s, "inflow_at": self.inflow_at, "inflow_source": self.inflow_source,
                "notes": list(self.notes), "wall_manning_n": self.wall_manning_n,
                "stubs": [{"roadway": s.roadway, "far_node": s.far_node, "role": s.role,
                           "direction": list(s.direction), "slope": s.slope, "length_m": s.length,
                           "floor_offset_m": s.floor_offset, "width_m": s.width, "wall_height_m": s.wall_height,
                           "arched": s.arched, "section": s.section, "manning_n": s.manning_n}
                          for s in self.stubs]}


def equivalent_section(section) -> tuple[float, float, bool, str | None]:
    """(floor width, wall height, arched, note) of the SPH shape for a mine cross-section:
    rectangles and arches exactly; a trapezoid as the rectangle of its mean width (same
    area), a circle as an arch of its diameter (same lower half and crown)."""
    w, h = float(section.width), float(section.height)
    if section.shape == "rectangle":
        return w, h, False, None
    if section.shape == "arch":
        return w, max(h - 0.5 * w, 0.0), True, None
    if section.shape == "trapezoid":
        top = section.top_width if section.top_width is not None else w
        mean = 0.5 * (w + float(top))
        return mean, h, False, f"trapezoid {w:g}/{float(top):g} x {h:g} m drawn as a {mean:g} x {h:g} m rectangle"
    if section.shape == "circle":
        return w, 0.5 * w, True, f"circle of {w:g} m drawn as an arch (walls of {0.5 * w:g} m, crown {w:g} m)"
    raise MineError(f"unknown cross-section shape {section.shape!r}")


def stub_length(width: float, roadway_plan_length: float) -> float:
    return min(max(STUB_WIDTHS * width, STUB_MIN_M), STUB_MAX_M, roadway_plan_length)


def _stub_length(rid: str, width: float, plan: float, given: dict | None) -> float:
    if not given or rid not in given:
        return stub_length(width, plan)
    L = float(given[rid])
    if not (math.isfinite(L) and 0 < L <= plan + 1e-9):
        raise MineError(f"stub length {L!r} m for roadway {rid}: give a length in (0, {plan:.3g}] m")
    return min(L, plan)


def _node_or_error(mine: Mine, node_id: str):
    ids = mine.node_index()
    if node_id in ids:
        return mine.nodes[ids[node_id]]
    close = difflib.get_close_matches(node_id, list(ids), n=3)
    hint = f"did you mean {', '.join(repr(c) for c in close)}? " if close else ""
    raise MineError(f"{mine.source}: --at names node {node_id!r}, which is not in mine {mine.name!r} "
                    f"({len(ids)} nodes); {hint}list them with 'mineflood info {mine.name} --json'")


def _upstream_roadway(mine: Mine, node_id: str, candidates: dict) -> tuple[str | None, str | None]:
    """(roadway id, inrush node) of the first roadway on the shortest path from the node to
    the nearest inrush, among ``candidates`` (roadway id -> Roadway)."""
    import networkx as nx

    sources = [i.node for i in mine.inrushes]
    if not sources:
        return None, None
    g = nx.Graph()
    idx = mine.node_index()
    for r in mine.roadways:
        L = mine.roadway_length(r, idx)
        if not g.has_edge(r.from_node, r.to_node) or g[r.from_node][r.to_node]["length"] > L:
            g.add_edge(r.from_node, r.to_node, length=L, roadway=r.id)
    best = None
    for s in sources:
        try:
            d, path = nx.single_source_dijkstra(g, node_id, s, weight="length")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            continue
        if len(path) > 1 and (best is None or d < best[0]):
            best = (d, g[path[0]][path[1]]["roadway"], s, path[1])
    if best is None:
        return None, None
    rid = best[1]
    if rid not in candidates:      # the path leaves by a shaft: the water comes down it, from the roof
        here, there = mine.nodes[idx[node_id]], mine.nodes[idx[best[3]]]
        if there.z < here.z:
            # water that comes up a shaft reaches this node only as the shaft fills to it,
            # rising through the floor: no inflow the piece has (it drops water from the roof)
            raise MineError(f"{mine.source}: at {node_id!r} the water of the inrush at {best[2]!r} arrives up the "
                            f"shaft {rid!r} from {there.id!r}, {here.z - there.z:.0f} m below, as the shaft fills; "
                            f"the detail piece brings water in along a roadway or down a shaft from the roof, not "
                            f"up through the floor: pick a node the water reaches along a roadway or from above")
        return None, best[2]
    return rid, best[2]


def _classify(stubs: list, inrush_here: bool) -> str:
    if len(stubs) >= 3:
        return "junction"
    if len(stubs) == 1:
        return "dead end"
    s0, s1 = stubs[0].slope, stubs[1].slope
    if s0 > LEVEL_SLOPE and s1 > LEVEL_SLOPE:
        return "dip"
    if s0 < -LEVEL_SLOPE and s1 < -LEVEL_SLOPE:
        return "crest"
    if abs(s0) > LEVEL_SLOPE or abs(s1) > LEVEL_SLOPE:
        return "slope"
    return "roadway"


def build_piece(mine: Mine, node_id: str, rate: float | None = None, stub_lengths: dict | None = None) -> Piece:
    """The piece around ``node_id``; ``rate`` (m^3/s) replaces the inrush's rate;
    ``stub_lengths`` (roadway id -> m in plan, at most the roadway's plan length)
    replaces the default stub lengths (a whole small scene in SPH: a study's reference)."""
    node = _node_or_error(mine, node_id)
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise MineError(f"--rate {rate!r}: the inflow must be a positive number of m3/s (e.g. --rate 1.5)")
    idx = mine.node_index()
    notes, raw = [], {}
    for r in mine.roadways:
        if node_id not in (r.from_node, r.to_node) or r.from_node == r.to_node:
            continue
        here_from = r.from_node == node_id
        far = mine.nodes[idx[r.to_node if here_from else r.from_node]]
        z_here = node.z + (r.offset_from if here_from else r.offset_to)
        z_far = far.z + (r.offset_to if here_from else r.offset_from)
        plan = math.hypot(far.x - node.x, far.y - node.y)
        if plan < 1e-9 or abs(z_far - z_here) / plan > MAX_STUB_SLOPE:
            notes.append(f"roadway {r.id} (to {far.id}) is a shaft or steeper than 45 deg: left out of the piece")
            continue
        raw[r.id] = (r, far, z_here, z_far, plan)
    if not raw:
        raise MineError(f"{mine.source}: node {node_id!r} has no roadway with a floor (only shafts or nothing "
                        f"meets it); choose a junction, dip, slope or heading node")
    inrush = next((i for i in mine.inrushes if i.node == node_id), None)
    if inrush is not None:
        up_id, src = None, node_id
    else:
        up_id, src = _upstream_roadway(mine, node_id, {k: v[0] for k, v in raw.items()})
    if rate is None:
        if src is None:
            raise MineError(f"{mine.source}: mine {mine.name!r} has no inrush that reaches node {node_id!r}; "
                            f"give the inflow with --rate Q (m3/s)")
        h = next(i for i in mine.inrushes if i.node == src).hydrograph
        q = max(h.q(0.0), 0.0)
        if not q > 0:
            raise MineError(f"{mine.source}: the inrush at {src!r} starts at 0 m3/s; give the inflow with --rate Q")
        way = f"through roadway {up_id}" if up_id else "down a shaft, from the roof"
        how = (f"the inrush at this node, {q:g} m3/s" if src == node_id else
               f"the inrush at {src} ({q:g} m3/s at its start), {way}")
    else:
        q = float(rate)
        how = f"--rate {q:g} m3/s" + (f", through roadway {up_id} (towards the inrush at {src})" if up_id else "")
    if up_id is None and inrush is None and src is None:
        # no inrush to lead back to: the water comes down the roadway whose far end is highest
        up_id = max(raw, key=lambda k: raw[k][3])
        how += f", through roadway {up_id} (its far end is the highest)"
    stubs = []
    for rid, (r, far, z_here, z_far, plan) in raw.items():
        width, wall, arched, note = equivalent_section(r.section)
        if note:
            notes.append(f"roadway {rid}: {note}")
        stubs.append(Stub(roadway=rid, far_node=far.id, role="inflow" if rid == up_id else "outflow",
                          direction=((far.x - node.x) / plan, (far.y - node.y) / plan),
                          slope=(z_far - z_here) / plan, length=_stub_length(rid, width, plan, stub_lengths),
                          floor_offset=z_here - node.z, width=width, wall_height=wall, arched=arched,
                          section=f"{r.section.shape} {r.section.width:g} x {r.section.height:g} m",
                          manning_n=r.manning_n))
    at = "stub" if up_id is not None else ("dead end" if len(stubs) == 1 else "roof")
    if not any(s.role == "outflow" for s in stubs):
        notes.append("no roadway leads the water away: the piece fills")
    kind = _classify(stubs, inrush is not None)
    return Piece(mine=mine.name, node=node_id, kind=kind, origin=(node.x, node.y, node.z), stubs=stubs,
                 inflow_m3s=q, inflow_at=at, inflow_source=how, notes=notes)
