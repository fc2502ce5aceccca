"""Particles as a structure of arrays.

All arrays are contiguous float64 (positions and velocities ``(N, 3)``; in 2D
the y column is zero and the plane of motion is x-z, gravity along -z).
``kind`` is ``FLUID``, ``BOUNDARY`` (fixed wall particles, zero velocity) or
``BUFFER`` (boundary-like particles of an emitter that move at a prescribed
velocity and turn into fluid when they cross the emitter plane).
``ids`` is a stable identity: the arrays are re-sorted by cell every step, so
an index is not an identity.  ``wall_normal`` and ``wall_depth`` (m) are, for a wall
particle, the unit normal (towards the void) of the wall's face nearest to it and its
depth below that face (``sph.geometry.wall_feet``; the rough-wall friction law reads a
fluid particle's height above the face from them, ``sph.walls``); zero for fluid and
buffer particles and for walls whose face is not known.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

FLUID = 0
BOUNDARY = 1
BUFFER = 2

#: per-particle arrays that are permuted together when particles are re-sorted
FIELDS = ("pos", "vel", "rho", "p", "m", "kind", "ids", "acc", "drho", "wall_normal", "wall_depth")


@dataclass
class Particles:
    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    m: np.ndarray
    kind: np.ndarray
    p: np.ndarray = None
    ids: np.ndarray = None
    acc: np.ndarray = None
    drho: np.ndarray = None
    wall_normal: np.ndarray = None
    wall_depth: np.ndarray = None
    next_id: int = field(default=0)

    def __post_init__(self):
        n = len(self.rho)
        self.pos = np.ascontiguousarray(self.pos, dtype=np.float64).reshape(n, 3)
        self.vel = np.ascontiguousarray(self.vel, dtype=np.float64).reshape(n, 3)
        self.rho = np.ascontiguousarray(self.rho, dtype=np.float64)
        self.m = np.ascontiguousarray(self.m, dtype=np.float64)
        self.kind = np.ascontiguousarray(self.kind, dtype=np.int8)
        for name, shape in (("p", (n,)), ("acc", (n, 3)), ("drho", (n,)), ("wall_normal", (n, 3)),
                            ("wall_depth", (n,))):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(shape))
        self.wall_normal = np.ascontiguousarray(self.wall_normal, dtype=np.float64).reshape(n, 3)
        self.wall_depth = np.ascontiguousarray(self.wall_depth, dtype=np.float64)
        if self.ids is None:
            self.ids = np.arange(n, dtype=np.int64)
        self.next_id = max(self.next_id, int(self.ids.max()) + 1 if n else 0)
        for name in FIELDS:
            a = getattr(self, name)
            if len(a) != n:
                raise ValueError(f"particle array {name!r} has length {len(a)}, expected {n}")
        for name in ("pos", "vel", "rho", "m", "wall_normal", "wall_depth"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"particle array {name!r} contains NaN or infinite values")
        if n and (self.m <= 0).any():
            raise ValueError("particle masses must be positive")
        if n and (self.rho <= 0).any():
            raise ValueError("particle densities must be positive")

    # -- construction -------------------------------------------------------
    @classmethod
    def from_blocks(cls, fluid_pos, boundary_pos, rho_fluid, mass_fluid, rho0, mass_boundary,
                    fluid_vel=None, boundary_faces=None):
        """Fluid then boundary particles; ``rho_fluid`` and ``mass_fluid`` may be scalars;
        ``boundary_faces``: the walls' ``(wall_normal, wall_depth)`` (``sph.geometry.wall_feet``),
        zero if not given."""
        nf, nb = len(fluid_pos), len(boundary_pos)
        pos = np.vstack([np.reshape(fluid_pos, (nf, 3)), np.reshape(boundary_pos, (nb, 3))])
        vel = np.zeros((nf + nb, 3))
        if fluid_vel is not None:
            vel[:nf] = fluid_vel
        rho = np.concatenate([np.broadcast_to(rho_fluid, (nf,)), np.full(nb, rho0)])
        m = np.concatenate([np.broadcast_to(mass_fluid, (nf,)), np.broadcast_to(mass_boundary, (nb,))])
        kind = np.concatenate([np.full(nf, FLUID, np.int8), np.full(nb, BOUNDARY, np.int8)])
        normal = np.zeros((nf + nb, 3))
        depth = np.zeros(nf + nb)
        if boundary_faces is not None:
            normal[nf:] = np.reshape(boundary_faces[0], (nb, 3))
            depth[nf:] = np.reshape(boundary_faces[1], (nb,))
        return cls(pos=pos, vel=vel, rho=rho.astype(float), m=m.astype(float), kind=kind, wall_normal=normal,
                   wall_depth=depth)

    # -- bookkeeping --------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.rho)

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.kind == FLUID))

    @property
    def n_boundary(self) -> int:
        return int(np.count_nonzero(self.kind != FLUID))

    def permute(self, order: np.ndarray) -> None:
        """Re-order every per-particle array: new index k holds old particle ``order[k]``."""
        order = np.ascontiguousarray(order, dtype=np.int64)
        for name in FIELDS:
            a = np.ascontiguousarray(getattr(self, name))
            out = np.empty_like(a)
            if a.ndim == 2:
                _take_rows(a, order, out)
            else:
                _take(a, order, out)
            setattr(self, name, out)

    def keep(self, mask: np.ndarray) -> None:
        """Drop the particles where ``mask`` is False."""
        for name in FIELDS:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[mask]))

    def new_rows(self, pos, vel, rho, m, kind) -> dict:
        """The arrays of ``FIELDS`` for particles to add, with new ids (taken from
        ``next_id``); ``append`` and the CUDA backend's state add them."""
        k = len(pos)
        new_ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        self.next_id += k
        return dict(pos=np.reshape(pos, (k, 3)), vel=np.reshape(vel, (k, 3)),
                    rho=np.broadcast_to(rho, (k,)), m=np.broadcast_to(m, (k,)),
                    kind=np.broadcast_to(np.int8(kind), (k,)), ids=new_ids,
                    p=np.zeros(k), acc=np.zeros((k, 3)), drho=np.zeros(k),
                    wall_normal=np.zeros((k, 3)), wall_depth=np.zeros(k))

    def append(self, pos, vel, rho, m, kind) -> np.ndarray:
        """Add particles; returns their new ids."""
        add = self.new_rows(pos, vel, rho, m, kind)
        new_ids = add["ids"]
        for name in FIELDS:
            a = getattr(self, name)
            setattr(self, name, np.ascontiguousarray(np.concatenate([a, add[name].astype(a.dtype)])))
        return new_ids

    def copy(self) -> "Particles":
        return Particles(**{name: getattr(self, name).copy() for name in FIELDS}, next_id=self.next_id)


# The re-sort by cell at every list build gathers all eleven arrays: in parallel, not by
# numpy's fancy indexing (4.1 -> 0.6 ms for 74k particles on 2 threads).
@njit(cache=True, parallel=True, _nrt=False)
def _take_rows(a, order, out):
    for k in prange(order.shape[0]):
        for c in range(a.shape[1]):
            out[k, c] = a[order[k], c]


@njit(cache=True, parallel=True, _nrt=False)
def _take(a, order, out):
    for k in prange(order.shape[0]):
        out[k] = a[order[k]]
