"""CPU backend: parallel Numba loops over cell-sorted particles.

Neighbours come from Verlet lists (CSR ``nbr_off``, ``nbr``) built from the
cell sort within ``rc + skin`` and reused until a particle has moved ``skin/2``
(``sph.neighbours.build_lists``); the pair loops test ``r < rc`` themselves.

Two loop forms:

* Gather (``summation_density``, ``wall_pressure``): a ``prange`` over the
  particles it updates, each writing only its own particle, no atomics.
* One pass per pair (``forces``, ``density_rate``): the pressure, viscous,
  continuity and diffusion terms of a pair are antisymmetric (or symmetric) in
  (i, j), so each moving pair is evaluated once and applied to both particles
  (``HalfPairs``, built from the lists by ``force_pairs``).  That halves the
  fluid-fluid pairs: measured 1.8x on the force pass and 1.25x on the
  continuity pass (3D dam break, 61k particles, 2 threads).  A chunk of
  particles adds what its pairs give to their partners into its own rows, so
  there are no atomics here either, and the rows are summed in chunk order.

Both forms give results that do not depend on the thread count or schedule
(the chunks are a fixed number, ``PAIR_CHUNKS``): runs are bitwise
reproducible.  Each loop runs over an index array of the particles it updates
(fluid; walls that have moving neighbours; for the pairwise passes, the moving
particles -- fluid and buffer -- that ``HalfPairs`` was built for, which it
keeps): walls are most of the particles and sit together in memory, so looping
over all particles would leave one thread idle (measured: 1.6x instead of 1.9x
on 2 threads).

The per-particle and per-pair bodies (``*_at(i, ...)``, ``force_pair``,
``density_rate_pair``) are inlined here, and the CUDA backend
(``sph.backends.cuda``) runs the very same functions in gather form, one GPU
thread per particle (``forces_at``, ``density_rate_at``).  The loop-invariant
constants are computed once per loop by ``*_constants`` for both.

Loops per force evaluation:

* summation schemes: ``summation_density`` (fluid), ``wall_pressure``
  (boundary and buffer), ``forces`` (fluid and buffer);
* continuity schemes: ``eos_update``, ``wall_pressure``, ``forces``, and
  once per step ``density_rate`` (continuity + delta-SPH) with the half-step
  velocity, before the drift (see ``sph.integrators``).  The drift comes after
  it, so it runs at the positions of the last ``forces``, which records the pairs
  inside rc and their kernel gradients for it (``HalfPairs.record``).

Besides the loops, a backend offers what ``sph.Simulation`` needs to keep the
particle state where the backend computes (here: the host ``Particles``
itself): ``upload``, ``download``, ``sort_by_cell``, ``build_lists``,
``active_sets``, ``force_pairs``, ``max_displacement``, ``copy``, ``reciprocal``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from sph import equations as eq
from sph import kernels as kn
from sph import neighbours as nb
from sph import walls as wl
from sph.particles import BOUNDARY, BUFFER, FLUID

NAME = "cpu"
#: the particle state lives in host memory: ``Simulation.particles`` is the state
RESIDENT = False
#: floating-point relaxations for the pair loops: reciprocals, contraction
#: (FMA), reassociation, approximate functions, no signed zeros -- but *not*
#: "no NaN / no Inf", so a NaN still propagates to ``first_bad``, which stops
#: the run.  Measured 2x faster pair loops.  Results stay bitwise reproducible
#: for a given build and thread count (each particle's sum runs in one thread).
FAST = {"arcp", "contract", "reassoc", "afn", "nsz"}

#: The parallel loops allocate nothing (every array comes from the state), so they run
#: without Numba's reference counting: with it, the threads paid atomic increments and
#: decrements on the shared arrays' counters (measured: 3D dam break, 75k particles,
#: stable scheme, 3.6e5 -> 5.5e5 particle-steps/s; the same counters cost floodnet half
#: its time).  An allocation added to one of them fails to compile, not silently.

#: options of the per-particle bodies: inlined into the CPU loops and the CUDA kernels
BODY = dict(cache=True, inline="always", error_model="numpy", fastmath=FAST)


# ---------------------------------------------------------------------------
# loop-invariant constants (one home for the CPU loops and the CUDA kernels)
@njit(cache=True, inline="always", error_model="numpy")
def pair_constants(kid, rc, dim):
    """(rc^2, h = rc/2, eta^2 = 0.01 h^2, eps^2 = 1e-12 rc^2, sigma): what every pair loop needs."""
    h = 0.5 * rc
    return rc * rc, h, 0.01 * h * h, 1e-12 * rc * rc, kn.sigma(kid, rc, dim)


@njit(cache=True, inline="always", error_model="numpy")
def forces_constants(kid, rc, dim, alpha, c0):
    """``pair_constants`` plus the viscosity-kernel Laplacian's normalisation
    (``kn.lap_visc`` without ``rc - r``) and ``alpha c0 h`` (artificial viscosity)."""
    rc2, h, eta2, eps2, sk = pair_constants(kid, rc, dim)
    lap = 45.0 / (math.pi * rc ** 6) if dim == 3 else 40.0 / (math.pi * rc ** 5)
    return rc2, h, eta2, eps2, sk, lap, alpha * c0 * h


@njit(cache=True, inline="always", error_model="numpy")
def density_rate_constants(kid, rc, dim, delta, rho0, c0, gz):
    """``pair_constants`` plus ``dc = 2 delta h c0`` and ``hyd = rho0 (-gz) / c0^2``
    (the delta-SPH term and its hydrostatic correction, ``eq.delta_term``)."""
    rc2, h, eta2, eps2, sk = pair_constants(kid, rc, dim)
    return rc2, eta2, eps2, sk, 2.0 * delta * h * c0, rho0 * (-gz) / (c0 * c0)


# ---------------------------------------------------------------------------
# per-particle bodies
@njit(**BODY)
def summation_density_at(i, pos, m, kind, rho, p, kid, rc, rc2, sk, rho0, c0, eos_id, p_floor,
                         nbr_off, nbr):
    if kind[i] != FLUID:
        return
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    s = m[i] * kn.w_s(kid, 0.0, rc, sk)   # self contribution (lists exclude j = i)
    for k in range(nbr_off[i], nbr_off[i + 1]):
        j = nbr[k]
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        dz = zi - pos[j, 2]
        r2 = dx * dx + dy * dy + dz * dz
        if r2 < rc2:
            s += m[j] * kn.w_s(kid, math.sqrt(r2), rc, sk)
    rho[i] = s
    p[i] = max(eq.eos(eos_id, s, rho0, c0), p_floor)


@njit(**BODY)
def eos_at(i, rho, kind, p, eos_id, rho0, c0, p_floor):
    if kind[i] == FLUID:
        p[i] = max(eq.eos(eos_id, rho[i], rho0, c0), p_floor)


@njit(**BODY)
def wall_pressure_at(i, pos, rho, p, kind, bx, by, bz, mode, kid, rc, rc2, sk, eos_id, rho0, c0,
                     nbr_off, nbr):
    """(bx, by, bz) = g - a_wall: the body force seen in the wall's frame."""
    if kind[i] == FLUID:
        return
    hydro = mode != wl.EQ11
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    num = 0.0
    den = 0.0
    for k in range(nbr_off[i], nbr_off[i + 1]):
        j = nbr[k]
        if kind[j] != FLUID:
            continue
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        dz = zi - pos[j, 2]
        r2 = dx * dx + dy * dy + dz * dz
        # every entry adds, with weight exactly 0 outside rc: a third of the list
        # is outside, unpredictably, and the branch cost more than the arithmetic
        r = math.sqrt(r2)
        inside = r2 < rc2
        wt = kn.w_s(kid, r, rc, sk) if mode == wl.ADAMI else rc - r   # wl.wall_weight
        wt = wt if inside else 0.0
        # the fluid's tension is not passed on: a wall pushes, never pulls (sph.walls).
        # Fluid in tension after an impact drew particles into the walls through
        # it; the hydrostatic term still extrapolates the pressure to a wall
        # particle above the water (negative there, as at rest)
        pj = p[j] if p[j] > 0.0 else 0.0
        if hydro:
            pj += rho[j] * (bx * dx + by * dy + bz * dz)
        # zero outside, so that an entry outside rc adds nothing even if not finite
        pj = pj if inside else 0.0
        num += pj * wt
        den += wt
    if den > 0.0:
        pw = num / den
    else:
        pw = 0.0
    p[i] = pw
    rho[i] = eq.rho_from_p(eos_id, pw, rho0, c0)


