"""Rough walls (``Simulation(wall_manning_n=n)``, ``sph.walls``, "Wall friction"): the
fluid above a flat wall receives the rough-wall log law's shear stress, along the wall
only, however high above the wall its first row rides, and the artificial viscosity no
longer acts with wall particles."""
import math

import numpy as np
import pytest

from sph import geometry as geo
from sph import schemes, walls
from sph.particles import BOUNDARY, FLUID
from sph.simulation import Domain, Simulation

RHO0 = 1000.0
G = 9.81


def slab_on_floor(dim, rows, vel, n, dx=0.1, cols=12, lift=0.0):
    """A slab ``rows`` deep and ``cols`` long (and wide in 3D) moving at ``vel`` over a
    floor lattice that reaches a kernel support beyond it on every side; ``lift``
    (spacings) raises the fluid above the start lattice's half spacing."""
    s = schemes.stable()
    nl = geo.n_layers(s, dx)
    lx = cols * dx
    ly = cols * dx if dim == 3 else 0.0
    fluid = geo.fluid_block((0, 0, 0), (lx, ly, rows * dx), dx, dim)
    reach = nl * dx
    t = np.arange(-reach + 0.5 * dx, lx + reach, dx)
    ty = np.arange(-reach + 0.5 * dx, ly + reach, dx) if dim == 3 else np.array([0.0])
    tz = -(np.arange(nl) + 0.5) * dx
    X, Y, Z = np.meshgrid(t, ty, tz, indexing="ij")
    floor = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    u_max = 20.0       # c0 = 200 m/s: the slab's hydrostatic compression stays below 1.3e-4
    parts = geo.build_particles(fluid, floor, s, dx, dim, RHO0, s.c0_factor * u_max, G, surface_z=rows * dx,
                                fluid_vel=tuple(vel), wall_shape=geo.HalfSpace((0, 0, 0), (0, 0, 1)))
    parts.pos[parts.kind == FLUID, 2] += lift * dx
    lo = np.array([-2 * reach, -2 * reach if dim == 3 else 0.0, -2 * reach])
    hi = np.array([lx + 2 * reach, ly + 2 * reach if dim == 3 else 0.0, rows * dx + 2 * reach])
    sim = Simulation(parts, s, Domain(lo, hi), dim, dx, u_max=u_max, wall_manning_n=n)
    sim.evaluate()
    return sim


def tangential_force_per_area(sim, dim, cols, dx=0.1, margin=0):
    """Force per unit floor area on the fluid's columns at least ``margin`` columns from
    the slab's edges (the edges see fewer fluid neighbours: a stream's edge, a film to
    the friction law)."""
    pa = sim.particles
    fl = pa.kind == FLUID
    keep = fl.copy()
    for ax in ([0, 1] if dim == 3 else [0]):
        keep &= (pa.pos[:, ax] > margin * dx) & (pa.pos[:, ax] < (cols - margin) * dx)
    f = (pa.m[keep, None] * (pa.acc[keep] - sim.gravity)).sum(axis=0)
    return f / (((cols - 2 * margin) * dx) ** (dim - 1))


#: columns from a slab's edge beyond which a particle's fluid neighbours are those of an
#: unbounded slab (rc = 3 dx)
INTERIOR = 3


@pytest.mark.parametrize("dim", [2, 3])
def test_a_deep_slab_receives_the_log_law_stress_along_the_wall(dim):
    u, w = 1.5, 0.4                 # w: towards the surface; the stress acts on u only
    n, cols, dx = 0.03, 12, 0.1
    vel = (u, 0.0, w)
    sim = slab_on_floor(dim, 5, vel, n, dx, cols)
    fa = tangential_force_per_area(sim, dim, cols, dx, INTERIOR)
    tau = RHO0 * walls.skin_friction(n, 0.5 * dx) * u * u
    # the first row takes it all (the second, 1.5 dx up, is beyond FRICTION_REACH); the
    # particles' masses follow the hydrostatic density (up to 1.3e-4 above rho0) and the
    # covered wall is interpolated in a table (3e-4): 1e-3 covers both
    assert fa[0] == pytest.approx(-tau, rel=1e-3)
    # pressure forces of a symmetric slab on a flat floor cancel along x; no artificial
    # viscosity acts with the walls, so nothing but the stress remains
    assert abs(fa[1]) < 1e-9 * tau


