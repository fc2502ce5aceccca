"""Water-surface reconstruction: an octree level-set field refined only near the
free-surface particles, and a triangle mesh of its zero set (3D).

The field is the kernel colour function

    c(x) = sum_j V_j W(|x - x_j|, rc)          (fluid particles only)

which is 1 inside the water and 0 outside; its 0.5 level lies half a spacing beyond
the last particle row on a flat face (the midpoint rule of the half-space integral of
a symmetric kernel), i.e. where the water's boundary is, and at a wall it lies on the
wall surface, because wall particles are left out.  ``phi = 0.5 - c`` is the level-set
(negative in the water).

The octree (the seed paper's adaptive distance field, section 3) covers the particles
with one root cube.  A node is split while it lies within ``band`` of a free-surface
particle (``sph.surface``); others are leaves whose sign (water or air) is the field
at their centre.  The smallest nodes are *blocks* of ``block`` x ``block`` x ``block``
finest cells of edge ``h``: the field is sampled on each block's (block+1)^3 corners and
meshed there by marching cubes (scikit-image's, imported only when a mesh is made).
Neighbouring blocks share their face samples, so the per-block meshes meet exactly
and are welded into one.  ``uniform_mesh`` is the reference: the same field on one
uniform grid of spacing ``h`` over the whole box.

Wall-bounded water gives an open mesh (the free surface and its edges at the walls):
only the free surface is refined.  A drop or a block of water in the air gives a
closed mesh, whose area and enclosed volume the tests compare with the exact ones.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from sph import kernels as kn
from sph.neighbours import CellList, Grid, cell_coords

#: the colour-function level of the surface (see the module docstring)
ISO_LEVEL = 0.5


# ----------------------------------------------------------------------- the field
@njit(cache=True, parallel=True)
def _colour(points, pos, vol, kid, rc, cell_start, lo, inv_cell, nx, ny, nz, reach, out):
    s = kn.sigma(kid, rc, 3)
    rc2 = rc * rc
    for q in prange(points.shape[0]):
        x = points[q, 0]
        y = points[q, 1]
        z = points[q, 2]
        cx, cy, cz = cell_coords(x, y, z, lo, inv_cell, nx, ny, nz)
        x0 = max(cx - reach, 0)
        x1 = min(cx + reach, nx - 1)
        c = 0.0
        for zz in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
            for yy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                base = nx * (yy + ny * zz)
                for j in range(cell_start[base + x0], cell_start[base + x1 + 1]):
                    dx = x - pos[j, 0]
                    dy = y - pos[j, 1]
                    dz = z - pos[j, 2]
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < rc2:
                        c += vol[j] * kn.w_s(kid, math.sqrt(r2), rc, s)
        out[q] = c


class ColourField:
    """c(x) of a set of fluid particles; call with an (n, 3) array of points."""

    def __init__(self, pos, vol, rc, kernel="wendland"):
        self.pos = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 3)
        self.vol = np.ascontiguousarray(np.broadcast_to(np.asarray(vol, float), (len(self.pos),)))
        if not (math.isfinite(rc) and rc > 0):
            raise ValueError(f"kernel support rc must be positive, got {rc!r}")
        if len(self.pos) == 0:
            raise ValueError("no fluid particles to reconstruct a surface from")
        self.rc, self.kid = float(rc), kn.kernel_id(kernel)
        lo = self.pos.min(axis=0) - rc
        hi = self.pos.max(axis=0) + rc
        self.cells = CellList(Grid.for_domain(lo, hi, rc, 3))
        order, _ = self.cells.sort(self.pos)
        self.pos = self.pos[order]
        self.vol = self.vol[order]
        self.evaluations = 0

    def __call__(self, points):
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(len(points))
        _colour(points, self.pos, self.vol, self.kid, self.rc, *self.cells.args(), out)
        self.evaluations += len(points)
        return out


# ----------------------------------------------------------------------- the octree
@dataclass
class Octree:
    origin: np.ndarray           # lower corner of the root cube (m)
    h: float                     # finest cell edge (m)
    block: int                   # finest cells per block edge
    depth: int                   # levels below the root down to the blocks
    levels: list = field(default_factory=list)   # per level: integer coords of the nodes there (k, 3)
    leaves: list = field(default_factory=list)   # per level: coords of the leaves that are not blocks
    leaf_inside: list = field(default_factory=list)  # per level: water (True) or air at each leaf centre

    def size(self, level):
        return self.block * self.h * 2 ** (self.depth - level)

    @property
    def blocks(self):
        return self.levels[-1]

    def node_counts(self):
        return [len(n) for n in self.levels]


def _near_nodes(points, origin, size, band):
    """Integer coords of the nodes of edge ``size`` whose box, grown by ``band``,
    contains one of ``points``."""
    lo = np.floor((points - band - origin) / size).astype(np.int64)
    hi = np.floor((points + band - origin) / size).astype(np.int64)
    span = int((hi - lo).max()) + 1
    offs = np.stack(np.meshgrid(*[np.arange(span)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    cand = (lo[:, None, :] + offs[None, :, :])
    ok = np.all(cand <= hi[:, None, :], axis=2)
    return np.unique(cand[ok], axis=0)


def build_octree(surface_points, lo, hi, h, band, block=8, field_fn=None) -> Octree:
    """Octree over the box [lo, hi], split down to blocks of ``block`` cells of edge ``h``
    wherever a node lies within ``band`` of a surface point.  ``field_fn`` (a ColourField)
    gives each coarse leaf its water/air sign."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    extent = float((hi - lo).max())
    bsize = block * h
    depth = max(0, int(math.ceil(math.log2(max(extent / bsize, 1.0)))))
    tree = Octree(origin=lo.copy(), h=float(h), block=int(block), depth=depth)
    surface_points = np.asarray(surface_points, float).reshape(-1, 3)
    nodes = np.zeros((1, 3), dtype=np.int64)
    child = np.stack(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij"), axis=-1).reshape(-1, 3)
    for level in range(depth + 1):
        size = tree.size(level)
        if len(surface_points):
            near = _near_nodes(surface_points, tree.origin, size, band)
        else:
            near = np.zeros((0, 3), dtype=np.int64)
        is_near = _rows_in(nodes, near)
        tree.levels.append(nodes[is_near])
        leaves = nodes[~is_near]
        tree.leaves.append(leaves)
        if field_fn is not None and len(leaves):
            centres = tree.origin + (leaves + 0.5) * size
            tree.leaf_inside.append(field_fn(centres) >= ISO_LEVEL)
        else:
            tree.leaf_inside.append(np.zeros(len(leaves), dtype=bool))
        if level < depth:
            nodes = (2 * nodes[is_near][:, None, :] + child[None, :, :]).reshape(-1, 3)
    return tree


def _rows_in(a, b):
    """Mask over the rows of ``a`` that occur among the rows of ``b`` (integer arrays)."""
    if len(b) == 0 or len(a) == 0:
        return np.zeros(len(a), dtype=bool)
    both = np.concatenate([a, b])
    base = both.min(axis=0)
    span = both.max(axis=0) - base + 1
    key = lambda r: ((r[:, 0] - base[0]) * span[1] + (r[:, 1] - base[1])) * span[2] + (r[:, 2] - base[2])
    return np.isin(key(a), key(b))


# ----------------------------------------------------------------------- meshes
@dataclass
class SurfaceMesh:
    vertices: np.ndarray          # (nv, 3) m
    faces: np.ndarray             # (nf, 3) vertex indices, outward normals (towards the air)
    stats: dict = field(default_factory=dict)

    @property
    def n_triangles(self) -> int:
        return len(self.faces)

    def area(self) -> float:
        v = self.vertices[self.faces]
        return float(0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum())

    def enclosed_volume(self) -> float:
        """Volume inside a closed mesh (divergence theorem; outward faces count positive)."""
        v = self.vertices[self.faces]
        return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)

    def boundary_edges(self) -> int:
        """Edges used by one triangle only: 0 for a closed (watertight) mesh."""
        e = np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        _, counts = np.unique(e, axis=0, return_counts=True)
        return int((counts == 1).sum())


