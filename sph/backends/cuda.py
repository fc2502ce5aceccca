"""CUDA backend (numba-cuda): the CPU backend's loops, one GPU thread per particle.

The physics is not written again here.  Every loop body of the CPU backend is
its own ``@njit`` function of one particle (``sph.backends.cpu.forces_at``,
``sph.neighbours.count_pairs_at``, ...), and so are the kernels, EOS and wall
weights they call (``sph.kernels``, ``sph.equations``).  numba-cuda compiles a
CPU dispatcher called from a kernel as a device function of the same Python
source, so each kernel below is a thread index plus one call.  What is
CUDA-specific is the data movement: the cell sort, scans, stream compaction and
reductions.

Precision: float64 throughout, like the CPU backend.  An H100/H200 runs fp64
at half its fp32 rate, and the step is bound by gathering neighbour data
rather than by arithmetic (docs/benchmarks.md, "SPH on the GPU"), so fp64
costs about the 2x in bytes, not more -- and it keeps the CUDA results
equal to the CPU's to rounding: with the same sort and the same lists, the
backends add the same terms, and differ only in their order (the CPU's force
and density-rate passes take each pair once and add the partner's share from
its chunk rows, ``cpu.HalfPairs``), where the compilers fuse multiply-adds and
where the CPU's fast-math reassociates.

Data stay on the device (``DeviceState``); ``download`` copies them back when
``Simulation.particles`` is read (output times).  Per step three small copies
come back: max |v| and |a| (time step), the first bad particle (stability
check) and the largest displacement (list rebuild); a list rebuild adds a few
array lengths.  Open boundaries select the crossing particles on the device
(one count per boundary and step comes back); only those particles' mass,
velocity and position come to the host, and removal and insertion happen on
the device.

Determinism: the cell sort counts with atomics, scatters with atomics and then
sorts each cell's particles by their old index -- which is exactly the CPU's
stable counting sort.  Every loop gathers into its own particle (one thread per
particle; the CPU's pairwise form would need atomics here, whose order varies); the
reductions are max/min (order-free).  Runs are bitwise reproducible on a given
GPU and build.

Under numba-cuda's simulator (``NUMBA_ENABLE_CUDASIM=1``, for CI without a
GPU) the kernels run as Python threads, and the shared bodies are called as
the compiled CPU functions on the simulator's arrays (the simulator cannot
pass its arrays to a compiled function itself); ``tests/test_sph_cuda_ptx.py``
compiles every kernel to real PTX.
"""
from __future__ import annotations

import math
import weakref

import numpy as np
from numba import cuda
from numba.cuda.core import config as _cuda_config

from sph import neighbours as nb
from sph.backends import cpu
from sph.particles import FIELDS, Particles

NAME = "cuda"
#: the particle state lives in device memory; ``Simulation.particles`` is a copy
RESIDENT = True

SIMULATOR = bool(_cuda_config.ENABLE_CUDASIM)


def _lock_simulator_shared_arrays():
    """numba-cuda's simulator (0.30) runs each GPU thread as a Python thread and makes a
    block's shared array on the first ``cuda.shared.array`` call at a source line, by an
    unlocked look-up-then-create. Two threads that both miss make two arrays, each then
    writes its own, and the scans here read a neighbour's slot from an uninitialised one:
    the occasional garbage index (~7.5e18) the simulator test failed with. The same method,
    under a lock (the caller is found the same way, two frames up)."""
    import sys
    import threading
    import traceback

    from numba.cuda import types
    from numba.cuda.np import numpy_support
    from numba.cuda.simulator import kernelapi

    lock = threading.Lock()

    def array(self, shape, dtype, alignment=None):
        if alignment is not None:
            raise RuntimeError("Array alignment is not supported in cudasim")
        if isinstance(dtype, types.Type):
            dtype = numpy_support.as_dtype(dtype)
        if shape == 0:
            count = self._dynshared_size // dtype.itemsize
            return np.frombuffer(self._dynshared.data, dtype=dtype, count=count)
        caller = traceback.extract_stack(sys._getframe())[-2][0:2]
        with lock:
            res = self._allocations.get(caller)
            if res is None:
                res = self._allocations[caller] = np.empty(shape, dtype)
        return res

    kernelapi.FakeCUDAShared.array = array