@njit(**BODY)
def gradient_inside(xi, yi, zi, pos, j, kid, rc, sk):
    """``(dx, dy, dz, r2, r, dwr)`` of a neighbour ``j`` inside eps < r < rc seen from
    (xi, yi, zi): x_ij, r^2, r and ``dwr = (dW/dr)/r``."""
    dx = xi - pos[j, 0]
    dy = yi - pos[j, 1]
    dz = zi - pos[j, 2]
    r2 = dx * dx + dy * dy + dz * dz
    r = math.sqrt(r2)
    dwr = kn.dw_s(kid, r, rc, sk) / r if kid == kn.SPIKY else kn.dwr_s(kid, r, rc, sk)
    return dx, dy, dz, r2, r, dwr


@njit(**BODY)
def inside_support(xi, yi, zi, pos, j, rc2, eps2):
    """1 if neighbour ``j`` lies at eps < r < rc from (xi, yi, zi), else 0: the test as a
    number, for loops that keep their lists' pairs without a branch.  A distance that is
    not a number counts as inside, so that a non-finite neighbour spreads NaN to the
    particles around it and ``first_bad`` stops the run."""
    dx = xi - pos[j, 0]
    dy = yi - pos[j, 1]
    dz = zi - pos[j, 2]
    r2 = dx * dx + dy * dy + dz * dz
    return ((r2 < rc2) & (r2 >= eps2)) | (r2 != r2)


@njit(**BODY)
def gradient_pair(xi, yi, zi, pos, j, kid, rc, rc2, eps2, sk):
    """``(ok, dx, dy, dz, r2, r, dwr)``: ``gradient_inside`` if ``inside_support``, else
    ``ok`` False (and the rest not computed).  The one prologue of the gather loops."""
    if not inside_support(xi, yi, zi, pos, j, rc2, eps2):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dx, dy, dz, r2, r, dwr = gradient_inside(xi, yi, zi, pos, j, kid, rc, sk)
    return True, dx, dy, dz, r2, r, dwr


@njit(**BODY)
def position_velocity(i, pos, vel):
    """(x, y, z, u, v, w) of particle ``i``."""
    return pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2]


@njit(**BODY)
def relative_velocity(ui, vi, wi, vel, j, dx, dy, dz):
    """(v_ij, v_ij . x_ij): the velocity of i relative to j and its component along x_ij."""
    du = ui - vel[j, 0]
    dv = vi - vel[j, 1]
    dw_ = wi - vel[j, 2]
    return du, dv, dw_, du * dx + dv * dy + dw_ * dz


