"""Volume-level relations of network volumes and flow geometry at faces (Numba).

V(eta) is the stored volume of a volume at water level eta, P(eta) = dV/deta its wet
plan area. The nested Newton solver (Casulli & Zanolli 2012) needs V split into two
non-decreasing convex parts, V = V1 - V2: V1 follows V up to the level of the largest
plan area (``peak``) and grows linearly beyond it; V2 = V1 - V takes up the shrinking
plan area of a closing roof.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from mines import sections

from .network import BOX, CELL, G, SHAFT, STORAGE

_jit = nb.njit(cache=True)


@_jit
def plan_width(shape, w, h, top, y):
    """dA/dy of a closed section (m): the free-surface width below the roof, 0 above it.
    At the floor (y = 0) it is the floor's width, the rate at which the first water
    spreads (the right-hand derivative: see ``part_volume_and_area``)."""
    if y < 0.0 or y >= h:
        return 0.0
    return sections.top_width(shape, w, h, top, y)


@_jit
def cell_volume_and_area(shape, w, h, top, z0, z1, dx, pslot, eta):
    """(V m^3, P m^2) of a roadway cell of length dx whose floor rises linearly from z0 to
    z1, with a slot of total plan area ``pslot`` above the roof."""
    dz = z1 - z0
    if dz <= 1e-9 * max(h, 1.0):
        y = eta - z0
        if y < 0.0:
            return 0.0, 0.0
        V = dx * sections.wetted_area(shape, w, h, top, y)
        P = dx * plan_width(shape, w, h, top, y)
        if y > h:
            V += pslot * (y - h)
            P += pslot
        return V, P
    ylo = eta - z0   # depth over the lowest floor point
    yhi = eta - z1
    if ylo <= 0.0:
        return 0.0, 0.0
    s = dx / dz
    V = s * (sections.area_integral(shape, w, h, top, ylo) - sections.area_integral(shape, w, h, top, yhi))
    P = s * (sections.wetted_area(shape, w, h, top, ylo) - sections.wetted_area(shape, w, h, top, yhi))
    # slot: a thin layer above the sloping roof line
    a = ylo - h
    if a > 0.0:
        b = yhi - h
        if b > 0.0:
            V += pslot * 0.5 * (a + b)
            P += pslot
        else:
            V += pslot / dz * 0.5 * a * a
            P += pslot / dz * a
    return V, P


@_jit
def storage_volume_and_area(tab_d, tab_a, k0, k1, y, slot):
    """(V, P) of a storage chamber: plan area linear in depth between table rows, a roof
    at the last row's depth and a slot of plan area ``slot`` above it. At the floor the
    area is the floor's (``part_volume_and_area``)."""
    if y < 0.0:
        return 0.0, 0.0
    V = 0.0
    for k in range(k0, k1 - 1):
        d0 = tab_d[k]
        d1 = tab_d[k + 1]
        a0 = tab_a[k]
        a1 = tab_a[k + 1]
        if y <= d1:
            at = a0 + (a1 - a0) * (y - d0) / (d1 - d0)
            V += 0.5 * (a0 + at) * (y - d0)
            return V, at
        V += 0.5 * (a0 + a1) * (d1 - d0)
    V += slot * (y - tab_d[k1 - 1])
    return V, slot


@_jit
def part_volume_and_area(kind, z0, z1, length, height, shape, w, top, slot, eta):
    """(V, P) of one part of a volume: a sloping roadway piece, a shaft piece or a chamber.

    At its floor a part with a level floor reports the plan area just above it (the
    right-hand derivative of V), not 0. A dry volume stands at its floor, and Newton's
    step from there with the left-hand 0 (regularised to DG_MIN) overshoots a rounding
    residue of water (2e-14 m^3 in a shaft junction) to 2e-5 m, whose return step lands
    back on the floor when the root lies closer to it than the level's rounding: a
    2-cycle that stopped a forecast (tests/test_floodnet_hard_cases.py). Any value in
    [left, right] is a subgradient of the convex V1, so the monotone convergence of the
    nested Newton is kept."""
    if kind == CELL:
        return cell_volume_and_area(shape, w, height, top, z0, z1, length, slot, eta)
    y = eta - z0
    if y < 0.0:
        return 0.0, 0.0
    if kind == SHAFT:
        afull = sections.full_area(shape, w, height, top)
        span = z1 - z0
        if y <= span:
            return afull * y, afull
        return afull * span + slot * (y - span), slot
    # BOX: plan area `length`, roof at `height`
    if y <= height:
        return length * y, length
    return length * height + slot * (y - height), slot