if SIMULATOR:
    _lock_simulator_shared_arrays()
#: threads per block: 128 keeps the register-heavy pair kernels at full
#: occupancy; the simulator runs each thread as a Python thread, so it gets
#: small blocks (which also makes the scans recurse on test-sized arrays)
TPB = 32 if SIMULATOR else 128
SCAN_TPB = 32 if SIMULATOR else 256


def _unwrap(a):
    """The numpy array behind a simulator array (scalars pass through)."""
    item = getattr(a, "_item", None)
    return item._ary if item is not None else getattr(a, "_ary", a)


def _device(f):
    """A shared ``@njit`` body as device code: the dispatcher itself on a GPU
    (numba-cuda compiles its source for the device); under the simulator a
    wrapper that calls the compiled CPU function on the simulator's arrays."""
    if not SIMULATOR:
        return f

    def call(*args):
        return f(*[_unwrap(a) for a in args])

    call.__name__ = f.__name__
    return call


summation_density_at = _device(cpu.summation_density_at)
eos_at = _device(cpu.eos_at)
wall_pressure_at = _device(cpu.wall_pressure_at)
forces_at = _device(cpu.forces_at)
density_rate_at = _device(cpu.density_rate_at)
speeds_at = _device(cpu.speeds_at)
is_bad_at = _device(cpu.is_bad_at)
kick_at = _device(cpu.kick_at)
kick_density_at = _device(cpu.kick_density_at)
drift_at = _device(cpu.drift_at)
cell_at = _device(nb.cell_at)
count_pairs_at = _device(nb.count_pairs_at)
fill_pairs_at = _device(nb.fill_pairs_at)
displacement2_at = _device(nb.displacement2_at)


def _blocks(n, tpb=TPB):
    return (n + tpb - 1) // tpb


def _run(kernel, blocks, tpb, *args):
    kernel[blocks, tpb](*args)


def _launch(kernel, n, *args):
    """``kernel`` over ``n`` threads (nothing to do, and no launch, for n = 0)."""
    if n > 0:
        _run(kernel, _blocks(n), TPB, *args)


# ---------------------------------------------------------------------------
# kernels: one particle per thread, over an index array ``active`` or all particles
@cuda.jit
def summation_density_k(pos, m, kind, rho, p, kid, rc, rc2, sk, rho0, c0, eos_id, p_floor, active, nbr_off, nbr):
    ii = cuda.grid(1)
    if ii < active.shape[0]:
        summation_density_at(active[ii], pos, m, kind, rho, p, kid, rc, rc2, sk, rho0, c0, eos_id, p_floor,
                             nbr_off, nbr)


@cuda.jit
def eos_k(rho, kind, p, eos_id, rho0, c0, p_floor):
    i = cuda.grid(1)
    if i < rho.shape[0]:
        eos_at(i, rho, kind, p, eos_id, rho0, c0, p_floor)


@cuda.jit
def wall_pressure_k(pos, rho, p, kind, bx, by, bz, mode, kid, rc, rc2, sk, eos_id, rho0, c0, active, nbr_off, nbr):
    ii = cuda.grid(1)
    if ii < active.shape[0]:
        wall_pressure_at(active[ii], pos, rho, p, kind, bx, by, bz, mode, kid, rc, rc2, sk, eos_id, rho0, c0,
                         nbr_off, nbr)


@cuda.jit
def forces_k(pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, lap, avc, pg, laminar, mu, alpha,
             wall_av, wall_law, table, normal, depth, active, nbr_off, nbr):
    ii = cuda.grid(1)
    if ii < active.shape[0]:
        forces_at(active[ii], pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, lap, avc, pg,
                  laminar, mu, alpha, wall_av, wall_law, table, normal, depth, nbr_off, nbr)


