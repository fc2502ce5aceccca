"""Fixed boundary particles.

Wall particles sit on the lattice continued beyond the fluid (so the wall
surface lies half a spacing outside the last fluid row), in
``layers(rc, dx) = ceil(rc/dx)`` layers so that a fluid particle touching the
wall has a full kernel support.  They never move and their velocity is zero
(emitter buffer particles are treated the same way but move at a prescribed
velocity).  Every evaluation they receive a pressure from the fluid around
them:

* ``EQ11`` (the paper, eq. 11, after Zheng et al. 2009):
  ``P_w = sum_f P_f (rc - r_wf) / sum_f (rc - r_wf)`` over fluid neighbours
  within the support radius ``rc`` (the paper's ``h``).
* ``EQ11_ADAMI`` -- the same weights plus the hydrostatic/acceleration term
  of Adami, Hu & Adams (2012, eq. 27):
  ``P_w = sum_f [P_f + rho_f (g - a_w).(x_w - x_f)] w_wf / sum_f w_wf``.
  Without this term a wall particle ``d`` below the fluid gets the pressure of
  the fluid above it, lower by ``rho0 g d``; the fluid then has to compress
  extra against the floor to hold itself up, and the pressure profile near a
  wall is wrong by that amount.
* ``ADAMI``: the Adami term with kernel weights ``W(r_wf)`` instead of
  ``rc - r_wf`` (Adami et al.'s original weighting).

The wall density used in the momentum equation comes from the inverse
equation of state, ``rho_w = rho(P_w)`` (Adami et al. 2012).  A wall particle
without fluid neighbours gets ``P_w = 0``, ``rho_w = rho0``.

A wall pushes and never pulls: the fluid pressures a wall particle (or an emitter's
buffer particle, which takes its pressure the same way) interpolates are taken as 0
where they are negative (fluid in tension), before the Adami term is
added; that term still carries the hydrostatic pressure on past the water's surface
(negative for a wall particle above it, as at rest).  Fluid in tension after an impact
(a 4 m^3/s inrush falling 1.25 m at a roadway's dead end) otherwise gave its walls a
negative pressure that drew particles into them and through the floor within 2.5 s;
with the floor the same run holds (``tests/test_sph_wall_pressure.py``).  Flooring the
wall's pressure itself instead (PySPH's Hughes-Graham walls floor the wall density at
rho0) held the inrush too but set a resting 3D tank moving, its kinetic energy 12 x
higher at its peak.

Wall friction.  By default the scheme's artificial viscosity acts between fluid
and wall particles as between fluid particles; at a wall (velocity 0) it is a
shear stress of numerical origin, proportional to ``alpha c0 h``.  Walls of a
stated roughness (``Simulation(wall_manning_n=n)``: rock, with the network's
Manning n) take no artificial viscosity; instead the fluid near them feels the
shear stress of a fully rough wall, ``tau_w = rho C_f |u_t| u_t``:

* ``C_f = (kappa / ln(30 y_ref / k_s))^2`` (the rough-wall log law evaluated at
  the first fluid row, ``y_ref = dx/2``), ``k_s = (21.1 n)^6`` m (Strickler's
  ``n = k_s^(1/6) / 21.1``), ``kappa = 0.41``; capped at ``(kappa / LOG_MIN)^2 = 0.042``,
  where the first row lies within the roughness (see ``LOG_MIN``);
* ``u_t``: the particle's velocity less its component along the wall normal,
  ``n_i = -sum_j grad W_ij / |sum_j grad W_ij|`` over its wall neighbours;
* how much wall a particle covers, ``omega_i`` (in wall patches of ``dx^(d-1)``): the
  acceleration is ``a_i = -(C_f / dx) omega_i |u_t| u_t``, i.e. ``tau_w`` on each patch.

The covered wall is read per pair, so that it does not depend on how high above the
wall the particle rides (``wall_cover``).  Every wall particle knows the normal of the
wall's face nearest to it and its depth below that face (``Particles.wall_normal``,
``wall_depth``, from the shape's signed distance: ``sph.geometry.wall_feet``); from
them, a fluid particle's height ``h`` above that wall particle's face plane.  A neighbour contributes
``W_ij phi(h) / S(h)``, ``S(h)`` the kernel sum over a flat wall lattice seen from
height ``h`` (``flat_wall_sum``), so that above any flat wall the contributions add
up to ``phi(h)`` whatever ``h`` is, and at a corner to about one patch of each wall
(0.93 + 0.93 half a spacing from both).
``phi = 1`` up to ``FRICTION_FULL`` spacings above the face, falling linearly to 0 at
``FRICTION_REACH``: the first fluid row takes the wall's whole stress, the second (1.5
spacings up on the start lattice) none.  Each particle takes its own ``phi``: nothing makes
the particles over one patch add up to one patch.  A column of rows a spacing apart takes
one patch while its first row lies 0.45-1.05 dx up; were the first row of a stream two or
more rows deep pressed below 0.45 dx, the second would take ``phi(h + 1)`` as well (a
five-row slab lowered to 0.3 / 0.2 / 0.1 dx takes 1.37 / 1.62 / 1.87 x the stress).  The
uniform-flow roadways never showed it: films sink to 0.1-0.4 dx but are one particle deep,
and streams a row or more deep kept their first row at 0.5-0.9 dx.  Not handled either:
wall particles on a 90-degree ridge of the rock (equally near two faces) take the
bisector of the two faces as their face, and a particle pressed through the face plane
(h < 0, rare) is read at h = 0, where it covers up to 1.4 patches.  A roof (a face turned
down) counts as floor, so a sparse particle against it has its stress divided by the
coverage too (up to 10 x); making it side wall also changes the faces of a sloped piece that
turn slightly down (cosines 0.002-0.024, 527 of the fork patch's 9,436 wall particles) and,
through that small change, moved the fork's hybrid split by 0.016 (docs/hybrid.md): not done
before the study could be rerun.

The law this replaces distributed the stress by the kernel sum itself,
``sum_j W_ij``, calibrated on the start lattice (first row half a spacing up).  That
sum falls steeply with height (``S(0.68 dx) / S(0.5 dx) = 0.72``, ``S(0.24 dx) /
S(0.5 dx) = 1.5`` at Wendland C2, rc = 3 dx), and flowing water does not keep the
start lattice's heights: in a straight roadway at uniform flow (``benchmarks/
sph_uniform_flow.py``, dx 0.25 m) a stream 1.2 particles deep rode in one layer
0.5-0.9 dx above the floor (mean 0.68 dx) and ran 11 % under Manning's normal depth,
while a film half a particle deep sank to 0.1-0.4 dx (mean 0.24 dx) and ran 10 % over.

A stream under a particle or two deep is different from a deep one in two ways, and
the law follows each (``film_sums``):

* the particle is the whole water column above its patch of wall, so the stress is
  the depth-averaged one, Manning's ``tau = rho g n^2 |u| u / y^(1/3)`` at the water's
  depth ``y`` (the mine's n means exactly this), not the log law's at ``dx/2``;
* a film thinner than a particle is carried by particles spread over the floor with
  gaps (a 0.15 m stream at dx 0.25 m covers 59 % of the floor), and each of them
  must take the stress of the floor it covers, ``dx^(d-1) / phi`` rather than
  ``dx^(d-1)``, ``phi = y / dx`` the coverage.  This holds for the floor (faces whose
  normal is along gravity: the part ``cos^2`` of each pair) and not for side walls:
  a film ``y`` deep wets a side wall ``y`` high, and the particles beside it, ``phi /
  dx`` of them per unit length, take one patch each.

The depth seen by a particle comes from its fluid neighbours within rc,
``s_i = sum_(j != i) V_j (1 - r_ij^2 / rc^2)`` (``film_weight``), against the same sum
over one full lattice row, ``y / dx = s_i / (s_row V_0)`` (``V_0`` a particle's volume on
the start lattice, dx^d for continuity masses; ``s_row`` = 12.9 in 3D, 2.89
in 2D at rc = 3 dx).  Up to one row the coefficient is ``max(C_f(log), g n^2 / y^(1/3))``
and the floor's part is divided by the coverage ``y / dx`` (not below ``FILM_MIN``); from
one row to the deep lattice's sum (``s_deep / s_row`` = 2.18 in 3D, 2.73 in 2D) it goes
linearly to the log law's.  Measured in a straight roadway at uniform flow:
docs/sph.md, "Rough walls in uniform flow".

Without artificial viscosity at the walls the wall pressure alone stops fluid
running into a wall: its normal damping, as well as its shear, is gone there.
The study's jets against the far wall of a T ran stably (docs/hybrid.md), but
that damping is not replaced.
"""
from __future__ import annotations

