"""Geometry: shapes as signed distance functions and particle sampling at a spacing dx.

Shapes describe the *interior* (the space water may occupy): negative inside,
positive in the rock/steel.  Particles are sampled on one lattice
``lo + (i + 1/2) dx``: lattice points inside a fluid block become fluid
particles, lattice points with ``0 < d < layers * dx`` become wall particles,
so an axis-aligned wall surface lies exactly half a spacing outside the last
fluid row.  Sloped and curved walls are staircase-sampled on the world
lattice, except the walls of straight roadway segments, which are sampled on a
lattice aligned with the roadway (``sample_walls``: a sloped floor is a plane of
particles).

In 2D the plane is x-z (y = 0).
"""
from __future__ import annotations

import math

import numpy as np

from sph import equations as eq
from sph import kernels as kn
from sph.particles import Particles
from sph.schemes import CONTINUITY, Scheme
from sph.walls import layers as wall_layers


# ---------------------------------------------------------------------------
# lattices
def lattice(lo, hi, dx, dim):
    """Points ``lo + (i + 1/2) dx`` inside the box [lo, hi] (y = 0 in 2D)."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    _check_dx(dx)
    axes = []
    for k in range(3):
        if dim == 2 and k == 1:
            axes.append(np.zeros(1))
            continue
        n = int(math.floor((hi[k] - lo[k]) / dx + 1e-9))
        axes.append(lo[k] + (np.arange(n) + 0.5) * dx)
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


def _check_dx(dx):
    if not (isinstance(dx, (int, float, np.floating)) and math.isfinite(dx) and dx > 0):
        raise ValueError(f"dx must be a positive finite number, got {dx!r}")


def fluid_block(lo, hi, dx, dim):
    """Fluid particles filling the box [lo, hi]; errors if dx does not fit."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    ext = (hi - lo)[[0, 2] if dim == 2 else [0, 1, 2]]
    if np.any(~np.isfinite(ext)):
        raise ValueError("fluid block bounds must be finite")
    if np.any(ext < dx):
        raise ValueError(f"dx = {dx} m is larger than the fluid block ({ext.min():.4g} m); "
                         f"use dx <= {ext.min():.4g} m")
    return lattice(lo, hi, dx, dim)


def tank_shape(lo, hi, dim, top=False) -> "Box":
    """The void of a tank [lo, hi] (``tank_walls``): open above unless ``top``, and
    without side walls across y in 2D."""
    lo = np.array(lo, float)
    hi = np.array(hi, float)
    far = 1e3 * max(1.0, float(np.max(hi - lo)))
    if not top:
        hi[2] += far
    if dim == 2:
        lo[1], hi[1] = -far, far
    return Box(lo, hi)


