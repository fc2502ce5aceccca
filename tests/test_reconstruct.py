"""Surface reconstruction (sph.reconstruct): meshes of shapes with a known area and volume.

Lattices of spacing dx = 5 cm, colour-function support 2 dx, finest cells dx/2.
Tolerances, from what the method can do at this resolution:

* volume: the 0.5 level of the colour function sits on a flat face exactly; edges
  and corners are rounded over about one dx, so a box of 20 dx loses < 1 % of its
  volume (measured 0.8 %); a sphere of radius 10 dx keeps it to 0.2 % -- on top of the
  0.8 % by which its lattice itself misses 4/3 pi R^3.  Bound: 2 %.
* area: the rounded edges take a strip of about 2/3 dx per edge off the box (4.2 % of
  a 20 dx cube's area, 3.4 % of the 30 x 24 x 20 dx box here); marching cubes' facets
  overstate a curved surface's area (3 % on the sphere).  Bound: 5 %.
"""
import math

import numpy as np
import pytest

pytest.importorskip("skimage")

from sph import geometry as geo
from sph.reconstruct import (ColourField, build_octree, reconstruct, uniform_mesh, weld)
from sph.surface import free_surface

DX = 0.05


def _mesh(pts, method="octree"):
    mask, _ = free_surface(pts, DX ** 3, 3, 3 * DX)
    return reconstruct(pts, DX ** 3, mask, DX, method=method)


@pytest.fixture(scope="module")
def box():
    side = np.array([1.5, 1.2, 1.0])
    pts = geo.fluid_block((0, 0, 0), side, DX, 3)
    return side, pts, _mesh(pts)


@pytest.fixture(scope="module")
def sphere():
    r = 0.5
    pts = geo.lattice((-r,) * 3, (r,) * 3, DX, 3)
    pts = pts[np.linalg.norm(pts, axis=1) < r]
    return r, pts, _mesh(pts)


def test_box_area_and_volume(box):
    side, _, mesh = box
    area = 2 * (side[0] * side[1] + side[1] * side[2] + side[0] * side[2])
    assert mesh.boundary_edges() == 0                 # closed: the blocks' meshes weld into one
    assert mesh.enclosed_volume() == pytest.approx(side.prod(), rel=0.02)
    assert mesh.area() == pytest.approx(area, rel=0.05)


def test_box_faces_lie_on_the_box(box):
    """Away from the edges the mesh lies on the true faces (half a spacing past the last
    particle row): within a tenth of dx."""
    side, _, mesh = box
    v = mesh.vertices
    inner = np.all((v > 3 * DX) & (v < side - 3 * DX), axis=1)
    top = inner & (v[:, 2] > 0.5 * side[2])   # only the x-y faces' inner part is both inner and high
    d = np.min(np.abs(np.concatenate([v, side - v], axis=1)), axis=1)
    face = np.abs(v[:, 2] - side[2]) < 0.5 * DX
    flat = face & np.all((v[:, :2] > 3 * DX) & (v[:, :2] < side[:2] - 3 * DX), axis=1)
    assert flat.sum() > 100
    assert np.abs(v[flat, 2] - side[2]).max() < 0.1 * DX
    assert not top.any() or d[top].min() >= 0.0


def test_sphere_area_volume_and_radius(sphere):
    r, _, mesh = sphere
    assert mesh.boundary_edges() == 0
    assert mesh.enclosed_volume() == pytest.approx(4 / 3 * math.pi * r ** 3, rel=0.02)
    assert mesh.area() == pytest.approx(4 * math.pi * r ** 2, rel=0.05)
    radius = np.linalg.norm(mesh.vertices, axis=1)
    assert np.abs(radius - r).mean() < 0.15 * DX      # measured 0.10 dx
    assert np.abs(radius - r).max() < 0.4 * DX        # measured 0.26 dx


def test_normals_point_to_the_air(sphere):
    _, _, mesh = sphere
    v = mesh.vertices[mesh.faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    assert (np.einsum("ij,ij->i", n, v.mean(axis=1)) > 0).mean() > 0.999


def test_octree_mesh_equals_the_uniform_grid_mesh(sphere):
    """The octree samples the same field at the same points near the surface: the same
    triangles as a uniform grid of its finest cells, from fewer field evaluations on a
    domain that is large against the band (here a drop in a 4 m box)."""
    r, pts, mesh = sphere
    f = ColourField(pts, DX ** 3, 2 * DX)
    mask, _ = free_surface(pts, DX ** 3, 3, 3 * DX)
    from sph.reconstruct import octree_mesh
    lo, hi = np.full(3, -2.0), np.full(3, 2.0)
    oct_ = octree_mesh(f, pts[mask], lo, hi, 0.5 * DX)
    uni = uniform_mesh(f, lo, hi, 0.5 * DX)
    assert oct_.n_triangles == uni.n_triangles
    assert oct_.area() == pytest.approx(uni.area(), rel=1e-6)    # vertex positions differ in rounding only
    assert oct_.stats["field_evaluations"] < 0.2 * uni.stats["field_evaluations"]


def test_octree_refines_only_near_the_surface():
    pts = np.array([[0.2, 0.2, 0.2]])
    tree = build_octree(pts, np.zeros(3), np.full(3, 3.2), h=0.05, band=0.1, block=8)
    # the root cube 3.2 m is 8 blocks of 0.4 m: depth 3, one block near a lone point
    # well inside its block (0.1 m band), and 7 coarse leaves at each level above it
    assert tree.depth == 3
    assert tree.node_counts() == [1, 1, 1, 1]
    assert [len(x) for x in tree.leaves] == [0, 7, 7, 7]


def test_weld_merges_shared_vertices():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [3, 5, 4]])
    vv, ff = weld(v, f, 1.0)
    assert len(vv) == 4 and ff.max() == 3


def test_no_particles_is_an_error():
    with pytest.raises(ValueError, match="no fluid particles"):
        ColourField(np.zeros((0, 3)), 1.0, 0.1)