import math

from numba import njit

from sph.kernels import w as kernel_w
from sph.kernels import w_s as kernel_w_s

EQ11 = 0
EQ11_ADAMI = 1
ADAMI = 2

NAMES = {"eq11": EQ11, "eq11_adami": EQ11_ADAMI, "adami": ADAMI}


def layers(rc: float, dx: float) -> int:
    """Wall layers that fill the kernel support of a fluid particle at the wall."""
    return int(math.ceil(rc / dx - 1e-9))


@njit(cache=True, inline="always")
def wall_weight(mode, kid, r, rc, dim):
    if mode == ADAMI:
        return kernel_w(kid, r, rc, dim)
    return rc - r


KARMAN = 0.41
#: ln(30 y / k_s) is not taken below this: the first fluid row then lies inside the
#: roughness elements, where the log law does not hold (C_f <= (kappa / 2)^2 = 0.042).
#: With y = dx/2 that is every n above 0.042 at dx = 0.25 m, above 0.032 at 0.05 m: rougher
#: walls than that all exert the same stress.
LOG_MIN = 2.0
#: Strickler's constant (SI): n = k_s^(1/6) / STRICKLER
STRICKLER = 21.1


def strickler_roughness(manning_n: float) -> float:
    """Equivalent sand roughness k_s (m) of a Manning n (s m^-1/3): Strickler's
    ``n = k_s^(1/6) / 21.1`` (SI units).  n = 0.03 (rock) gives 0.064 m, 0.010
    (glass, planed timber) 8.8e-5 m."""
    return (STRICKLER * manning_n) ** 6