@cuda.jit
def density_rate_k(pos, vel, rho, inv_rho, m, kind, drho, kid, rc, dim, delta, dc, hyd, active, nbr_off, nbr):
    ii = cuda.grid(1)
    if ii < active.shape[0]:
        density_rate_at(active[ii], pos, vel, rho, inv_rho, m, kind, drho, kid, rc, dim, delta, dc, hyd, nbr_off,
                        nbr)


@cuda.jit
def extrema_k(vel, acc, kind, out):
    """out[0] = max |v|, out[1] = max |a| over fluid (out zeroed before)."""
    i = cuda.grid(1)
    if i < vel.shape[0] and kind[i] == 0:   # FLUID
        v, a = speeds_at(i, vel, acc)
        cuda.atomic.max(out, 0, v)
        cuda.atomic.max(out, 1, a)


@cuda.jit
def first_bad_k(pos, vel, rho, acc, kind, vlim, rho0, check_rho, out):
    """out[0] = smallest bad index (out[0] = n before: none)."""
    i = cuda.grid(1)
    if i < pos.shape[0] and is_bad_at(i, pos, vel, rho, acc, kind, vlim, rho0, check_rho):
        cuda.atomic.min(out, 0, i)


@cuda.jit
def kick_k(vel, acc, kind, half_dt):
    i = cuda.grid(1)
    if i < vel.shape[0]:
        kick_at(i, vel, acc, kind, half_dt)


@cuda.jit
def kick_density_k(rho, drho, kind, half_dt):
    i = cuda.grid(1)
    if i < rho.shape[0]:
        kick_density_at(i, rho, drho, kind, half_dt)


@cuda.jit
def drift_k(pos, vel, kind, dt):
    i = cuda.grid(1)
    if i < pos.shape[0]:
        drift_at(i, pos, vel, kind, dt)


@cuda.jit
def max_displacement2_k(pos, ref, kind, out):
    i = cuda.grid(1)
    if i < pos.shape[0]:
        cuda.atomic.max(out, 0, displacement2_at(i, pos, ref, kind))


@cuda.jit
def slab_flags_k(pos, kind, which, px, py, pz, nx, ny, nz, s_lo, s_hi, ax, ay, az, half_width, strict, flags):
    """flags[i + 1] = 1 for the particles ``cpu.select_in_slab`` selects, flags[0] = 0."""
    i = cuda.grid(1)
    if i < pos.shape[0]:
        f = 0
        if kind[i] == which:
            dx = pos[i, 0] - px
            dy = pos[i, 1] - py
            dz = pos[i, 2] - pz
            s = dx * nx + dy * ny + dz * nz
            if (s > s_lo if strict else s >= s_lo) and s < s_hi and abs(dx * ax + dy * ay + dz * az) <= half_width:
                f = 1
        flags[i + 1] = f
        if i == 0:
            flags[0] = 0


@cuda.jit
def convert_k(kind, vel, idx, new_kind, vx, vy, vz):
    k = cuda.grid(1)
    if k < idx.shape[0]:
        i = idx[k]
        kind[i] = new_kind
        vel[i, 0] = vx
        vel[i, 1] = vy
        vel[i, 2] = vz


@cuda.jit
def unflag_k(flags, idx):
    """flags[i + 1] = 0 for i in idx (flags[0] = 0 for the scan)."""
    k = cuda.grid(1)
    if k < idx.shape[0]:
        flags[idx[k] + 1] = 0
        if k == 0:
            flags[0] = 0


@cuda.jit
def reciprocal_k(a, out):
    i = cuda.grid(1)
    if i < a.shape[0]:
        out[i] = 1.0 / a[i]


# -- cell sort ---------------------------------------------------------------
@cuda.jit
def cell_k(pos, lo, inv_cell, nx, ny, nz, cell, counts, outside):
    """Cell of each particle; counts[c + 1] += 1 (so that an inclusive scan gives
    ``cell_start``); outside[0] += particles outside the grid."""
    i = cuda.grid(1)
    if i < pos.shape[0]:
        c, bad = cell_at(i, pos, lo, inv_cell, nx, ny, nz)
        cell[i] = c
        cuda.atomic.add(counts, c + 1, 1)
        if bad:
            cuda.atomic.add(outside, 0, 1)


