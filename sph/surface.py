"""Free-surface detection by the renormalisation matrix (the seed paper's eq. 12-13,
after Marrone et al. 2010).

For a fluid particle i,

    L_i = sum_j V_j (x_j - x_i) (x) grad_i W(x_i - x_j),     B_i = L_i^-1   (eq. 12)

With a full kernel support ``L_i`` is the identity (the discrete first moment of the
kernel gradient); where the support is cut by the free surface one direction is
missing and the smallest eigenvalue of ``L_i`` drops: about 0.5 on a flat surface,
less at edges and corners, 0 for an isolated particle.  Eq. 13 puts i on the surface
when lambda_min <= 0.75.

The paper prints "the smallest eigenvalue of B_i" with B = L^-1; Marrone et al., whom
it cites, take the eigenvalue of the matrix before the inversion (the one that is 1
inside and tends to 0 at the surface); so do we.  We stop at the threshold (the
paper's rule) and do not add Marrone's second test (a scan cone for 0.2 < lambda <=
0.75).

Every particle kind takes part in the sums (wall and buffer particles complete the
support of fluid next to a wall: water on a floor is not "free" there), each with its
volume ``m / rho``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from sph import kernels as kn
from sph.neighbours import neighbour_lists
from sph.particles import FLUID

#: eq. 13: a fluid particle whose lambda_min is at or below this is on the free surface
SURFACE_THRESHOLD = 0.75


@njit(cache=True, inline="always")
def smallest_eigenvalue_sym3(a00, a01, a02, a11, a12, a22):
    """Smallest eigenvalue of a symmetric 3x3 matrix, closed form (Smith 1961):
    the eigenvalues are q + 2p cos(phi + 2 pi k / 3) with phi from det((A - qI)/p)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    if p1 == 0.0:
        return min(a00, min(a11, a22))
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1) / 6.0)
    if p == 0.0:
        return q
    b00 /= p
    b11 /= p
    b22 /= p
    b01 = a01 / p
    b02 = a02 / p
    b12 = a12 / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    return q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


@njit(cache=True, inline="always")
def smallest_eigenvalue_sym2(a00, a01, a11):
    m = 0.5 * (a00 + a11)
    d = 0.5 * (a00 - a11)
    return m - math.sqrt(d * d + a01 * a01)


@njit(cache=True, parallel=True)
def _lambda_min(pos, vol, targets, kid, rc, dim, off, nbr, out):
    s = kn.sigma(kid, rc, dim)
    for t in prange(targets.shape[0]):
        i = targets[t]
        l00 = 0.0
        l01 = 0.0
        l02 = 0.0
        l11 = 0.0
        l12 = 0.0
        l22 = 0.0
        for k in range(off[i], off[i + 1]):
            j = nbr[k]
            rx = pos[j, 0] - pos[i, 0]
            ry = pos[j, 1] - pos[i, 1]
            rz = pos[j, 2] - pos[i, 2]
            r = math.sqrt(rx * rx + ry * ry + rz * rz)
            if r >= rc or r == 0.0:
                continue
            # (x_j - x_i) (x) grad_i W = (x_j - x_i) (x) dwr (x_i - x_j) = -dwr r r^T
            f = -vol[j] * kn.dwr_s(kid, r, rc, s)
            l00 += f * rx * rx
            l01 += f * rx * ry
            l02 += f * rx * rz
            l11 += f * ry * ry
            l12 += f * ry * rz
            l22 += f * rz * rz
        if dim == 3:
            out[t] = smallest_eigenvalue_sym3(l00, l01, l02, l11, l12, l22)
        else:  # the x-z plane
            out[t] = smallest_eigenvalue_sym2(l00, l02, l22)


def renormalisation_lambda_min(pos, vol, dim, rc, kind=None, kernel="wendland", targets=None):
    """lambda_min of L_i (eq. 12) for the particles ``targets`` (default: every FLUID
    particle when ``kind`` is given, else all).  ``vol`` is each particle's volume
    (m^3; m^2 in 2D), ``rc`` the kernel support (m)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64).reshape(-1, 3)
    vol = np.ascontiguousarray(np.broadcast_to(np.asarray(vol, dtype=np.float64), (len(pos),)))
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    if not (math.isfinite(rc) and rc > 0):
        raise ValueError(f"kernel support rc must be positive, got {rc!r}")
    if targets is None:
        targets = np.nonzero(np.asarray(kind) == FLUID)[0] if kind is not None else np.arange(len(pos))
    targets = np.ascontiguousarray(targets, dtype=np.int64)
    out = np.zeros(len(targets))
    if len(pos) == 0 or len(targets) == 0:
        return out
    lo = pos.min(axis=0) - rc
    hi = pos.max(axis=0) + rc
    off, nbr = neighbour_lists(pos, rc, lo, hi, dim)
    _lambda_min(pos, vol, targets, kn.kernel_id(kernel), float(rc), dim, off, nbr, out)
    return out


def free_surface(pos, vol, dim, rc, kind=None, threshold=SURFACE_THRESHOLD, kernel="wendland"):
    """Boolean mask over all particles: True for the fluid particles on the free surface
    (lambda_min <= ``threshold``, eq. 13); wall and buffer particles are never surface.
    Returns ``(mask, lambda_min)``, lambda_min NaN for non-fluid particles."""
    if not (0.0 < threshold < 1.0):
        raise ValueError(f"surface threshold must lie in (0, 1), got {threshold!r}")
    n = len(pos)
    targets = np.nonzero(np.asarray(kind) == FLUID)[0] if kind is not None else np.arange(n)
    lam = np.full(n, np.nan)
    lam[targets] = renormalisation_lambda_min(pos, vol, dim, rc, kernel=kernel, targets=targets)
    mask = np.zeros(n, dtype=bool)
    mask[targets] = lam[targets] <= threshold
    return mask, lam


#: detection support / particle spacing: with Wendland C2 at 3 dx the lattice moment is
#: within 0.3 % of I (docs/sph.md); at the paper scheme's 2 dx it is a few % short, which
#: would move interior particles towards the threshold
DETECTION_RC_OVER_DX = 3.0


def simulation_surface(sim, threshold=SURFACE_THRESHOLD):
    """``free_surface`` of a ``sph.Simulation``'s current state (Wendland C2, rc = 3 dx,
    whatever the scheme's own kernel: the test is about the support, not the dynamics)."""
    pa = sim.particles
    return free_surface(pa.pos, pa.m / pa.rho, sim.dim, DETECTION_RC_OVER_DX * sim.dx, kind=pa.kind,
                        threshold=threshold)