def skin_friction(manning_n: float, y_ref: float) -> float:
    """Skin-friction coefficient ``C_f = tau_w / (rho u^2)`` of a fully rough wall of
    Manning n, for the velocity at ``y_ref`` (m) from it: the rough-wall log law
    ``u / u* = ln(30 y / k_s) / kappa``.  0 for n = 0 (a frictionless wall)."""
    if manning_n == 0.0:
        return 0.0
    # ln(30 y / k_s) in log space: k_s = (21.1 n)^6 underflows to 0 below n ~ 5e-56
    ln = max(math.log(30.0 * y_ref) - 6.0 * math.log(STRICKLER * manning_n), LOG_MIN)
    return (KARMAN / ln) ** 2


#: the thinnest film (in spacings) the friction law resolves: a lone particle on a wall
#: counts as a film a tenth of a spacing deep (its friction then 10 x that of a full row,
#: times Manning's depth factor 10^(1/3))
FILM_MIN = 0.1


def manning_friction(manning_n: float, depth: float, g: float) -> float:
    """Skin-friction coefficient ``C_f = g n^2 / y^(1/3)`` of Manning's formula for a
    stream of depth (hydraulic radius) ``y`` (m): ``tau = rho C_f |U| U`` with the
    depth-mean velocity U."""
    return g * manning_n * manning_n / depth ** (1.0 / 3.0)


