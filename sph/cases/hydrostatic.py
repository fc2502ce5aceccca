"""Hydrostatic tank: water of depth H at rest in a tank of width W (x) (and W in y
in 3D), started from the hydrostatic density field.  Measures p(depth)."""
from __future__ import annotations

import math

import numpy as np

from sph import geometry as geo
from sph.simulation import Domain, Simulation

G = 9.81


def setup(scheme, dim=2, dx=0.01, depth=0.2, width=None, rho0=1000.0, dt_max=None, wall_manning_n=None):
    width = 2.0 * depth if width is None else width
    if not (math.isfinite(depth) and depth > 0 and math.isfinite(width) and width > 0):
        raise ValueError(f"depth and width must be positive, got {depth}, {width}")
    if dx > min(depth, width):
        raise ValueError(f"dx = {dx} m is larger than the tank (depth {depth} m, width {width} m)")
    u_max = math.sqrt(2 * G * depth)
    c0 = scheme.c0_factor * u_max
    nl = geo.n_layers(scheme, dx)
    yw = width if dim == 3 else 0.0
    lo = np.array([0.0, 0.0, 0.0])
    hi = np.array([width, yw, depth])
    fluid = geo.fluid_block(lo, hi, dx, dim)
    walls = geo.tank_walls(lo, np.array([width, yw, depth + 2 * dx]), dx, nl, dim)
    parts = geo.build_particles(fluid, walls, scheme, dx, dim, rho0, c0, G, surface_z=depth,
                                wall_shape=geo.tank_shape(lo, np.array([width, yw, depth + 2 * dx]), dim))
    pad = (nl + 1) * dx
    dom = Domain(lo - pad, np.array([width, yw, 1.5 * depth]) + pad)
    sim = Simulation(parts, scheme, dom, dim, dx, u_max=u_max, rho0=rho0, gravity=(0, 0, -G),
                     dt_max=dt_max, wall_manning_n=wall_manning_n)
    sim.case = {"depth_m": depth, "width_m": width}
    return sim


def pressure_profile(sim, depth):
    """Layer-averaged fluid pressure against depth below the initial surface
    (bins one dx thick, centred on the initial particle rows)."""
    f = sim.fluid()
    d = depth - f["pos"][:, 2]
    k = np.floor(d / sim.dx).astype(int)
    nb = int(round(depth / sim.dx))
    rows = []
    for b in range(nb):
        sel = k == b
        if sel.any():
            rows.append(((b + 0.5) * sim.dx, float(f["p"][sel].mean())))
    return np.array(rows)