def march(values, origin, h, level=ISO_LEVEL):
    """Marching cubes of one box sampled at spacing ``h`` from ``origin``: vertices in
    metres, faces wound so that the normals point from high values to low ones."""
    from skimage.measure import marching_cubes   # scikit-image only when a mesh is made

    verts, faces, _, _ = marching_cubes(values, level=level, spacing=(h, h, h),
                                        gradient_direction="descent", allow_degenerate=False)
    # scikit-image's winding gives inward normals for a field that is high inside
    # (measured: a box's signed volume came out -V); reversed, the normals point to the air
    return verts + origin, faces[:, ::-1].copy()


def weld(vertices, faces, h):
    """Merge vertices that coincide (the shared faces of neighbouring blocks) and drop
    triangles that collapse; positions are keyed at 1e-6 h."""
    if len(vertices) == 0:
        return vertices.reshape(0, 3), faces.reshape(0, 3)
    key = np.round(vertices / (h * 1e-6)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return vertices[first], faces[keep]


def _block_samples(tree: Octree):
    b = tree.block
    ax = np.arange(b + 1)
    local = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)
    corners = tree.blocks * b
    return tree.origin + (corners[:, None, :] + local[None, :, :]) * tree.h


def octree_mesh(field_fn: ColourField, surface_points, lo, hi, h, band=None, block=8) -> SurfaceMesh:
    """Mesh of c = 0.5 from the octree: marching cubes per block near the surface points."""
    t0 = time.perf_counter()
    band = field_fn.rc + math.sqrt(3) * h if band is None else float(band)
    e0 = field_fn.evaluations
    tree = build_octree(surface_points, lo, hi, h, band, block=block, field_fn=field_fn)
    b = block
    pts = _block_samples(tree)
    vals = field_fn(pts.reshape(-1, 3)).reshape(len(tree.blocks), b + 1, b + 1, b + 1)
    verts, faces, nv, meshed = [], [], 0, 0
    for k in range(len(tree.blocks)):
        v = vals[k]
        if not (v.min() < ISO_LEVEL < v.max()):
            continue
        vv, ff = march(v, pts[k, 0], h)
        verts.append(vv)
        faces.append(ff + nv)
        nv += len(vv)
        meshed += 1
    if verts:
        vertices, fcs = weld(np.concatenate(verts), np.concatenate(faces), h)
    else:
        vertices, fcs = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    stats = {"method": "octree", "h_m": h, "block": block, "depth": tree.depth,
             "nodes_per_level": tree.node_counts(), "blocks": len(tree.blocks), "blocks_meshed": meshed,
             "field_evaluations": field_fn.evaluations - e0, "triangles": len(fcs),
             "seconds": time.perf_counter() - t0}
    return SurfaceMesh(vertices, fcs, stats)