@nb.njit(cache=True, inline='always')
def volume_split(v, eta, vol):
    """(V, P, V1, P1) of volume v at level eta, with V = V1 - V2 split part by part into
    convex non-decreasing V1 and V2 (each part's plan area is unimodal in eta)."""
    (vkind, vz0, vp0, vp1, pkind, pz0, pz1, plen, pheight, pshape, pw, ptop, pslot, ppeak_eta, ppeak_V,
     ppeak_P, vtab0, vtab1, tab_d, tab_a, vslot, vfloor) = vol
    V = 0.0
    P = 0.0
    V1 = 0.0
    P1 = 0.0
    for p in range(vp0[v], vp1[v]):
        Vp, Pp = part_volume_and_area(pkind[p], pz0[p], pz1[p], plen[p], pheight[p], pshape[p], pw[p], ptop[p],
                                      pslot[p], eta)
        V += Vp
        P += Pp
        if eta <= ppeak_eta[p]:
            V1 += Vp
            P1 += Pp
        else:
            V1 += ppeak_V[p] + ppeak_P[p] * (eta - ppeak_eta[p])
            P1 += ppeak_P[p]
    if vkind[v] == STORAGE:
        k0 = vtab0[v]
        k1 = vtab1[v]
        y = eta - vfloor[v]
        Vs, Ps = storage_volume_and_area(tab_d, tab_a, k0, k1, y, vslot[v])
        V += Vs
        P += Ps
        if y <= tab_d[k1 - 1]:
            V1 += Vs
            P1 += Ps
        else:
            # above the roof the running plan area stays at the top row's (convex split)
            Vtop, Ptop = storage_volume_and_area(tab_d, tab_a, k0, k1, tab_d[k1 - 1] - 1e-12, 0.0)
            V1 += Vtop + tab_a[k1 - 1] * (y - tab_d[k1 - 1])
            P1 += tab_a[k1 - 1]
    return V, P, V1, P1


@_jit
def face_area_radius(shape, w, h, top, y):
    """(A m^2, R m) of the flow through a face at depth y, clamped to the full section."""
    if y <= 0.0:
        return 0.0, 0.0
    yy = min(y, h)
    A = sections.wetted_area(shape, w, h, top, yy)
    R = sections.hydraulic_radius(shape, w, h, top, y)
    return A, R


@_jit
def critical_depth(shape, w, h, top, q):
    """Depth (m) at which discharge q (m^3/s) is critical: q^2 T = g A^3 (capped at h)."""
    if q <= 0.0:
        return 0.0
    lo = 0.0
    hi = h
    for _ in range(60):
        y = 0.5 * (lo + hi)
        A = sections.wetted_area(shape, w, h, top, y)
        T = sections.top_width(shape, w, h, top, y)
        if T <= 0.0 or G * A * A * A >= q * q * T:
            hi = y
        else:
            lo = y
    return 0.5 * (lo + hi)


@_jit
def critical_discharge(shape, w, h, top, energy):
    """Discharge (m^3/s) of critical flow at a brink with specific energy ``energy`` (m):
    the largest Q for that energy, found where y + A/(2T) = E. Full sections (a brink
    under the roof) pass at their critical depth capped by the roof."""
    if energy <= 0.0:
        return 0.0
    lo = 0.0
    hi = min(energy, h)
    # y + A/(2T) increases with y for every shape here; bisection is robust and exact enough
    for _ in range(60):
        y = 0.5 * (lo + hi)
        A = sections.wetted_area(shape, w, h, top, y)
        T = sections.top_width(shape, w, h, top, y)
        if T <= 0.0 or y + 0.5 * A / T > energy:
            hi = y
        else:
            lo = y
    return critical_flow(shape, w, h, top, lo)