def tank_walls(lo, hi, dx, n_layers, dim, top=False):
    """Wall particles around the box [lo, hi] (open at the top unless ``top``),
    on the lattice of ``fluid_block(lo, ...)``."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    pad = n_layers * dx
    olo = lo - pad
    ohi = hi + pad
    if not top:
        ohi[2] = hi[2]
    if dim == 2:
        olo[1] = ohi[1] = 0.0
    pts = lattice(olo, ohi, dx, dim)
    ax = [0, 2] if dim == 2 else [0, 1, 2]
    inside = np.all((pts[:, ax] > lo[ax]) & (pts[:, ax] < hi[ax]), axis=1)
    return pts[~inside]


# ---------------------------------------------------------------------------
# signed distance shapes (interior negative)
class Shape:
    def __call__(self, p):  # pragma: no cover - abstract
        raise NotImplementedError

    def __or__(self, other):
        return Union(self, other)

    def __sub__(self, other):
        return Difference(self, other)

    def __and__(self, other):
        return Intersection(self, other)


class Box(Shape):
    def __init__(self, lo, hi):
        self.lo = np.asarray(lo, float)
        self.hi = np.asarray(hi, float)

    def __call__(self, p):
        c = 0.5 * (self.lo + self.hi)
        e = 0.5 * (self.hi - self.lo)
        q = np.abs(p - c) - e
        out = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return out + np.minimum(q.max(axis=1), 0.0)


class HalfSpace(Shape):
    """Points on the side of the plane the normal points to (e.g. above a sloped floor)."""

    def __init__(self, point, normal):
        n = np.asarray(normal, float)
        self.n = n / np.linalg.norm(n)
        self.p0 = np.asarray(point, float)

    def __call__(self, p):
        return -((p - self.p0) @ self.n)


class Union(Shape):
    def __init__(self, *shapes):
        self.shapes = shapes

    def __call__(self, p):
        return np.min([s(p) for s in self.shapes], axis=0)


class Intersection(Shape):
    def __init__(self, *shapes):
        self.shapes = shapes

    def __call__(self, p):
        return np.max([s(p) for s in self.shapes], axis=0)


class Difference(Shape):
    def __init__(self, a, b):
        self.a, self.b = a, b

    def __call__(self, p):
        return np.maximum(self.a(p), -self.b(p))


class Roadway(Shape):
    """Straight roadway segment from ``start`` to ``end`` (points on the floor
    centre line; a difference in z is the floor slope), rectangular section
    ``width`` x ``height``, or arched: vertical walls of ``height`` topped by a
    semicircle of radius width/2.  Closed at both ends (an open end is made by
    a clip plane in ``sample_walls``)."""

    def __init__(self, start, end, width, height, arched=False):
        self.start = np.asarray(start, float)
        self.end = np.asarray(end, float)
        d = self.end - self.start
        self.length = float(np.linalg.norm(d))
        if self.length <= 0 or width <= 0 or height <= 0:
            raise ValueError("roadway needs a positive length, width and height")
        self.t = d / self.length
        u = np.cross(self.t, [0.0, 0.0, 1.0])
        if np.linalg.norm(u) < 1e-9:
            raise ValueError("a roadway cannot be vertical")
        self.u = u / np.linalg.norm(u)
        self.n = np.cross(self.u, self.t)
        self.width, self.height, self.arched = float(width), float(height), bool(arched)

    def local(self, p):
        q = p - self.start
        return q @ self.t, q @ self.u, q @ self.n

    def section_sdf(self, a, b):
        w2 = 0.5 * self.width
        qa = np.abs(a) - w2
        qb = np.abs(b - 0.5 * self.height) - 0.5 * self.height
        rect = np.hypot(np.maximum(qa, 0), np.maximum(qb, 0)) + np.minimum(np.maximum(qa, qb), 0)
        if not self.arched:
            return rect
        # the roof is the upper half of the circle only: with walls lower than the
        # radius, the whole disc would reach below the floor and open a hole in it
        circ = np.maximum(np.hypot(a, b - self.height) - w2, self.height - b)
        return np.minimum(rect, circ)

    def __call__(self, p):
        s, a, b = self.local(p)
        d2 = self.section_sdf(a, b)
        ds = np.maximum(-s, s - self.length)
        return np.where((d2 > 0) & (ds > 0), np.hypot(d2, ds), np.maximum(d2, ds))

    @property
    def top(self):
        return self.height + (0.5 * self.width if self.arched else 0.0)


#: where the lattices of two roadways meet, each keeps its points up to this far (in
#: spacings, measured as the difference of the two roadways' signed distances) into the
#: other's side, and a point closer than ``SEAM`` spacings to one already placed is left
#: out.  The overlap is what keeps the seam tight: dropping every point within 0.9
#: spacings of the other lattice instead left a slot 1.6 spacings wide through all three
#: floor layers where a T junction's stem met its straight branch, and water leaked
#: under the floor there (measured: 20 particles in 55 s of the hybrid study's tee).
SEAM_MARGIN = 0.5
SEAM = 0.5


def roadways_of(shape: Shape) -> list:
    """The straight roadway segments that make up the interior of ``shape``, in the
    order they appear (the second operand of a difference removes space, so its
    roadways do not count)."""
    if isinstance(shape, Roadway):
        return [shape]
    if isinstance(shape, (Union, Intersection)):
        return [r for s in shape.shapes for r in roadways_of(s)]
    if isinstance(shape, Difference):
        return roadways_of(shape.a)
    return []


def _aligned_lattice(road: Roadway, dx, s_lo, s_hi, pad, dim):
    """Points of a lattice aligned with ``road`` (along it, across it, up from its
    floor, each ``(i + 1/2) dx``) covering ``s_lo <= s <= s_hi`` and the section padded
    by ``pad``: (s, a, b) local coordinates and world points.  In 2D the section is
    the roadway's centre plane (a = 0)."""
    w2 = 0.5 * road.width
    s = s_lo + (np.arange(int(math.floor((s_hi - s_lo) / dx + 1e-9))) + 0.5) * dx
    if dim == 2:
        a = np.zeros(1)
    else:
        a = -w2 - pad + (np.arange(int(math.floor((road.width + 2 * pad) / dx + 1e-9))) + 0.5) * dx
    b = -pad + (np.arange(int(math.floor((road.top + 2 * pad) / dx + 1e-9))) + 0.5) * dx
    S, A, B = (g.ravel() for g in np.meshgrid(s, a, b, indexing="ij"))
    world = road.start + np.outer(S, road.t) + np.outer(A, road.u) + np.outer(B, road.n)
    return S, A, B, world


