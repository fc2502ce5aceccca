"""Cell-linked-list neighbour search equals brute force."""
import numpy as np
import pytest

from sph import neighbours as nb
from sph.neighbours import CellList, Grid, brute_force_lists, neighbour_lists


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbour_lists_equal_brute_force(dim, seed):
    rng = np.random.default_rng(seed)
    n = 400 if dim == 3 else 300
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.7 if dim == 3 else 0.0, 0.5])
    pts = lo + rng.random((n, 3)) * (hi - lo)
    # clustered points too: many per cell, and exact duplicates
    pts[:40] = pts[0] + 1e-3 * rng.random((40, 3))
    pts[40] = pts[41]
    if dim == 2:
        pts[:, 1] = 0.0
    rc = 0.13
    off, idx = neighbour_lists(pts, rc, lo, hi, dim)
    boff, bidx = brute_force_lists(pts, rc)
    assert np.array_equal(off, boff)
    assert np.array_equal(idx, bidx)


def test_points_on_domain_faces_are_found():
    # particles exactly on the upper domain face belong to the last cell, not outside
    pts = np.array([[1.0, 0.0, 1.0], [0.95, 0.0, 1.0], [0.0, 0.0, 0.0]])
    off, idx = neighbour_lists(pts, 0.1, (0, 0, 0), (1, 0, 1), 2)
    assert list(idx[off[0]:off[1]]) == [1]


def test_sort_is_stable_and_reports_outside():
    grid = Grid.for_domain((0, 0, 0), (1, 1, 1), 0.25, 3)
    cl = CellList(grid)
    pts = np.array([[0.1, 0.1, 0.1], [0.9, 0.9, 0.9], [0.1, 0.1, 0.1], [2.0, 0.5, 0.5]])
    order, outside = cl.sort(pts)
    assert outside == 1
    assert list(order[:2]) == [0, 2]   # equal cells keep their order (deterministic sums)


def _verlet_reference(pos, kind, radius):
    """What ``build_lists`` promises, by brute force: moving particles list every
    j != i within ``radius``, wall particles (kind 1) only moving j; ascending j."""
    d2 = ((pos[:, None, :] - pos[None, :, :]) ** 2).sum(axis=2)
    near = d2 < radius * radius
    np.fill_diagonal(near, False)
    near[np.ix_(kind == 1, kind == 1)] = False
    lists = [np.nonzero(row)[0] for row in near]
    off = np.concatenate(([0], np.cumsum([len(x) for x in lists])))
    return off, np.concatenate(lists).astype(np.int32)


def _clustered_scene(dim, seed):
    """Random fluid and buffer particles over a random wall set, with one dense cluster
    that the slab's sampled size does not see."""
    rng = np.random.default_rng(seed)
    n = 700
    lo, hi = np.zeros(3), np.array([1.0, 0.7 if dim == 3 else 0.0, 0.5])
    pos = lo + rng.random((n, 3)) * (hi - lo)
    pos[1:150] = pos[0] + 0.02 * rng.random((149, 3))      # a cluster far denser than the rest
    if dim == 2:
        pos[:, 1] = 0.0
    kind = rng.choice(np.array([0, 1, 2], dtype=np.int8), n, p=[0.5, 0.4, 0.1])
    radius = 0.1
    cells = CellList(Grid.for_domain(lo, hi, radius, dim))
    order, _ = cells.sort(pos)
    return np.ascontiguousarray(pos[order]), np.ascontiguousarray(kind[order]), radius, cells


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("path", ["slab", "two walks", "slab overflow"])
def test_verlet_lists_equal_brute_force_with_walls_read_off_the_moving_lists(dim, path, monkeypatch):
    # walls' lists are the transpose of the moving particles' lists; the moving lists
    # come from one walk into a slab, or from a counting and a filling walk when the
    # slab would be too big (SLAB_MAX) or when a list is longer than the slab's size,
    # which is taken from a sample of the lists (here only the first moving particle's,
    # far from the dense cluster: the fallback must not lose an entry)
    if path == "two walks":
        monkeypatch.setattr(nb, "SLAB_MAX", 0)
    if path == "slab overflow":
        monkeypatch.setattr(nb, "SLAB_SAMPLE", 10 ** 9)
    pos, kind, radius, cells = _clustered_scene(dim, seed=dim)
    off, nbr = nb.build_lists(pos, kind, radius, cells)
    roff, rnbr = _verlet_reference(pos, kind, radius)
    assert np.array_equal(off, roff)
    assert np.array_equal(nbr, rnbr)
    if path == "slab overflow":
        length = np.diff(roff)[kind != 1]
        assert length.max() > 1.25 * length[0] + 16      # the sampled size was too small
