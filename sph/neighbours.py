"""Cell-linked-list neighbour search.

The domain box is cut into cubic cells of edge ``rc / reach`` (``reach = 2``
by default: a particle's candidates lie in the 5 x 5 x 5 cells around it, a
volume of 15.6 rc^3 instead of 27 rc^3 for cells of edge rc -- measured 1.5x
faster in 3D).
Every step the particles are sorted by cell (a stable counting sort, so the
order and therefore the floating-point sums are deterministic), and
``cell_start[c] : cell_start[c+1]`` is the index range of cell ``c``.
Cells are numbered ``c = cx + nx*(cy + ny*cz)``, so the cells
``cx-reach..cx+reach`` of one row are one contiguous index range: a
particle's candidates are found in (2 reach + 1)^2 ranges in 3D and
2 reach + 1 in 2D (``ny == 1``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numba
from numba import njit, prange


@dataclass
class Grid:
    lo: np.ndarray      # (3,) lower corner
    cell: float         # cell edge = rc / reach
    shape: tuple        # (nx, ny, nz)
    reach: int = 2      # cells searched on each side

    @classmethod
    def for_domain(cls, lo, hi, rc, dim, reach=2):
        lo = np.asarray(lo, dtype=np.float64).copy()
        hi = np.asarray(hi, dtype=np.float64).copy()
        if rc <= 0 or not np.isfinite(rc):
            raise ValueError(f"kernel support must be positive and finite, got {rc}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any((hi <= lo)[[0, 2] if dim == 2 else [0, 1, 2]]):
            raise ValueError(f"domain must be a non-empty finite box, got lo={lo}, hi={hi}")
        if reach not in (1, 2, 3):
            raise ValueError(f"reach must be 1, 2 or 3, got {reach}")
        cell = float(rc) / reach
        # floor + 1 so that a particle exactly on the upper face is inside
        n = np.maximum(1, np.floor((hi - lo) / cell).astype(np.int64) + 1)
        if dim == 2:
            n[1] = 1
            lo[1] = -0.5
        if n.prod() > 2 ** 31 - 2:
            raise ValueError("domain has too many cells for the kernel support; enlarge dx or shrink the domain")
        return cls(lo=lo, cell=cell, shape=(int(n[0]), int(n[1]), int(n[2])), reach=reach)

    @property
    def ncell(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]


@njit(cache=True, inline="always")
def cell_at(i, pos, lo, inv_cell, nx, ny, nz):
    """(cell index of particle ``i``, 1 if it is outside the grid -- then clamped into
    a border cell -- or not finite, else 0).  Shared with the CUDA backend."""
    cx = int(math.floor((pos[i, 0] - lo[0]) * inv_cell))
    cy = int(math.floor((pos[i, 1] - lo[1]) * inv_cell)) if ny > 1 else 0
    cz = int(math.floor((pos[i, 2] - lo[2]) * inv_cell))
    bad = 0
    if cx < 0:
        cx = 0
        bad = 1
    if cx >= nx:
        cx = nx - 1
        bad = 1
    if cy < 0:
        cy = 0
        bad = 1
    if cy >= ny:
        cy = ny - 1
        bad = 1
    if cz < 0:
        cz = 0
        bad = 1
    if cz >= nz:
        cz = nz - 1
        bad = 1
    if not (pos[i, 0] == pos[i, 0] and pos[i, 1] == pos[i, 1] and pos[i, 2] == pos[i, 2]):
        bad = 1
    return cx + nx * (cy + ny * cz), bad


@njit(cache=True, _nrt=False)
def cell_of(pos, lo, inv_cell, nx, ny, nz, out):
    """Cell index of every particle into ``out``; returns the number outside the grid
    (those are clamped into the border cells)."""
    outside = 0
    for i in range(pos.shape[0]):
        c, bad = cell_at(i, pos, lo, inv_cell, nx, ny, nz)
        outside += bad
        out[i] = c
    return outside


@njit(cache=True)
def counting_sort(cell, ncell, order, cell_start):
    """Stable counting sort of particles by cell: fills ``order`` (new -> old index)
    and ``cell_start`` (length ncell + 1)."""
    cell_start[:] = 0
    n = cell.shape[0]
    for i in range(n):
        cell_start[cell[i] + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1


class CellList:
    """Owns the sort buffers for one grid."""

    def __init__(self, grid: Grid):
        self.grid = grid
        self.cell_start = np.zeros(grid.ncell + 1, dtype=np.int64)
        self._cell = np.zeros(0, dtype=np.int64)
        self._order = np.zeros(0, dtype=np.int64)

    def sort(self, pos):
        """Returns ``(order, n_outside)``; apply ``order`` to all particle arrays."""
        n = pos.shape[0]
        if self._cell.shape[0] != n:
            self._cell = np.zeros(n, dtype=np.int64)
            self._order = np.zeros(n, dtype=np.int64)
        g = self.grid
        outside = cell_of(pos, g.lo, 1.0 / g.cell, g.shape[0], g.shape[1], g.shape[2], self._cell)
        counting_sort(self._cell, g.ncell, self._order, self.cell_start)
        return self._order, outside

    def args(self):
        g = self.grid
        return (self.cell_start, g.lo, 1.0 / g.cell, g.shape[0], g.shape[1], g.shape[2], g.reach)


@njit(cache=True, inline="always")
def cell_coords(x, y, z, lo, inv_cell, nx, ny, nz):
    cx = min(max(int(math.floor((x - lo[0]) * inv_cell)), 0), nx - 1)
    cy = min(max(int(math.floor((y - lo[1]) * inv_cell)), 0), ny - 1) if ny > 1 else 0
    cz = min(max(int(math.floor((z - lo[2]) * inv_cell)), 0), nz - 1)
    return cx, cy, cz


@njit(cache=True, parallel=True)
def count_neighbours(pos, rc, cell_start, lo, inv_cell, nx, ny, nz, reach):
    """Number of particles j != i with |x_i - x_j| < rc (pos must be cell-sorted)."""
    n = pos.shape[0]
    out = np.zeros(n, dtype=np.int64)
    rc2 = rc * rc
    for i in prange(n):
        cx, cy, cz = cell_coords(pos[i, 0], pos[i, 1], pos[i, 2], lo, inv_cell, nx, ny, nz)
        x0 = max(cx - reach, 0)
        x1 = min(cx + reach, nx - 1)
        cnt = 0
        for zz in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
            for yy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                base = nx * (yy + ny * zz)
                for j in range(cell_start[base + x0], cell_start[base + x1 + 1]):
                    if j == i:
                        continue
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    dz = pos[i, 2] - pos[j, 2]
                    if dx * dx + dy * dy + dz * dz < rc2:
                        cnt += 1
        out[i] = cnt
    return out


@njit(cache=True, parallel=True)
def _fill_neighbours(pos, rc, cell_start, lo, inv_cell, nx, ny, nz, reach, offsets, nbr):
    n = pos.shape[0]
    rc2 = rc * rc
    for i in prange(n):
        cx, cy, cz = cell_coords(pos[i, 0], pos[i, 1], pos[i, 2], lo, inv_cell, nx, ny, nz)
        x0 = max(cx - reach, 0)
        x1 = min(cx + reach, nx - 1)
        k = offsets[i]
        for zz in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
            for yy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
                base = nx * (yy + ny * zz)
                for j in range(cell_start[base + x0], cell_start[base + x1 + 1]):
                    if j == i:
                        continue
                    dx = pos[i, 0] - pos[j, 0]
                    dy = pos[i, 1] - pos[j, 1]
                    dz = pos[i, 2] - pos[j, 2]
                    if dx * dx + dy * dy + dz * dz < rc2:
                        nbr[k] = j
                        k += 1


def neighbour_lists(pos, rc, lo, hi, dim):
    """Neighbour lists of unsorted particles in their original indexing, CSR form
    ``(offsets, indices)`` with each particle's list sorted.  Used by tests,
    diagnostics and the free-surface/analysis tools, not inside the time loop."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    grid = Grid.for_domain(lo, hi, rc, dim)
    cl = CellList(grid)
    order, outside = cl.sort(pos)
    if outside:
        raise ValueError(f"{outside} particles lie outside the domain")
    order = order.copy()
    ps = pos[order]
    cnt = count_neighbours(ps, rc, *cl.args())
    offsets = np.zeros(len(ps) + 1, dtype=np.int64)
    np.cumsum(cnt, out=offsets[1:])
    nbr = np.zeros(offsets[-1], dtype=np.int64)
    _fill_neighbours(ps, rc, *cl.args(), offsets, nbr)
    # back to the caller's indexing
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    out_off = np.zeros_like(offsets)
    np.cumsum(cnt[inv], out=out_off[1:])
    out = np.empty_like(nbr)
    for i_orig in range(len(order)):
        s = inv[i_orig]
        lst = np.sort(order[nbr[offsets[s]:offsets[s + 1]]])
        out[out_off[i_orig]:out_off[i_orig + 1]] = lst
    return out_off, out


