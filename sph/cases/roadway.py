"""Roadway pieces with an inrush: water enters through an emitter near the
upstream end and leaves through absorbers at the downstream end(s).

The emitter's face stands ``ceil(rc/dx)`` spacings inside the roadway, so that
its buffer lies inside the walls and the closed end wall behind it: with the
face at the open end, water left around the ends of the side walls and under
the buffer, and fell out of the domain (measured: the T junction at dx 0.1 m
lost its first particle at t = 0.3 s and stopped at 1.8 s).  Water that backs
up over the face into the buffer is taken out there by one more absorber, the
last of ``sim.absorbers`` (``back``), and counted.

Pieces (3D unless noted; ``straight`` and ``dip`` also run in 2D as a
longitudinal section):

* ``straight`` -- a rectangular (or ``arched``) roadway with a floor slope;
* ``dip`` -- a roadway that falls and rises again (V-shaped floor);
* ``t_junction`` / ``y_junction`` -- a branch leaves at 90 deg / 45 deg;
* ``obstacle`` -- a straight roadway with a machine block on the floor.
"""
from __future__ import annotations

import math

import numpy as np

from sph import geometry as geo
from sph.open_boundaries import Absorber, Emitter
from sph.simulation import Domain, Simulation

G = 9.81
PIECES = ("straight", "dip", "t_junction", "y_junction", "obstacle")


def _shape(piece, length, width, height, slope, arched):
    z_end = -length * slope
    main = geo.Roadway((0, 0, 0), (length, 0, z_end), width, height, arched=arched)
    outlets = [((length, 0.0, z_end), (1.0, 0.0, 0.0))]
    if piece in ("straight",):
        return main, outlets
    if piece == "obstacle":
        L = length
        block = geo.Box((0.45 * L, -0.25 * width, -1.0), (0.55 * L, 0.25 * width, 0.35 * height - 0.5 * L * slope))
        return main - block, outlets
    if piece == "dip":
        half = 0.5 * length
        zd = -0.25 * height
        a = geo.Roadway((0, 0, 0), (half, 0, zd), width, height, arched=arched)
        b = geo.Roadway((half, 0, zd), (length, 0, 0.0), width, height, arched=arched)
        # extend a little past the joint so the union has no wall inside it
        a2 = geo.Roadway((0, 0, 0), (half + 0.5 * width, 0, zd - 0.5 * width * (zd / half)), width, height, arched=arched)
        return geo.Union(a2, b), [((length, 0.0, 0.0), (1.0, 0.0, 0.0))]
    if piece in ("t_junction", "y_junction"):
        xj = 0.5 * length
        ang = math.pi / 2 if piece == "t_junction" else math.pi / 4
        bl = 0.5 * length
        end = np.array([xj + bl * math.cos(ang), bl * math.sin(ang), -xj * slope])
        start = np.array([xj - 0.5 * width * math.cos(ang), -0.5 * width * math.sin(ang), -xj * slope])
        branch = geo.Roadway(start, end, width, height, arched=arched)
        d = (end - start) / np.linalg.norm(end - start)
        outlets.append((tuple(end), (d[0], d[1], 0.0)))
        return geo.Union(main, branch), outlets
    raise ValueError(f"unknown roadway piece {piece!r}; choose one of {', '.join(PIECES)}")


def setup(scheme, piece="straight", dim=3, dx=0.05, length=4.0, width=1.0, height=1.0, slope=0.02,
          arched=False, inflow_speed=1.0, inflow_depth=None, rho0=1000.0, outlet_interval=0.1,
          wall_manning_n=None):
    if piece not in PIECES:
        raise ValueError(f"unknown roadway piece {piece!r}; choose one of {', '.join(PIECES)}")
    if dim == 2 and piece not in ("straight", "dip"):
        raise ValueError(f"piece {piece!r} is 3D only (2D runs a longitudinal section: straight, dip)")
    for name, v in (("length", length), ("width", width), ("height", height)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"roadway {name} must be positive, got {v}")
    if dx > min(width, height) / 4:
        raise ValueError(f"dx = {dx} m is too coarse for a {width} x {height} m roadway (need dx <= {min(width, height) / 4} m)")
    inflow_depth = 0.3 * height if inflow_depth is None else inflow_depth
    nl = geo.n_layers(scheme, dx)
    shape, outlets = _shape(piece, length, width, height, slope, arched)
    if dim == 2:
        # longitudinal section: the y extent is dropped; a 2D Roadway section is its centre plane
        pass
    top = height + (0.5 * width if arched else 0.0)
    lo = np.array([0.0, -width - length if piece in ("t_junction", "y_junction") else -0.5 * width,
                   -length * abs(slope) - 0.5 * height])
    hi = np.array([length + (0.5 * length if piece == "y_junction" else 0.0),
                   (0.5 * length + width) if piece in ("t_junction", "y_junction") else 0.5 * width,
                   top + length * abs(slope)])
    if dim == 2:
        lo[1] = hi[1] = 0.0
    clips = [(p, n) for p, n in outlets]
    walls = geo.sample_walls(shape, lo, hi, dx, nl, dim, clips=clips)
    u_max = max(inflow_speed, math.sqrt(2 * G * (height + length * abs(slope)))) 
    x_face = nl * dx      # the buffer, nl spacings deep, fills the roadway behind the face
    center = np.array([x_face, 0.0, 0.5 * inflow_depth - slope * x_face])
    em = Emitter(center, (1.0, 0.0, 0.0), inflow_speed, width=inflow_depth if dim == 2 else width - dx,
                 height=None if dim == 2 else inflow_depth)
    if dim == 2:
        em.width = inflow_depth
    # 2D face lies along z; 3D face spans y (e1) and z (e2)
    absorbers = [Absorber(np.asarray(p) + 0.0, n, interval=outlet_interval, name=f"outlet{k}")
                 for k, (p, n) in enumerate(outlets)]
    absorbers.append(Absorber((x_face - 0.5 * dx, 0.0, 0.0), (-1.0, 0.0, 0.0), interval=outlet_interval,
                              name="back"))
    # a little starting water so the first step has fluid: one layer in front of the emitter
    fl = geo.fluid_block((x_face, -0.5 * width + 0.5 * dx, 0.0), (x_face + 2 * dx, 0.5 * width - 0.5 * dx,
                         inflow_depth), dx, dim) if dim == 3 else \
        geo.fluid_block((x_face, 0, 0), (x_face + 2 * dx, 0, inflow_depth), dx, dim)
    parts = geo.build_particles(fl, walls, scheme, dx, dim, rho0, scheme.c0_factor * u_max, G,
                                surface_z=inflow_depth, fluid_vel=(inflow_speed, 0.0, 0.0), wall_shape=shape)
    pad = (nl + 2) * dx
    dom = Domain(lo - pad, hi + pad)
    if dim == 2:
        dom = Domain(np.array([lo[0] - pad, 0, lo[2] - pad]), np.array([hi[0] + pad, 0, hi[2] + pad]))
    sim = Simulation(parts, scheme, dom, dim, dx, u_max=u_max, rho0=rho0, gravity=(0, 0, -G),
                     emitters=[em], absorbers=absorbers, wall_manning_n=wall_manning_n)
    sim.case = {"piece": piece, "length_m": length, "width_m": width, "height_m": height, "slope": slope,
                "arched": arched, "inflow_discharge_m3_s": em.discharge}
    return sim