@njit(**BODY)
def force_pair(dx, dy, dz, r2, r, dwr, du, dv, dw_, vdotx, pi, pi_r2, iri, rhoi, pj, irj, rhoj, rc, h, eta2,
               lap, avc, pg, laminar, mu, alpha):
    """Acceleration of i per unit mass of j from the pair (i, j): ``a_i += m_j s``.
    ``s`` is antisymmetric in (i, j) -- x_ij and v_ij change sign, every coefficient
    is symmetric -- so the same pair gives ``a_j -= m_i s`` (the CPU's one-pass-per-pair
    ``forces``).  Pressure gradient (``eq.pressure_coef`` with the reciprocals
    precomputed, ``pi_r2 = p_i / rho_i^2``), artificial viscosity for approaching
    pairs (``eq.artificial_viscosity``, ``avc = alpha c0 h``), laminar viscosity."""
    if pg == eq.PG_MEAN:
        coef = 0.5 * (pi + pj) * iri * irj
    else:
        coef = pi_r2 + pj * irj * irj
    if alpha > 0.0:
        # min(v_ij . x_ij, 0): approaching pairs only, without a branch (adds exactly 0
        # otherwise); half the pairs approach, unpredictably: 1.2x on the force pass
        coef += -avc * min(vdotx, 0.0) / (r2 + eta2) * 2.0 / (rhoi + rhoj)
    f = coef * dwr
    sx = -f * dx
    sy = -f * dy
    sz = -f * dz
    if laminar == eq.LAM_MULLER:
        lv = mu * lap * (rc - r) * iri * irj   # kn.lap_visc
        sx -= lv * du
        sy -= lv * dv
        sz -= lv * dw_
    elif laminar == eq.LAM_MORRIS:
        lv = eq.morris_coef(mu, dwr, r2, h, rhoi, rhoj)
        sx += lv * du
        sy += lv * dv
        sz += lv * dw_
    return sx, sy, sz


@njit(**BODY)
def wall_pair(wall_av, wall_law, table, alpha, kid, r, rc, sk, dwr, dx, dy, dz, normal, depth, j, gx, gy, gz,
              inv_g):
    """What a wall neighbour j gives fluid particle i: ``(alpha of the pair, the floor and
    side parts of the wall i covers, grad_i W_ij)``; the artificial viscosity only with
    ``wall_av``, the friction law's sums (``wall_shear``, ``sph.walls.wall_cover``) only
    with ``wall_law[0]`` > 0."""
    a = alpha if wall_av else 0.0
    if wall_law[0] > 0.0:
        cf, cs = wl.wall_cover(wall_law, table, kid, r, rc, sk, dx, dy, dz, normal[j, 0], normal[j, 1],
                               normal[j, 2], depth[j], gx, gy, gz, inv_g)
        return a, cf, cs, dwr * dx, dwr * dy, dwr * dz
    return a, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(**BODY)
def inverse_norm(gx, gy, gz):
    """1 / |g| (0 for no gravity)."""
    g2 = gx * gx + gy * gy + gz * gz
    return 1.0 / math.sqrt(g2) if g2 > 0.0 else 0.0


@njit(**BODY)
def wall_shear(floor, side, nx, ny, nz, u, v, w, coef, coverage):
    """Acceleration of a fluid particle from the rough-wall friction law
    (``sph.walls``, "Wall friction"): ``-coef (floor / coverage + side) |u_t| u_t``, the
    floor and side patches it covers (``sph.walls.wall_cover``), ``u_t`` the velocity
    less its component along ``(nx, ny, nz) = sum_j grad W_ij`` over the wall neighbours
    (the wall normal up to sign and length).  ``coef = C_f / dx`` and ``coverage``:
    ``film_friction``."""
    g2 = nx * nx + ny * ny + nz * nz
    cover = floor / coverage + side
    if cover <= 0.0 or g2 <= 0.0:
        return 0.0, 0.0, 0.0
    un = (u * nx + v * ny + w * nz) / g2
    tx = u - un * nx
    ty = v - un * ny
    tz = w - un * nz
    k = -coef * cover * math.sqrt(tx * tx + ty * ty + tz * tz)
    return k * tx, k * ty, k * tz


@njit(**BODY)
def film_friction(sf, wall_law):
    """``(C_f / dx, coverage)`` of ``wall_shear`` for a fluid particle whose fluid
    neighbours (itself excluded) sum ``sf = sum_j V_j film_weight(r_ij)``: the depth it
    sees in spacings, ``y = sf / (s_row V_0)`` (``V_0`` a particle's volume on the start
    lattice); up to one row Manning's C_f at that depth (or the log law's if larger) and
    the coverage ``y``; from one row to the deep lattice's sum, linearly to the log law's,
    coverage 1 (``sph.walls``, "Wall friction").
    ``wall_law = (C_f log, C_f Manning at one spacing, s_row V_0, s_deep / s_row, 1 / dx, ...)``
    (``simulation.wall_friction``)."""
    f_log = wall_law[0]
    f_man = wall_law[1]
    deep = wall_law[3]
    y = sf / wall_law[2]
    if y < wl.FILM_MIN:
        y = wl.FILM_MIN
    if y <= 1.0:
        f = f_man / y ** (1.0 / 3.0)
        if f < f_log:
            f = f_log
        return f * wall_law[4], y
    if y >= deep:
        return f_log * wall_law[4], 1.0
    top = f_man if f_man > f_log else f_log
    return (f_log + (top - f_log) * (deep - y) / (deep - 1.0)) * wall_law[4], 1.0