def test_a_film_one_row_deep_receives_mannings_stress_at_its_depth():
    n, cols, dx = 0.03, 12, 0.1
    film = tangential_force_per_area(slab_on_floor(3, 1, (1.0, 0.0, 0.0), n, dx, cols), 3, cols, dx, INTERIOR)
    # a particle one row deep is the whole column: Manning's depth-mean stress at y = dx
    # (C_f 0.0190 at dx 0.1 m, above the log law's 0.0170 at dx/2); 2e-3: the hydrostatic
    # masses and the table, as above
    tau = RHO0 * walls.manning_friction(n, dx, G)
    assert tau > RHO0 * walls.skin_friction(n, 0.5 * dx)
    assert film[0] == pytest.approx(-tau, rel=2e-3)


@pytest.mark.parametrize("lift", [-0.4, -0.2, 0.2, 0.4])
def test_a_film_takes_the_same_stress_however_high_above_the_floor_it_rides(lift):
    # flowing water does not keep the start lattice's half spacing: a film half a particle
    # deep sank to 0.1-0.4 dx in a roadway, a stream 1.2 particles deep rode at 0.5-0.9 dx
    # (sph.walls); the kernel sum over the floor changes 1.5-fold over that range, the
    # stress must not.  2e-3: the table's interpolation and the hydrostatic masses
    n, cols, dx = 0.03, 12, 0.1
    ref = tangential_force_per_area(slab_on_floor(3, 1, (1.0, 0.0, 0.0), n, dx, cols), 3, cols, dx, INTERIOR)
    up = tangential_force_per_area(slab_on_floor(3, 1, (1.0, 0.0, 0.0), n, dx, cols, lift), 3, cols, dx, INTERIOR)
    assert up[0] == pytest.approx(ref[0], rel=2e-3)


def test_the_second_row_of_a_deep_stream_takes_none_of_the_stress():
    # a row a whole spacing above the film's (1.5 dx up) is beyond FRICTION_REACH
    n, cols, dx = 0.03, 12, 0.1
    sim = slab_on_floor(3, 2, (1.0, 0.0, 0.0), n, dx, cols)
    pa = sim.particles
    fl = pa.kind == FLUID
    top = fl & (pa.pos[:, 2] > dx)
    inner = np.all((pa.pos[:, :2] > INTERIOR * dx) & (pa.pos[:, :2] < (cols - INTERIOR) * dx), axis=1)
    # no friction, no pressure gradient along x in the slab's interior: only rounding
    assert np.all(np.abs(pa.acc[top & inner, 0]) < 1e-9)


def cover(law, table, point, walls_pts, faces, kid, rc):
    """(floor, side) wall a fluid particle at ``point`` covers (``sph.walls.wall_cover``)."""
    from sph import kernels as kn
    sk = kn.sigma(kid, rc, 3)
    cf = cs = 0.0
    for q, nrm, dep in zip(walls_pts, *faces):
        d = np.asarray(point) - q
        r = float(np.linalg.norm(d))
        if r < rc:
            a, b = walls.wall_cover(law, table, kid, r, rc, sk, d[0], d[1], d[2], nrm[0], nrm[1], nrm[2], dep, 0.0,
                                    0.0, -G, 1.0 / G)
            cf += a
            cs += b
    return cf, cs


def test_a_particle_covers_one_patch_of_each_wall_it_touches():
    # a box void x > 0, z > 0 (a side wall at x < 0 and a floor at z < 0), walls three
    # layers thick on the unit lattice; feet from the void's signed distance
    from sph.simulation import wall_friction
    s = schemes.stable()
    dx = 1.0
    _, _, law = wall_friction(0.03, s, dx, 3)
    table = walls.friction_table(s.kernel, s.rc_over_dx, 3, dx)
    t = np.arange(-4, 11) + 0.5
    X, Y, Z = np.meshgrid(t, t - 7.0, t, indexing="ij")
    pts = np.c_[X.ravel(), Y.ravel(), Z.ravel()]
    void = geo.Box((0.0, -50.0, 0.0), (50.0, 50.0, 50.0))
    d = void(pts)
    pts = pts[(d > 0) & (d < 3.0)]
    feet = geo.wall_feet(void, pts, dx)
    rc = s.rc_over_dx * dx
    # over the floor, far from the side wall: one patch of floor at any height up to
    # FRICTION_FULL and any offset along the lattice (3e-3: the table, and the kernel sum's
    # 0.2 % change with the offset)
    for h in (0.1, 0.5, 0.9):
        for off in (0.0, 0.3, 0.5):
            f, sd = cover(law, table, (5.5 + off, off, h), pts, feet, s.kernel, rc)
            assert f == pytest.approx(1.0, abs=3e-3) and abs(sd) < 1e-12
    assert cover(law, table, (5.5, 0.0, 1.5), pts, feet, s.kernel, rc) == (0.0, 0.0)
    # in the corner: one patch of floor and one of side wall (0.933 each at (0.5, 0.5) dx;
    # 0.1: the edge's own wall particles, whose feet end on the edge, read the particle
    # 0.71 dx from a face between the two walls, and cover a little less)
    f, sd = cover(law, table, (0.5, 0.0, 0.5), pts, feet, s.kernel, rc)
    assert f == pytest.approx(1.0, abs=0.1) and sd == pytest.approx(1.0, abs=0.1)
    # beside the side wall, well above the floor: one patch of side wall only
    f, sd = cover(law, table, (0.5, 0.0, 2.5), pts, feet, s.kernel, rc)
    assert abs(f) < 1e-12 and sd == pytest.approx(1.0, abs=3e-3)