@cuda.jit
def scatter_k(cell, fill, order):
    """order[slot] = i with a slot of its cell's range (in no particular order yet)."""
    i = cuda.grid(1)
    if i < cell.shape[0]:
        order[cuda.atomic.add(fill, cell[i], 1)] = i


@cuda.jit
def sort_cells_k(cell_start, order):
    """Insertion sort of each cell's old indices: the stable counting sort's order.
    Cells hold a few particles (about 5 in 3D for cells of (rc + skin)/2)."""
    c = cuda.grid(1)
    if c < cell_start.shape[0] - 1:
        a = cell_start[c]
        for k in range(a + 1, cell_start[c + 1]):
            v = order[k]
            q = k - 1
            while q >= a and order[q] > v:
                order[q + 1] = order[q]
                q -= 1
            order[q + 1] = v


@cuda.jit
def gather_k(src, order, dst):
    i = cuda.grid(1)
    if i < dst.shape[0]:
        dst[i] = src[order[i]]


@cuda.jit
def gather3_k(src, order, dst):
    i = cuda.grid(1)
    if i < dst.shape[0]:
        j = order[i]
        dst[i, 0] = src[j, 0]
        dst[i, 1] = src[j, 1]
        dst[i, 2] = src[j, 2]


# -- neighbour lists -----------------------------------------------------------
@cuda.jit
def count_pairs_k(pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach, cnt):
    """cnt[i + 1] = list length of i, cnt[0] = 0 (an inclusive scan gives the offsets)."""
    i = cuda.grid(1)
    if i < pos.shape[0]:
        cnt[i + 1] = count_pairs_at(i, pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach)
        if i == 0:
            cnt[0] = 0


@cuda.jit
def fill_pairs_k(pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach, off, nbr):
    i = cuda.grid(1)
    if i < pos.shape[0]:
        fill_pairs_at(i, pos, kind, r2max, cell_start, lo, inv_cell, nx, ny, nz, reach, off[i], off[i + 1] - off[i],
                      nbr)


@cuda.jit
def active_flags_k(kind, off, fluid, moving, walls):
    """Membership flags at [i + 1] (cf. ``cpu.active_sets``), [0] = 0."""
    i = cuda.grid(1)
    if i < kind.shape[0]:
        k = kind[i]
        fluid[i + 1] = 1 if k == 0 else 0                                  # FLUID
        moving[i + 1] = 1 if k != 1 else 0                                 # not BOUNDARY
        walls[i + 1] = 1 if k != 0 and off[i + 1] > off[i] else 0
        if i == 0:
            fluid[0] = 0
            moving[0] = 0
            walls[0] = 0


@cuda.jit
def compact_k(rank, out):
    """out[rank[i]] = i where i is a member (rank = inclusive scan of flags at [i + 1])."""
    i = cuda.grid(1)
    if i < rank.shape[0] - 1 and rank[i + 1] > rank[i]:
        out[rank[i]] = i


# -- scans and fills -----------------------------------------------------------
@cuda.jit
def scan_block_k(x, out, sums):
    """Inclusive scan of each block of SCAN_TPB values (Hillis-Steele in shared
    memory); the block's total into sums[block]."""
    sh = cuda.shared.array(SCAN_TPB, dtype=np.int64)
    t = cuda.threadIdx.x
    i = cuda.blockIdx.x * SCAN_TPB + t
    sh[t] = x[i] if i < x.shape[0] else 0
    cuda.syncthreads()
    d = 1
    while d < SCAN_TPB:
        v = sh[t - d] if t >= d else 0
        cuda.syncthreads()
        sh[t] += v
        cuda.syncthreads()
        d *= 2
    if i < x.shape[0]:
        out[i] = sh[t]
    if t == SCAN_TPB - 1:
        sums[cuda.blockIdx.x] = sh[t]


@cuda.jit
def add_block_offsets_k(out, sums):
    i = cuda.grid(1)
    b = i // SCAN_TPB
    if i < out.shape[0] and b > 0:
        out[i] += sums[b - 1]