@njit(**BODY)
def forces_at(i, pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, lap, avc, pg, laminar, mu,
              alpha, wall_av, wall_law, table, normal, depth, nbr_off, nbr):
    """Acceleration of particle ``i`` summed over its whole list: the gather form, the
    CUDA backend's force pass (one GPU thread per particle).  The CPU evaluates each
    pair once instead (``forces``).  ``wall_av``: artificial viscosity acts with wall
    particles too; ``wall_law[0]`` > 0: the rough-wall friction law (``wall_shear``
    with ``film_friction``), which also sums the fluid neighbours' ``film_weight`` and,
    over the wall neighbours, the wall covered (``sph.walls.wall_cover``: ``table`` is
    ``sph.walls.friction_table``, ``normal`` and ``depth`` the walls' faces,
    ``Particles.wall_normal`` and ``wall_depth``)."""
    rc2, h, eta2, eps2, sk = pair_constants(kid, rc, dim)
    ki = kind[i]
    if ki != FLUID and ki != BUFFER:
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
        acc[i, 2] = 0.0
        return
    xi, yi, zi, ui, vi, wi = position_velocity(i, pos, vel)
    rhoi = rho[i]
    iri = inv_rho[i]
    pi = p[i]
    pi_r2 = pi * iri * iri
    ax = gx
    ay = gy
    az = gz
    wall_f = wall_law[0]
    inv_g = inverse_norm(gx, gy, gz)
    cfloor = 0.0
    cside = 0.0
    nx = 0.0
    ny = 0.0
    nz = 0.0
    sf = 0.0
    for k in range(nbr_off[i], nbr_off[i + 1]):
        j = nbr[k]
        ok, dx, dy, dz, r2, r, dwr = gradient_pair(xi, yi, zi, pos, j, kid, rc, rc2, eps2, sk)
        if not ok:
            continue
        a_ij = alpha
        if kind[j] == BOUNDARY:
            a_ij, cf, cs, gjx, gjy, gjz = wall_pair(wall_av, wall_law, table, alpha, kid, r, rc, sk, dwr, dx, dy,
                                                    dz, normal, depth, j, gx, gy, gz, inv_g)
            cfloor += cf
            cside += cs
            nx += gjx
            ny += gjy
            nz += gjz
        elif wall_f > 0.0 and j != i:
            sf += m[j] * inv_rho[j] * wl.film_weight(r2, rc2)
        du, dv, dw_, vdotx = relative_velocity(ui, vi, wi, vel, j, dx, dy, dz)
        sx, sy, sz = force_pair(dx, dy, dz, r2, r, dwr, du, dv, dw_, vdotx, pi, pi_r2, iri, rhoi, p[j],
                                inv_rho[j], rho[j], rc, h, eta2, lap, avc, pg, laminar, mu, a_ij)
        mj = m[j]
        ax += mj * sx
        ay += mj * sy
        az += mj * sz
    if wall_f > 0.0 and ki == FLUID:
        coef, coverage = film_friction(sf, wall_law)
        fx, fy, fz = wall_shear(cfloor, cside, nx, ny, nz, ui, vi, wi, coef, coverage)
        ax += fx
        ay += fy
        az += fz
    acc[i, 0] = ax
    acc[i, 1] = ay
    acc[i, 2] = az


@njit(**BODY)
def density_rate_pair(t, vdotx, fluid_j, delta, dc, hyd, rhoi, rhoj, dz, r2, eta2):
    """What neighbour j adds to d rho_i/dt: ``(continuity, diffusion)``, the first to be
    multiplied by rho_i.  ``t = V_j (dW/dr)/r``, ``dz = z_i - z_j``; the delta-SPH term
    (``eq.delta_term`` with ``dc``, ``hyd`` of ``density_rate_constants``) over fluid
    neighbours only."""
    psi = (rhoj - rhoi) - hyd * dz
    ddiff = -dc * psi * t * r2 / (r2 + eta2)
    return t * vdotx, ddiff if delta > 0.0 and fluid_j else 0.0


@njit(**BODY)
def density_rate_at(i, pos, vel, rho, inv_rho, m, kind, drho, kid, rc, dim, delta, dc, hyd, nbr_off, nbr):
    """d rho_i/dt over particle ``i``'s whole list: the gather form, the CUDA backend's
    pass (the CPU evaluates each pair once, ``density_rate``).  ``dc``, ``hyd``: see
    ``density_rate_constants``."""
    if kind[i] != FLUID:
        drho[i] = 0.0
        return
    rc2, h, eta2, eps2, sk = pair_constants(kid, rc, dim)
    xi, yi, zi, ui, vi, wi = position_velocity(i, pos, vel)
    rhoi = rho[i]
    dcont = 0.0
    ddiff = 0.0
    for k in range(nbr_off[i], nbr_off[i + 1]):
        j = nbr[k]
        ok, dx, dy, dz, r2, r, dwr = gradient_pair(xi, yi, zi, pos, j, kid, rc, rc2, eps2, sk)
        if not ok:
            continue
        _, _, _, vdotx = relative_velocity(ui, vi, wi, vel, j, dx, dy, dz)
        c, d = density_rate_pair(m[j] * inv_rho[j] * dwr, vdotx, kind[j] == FLUID, delta, dc, hyd, rhoi,
                                 rho[j], dz, r2, eta2)
        dcont += c
        ddiff += d
    drho[i] = rhoi * dcont + ddiff


@njit(**BODY)
def speeds_at(i, vel, acc):
    """(|v_i|, |a_i|)."""
    return (math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2),
            math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2))


@njit(**BODY)
def is_bad_at(i, pos, vel, rho, acc, kind, vlim, rho0, check_rho):
    """True if fluid particle ``i`` is not finite, faster than ``vlim`` or (if
    ``check_rho``) compressed/expanded by more than 50 %."""
    if kind[i] != FLUID:
        return False
    s = 0.0
    for k in range(3):
        s += pos[i, k] + vel[i, k] + acc[i, k]
    if not math.isfinite(s) or not math.isfinite(rho[i]):
        return True
    if vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2 > vlim * vlim:
        return True
    if check_rho and abs(rho[i] / rho0 - 1.0) > 0.5:
        return True
    return False


@njit(**BODY)
def kick_at(i, vel, acc, kind, half_dt):
    if kind[i] == FLUID:
        vel[i, 0] += half_dt * acc[i, 0]
        vel[i, 1] += half_dt * acc[i, 1]
        vel[i, 2] += half_dt * acc[i, 2]


@njit(**BODY)
def kick_density_at(i, rho, drho, kind, half_dt):
    if kind[i] == FLUID:
        rho[i] += half_dt * drho[i]


@njit(**BODY)
def drift_at(i, pos, vel, kind, dt):
    """Fluid and buffer particles move; fixed boundary particles do not."""
    if kind[i] == FLUID or kind[i] == BUFFER:
        pos[i, 0] += dt * vel[i, 0]
        pos[i, 1] += dt * vel[i, 1]
        pos[i, 2] += dt * vel[i, 2]


