"""Dam break: a water column of width a and height H (Martin & Moyce 1952 use
H = 2a, n^2 = 2; Koshizuka & Oka 1996 the same with a = 0.146 m) stands
against the back wall (x = 0) of a tank of length L and collapses.  Measures
the surge-front position along the floor; the dimensionless comparison is
Z = x_front/a against T = t sqrt(2 g / a) for the n^2 = 2 column and
T = t sqrt(g / a) for the square column (Martin & Moyce: T = n t sqrt(g/a))."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from sph import geometry as geo
from sph.neighbours import CellList, Grid, cell_coords
from sph.particles import FLUID
from sph.simulation import Domain, Simulation

G = 9.81


def setup(scheme, dim=2, dx=None, width=0.146, height=None, length=None, depth_y=None, rho0=1000.0,
          dt_max=None, wall_manning_n=None):
    """The dam-break simulation; ``wall_manning_n``: rough tank walls (``sph.walls``),
    None: the scheme's artificial viscosity acts at the walls."""
    height = 2.0 * width if height is None else height
    length = 4.0 * width if length is None else length
    dx = width / 20.0 if dx is None else dx
    for name, v in (("width", width), ("height", height), ("length", length)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"dam break {name} must be positive and finite, got {v!r}")
    if length < width:
        raise ValueError(f"tank length {length} m is shorter than the column width {width} m")
    if dx > min(width, height):
        raise ValueError(f"dx = {dx} m is larger than the water column ({width} x {height} m)")
    depth_y = width if depth_y is None else depth_y
    yw = depth_y if dim == 3 else 0.0
    u_max = math.sqrt(2 * G * height)
    c0 = scheme.c0_factor * u_max
    nl = geo.n_layers(scheme, dx)
    fluid = geo.fluid_block((0, 0, 0), (width, yw, height), dx, dim)
    tank_h = 1.5 * height
    walls = geo.tank_walls(np.zeros(3), np.array([length, yw, tank_h]), dx, nl, dim)
    parts = geo.build_particles(fluid, walls, scheme, dx, dim, rho0, c0, G, surface_z=height,
                                wall_shape=geo.tank_shape(np.zeros(3), np.array([length, yw, tank_h]), dim))
    pad = (nl + 1) * dx
    dom = Domain(np.array([-pad, -pad if dim == 3 else 0.0, -pad]),
                 np.array([length + pad, yw + pad if dim == 3 else 0.0, 4.0 * height]))
    sim = Simulation(parts, scheme, dom, dim, dx, u_max=u_max, rho0=rho0, gravity=(0, 0, -G),
                     dt_max=dt_max, wall_manning_n=wall_manning_n)
    sim.case = {"width_m": width, "height_m": height, "length_m": length}
    return sim


@njit(cache=True)
def _front(pos, kind, radius, min_n, cell_start, lo, inv_cell, nx, ny, nz, reach):
    best = -1e300
    r2 = radius * radius
    for i in range(pos.shape[0]):
        if kind[i] != FLUID or pos[i, 0] <= best:
            continue
        cx, cy, cz = cell_coords(pos[i, 0], pos[i, 1], pos[i, 2], lo, inv_cell, nx, ny, nz)
        x0 = max(cx - reach, 0)
        x1 = min(cx + reach, nx - 1)
        cnt = 0
        for zz in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
            for yy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                base = nx * (yy + ny * zz)
                for j in range(cell_start[base + x0], cell_start[base + x1 + 1]):
                    if j != i and kind[j] == FLUID:
                        d = ((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2
                             + (pos[i, 2] - pos[j, 2]) ** 2)
                        if d < r2:
                            cnt += 1
        if cnt >= min_n:
            best = pos[i, 0]
    return best


def _front_rule(dx, dim):
    """(search radius, least fluid neighbours) of a particle that belongs to the water body."""
    return 1.5 * dx, 3 if dim == 2 else 5


def front(sim) -> float:
    """Surge-front distance from the back wall: the furthest fluid particle that
    still belongs to the water body (at least 3 fluid neighbours in 2D, 5 in
    3D, within 1.5 dx: detached droplets do not count), plus half a spacing
    (the edge of its volume), so the initial front is exactly a."""
    pa = sim.particles
    # the cell sort of the last list build: particles have moved < skin/2 since,
    # well inside the margin of a 1.5 dx search in cells of (rc + skin)/2
    x = _front(pa.pos, pa.kind, *_front_rule(sim.dx, sim.dim), *sim.cells.args())
    return float(x + 0.5 * sim.dx)


def front_of_positions(fluid_pos, dx, dim, lo, hi) -> float:
    """``front`` by the same rule for bare fluid positions (n, 3) -- another code's
    output -- inside the box (lo, hi)."""
    radius, min_n = _front_rule(dx, dim)
    cells = CellList(Grid.for_domain(lo, hi, radius, dim, reach=2))
    order, _ = cells.sort(np.ascontiguousarray(fluid_pos, dtype=np.float64))
    pos = np.ascontiguousarray(fluid_pos[order], dtype=np.float64)
    x = _front(pos, np.full(len(pos), FLUID, dtype=np.int8), radius, min_n, *cells.args())
    return float(x + 0.5 * dx)


class FrontLog:
    def __init__(self, interval):
        self.interval = interval
        self.rows = []

    def __call__(self, sim):
        self.rows.append((sim.t, front(sim)))


def front_error(t, x, a, T_ref, Z_ref, time_scale, z_max=None):
    """Relative error of the simulated front Z = x/a against reference points
    (T_ref, Z_ref), interpolating the simulation at T_ref.  ``time_scale`` is
    the factor in T = t * time_scale.  Points beyond the simulated time (or
    with Z_ref > z_max) are left out.  Returns (mean |err|, max |err|, n)."""
    T = np.asarray(t) * time_scale
    Z = np.asarray(x) / a
    T_ref = np.asarray(T_ref, float)
    Z_ref = np.asarray(Z_ref, float)
    sel = (T_ref > 0) & (T_ref <= T.max())
    if z_max is not None:
        sel &= Z_ref <= z_max
    if not sel.any():
        raise ValueError("no reference points inside the simulated time")
    Zs = np.interp(T_ref[sel], T, Z)
    err = np.abs(Zs - Z_ref[sel]) / Z_ref[sel]
    return float(err.mean()), float(err.max()), int(sel.sum())