def uniform_mesh(field_fn: ColourField, lo, hi, h) -> SurfaceMesh:
    """The reference: the same field on one uniform grid of spacing ``h`` over [lo, hi]."""
    t0 = time.perf_counter()
    lo = np.asarray(lo, float)
    n = np.ceil((np.asarray(hi, float) - lo) / h).astype(int) + 1
    axes = [lo[k] + np.arange(n[k]) * h for k in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    e0 = field_fn.evaluations
    vals = field_fn(pts).reshape(tuple(n))
    if vals.min() < ISO_LEVEL < vals.max():
        vertices, faces = march(vals, lo, h)
    else:
        vertices, faces = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    stats = {"method": "uniform", "h_m": h, "grid": [int(x) for x in n],
             "field_evaluations": field_fn.evaluations - e0, "triangles": len(faces),
             "seconds": time.perf_counter() - t0}
    return SurfaceMesh(vertices, faces, stats)


def reconstruct(pos, vol, surface_mask, dx, h=None, rc=None, block=8, method="octree") -> SurfaceMesh:
    """The water surface of fluid particles ``pos`` (volumes ``vol``; ``surface_mask``
    from ``sph.surface.free_surface``) at spacing ``dx``: finest cells ``h`` (default
    dx/2), colour-function support ``rc`` (default 2 dx, Wendland C2)."""
    pos = np.asarray(pos, float).reshape(-1, 3)
    h = 0.5 * dx if h is None else float(h)
    rc = 2.0 * dx if rc is None else float(rc)
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"finest cell h must be positive, got {h!r}")
    f = ColourField(pos, vol, rc)
    pad = rc + 2 * h
    lo = pos.min(axis=0) - pad
    hi = pos.max(axis=0) + pad
    if method == "octree":
        return octree_mesh(f, pos[np.asarray(surface_mask, bool)], lo, hi, h, block=block)
    if method == "uniform":
        return uniform_mesh(f, lo, hi, h)
    raise ValueError(f"unknown reconstruction method {method!r}; use 'octree' or 'uniform'")