# ---------------------------------------------------------------------------
# loops
@njit(cache=True, parallel=True, error_model="numpy", fastmath=FAST, _nrt=False)
def summation_density(pos, m, kind, rho, p, kid, rc, dim, rho0, c0, eos_id, p_floor,
                      active, nbr_off, nbr):
    """rho_i = sum_j m_j W(r_ij) over all particles (self included), fluid only;
    then p_i from the equation of state, not below ``p_floor``."""
    rc2, _, _, _, sk = pair_constants(kid, rc, dim)
    for ii in prange(active.shape[0]):
        summation_density_at(active[ii], pos, m, kind, rho, p, kid, rc, rc2, sk, rho0, c0, eos_id, p_floor,
                             nbr_off, nbr)


@njit(cache=True, _nrt=False)
def eos_update(rho, kind, p, eos_id, rho0, c0, p_floor):
    for i in range(rho.shape[0]):
        eos_at(i, rho, kind, p, eos_id, rho0, c0, p_floor)


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FAST, _nrt=False)
def wall_pressure(pos, rho, p, kind, wall_acc, gx, gy, gz, mode, kid, rc, dim, eos_id, rho0, c0,
                  active, nbr_off, nbr):
    """Pressure and density of every non-fluid particle from the fluid around it
    (``sph.walls``).  ``wall_acc`` is the acceleration of moving walls (zero for
    fixed walls, used by the Adami term)."""
    rc2, _, _, _, sk = pair_constants(kid, rc, dim)
    bx = gx - wall_acc[0]
    by = gy - wall_acc[1]
    bz = gz - wall_acc[2]
    for ii in prange(active.shape[0]):
        wall_pressure_at(active[ii], pos, rho, p, kind, bx, by, bz, mode, kid, rc, rc2, sk, eos_id, rho0, c0,
                         nbr_off, nbr)


#: ``HalfPairs.buf`` columns with the friction law: the force, the fluid neighbours'
#: film-weight sum, the floor and side wall covered and the wall normal's three components
FRICTION_COLUMNS = 9


@njit(**BODY)
def zero_rows(buf, ch, base):
    """Clear chunk ``ch``'s rows of ``buf`` (``HalfPairs``)."""
    for r in range(base[ch], base[ch + 1]):
        for col in range(buf.shape[1]):
            buf[r, col] = 0.0