@cuda.jit
def fill_k(a, value):
    i = cuda.grid(1)
    if i < a.shape[0]:
        a[i] = value


def inclusive_scan(x, out):
    """out = cumulative sum of the int64 device array x (out may be x)."""
    n = x.shape[0]
    if n == 0:
        return out
    nblk = _blocks(n, SCAN_TPB)
    sums = cuda.device_array(nblk, dtype=np.int64)
    _run(scan_block_k, nblk, SCAN_TPB, x, out, sums)
    if nblk > 1:
        inclusive_scan(sums, sums)
        _run(add_block_offsets_k, nblk, SCAN_TPB, out, sums)
    return out


def _zeros(n, dtype):
    a = cuda.device_array(n, dtype=dtype)
    _launch(fill_k, n, a, 0)
    return a


_scratch: dict = {}


def _buffer(key, shape, dtype):
    """A device array kept for reuse by the per-step functions: allocating (and
    freeing, which numba-cuda batches and then synchronises on) every step would
    stall the stream.  Kernels run in stream order, so a buffer can be reused by
    the next call as soon as the previous call's kernels are queued."""
    b = _scratch.get(key)
    if b is None or b.shape != shape or b.dtype != np.dtype(dtype):
        b = _scratch[key] = cuda.device_array(shape, dtype=dtype)
    return b


def _filled(key, n, dtype, value):
    b = _buffer(key, (n,), dtype)
    _launch(fill_k, n, b, value)
    return b


def _last(a) -> int:
    """a[-1] on the host (a device-to-host copy of one value)."""
    return int(a[a.shape[0] - 1:].copy_to_host()[0])


def _compact(rank):
    """The members' indices, ascending; no launch when there are none (the usual
    case for an open boundary's selection)."""
    out = cuda.device_array(_last(rank), dtype=np.int64)
    if out.shape[0]:
        _launch(compact_k, rank.shape[0] - 1, rank, out)
    return out


# ---------------------------------------------------------------------------
# state
class DeviceState:
    """The particle arrays of ``sph.particles.FIELDS`` in device memory."""

    def __init__(self, particles):
        for name in FIELDS:
            setattr(self, name, cuda.to_device(np.ascontiguousarray(getattr(particles, name))))
        self.next_id = particles.next_id

    @property
    def n(self) -> int:
        return self.rho.shape[0]

    def permute(self, order) -> None:
        """Every array re-ordered by the device index array ``order`` (new -> old); with
        fewer indices than particles, the others are dropped."""
        for name in FIELDS:
            setattr(self, name, _gather(getattr(self, name), order))

    def append(self, pos, vel, rho, m, kind) -> None:
        """``Particles.append`` on the device."""
        add = Particles.new_rows(self, pos, vel, rho, m, kind)
        n, k = self.n, len(pos)
        for name in FIELDS:
            old = getattr(self, name)
            new = cuda.device_array((n + k,) + old.shape[1:], dtype=old.dtype)
            if n:
                new[:n].copy_to_device(old)
            new[n:].copy_to_device(np.ascontiguousarray(add[name], dtype=old.dtype))
            setattr(self, name, new)


def _gather(src, order):
    dst = cuda.device_array((order.shape[0],) + src.shape[1:], dtype=src.dtype)
    _launch(gather3_k if src.ndim == 2 else gather_k, order.shape[0], src, order, dst)
    return dst


def upload(particles):
    return DeviceState(particles)


def download(state, particles) -> None:
    """Copy every particle array back into the host ``particles`` (in the device's order)."""
    for name in FIELDS:
        setattr(particles, name, getattr(state, name).copy_to_host())
    particles.next_id = state.next_id


class _DeviceGrid:
    """A ``CellList``'s grid in device memory: its lower corner and ``cell_start``."""

    def __init__(self, cells):
        g = cells.grid
        self.lo = cuda.to_device(np.asarray(g.lo, dtype=np.float64))
        self.cell_start = cuda.device_array(g.ncell + 1, dtype=np.int64)
        self.args = (1.0 / g.cell, g.shape[0], g.shape[1], g.shape[2])
        self.ncell = g.ncell
        self.reach = g.reach


