"""Sizes of a mine: roadway lengths and sections, what it holds when full, its highest roof.

Vectorised over the roadways (a synthetic mine has up to 100,000 of them): ``mineflood
info`` reports these, validation warns with them, the network model words its warnings
with them.
"""
from __future__ import annotations

import math

import numpy as np

from . import sections
from .model import Mine


def node_arrays(mine: Mine) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node x, y, z (m) as arrays, in the mine's node order."""
    xyz = np.array([(n.x, n.y, n.z) for n in mine.nodes], dtype=float).reshape(-1, 3)
    return xyz[:, 0], xyz[:, 1], xyz[:, 2]


def _ends(mine: Mine, index: dict[str, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node indices of each roadway's ends, and the inverts' offsets above those floors (m)."""
    a = np.fromiter((index[r.from_node] for r in mine.roadways), dtype=np.int64, count=len(mine.roadways))
    b = np.fromiter((index[r.to_node] for r in mine.roadways), dtype=np.int64, count=len(mine.roadways))
    off = np.array([(r.offset_from, r.offset_to) for r in mine.roadways], dtype=float).reshape(-1, 2)
    return a, b, off


def roadway_lengths(mine: Mine, index: dict[str, int]) -> np.ndarray:
    """Length (m) of each roadway: the given one, else the 3D distance between its inverts."""
    x, y, z = node_arrays(mine)
    a, b, off = _ends(mine, index)
    given = np.array([np.nan if r.length is None else r.length for r in mine.roadways], dtype=float)
    dz = (z[a] + off[:, 0]) - (z[b] + off[:, 1])
    geometric = np.sqrt((x[a] - x[b]) ** 2 + (y[a] - y[b]) ** 2 + dz ** 2)
    return np.where(np.isnan(given), geometric, given)


def roadway_full_areas(mine: Mine) -> np.ndarray:
    """Full cross-section area (m^2) of each roadway (profiles are shared, so computed once each)."""
    # keyed by object identity: hashing a frozen dataclass per roadway costs more than the lookup saves
    cache: dict[int, float] = {}
    out = np.empty(len(mine.roadways))
    for k, r in enumerate(mine.roadways):
        a = cache.get(id(r.section))
        if a is None:
            a = cache[id(r.section)] = sections.full_area(*r.section.params)
        out[k] = a
    return out


def roadway_volume(mine: Mine, index: dict[str, int] | None = None) -> float:
    """Water (m^3) the roadways hold full: length times full cross-section, summed."""
    index = mine.node_index() if index is None else index
    return float(np.sum(roadway_lengths(mine, index) * roadway_full_areas(mine)))


def node_crowns(mine: Mine, index: dict[str, int] | None = None) -> np.ndarray:
    """Height (m) of each node's roof above its floor: the highest roadway roof that
    meets it (offset plus section height), 3 m where none does."""
    index = mine.node_index() if index is None else index
    crown = np.zeros(len(mine.nodes))
    for r in mine.roadways:
        for nid, off in ((r.from_node, r.offset_from), (r.to_node, r.offset_to)):
            k = index[nid]
            crown[k] = max(crown[k], off + r.section.height)
    crown[crown == 0] = 3.0
    return crown


def water_capacity(mine: Mine, nodes=None) -> float:
    """Water (m^3) the roadways and chambers among ``nodes`` (all by default) hold when
    full to their roofs: each roadway's full section times its length (counted with its
    from node), each storage chamber's table at its top row, and each junction given a plan
    ``area`` that area up to its crown (``node_crowns``), as the network model stores it."""
    index = mine.node_index()
    vol = roadway_lengths(mine, index) * roadway_full_areas(mine)
    crown = node_crowns(mine, index)
    ids = None if nodes is None else set(nodes)
    if ids is not None:
        vol = vol[np.fromiter((r.from_node in ids for r in mine.roadways), dtype=bool, count=len(mine.roadways))]
    inside = [k for k, n in enumerate(mine.nodes) if ids is None or n.id in ids]
    chambers = [mine.nodes[k].storage.volume(float(mine.nodes[k].storage.depth[-1])) for k in inside
                if mine.nodes[k].kind == "storage" and mine.nodes[k].storage is not None]
    rooms = [float(mine.nodes[k].area) * crown[k] for k in inside
             if mine.nodes[k].area is not None and mine.nodes[k].kind not in ("outlet", "shaft_top")]
    return math.fsum([*vol.tolist(), *chambers, *rooms])


def highest_roof(mine: Mine) -> float:
    """The highest roof (m) in the mine, over its roadways' ends and its storage chambers'
    top rows: above it no water stands unconfined."""
    index = mine.node_index()
    _, _, z = node_arrays(mine)
    tops = [float(z.max())] if len(z) else [0.0]
    if mine.roadways:
        a, b, off = _ends(mine, index)
        h = np.array([r.section.height for r in mine.roadways], dtype=float)
        tops.append(float(np.max(np.maximum(z[a] + off[:, 0], z[b] + off[:, 1]) + h)))
    tops += [n.z + float(n.storage.depth[-1]) for n in mine.nodes if n.kind == "storage" and n.storage is not None]
    return max(tops)
