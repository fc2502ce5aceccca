"""Geometry: particle sampling and roadway shapes."""
import math

import numpy as np
import pytest

from sph import geometry as geo
from sph import schemes
from sph.io import Snapshots, read_npz, write_vtu


def test_tank_walls_fill_the_kernel_support():
    # a fluid particle touching the wall must see ceil(rc/dx) wall layers, the
    # wall surface half a spacing outside the last fluid row
    s = schemes.stable()
    dx = 0.01
    nl = geo.n_layers(s, dx)
    assert nl == math.ceil(s.rc_over_dx)
    fluid = geo.fluid_block((0, 0, 0), (0.1, 0, 0.1), dx, 2)
    walls = geo.tank_walls(np.zeros(3), np.array([0.1, 0, 0.12]), dx, nl, 2)
    assert fluid[:, 0].min() == pytest.approx(0.5 * dx) and fluid[:, 2].min() == pytest.approx(0.5 * dx)
    floor_rows = np.unique(np.round(walls[walls[:, 2] < 0, 2] / dx, 6))
    assert len(floor_rows) == nl and walls[:, 2].min() == pytest.approx(-(nl - 0.5) * dx)
    # no wall particle inside the tank, none closer than dx to a fluid particle
    d = np.sqrt(((fluid[:, None, :] - walls[None, :, :]) ** 2).sum(-1))
    assert d.min() == pytest.approx(dx)


def test_roadway_section_rectangular_and_arched():
    r = geo.Roadway((0, 0, 0), (4, 0, -0.08), width=1.0, height=1.0)
    a = geo.Roadway((0, 0, 0), (4, 0, -0.08), width=1.0, height=1.0, arched=True)
    p = np.array([[2.0, 0.0, 0.5 - 0.04], [2.0, 0.6, 0.5], [2.0, 0.0, 1.3 - 0.04], [5.0, 0.0, 0.5]])
    dr, da = r(p), a(p)
    assert dr[0] < 0 and dr[1] > 0 and dr[2] > 0 and dr[3] > 0
    # the arch reaches height + width/2 = 1.5 m above the floor: 1.3 m is inside it
    assert da[0] < 0 and da[2] < 0 and da[1] > 0
    # floor slope: 2 cm below the centre-line floor at x = 2 (floor there at z = -0.04) is outside
    assert r(np.array([[2.0, 0.0, -0.06]]))[0] > 0 and r(np.array([[2.0, 0.0, -0.02]]))[0] < 0


def test_t_junction_branch_is_open_into_the_main_roadway():
    from sph.cases.roadway import _shape
    shape, outlets = _shape("t_junction", 4.0, 1.0, 1.0, 0.0, False)
    # a point in the branch and the junction centre are inside; the two outlets are listed
    assert shape(np.array([[2.0, 1.5, 0.5], [2.0, 0.0, 0.5]])).max() < 0
    assert len(outlets) == 2


def test_aligned_roadway_floor_follows_the_slope():
    r = geo.Roadway((0, 0, 0), (2, 0, -0.2), width=0.5, height=0.5)
    fluid, wall = geo.roadway_aligned(r, 0.05, 3, fill_height=0.2)
    s, a, b = r.local(wall)
    # every wall particle lies outside the section by less than the wall thickness
    assert (r(wall) > 0).all() and (r(wall) < 3 * 0.05).all()
    # the first floor row is half a spacing below the (sloped) floor plane
    under = (b < 0) & (np.abs(a) < 0.2) & (s > 0.1) & (s < 1.9)
    assert np.isclose(b[under].max(), -0.025)
    assert (r(fluid) < 0).all()


def test_snapshots_round_trip(tmp_path):
    import meshio
    from sph.cases import hydrostatic as hs
    sim = hs.setup(schemes.stable(), dim=2, dx=0.05, depth=0.2)
    for fmt in ("vtu", "npz"):
        snap = Snapshots(str(tmp_path / fmt), 0.1, fmt)
        snap(sim)
        path = snap.files[0][1]
        if fmt == "npz":
            d = read_npz(path)
            assert d["pos"].dtype == np.float32 and len(d["ids"]) == sim.particles.n
        else:
            m = meshio.read(path)
            assert m.points.shape == (sim.particles.n, 3) and "pressure" in m.point_data
    with pytest.raises(ValueError):
        Snapshots(str(tmp_path), 0.1, "xdmf")