@_jit
def critical_flow(shape, w, h, top, y):
    """Discharge (m^3/s) for which depth y (m) is critical: Q = A sqrt(g A / T)."""
    if y <= 0.0:
        return 0.0
    A = sections.wetted_area(shape, w, h, top, y)
    T = sections.top_width(shape, w, h, top, y)
    if T <= 0.0 or A <= 0.0:
        return 0.0
    return A * math.sqrt(G * A / T)


@_jit
def friction_slope(manning_n, q, area, radius):
    """Manning's friction slope S_f = n^2 Q^2 / (A^2 R^(4/3)) of discharge q (m^3/s)
    through flow area ``area`` (m^2) of hydraulic radius ``radius`` (m)."""
    return manning_n * manning_n * q * q / (area * area * radius ** (4.0 / 3.0))


@_jit
def manning_discharge(shape, w, h, top, manning_n, slope, y):
    """Uniform flow (m^3/s) at depth y (m) on a floor falling ``slope`` m per m (Manning):
    Q = A R^(2/3) S^(1/2) / n."""
    a, r = face_area_radius(shape, w, h, top, y)
    return a * r ** (2.0 / 3.0) * math.sqrt(slope) / manning_n


# where along the last reach friction is taken, as a share of the way from the approaching
# depth down to the critical one: near the brink the surface falls like sqrt(distance), so
# most of the reach runs near the approaching depth (see brink_discharge)
BRINK_FRICTION_SHARE = 0.25


@_jit
def _brink_residual(shape, w, h, top, manning_n, depth, head, reach, yc):
    """Energy at the approach less friction over the reach less the critical energy at the
    brink, for critical depth yc there (m): zero where the discharge is the brink's."""
    q = critical_flow(shape, w, h, top, yc)
    a_c = sections.wetted_area(shape, w, h, top, depth)
    y_rep = (1.0 - BRINK_FRICTION_SHARE) * depth + BRINK_FRICTION_SHARE * yc
    a_f, r_f = face_area_radius(shape, w, h, top, y_rep)
    e_brink = yc + 0.5 * sections.wetted_area(shape, w, h, top, yc) / sections.top_width(shape, w, h, top, yc)
    return head + q * q / (2.0 * G * a_c * a_c) - reach * friction_slope(manning_n, q, a_f, r_f) - e_brink


# the highest approaching depth the brink rule takes, as a share of the section's height: at
# the crown of a circle or an arch the top width, and so the critical energy, vanishes
BRINK_CROWN = 1.0 - 1e-6


@_jit
def brink_discharge(shape, w, h, top, manning_n, depth, head, reach):
    """``(Q m^3/s, dQ/dlevel m^2/s)`` of water running off a free brink ``reach`` m
    downstream of where it is ``depth`` m deep with its surface ``head`` m above the brink's
    floor: the discharge whose critical depth yc at the brink closes the energy equation
    over the reach (Chow 1959, the gradually varied flow's direct step over one reach),

        head + Q^2 / (2 g A(depth)^2) - reach S_f(Q, y_f) = yc + A(yc) / (2 T(yc)),
        Q = A(yc) sqrt(g A(yc) / T(yc)),

    friction at y_f = depth - BRINK_FRICTION_SHARE (depth - yc). Against the exact
    drawdown curve (``backwater_depth``), the approaching depth this implies is within
    -5.7 / +3.4 % (rms 1.4 %) for 0.2-5 m^3/s in 3-4 m rectangular, arched and circular
    roadways on floors from -0.2 to +0.6 % and reaches of 1-12 m (-8.7 / +7.1 % at 30 m),
    within -12 / +10 % for films of 0.02 m^3/s (tests/test_floodnet_analytic.py).
    dQ/dlevel is the change as the approaching water rises, depth and head together.

    Where the floor falls to the brink at least as steeply as the friction slope of
    critical flow at ``depth``, the approaching water is supercritical and the brink
    controls nothing upstream: the water leaves as the uniform flow of its depth on that
    fall (Manning), which makes the approaching depth the normal depth and meets the
    subcritical rule, critical flow at ``depth``, at the switch."""
    if head <= 0.0 or depth <= 0.0:
        return 0.0, 0.0
    depth = min(depth, BRINK_CROWN * h)
    if _brink_residual(shape, w, h, top, manning_n, depth, head, reach, depth) >= 0.0:
        slope = (head - depth) / reach
        if not manning_n > 0.0 or not slope > 0.0:
            q = critical_flow(shape, w, h, top, depth)
            return q, 1.5 * q / depth
        q = manning_discharge(shape, w, h, top, manning_n, slope, depth)
        d1 = min(depth * (1.0 + 1e-6), h)
        q1 = manning_discharge(shape, w, h, top, manning_n, slope, d1)
        return q, ((q1 - q) / (d1 - depth) if d1 > depth else 0.0)
    lo, hi = 0.0, depth
    # the residual falls as yc rises (the critical energy grows faster than the approach's
    # velocity head below the approaching depth): one root, bisection is robust
    for _ in range(50):
        y = 0.5 * (lo + hi)
        if _brink_residual(shape, w, h, top, manning_n, depth, head, reach, y) > 0.0:
            lo = y
        else:
            hi = y
    yc = 0.5 * (lo + hi)
    q = critical_flow(shape, w, h, top, yc)
    # dQ/dlevel = (dQ/dyc) (d residual/dlevel) / (-d residual/dyc), the level moving depth
    # and head together (the head alone would overstate it fourfold in a deep pool)
    eps = 1e-6 * max(yc, 1e-3)
    y0 = max(yc - eps, 0.5 * yc)
    y1 = min(yc + eps, depth)
    dq = critical_flow(shape, w, h, top, y1) - critical_flow(shape, w, h, top, y0)
    dr = (_brink_residual(shape, w, h, top, manning_n, depth, head, reach, y1)
          - _brink_residual(shape, w, h, top, manning_n, depth, head, reach, y0))
    de = 1e-6 * depth
    d_up = min(depth + de, BRINK_CROWN * h)
    r_level = (_brink_residual(shape, w, h, top, manning_n, d_up, head + (d_up - depth), reach, yc)
               - _brink_residual(shape, w, h, top, manning_n, depth, head, reach, yc)) / (d_up - depth) \
        if d_up > depth else 1.0
    return q, (dq * r_level / -dr if dr < 0.0 and r_level > 0.0 else 0.0)