def brute_force_lists(pos, rc):
    """O(N^2) reference for ``neighbour_lists``."""
    pos = np.asarray(pos, dtype=np.float64)
    d2 = ((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    offs = [0]
    idx = []
    for i in range(len(pos)):
        js = np.nonzero(d2[i] < rc * rc)[0]
        idx.extend(js.tolist())
        offs.append(len(idx))
    return np.array(offs, dtype=np.int64), np.array(idx, dtype=np.int64)


# ---------------------------------------------------------------------------
# Verlet lists for the time loop
@njit(cache=True, inline="always")
def fill_pairs_at(i, pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach, k0, cap, nbr):
    """Writes the list of particle ``i`` into ``nbr`` from ``k0`` on, at most ``cap``
    entries, and returns its length (the entries past ``cap`` are counted, not
    written); shared with the CUDA backend."""
    fixed = kind[i] == 1
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    cx, cy, cz = cell_coords(xi, yi, zi, lo, inv_cell, nx, ny, nz)
    x0 = max(cx - reach, 0)
    x1 = min(cx + reach, nx - 1)
    c = 0
    for zz in range(max(cz - reach, 0), min(cz + reach + 1, nz)):
        for yy in range(max(cy - reach, 0), min(cy + reach + 1, ny)):
            base = nx * (yy + ny * zz)
            j0 = cell_start[base + x0]
            j1 = cell_start[base + x1 + 1]
            # A moving particle's candidates are tested without a branch on the
            # distance: within a cell the particles are in no order, so the branch is
            # unpredictable at the edge of the sphere (the walk: 1.45x, 3D dam break,
            # 74k particles).  Every candidate is written at the next free place,
            # which is taken only by a neighbour -- so only where the whole row fits
            # below ``cap`` (the slab's rows always do), else the branching form.
            # i itself lies in one row only (it is inside: r = 0); the others need no test of j != i
            own = j0 <= i < j1
            if cap == 0 and not fixed:
                for j in range(j0, j1):
                    dx = xi - pos[j, 0]
                    dy = yi - pos[j, 1]
                    dz = zi - pos[j, 2]
                    c += dx * dx + dy * dy + dz * dz < r2max
                c -= own
            elif fixed or own or c + (j1 - j0) > cap:
                for j in range(j0, j1):
                    if j == i or (fixed and kind[j] == 1):
                        continue
                    dx = xi - pos[j, 0]
                    dy = yi - pos[j, 1]
                    dz = zi - pos[j, 2]
                    if dx * dx + dy * dy + dz * dz < r2max:
                        if c < cap:
                            nbr[k0 + c] = j
                        c += 1
            else:
                for j in range(j0, j1):
                    dx = xi - pos[j, 0]
                    dy = yi - pos[j, 1]
                    dz = zi - pos[j, 2]
                    nbr[k0 + c] = j
                    c += dx * dx + dy * dy + dz * dz < r2max
    return c


@njit(cache=True, inline="always")
def count_pairs_at(i, pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach):
    """Number of list entries of particle ``i`` (``build_lists``): ``fill_pairs_at``
    with room for none (``cell_start`` stands in for the list it never writes);
    shared with the CUDA backend."""
    return fill_pairs_at(i, pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach, 0, 0, cell_start)


@njit(cache=True, parallel=True, _nrt=False)
def _count_pairs(pos, kind, radius, cell_start, lo, inv_cell, nx, ny, nz, reach, which, cnt):
    r2max = radius * radius
    for ii in prange(which.shape[0]):
        cnt[ii] = count_pairs_at(which[ii], pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach)


@njit(cache=True, parallel=True, _nrt=False)
def _fill_pairs(pos, kind, radius, cell_start, lo, inv_cell, nx, ny, nz, reach, which, off, nbr):
    """Lists of particles ``which[ii]`` into ``nbr[off[ii]:off[ii+1]]``."""
    r2max = radius * radius
    for ii in prange(which.shape[0]):
        fill_pairs_at(which[ii], pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach, off[ii],
                      off[ii + 1] - off[ii], nbr)


@njit(cache=True, parallel=True, _nrt=False)
def _count_walls(kind, mstart, mcnt, mnbr, bounds, cntc):
    """``cntc[c, w]``: in how many lists of chunk ``c``'s moving particles
    (``bounds[c]:bounds[c+1]``) wall particle ``w`` is.  Moving particle ``ii``'s list
    is ``mnbr[mstart[ii]:mstart[ii] + mcnt[ii]]``.  A row per chunk, so the chunks
    count in parallel without atomics."""
    for c in prange(bounds.shape[0] - 1):
        for w in range(cntc.shape[1]):
            cntc[c, w] = 0
        for ii in range(bounds[c], bounds[c + 1]):
            for k in range(mstart[ii], mstart[ii] + mcnt[ii]):
                j = mnbr[k]
                if kind[j] == 1:
                    cntc[c, j] += 1


@njit(cache=True, parallel=True, _nrt=False)
def _wall_starts(kind, off, cntc):
    """Turns ``cntc[c, w]`` into where chunk ``c``'s entries of wall ``w``'s list begin:
    after those of the chunks before it (whose moving particles come first)."""
    for w in prange(cntc.shape[1]):
        if kind[w] != 1:
            continue
        at = off[w]
        for c in range(cntc.shape[0]):
            n = cntc[c, w]
            cntc[c, w] = at
            at += n


@njit(cache=True, parallel=True, _nrt=False)
def _place_lists(kind, moving, mstart, mcnt, mnbr, bounds, off, fill, nbr):
    """Each moving particle's list to its place in ``nbr``, and each wall's list: the
    moving particles that have it in theirs, in ascending order (each chunk visits its
    moving particles in ascending order, from its start ``fill[c, w]`` of
    ``_wall_starts``) -- which is the order a walk of the wall's own cells gives."""
    for c in prange(bounds.shape[0] - 1):
        for ii in range(bounds[c], bounds[c + 1]):
            i = moving[ii]
            o = off[i] - mstart[ii]
            for k in range(mstart[ii], mstart[ii] + mcnt[ii]):
                j = mnbr[k]
                nbr[o + k] = j
                if kind[j] == 1:
                    nbr[fill[c, j]] = i
                    fill[c, j] += 1


#: most chunks of moving particles that place the walls' lists in parallel (``build_lists``):
#: each holds an int64 per particle (1.6 MB per chunk at 200k particles)
WALL_CHUNKS = 8
#: most entries of the one-walk slab of ``build_lists`` (int32: 512 MiB)
SLAB_MAX = 2 ** 27
#: the slab's size is taken from every SLAB_SAMPLE-th moving particle's list
SLAB_SAMPLE = 32


@njit(cache=True, parallel=True, _nrt=False)
def _fill_slab(pos, kind, radius, cell_start, lo, inv_cell, nx, ny, nz, reach, which, cap, slab, cnt):
    """One walk per particle: the list of ``which[ii]`` into ``slab[ii * cap:]``, at
    most ``cap`` entries; ``cnt[ii]`` = its true length (more than ``cap``: overflow)."""
    r2max = radius * radius
    for ii in prange(which.shape[0]):
        cnt[ii] = fill_pairs_at(which[ii], pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach,
                                ii * cap, cap, slab)


def build_lists(pos, kind, radius, cells: CellList):
    """Neighbour lists (CSR: ``off``, ``nbr``) within ``radius`` of particles sorted by
    ``cells`` at these very positions: every neighbour j != i for moving particles, only moving
    neighbours for fixed wall particles (kind 1), each list in ascending order.
    ``radius = rc + skin``: the lists stay valid until some particle has moved
    ``skin / 2``.

    Only the moving particles walk their cells.  A wall particle's list is read off
    theirs (the distance test is symmetric to the bit, and so is the cell reach),
    instead of walking its own cells: walls are most of the particles and most of
    them have no moving neighbour, and walking their cells was 3/4 of the build.
    With the one walk below, the build of the 3D dam break (61k particles, 45k of
    them walls, t = 0.25 s, 2 threads) went from 130 to 42 ms.  The walls' lists are
    then counted and placed in parallel, one chunk of moving particles per thread,
    straight from the slab, and the walk tests its candidates without a branch:
    74k particles, 58k of them walls, 33.8 -> 21 ms.
    The lists are the same, entry for entry, as a walk from every particle
    (``count_pairs_at``/``fill_pairs_at``, which the CUDA backend runs per particle)."""
    n = pos.shape[0]
    moving = np.nonzero(kind != 1)[0]
    nm = moving.shape[0]
    mcnt = np.empty(nm, dtype=np.int64)
    # One walk into a slab of `cap` entries per particle, sized from an exact count of
    # every SLAB_SAMPLE-th moving particle, instead of a counting walk and a filling walk (which
    # cost the same: 23 and 24 ms of the 61k scene's build).  If some list is longer
    # than `cap`, or the slab would pass SLAB_MAX entries, the two walks.
    sample = moving[::SLAB_SAMPLE]
    scnt = np.empty(sample.shape[0], dtype=np.int64)
    _count_pairs(pos, kind, radius, *cells.args(), sample, scnt)
    cap = int(1.25 * scnt.max()) + 16 if sample.shape[0] else 1
    slab_ok = nm * cap <= SLAB_MAX
    if slab_ok:
        slab = np.empty(max(nm * cap, 1), dtype=np.int32)
        _fill_slab(pos, kind, radius, *cells.args(), moving, cap, slab, mcnt)
        slab_ok = nm == 0 or mcnt.max() <= cap
    else:
        _count_pairs(pos, kind, radius, *cells.args(), moving, mcnt)
    if slab_ok:
        # the lists stay where the walk put them: no compaction
        mstart = np.arange(nm, dtype=np.int64) * cap
        mnbr = slab
    else:
        moff = np.zeros(nm + 1, dtype=np.int64)
        np.cumsum(mcnt, out=moff[1:])
        mstart = moff[:-1]
        mnbr = np.empty(max(int(moff[-1]), 1), dtype=np.int32)
        _fill_pairs(pos, kind, radius, *cells.args(), moving, moff, mnbr)
    # the moving particles in contiguous chunks, one per thread (at most WALL_CHUNKS: each
    # holds a count for every particle), of about equal entries; any number of chunks
    # gives the same lists
    chunks = max(1, min(numba.get_num_threads(), WALL_CHUNKS, nm))
    ends = np.cumsum(mcnt)
    bounds = np.zeros(chunks + 1, dtype=np.int64)
    if nm:
        bounds[1:] = np.searchsorted(ends, np.arange(1, chunks + 1) * (ends[-1] / chunks), side="left") + 1
        bounds = np.minimum(bounds, nm)
        bounds[-1] = nm
    cntc = np.empty((chunks, n), dtype=np.int64)
    _count_walls(kind, mstart, mcnt, mnbr, bounds, cntc)
    cnt = cntc.sum(axis=0, dtype=np.int64)
    cnt[moving] = mcnt
    off = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(cnt, out=off[1:])
    nbr = np.empty(off[-1], dtype=np.int32)
    _wall_starts(kind, off, cntc)
    _place_lists(kind, moving, mstart, mcnt, mnbr, bounds, off, cntc, nbr)
    return off, nbr


@njit(cache=True, inline="always")
def displacement2_at(i, pos, ref, kind):
    """Squared distance particle ``i`` has moved since ``ref`` (0 for fixed walls)."""
    if kind[i] == 1:
        return 0.0
    return (pos[i, 0] - ref[i, 0]) ** 2 + (pos[i, 1] - ref[i, 1]) ** 2 + (pos[i, 2] - ref[i, 2]) ** 2


@njit(cache=True, _nrt=False)
def max_displacement(pos, ref, kind):
    """Largest distance a moving particle has travelled since ``ref``."""
    m = 0.0
    for i in range(pos.shape[0]):
        d = displacement2_at(i, pos, ref, kind)
        if d > m:
            m = d
    return math.sqrt(m)