@njit(cache=True, inline="always")
def film_weight(r2, rc2):
    """Weight of a fluid neighbour at distance^2 ``r2`` in the sum that tells a particle
    how deep the water around it is: ``1 - r^2 / rc^2``.  Flatter than the kernel, so
    the sum follows the number of neighbours within rc, not how near the nearest are:
    over a sparse film it reads the coverage (a square lattice of half the particles
    reads 0.45 of a row, a random one 0.55; the kernel itself: 0.35 and 0.66)."""
    return 1.0 - r2 / rc2


def _row_offsets(rc: float, dim: int):
    """``(reach, squared in-row distances)`` of the points of one lattice row (spacing 1)
    within ``reach = ceil(rc)`` of a point of it along each axis: a plane in 3D, a line
    in 2D (the x-z plane's rows run along x)."""
    import numpy as np
    reach = int(math.ceil(rc))
    t = np.arange(-reach, reach + 1, dtype=float)
    plane = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2) if dim == 3 else t.reshape(-1, 1)
    return reach, (plane ** 2).sum(axis=1)


def film_sums(rc_over_dx: float, dim: int) -> tuple[float, float]:
    """``(s_row, s_deep / s_row)``: for a particle of the first fluid row over a flat
    wall lattice (spacing 1, volumes 1), its fluid neighbours' ``film_weight`` sum over
    its own row (one full row: a stream one spacing deep), and over a lattice deeper than
    the support, as a multiple of the former.  At rc = 3 dx: (12.9, 2.18) in 3D,
    (2.89, 2.73) in 2D."""
    import numpy as np
    rc = float(rc_over_dx)
    reach, h2 = _row_offsets(rc, dim)
    sums = []
    for k in range(reach + 1):
        r2 = h2 + k * k
        r2 = r2[(r2 > 0) & (r2 < rc * rc)]
        sums.append(float(np.sum(1.0 - r2 / (rc * rc))))
    # rc <= dx: no neighbour within rc, no depth to read (simulation.wall_friction refuses it)
    return sums[0], (sum(sums) / sums[0] if sums[0] > 0 else 0.0)


#: the first fluid row takes the whole wall stress up to this height above the face
#: (spacings); the law's share falls linearly from there to 0 at FRICTION_REACH, below
#: the second row of the start lattice (1.5 spacings up)
FRICTION_FULL = 1.05
FRICTION_REACH = 1.45
#: points of the tabulated per-pair normalisation (``friction_table``): linear
#: interpolation on it is within 6e-4 of the exact normalisation up to 0.9 dx, 1e-3 at 1.0 dx and
#: 2.6e-3 at the kink of ``layer_share`` (FRICTION_FULL)
FRICTION_TABLE = 48


def flat_wall_sum(kid: int, rc_over_dx: float, dim: int, height: float, n_layers: int) -> float:
    """``S(h)``: the kernel sum ``sum_j W(r_ij)`` (spacing 1) over a flat wall lattice of
    ``n_layers`` layers at depths ``(l + 1/2)`` below its face, seen from ``height``
    above the face, directly over a lattice point (the sum changes by under 0.2 % with
    the lateral offset at rc = 3 dx).  Wendland C2 at rc = 3 dx, 3D: 0.446 / 0.250 /
    0.087 at 0.1 / 0.5 / 1.0 spacings."""
    import numpy as np
    rc = float(rc_over_dx)
    _, h2 = _row_offsets(rc, dim)
    total = 0.0
    for l in range(n_layers):
        dz = height + l + 0.5
        for r in np.sqrt(h2 + dz * dz):
            if r < rc:
                total += kernel_w(kid, float(r), rc, dim)
    return total