_grids: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _grid(cells) -> _DeviceGrid:
    if cells not in _grids:
        _grids[cells] = _DeviceGrid(cells)
    return _grids[cells]


def sort_by_cell(state, cells, on_outside):
    """``cpu.sort_by_cell`` on the device: the same stable order."""
    dg = _grid(cells)
    n = state.n
    cell = cuda.device_array(n, dtype=np.int64)
    counts = _zeros(dg.ncell + 1, np.int64)
    outside = _zeros(1, np.int64)
    _launch(cell_k, n, state.pos, dg.lo, *dg.args, cell, counts, outside)
    if _last(outside):
        on_outside()
    inclusive_scan(counts, dg.cell_start)
    fill = cuda.device_array(dg.ncell, dtype=np.int64)
    fill.copy_to_device(dg.cell_start[:dg.ncell])
    order = cuda.device_array(n, dtype=np.int64)
    _launch(scatter_k, n, cell, fill, order)
    _launch(sort_cells_k, dg.ncell, dg.cell_start, order)
    state.permute(order)


def build_lists(pos, kind, radius, cells):
    """``sph.neighbours.build_lists`` on the device (same CSR lists, same order)."""
    dg = _grid(cells)
    n = pos.shape[0]
    r2max = radius * radius
    off = cuda.device_array(n + 1, dtype=np.int64)
    if n == 0:
        _launch(fill_k, 1, off, 0)
    _launch(count_pairs_k, n, pos, kind, r2max, dg.cell_start, dg.lo, *dg.args, dg.reach, off)
    inclusive_scan(off, off)
    nbr = cuda.device_array(max(_last(off), 1), dtype=np.int32)
    _launch(fill_pairs_k, n, pos, kind, r2max, dg.cell_start, dg.lo, *dg.args, dg.reach, off, nbr)
    return off, nbr


def active_sets(kind, off):
    """``cpu.active_sets`` on the device: (fluid, moving, walls with moving neighbours)."""
    n = kind.shape[0]
    flags = [cuda.device_array(n + 1, dtype=np.int64) for _ in range(3)]
    if n == 0:
        return tuple(cuda.device_array(0, dtype=np.int64) for _ in range(3))
    _launch(active_flags_k, n, kind, off, *flags)
    return tuple(_compact(inclusive_scan(f, f)) for f in flags)


def max_displacement(pos, ref, kind) -> float:
    out = _filled("max_displacement", 1, np.float64, 0)
    _launch(max_displacement2_k, pos.shape[0], pos, ref, kind, out)
    return math.sqrt(out.copy_to_host()[0])


def constant_array(a):
    """A float array the kernels read and never write, in device memory."""
    return cuda.to_device(np.ascontiguousarray(a, dtype=np.float64))


def copy(a):
    b = cuda.device_array_like(a)
    b.copy_to_device(a)
    return b


# -- open boundaries -------------------------------------------------------------
def select_in_slab(pos, kind, which, point, normal, s_lo, s_hi, axis, half_width, strict=False):
    """``cpu.select_in_slab`` on the device: a device index array (ascending)."""
    n = pos.shape[0]
    if n == 0:
        return cuda.device_array(0, dtype=np.int64)
    flags = cuda.device_array(n + 1, dtype=np.int64)
    _launch(slab_flags_k, n, pos, kind, which, point[0], point[1], point[2], normal[0], normal[1], normal[2],
            s_lo, s_hi, axis[0], axis[1], axis[2], half_width, strict, flags)
    return _compact(inclusive_scan(flags, flags))


def take(a, idx):
    """``a[idx]`` as a host array."""
    return _gather(a, idx).copy_to_host()


def convert(state, idx, kind, vel):
    _launch(convert_k, idx.shape[0], state.kind, state.vel, idx, kind, vel[0], vel[1], vel[2])


