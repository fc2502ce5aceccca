"""Equations of state and pairwise terms as small ``@njit`` functions.

Every pairwise function takes scalars only, so the CPU loops in
``sph.backends.cpu`` and a later CUDA port call the same code.  Notation:
``i`` the particle being updated, ``j`` a neighbour, ``x_ij = x_i - x_j``,
``v_ij = v_i - v_j``, ``r = |x_ij|``, ``dwr = (dW/dr)/r`` so that
``grad_i W_ij = dwr * x_ij``.

Equations of state (``c0`` is the artificial sound speed):

* ``LINEAR`` (the paper, Desbrun & Gascuel 1996): ``p = k (rho - rho0)``,
  ``k = rho0 c0^2``.
* ``TAIT`` (Monaghan 1994; Batchelor): ``p = B ((rho/rho0)^gamma - 1)``,
  ``B = rho0 c0^2 / gamma``, ``gamma = 7``.

Pressure gradient (both symmetric in i, j, so momentum is conserved pairwise):

* ``PG_MEAN`` (the paper, eq. 6, Müller et al. 2003): ``a_i -= sum_j m_j
  (p_i + p_j) / (2 rho_i rho_j) grad W``.
* ``PG_MONAGHAN``: ``a_i -= sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W``
  (variationally consistent with summation density; conserves energy).

Viscosity: the physical viscosity of water (mu = 1e-3 Pa s) is correct but at
any practical particle spacing its effect is orders of magnitude below the
numerical noise of WCSPH; what keeps a weakly-compressible scheme stable is
artificial viscosity (Monaghan 1992) ``Pi_ij = -alpha c0 h (v_ij.x_ij) /
((r^2 + 0.01 h^2) rho_bar)`` for approaching pairs, which acts like an
effective kinematic viscosity ``nu ~ alpha h c0 / 8`` (3D) or ``/ (2 (d+2))``.
Laminar terms: ``LAM_MULLER`` (paper eq. 7, the viscosity-kernel Laplacian)
and ``LAM_MORRIS`` (Morris et al. 1997, usable with any kernel).

Density diffusion (delta-SPH): the Molteni & Colagrossi (2009) term
``D_i = 2 delta h c0 sum_j psi_ij (-x_ij . grad_i W_ij)/r^2 V_j`` with the
hydrostatic correction of Fourtakas et al. (2019): ``psi_ij = (rho_j - rho_i)
- (rho_j^H - rho_i^H)``, ``rho_j^H - rho_i^H = rho0 g (z_i - z_j)/c0^2``.
Without the correction the plain term diffuses the hydrostatic density
gradient and a tank drifts over tens of seconds; with it a hydrostatic field
is an exact steady state of the diffusion term.
"""
from __future__ import annotations

import math

from numba import njit

LINEAR = 0
TAIT = 1

PG_MEAN = 0
PG_MONAGHAN = 1

LAM_NONE = 0
LAM_MULLER = 1
LAM_MORRIS = 2

TAIT_GAMMA = 7.0   # elastic_energy expands (1 + d)^(gamma - 1) for this value


@njit(cache=True, inline="always", error_model="numpy")
def eos(eos_id, rho, rho0, c0):
    if eos_id == LINEAR:
        return rho0 * c0 * c0 * (rho - rho0)
    b = rho0 * c0 * c0 / TAIT_GAMMA
    return b * ((rho / rho0) ** TAIT_GAMMA - 1.0)


@njit(cache=True, inline="always", error_model="numpy")
def rho_from_p(eos_id, p, rho0, c0):
    """Inverse of ``eos`` (used to give wall particles a density from their pressure)."""
    if eos_id == LINEAR:
        return rho0 + p / (rho0 * c0 * c0)
    b = rho0 * c0 * c0 / TAIT_GAMMA
    x = 1.0 + p / b
    if x < 1e-6:
        x = 1e-6
    return rho0 * x ** (1.0 / TAIT_GAMMA)


@njit(cache=True, inline="always", error_model="numpy")
def elastic_energy(eos_id, rho, rho0, c0, p_floor):
    """Specific elastic energy e(rho) = int_{rho0}^{rho} max(p, p_floor)/rho'^2 drho'
    (J/kg); with ``p_floor = 0`` (clipped EOS) an expanded particle stores none."""
    if p_floor >= 0.0 and rho < rho0:
        return 0.0
    # in the compression d = rho/rho0 - 1 (~1e-3 in a weakly compressible run) both
    # closed forms are differences of O(1) terms that cancel to O(d^2): evaluated as
    # written they lose six digits, and rounding-level changes of the state moved a
    # tank's elastic energy by 1e-5 of itself.  Written in d, nothing cancels.
    d = (rho - rho0) / rho0
    if eos_id == LINEAR:
        # log(1 + d) - d / (1 + d) = sum_{k>=2} (-1)^k (k - 1) d^k / k
        k = rho0 * c0 * c0
        if abs(d) < 0.05:
            s = 0.0
            t = d * d
            for n in range(2, 16):
                s += (n - 1.0) / n * t
                t *= -d
            return k * s
        return k * (math.log1p(d) - d / (1.0 + d))
    b = rho0 * c0 * c0 / TAIT_GAMMA
    # gamma = 7: ((1 + d)^6 - 1) / 6 + 1 / (1 + d) - 1, the binomial expanded
    d2 = d * d
    f = d2 / (1.0 + d) + d2 * (2.5 + d * (10.0 / 3.0 + d * (2.5 + d * (1.0 + d / 6.0))))
    return b * f / rho0


@njit(cache=True, inline="always", error_model="numpy")
def pressure_coef(pg, pi, pj, rhoi, rhoj):
    """``C`` with ``a_i -= m_j * C * grad_i W_ij``."""
    if pg == PG_MEAN:
        return 0.5 * (pi + pj) / (rhoi * rhoj)
    return pi / (rhoi * rhoi) + pj / (rhoj * rhoj)


@njit(cache=True, inline="always", error_model="numpy")
def artificial_viscosity(alpha, c0, h, vdotx, r2, rhoi, rhoj):
    """Monaghan (1992) ``Pi_ij`` (>= 0 for approaching pairs, else 0); ``a_i -= m_j Pi_ij grad W``."""
    if vdotx >= 0.0:
        return 0.0
    mu = h * vdotx / (r2 + 0.01 * h * h)
    return -alpha * c0 * mu / (0.5 * (rhoi + rhoj))


@njit(cache=True, inline="always", error_model="numpy")
def morris_coef(mu, dwr, r2, h, rhoi, rhoj):
    """Morris et al. (1997) laminar term: ``a_i += m_j * coef * v_ij`` with
    ``coef = 2 mu (x_ij . grad W)/(rho_i rho_j (r^2 + 0.01 h^2))`` (<= 0)."""
    return 2.0 * mu * dwr * r2 / (rhoi * rhoj * (r2 + 0.01 * h * h))


@njit(cache=True, inline="always", error_model="numpy")
def delta_term(delta, h, c0, rhoi, rhoj, zi, zj, rho0, gz, dwr, r2, vj):
    """Density diffusion contribution of j to d rho_i/dt (Fourtakas-corrected).

    ``gz`` is the (negative) vertical gravity component."""
    rho_h = rho0 * (-gz) * (zi - zj) / (c0 * c0)
    psi = (rhoj - rhoi) - rho_h
    # -x_ij . grad W = -dwr r^2 ; divided by r^2 -> -dwr
    return 2.0 * delta * h * c0 * psi * (-dwr) * r2 / (r2 + 0.01 * h * h) * vj