@njit(**BODY)
def rows_sum(buf, col, i, lo, base):
    """Column ``col`` of particle ``i``'s rows summed in chunk order (``HalfPairs``)."""
    s = 0.0
    for ch in range(lo.shape[0]):
        o = i - lo[ch]
        if 0 <= o < base[ch + 1] - base[ch]:
            s += buf[base[ch] + o, col]
    return s


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FAST, _nrt=False)
def _forces_pairs(pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, pg, laminar, mu, alpha,
                  c0, wall_av, wall_law, table, normal, depth, moving, hoff, hnbr, bounds, lo, base, buf, record, near_j, near_dwr, near_n):
    """``forces`` over the half lists: chunk ``ch`` of the moving particles adds each
    pair's force to i in registers and to j in its own rows of ``buf``; then every
    moving particle's rows are summed in chunk order.  With the friction law, columns
    3-8 of ``buf`` collect the fluid neighbours' film-weight sum (both ways) and the wall
    sums (i only); the friction needs the whole first sum, so it is applied with the
    rows' sums."""
    rc2, h, eta2, eps2, sk = pair_constants(kid, rc, dim)
    wall_f = wall_law[0]
    fric = wall_f > 0.0
    inv_g = inverse_norm(gx, gy, gz)
    _, _, _, _, _, lap, avc = forces_constants(kid, rc, dim, alpha, c0)
    for ch in prange(bounds.shape[0] - 1):
        shift = base[ch] - lo[ch]          # row of particle j in this chunk's rows: shift + j
        zero_rows(buf, ch, base)
        for ii in range(bounds[ch], bounds[ch + 1]):
            i = moving[ii]
            xi, yi, zi, ui, vi, wi = position_velocity(i, pos, vel)
            rhoi = rho[i]
            iri = inv_rho[i]
            pi = p[i]
            pi_r2 = pi * iri * iri
            mi = m[i]
            ax = 0.0
            ay = 0.0
            az = 0.0
            cfloor = 0.0
            cside = 0.0
            nx = 0.0
            ny = 0.0
            nz = 0.0
            sf = 0.0
            # Two sweeps: the first keeps the entries inside rc, in list order, without a
            # branch (a third of the entries are outside, unpredictably: the branch cost
            # 1.3x on the whole pass, 3D dam break, 74k particles); the second evaluates them
            c = hoff[ii]
            for k in range(hoff[ii], hoff[ii + 1]):
                j = hnbr[k]
                near_j[c] = j
                c += inside_support(xi, yi, zi, pos, j, rc2, eps2)
            for k in range(hoff[ii], c):
                j = near_j[k]
                dx, dy, dz, r2, r, dwr = gradient_inside(xi, yi, zi, pos, j, kid, rc, sk)
                if record:
                    near_dwr[k] = dwr
                wall_j = kind[j] == BOUNDARY
                a_ij = alpha
                if wall_j:
                    a_ij, cf, cs, gjx, gjy, gjz = wall_pair(wall_av, wall_law, table, alpha, kid, r, rc, sk, dwr,
                                                            dx, dy, dz, normal, depth, j, gx, gy, gz, inv_g)
                    cfloor += cf
                    cside += cs
                    nx += gjx
                    ny += gjy
                    nz += gjz
                du, dv, dw_, vdotx = relative_velocity(ui, vi, wi, vel, j, dx, dy, dz)
                sx, sy, sz = force_pair(dx, dy, dz, r2, r, dwr, du, dv, dw_, vdotx, pi, pi_r2, iri, rhoi, p[j],
                                        inv_rho[j], rho[j], rc, h, eta2, lap, avc, pg, laminar, mu, a_ij)
                mj = m[j]
                ax += mj * sx
                ay += mj * sy
                az += mj * sz
                if not wall_j:
                    rj = shift + j
                    buf[rj, 0] -= mi * sx
                    buf[rj, 1] -= mi * sy
                    buf[rj, 2] -= mi * sz
                    if fric:
                        wk = wl.film_weight(r2, rc2)
                        sf += mj * inv_rho[j] * wk
                        buf[rj, 3] += mi * iri * wk
            ri = shift + i
            buf[ri, 0] += ax
            buf[ri, 1] += ay
            buf[ri, 2] += az
            if fric:
                buf[ri, 3] += sf
                buf[ri, 4] += cfloor
                buf[ri, 5] += cside
                buf[ri, 6] += nx
                buf[ri, 7] += ny
                buf[ri, 8] += nz
            if record:
                near_n[ii] = c - hoff[ii]
    for ii in prange(moving.shape[0]):
        i = moving[ii]
        ax = gx + rows_sum(buf, 0, i, lo, base)
        ay = gy + rows_sum(buf, 1, i, lo, base)
        az = gz + rows_sum(buf, 2, i, lo, base)
        if fric and kind[i] == FLUID:
            coef, coverage = film_friction(rows_sum(buf, 3, i, lo, base), wall_law)
            fx, fy, fz = wall_shear(rows_sum(buf, 4, i, lo, base), rows_sum(buf, 5, i, lo, base),
                                    rows_sum(buf, 6, i, lo, base), rows_sum(buf, 7, i, lo, base),
                                    rows_sum(buf, 8, i, lo, base), vel[i, 0], vel[i, 1], vel[i, 2], coef, coverage)
            ax += fx
            ay += fy
            az += fz
        acc[i, 0] = ax
        acc[i, 1] = ay
        acc[i, 2] = az


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FAST, _nrt=False)
def _density_rate_pairs(pos, vel, rho, inv_rho, m, kind, drho, gz, kid, rc, dim, delta, rho0, c0,
                        moving, hoff, bounds, lo, base, dbuf, near_j, near_dwr, near_n):
    """``density_rate`` over the pairs inside rc that ``_forces_pairs`` recorded, each
    once: continuity and diffusion go to i (if fluid) and to j (if fluid), the latter
    through chunk rows as in ``_forces_pairs``.  A buffer particle i has no density
    rate of its own but adds to its fluid neighbours'."""
    _, eta2, _, _, dc, hyd = density_rate_constants(kid, rc, dim, delta, rho0, c0, gz)
    for ch in prange(bounds.shape[0] - 1):
        shift = base[ch] - lo[ch]          # row of particle j in this chunk's rows: shift + j
        zero_rows(dbuf, ch, base)
        for ii in range(bounds[ch], bounds[ch + 1]):
            i = moving[ii]
            fluid_i = kind[i] == FLUID
            xi, yi, zi, ui, vi, wi = position_velocity(i, pos, vel)
            rhoi = rho[i]
            vol_i = m[i] * inv_rho[i]
            dcont = 0.0
            ddiff = 0.0
            for k in range(hoff[ii], hoff[ii] + near_n[ii]):
                j = near_j[k]
                dx = xi - pos[j, 0]
                dy = yi - pos[j, 1]
                dz = zi - pos[j, 2]
                _, _, _, vdotx = relative_velocity(ui, vi, wi, vel, j, dx, dy, dz)
                r2 = dx * dx + dy * dy + dz * dz
                fluid_j = kind[j] == FLUID
                dwr = near_dwr[k]
                if fluid_i:
                    cc, d = density_rate_pair(m[j] * inv_rho[j] * dwr, vdotx, fluid_j, delta, dc, hyd, rhoi,
                                              rho[j], dz, r2, eta2)
                    dcont += cc
                    ddiff += d
                if fluid_j:
                    # v_ji . x_ji = v_ij . x_ij; z_j - z_i = -dz
                    cc, d = density_rate_pair(vol_i * dwr, vdotx, fluid_i, delta, dc, hyd, rho[j], rhoi, -dz,
                                              r2, eta2)
                    rj = shift + j
                    dbuf[rj, 0] += cc
                    dbuf[rj, 1] += d
            ri = shift + i
            dbuf[ri, 0] += dcont
            dbuf[ri, 1] += ddiff
    for ii in prange(moving.shape[0]):
        i = moving[ii]
        if kind[i] != FLUID:
            drho[i] = 0.0
            continue
        drho[i] = rho[i] * rows_sum(dbuf, 0, i, lo, base) + rows_sum(dbuf, 1, i, lo, base)


def forces(pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, pg, laminar, mu, alpha, c0,
           wall_av, wall_law, table, normal, depth, active, pairs):
    """Acceleration of fluid and buffer particles (``active``: gravity, pressure
    gradient, artificial and laminar viscosity, wall friction) in one pass over the
    half lists ``pairs`` (``force_pairs``), which with ``pairs.record`` also notes the
    pairs inside rc for ``density_rate``.  ``inv_rho = 1/rho`` is precomputed so that
    the pair loop multiplies.  ``active`` is the set ``pairs`` was built for, which it
    keeps (``HalfPairs.moving``).  ``wall_av``, ``wall_law``, ``table``, ``normal``, ``depth``: see
    ``forces_at``."""
    hp = pairs
    if wall_law[0] > 0.0 and hp.buf.shape[1] < FRICTION_COLUMNS:
        hp.buf = np.empty((hp.buf.shape[0], FRICTION_COLUMNS), dtype=np.float64)
    _forces_pairs(pos, vel, rho, inv_rho, p, m, hp.kind, acc, gx, gy, gz, kid, rc, dim, pg, laminar, mu, alpha, c0,
                  wall_av, tuple(float(v) for v in wall_law), table, normal, depth, hp.moving, hp.off, hp.nbr, hp.bounds, hp.lo,
                  hp.base, hp.buf, hp.record, hp.near_j, hp.near_dwr, hp.near_n)