def remove(state, idx):
    n = state.n
    flags = cuda.device_array(n + 1, dtype=np.int64)
    _launch(fill_k, n + 1, flags, 1)
    _launch(unflag_k, idx.shape[0], flags, idx)
    state.permute(_compact(inclusive_scan(flags, flags)))


def reciprocal(a):
    """1/a, in a buffer that the next call overwrites."""
    out = _buffer("reciprocal", a.shape, a.dtype)
    _launch(reciprocal_k, a.shape[0], a, out)
    return out


# ---------------------------------------------------------------------------
# the loops, with the CPU backend's signatures
def summation_density(pos, m, kind, rho, p, kid, rc, dim, rho0, c0, eos_id, p_floor, active, nbr_off, nbr):
    rc2, _, _, _, sk = cpu.pair_constants(kid, rc, dim)
    _launch(summation_density_k, active.shape[0], pos, m, kind, rho, p, kid, rc, rc2, sk, rho0, c0, eos_id,
            p_floor, active, nbr_off, nbr)


def eos_update(rho, kind, p, eos_id, rho0, c0, p_floor):
    _launch(eos_k, rho.shape[0], rho, kind, p, eos_id, rho0, c0, p_floor)


def wall_pressure(pos, rho, p, kind, wall_acc, gx, gy, gz, mode, kid, rc, dim, eos_id, rho0, c0,
                  active, nbr_off, nbr):
    """``wall_acc`` is a host array (3,)."""
    rc2, _, _, _, sk = cpu.pair_constants(kid, rc, dim)
    _launch(wall_pressure_k, active.shape[0], pos, rho, p, kind, gx - wall_acc[0], gy - wall_acc[1],
            gz - wall_acc[2], mode, kid, rc, rc2, sk, eos_id, rho0, c0, active, nbr_off, nbr)


def forces(pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, pg, laminar, mu, alpha, c0,
           wall_av, wall_law, table, normal, depth, active, pairs):
    """``cpu.forces`` in gather form: ``pairs`` are the Verlet lists (``force_pairs``)."""
    nbr_off, nbr = pairs
    _, _, _, _, _, lap, avc = cpu.forces_constants(kid, rc, dim, alpha, c0)
    _launch(forces_k, active.shape[0], pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, lap, avc,
            pg, laminar, mu, alpha, wall_av, tuple(float(v) for v in wall_law), table, normal, depth, active,
            nbr_off, nbr)


def density_rate(pos, vel, rho, inv_rho, m, kind, drho, gz, kid, rc, dim, delta, rho0, c0, fluid, moving, pairs):
    """``cpu.density_rate`` in gather form, walking each fluid particle's list again:
    on a GPU the pair passes are bound by bytes, and recording the pairs inside rc
    (12 bytes written and read again per pair) would cost more than a second walk of
    the list (4 bytes per entry)."""
    nbr_off, nbr = pairs
    _, _, _, _, dc, hyd = cpu.density_rate_constants(kid, rc, dim, delta, rho0, c0, gz)
    _launch(density_rate_k, fluid.shape[0], pos, vel, rho, inv_rho, m, kind, drho, kid, rc, dim, delta, dc, hyd,
            fluid, nbr_off, nbr)


def force_pairs(kind, off, nbr, moving, record):
    """The pairs the force and density-rate kernels walk: each particle's whole Verlet
    list (gather form, one GPU thread per particle; ``record`` is the CPU's matter)."""
    return off, nbr


def extrema(vel, acc, kind):
    out = _filled("extrema", 2, np.float64, 0)
    _launch(extrema_k, vel.shape[0], vel, acc, kind, out)
    vmax, amax = out.copy_to_host()
    return float(vmax), float(amax)


def first_bad(pos, vel, rho, acc, kind, vlim, rho0, check_rho):
    n = pos.shape[0]
    out = _filled("first_bad", 1, np.int64, n)
    _launch(first_bad_k, n, pos, vel, rho, acc, kind, vlim, rho0, check_rho, out)
    i = int(out.copy_to_host()[0])
    return -1 if i == n else i


def kick(vel, acc, kind, half_dt):
    _launch(kick_k, vel.shape[0], vel, acc, kind, half_dt)