def test_rough_walls_without_faces_are_refused():
    from sph.particles import Particles
    sim = slab_on_floor(3, 1, (1.0, 0.0, 0.0), 0.03)
    pa = sim.particles
    bare = Particles(pa.pos.copy(), pa.vel.copy(), pa.rho.copy(), pa.m.copy(), pa.kind.copy())
    with pytest.raises(ValueError, match="face"):
        Simulation(bare, sim.scheme, sim.domain, 3, 0.1, u_max=sim.u_max, wall_manning_n=0.03)
    with pytest.raises(ValueError, match="face"):      # nor handed to a running simulation
        sim.particles = bare


def test_a_sparse_film_takes_the_stress_of_all_the_floor_it_covers():
    n, cols, dx = 0.03, 12, 0.1
    sim = slab_on_floor(3, 1, (1.0, 0.0, 0.0), n, dx, cols)
    pa = sim.particles
    # every other particle of the row, a chequerboard: half the floor's particles, a film
    # dx/2 deep by volume, with the same floor under it
    fl = np.nonzero(pa.kind == FLUID)[0]
    ij = np.rint(pa.pos[fl, :2] / dx - 0.5).astype(int)
    gone = fl[(ij.sum(axis=1) % 2) == 1]
    keep = np.setdiff1d(np.arange(pa.n), gone)
    half = slab_from(sim, keep, n, dx)
    fa = tangential_force_per_area(half, 3, cols, dx, INTERIOR)
    # the law reads the film's depth from its fluid neighbours within rc against a full
    # row's (sph.walls.film_weight); a chequerboard, having lost the nearest neighbours,
    # reads 0.448 of a row, not its 0.5 by volume
    k = np.arange(-4, 5)
    I, J = np.meshgrid(k, k)
    r2 = (I * I + J * J)[((I + J) % 2 == 0) & ((I != 0) | (J != 0))].ravel()
    row, _ = walls.film_sums(3.0, 3)
    y = float(np.sum(1.0 - r2[r2 < 9] / 9.0)) / row
    assert y == pytest.approx(0.448, abs=1e-3)
    # each particle then takes Manning's stress at that depth over the floor a film of that
    # depth would give it, dx^2 / y: all the floor's stress, as the film reads it, not the
    # covered half's share.  2e-3: the hydrostatic masses and the table, as above
    tau = RHO0 * walls.manning_friction(n, y * dx, G) * (0.5 / y)
    assert fa[0] == pytest.approx(-tau, rel=2e-3)


def slab_from(sim, keep, n, dx):
    """A new simulation of the particles ``keep`` of ``sim``, evaluated."""
    from sph.particles import Particles
    pa = sim.particles
    sub = Particles(pa.pos[keep].copy(), pa.vel[keep].copy(), pa.rho[keep].copy(), pa.m[keep].copy(),
                    pa.kind[keep].copy(), p=pa.p[keep].copy(), wall_normal=pa.wall_normal[keep].copy(),
                    wall_depth=pa.wall_depth[keep].copy())
    out = Simulation(sub, sim.scheme, sim.domain, sim.dim, dx, u_max=sim.u_max, wall_manning_n=n)
    out.evaluate()
    return out