def layer_share(height: float) -> float:
    """``phi(h)``: the share of a wall's stress a fluid particle ``h`` spacings above
    the wall's face takes (1 up to ``FRICTION_FULL``, 0 from ``FRICTION_REACH``)."""
    if height <= FRICTION_FULL:
        return 1.0
    if height >= FRICTION_REACH:
        return 0.0
    return (FRICTION_REACH - height) / (FRICTION_REACH - FRICTION_FULL)


#: ``friction_table`` holds ``S(h)`` at no less than ``S(dx/2)`` over this: a kernel whose
#: wall sum falls to almost nothing within FRICTION_REACH (the paper's spiky kernel at
#: rc = 2 dx: 1e-5 at 1.45 spacings, 0 at 1.5) would otherwise weigh the few wall particles
#: still in reach of a particle off a flat wall (at a corner) without bound.  Wendland C2 at rc = 3 dx never reaches it
#: (S(1.45 dx) = S(dx/2) / 12.4)
FRICTION_WEIGHT_MAX = 16.0


def friction_table(kid: int, rc_over_dx: float, dim: int, dx: float):
    """``phi(h) / S(h)`` (m^d, the physical kernel sum being ``S / dx^d``) at
    ``h = k FRICTION_REACH dx / (FRICTION_TABLE - 1)``, k = 0 .. FRICTION_TABLE - 1:
    the per-pair weight of ``wall_cover`` over the wall's kernel value (``S`` not below
    ``S(dx/2) / FRICTION_WEIGHT_MAX``)."""
    import numpy as np
    n_layers = layers(rc_over_dx, 1.0)
    s_min = flat_wall_sum(kid, rc_over_dx, dim, 0.5, n_layers) / FRICTION_WEIGHT_MAX
    out = np.empty(FRICTION_TABLE)
    for k in range(FRICTION_TABLE):
        h = k * FRICTION_REACH / (FRICTION_TABLE - 1)
        out[k] = layer_share(h) / max(flat_wall_sum(kid, rc_over_dx, dim, h, n_layers), s_min) * dx ** dim
    return out


@njit(cache=True, inline="always")
def wall_cover(wall_law, table, kid, r, rc, sk, dx, dy, dz, nx, ny, nz, depth, gx, gy, gz, inv_g):
    """What wall particle j (unit face normal ``(nx, ny, nz)`` towards the void, ``depth``
    (m) below the face: ``Particles.wall_normal``, ``wall_depth``) adds to the wall fluid
    particle i covers, as ``(floor part, side part)`` in patches of ``dx^(d-1)``:
    ``W_ij phi(h) / S(h)``, ``h`` the height of i above j's face plane (``(dx, dy, dz) =
    x_i - x_j``, ``r`` its length; ``sk`` the kernel's constant), split by the face's angle
    to gravity: ``cos^2`` is floor, the rest side (``inv_g`` = 1 / |g|, 0 without
    gravity: all side).  A roof, a face turned down, counts as floor too, so that a film's
    coverage divides its stress as well: not fixed, see the module's "Wall friction".
    ``wall_law[5]``: the table's points per metre of height (``simulation.wall_friction``);
    ``table``: ``friction_table``.  A wall particle of depth 0 has no known face and adds
    nothing."""
    if depth <= 0.0:
        return 0.0, 0.0
    x = (dx * nx + dy * ny + dz * nz - depth) * wall_law[5]
    if x < 0.0:          # within the face (rare: a particle pressed into the wall)
        x = 0.0
    k = int(x)
    if k >= FRICTION_TABLE - 1:
        return 0.0, 0.0
    q = kernel_w_s(kid, r, rc, sk) * (table[k] + (x - k) * (table[k + 1] - table[k]))
    c = (nx * gx + ny * gy + nz * gz) * inv_g
    c2 = c * c
    return q * c2, q * (1.0 - c2)


def wall_id(name) -> int:
    if isinstance(name, int):
        return name
    try:
        return NAMES[name.lower()]
    except KeyError:
        raise ValueError(f"unknown wall treatment {name!r}; choose one of {sorted(NAMES)}") from None
