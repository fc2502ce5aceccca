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
  ``n = k_s^(1/6) / 21.1``), ``kappa = 0.41``;
* ``u_t``: the particle's velocity less its component along the wall normal,
  ``n_i = -sum_j grad W_ij / |sum_j grad W_ij|`` over its wall neighbours;
* distributed by the kernel: ``a_i = -(C_f V_w / L_w) (sum_j W_ij) |u_t| u_t``
  with ``V_w = dx^d`` and ``L_w`` the sum over the fluid rows above a flat wall
  lattice of ``sum_j V_w W_ij`` times ``dx`` (``wall_contact_length``), so that
  the fluid above a flat wall receives ``tau_w`` per unit area in all.  A film one
  row deep receives 92.8 % (2D) or 93.9 % (3D) of it (the first row's share of ``L_w``).
* ``C_f`` is capped at ``(kappa / LOG_MIN)^2 = 0.042``, where the first row lies within
  the roughness (see ``LOG_MIN``).

That log law is right for a stream several particles deep.  A stream under a particle
or two deep is different in two ways, and the law follows each (``film_sums``):

* the particle is the whole water column above its patch of wall, so the stress is
  the depth-averaged one, Manning's ``tau = rho g n^2 |u| u / y^(1/3)`` at the water's
  depth ``y`` (the mine's n means exactly this), not the log law's at ``dx/2``;
* a film thinner than a particle is carried by particles spread over the wall with
  gaps (a 0.15 m stream at dx 0.25 m covers 59 % of the floor), and each of them
  must take the stress of the wall it covers, ``dx^(d-1) / phi`` rather than
  ``dx^(d-1)``, ``phi = y / dx`` the coverage.

The depth seen by a particle comes from its fluid neighbours within rc,
``s_i = sum_(j != i) V_j (1 - r_ij^2 / rc^2)`` (``film_weight``), against the same sum
over one full lattice row, ``y / dx = s_i / (s_row V_0)`` (``V_0`` a particle's volume on
the start lattice, dx^d for continuity masses; ``s_row`` = 12.9 in 3D, 2.89
in 2D at rc = 3 dx).  Up to one row the coefficient is ``max(C_f(log), g n^2 / y^(1/3))``
and the friction is divided by the coverage ``y / dx`` (not below ``FILM_MIN``); from one
row to the deep lattice's sum (``s_deep / s_row`` = 2.18 in 3D, 2.73 in 2D) it goes
linearly to the log law's.  Measured in a straight roadway at uniform flow
(docs/sph.md, "Rough walls in uniform flow", dx 0.25 m): the log law alone ran 22 %
under Manning's normal depth of 0.19 m (n read 0.020 for 0.030); with the film terms
the depths of 0.5-4 m^3/s streams, half a particle to 1.8 particles deep, lie within
-12 % and +11 % of Manning's (n read 0.025-0.035).

Without artificial viscosity at the walls the wall pressure alone stops fluid
running into a wall: its normal damping, as well as its shear, is gone there.
The study's jets against the far wall of a T ran stably (docs/hybrid.md), but
that damping is not replaced.
"""
from __future__ import annotations

import math

from numba import njit

from sph.kernels import w as kernel_w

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


def film_sums(rc_over_dx: float, dim: int) -> tuple[float, float]:
    """``(s_row, s_deep / s_row)``: for a particle of the first fluid row over a flat
    wall lattice (spacing 1, volumes 1), its fluid neighbours' ``film_weight`` sum over
    its own row (one full row: a stream one spacing deep), and over a lattice deeper than
    the support, as a multiple of the former.  At rc = 3 dx: (12.9, 2.18) in 3D,
    (2.89, 2.73) in 2D."""
    import numpy as np
    rc = float(rc_over_dx)
    reach = int(math.ceil(rc))
    t = np.arange(-reach, reach + 1, dtype=float)
    plane = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2) if dim == 3 else t.reshape(-1, 1)
    h2 = (plane ** 2).sum(axis=1)
    sums = []
    for k in range(reach + 1):
        r2 = h2 + k * k
        r2 = r2[(r2 > 0) & (r2 < rc * rc)]
        sums.append(float(np.sum(1.0 - r2 / (rc * rc))))
    # rc <= dx: no neighbour within rc, no depth to read (simulation.wall_friction refuses it)
    return sums[0], (sum(sums) / sums[0] if sums[0] > 0 else 0.0)


def wall_contact_length(kid: int, rc_over_dx: float, dim: int) -> float:
    """``L_w / dx``: the sum over the fluid rows at heights (k + 1/2) dx above a flat
    wall lattice (rows at -(l + 1/2) dx, ``layers`` deep, the spacing dx = 1) of each
    row's kernel sum over the wall, ``sum_j dx^d W_ij``.  Wendland C2 at rc = 3 dx:
    0.273 (2D), 0.267 (3D)."""
    import numpy as np
    rc = float(rc_over_dx)
    nl = layers(rc, 1.0)
    reach = int(math.ceil(rc))
    t = np.arange(-reach, reach + 1, dtype=float)
    plane = np.stack(np.meshgrid(t, t), -1).reshape(-1, 2) if dim == 3 else t.reshape(-1, 1)
    total = 0.0
    for k in range(nl):
        for l in range(nl):
            dz = (k + 0.5) + (l + 0.5)
            for r in np.sqrt((plane ** 2).sum(axis=1) + dz * dz):
                total += kernel_w(kid, float(r), rc, dim)
    return total


def wall_id(name) -> int:
    if isinstance(name, int):
        return name
    try:
        return NAMES[name.lower()]
    except KeyError:
        raise ValueError(f"unknown wall treatment {name!r}; choose one of {sorted(NAMES)}") from None
