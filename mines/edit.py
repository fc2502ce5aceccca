"""Editing a mine: cutting a roadway in two at a new junction.

A coupled SPH patch (``coupling.hybrid``) computes a node and a short stub of every
roadway that meets it; the network computes the rest.  Each such roadway is cut where
its stub ends, so the network has a node there to hand water across: the stub becomes
a roadway of its own (closed to the network while the patch runs) and the rest keeps
the roadway's id, so forecasts of the two models name the same places.
"""
from __future__ import annotations

import copy
import math

from .errors import MineError
from .model import Mine, Node, Roadway

#: a cut leaves at least this much roadway on each side (m, in plan)
MIN_PART_M = 1.0


def cut_node_id(node_id: str, roadway_id: str) -> str:
    """Id of the junction where roadway ``roadway_id`` is cut near ``node_id``."""
    return f"{node_id}~{roadway_id}"


def stub_roadway_id(roadway_id: str) -> str:
    """Id of the part of ``roadway_id`` between the node and the cut."""
    return f"{roadway_id}~stub"


def cut_roadway(mine: Mine, roadway_id: str, at_node: str, distance: float) -> Mine:
    """A copy of ``mine`` with roadway ``roadway_id`` cut ``distance`` metres (in plan)
    from its end at ``at_node``: a new junction ``cut_node_id(at_node, roadway_id)`` on the
    roadway's floor there, the part towards ``at_node`` as roadway
    ``stub_roadway_id(roadway_id)`` and the rest keeping ``roadway_id``, both in the
    roadway's own direction (from its from-node towards its to-node), with its section,
    roughness and losses (each end's loss stays at that end) and its length split in
    proportion when the length is given."""
    out = copy.deepcopy(mine)
    idx = out.node_index()
    rk = next((k for k, r in enumerate(out.roadways) if r.id == roadway_id), None)
    if rk is None:
        raise MineError(f"{mine.source}: roadway {roadway_id!r} is not in the mine")
    r = out.roadways[rk]
    if at_node not in (r.from_node, r.to_node) or r.from_node == r.to_node:
        raise MineError(f"{mine.source}: roadway {roadway_id!r} does not end at node {at_node!r}")
    here = out.nodes[idx[at_node]]
    from_here = r.from_node == at_node
    far = out.nodes[idx[r.to_node if from_here else r.from_node]]
    z_here = here.z + (r.offset_from if from_here else r.offset_to)
    z_far = far.z + (r.offset_to if from_here else r.offset_from)
    plan = math.hypot(far.x - here.x, far.y - here.y)
    if not (math.isfinite(distance) and MIN_PART_M <= distance <= plan - MIN_PART_M):
        raise MineError(f"{mine.source}: roadway {roadway_id!r} ({plan:.1f} m in plan) cannot be cut {distance:g} m "
                        f"from {at_node!r}: each part must be at least {MIN_PART_M:g} m long")
    new_id = cut_node_id(at_node, roadway_id)
    if new_id in idx:
        raise MineError(f"{mine.source}: node {new_id!r} already exists")
    f = distance / plan
    cut = Node(new_id, here.x + f * (far.x - here.x), here.y + f * (far.y - here.y), z_here + f * (z_far - z_here))
    out.nodes.append(cut)
    stub_len = rest_len = None
    if r.length is not None:
        stub_len, rest_len = f * r.length, (1.0 - f) * r.length
    stub_id = stub_roadway_id(roadway_id)
    if from_here:
        stub = Roadway(stub_id, at_node, new_id, r.section, stub_len, r.manning_n, r.entry_loss, 0.0,
                       r.offset_from, 0.0)
        rest = Roadway(roadway_id, new_id, r.to_node, r.section, rest_len, r.manning_n, 0.0, r.exit_loss,
                       0.0, r.offset_to, line=r.line)
    else:
        stub = Roadway(stub_id, new_id, at_node, r.section, stub_len, r.manning_n, 0.0, r.exit_loss,
                       0.0, r.offset_to)
        rest = Roadway(roadway_id, r.from_node, new_id, r.section, rest_len, r.manning_n, r.entry_loss, 0.0,
                       r.offset_from, 0.0, line=r.line)
    out.roadways[rk] = rest
    out.roadways.append(stub)
    return out