@_jit
def surcharged_brink(qc, a_full, head_over_roof):
    """``(Q m^3/s, dQ/dhead m^2/s)`` of a roadway that reaches a brink (a free outlet, or a
    drop into lower water) running full with ``head_over_roof`` (m) of pressure head over
    its roof: the jet leaves like an orifice, Q^2 = qc^2 + 2 g head A^2, where ``qc`` is
    the brink's free-surface discharge at the roof, so Q is continuous in the level."""
    q = math.sqrt(qc * qc + 2.0 * 9.81 * head_over_roof * a_full * a_full)
    return q, 9.81 * a_full * a_full / q


@nb.njit(cache=True)
def cell_peak_level(shape, w, h, top, z0, z1, dx):
    """Level (m) of the largest plan area dV/deta of a sloping cell, by golden search:
    the plan area is unimodal in eta (a box filter of a log-concave top width)."""
    gr = 0.5 * (math.sqrt(5.0) - 1.0)
    a = z0
    b = z1 + h
    c = b - gr * (b - a)
    d = a + gr * (b - a)
    for _ in range(90):
        pc = cell_volume_and_area(shape, w, h, top, z0, z1, dx, 0.0, c)[1]
        pd = cell_volume_and_area(shape, w, h, top, z0, z1, dx, 0.0, d)[1]
        # ">=" keeps the upper end of a plateau, so the split V = V1 - V2 starts late
        if pd >= pc:
            a = c
        else:
            b = d
        c = b - gr * (b - a)
        d = a + gr * (b - a)
    return 0.5 * (a + b)