def kick_density(rho, drho, kind, half_dt):
    _launch(kick_density_k, rho.shape[0], rho, drho, kind, half_dt)


def drift(pos, vel, kind, dt):
    _launch(drift_k, pos.shape[0], pos, vel, kind, dt)


#: an output-time quantity: ``Simulation.energies`` passes the host copy
energies = cpu.energies

#: every kernel and the argument types a run launches it with (one or more
#: signatures); ``tests/test_sph_cuda_ptx.py`` compiles each to PTX, and the
#: simulator test checks that the launches of a run use exactly these types
KERNELS = dict(
    summation_density_k=summation_density_k, eos_k=eos_k, wall_pressure_k=wall_pressure_k, forces_k=forces_k,
    density_rate_k=density_rate_k, extrema_k=extrema_k, first_bad_k=first_bad_k, kick_k=kick_k,
    kick_density_k=kick_density_k, drift_k=drift_k, max_displacement2_k=max_displacement2_k,
    reciprocal_k=reciprocal_k, cell_k=cell_k, scatter_k=scatter_k, sort_cells_k=sort_cells_k,
    gather_k=gather_k, gather3_k=gather3_k, count_pairs_k=count_pairs_k, fill_pairs_k=fill_pairs_k,
    active_flags_k=active_flags_k, compact_k=compact_k, scan_block_k=scan_block_k,
    add_block_offsets_k=add_block_offsets_k, fill_k=fill_k, slab_flags_k=slab_flags_k, convert_k=convert_k,
    unflag_k=unflag_k)


def signatures():
    """{kernel name: [argument type tuples]} (numba types; needs no GPU)."""
    from numba import types as t
    f8, i8, b1 = t.float64, t.int64, t.boolean
    A, P, K, I, N = t.float64[::1], t.float64[:, ::1], t.int8[::1], t.int64[::1], t.int32[::1]
    lists = (I, I, N)   # active, nbr_off, nbr
    grid = (I, A, f8, i8, i8, i8, i8)   # cell_start, lo, inv_cell, nx, ny, nz, reach
    return {
        "summation_density_k": [(P, A, K, A, A, i8, f8, f8, f8, f8, f8, i8, f8) + lists],
        "eos_k": [(A, K, A, i8, f8, f8, f8)],
        "wall_pressure_k": [(P, A, A, K, f8, f8, f8, i8, i8, f8, f8, f8, i8, f8, f8) + lists],
        "forces_k": [(P, P, A, A, A, A, K, P, f8, f8, f8, i8, f8, i8, f8, f8, i8, i8, f8, f8, b1,
                      t.UniTuple(f8, 6), A, P, A) + lists],
        "density_rate_k": [(P, P, A, A, A, K, A, i8, f8, i8, f8, f8, f8) + lists],
        "extrema_k": [(P, P, K, A)],
        "first_bad_k": [(P, P, A, P, K, f8, f8, b1, I)],
        "kick_k": [(P, P, K, f8)],
        "kick_density_k": [(A, A, K, f8)],
        "drift_k": [(P, P, K, f8)],
        "max_displacement2_k": [(P, P, K, A)],
        "reciprocal_k": [(A, A)],
        "cell_k": [(P, A, f8, i8, i8, i8, I, I, I)],
        "scatter_k": [(I, I, I)],
        "sort_cells_k": [(I, I)],
        "gather_k": [(A, I, A), (K, I, K), (I, I, I)],
        "gather3_k": [(P, I, P)],
        "count_pairs_k": [(P, K, f8) + grid + (I,)],
        "fill_pairs_k": [(P, K, f8) + grid + (I, N)],
        "active_flags_k": [(K, I, I, I, I)],
        "compact_k": [(I, I)],
        "scan_block_k": [(I, I, I)],
        "add_block_offsets_k": [(I, I)],
        "fill_k": [(I, i8), (A, i8)],
        "slab_flags_k": [(P, K, i8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, b1, I)],
        "convert_k": [(K, P, I, i8, f8, f8, f8)],
        "unflag_k": [(I, I)],
    }