def test_the_friction_acts_against_the_tangential_direction_of_motion():
    n, cols, dx = 0.03, 12, 0.1
    vel = np.array([0.6, -0.8, 0.0])            # |u| = 1, diagonal along the floor
    fa = tangential_force_per_area(slab_on_floor(3, 4, vel, n, dx, cols), 3, cols, dx, INTERIOR)
    tau = RHO0 * walls.skin_friction(n, 0.5 * dx)
    assert fa[:2] == pytest.approx(-tau * vel[:2], rel=1e-3)


def test_without_roughness_the_wall_viscosity_acts_and_with_n_zero_nothing_does():
    cols, dx = 12, 0.1
    vel = (1.0, 0.0, -0.2)                      # approaching the floor: artificial viscosity acts
    none = tangential_force_per_area(slab_on_floor(2, 4, vel, None, dx, cols), 2, cols, dx)
    zero = tangential_force_per_area(slab_on_floor(2, 4, vel, 0.0, dx, cols), 2, cols, dx)
    tau = RHO0 * walls.skin_friction(0.03, 0.5 * dx)
    assert none[0] < -1e-3 * tau                # wall viscosity drags along x
    assert abs(zero[0]) < 1e-9 * tau            # frictionless wall: no drag at all


def test_log_law_and_strickler_roughness():
    # Strickler: n = k_s^(1/6) / 21.1; rock's n = 0.03 is k_s = 6.4 cm
    assert walls.strickler_roughness(0.03) == pytest.approx(0.0643, rel=1e-3)
    # C_f = (kappa / ln(30 y / k_s))^2; at y = 0.125 m: ln(58.3) = 4.07
    assert walls.skin_friction(0.03, 0.125) == pytest.approx((0.41 / math.log(30 * 0.125 / 0.0643)) ** 2,
                                                             rel=1e-3)
    # inside the roughness the log law is cut off at ln = 2
    assert walls.skin_friction(0.08, 0.05) == pytest.approx((0.41 / 2.0) ** 2)
    assert walls.skin_friction(0.0, 0.1) == 0.0


@pytest.mark.parametrize("bad", [-0.01, float("nan"), 1.5, "0.03", True, float("inf")])
def test_a_roughness_outside_any_wall_is_refused(bad):
    with pytest.raises(ValueError, match="wall_manning_n"):
        slab_on_floor(2, 2, (1.0, 0.0, 0.0), bad)


def test_wall_particles_stay_put_and_get_no_friction():
    sim = slab_on_floor(2, 3, (1.0, 0.0, 0.0), 0.03)
    pa = sim.particles
    assert np.all(pa.acc[pa.kind == BOUNDARY] == 0.0)


def test_a_vanishing_roughness_is_a_smooth_wall_not_a_crash():
    # k_s = (21.1 n)^6 underflows to 0 below n ~ 5e-56: the law is evaluated in log space
    assert 0.0 < walls.skin_friction(1e-60, 0.1) < walls.skin_friction(1e-3, 0.1)
    assert walls.skin_friction(5e-324, 0.1) > 0.0


def test_numpy_numbers_are_accepted_as_roughness():
    sim = slab_on_floor(2, 2, (1.0, 0.0, 0.0), np.float32(0.03))
    assert sim.wall_manning_n == pytest.approx(0.03)


@pytest.mark.parametrize("name", ["stable", "paper"])
def test_the_depth_is_read_in_the_particles_own_volumes(name):
    # continuity masses give a particle dx^d of volume, summation masses 1 / sum_lattice W
    # (0.81 dx^3 for the paper's spiky kernel in 3D): a full row must read one row deep in
    # either, or a summation scheme's deep water would read as a film
    from sph.simulation import wall_friction
    s = schemes.get(name)
    dx = 0.1
    parts = geo.build_particles(geo.fluid_block((0, 0, 0), (1, 1, 1), dx, 3), np.zeros((0, 3)), s, dx, 3,
                                RHO0, 20.0, G)
    vol = float(parts.m[0] / parts.rho[0])
    _, _, law = wall_friction(0.03, s, dx, 3)
    row, _ = walls.film_sums(s.rc_over_dx, 3)
    assert law[2] == pytest.approx(row * vol, rel=1e-12)


def test_rough_walls_need_a_support_wider_than_a_spacing():
    from sph.simulation import wall_friction
    with pytest.raises(ValueError, match="rc_over_dx > 1"):
        wall_friction(0.03, schemes.stable().with_(rc_over_dx=1.0), 0.1, 3)