@nb.njit(cache=True)
def part_peaks(pkind, pz0, pz1, plen, pheight, pshape, pw, ptop):
    """Level, volume and plan area at each part's largest plan area (no slot)."""
    n = len(pkind)
    pe = np.zeros(n)
    pv = np.zeros(n)
    pp = np.zeros(n)
    for p in range(n):
        k = pkind[p]
        h = pheight[p]
        if k == BOX:
            e = pz0[p] + h
            pe[p] = e
            pv[p] = plen[p] * h
            pp[p] = plen[p]
            continue
        if k == SHAFT:
            afull = sections.full_area(pshape[p], pw[p], h, ptop[p])
            pe[p] = pz1[p]
            pv[p] = afull * (pz1[p] - pz0[p])
            pp[p] = afull
            continue
        c = pshape[p]
        w = pw[p]
        t = ptop[p]
        z0 = pz0[p]
        z1 = pz1[p]
        if z1 - z0 <= 1e-9 * max(h, 1.0):
            if c == sections.RECTANGLE:
                yp = h
            elif c == sections.CIRCLE:
                yp = 0.5 * w
            elif c == sections.ARCH:
                yp = h - 0.5 * w
            else:
                yp = h if t >= w else 0.0
            e = z0 + yp
        else:
            e = cell_peak_level(c, w, h, t, z0, z1, plen[p])
        V, P = cell_volume_and_area(c, w, h, t, z0, z1, plen[p], 0.0, e)
        # a plateau that ends at the roof: take the area just below the drop
        P = max(P, cell_volume_and_area(c, w, h, t, z0, z1, plen[p], 0.0, e - 1e-9)[1])
        pe[p] = e
        pv[p] = V
        pp[p] = P
    return pe, pv, pp


def normal_depth(shape, w, h, top, manning_n, slope, q):
    """Manning normal depth (m) of discharge q (m^3/s) in a section on a floor slope
    (rise per metre, positive downhill): Q = A R^(2/3) S^(1/2) / n, by bisection; the
    section's height if even the full section carries less; None on a level or adverse
    slope, where no uniform flow exists."""
    if not slope > 0.0 or q <= 0.0:
        return None
    lo, hi = 0.0, float(h)
    if manning_discharge(shape, w, h, top, manning_n, slope, hi) < q:
        return float(h)
    for _ in range(80):
        y = 0.5 * (lo + hi)
        if manning_discharge(shape, w, h, top, manning_n, slope, y) < q:
            lo = y
        else:
            hi = y
    return 0.5 * (lo + hi)


def backwater_depth(shape, w, h, top, manning_n, slope, q, distance):
    """Steady depth (m) of discharge q (m^3/s) at ``distance`` (m) upstream of a free
    outfall at the end of a uniform roadway (floor slope, rise per metre positive downhill;
    Manning n): the gradually-varied-flow equation dy/dx = (S0 - S_f) / (1 - Fr^2), with
    floodnet's friction slope S_f = n^2 Q^2 / (A^2 R^(4/3)) and Fr^2 = Q^2 T / (g A^3),
    integrated upstream from the critical depth at the brink (the
    outfall's control, as ``kernels.free_outfall_depth`` reads it). On a mild slope that is
    the M2 drawdown curve, rising towards the normal depth; on a level floor the H2 curve,
    on an adverse one the A2 curve (both rising without bound, up to the roof).
    Where the normal depth lies below the critical (a steep slope) the outfall controls
    nothing upstream and the normal depth is returned. Integrated in y (x(y) is smooth at
    the critical depth, where y(x) is vertical), by Simpson's rule in 2000 steps."""
    if q <= 0.0:
        return 0.0
    yc = critical_depth(shape, w, h, top, q)
    yn = normal_depth(shape, w, h, top, manning_n, slope, q) if slope > 0.0 else None
    if yn is not None and yn <= yc * (1.0 + 1e-9):
        return yn
    if distance <= 0.0:
        return yc
    y_top = yn if yn is not None else h

    def dx_dy(y):
        a, r = face_area_radius(shape, w, h, top, y)
        t = sections.top_width(shape, w, h, top, y)
        fr2 = q * q * t / (G * a ** 3)
        sf = friction_slope(manning_n, q, a, r)
        # the distance upstream per metre of depth; unbounded where friction balances the slope
        return (1.0 - fr2) / (sf - slope) if sf > slope else math.inf

    # x(y) grows without bound as y nears the normal depth: stop a hair short of it
    y_end = yc + (y_top - yc) * (1.0 - 1e-9)
    n = 2000
    dy = (y_end - yc) / n
    x, y = 0.0, yc
    for _ in range(n):
        # dx/dy depends on y alone: RK4 is Simpson's rule on each step
        x1 = x + dy * (dx_dy(y) + 4.0 * dx_dy(y + 0.5 * dy) + dx_dy(y + dy)) / 6.0
        if x1 >= distance:
            return y + dy * (distance - x) / (x1 - x)
        x, y = x1, y + dy
    return y