def far_from(points, placed, radius):
    """Mask of ``points`` with no point of ``placed`` closer than ``radius`` (m)
    (a cell hash of edge ``radius``: every such neighbour is in the 27 cells around)."""
    points = np.asarray(points, float).reshape(-1, 3)
    placed = np.asarray(placed, float).reshape(-1, 3)
    far = np.ones(len(points), bool)
    if len(points) == 0 or len(placed) == 0:
        return far
    lo = np.minimum(points.min(axis=0), placed.min(axis=0))
    kp = np.floor((points - lo) / radius).astype(np.int64) + 1
    kq = np.floor((placed - lo) / radius).astype(np.int64) + 1
    n = np.maximum(kp.max(axis=0), kq.max(axis=0)) + 2

    def key(k):
        return k[:, 0] + n[0] * (k[:, 1] + n[1] * k[:, 2])

    order = np.argsort(key(kq), kind="stable")
    keys, placed = key(kq)[order], placed[order]
    r2 = radius * radius
    for off in np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij")).reshape(3, -1).T:
        q = key(kp + off)
        first = np.searchsorted(keys, q, "left")
        end = np.searchsorted(keys, q, "right")
        for j in range(int((end - first).max())):
            idx = np.nonzero(far & (first + j < end))[0]
            d2 = ((points[idx] - placed[first[idx] + j]) ** 2).sum(axis=1)
            far[idx[d2 < r2]] = False
    return far