def density_rate(pos, vel, rho, inv_rho, m, kind, drho, gz, kid, rc, dim, delta, rho0, c0, fluid, moving, pairs):
    """d rho/dt of fluid particles: continuity ``rho_i sum_j V_j v_ij . grad W`` plus
    delta-SPH density diffusion over fluid neighbours (``eq.delta_term``), over the
    pairs that the last ``forces`` recorded (the positions have not moved since:
    ``sph.integrators``), each pair once.  ``fluid`` and ``moving`` are the sets
    ``pairs`` was built for (``HalfPairs`` keeps the moving set and the kinds)."""
    hp = pairs
    if not hp.record:
        raise ValueError("density_rate needs the pairs recorded by forces: build them with force_pairs(..., "
                         "record=True)")
    _density_rate_pairs(pos, vel, rho, inv_rho, m, hp.kind, drho, gz, kid, rc, dim, delta, rho0, c0, hp.moving,
                        hp.off, hp.bounds, hp.lo, hp.base, hp.dbuf, hp.near_j, hp.near_dwr, hp.near_n)


@njit(cache=True, _nrt=False)
def extrema(vel, acc, kind):
    """(max |v|, max |a|) over fluid particles."""
    vmax = 0.0
    amax = 0.0
    for i in range(vel.shape[0]):
        if kind[i] == FLUID:
            v, a = speeds_at(i, vel, acc)
            vmax = max(vmax, v)
            amax = max(amax, a)
    return vmax, amax


@njit(cache=True, _nrt=False)
def first_bad(pos, vel, rho, acc, kind, vlim, rho0, check_rho):
    """Index of the first fluid particle whose state is not finite, faster than
    ``vlim`` or (if ``check_rho``: continuity schemes, where the density is a state
    variable) compressed/expanded by more than 50 %; -1 if none.  Summation
    density is legitimately low for splashes and is not checked."""
    for i in range(pos.shape[0]):
        if is_bad_at(i, pos, vel, rho, acc, kind, vlim, rho0, check_rho):
            return i
    return -1


@njit(cache=True, _nrt=False)
def kick(vel, acc, kind, half_dt):
    for i in range(vel.shape[0]):
        kick_at(i, vel, acc, kind, half_dt)


@njit(cache=True, _nrt=False)
def kick_density(rho, drho, kind, half_dt):
    for i in range(rho.shape[0]):
        kick_density_at(i, rho, drho, kind, half_dt)


@njit(cache=True, _nrt=False)
def drift(pos, vel, kind, dt):
    """Fluid and buffer particles move; fixed boundary particles do not."""
    for i in range(pos.shape[0]):
        drift_at(i, pos, vel, kind, dt)


@njit(cache=True, _nrt=False)
def energies(pos, vel, rho, m, kind, gx, gy, gz, eos_id, rho0, c0, p_floor):
    """(kinetic, potential, elastic, fluid mass) of the fluid (serial: deterministic).
    Always called with host arrays (an output-time quantity), whatever the backend."""
    ek = 0.0
    ep = 0.0
    ee = 0.0
    mass = 0.0
    for i in range(pos.shape[0]):
        if kind[i] != FLUID:
            continue
        mi = m[i]
        ek += 0.5 * mi * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        ep -= mi * (gx * pos[i, 0] + gy * pos[i, 1] + gz * pos[i, 2])
        ee += mi * eq.elastic_energy(eos_id, rho[i], rho0, c0, p_floor)
        mass += mi
    return ek, ep, ee, mass


# ---------------------------------------------------------------------------
# state and neighbours (the host arrays are the state)
def upload(particles):
    """The state the loops work on: on the CPU, the host ``Particles`` themselves."""
    return particles


def download(state, particles) -> None:
    """Bring ``particles`` up to date with ``state`` (nothing to do on the CPU)."""


def sort_by_cell(state, cells, on_outside):
    """Re-sort every particle array by cell (stable).  If some particle is outside
    the grid, ``on_outside()`` is called first, before any re-ordering (it raises)."""
    order, outside = cells.sort(state.pos)
    if outside:
        on_outside()
    state.permute(order)


build_lists = nb.build_lists
max_displacement = nb.max_displacement


#: chunks of the one-pass-per-pair loops (``force_pairs``).  A fixed number, not the
#: thread count, so the sums -- and the run -- are the same on any number of threads;
#: 16 keeps 2-16 threads busy while the chunks' scatter rows overlap by little.
PAIR_CHUNKS = 16


@njit(cache=True, parallel=True, _nrt=False)
def _count_half(kind, off, nbr, moving, cnt):
    for ii in prange(moving.shape[0]):
        i = moving[ii]
        c = 0
        for k in range(off[i], off[i + 1]):
            j = nbr[k]
            c += (kind[j] == BOUNDARY) | (j > i)
        cnt[ii] = c


@njit(cache=True, parallel=True, _nrt=False)
def _fill_half(kind, off, nbr, moving, hoff, hnbr):
    for ii in prange(moving.shape[0]):
        i = moving[ii]
        c = hoff[ii]
        end = hoff[ii + 1]
        # written at the next free place, which only a pair takes: no branch on the
        # pair test (walls and fluid interleave in a list)
        for k in range(off[i], off[i + 1]):
            j = nbr[k]
            if c < end:
                hnbr[c] = j
            c += (kind[j] == BOUNDARY) | (j > i)


@njit(cache=True, parallel=True, _nrt=False)
def _chunk_rows(kind, moving, hoff, hnbr, bounds, lo, base):
    """Row range of each chunk: from its first particle to the last moving particle
    its pairs write to (cell-sorted, so a short range past the chunk's own).  The
    chunks' ranges are found in parallel (``base[ch + 1]`` holds a chunk's row count
    until the sum)."""
    base[0] = 0
    for ch in prange(bounds.shape[0] - 1):
        if bounds[ch] == bounds[ch + 1]:
            lo[ch] = 0
            base[ch + 1] = 0
            continue
        first = moving[bounds[ch]]
        last = moving[bounds[ch + 1] - 1]
        for k in range(hoff[bounds[ch]], hoff[bounds[ch + 1]]):
            j = hnbr[k]
            if kind[j] != BOUNDARY and j > last:
                last = j
        lo[ch] = first
        base[ch + 1] = last - first + 1
    for ch in range(bounds.shape[0] - 1):
        base[ch + 1] += base[ch]