def test_sloped_roadway_walls_are_a_plane_not_a_staircase():
    # A 1 % floor sampled on the world lattice steps a whole spacing where it crosses a
    # lattice level: water 1-2 particles deep meets a step as high as itself. Sampled
    # on the roadway's own lattice, every floor particle lies (k + 1/2) dx below the
    # floor plane, the same everywhere along it.
    dx, nl = 0.25, 3
    r = geo.Roadway((0, 0, 0), (30, 0, -0.3), 3.6, 3.0)
    wall = geo.sample_walls(r, (-1, -3, -2), (31, 3, 4), dx, nl, 3)
    s, a, b = r.local(wall)
    floor = (np.abs(a) < 1.5) & (s > 0.5) & (s < 29.5) & (b < 0)
    # 1e-9: rounding of the local coordinates only
    assert np.allclose(np.sort(np.unique(np.round(b[floor], 9))), [-2.5 * dx, -1.5 * dx, -0.5 * dx])
    assert ((r(wall) > 0) & (r(wall) < nl * dx)).all()


def _largest_hole(shape, wall, lo, hi, dx, nl, clips, rng, n=200000):
    """Upper bound (in spacings, to 0.05) on the distance from a point of the wall
    shell (more than 1 m from an open end) to its nearest wall particle."""
    p = rng.uniform(lo, hi, size=(n, 3))
    d = shape(p)
    p = p[(d > 0.5 * dx) & (d < (nl - 0.5) * dx)]
    for p0, nrm in clips:
        p = p[(p - np.asarray(p0)) @ np.asarray(nrm) < -1.0]
    for r in np.arange(0.5, 2.01, 0.05):
        if geo.far_from(p, wall, r * dx).sum() == 0:
            return r
    return np.inf


def test_walls_where_roadways_meet_have_no_hole_and_no_duplicate():
    # Each roadway's lattice is its own; where they meet they overlap by a band. A cubic
    # lattice's farthest point is sqrt(3)/2 = 0.866 spacings from a particle. In the tee
    # the bound is 0.9: it fails the slot 1.6 spacings wide that the collinear stem and
    # branch had when the second lattice dropped every point within 0.9 spacings of the
    # first (66 of its shell points lay farther than 0.9 from a particle; water leaked
    # under the floor there). The pieces get 0.95: the Y junction's branch starts
    # half a width behind the node, and its corner pokes a pocket into the main
    # roadway's wall (0.90-0.95 there, as with the world lattice). No two particles may
    # sit closer than SEAM spacings (a duplicate would double the wall's mass there).
    from sph.cases.roadway import _shape
    dx, nl = 0.25, 3
    rng = np.random.default_rng(1)
    # the hybrid study's tee as a patch lays it out: three stubs starting half a width
    # behind the node, falling 0.5 % away from it
    tee = geo.Union(geo.Roadway((1.8, 0, -0.009), (-8.45, 0, 0.042), 3.6, 3.0),
                    geo.Roadway((-1.8, 0, 0.009), (8.45, 0, -0.042), 3.6, 3.0),
                    geo.Roadway((0, -1.8, 0.009), (0, 8.45, -0.042), 3.6, 3.0))
    cases = [("tee", tee, [((8.45, 0, -0.042), (1, 0, 0)), ((0, 8.45, -0.042), (0, 1, 0))],
              (-9.0, -3.0, -1.0), (9.0, 9.0, 2.0), 0.9)]
    for piece in ("t_junction", "y_junction", "dip", "obstacle"):
        shape, outlets = _shape(piece, 8.0, 2.0, 2.0, 0.05, False)
        cases.append((piece, shape, outlets, (-1, -12, -3.0), (14, 8, 4.0), 0.95))
    for name, shape, clips, lo, hi, bound in cases:
        lo, hi = np.array(lo, float), np.array(hi, float)
        wall = geo.sample_walls(shape, lo, hi, dx, nl, 3, clips=clips)
        assert _largest_hole(shape, wall, lo, hi, dx, nl, clips, rng) <= bound + 1e-9, name
        for k in range(0, len(wall), 499):
            others = np.delete(wall, k, axis=0)
            assert geo.far_from(wall[k:k + 1], others, (geo.SEAM - 1e-6) * dx).all(), name


def test_shapes_without_roadways_keep_the_world_lattice():
    box = geo.Box((0, 0, 0), (1, 1, 1))
    wall = geo.sample_walls(box, (0, 0, 0), (1, 1, 1), 0.1, 3, 3)
    pad = 3 * 0.1
    pts = geo.lattice(np.zeros(3) - pad, np.ones(3) + pad, 0.1, 3)
    d = box(pts)
    assert np.array_equal(wall, pts[(d > 0) & (d < pad)])