def sample_walls(shape: Shape, lo, hi, dx, n_layers, dim, clips=()):
    """Wall particles: points with ``0 < shape(p) < n_layers dx`` inside the box
    [lo, hi] padded by the wall thickness; ``clips`` are (point, outward normal) planes
    beyond which no wall is placed (open ends of a roadway, where emitters and
    absorbers sit).

    The walls of each straight roadway in ``shape`` are sampled on a lattice aligned
    with it, so that a sloped floor is a smooth plane of particles half a spacing
    below the floor instead of a staircase of the world lattice (a step a whole
    spacing high where the floor crosses a lattice level).  Where roadways meet, each
    roadway's lattice keeps its own side of the seam and a band ``SEAM_MARGIN``
    spacings beyond it, less the points within ``SEAM`` spacings of one already placed
    (an overlap, never a gap); what no roadway lattice reaches is sampled on the world
    lattice.
    """
    _check_dx(dx)
    pad = n_layers * dx
    lo = np.asarray(lo, float) - pad
    hi = np.asarray(hi, float) + pad

    def in_wall(pts):
        d = shape(pts)
        keep = (d > 0) & (d < pad)
        keep &= np.all((pts >= lo - 1e-12) & (pts <= hi + 1e-12), axis=1) if dim == 3 else \
            (pts[:, 0] >= lo[0] - 1e-12) & (pts[:, 0] <= hi[0] + 1e-12) & \
            (pts[:, 2] >= lo[2] - 1e-12) & (pts[:, 2] <= hi[2] + 1e-12)
        for p0, nrm in clips:
            nrm = np.asarray(nrm, float) / np.linalg.norm(nrm)
            keep &= (pts - np.asarray(p0, float)) @ nrm <= 0.0
        return pts[keep]

    roads = roadways_of(shape)
    placed = np.zeros((0, 3))
    for k, road in enumerate(roads):
        pts = in_wall(_aligned_lattice(road, dx, -pad, road.length + pad, pad, dim)[3])
        if len(roads) > 1:
            # this roadway's side of the seams: where its own wall is the nearest, and a
            # band of SEAM_MARGIN spacings beyond
            others = np.min([r(pts) for j, r in enumerate(roads) if j != k], axis=0)
            pts = pts[road(pts) <= others + SEAM_MARGIN * dx]
        placed = np.concatenate([placed, pts[far_from(pts, placed, SEAM * dx)]])
    pts = in_wall(lattice(lo, hi, dx, dim))
    if roads:
        # the world lattice only where no roadway's lattice reaches (it reaches to half
        # a spacing inside the box it is built on)
        covered = np.zeros(len(pts), bool)
        for road in roads:
            s_, a_, b_ = road.local(pts)
            inner = pad - 0.5 * dx
            box = (s_ >= -inner) & (s_ <= road.length + inner) & (b_ >= -inner) & (b_ <= road.top + inner)
            if dim == 3:
                box &= np.abs(a_) <= 0.5 * road.width + inner
            covered |= box
        # and no deeper than the roadways' own outer layer, (n_layers - 1/2) dx: a world
        # point beyond it, on the outer skin of a sloped roadway's wall, adds a particle
        # that no fluid particle reaches
        pts = pts[~covered & (shape(pts) <= pad - 0.5 * dx + 1e-9 * dx)]
    return np.concatenate([placed, pts[far_from(pts, placed, SEAM * dx)]])


def sample_fluid(shape: Shape, region: Shape, lo, hi, dx, dim):
    """Fluid particles: lattice points inside both ``shape`` and ``region``."""
    pts = lattice(lo, hi, dx, dim)
    keep = (shape(pts) < 0) & (region(pts) < 0)
    if not keep.any():
        raise ValueError(f"no fluid particle fits at dx = {dx} m; use a smaller dx")
    return pts[keep]


def roadway_aligned(road: Roadway, dx, n_layers, fill_height=None, open_start=False, open_end=False, dim=3):
    """Particles of one straight roadway on a lattice aligned with it (in 2D, its
    centre plane):
    returns (fluid points up to ``fill_height`` above the floor, wall points).
    Walls extend ``n_layers`` beyond the section; open ends get no end wall."""
    _check_dx(dx)
    pad = n_layers * dx
    s_lo = 0.0 if open_start else -pad
    s_hi = road.length if open_end else road.length + pad
    S, A, B, world = _aligned_lattice(road, dx, s_lo, s_hi, pad, dim)
    d2 = road.section_sdf(A, B)
    ds = np.maximum(-S, S - road.length)
    if open_start:
        ds = np.where(S < 0, -1.0, ds)
    if open_end:
        ds = np.where(S > road.length, -1.0, ds)
    d = np.where((d2 > 0) & (ds > 0), np.hypot(d2, ds), np.maximum(d2, ds))
    wall = (d > 0) & (d < pad)
    fluid = d < 0
    if fill_height is not None:
        fluid &= B < fill_height
    else:
        fluid &= False
    return world[fluid], world[wall]


# ---------------------------------------------------------------------------
# particles with a hydrostatic initial state
def lattice_sum(kid, rc, dx, dim):
    """sum_j W(|x_j|) over a full lattice of spacing dx (self included)."""
    n = int(math.ceil(rc / dx)) + 1
    r = np.arange(-n, n + 1) * dx
    if dim == 2:
        X, Z = np.meshgrid(r, r, indexing="ij")
        d = np.hypot(X, Z).ravel()
    else:
        X, Y, Z = np.meshgrid(r, r, r, indexing="ij")
        d = np.sqrt(X ** 2 + Y ** 2 + Z ** 2).ravel()
    return float(sum(kn.w(kid, float(x), rc, dim) for x in d if x < rc))