class HalfPairs:
    """Each moving pair once: the pass for particle i walks the entries of its Verlet
    list with j > i among moving particles, and every fixed wall particle (walls get no
    force).  ``off`` (CSR over ``moving``), ``nbr``; the moving particles are cut into
    ``PAIR_CHUNKS`` runs of about equal entries (``bounds``), and chunk ``ch`` adds
    what its pairs give to j into its own rows ``base[ch]:base[ch+1]`` of ``buf``
    (force) and ``dbuf`` (density rate), row ``base[ch] + j - lo[ch]``.  No two
    chunks write one row, so the loops need no atomics, and the rows are summed in
    chunk order: the result does not depend on the thread count.  ``forces`` keeps
    each list's pairs inside rc in ``near_j`` (at the list's own offset) before it
    evaluates them; with ``record`` it also notes their kernel gradients in
    ``near_dwr`` and their number in ``near_n`` for ``density_rate``."""

    __slots__ = ("kind", "moving", "off", "nbr", "bounds", "lo", "base", "buf", "dbuf", "record", "near_j", "near_dwr",
                 "near_n")

    def __init__(self, kind, off, nbr, moving, record, chunks=PAIR_CHUNKS):
        # the passes read the kinds these rows were laid out for: a kind changed in place
        # since (not through ``Simulation.particles`` or ``invalidate``) must not send a
        # partner's share outside its chunk's rows
        self.kind = kind.copy()
        self.moving = moving
        nm = moving.shape[0]
        # the chunk rows are laid out for exactly these particles in ascending order: any
        # other set would map a partner outside its chunk's rows
        if nm and (np.any(np.diff(moving) <= 0) or np.any(kind[moving] == BOUNDARY)
                   or nm != int(np.count_nonzero(kind != BOUNDARY))):
            raise ValueError("force_pairs needs the moving particles (kind != BOUNDARY) in ascending order, "
                             "as active_sets gives them")
        cnt = np.empty(nm, dtype=np.int64)
        _count_half(kind, off, nbr, moving, cnt)
        self.off = np.zeros(nm + 1, dtype=np.int64)
        np.cumsum(cnt, out=self.off[1:])
        total = int(self.off[-1])
        self.nbr = np.empty(max(total, 1), dtype=np.int32)
        _fill_half(kind, off, nbr, moving, self.off, self.nbr)
        # equal entries per chunk: a particle's work is its entry count
        targets = np.arange(chunks + 1) * (total / chunks)
        self.bounds = np.minimum(np.searchsorted(self.off, targets, side="left"), nm).astype(np.int64)
        self.bounds[0], self.bounds[-1] = 0, nm
        self.lo = np.zeros(chunks, dtype=np.int64)
        self.base = np.zeros(chunks + 1, dtype=np.int64)
        _chunk_rows(kind, moving, self.off, self.nbr, self.bounds, self.lo, self.base)
        rows = max(int(self.base[-1]), 1)
        self.buf = np.empty((rows, 3), dtype=np.float64)
        self.record = bool(record)
        self.dbuf = np.empty((rows if record else 1, 2), dtype=np.float64)
        # the force pass compacts each list's entries inside rc here (kept for the
        # density-rate pass when ``record``)
        self.near_j = np.empty(max(total, 1), dtype=np.int32)
        self.near_dwr = np.empty(max(total, 1) if record else 1, dtype=np.float64)
        self.near_n = np.zeros(max(nm, 1) if record else 1, dtype=np.int64)


def force_pairs(kind, off, nbr, moving, record):
    """The pairs ``forces`` and ``density_rate`` walk, from the Verlet lists
    (``build_lists``) of the moving particles ``moving``: each pair once
    (``HalfPairs``).  ``record``: the force pass notes the pairs inside rc for the
    density-rate pass (continuity schemes)."""
    return HalfPairs(kind, off, nbr, moving, record)


def active_sets(kind, off):
    """Index arrays of the particles each loop updates: fluid; fluid and buffer
    (everything that moves); walls and buffer with moving neighbours."""
    return (np.nonzero(kind == FLUID)[0], np.nonzero(kind != BOUNDARY)[0],
            np.nonzero((kind != FLUID) & (off[1:] > off[:-1]))[0])


def copy(a):
    return a.copy()


def constant_array(a):
    """A float array the loops read and never write, in this backend's memory."""
    return np.ascontiguousarray(a, dtype=np.float64)


# ---------------------------------------------------------------------------
# open boundaries (``sph.open_boundaries``)
def select_in_slab(pos, kind, which, point, normal, s_lo, s_hi, axis, half_width, strict=False):
    """Indices (ascending) of the particles of kind ``which`` with ``s = (x - point) . normal``
    in [s_lo, s_hi) -- (s_lo, s_hi) if ``strict`` -- and ``|(x - point) . axis| <= half_width``."""
    sel = np.nonzero(kind == which)[0]
    d = pos[sel] - point
    s = d @ normal
    ok = (s > s_lo) if strict else (s >= s_lo)
    return sel[ok & (s < s_hi) & (np.abs(d @ axis) <= half_width)]


def take(a, idx):
    """``a[idx]`` as a host array."""
    return a[idx]


def convert(state, idx, kind, vel):
    """Particles ``idx`` become ``kind`` and move at ``vel``."""
    state.kind[idx] = kind
    state.vel[idx] = vel


def remove(state, idx):
    keep = np.ones(state.n, dtype=bool)
    keep[idx] = False
    state.keep(keep)


def reciprocal(a):
    return 1.0 / a
