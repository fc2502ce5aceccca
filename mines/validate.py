"""Validation of a Mine: every message names the file, the item (and line) and the fix."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import MineValidationError
from .measures import water_capacity
from .model import NODE_KINDS, Mine
from .sections import validate_shape


@dataclass
class ValidationReport:
    errors: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors


def _file_of(mine: Mine, item) -> str:
    """The file an item came from: its CSV table (set by the reader) or the mine file."""
    return getattr(item, "source_file", None) or mine.source


def _where(mine: Mine, kind: str, item_id: str, line: int | None, item=None) -> str:
    src = _file_of(mine, item)
    loc = f"{src}:{line}" if line else src
    return f"{loc}: {kind} {item_id!r}"


def _first_at(mine: Mine, item, position: int, kind: str) -> str:
    """Where the first of two items with one id was defined: its line, else its position."""
    if item.line:
        return f"first defined at {_file_of(mine, item)}:{item.line}"
    return f"first defined as {kind} #{position + 1}"


# Plausible extents, far beyond any mine's, so that a slip of the exponent is caught here
# rather than as an overflow or a network of 1e300 cells: coordinates (UTM northings reach
# 1e7 m), roadway lengths, end offsets.
COORDINATE_LIMIT_M = 1e8
LENGTH_LIMIT_M = 1e6
OFFSET_LIMIT_M = 1e4
# ... and for what flows: the largest inrushes recorded are tens of m^3/s, the largest mine
# pumps a few; a local loss coefficient K is O(1) (a sharp bend ~1, a closed door is no K);
# a junction chamber is a room, not a district
FLOW_LIMIT_M3S = 1e4
LOSS_LIMIT = 100.0
AREA_LIMIT_M2 = 1e7


def _finite(v) -> bool:
    try:
        return v is not None and math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


#: node kinds that are boundaries of the network: their level is the surface's or the
#: outlet's, and they hold no water of their own
BOUNDARY_KINDS = ("outlet", "shaft_top")


def boundary_inrush_problem(mine: Mine, node_id: str) -> str | None:
    """Why an inrush cannot enter at node ``node_id`` (None if it can): a boundary node
    holds no water, so whatever came in there would leave the mine unseen (an inrush at
    a shaft top was dropped: 0 m3 flowed in, every place 'not reached').  The message
    names the nodes the water reaches first inside the mine."""
    idx = mine.node_index()
    if node_id not in idx:
        return None
    node = mine.nodes[idx[node_id]]
    if node.kind not in BOUNDARY_KINDS:
        return None
    what = ("a shaft top, open to the surface" if node.kind == "shaft_top" else
            "a fixed-level outlet" if node.outlet == "fixed" else "an outlet")
    inside = []
    for r in mine.roadways:
        other = r.to_node if r.from_node == node_id else r.from_node if r.to_node == node_id else None
        if other is not None and mine.nodes[idx[other]].kind not in BOUNDARY_KINDS:
            inside.append(f"{other} (by roadway {r.id})")
    where = (f"the water reaches {' or '.join(inside)} first: put the inrush there" if inside else
             "put the inrush at a node inside the mine")
    held = ("its level is fixed, so whatever enters there leaves" if node.outlet == "fixed" and
            node.kind == "outlet" else "it holds no water of its own, so an inrush there would leave the mine unseen")
    return f"node {node_id!r} is {what}, a boundary of the network: {held}; {where}"


def validate(mine: Mine) -> ValidationReport:
    rep = ValidationReport()
    err, warn = rep.errors.append, rep.warnings.append
    ids: dict[str, int] = {}
    for k, n in enumerate(mine.nodes):
        w = _where(mine, "node", n.id, n.line, n)
        if n.id in ids:
            first = ids[n.id]
            err(f"{w}: duplicate node id ({_first_at(mine, mine.nodes[first], first, 'node')}); "
                f"give each node its own id")
            continue
        ids[n.id] = k
        for c in ("x", "y", "z"):
            if not _finite(getattr(n, c)):
                err(f"{w}: coordinate {c} must be a finite number of metres, got {getattr(n, c)!r}")
            elif abs(getattr(n, c)) > COORDINATE_LIMIT_M:
                err(f"{w}: coordinate {c} = {getattr(n, c):g} m is beyond {COORDINATE_LIMIT_M:g} m; give "
                    f"coordinates in metres of a local or projected system")
        if n.kind not in NODE_KINDS:
            err(f"{w}: unknown node kind {n.kind!r}; use one of {', '.join(NODE_KINDS)}")
        if n.kind == "storage":
            if n.storage is None:
                err(f"{w}: a storage node needs a 'storage' table of [depth_m, area_m2] rows")
            else:
                d, a = n.storage.depth, n.storage.area
                if len(d) < 2:
                    err(f"{w}: storage table needs at least two [depth_m, area_m2] rows")
                elif not (np.all(np.isfinite(d)) and np.all(np.isfinite(a))):
                    err(f"{w}: storage table holds a NaN or infinite value")
                elif d[0] != 0.0:
                    err(f"{w}: storage table must start at depth 0, starts at {d[0]:g} m")
                elif np.any(np.diff(d) <= 0):
                    k = int(np.argmax(np.diff(d) <= 0)) + 1
                    err(f"{w}: storage table depths must increase (row {k + 1}: {d[k]:g} m after {d[k-1]:g} m)")
                elif np.any(a < 0) or a[-1] <= 0:
                    err(f"{w}: storage areas must be >= 0 and the top area > 0 m^2")
        if n.kind == "outlet":
            if n.outlet not in ("free", "fixed"):
                err(f"{w}: outlet type must be 'free' or 'fixed', got {n.outlet!r}")
            elif n.outlet == "fixed" and not _finite(n.fixed_level):
                err(f"{w}: a fixed-level outlet needs a finite 'level' (m), got {n.fixed_level!r}")
            elif n.outlet == "fixed" and abs(n.fixed_level) > COORDINATE_LIMIT_M:
                err(f"{w}: fixed level {n.fixed_level:g} m is beyond {COORDINATE_LIMIT_M:g} m; give it in the "
                    f"mine's elevation datum (m)")
        if n.area is not None and (not _finite(n.area) or n.area <= 0):
            err(f"{w}: junction plan area must be a positive number of m^2, got {n.area!r}")
        elif n.area is not None and n.area > AREA_LIMIT_M2:
            err(f"{w}: junction plan area {n.area:g} m^2 is beyond {AREA_LIMIT_M2:g} m^2; give a chamber's floor "
                f"area in m^2 (a large open volume is a storage node with a table)")

    rids: dict[str, int] = {}
    index = {n.id: i for i, n in enumerate(mine.nodes)}
    for k, r in enumerate(mine.roadways):
        w = _where(mine, "roadway", r.id, r.line, r)
        if r.id in rids:
            first = rids[r.id]
            err(f"{w}: duplicate roadway id ({_first_at(mine, mine.roadways[first], first, 'roadway')}); "
                f"give each roadway its own id")
        rids.setdefault(r.id, k)
        ends_ok = True
        for end, nid in (("from", r.from_node), ("to", r.to_node)):
            if nid not in index:
                err(f"{w}: '{end}' names node {nid!r}, which is not in the mine; add the node or fix the id")
                ends_ok = False
        msg = validate_shape(r.section.shape, r.section.width, r.section.height, r.section.top_width)
        if msg:
            err(f"{w}: {msg}")
        if not _finite(r.manning_n) or r.manning_n <= 0:
            err(f"{w}: Manning n must be a positive number (s m^-1/3, ~0.02-0.04 for rock), got {r.manning_n!r}")
        elif r.manning_n > 1.0:
            err(f"{w}: Manning n = {r.manning_n:g} s m^-1/3 is beyond any roadway's (rock ~0.02-0.04, a "
                f"rubble-choked drift ~0.1); give n, not a friction factor or a percentage")
        for name in ("entry_loss", "exit_loss", "offset_from", "offset_to"):
            v = getattr(r, name)
            if not _finite(v) or v < 0:
                err(f"{w}: {name} must be a finite number >= 0, got {v!r}")
            elif name.endswith("loss") and v > LOSS_LIMIT:
                err(f"{w}: {name} = {v:g} is beyond {LOSS_LIMIT:g}; it is a loss coefficient K (velocity "
                    f"heads lost), ~0.5 for an entrance and ~1 for a sharp bend")
            elif name.startswith("offset") and v > OFFSET_LIMIT_M:
                err(f"{w}: {name} = {v:g} m is beyond {OFFSET_LIMIT_M:g} m; an end offset is the height of the "
                    f"roadway's invert above its node's floor")
        if r.length is not None and (not _finite(r.length) or r.length <= 0):
            err(f"{w}: length must be a positive number of metres, got {r.length!r}")
        elif r.length is not None and r.length > LENGTH_LIMIT_M:
            err(f"{w}: length {r.length:g} m is beyond {LENGTH_LIMIT_M:g} m; give it in metres")
        if ends_ok:
            a, b = mine.nodes[index[r.from_node]], mine.nodes[index[r.to_node]]
            if r.from_node == r.to_node:
                err(f"{w}: both ends are node {r.from_node!r}; a roadway must join two different nodes")
            elif (r.length is not None and _finite(r.length) and r.length > 0 and
                  all(_finite(v) for v in (a.z, b.z, r.offset_from, r.offset_to))):
                drop = abs((a.z + r.offset_from) - (b.z + r.offset_to))
                if r.length < drop * (1.0 - 1e-9):
                    # steeper than vertical: a 0.1 m roadway falling 0.45 m stopped the solver
                    err(f"{w}: its length {r.length:g} m is shorter than the {drop:g} m its inverts differ in "
                        f"height; a roadway is at least as long as it falls: fix 'length' or the nodes' z")
            elif r.length is None:
                try:
                    length = mine.roadway_length(r, index)
                except (TypeError, ValueError, OverflowError):
                    length = float("nan")
                ends = (mine.nodes[index[r.from_node]], mine.nodes[index[r.to_node]])
                placed = all(_finite(getattr(n, c)) and abs(getattr(n, c)) <= COORDINATE_LIMIT_M
                             for n in ends for c in ("x", "y", "z"))
                if placed and not (length > 1e-6):
                    err(f"{w}: its two ends coincide in space (length 0); move a node or give a 'length'")
                elif placed and length > LENGTH_LIMIT_M:
                    err(f"{w}: its ends lie {length:g} m apart, beyond {LENGTH_LIMIT_M:g} m; check the nodes' "
                        f"coordinates (metres)")

    pids: set[str] = set()
    for p in mine.pumps:
        w = _where(mine, "pump", p.id, p.line)
        if p.id in pids:
            err(f"{w}: duplicate pump id; give each pump its own id")
        pids.add(p.id)
        if p.node not in index:
            err(f"{w}: suction node {p.node!r} is not in the mine; name an existing node or add it")
        if p.to_node is not None and p.to_node not in index:
            err(f"{w}: delivery node {p.to_node!r} is not in the mine (leave 'to' out to pump out of the mine)")
        elif p.to_node is not None and p.to_node == p.node:
            err(f"{w}: delivers to its own suction node {p.node!r}; name the node it lifts to, or leave 'to' out "
                f"to pump out of the mine")
        c = np.asarray(p.curve, dtype=float)
        if c.ndim != 2 or c.shape[1] != 2 or len(c) < 1 or not np.all(np.isfinite(c)):
            err(f"{w}: curve must be [head_m, flow_m3s] rows of finite numbers")
        elif np.any(c[:, 1] < 0) or (len(c) > 1 and np.any(np.diff(c[:, 0]) <= 0)):
            err(f"{w}: curve heads must increase and flows be >= 0")
        elif np.any(c[:, 1] > FLOW_LIMIT_M3S) or np.any(np.abs(c[:, 0]) > OFFSET_LIMIT_M):
            err(f"{w}: curve holds a flow over {FLOW_LIMIT_M3S:g} m^3/s or a head over {OFFSET_LIMIT_M:g} m; give "
                f"heads in m and flows in m^3/s")
        if not (_finite(p.on_depth) and _finite(p.off_depth)) or p.off_depth < 0 or p.on_depth < p.off_depth:
            err(f"{w}: need 0 <= off_depth <= on_depth, got on={p.on_depth!r}, off={p.off_depth!r}")

    for k, inr in enumerate(mine.inrushes):
        w = _where(mine, "inrush", f"#{k + 1} at {inr.node}", inr.line)
        if inr.node not in index:
            err(f"{w}: node {inr.node!r} is not in the mine; name an existing node")
        elif (why := boundary_inrush_problem(mine, inr.node)) is not None:
            err(f"{w}: {why}")
        h = inr.hydrograph
        if h.kind in ("constant", "ramp", "decay") and (not _finite(h.rate) or h.rate < 0):
            err(f"{w}: rate must be a finite number >= 0 m^3/s, got {h.rate!r}")
        peak = h.rate if h.kind in ("constant", "ramp", "decay") else (max(h.rates) if h.rates is not None
                                                                       and len(h.rates) else 0.0)
        if _finite(peak) and peak > FLOW_LIMIT_M3S:
            err(f"{w}: an inflow of {peak:g} m^3/s is beyond {FLOW_LIMIT_M3S:g} m^3/s; give the rate in m^3/s "
                f"(1 m^3/h = 1/3600 m^3/s)")

    if not mine.nodes:
        err(f"{mine.source}: the mine has no nodes")
    if mine.nodes and not rep.errors:
        comps = mine.components()
        if len(comps) > 1:
            desc = "; ".join(
                f"{len(c)} node{'s' if len(c) > 1 else ''} ({', '.join(c[:4])}{', ...' if len(c) > 4 else ''})"
                for c in comps)
            warn(f"{mine.source}: the network is not connected; it has {len(comps)} components: {desc}. "
                 f"Water cannot pass between them; join them with a roadway if they are connected underground")
        parts = _closed_parts(mine)
        for comp in parts:
            holds = water_capacity(mine, comp)
            if holds > 0.0:   # a lone node without roadways holds nothing
                part = ("the mine" if len(comp) == len(mine.nodes) else
                        f"the part of {len(comp)} node{'s' if len(comp) > 1 else ''} "
                        f"({', '.join(comp[:4])}{', ...' if len(comp) > 4 else ''})")
                warn(f"{mine.source}: water that enters {part} cannot leave it: it has no outlet or shaft_top "
                     f"node and no pump out of the mine. Its roadways and sumps hold about "
                     f"{holds:,.0f} m3; once they are full, the forecast's levels there are "
                     f"no longer physical (the forecast says when). Add the mine's way out if it has one")
    return rep


def _closed_parts(mine: Mine, reached_only: bool = True) -> list[list[str]]:
    """The parts of the mine that water reaches and cannot leave, sorted node ids each
    (with ``reached_only`` False, every part water cannot leave, reached or not).

    A part is what roadways join. Water leaves a part by an outlet or shaft top in it, by
    a pump out of the mine, or by a pump into a part it can leave; it reaches a part with
    an inrush of the file, or by a pump from a part it reaches (a mine in one part is
    reached whatever its file says: the command line can name the inrush). Pumps run one
    way, so a part fed only by a pump from a drained part is closed although a graph
    joined through the pump would join them."""
    import networkx as nx

    g = nx.MultiGraph()
    g.add_nodes_from(n.id for n in mine.nodes)
    for r in mine.roadways:
        g.add_edge(r.from_node, r.to_node)
    parts = [sorted(c) for c in nx.connected_components(g)]
    of = {nid: k for k, c in enumerate(parts) for nid in c}
    kinds = {n.id: n.kind for n in mine.nodes}
    leaves = [any(kinds[nid] in ("outlet", "shaft_top") for nid in c) for c in parts]
    reached = [len(parts) == 1] * len(parts)
    for i in mine.inrushes:
        if i.node in of:
            reached[of[i.node]] = True
    pumps = [(of[p.node], None if p.to_node is None else of.get(p.to_node)) for p in mine.pumps if p.node in of]
    for a, b in pumps:
        if b is None:
            leaves[a] = True
    changed = True
    while changed:   # to a fixed point: each pass adds at least one part or stops
        changed = False
        for a, b in pumps:
            if b is None:
                continue
            if leaves[b] and not leaves[a]:
                leaves[a] = changed = True
            if reached[a] and not reached[b]:
                reached[b] = changed = True
    closed = [c for c, r, lv in zip(parts, reached, leaves) if (r or not reached_only) and not lv]
    closed.sort(key=len, reverse=True)
    return closed


def check(mine: Mine) -> list[str]:
    """Raise MineValidationError on errors; return the warnings."""
    rep = validate(mine)
    if rep.errors:
        raise MineValidationError(mine.source, rep.errors)
    return rep.warnings