def hydrostatic_density(z, surface_z, scheme: Scheme, rho0, c0, g):
    """rho(z) such that p(rho) = rho0 g (surface - z) (clipped at 0 above the surface)."""
    p = rho0 * g * np.maximum(np.asarray(surface_z, float) - z, 0.0)
    return np.array([eq.rho_from_p(scheme.eos, float(pp), rho0, c0) for pp in np.atleast_1d(p)])


def build_particles(fluid_pts, wall_pts, scheme: Scheme, dx, dim, rho0, c0, g=9.81,
                    surface_z=None, fluid_vel=None, allow_empty=False, wall_shape=None) -> Particles:
    """Fluid + wall particles with masses and densities for ``scheme``.  No fluid is an
    error (dx too coarse for the block) unless ``allow_empty`` (a scene that starts dry
    and fills through an emitter).  ``wall_shape``: the void the walls bound (its signed
    distance gives each wall particle its face's normal and its depth, ``wall_feet``:
    rough walls need them).

    The fluid starts from the hydrostatic field below ``surface_z`` (if given; the
    top of each block by default is the caller's choice).  Summation schemes:
    ``m = rho / sum_lattice W`` so that summation returns rho on the initial
    lattice; continuity schemes: ``m = rho dx^dim``.
    """
    _check_dx(dx)
    fluid_pts = np.asarray(fluid_pts, float).reshape(-1, 3)
    if len(fluid_pts) == 0 and not allow_empty:
        raise ValueError(f"no fluid particles at dx = {dx} m (dx larger than the fluid block?)")
    if surface_z is not None:
        rho_f = hydrostatic_density(fluid_pts[:, 2], surface_z, scheme, rho0, c0, g)
    else:
        rho_f = np.full(len(fluid_pts), rho0)
    if scheme.density == CONTINUITY:
        vol = dx ** dim
        m_f = rho_f * vol
        m_b = rho0 * vol
    else:
        s = lattice_sum(scheme.kernel_density, scheme.rc_over_dx * dx, dx, dim)
        m_f = rho_f / s
        m_b = rho0 / s
    faces = None if wall_shape is None else wall_feet(wall_shape, wall_pts, dx)
    return Particles.from_blocks(fluid_pts, wall_pts, rho_f, m_f, rho0, m_b, fluid_vel=fluid_vel,
                                 boundary_faces=faces)


def wall_feet(shape: Shape, pts, dx):
    """``(normal, depth)``: for each wall point, the unit normal towards the void
    ``shape`` bounds of its nearest face, ``-grad d``, and its depth below it, ``d``, from
    the shape's signed distance ``d`` (positive in the rock) and a central-difference
    gradient (step dx / 1000); the foot, the nearest point of the face, is ``point +
    depth * normal``.  Both zero where the gradient is not defined (a point on a ridge of
    the distance, equally near two faces whose normals differ by more than 120 degrees); on
    a gentler ridge (a 90-degree edge of the rock) the normal is the bisector of the two
    faces'."""
    pts = np.asarray(pts, float).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros((0, 3)), np.zeros(0)
    d = shape(pts)
    e = 1e-3 * dx
    grad = np.empty_like(pts)
    for k in range(3):
        off = np.zeros(3)
        off[k] = e
        grad[:, k] = (shape(pts + off) - shape(pts - off)) / (2.0 * e)
    norm = np.linalg.norm(grad, axis=1)
    ok = norm > 0.5             # |grad d| = 1 off the ridges; cos(60 deg) on a 120-degree ridge
    unit = grad / np.where(ok, norm, 1.0)[:, None]
    return np.where(ok[:, None], -unit, 0.0), np.where(ok, d, 0.0)


def n_layers(scheme: Scheme, dx) -> int:
    return wall_layers(scheme.rc_over_dx * dx, dx)
