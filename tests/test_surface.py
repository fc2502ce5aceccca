"""Free-surface detection (sph.surface): eq. 12-13 on shapes whose surface is known.

Lattices of spacing dx, Wendland C2 with rc = 3 dx (the detection default). The
expected eigenvalues follow from the geometry of the cut support: a full support gives
L = I (lambda 1, to the 0.3 % lattice error of docs/sph.md), a flat face removes about
half of it in one direction (lambda ~ 0.5), an edge or a corner more.
"""
import numpy as np
import pytest

from sph import geometry as geo
from sph.particles import BOUNDARY, FLUID
from sph.surface import (SURFACE_THRESHOLD, free_surface, renormalisation_lambda_min,
                         smallest_eigenvalue_sym3)

DX = 0.1
RC = 3 * DX
N = 10          # particles along each side of the block


@pytest.fixture(scope="module")
def block():
    pts = geo.fluid_block((0, 0, 0), (N * DX,) * 3, DX, 3)
    idx = np.round(pts / DX - 0.5).astype(int)
    on_outer = (idx == 0) | (idx == N - 1)            # per axis: in an outermost layer
    depth = np.minimum(idx, N - 1 - idx).min(axis=1)   # layers below the nearest face
    mask, lam = free_surface(pts, DX ** 3, 3, RC)
    return pts, on_outer.sum(axis=1), depth, mask, lam


def test_closed_form_eigenvalue_matches_numpy():
    rng = np.random.default_rng(1)
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        a = a + a.T
        exact = np.linalg.eigvalsh(a)[0]
        got = smallest_eigenvalue_sym3(a[0, 0], a[0, 1], a[0, 2], a[1, 1], a[1, 2], a[2, 2])
        assert got == pytest.approx(exact, abs=1e-10)


def test_block_interior_faces_edges_corners(block):
    pts, outer_axes, depth, mask, lam = block
    interior = depth >= 3                  # a full support (rc = 3 dx) inside the block
    face = (depth == 0) & (outer_axes == 1)
    edge = (depth == 0) & (outer_axes == 2)
    corner = outer_axes == 3
    assert np.allclose(lam[interior], 1.0, atol=0.005)          # lattice moment error 0.06 %
    # a flat face: half the support in the normal direction (0.48-0.50 on the lattice)
    assert np.all((lam[face] > 0.45) & (lam[face] < 0.52))
    # an edge loses the support in two directions, a corner in three: lower still
    assert lam[edge].max() < lam[face].min()
    assert lam[corner].max() < lam[edge].min()
    assert lam[corner].max() < 0.25


def test_block_classification_is_exactly_the_outer_layer(block):
    _, _, depth, mask, lam = block
    # the second layer (1.5 dx below the face) keeps lambda ~ 0.83 > 0.75: not surface
    assert mask[depth == 0].all()
    assert not mask[depth >= 1].any()
    assert lam[depth == 1].min() > SURFACE_THRESHOLD


def test_droplet_surface_is_its_outer_shell():
    r = 0.6
    pts = geo.lattice((-r, -r, -r), (r, r, r), DX, 3)
    pts = pts[np.linalg.norm(pts, axis=1) < r]
    mask, lam = free_surface(pts, DX ** 3, 3, RC)
    dist = r - np.linalg.norm(pts, axis=1)         # depth below the sphere
    # everything deeper than one support is interior; the outermost shell (within
    # 0.75 dx of the sphere, so its lattice points have a neighbour site outside) is surface
    assert not mask[dist > RC].any()
    assert np.allclose(lam[dist > RC], 1.0, atol=0.005)
    assert mask[dist < 0.5 * DX].all()
    # the detected set is a shell: nothing flagged deeper than 2 dx
    assert dist[mask].max() < 2 * DX


def test_walls_complete_the_support_of_water_on_a_floor():
    """A pool in a tank: the free top is surface, the rows against the floor and walls
    are not (the wall particles fill their support)."""
    h, w = 0.5, 1.0
    nl = 3
    fluid = geo.fluid_block((0, 0, 0), (w, w, h), DX, 3)
    walls = geo.tank_walls((0, 0, 0), (w, w, h + 0.3), DX, nl, 3)
    pos = np.vstack([fluid, walls])
    kind = np.r_[np.full(len(fluid), FLUID), np.full(len(walls), BOUNDARY)].astype(np.int8)
    mask, lam = free_surface(pos, DX ** 3, 3, RC, kind=kind)
    top = fluid[:, 2] > h - DX
    assert mask[: len(fluid)][top].all()
    assert not mask[: len(fluid)][fluid[:, 2] < h - 2 * DX].any()
    assert not mask[len(fluid):].any()
    assert np.isnan(lam[len(fluid):]).all()


def test_an_isolated_particle_and_a_pair_are_surface():
    lam = renormalisation_lambda_min(np.array([[0.0, 0, 0], [5.0, 0, 0], [5.0 + DX, 0, 0]]), DX ** 3, 3, RC)
    assert lam[0] == 0.0
    assert np.all(lam[1:] < 0.1)     # a pair has support along one line only


def test_2d_block_faces_and_interior():
    n = 12
    pts = geo.fluid_block((0, 0, 0), (n * DX, 0, n * DX), DX, 2)
    idx = np.round(pts[:, [0, 2]] / DX - 0.5).astype(int)
    depth = np.minimum(idx, n - 1 - idx).min(axis=1)
    mask, lam = free_surface(pts, DX ** 2, 2, RC)
    assert np.allclose(lam[depth >= 3], 1.0, atol=0.005)        # 2D lattice moment 0.997
    assert mask[depth == 0].all() and not mask[depth >= 1].any()


def test_bad_threshold_is_refused():
    with pytest.raises(ValueError, match="threshold"):
        free_surface(np.zeros((1, 3)), 1.0, 3, RC, threshold=1.5)
