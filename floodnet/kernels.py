"""Numba kernels of the semi-implicit network scheme: one time step and the loop.

Scheme (per step of length dt, theta = 1):

* momentum at each face (discharge Q), explicit advection (upwind momentum flux,
  optional: the local-inertial approximation drops it), implicit friction and local
  losses, implicit level gradient:
      Q^{n+1} = c_f - d_f (eta_R - eta_L)^{n+1},
      c_f = (Q^n - dt Adv^n) / (1 + gamma),  d_f = g dt A_f / (dx_f (1 + gamma));
* continuity in every volume, exact in volume:
      V_i(eta_i^{n+1}) = V_i^n + dt sum(+-Q_f^{n+1}) + sources;
* the resulting mildly nonlinear system V(eta) + T eta = b (T a symmetric M-matrix)
  is solved by the nested Newton method of Casulli & Zanolli (2012), each linear
  system by condensing every roadway's tridiagonal chain of cells onto its end nodes
  (Thomas algorithm) and solving the reduced node system by Jacobi-preconditioned CG.
* faces that are free overfalls (outfalls, drops at end offsets, falling water in a
  shaft) pass the critical / weir discharge of the upstream water explicitly.

After the solve, discharges follow from the new levels and volumes are updated from
those discharges, so the water balance closes to rounding whatever the solver
tolerance; depths cannot go negative because V(eta) >= 0 by construction.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from mines import sections
from mines.model import hydrograph_volume

from .geometry import (brink_discharge, critical_depth, critical_discharge, face_area_radius, surcharged_brink,
                       volume_split)
from .network import BOX, CELL, FACE_SHAFT, FIXED, FREE, SHAFT, STORAGE

G = 9.81
H_EPS = 1.0e-5          # m, depth below which a face carries no flow (a dry floor)
OPEN_DEPTH = 0.01       # m, the least a dry inrush node fills over its lowest roadway end before its roadways open
FIRST_FILL = 0.8        # ... and the most, as a fraction of that roadway's height
WEIR_C = 0.5443         # (2/3)^(3/2): critical flow over a broad crest, Q = C B sqrt(g) H^1.5

#: a drop runs implicit once the water reaching it stands this fraction of the roadway's
#: height deep (below, explicit: the faces' symmetric linearisation would tie it to the
#: level below, and into a small junction the drop then pulses)
DROP_IMPLICIT = 0.9

# status codes returned by the loop
OK = 0
ERR_NEWTON = 1
ERR_NAN = 2
ERR_DT = 3

# The kernels allocate nothing (every work array comes from the model), so they run
# without Numba's reference counting: with it, each per-volume or per-face helper that
# receives the network's tuples of arrays paid an atomic incref/decref per array per
# call, which was half of the run time (perf: `lock incq/decq` in NRT_incref/decref);
# without it a step of the 10,000-roadway mine takes 1.3 ms instead of 6.9 ms, with
# bitwise-identical results. An allocation added here fails to compile, not silently.
jit = nb.njit(cache=True, _nrt=False)


@nb.njit(cache=True, inline='always')
def _vol(v, eta, net):
    """(V m^3, P m^2) of volume v at level eta."""
    r = volume_split(v, eta, net[0])
    return r[0], r[1]


@jit
def _thomas3(i0, n, D, e, fe0, r, Xr, Xa, Xb, cp, dinv):
    """Solve the tridiagonal chain of one roadway (cells i0..i0+n-1) for three right-hand
    sides: the cells' own r, unit coupling to the from node (e of face 0 at cell 0) and
    to the to node (e of face n at cell n-1). e[fe0 + j] is the weight of face j."""
    # forward sweep: pivots and the modified super-diagonal
    for j in range(n):
        ew = e[fe0 + j]
        ee = e[fe0 + j + 1]
        b = D[i0 + j] + ew + ee
        if j > 0:
            b -= ew * cp[i0 + j - 1]
        dinv[i0 + j] = 1.0 / b
        cp[i0 + j] = ee / b   # super-diagonal is -ee
    # three right-hand sides
    for j in range(n):
        ew = e[fe0 + j]
        ra = r[i0 + j]
        sa = e[fe0] if j == 0 else 0.0
        sb = e[fe0 + n] if j == n - 1 else 0.0
        if j > 0:
            ra += ew * Xr[i0 + j - 1]
            sa += ew * Xa[i0 + j - 1]
            sb += ew * Xb[i0 + j - 1]
        Xr[i0 + j] = ra * dinv[i0 + j]
        Xa[i0 + j] = sa * dinv[i0 + j]
        Xb[i0 + j] = sb * dinv[i0 + j]
    for j in range(n - 2, -1, -1):
        c = cp[i0 + j]
        Xr[i0 + j] += c * Xr[i0 + j + 1]
        Xa[i0 + j] += c * Xa[i0 + j + 1]
        Xb[i0 + j] += c * Xb[i0 + j + 1]


@jit
def _pcg(nlist, diag, rhs, x, r_list, w_ab, w_ba, r_from, r_to, is_unknown, z, p, q, r, tol, maxit):
    """Jacobi-preconditioned CG on the reduced node system over the active nodes.
    The coupling between two nodes comes from each active roadway in r_list."""
    nr = len(r_list)
    # r = b - A x with x = 0 start
    rr = 0.0
    bb = 0.0
    for k in range(len(nlist)):
        i = nlist[k]
        x[i] = 0.0
        r[i] = rhs[i]
        bb += rhs[i] * rhs[i]
    if bb == 0.0:
        return 0
    for k in range(len(nlist)):
        i = nlist[k]
        z[i] = r[i] / diag[i]
        p[i] = z[i]
        rr += r[i] * z[i]
    it = 0
    while it < maxit:
        it += 1
        for k in range(len(nlist)):
            i = nlist[k]
            q[i] = diag[i] * p[i]
        for kk in range(nr):
            rd = r_list[kk]
            a = r_from[rd]
            b = r_to[rd]
            if is_unknown[a] and is_unknown[b]:
                q[a] += w_ab[rd] * p[b]
                q[b] += w_ba[rd] * p[a]
        pq = 0.0
        for k in range(len(nlist)):
            i = nlist[k]
            pq += p[i] * q[i]
        if pq <= 0.0:
            break
        alpha = rr / pq
        res = 0.0
        for k in range(len(nlist)):
            i = nlist[k]
            x[i] += alpha * p[i]
            r[i] -= alpha * q[i]
            res += r[i] * r[i]
        if res <= tol * tol * bb:
            break
        rr_new = 0.0
        for k in range(len(nlist)):
            i = nlist[k]
            z[i] = r[i] / diag[i]
            rr_new += r[i] * z[i]
        beta = rr_new / rr
        rr = rr_new
        for k in range(len(nlist)):
            i = nlist[k]
            p[i] = z[i] + beta * p[i]
    return it


@jit
def _solve_linear(Dg, F, delta, net, topo, wk, r_list, nlist, tol):
    """Solve (diag(Dg) + T) delta = F over the active roadways and nodes, where T is the
    face-coupling matrix with weights e_f (wk: E). Dirichlet volumes have delta = 0."""
    (fL, fR, r_cell0, r_ncell, r_face0, r_from, r_to, is_unknown, n_nodes) = topo
    E, Xr, Xa, Xb, cp, dinv, ndiag, nrhs, w_ab, w_ba, cz, cpv, cq, cr = wk
    for k in range(len(nlist)):
        i = nlist[k]
        ndiag[i] = Dg[i]
        nrhs[i] = F[i]
    for kk in range(len(r_list)):
        rd = r_list[kk]
        i0 = r_cell0[rd]
        n = r_ncell[rd]
        f0 = r_face0[rd]
        a = r_from[rd]
        b = r_to[rd]
        e0 = E[f0]
        en = E[f0 + n]
        if n == 0:
            # a short roadway: one face joins its two end nodes directly
            if is_unknown[a]:
                ndiag[a] += e0
            if is_unknown[b]:
                ndiag[b] += e0
            w_ab[rd] = -e0
            w_ba[rd] = -e0
            continue
        _thomas3(i0, n, Dg, E, f0, F, Xr, Xa, Xb, cp, dinv)
        if is_unknown[a]:
            ndiag[a] += e0 - e0 * Xa[i0]
            nrhs[a] += e0 * Xr[i0]
        if is_unknown[b]:
            ndiag[b] += en - en * Xb[i0 + n - 1]
            nrhs[b] += en * Xr[i0 + n - 1]
        w_ab[rd] = -e0 * Xb[i0]
        w_ba[rd] = -en * Xa[i0 + n - 1]
    its = _pcg(nlist, ndiag, nrhs, delta, r_list, w_ab, w_ba, r_from, r_to, is_unknown, cz, cpv, cq, cr,
               tol, 20 * len(nlist) + 100)
    for kk in range(len(r_list)):
        rd = r_list[kk]
        i0 = r_cell0[rd]
        n = r_ncell[rd]
        a = r_from[rd]
        b = r_to[rd]
        xa = delta[a] if is_unknown[a] else 0.0
        xb = delta[b] if is_unknown[b] else 0.0
        for j in range(n):
            delta[i0 + j] = Xr[i0 + j] + Xa[i0 + j] * xa + Xb[i0 + j] * xb
    return its


@jit
def upwind_depth(f, up, net, eta, ymean):
    """Flow depth (m) at face f taken from its upwind volume (Stelling & Duinmeijer):
    a roadway cell's mean depth (its volume over its length, as a section depth), so
    that uniform flow on a slope stays uniform and a wedge of water in the low end of a
    sloping cell still drains; never more than the water standing over the face invert.
    From a node, the same for the node's half segment of the face's roadway
    (``node_face_depth``): the node holds it at one level, which over a floor falling
    towards the face stands deeper at the face than the stream it holds. Taking the
    water over the face invert there gave the first face of a 2 % roadway fed at its
    head 20 % too much area at 5 m cells, and its first cell stood 7 % over the normal
    depth (tests/test_floodnet_analytic.py)."""
    fz = net[1][2]
    over_invert = eta[up] - fz[f]
    if up < len(net[5]):
        rd = net[1][12][f]
        f0 = net[2][2][rd]
        n = net[2][1][rd]
        if n == 0:
            # one face between two nodes: no cell to tell the floor's slope by
            return over_invert
        # the roadway's floor is linear, its faces a segment apart: its end invert lies
        # half a segment beyond the end face
        z_end = 2.0 * fz[f] - (fz[f + 1] if f == f0 else fz[f - 1])
        return node_face_depth(eta[up], z_end, fz[f])
    return min(over_invert, ymean[up])


@jit
def node_face_depth(level, z_end, z_face):
    """Mean depth (m) of water standing at ``level`` over a node's half segment of a
    roadway, whose floor runs straight from the roadway's end invert ``z_end`` to the
    end face's invert ``z_face`` (m): the half segment's volume over its length, as a
    rectangle's depth. Where the floor rises towards the face (or is level) the water
    over the face invert, as before: water ponded at the node does not reach a face
    above it."""
    d_face = level - z_face
    if not z_face < z_end:
        return d_face
    if d_face <= 0.0:
        return d_face
    d_end = level - z_end
    if d_end >= 0.0:
        return 0.5 * (d_end + d_face)
    # a wedge at the face's end of the half segment
    return d_face * d_face / (2.0 * (d_face - d_end))


@jit
def tvd_face_depth(yu, yd, yuu, limiter):
    """Face depth (m) from the upwind depth yu, the downstream yd and the one beyond the
    upwind yuu: the upwind depth plus a limited share of the jump downstream (Sweby
    1984), so a front running onto a dry or shallow bed is not smeared ahead of itself
    as first-order upwinding smears it; first order at a local extremum."""
    dd = yd - yu
    du = yu - yuu
    if dd * du <= 0.0:
        return yu
    r = du / dd
    # minmod (1) or van Leer (2); both keep psi < 2, so the face never closes at a front
    # running onto a dry bed (superbee's psi = 2 does close it: the front stalls)
    psi = min(r, 1.0) if limiter == 1 else 2.0 * r / (1.0 + r)
    return yu + 0.5 * psi * dd


@jit
def limited_face_depth(f, up, yu, froad, fz, r_cell0, r_ncell, r_face0, r_from, r_to, eta, ymean, limiter):
    """The TVD face depth of face f whose upwind volume is up (upwind depth yu). Beside a
    node, the node's depth is its water over the roadway's end invert; a face whose upwind
    volume is a node stays first order (beyond a node there is no one upwind roadway)."""
    if limiter == 0:
        return yu
    rd = froad[f]
    f0 = r_face0[rd]
    j = f - f0
    n = r_ncell[rd]
    if n == 0:
        return yu
    c0 = r_cell0[rd]
    a = r_from[rd]
    b = r_to[rd]
    fn_ = f0 + n
    if j == 0 or j == n:
        # between a cell and an end node: the node is downstream, or upwind (first order)
        if (j == 0 and up != c0) or (j == n and up != c0 + n - 1):
            return yu
        if j == 0:
            yd = max(eta[a] - fz[f0], 0.0)
            yuu = ymean[c0 + 1] if n >= 2 else max(eta[b] - fz[fn_], 0.0)
        else:
            yd = max(eta[b] - fz[fn_], 0.0)
            yuu = ymean[c0 + n - 2] if n >= 2 else max(eta[a] - fz[f0], 0.0)
        return tvd_face_depth(yu, yd, yuu, limiter)
    L = c0 + j - 1
    if up == L:
        yuu = ymean[L - 1] if j >= 2 else max(eta[a] - fz[f0], 0.0)
        return tvd_face_depth(yu, ymean[L + 1], yuu, limiter)
    yuu = ymean[L + 2] if j <= n - 2 else max(eta[b] - fz[fn_], 0.0)
    return tvd_face_depth(yu, ymean[L], yuu, limiter)


@nb.njit(cache=True)
def _outfall_from_cell(f, up, sgn, A, Rh, net, eta, ymean):
    """Mode-3 geometry of the face where a roadway cell runs out to a free outfall.

    The brink is the roadway's end, a whole segment (fdx) beyond the cell's centre: the
    face itself sits half-way. Taking critical flow at the cell's own energy put the critical
    depth at the centre, and a 5 m cell 5 m above the outfall 30 % under the drawdown curve
    (tests/test_floodnet_analytic.py): the energy equation over the segment
    (geometry.brink_discharge) puts it at the brink instead (and passes supercritical water
    at its normal flow down the segment's fall). Above the face's roof the
    roadway leaves full (geometry.surcharged_brink), from the free rule's discharge at the
    roof, so that the two meet."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    vbed = net[7]
    shp = fshape[f]
    w = fw[f]
    h = fh[f]
    top = ftop[f]
    roof = fz[f] + h
    # the roadway's end floor: the bed is linear, the face half-way from the centre to it
    zb = 2.0 * fz[f] - vbed[up]
    depth = min(ymean[up], h)
    # the stream's surface at the centre (a pool's level lies below it where the cell's fall
    # exceeds the depth), or the pool's where that is higher (water ponded at a brink uphill)
    head = max(min(eta[up], roof), min(vbed[up] + depth, roof)) - zb
    if head <= H_EPS or depth <= H_EPS:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0
    q, dq = brink_discharge(shp, w, h, top, fn[f], depth, head, fdx[f])
    if eta[up] > roof:
        a_full = sections.full_area(shp, w, h, top)
        qp, dqp = surcharged_brink(q, a_full, eta[up] - roof)
        return 3, sgn, a_full, Rh, dqp, sgn * qp
    return 3, sgn, A, Rh, dq, sgn * q


@nb.njit(cache=True, inline='always')
def _face_geometry(f, net, eta, Q, ymean, limiter):
    """Upwind face depth and flow geometry at time level n.

    Returns (mode, sgn, A, R, T, Qexplicit): mode 0 dry, 1 normal (implicit level
    gradient), 2 free overfall (explicit critical/weir discharge Qexplicit with sign).
    """
    vkind = net[0][0]
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    L = fL[f]
    R = fR[f]
    eL = eta[L]
    eR = eta[R]
    zf = fz[f]
    shp = fshape[f]
    w = fw[f]
    h = fh[f]
    top = ftop[f]
    higher_is_L = eL >= eR
    if fkind[f] == FACE_SHAFT:
        up = L if higher_is_L else R
        dn = R if higher_is_L else L
        sgn = 1.0 if higher_is_L else -1.0
        H = eta[up] - zf
        if H <= H_EPS or vkind[up] == FREE:
            return 0, 0.0, 0.0, 0.0, 0.0, 0.0
        A = sections.full_area(shp, w, h, top)
        Rh = sections.hydraulic_radius(shp, w, h, top, h + 1.0)
        if vkind[dn] == FREE:
            # water spilling over the collar at the top of a shaft: a weir of the shaft's
            # perimeter, linearised about the present head (implicit, so a full shaft
            # with a stiff slot stays stable)
            crest = max(zf, net[5][dn])
            Hc = eta[up] - crest
            if Hc <= H_EPS:
                return 0, 0.0, 0.0, 0.0, 0.0, 0.0
            qw = WEIR_C * shaft_crest(shp, w, h, top) * math.sqrt(G) * Hc ** 1.5
            return 3, sgn, A, Rh, 1.5 * qw / Hc, sgn * qw
        if vkind[dn] != FREE and fdrop[f] and eta[dn] < zf - min(H, fdx[f]):
            # water pours over the rim of the shaft's cross-section (perimeter as crest);
            # the head is that of the water standing in the segment, never a pressure head.
            # Only with a gap below the rim wider than that head: water standing just under
            # the rim (a shaft filling from below, its level a little under the face) drowns
            # the overfall and the column is continuous (mode 1); an overfall there poured
            # the water above back down and the two switched step by step into surges of km
            H = min(H, fdx[f])
            qw = WEIR_C * shaft_crest(shp, w, h, top) * math.sqrt(G) * H ** 1.5
            return 2, sgn, A, Rh, 0.0, sgn * qw
        return 1, sgn, A, Rh, 0.0, 0.0
    q = Q[f]
    if q > 0.0:
        up = L
    elif q < 0.0:
        up = R
    else:
        up = L if higher_is_L else R
    yf = upwind_depth(f, up, net, eta, ymean)
    if yf <= H_EPS:
        # the upwind side has dried: the flow restarts from the higher side
        up = L if higher_is_L else R
        yf = upwind_depth(f, up, net, eta, ymean)
    if yf <= H_EPS or vkind[up] == FREE:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0
    dn = R if up == L else L
    sgn = 1.0 if up == L else -1.0
    A, Rh = face_area_radius(shp, w, h, top, yf)
    if A <= 0.0:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0
    if vkind[dn] == FREE:
        # a free outfall: critical flow at the brink for the water's specific energy
        # (velocity head capped at the critical 0.5 y so the face's own discharge cannot
        # feed itself), linearised about the present depth (implicit and stable)
        crest = max(zf, net[5][dn])
        y_up = eta[up] - crest
        y = min(y_up, h)
        if y <= H_EPS:
            return 0, 0.0, 0.0, 0.0, 0.0, 0.0
        if vkind[up] == CELL:
            return _outfall_from_cell(f, up, sgn, A, Rh, net, eta, ymean)
        u = q / A
        E = min(y + u * u / (2.0 * G), 1.5 * y)
        qc = critical_discharge(shp, w, h, top, E)
        if y_up > h:
            # surcharged: the roadway leaves full, driven by the head over its roof
            # (geometry.surcharged_brink). Capping Q at the full section's critical flow
            # instead held every larger inflow back and pressed it into the slot (238 m of
            # head for 20 m^3/s through a 4 x 1 m roadway 100 m long,
            # tests/test_floodnet_confinement.py)
            A = sections.full_area(shp, w, h, top)
            qp, dq = surcharged_brink(qc, A, y_up - h)
            return 3, sgn, A, Rh, dq, sgn * qp
        return 3, sgn, A, Rh, 1.5 * qc / y, sgn * qc
    T = sections.top_width(shp, w, h, top, min(yf, h)) if yf < h else 0.0
    if vkind[dn] != FREE and fdrop[f] and eta[dn] < zf:
        # specific energy of the approaching water; capped at the critical value 1.5 y
        # (rectangle) because the face's own last discharge must not feed itself
        u = q / A if A > 0.0 else 0.0
        y = min(yf, h)
        E = min(y + u * u / (2.0 * G), 1.5 * y)
        qc = critical_discharge(shp, w, h, top, E)
        if eta[up] - zf > h:
            # surcharged at the drop: leaves full like an outlet's jet, implicit in the
            # upstream level (an explicit rule against the stiff slot would empty it in a
            # step). Written in the faces' symmetric form, the linearisation also counts the
            # lower water's rise against Q, which the drop does not feel: a slip of
            # dQ/deta times that rise per step, while the drop holds (it ends once the lower
            # water reaches the face). Capped at critical flow instead, 15 m^3/s down a
            # 4 x 1 m roadway into a sump stood 418 km deep at the inflow end in 10 minutes.
            A = sections.full_area(shp, w, h, top)
            qp, dq = surcharged_brink(qc, A, eta[up] - zf - h)
            return 3, sgn, A, Rh, dq, sgn * qp
        if eta[up] - zf > DROP_IMPLICIT * h:
            # nearly full: implicit below the roof too, so that the switch to the surcharged
            # rule happens inside one implicit solve (the explicit rule's steps towards the
            # roof are cut in step so that none overshoots into the slot)
            return 3, sgn, A, Rh, 1.5 * qc / y, sgn * qc
        return 2, sgn, A, Rh, T, sgn * qc
    # a normal face: the flow area from the limited face depth. The overfalls above keep
    # the upwind depth, which their critical-flow rules are written for, and so does the
    # hydraulic radius of friction: friction acts on the water that is moving, and taking
    # it from the limited depth made fronts arrive late (docs/floodnet.md)
    yl = limited_face_depth(f, up, yf, froad, fz, net[2][0], net[2][1], net[2][2], net[2][3], net[2][4], eta, ymean,
                            limiter)
    if yl != yf:
        A = face_area_radius(shp, w, h, top, yl)[0]
        T = sections.top_width(shp, w, h, top, min(yl, h)) if yl < h else 0.0
    return 1, sgn, A, Rh, T, 0.0


@jit
def _inrush_fill_dt(dt, dt_v, lim, s_node, node_src, net, V, is_unknown, r_closed, r_active, courant, dt_min):
    """The step limits (s) set by inrushes filling their nodes, for the sources ``node_src``
    booked over a step of ``dt``: returns the smaller of ``dt_v`` and those limits, and the
    volume that set it (``lim``)."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    node_ptr, node_adj = net[3]
    vfull = net[6]
    for k in range(len(s_node)):
        # a dry node filled by an inrush: at most `courant` of its closed volume per step,
        # since its faces only open once it holds water
        v = s_node[k]
        if node_src[v] > 0.0 and vfull[v] < 1e300:
            rate = node_src[v] / dt
            if courant * vfull[v] / rate < dt_v:
                dt_v = courant * vfull[v] / rate
                lim = v
        # ... and while every roadway of the node is still shut, no further than the depth
        # over the lowest roadway end at which that roadway passes the inflow as critical
        # flow (at most FIRST_FILL of its height): roadways open at the start of a step, so
        # what a longer step stores in the node is let go at once, a dam break. The demo's
        # first step stored 21 m^3 in 25 s and its face roadway then ran 13.6 m^3/s for a
        # 2 m^3/s inrush (tests/test_floodnet_hard_cases.py). Opening the roadway at the
        # first centimetre instead starts its flow from rest with no head: 20 m^3/s into a
        # 4 x 1 m heading then filled the node to its roof and spiked 2 m over the steady head
        if node_src[v] > 0.0 and is_unknown[v]:
            shut = True
            lowest = math.inf
            fl = -1
            for a in range(node_ptr[v], node_ptr[v + 1]):
                f = node_adj[a]
                rd = froad[f]
                if r_closed[rd]:
                    continue
                if r_active[rd]:
                    shut = False
                    break
                if fz[f] < lowest:
                    lowest = fz[f]
                    fl = f
            if shut and fl >= 0:
                rate = node_src[v] / dt
                yc = critical_depth(fshape[fl], fw[fl], fh[fl], ftop[fl], rate)
                fill = min(max(yc, OPEN_DEPTH), FIRST_FILL * fh[fl])
                room = _vol(v, lowest + H_EPS + fill, net)[0] - V[v]
                if room > 0.0 and max(room / rate, 2.0 * dt_min) < dt_v:
                    dt_v = max(room / rate, 2.0 * dt_min)
                    lim = v
    return dt_v, lim


@nb.njit(cache=True, inline='always')
def _add_kahan(acc, k, x):
    y = x - acc[k + 1]
    t = acc[k] + y
    acc[k + 1] = (t - acc[k]) - y
    acc[k] = t


@jit
def step(t, dt_prev, t_end, net, topo, st, wk, src, pmp, prm, acc):
    """Advance one time step from t; returns (status, dt, where) -- where = volume or face
    index of a failure. ``acc`` holds Kahan sums: [inflow, c, outflow, c, clipped, c]."""
    vkind = net[0][0]
    vz0 = net[0][1]
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    (r_cell0, r_ncell, r_face0, r_from, r_to) = net[2]
    bc_level = net[4]
    is_unknown = topo[7]
    n_nodes = topo[8]
    vfull = net[6]
    (V, eta, Q, Af, uf, mode, sgnf, cf, df, r_active, node_src, node_uin) = st
    (E, Xr, Xa, Xb, cp, dinv, ndiag, nrhs, w_ab, w_ba, cz, cpv, cq, cr) = wk[0]
    (b, Dg, Fres, delta, etak, V2k, P2k, outv, r_list_buf, n_list_buf, in_list) = wk[1]
    ymean = wk[2]
    # per-node exchange counters (m^3, cumulative): what each node's source put in, and
    # what left the network into each boundary node (negative: came in from it) -- the
    # network's side of a coupling interface's ledger (coupling.hybrid)
    node_in = wk[3]
    node_out = wk[4]
    # roadways closed to the network (inside a coupled SPH patch): never active, no flow
    r_closed = wk[5]
    (s_node, s_kind, s_rate, s_ramp, s_tau, s_stop, s_t0, s_t1, s_tt, s_qq) = src
    (p_node, p_to, p_c0, p_c1, p_head, p_flow, p_on, p_off, p_state, p_zout, p_q) = pmp
    courant = prm[0]
    wave_courant = prm[1]
    dt_max = prm[2]
    advect = prm[3] > 0.0
    tol = prm[4]
    limiter = int(prm[6])
    nr = len(r_cell0)

    # --- boundary levels
    node_ptr, node_adj = net[3]
    for v in range(n_nodes):
        if vkind[v] == FIXED:
            eta[v] = bc_level[v]
        elif vkind[v] == FREE:
            eta[v] = net[5][v]

    # --- active roadways: wet cells, or water at an end above the end invert
    nrl = 0
    for rd in range(nr):
        if r_closed[rd]:
            continue
        act = r_active[rd]
        if not act:
            f0 = r_face0[rd]
            fnd = f0 + r_ncell[rd]
            if eta[r_from[rd]] - fz[f0] > H_EPS or eta[r_to[rd]] - fz[fnd] > H_EPS:
                act = True
        if act:
            r_active[rd] = True
            r_list_buf[nrl] = rd
            nrl += 1
    r_list = r_list_buf[:nrl]

    # --- each active cell's mean depth (its volume over its length, as a section depth):
    # the upwind depth of its faces, computed once per step
    (fL_, fR_, fz_, fdx_, fkind_, fdrop_, fshape_, fw_, fh_, ftop_, fn_, floss_, froad_) = net[1]
    plen = net[0][7]
    vp0 = net[0][2]
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        f0 = r_face0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            ymean[i] = sections.depth_from_area(fshape_[f0], fw_[f0], fh_[f0], ftop_[f0], V[i] / plen[vp0[i]]) \
                if V[i] > 0.0 else 0.0

    # --- face geometry at level n, and the time step from it
    dt = min(dt_max, 1.5 * dt_prev, t_end - t)
    lim = -1
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            m, sg, A, Rh, T, qx = _face_geometry(f, net, eta, Q, ymean, limiter)
            # the face velocity is the momentum variable carried between steps (Stelling &
            # Duinmeijer 2003); a face that was dry starts from rest
            if mode[f] != 1 or m != 1:
                uf[f] = Q[f] / A if (m == 1 and A > 0.0) else 0.0
            mode[f] = m
            sgnf[f] = sg
            Af[f] = A
            if m == 1:
                u = uf[f]
                # the speed this face may reach in the step, for the time step: its own, or
                # the Manning speed under the present level gradient (a face just wetted
                # starts from rest); friction has its own estimate (_momentum_coefficients)
                au = max(abs(u), _manning_speed(fn[f], Rh, abs(eta[fL[f]] - eta[fR[f]]) / fdx[f]))
                if au > 0.0 and courant * fdx[f] / au < dt:
                    dt = courant * fdx[f] / au
                    lim = fL[f]
                if wave_courant > 0.0 and T > 0.0:
                    c = math.sqrt(G * A / T)
                    if wave_courant * fdx[f] / (au + c) < dt:
                        dt = wave_courant * fdx[f] / (au + c)
                        lim = fL[f]
            elif m == 3:
                # Q^{n+1} = Qw + dQ/deta_up (eta_up^{n+1} - eta_up^n), written as c - d (eta_R - eta_L)
                uf[f] = qx / A if A > 0.0 else 0.0
                df[f] = T
                if sg > 0.0:
                    cf[f] = qx - T * (eta[fL[f]] - eta[fR[f]])
                else:
                    cf[f] = qx + T * (eta[fR[f]] - eta[fL[f]])
            else:
                uf[f] = qx / A if A > 0.0 else 0.0
                cf[f] = qx
                if (m == 0 or m == 2) and fkind[f] == FACE_SHAFT:
                    # water rising in a shaft to a face it has not yet reached: the face
                    # opens only once the level is over it, so a step that filled the
                    # volume below past its top ran on into the volume's pressure slot
                    # (a 4 m shaft at 1 m^3/s: 922 m of head for a step, then surges of
                    # kilometres). The step ends when the water stands 1 cm over the face;
                    # also under an overfall (mode 2), which a rising pool drowns (a 30 s
                    # step past the face read 1,224 m of head)
                    dtf = _shaft_fill_dt(f, t, net, V, Q, src, n_nodes, node_ptr, node_adj,
                                         abs(qx) if m == 2 else 0.0)
                    if dtf < dt:
                        dt = dtf
                        lim = fL[f]
                if m == 2:
                    # explicit overfall: at most half the upstream water per step
                    up = fL[f] if sg > 0.0 else fR[f]
                    if vkind[up] < FIXED and V[up] > 0.0 and qx != 0.0 and max(0.5 * V[up] / abs(qx), 1e-3) < dt:
                        dt = max(0.5 * V[up] / abs(qx), 1e-3)
                        lim = up
                    if fdrop[f] and up >= n_nodes and vfull[up] < 1e300:
                        # ... and, filling a closed roadway towards its drop, at most half
                        # the room left below the roof (a step that overfilled it ran on into
                        # the slot: heads of hundreds of metres for a step); the face turns
                        # implicit before the roof (DROP_IMPLICIT), so the steps stay finite
                        fo = f - 1 if f > 0 and (fR[f - 1] == up or fL[f - 1] == up) else f + 1
                        q_in = Q[fo] if fR[fo] == up else -Q[fo]
                        excess = q_in - abs(qx)
                        room = vfull[up] - V[up]
                        if excess > 0.0 and room > 0.0 and max(0.5 * room / excess, 1e-3) < dt:
                            dt = max(0.5 * room / excess, 1e-3)
                            lim = up
    if dt <= 0.0:
        return ERR_DT, dt, lim

    # --- momentum: explicit advection, implicit friction -> c_f, d_f
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        n = r_ncell[rd]
        for f in range(f0, f0 + n + 1):
            if mode[f] == 0 or mode[f] == 2:
                df[f] = 0.0
                if mode[f] == 0:
                    cf[f] = 0.0
            elif mode[f] == 1:
                _momentum_coefficients(f, rd, f0, n, dt, net, Q, uf, Af, sgnf, eta, ymean, cf, df, advect,
                                       node_uin)

    # --- sources: inrush volumes over [t, t + dt], pumps
    # (only source nodes ever hold a source: the passes over every node that dry parts of
    # the mine would cost are left out here and below)
    for k in range(len(s_node)):
        node_src[s_node[k]] = 0.0
    for k in range(len(s_node)):
        vol = hydrograph_volume(s_kind[k], s_rate[k], s_ramp[k], s_tau[k], s_stop[k],
                                s_tt[s_t0[k]:s_t1[k]], s_qq[s_t0[k]:s_t1[k]], t, t + dt)
        node_src[s_node[k]] += vol
    for k in range(len(p_node)):
        s = p_node[k]
        depth = eta[s] - net[5][s]
        if p_state[k] == 0 and depth >= p_on[k]:
            p_state[k] = 1
        elif p_state[k] == 1 and depth <= p_off[k]:
            p_state[k] = 0
        qp = 0.0
        if p_state[k] == 1:
            lift = (eta[p_to[k]] if p_to[k] >= 0 else p_zout[k]) - eta[s]
            qp = _interp_curve(p_head, p_flow, p_c0[k], p_c1[k], lift)
        p_q[k] = qp

    # --- volume Courant condition: no roadway cell passes on more than `courant` of its
    # water per step, judged by its outflow (or, when filling, by what flows in). Junction
    # nodes are not held to it: their levels are implicit and their faces' depths come
    # from the cells beside them, and on the 10,000-roadway mine that limit alone set
    # 98 % of the steps (4x as many as without it) while the demo's errors against the
    # refined reference were no smaller with it (benchmarks/floodnet_bench.py)
    _zero_active(outv, r_list, r_cell0, r_ncell, r_from, r_to)
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            q = abs(Q[f])
            outv[fL[f]] += q
            outv[fR[f]] += q
    dt_v = dt
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            # films thinner than a millimetre drain as they like: their volume is noise
            if outv[i] > 0.0 and eta[i] - vz0[i] > 1e-3 and 2.0 * courant * V[i] / outv[i] < dt_v:
                dt_v = 2.0 * courant * V[i] / outv[i]
                lim = i
    vfull = net[6]
    dt_step = dt
    dt_v, lim = _inrush_fill_dt(dt, dt_v, lim, s_node, node_src, net, V, is_unknown, r_closed, r_active, courant,
                                prm[5])
    # shrink the step and redo the sources for it, until what arrives in the step fits: the
    # limits take the mean rate over the step, and a pulse that the shorter step still holds
    # whole (100 m3 in 1 s at 600 s, against a first step of 30 s) put more than the node's
    # closed volume into its slot for a step: a node 0.09 m deep at every report read
    # 39,644 m deep at most
    for _shrink in range(60):
        if not dt_v < dt:
            break
        dt = dt_v
        for k in range(len(s_node)):
            node_src[s_node[k]] = 0.0
        for k in range(len(s_node)):
            vol = hydrograph_volume(s_kind[k], s_rate[k], s_ramp[k], s_tau[k], s_stop[k],
                                    s_tt[s_t0[k]:s_t1[k]], s_qq[s_t0[k]:s_t1[k]], t, t + dt)
            node_src[s_node[k]] += vol
        dt_v, lim = _inrush_fill_dt(dt, dt_v, lim, s_node, node_src, net, V, is_unknown, r_closed, r_active,
                                    courant, prm[5])
    if dt < dt_step:
        for kk in range(nrl):
            rd = r_list[kk]
            f0 = r_face0[rd]
            for f in range(f0, f0 + r_ncell[rd] + 1):
                if mode[f] == 1:
                    _momentum_coefficients(f, rd, f0, r_ncell[rd], dt, net, Q, uf, Af, sgnf, eta, ymean, cf, df,
                                           advect, node_uin)

    # --- positivity: explicit outflows from a volume cannot exceed what it holds
    _zero_active(outv, r_list, r_cell0, r_ncell, r_from, r_to)
    for k in range(len(p_node)):
        outv[p_node[k]] = 0.0
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            c = cf[f]
            if c > 0.0:
                outv[fL[f]] += dt * c
            elif c < 0.0:
                outv[fR[f]] -= dt * c
    for k in range(len(p_node)):
        outv[p_node[k]] += dt * p_q[k]
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            c = cf[f]
            up = fL[f] if c > 0.0 else fR[f]
            if c != 0.0 and vkind[up] < FIXED and outv[up] > V[up]:
                cf[f] = c * (V[up] / outv[up])
    for k in range(len(p_node)):
        s = p_node[k]
        if outv[s] > V[s]:
            p_q[k] *= V[s] / outv[s]

    # --- right-hand side and coupling weights
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            b[i] = V[i]
    for v in range(n_nodes):
        b[v] = V[v] + node_src[v]
        in_list[v] = False
    for k in range(len(p_node)):
        b[p_node[k]] -= dt * p_q[k]
        if p_to[k] >= 0:
            b[p_to[k]] += dt * p_q[k]
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            E[f] = dt * df[f]
            c = dt * cf[f]
            b[fL[f]] -= c
            b[fR[f]] += c
    # active node list: unknown nodes that hold or receive water or touch an active roadway
    nnl = 0
    for kk in range(nrl):
        rd = r_list[kk]
        for v in (r_from[rd], r_to[rd]):
            if is_unknown[v] and not in_list[v]:
                in_list[v] = True
                n_list_buf[nnl] = v
                nnl += 1
    for v in range(n_nodes):
        if is_unknown[v] and not in_list[v] and (V[v] > 0.0 or b[v] > 0.0):
            in_list[v] = True
            n_list_buf[nnl] = v
            nnl += 1
    nlist = n_list_buf[:nnl]

    # --- nested Newton (Casulli & Zanolli 2012) for V(eta) + T eta = b
    # warm start first (cheap where surcharged volumes change little); if that fails, the
    # cold start, whose convergence Casulli & Zanolli prove, from the same old levels
    status = _nested_newton(net, topo, st, wk, r_list, nlist, tol, acc[6:], True, s_node)
    if status >= 0:
        acc[8] += 1.0
        status = _nested_newton(net, topo, st, wk, r_list, nlist, tol, acc[6:], False, s_node)
    if status >= 0:
        return ERR_NEWTON, dt, status

    # --- discharges from the new levels, then volumes from the discharges (exact balance)
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            if mode[f] == 1:
                Q[f] = cf[f] - df[f] * (etak[fR[f]] - etak[fL[f]])
                uf[f] = Q[f] / Af[f]
            elif mode[f] == 3:
                Q[f] = cf[f] - df[f] * (etak[fR[f]] - etak[fL[f]])
                uf[f] = Q[f] / Af[f]
            else:
                Q[f] = cf[f]
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            outv[i] = V[i]
    for k in range(nnl):
        v = nlist[k]
        outv[v] = V[v] + node_src[v]
        _add_kahan(acc, 0, node_src[v])
        node_in[v] += node_src[v]
    for k in range(len(s_node)):
        v = s_node[k]
        if not in_list[v] and node_src[v] > 0.0 and is_unknown[v]:
            outv[v] = V[v] + node_src[v]
    for k in range(len(p_node)):
        outv[p_node[k]] -= dt * p_q[k]
        if p_to[k] >= 0:
            outv[p_to[k]] += dt * p_q[k]
        else:
            _add_kahan(acc, 2, dt * p_q[k])
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            q = dt * Q[f]
            outv[fL[f]] -= q
            outv[fR[f]] += q
    _limit_outflows(dt, r_list, nlist, net, is_unknown, Q, uf, Af, outv)
    for kk in range(nrl):
        rd = r_list[kk]
        f0 = r_face0[rd]
        for f in range(f0, f0 + r_ncell[rd] + 1):
            q = dt * Q[f]
            if q == 0.0:
                continue
            L = fL[f]
            R = fR[f]
            # flow into or out of a boundary of known level
            if not is_unknown[R] and R < n_nodes:
                node_out[R] += q
                if q > 0.0:
                    _add_kahan(acc, 2, q)
                else:
                    _add_kahan(acc, 0, -q)
            if not is_unknown[L] and L < n_nodes:
                node_out[L] -= q
                if q > 0.0:
                    _add_kahan(acc, 0, q)
                else:
                    _add_kahan(acc, 2, -q)
    # commit volumes and levels of the unknowns
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        wet = False
        for i in range(c0, c0 + r_ncell[rd]):
            wet |= _commit(i, outv[i], V, eta, etak, vz0, acc)
        f0 = r_face0[rd]
        fnd = f0 + r_ncell[rd]
        if not wet and eta[r_from[rd]] - fz[f0] <= H_EPS and eta[r_to[rd]] - fz[fnd] <= H_EPS:
            # dry again: leaves the active set with its faces at rest
            r_active[rd] = False
            for f in range(f0, fnd + 1):
                Q[f] = 0.0
                uf[f] = 0.0
                Af[f] = 0.0
                mode[f] = 0
    for k in range(nnl):
        v = nlist[k]
        _commit(v, outv[v], V, eta, etak, vz0, acc)
    for k in range(len(s_node)):
        v = s_node[k]
        if not in_list[v] and node_src[v] > 0.0 and is_unknown[v]:
            _commit(v, outv[v], V, eta, etak, vz0, acc)
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            if not math.isfinite(eta[i]):
                return ERR_NAN, dt, i
    return OK, dt, lim


@jit
def _zero_active(x, r_list, r_cell0, r_ncell, r_from, r_to):
    """x = 0 in the cells of the active roadways and at their end nodes (what the faces of
    the active roadways touch), leaving the rest of the mine alone."""
    for kk in range(len(r_list)):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            x[i] = 0.0
        x[r_from[rd]] = 0.0
        x[r_to[rd]] = 0.0


@nb.njit(cache=True, inline='always')
def _outflow_volume(i, f, dt, fL, fR, Q):
    """Volume (m^3) face f carries out of volume i in the step; 0 if it flows in."""
    q = Q[f]
    if (fL[f] == i and q > 0.0) or (fR[f] == i and q < 0.0):
        return dt * abs(q)
    return 0.0


@nb.njit(cache=True, inline='always')
def _scale_outflow(i, f, s, dt, fL, fR, Q, uf, Af, outv):
    """Cut face f's discharge by the fraction s if it leaves volume i; returns the
    volume (m^3) no longer passed on, which stays in i and is missing from the other side."""
    kept = s * _outflow_volume(i, f, dt, fL, fR, Q)
    if kept == 0.0:
        return 0.0
    Q[f] -= s * Q[f]
    if Af[f] > 0.0:
        uf[f] = Q[f] / Af[f]
    other = fR[f] if fL[f] == i else fL[f]
    outv[other] -= kept
    return kept


@jit
def _limit_outflows(dt, r_list, nlist, net, is_unknown, Q, uf, Af, outv):
    """Positivity without creating water: where the new volume ``outv`` of a volume
    would be negative (its outflows exceed what it held by the level solver's residual,
    ~1e-9 of a volume, or by more where the solver stopped early) its outgoing
    discharges are cut in proportion until it ends empty, and the volumes downstream
    receive that much less. Repeated a few passes in case that empties a neighbour; a
    residue left after that is clipped and booked by _commit."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    (r_cell0, r_ncell, r_face0, r_from, r_to) = net[2]
    ptr, adj = net[3]
    for _ in range(6):
        found = False
        for kk in range(len(r_list)):
            rd = r_list[kk]
            c0 = r_cell0[rd]
            f0 = r_face0[rd]
            for i in range(c0, c0 + r_ncell[rd]):
                if outv[i] >= 0.0:
                    continue
                fa = f0 + (i - c0)
                out = _outflow_volume(i, fa, dt, fL, fR, Q) + _outflow_volume(i, fa + 1, dt, fL, fR, Q)
                if out <= 0.0:
                    continue
                found = True
                s = min(1.0, -outv[i] / out)
                outv[i] += _scale_outflow(i, fa, s, dt, fL, fR, Q, uf, Af, outv)
                outv[i] += _scale_outflow(i, fa + 1, s, dt, fL, fR, Q, uf, Af, outv)
        for k in range(len(nlist)):
            v = nlist[k]
            if outv[v] >= 0.0 or not is_unknown[v]:
                continue
            out = 0.0
            for a in range(ptr[v], ptr[v + 1]):
                out += _outflow_volume(v, adj[a], dt, fL, fR, Q)
            if out <= 0.0:
                continue
            found = True
            s = min(1.0, -outv[v] / out)
            for a in range(ptr[v], ptr[v + 1]):
                outv[v] += _scale_outflow(v, adj[a], s, dt, fL, fR, Q, uf, Af, outv)
        if not found:
            return


@jit
def _commit(i, vnew, V, eta, etak, vz0, acc):
    """Store the new volume; a negative rounding residue is clipped and booked."""
    if vnew <= 0.0:
        if vnew < 0.0:
            _add_kahan(acc, 4, -vnew)
        V[i] = 0.0
        eta[i] = vz0[i]
        return False
    V[i] = vnew
    eta[i] = max(etak[i], vz0[i])
    return True


@jit
def _interp_curve(hh, qq, k0, k1, lift):
    if lift <= hh[k0]:
        return qq[k0]
    for k in range(k0, k1 - 1):
        if lift <= hh[k + 1]:
            return qq[k] + (qq[k + 1] - qq[k]) * (lift - hh[k]) / (hh[k + 1] - hh[k])
    return 0.0 if k1 - k0 > 1 else qq[k0]


DG_MIN = 1e-9   # m^2: keeps the Jacobian regular where a volume is dry and uncoupled


@jit
def _nested_newton(net, topo, st, wk, r_list, nlist, tol, stats, warm, src_nodes):
    """Solve V(eta) + T eta = b. Returns -1 on success, else the volume that failed.

    Outer iterations linearise the concave part V2 of V = V1 - V2 at eta^k; inner
    Newton iterations solve the convex remainder. From the cold start (V2 = 0, every
    volume below its peak) both converge monotonically (Casulli & Zanolli 2012), so a
    fixed iteration cap is a safe failure detector.

    ``warm``: the first outer iterate linearises V2 at the old levels instead. Where a
    pressurised roadway's level hardly moves in a step this is already the solution's
    linearisation and one outer iteration suffices (3 -> 1 on a surcharged mine), but
    monotone convergence is not guaranteed: the caller falls back to the cold start when
    this returns a failure. A non-finite increment counts as a failure, never as
    convergence.
    """
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    (r_cell0, r_ncell, r_face0, r_from, r_to) = net[2]
    is_unknown = topo[7]
    (V, eta, Q, Af, uf, mode, sgnf, cf, df, r_active, node_src, node_uin) = st
    (E, Xr, Xa, Xb, cp, dinv, ndiag, nrhs, w_ab, w_ba, cz, cpv, cq, cr) = wk[0]
    (b, Dg, Fres, delta, etak, V2k, P2k, outv, r_list_buf, n_list_buf, in_list) = wk[1]
    nrl = len(r_list)
    nnl = len(nlist)
    # boundary (and idle) nodes enter the face sums with their own level; the nodes read
    # are the ends of the active roadways, the listed nodes and the source nodes
    for kk in range(nrl):
        rd = r_list[kk]
        etak[r_from[rd]] = eta[r_from[rd]]
        etak[r_to[rd]] = eta[r_to[rd]]
    for k in range(nnl):
        etak[nlist[k]] = eta[nlist[k]]
    for k in range(len(src_nodes)):
        etak[src_nodes[k]] = eta[src_nodes[k]]
    # the outer iteration starts below every peak, where V2 = 0 (monotone convergence);
    # the inner Newton starts from the old levels, a good guess
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            V2k[i] = 0.0
            P2k[i] = 0.0
            etak[i] = eta[i]
    for k in range(nnl):
        v = nlist[k]
        V2k[v] = 0.0
        P2k[v] = 0.0
    if warm:
        _linearise_v2(r_list, nlist, r_cell0, r_ncell, etak, net, V2k, P2k)
    # a volume that at least doubles in the step (a wetting front) starts from the level
    # that would hold its new water on its own: from its old, nearly dry level Newton
    # would overshoot (the plan area is ~0 at a dry floor) and then only halve its
    # way back down, 5 to 10 iterations for the whole network
    vol = net[0]
    for kk in range(nrl):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            if b[i] > 2.0 * V[i]:
                etak[i] = level_holding(i, b[i], etak[i], vol)
    for k in range(nnl):
        v = nlist[k]
        if b[v] > 2.0 * V[v]:
            etak[v] = level_holding(v, b[v], etak[v], vol)
    for outer in range(40):
        if outer > 0:
            _linearise_v2(r_list, nlist, r_cell0, r_ncell, etak, net, V2k, P2k)
        converged = False
        dprev = math.inf
        for inner in range(60):
            # residual F and Jacobian diagonal at the inner iterate (held in etak)
            for kk in range(nrl):
                rd = r_list[kk]
                c0 = r_cell0[rd]
                for i in range(c0, c0 + r_ncell[rd]):
                    _res_diag(i, etak, net, V2k, P2k, b, Fres, Dg)
            for k in range(nnl):
                _res_diag(nlist[k], etak, net, V2k, P2k, b, Fres, Dg)
            for kk in range(nrl):
                rd = r_list[kk]
                f0 = r_face0[rd]
                for f in range(f0, f0 + r_ncell[rd] + 1):
                    e = E[f]
                    if e != 0.0:
                        L = fL[f]
                        R = fR[f]
                        flux = e * (etak[L] - etak[R])
                        Fres[L] += flux
                        Fres[R] -= flux
            # Newton step: J delta = -F
            for kk in range(nrl):
                rd = r_list[kk]
                c0 = r_cell0[rd]
                for i in range(c0, c0 + r_ncell[rd]):
                    Fres[i] = -Fres[i]
            for k in range(nnl):
                Fres[nlist[k]] = -Fres[nlist[k]]
            # inexact Newton (Eisenstat & Walker 1996): the linear solve need only shrink
            # the Newton residual by 1e-6; the increments' test below sets the accuracy
            # (10k-roadway mine, 24 h: 10.6 s at 1e-12, 9.8 s at 1e-6, same Newton count)
            its = _solve_linear(Dg, Fres, delta, net, topo, wk[0], r_list, nlist, 1e-6)
            stats[0] += 1.0
            stats[1] += its
            dmax = 0.0
            emax = 0.0
            # max() may drop a NaN; a NaN in any increment makes this sum NaN
            probe = 0.0
            for kk in range(nrl):
                rd = r_list[kk]
                c0 = r_cell0[rd]
                for i in range(c0, c0 + r_ncell[rd]):
                    etak[i] += delta[i]
                    probe += delta[i]
                    dmax = max(dmax, abs(delta[i]))
                    emax = max(emax, abs(etak[i]))
            for k in range(nnl):
                v = nlist[k]
                etak[v] += delta[v]
                probe += delta[v]
                dmax = max(dmax, abs(delta[v]))
                emax = max(emax, abs(etak[v]))
            if not (math.isfinite(probe) and math.isfinite(dmax) and math.isfinite(emax)):
                return _worst(r_list, nlist, delta, r_cell0, r_ncell)
            # converged when what is left to move is below the tolerance: this increment,
            # or the remaining increments of a contracting sequence, d r / (1 - r) with
            # r = d / d_prev (an overestimate once Newton converges quadratically), which
            # saves the iteration that would only confirm convergence
            thr = tol * (1.0 + emax)
            r = dmax / dprev if inner > 0 else 1.0
            if dmax <= thr or (r < 0.5 and dmax * r / (1.0 - r) <= thr):
                converged = True
                break
            dprev = dmax
        if not converged:
            return _worst(r_list, nlist, delta, r_cell0, r_ncell)
        # outer convergence: the linearisation point no longer moves
        moved = 0.0
        for kk in range(nrl):
            rd = r_list[kk]
            c0 = r_cell0[rd]
            for i in range(c0, c0 + r_ncell[rd]):
                moved = max(moved, _v2_moved(i, etak, net, V2k, P2k))
        for k in range(nnl):
            moved = max(moved, _v2_moved(nlist[k], etak, net, V2k, P2k))
        if moved <= tol * (1.0 + emax):
            return -1
    return _worst(r_list, nlist, delta, r_cell0, r_ncell)


@jit
def level_holding(v, target, eta_lo, vol):
    """Level (m) at which volume v holds ``target`` m^3, from a level ``eta_lo`` that
    holds less: the bracket grows geometrically from 10 um, then safeguarded Newton.
    Used as a starting guess only, so it stops at 1e-6 relative."""
    h = 1e-5
    lo = eta_lo
    hi = lo + h
    for _ in range(40):
        Vh = volume_split(v, hi, vol)[0]
        if Vh >= target:
            break
        lo = hi
        h *= 4.0
        hi = lo + h
    e = hi
    for _ in range(8):
        r = volume_split(v, e, vol)
        if r[1] <= 0.0:
            break
        en = e - (r[0] - target) / r[1]
        if not (lo < en < hi):
            en = 0.5 * (lo + hi)
        if r[0] > target:
            hi = e
        else:
            lo = e
        if abs(en - e) <= 1e-6 * (hi - lo + abs(e - eta_lo)):
            return en
        e = en
    return e


@jit
def _worst(r_list, nlist, delta, r_cell0, r_ncell):
    w = -1
    dm = -1.0
    for kk in range(len(r_list)):
        rd = r_list[kk]
        for i in range(r_cell0[rd], r_cell0[rd] + r_ncell[rd]):
            if abs(delta[i]) > dm or not math.isfinite(delta[i]):
                dm = abs(delta[i]) if math.isfinite(delta[i]) else 1e300
                w = i
    for k in range(len(nlist)):
        i = nlist[k]
        if abs(delta[i]) > dm or not math.isfinite(delta[i]):
            dm = abs(delta[i]) if math.isfinite(delta[i]) else 1e300
            w = i
    return max(w, 0)


@jit
def _linearise_v2(r_list, nlist, r_cell0, r_ncell, etak, net, V2k, P2k):
    """Linearise V2 of every active volume at the levels etak."""
    for kk in range(len(r_list)):
        rd = r_list[kk]
        c0 = r_cell0[rd]
        for i in range(c0, c0 + r_ncell[rd]):
            _set_v2(i, etak, net, V2k, P2k)
    for k in range(len(nlist)):
        _set_v2(nlist[k], etak, net, V2k, P2k)


@nb.njit(cache=True, inline='always')
def _set_v2(i, etak, net, V2k, P2k):
    """Linearise V2 = V1 - V at etak; stored as intercept V2k and slope P2k."""
    e = etak[i]
    V, P, V1, P1 = volume_split(i, e, net[0])
    V2k[i] = (V1 - V) - (P1 - P) * e
    P2k[i] = P1 - P


@jit
def _v2_moved(i, etak, net, V2k, P2k):
    """How far (as a level, m) V2 at the new iterate lies off its linearisation."""
    e = etak[i]
    V, P, V1, P1 = volume_split(i, e, net[0])
    gap = abs((V1 - V) - (V2k[i] + P2k[i] * e))
    return gap / max(P1, 1e-6)


@jit
def _res_diag(i, etak, net, V2k, P2k, b, Fres, Dg):
    e = etak[i]
    V, P, V1, P1 = volume_split(i, e, net[0])
    Fres[i] = V1 - (V2k[i] + P2k[i] * e) - b[i]
    Dg[i] = max(P1 - P2k[i], DG_MIN)


@nb.njit(cache=True, inline='always')
def node_speed(v, net, uf, Q, Af):
    """Largest flow speed (m/s) in the faces that touch node v."""
    ptr, adj = net[3]
    s = 0.0
    for k in range(ptr[v], ptr[v + 1]):
        f = adj[k]
        if Af[f] > 0.0:
            s = max(s, abs(Q[f]) / Af[f])
    return s


@jit
def _hazard_crossing(t0, dt, h_old, h_new):
    """Time at which a quantity linear over the step crosses 1 (h_old < 1 <= h_new)."""
    if h_new <= h_old:
        return t0 + dt
    return t0 + dt * (1.0 - h_old) / (h_new - h_old)


@jit
def update_hazards(t0, dt, net, st, hz, thr, in_list):
    """Per-step hazard bookkeeping: first arrival, impassable, max depth, roadway full.
    ``in_list``: the step's listed nodes (unknowns that hold water or touch an active
    roadway); no other node but a free outfall can have water or a hazard to update."""
    vkind = net[0][0]
    node_z = net[5]
    (r_cell0, r_ncell, r_face0, r_from, r_to) = net[2]
    (V, eta, Q, Af, uf, mode, sgnf, cf, df, r_active, node_src, node_uin) = st
    (d_old, arrival, impassable, maxdepth, filled, maxq, vfull, t_depth, t_dv, dv_old, crown_end) = hz
    arr_d = thr[0]
    imp_d = thr[1]
    imp_dv = thr[2]
    n_nodes = len(d_old)
    t1 = t0 + dt
    bc = net[4]
    for v in range(n_nodes):
        fixed = vkind[v] == FIXED
        if fixed:
            # a fixed-level outlet holds its water from the start: 1 m deep at every report
            # and yet 'not reached' when it was skipped here (an outlet is a safe place)
            d = max(bc[v] - node_z[v], 0.0)
        else:
            # (a node beside a wet face is an end of an active roadway, so listed: walking
            # every dry node's faces here cost ~20 ns a node a step, most of what the dry part
            # of a large mine cost)
            if not in_list[v] and d_old[v] == 0.0 and vkind[v] != FREE:
                continue
            d = node_water_depth(v, net, eta, V, Af, mode, Q)
        if d > maxdepth[v]:
            maxdepth[v] = d
        if math.isnan(arrival[v]) and d >= arr_d:
            if fixed:
                arrival[v] = t0
            else:
                arrival[v] = t0 + dt * (arr_d - d_old[v]) / (d - d_old[v]) if d > d_old[v] else t1
        # the two hazards separately (depth alone, depth x speed alone), and whichever first
        hd = d / imp_d
        hdv = d * node_speed(v, net, uf, Q, Af) / imp_dv
        if math.isnan(t_depth[v]) and hd >= 1.0:
            t_depth[v] = t0 if fixed else _hazard_crossing(t0, dt, d_old[v] / imp_d, hd)
        if math.isnan(t_dv[v]) and hdv >= 1.0:
            t_dv[v] = _hazard_crossing(t0, dt, dv_old[v], hdv)
        if math.isnan(impassable[v]):
            # whichever criterion crossed first, at its own crossing: interpolating the
            # larger of the two (a convex function, above both over the step) put the
            # time before either (146.045 s against the depth's 146.070 s)
            if math.isnan(t_dv[v]):
                impassable[v] = t_depth[v]
            elif math.isnan(t_depth[v]):
                impassable[v] = t_dv[v]
            else:
                impassable[v] = min(t_depth[v], t_dv[v])
        d_old[v] = d
        dv_old[v] = hdv
    for rd in range(len(r_cell0)):
        if not r_active[rd]:
            continue
        f0 = r_face0[rd]
        n = r_ncell[rd]
        qm = abs(0.5 * (Q[f0 + n // 2] + Q[f0 + (n + 1) // 2]))
        if qm > maxq[rd]:
            maxq[rd] = qm
        if not math.isnan(filled[rd]):
            continue
        if _end_over_crown(rd, net, eta, V, crown_end):
            filled[rd] = t1
        elif n == 0:
            # a shaft of one segment: both ends over the crown at its one face
            if min(eta[r_from[rd]], eta[r_to[rd]]) >= net[1][2][f0] + net[1][8][f0]:
                filled[rd] = t1
        else:
            c0 = r_cell0[rd]
            for i in range(c0, c0 + n):
                if V[i] >= vfull[i] * (1.0 - 1e-9):
                    filled[rd] = t1
                    break


@jit
def _end_level(v, net, eta, V):
    """The water level (m) a roadway's end meets at node v: a fixed outlet's level, an
    unknown node's level where it holds water; -inf at a free outfall or a dry node."""
    vkind = net[0][0]
    if vkind[v] == FIXED:
        return net[4][v]
    if vkind[v] == FREE or not V[v] > 0.0:
        return -math.inf
    return eta[v]


@jit
def _end_over_crown(rd, net, eta, V, crown_end):
    """True when the water at one of roadway rd's end nodes stands over the roadway's crown
    at that end (``crown_end[rd]``: from, to): its mouth is closed to the roof. Its cells
    alone said so only once a whole cell was full, i.e. the level over the crown at the
    cell's far edge: on a 3.6 % drift rising from a flooded junction that was 1 m over the
    crown at the junction at 20 m cells (filled 12,808 s at 20 m, 10,778 s at 2.5 m); a
    roadway of one segment needed both ends over the crown at its middle. Not for shafts,
    whose 'crown' at an end is no roof."""
    fkind = net[1][4]
    (r_cell0, r_ncell, r_face0, r_from, r_to) = net[2]
    if fkind[r_face0[rd]] == FACE_SHAFT:
        return False
    return (_end_level(r_from[rd], net, eta, V) >= crown_end[rd, 0]
            or _end_level(r_to[rd], net, eta, V) >= crown_end[rd, 1])


@jit
def advance(t, dt_prev, t_end, net, topo, st, wk, src, pmp, prm, acc, hz, thr, max_steps):
    """Step from t to t_end. Returns (status, t, dt_prev, steps, where)."""
    steps = 0
    while t < t_end - 1e-9 * max(1.0, abs(t_end)):
        status, dt, where = step(t, dt_prev, t_end, net, topo, st, wk, src, pmp, prm, acc)
        if status == ERR_NEWTON and prm[6] != 0.0:
            # the step again with first-order face depths, which keep the level system
            # monotone: with the van Leer depths a wetting front in a sloping circular
            # roadway (its top width 0 at the invert) stopped every run within seconds, at
            # any cell size and rate (the faces' state is recomputed from Q and the levels,
            # which a failed step leaves as they were)
            lim = prm[6]
            prm[6] = 0.0
            status, dt, where = step(t, dt_prev, t_end, net, topo, st, wk, src, pmp, prm, acc)
            prm[6] = lim
        if status != OK:
            return status, t, dt, steps, where
        if dt < prm[5] and t_end - t > prm[5]:
            return ERR_DT, t, dt, steps, where
        update_hazards(t, dt, net, st, hz, thr, wk[1][10])
        t += dt
        if t_end - t < 1e-9 * max(1.0, abs(t_end)):
            t = t_end
        # a step cut short by the report time should not shrink the next one
        dt_prev = max(dt, dt_prev) if t == t_end else dt
        steps += 1
        if steps >= max_steps:
            break
    return OK, t, dt_prev, steps, -1


@jit
def _manning_speed(n, R, slope):
    """Speed (m/s) of uniform flow of hydraulic radius R under an energy slope."""
    if n <= 0.0 or R <= 0.0 or slope <= 0.0:
        return 0.0
    return R ** (2.0 / 3.0) * math.sqrt(slope) / n


@jit
def arriving_speed(handed_m_s, own_m_s):
    """Speed (m/s, leaving a node into a roadway) of the water a roadway's end face takes
    in: what a coupled patch handed over with its water at that node, else the face's
    own (a node's pool carries no momentum of its own in the network)."""
    if math.isnan(handed_m_s):
        return own_m_s
    return handed_m_s


@jit
def _momentum_coefficients(f, rd, f0, n, dt, net, Q, uf, Af, sgnf, eta, ymean, cf, df, advect, node_uin):
    """c_f and d_f of a normal face: Q^{n+1} = c_f - d_f (eta_R - eta_L)^{n+1}."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    j = f - f0
    u = uf[f]
    A = Af[f]
    ua = u
    if advect and u != 0.0:
        # Stelling & Duinmeijer (2003): where the flow decelerates along its direction
        # (expansions, bores, a front fed from behind) momentum is conserved and the
        # velocity is carried at the speed of the water arriving; where it accelerates
        # (contractions) the velocity form u du/dx conserves the energy head.
        # the speed of the water arriving: the upstream face's, or at a roadway's end the
        # speed a coupled patch handed over with its water there (node_uin, m/s leaving
        # the node; NaN where none was: the node's pool then passes the face's own speed on)
        if u > 0.0:
            uup = uf[f - 1] if j > 0 else arriving_speed(node_uin[fL[f]], u)
        else:
            uup = uf[f + 1] if j < n else -arriving_speed(node_uin[fR[f]], -u)
        q = Q[f]
        if abs(uup) > abs(u):
            qbl = 0.5 * (Q[f - 1] + q) if j > 0 else q
            qbr = 0.5 * (q + Q[f + 1]) if j < n else q
            usl = (uf[f - 1] if qbl > 0.0 else u) if j > 0 else (uup if u > 0.0 else u)
            usr = (u if qbr > 0.0 else uf[f + 1]) if j < n else (uup if u < 0.0 else u)
            adv = ((qbr * usr - qbl * usl) - u * (qbr - qbl)) / (A * fdx[f])
        else:
            adv = abs(u) * (u - uup) / fdx[f]
        ua = u - dt * adv
        # advection moves momentum about; it may neither reverse the flow nor create a
        # speed faster than its neighbours'
        if ua * u < 0.0:
            ua = 0.0
        umax = max(abs(u), abs(uup))
        if j > 0:
            umax = max(umax, abs(uf[f - 1]))
        if j < n:
            umax = max(umax, abs(uf[f + 1]))
        if abs(ua) > umax:
            ua = math.copysign(umax, ua)
    fu = A * ua
    if fkind[f] == FACE_SHAFT:
        Rh = sections.hydraulic_radius(fshape[f], fw[f], fh[f], ftop[f], fh[f] + 1.0)
    else:
        up = fL[f] if sgnf[f] > 0.0 else fR[f]
        yf = upwind_depth(f, up, net, eta, ymean)
        Rh = sections.hydraulic_radius(fshape[f], fw[f], fh[f], ftop[f], yf)
    # friction (and the face's loss) per unit speed, k |u| u, linearised about the speed the
    # face reaches this step under the present level gradient: the root of
    # |u| (1 + k |u|) = |u_a + g dt S| (friction implicit in the speed). A face starting from
    # rest gets its friction at once (a frictionless start would drain a freshly wetted cell
    # in one step); flow that is established gets k |u| u exactly. The Manning speed of the
    # level gradient, used before, ignores the acceleration: where a drawdown speeds the
    # water up it over-counted friction, and the drawdown to a free outfall stood 5 % high
    # at 0.25 m cells (tests/test_floodnet_analytic.py)
    k = dt * floss[f] / (2.0 * fdx[f])
    if Rh > 0.0:
        k += dt * G * fn[f] * fn[f] / Rh ** (4.0 / 3.0)
    b = abs(ua + G * dt * (eta[fL[f]] - eta[fR[f]]) / fdx[f])
    au = 2.0 * b / (1.0 + math.sqrt(1.0 + 4.0 * k * b))
    gam = k * au
    cf[f] = fu / (1.0 + gam)
    df[f] = G * dt * A / (fdx[f] * (1.0 + gam))


@jit
def shaft_crest(shape, w, h, top):
    """Crest length (m) of water pouring into (or out of) a shaft: its perimeter."""
    p = sections.wetted_perimeter(shape, w, h, top, h + 1.0)
    if shape == sections.RECTANGLE:
        p -= w    # the perimeter of a full rectangle counts its roof twice over the floor
    return p


@jit
def free_outfall_depth(v, net, Q):
    """Depth (m) of the water leaving a free outfall: the control depth of what flows
    out, the critical depth at a roadway's brink, the weir head over a shaft collar
    (from the last step's outflow). Measured at the brink: the outfall's last face lies
    half a cell up the roadway, and counting its height over the node's floor would
    make a trickle read as a pool."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    node_ptr, node_adj = net[3]
    depth = 0.0
    for k in range(node_ptr[v], node_ptr[v + 1]):
        f = node_adj[k]
        q = Q[f] if fR[f] == v else -Q[f]
        if q <= 0.0:
            continue
        if fkind[f] == FACE_SHAFT:
            crest = shaft_crest(fshape[f], fw[f], fh[f], ftop[f])
            y = (q / (WEIR_C * crest * math.sqrt(G))) ** (2.0 / 3.0)
        else:
            y = critical_depth(fshape[f], fw[f], fh[f], ftop[f], q)
        depth = max(depth, y)
    return depth


@jit
def _volume_surface(u, net, eta, V, Q, fshape_f, fw_f, fh_f, ftop_f):
    """(depth m, surface m, floor m) of the water in volume u as a stream sees it: a
    cell's mean depth (its volume over its length, as a section depth of the roadway's
    section), its level and the floor at its centre; a node's water over its floor (a
    free outfall's control depth, a fixed outlet's level). Levels, not floor plus depth,
    so that still water is level whatever the section and wherever it stands over a
    roof."""
    vkind = net[0][0]
    if u >= len(net[5]):
        p = net[0][2][u]
        zc = 0.5 * (net[0][5][p] + net[0][6][p])
        y = sections.depth_from_area(fshape_f, fw_f, fh_f, ftop_f, V[u] / net[0][7][p]) if V[u] > 0.0 else 0.0
        return y, eta[u] if V[u] > 0.0 else zc, zc
    z = net[5][u]
    if vkind[u] == FREE:
        y = free_outfall_depth(u, net, Q)
    elif vkind[u] == FIXED:
        y = max(net[4][u] - z, 0.0)
    else:
        y = max(eta[u] - z, 0.0)
    return y, z + y, z


@jit
def node_water_depth(v, net, eta, V, Af, mode, Q):
    """Depth of water at node v (m). A node's volume holds the half segments of its
    roadways at one level: the water's surface where it stands still, but not where it
    runs down a slope past the node. There the stream's surface falls with the floor,
    the node's level lies below it at the node by up to half a segment's fall, and on a
    steep slope the node's water ponds below its floor (on a 2 % roadway carrying a
    stream 0.124 m deep, the level over the floor of a node between two roadways read
    0.094 m at 5 m cells, 0.046 m at 12 m). So the depth is the deepest of

    * the pool: the node's level over its floor;
    * each stream arriving: the flow depth in the face that brings it, never deeper
      than its surface stands over the node's floor (a pool rising up a slope);
    * each stream leaving down a roadway: the mean depth of the cell it runs into,
      weighted by phi, how much of the floor's fall between that cell and the volume
      beyond it the surface (the volumes' levels) follows (1 a stream, 0 a pool:
      ``stream_fraction``; beyond a one-cell roadway, the floor of its own end, on a
      step if it has one), and the pool depth by 1 - phi; so water at rest reads its
      level, a stream its depth, and the depth is continuous as one turns into the other.

    A roadway too short for a cell of its own joins two nodes' water and carries no
    stream of its own: it gives no leaving stream, and its face's depth (the far node's
    level over its invert) counts as an arriving stream only where this node's water
    ponds below its floor.
    Shafts and roadways that end over a step (``fdrop``) count for neither: what falls
    down them lands in the node's pool. A node whose water leaves that way is a brink: a
    stream arriving there counts with the critical depth of its flow, or its own depth
    where that is less.
    At a free outfall, the control depth of the outflow."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    node_ptr, node_adj = net[3]
    z = net[5][v]
    vkind = net[0][0]
    if vkind[v] == FREE:
        return free_outfall_depth(v, net, Q)
    pool = max(eta[v] - z, 0.0)
    d = pool
    # a node whose water leaves down a shaft or over a step is a brink
    brink = False
    for k in range(node_ptr[v], node_ptr[v + 1]):
        f = node_adj[k]
        if fdrop[f] and mode[f] != 0 and (Q[f] > 0.0 if fL[f] == v else Q[f] < 0.0):
            brink = True
    for k in range(node_ptr[v], node_ptr[v + 1]):
        f = node_adj[k]
        if mode[f] == 0 or not Af[f] > 0.0 or fdrop[f]:
            # shafts, and roadways that end over a step: what falls down them lands in the
            # node's water, and what leaves by them starts above it
            continue
        forward = fL[f] == v
        leaving = Q[f] > 0.0 if forward else Q[f] < 0.0
        D = fR[f] if forward else fL[f]
        if not leaving and brink and D >= len(net[5]):
            # a stream arriving at a brink passes it at the critical depth of its flow, or
            # at its own depth if that is less (supercritical): the face's depth, drawn down
            # towards the fall, read 0.04-0.07 m for a 1 m3/s stream 0.21 m deep pouring
            # into a shaft, under the 5 cm arrival depth at 12-20 m cells (a free outlet
            # at the same place reads its critical depth, 0.185 m)
            yc = critical_depth(fshape[f], fw[f], fh[f], ftop[f], abs(Q[f]))
            yD = _volume_surface(D, net, eta, V, Q, fshape[f], fw[f], fh[f], ftop[f])[0]
            d = max(d, min(yc, yD))
        if not leaving:
            # a face between two nodes (a roadway too short for a cell of its own) carries
            # the far node's level over its invert, not a stream here: it stands in only
            # where this node's water ponds below its floor
            if D >= len(net[5]) or eta[v] < z:
                # the face's (limited) flow depth of the step, but no more than the water
                # upwind stands over its invert now: Af is the area at the step's start,
                # 2.8 cm high after a 100 s step of a pump drawing a full 3 m roadway down
                # (tests/test_floodnet_analytic.py)
                y = min(sections.depth_from_area(fshape[f], fw[f], fh[f], ftop[f], Af[f]), max(eta[D] - fz[f], 0.0))
                d = max(d, min(y, fz[f] + y - z))
            continue
        if D < len(net[5]):
            # a roadway too short for a cell of its own ends in another node's water
            continue
        yD, sD, zD = _volume_surface(D, net, eta, V, Q, fshape[f], fw[f], fh[f], ftop[f])
        if yD <= d:
            continue
        f2 = f + 1 if forward else f - 1
        DD = fR[f2] if forward else fL[f2]
        yDD, sDD, zDD = _volume_surface(DD, net, eta, V, Q, fshape[f], fw[f], fh[f], ftop[f])
        if DD < len(net[5]):
            # the roadway's own end, which may stand on a step above the node's floor:
            # water pooled below the step does not reach the stream
            zDD = 2.0 * fz[f2] - zD
            if sDD < zDD:
                sDD = zDD
        phi = stream_fraction(sD - sDD, zD - zDD)
        d = max(d, pool + phi * (yD - pool))
    return d


@jit
def stream_fraction(surface_fall, floor_fall):
    """How much of the floor's fall (m) between two volumes the water's surface follows
    (its fall, m), in [0, 1]: 1 in a stream running down the slope (uniform flow falls
    with the floor; more, drawn down to an outfall), 0 in water standing level; 0 where
    the floor does not fall."""
    if not floor_fall > 1e-9:
        return 0.0
    return min(max(surface_fall / floor_fall, 0.0), 1.0)


@jit
def slot_areas(net, out):
    """Plan area (m^2) of each volume's water surface when it stands far above every
    roof: the Preissmann slot of its full parts (zero for a volume with none)."""
    vz0 = net[0][1]
    for v in range(len(out)):
        out[v] = _vol(v, vz0[v] + 1.0e5, net)[1]


@jit
def any_open_volume(net, eta, V, is_unknown, slot_area):
    """Whether any of the model's unknown volumes is dry or has a free surface (a plan
    area at its level above its slot's); False means the water is confined everywhere.
    Dry volumes come first in a mine that is filling, so the scan usually stops at once."""
    for v in range(len(V)):
        if is_unknown[v] and (V[v] <= 0.0 or _vol(v, eta[v], net)[1] > slot_area[v] * (1.0 + 1e-6) + 1e-12):
            return True
    return False


@jit
def _shaft_fill_dt(f, t, net, V, Q, src, n_nodes, node_ptr, node_adj, q_over):
    """The longest step (s) after which the water rising below shaft face f stands no more
    than 1 cm over it (infinite when nothing fills towards it; at least 1e-3 s): the room
    left below the face plus 1 cm of the volume's slot, over what flows in: its other
    faces' last inflows (outflows not netted off: a roadway taking 0.9 m^3/s of a 2 m^3/s
    inrush filled during the step and stopped, and the node overfilled by 27 m^3, 633 m of
    head), at a node its inrush's rate now, and ``q_over`` pouring in over the face."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    vkind = net[0][0]
    vz0 = net[0][1]
    lo = fL[f] if vz0[fL[f]] < vz0[fR[f]] else fR[f]
    hi = fR[f] if lo == fL[f] else fL[f]
    if vkind[lo] >= FIXED or not V[lo] > 0.0:
        return math.inf
    # the level at which the face opens: over its invert, or over the collar where the
    # shaft's top is a free outfall (its weir's crest, _face_geometry)
    crest = max(fz[f], net[5][hi]) if vkind[hi] == FREE else fz[f]
    room = _vol(lo, crest + 0.01, net)[0] - V[lo]
    if not room > 0.0:
        return math.inf
    q_in = q_over
    if lo < n_nodes:
        for k in range(node_ptr[lo], node_ptr[lo + 1]):
            g = node_adj[k]
            q_in += max(Q[g] if fR[g] == lo else -Q[g], 0.0)
        (s_node, s_kind, s_rate, s_ramp, s_tau, s_stop, s_t0, s_t1, s_tt, s_qq) = src
        for k in range(len(s_node)):
            if s_node[k] == lo:
                q_in += hydrograph_volume(s_kind[k], s_rate[k], s_ramp[k], s_tau[k], s_stop[k],
                                          s_tt[s_t0[k]:s_t1[k]], s_qq[s_t0[k]:s_t1[k]], t, t + 1.0)
    else:
        for g in (f - 1, f + 1):
            if g >= 0 and g < len(fL) and (fL[g] == lo or fR[g] == lo):
                q_in += max(Q[g] if fR[g] == lo else -Q[g], 0.0)
    if not q_in > 0.0:
        return math.inf
    return max(room / q_in, 1e-3)


@jit
def end_water_depth(v, f, net, eta, V, depth):
    """Depth (m) of the water that node v stands over the invert of face f, a roadway's
    end face. A node holds the half segments of its roadways, so the end face lies half a
    segment from the node and, where the roadway falls away from the node, its invert
    lies below the node's floor: the node's floor over it is not water. So the node's
    water counts only where it has some, and by its volume's level, which is also right
    for a pool that lies below the node's floor in the half segment falling to this face
    (a dry demo mine read 0.5-0.8 m in its sloping roadways and 6 m in its shafts when
    this took the node's floor plus depth). A fixed-level outlet: its level over the
    invert; a free outfall: the control depth of what flows out (the face lies half a
    cell up the roadway from the brink, ``free_outfall_depth``)."""
    vkind = net[0][0]
    fz = net[1][2]
    if vkind[v] == FREE:
        return depth[v]
    if vkind[v] == FIXED:
        return max(net[4][v] - fz[f], 0.0)
    if V[v] > 0.0:
        # and no deeper than the node's own depth: a stream running past the node holds
        # its level above the face's invert by up to the half segment's fall; a pool that
        # lies deeper over this face than at the node is deeper still in the cell beyond
        return max(min(eta[v] - fz[f], depth[v]), 0.0)
    return 0.0


@jit
def cell_water_depth(i, f_up, net, eta, V, Q):
    """The deepest water (m) in cell i of a roadway (its faces f_up and f_up + 1): a cell
    holds its water at one level, which is the surface of water standing in it (then the
    deepest water is that level over the cell's lowest floor) but not of a stream running
    down its slope, whose depth is the cell's mean depth (its volume over its length): on
    a 10 % incline with 12 m cells a stream 0.17 m deep holds the level of a pool 0.63 m
    deep at the cell's low end. As in ``node_water_depth``, the two are weighted by how
    much of the floor's fall towards the downhill neighbour the surface follows
    (``stream_fraction``: 1 a stream, 0 water at rest). A full cell: its level over its
    lowest floor (the piezometric head, over the roof)."""
    (fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fn, floss, froad) = net[1]
    vz0 = net[0][1]
    pool = eta[i] - vz0[i]
    if V[i] >= net[6][i] * (1.0 - 1e-9):
        return pool
    y, s, z = _volume_surface(i, net, eta, V, Q, fshape[f_up], fw[f_up], fh[f_up], ftop[f_up])
    # the downhill neighbour: through the face whose invert is the lower
    f = f_up if fz[f_up] < fz[f_up + 1] else f_up + 1
    nb = fL[f] if fR[f] == i else fR[f]
    yb, sb, zb = _volume_surface(nb, net, eta, V, Q, fshape[f], fw[f], fh[f], ftop[f])
    phi = stream_fraction(s - sb, z - zb)
    return max(pool + phi * (min(y, pool) - pool), 0.0)


@jit
def report_fields(net, eta, V, Af, mode, Q, r_crown, depth, level, edge_depth, edge_filled):
    """What a report shows, per node and roadway, in one pass (on the 10,000-roadway mine
    the per-node Python loop this replaces cost 0.3 s a report, more than the hour of
    flooding between two reports):

    depth: water depth at each node (m, node_water_depth; a fixed-level outlet's level over
    its floor); level: its water surface (m), the piezometric level where surcharged;
    edge_depth: the deepest water in each roadway (m), over its cells (cell_water_depth: a
    pool's over the cell's lowest floor, a stream's flow depth) or at its ends
    (end_water_depth);
    edge_filled: the fraction of each roadway's cells full to the roof (a roadway too short
    for a cell of its own: 1 when the water at both ends stands over its roof)."""
    vkind = net[0][0]
    fz = net[1][2]
    (r_cell0, r_ncell, r_face0, r_from, r_to) = net[2]
    bc = net[4]
    node_z = net[5]
    vfull = net[6]
    for v in range(len(depth)):
        if vkind[v] == FIXED:
            depth[v] = max(bc[v] - node_z[v], 0.0)
            level[v] = node_z[v] + depth[v]
        else:
            depth[v] = node_water_depth(v, net, eta, V, Af, mode, Q)
            level[v] = node_z[v] + depth[v]
            if vkind[v] < FIXED and eta[v] > level[v]:
                level[v] = eta[v]
    for rd in range(len(r_cell0)):
        c0 = r_cell0[rd]
        n = r_ncell[rd]
        f0 = r_face0[rd]
        d = max(end_water_depth(r_from[rd], f0, net, eta, V, depth),
                end_water_depth(r_to[rd], f0 + n, net, eta, V, depth))
        nfull = 0
        for i in range(c0, c0 + n):
            if V[i] > 0.0:
                d = max(d, cell_water_depth(i, f0 + (i - c0), net, eta, V, Q))
            if V[i] >= vfull[i] * (1.0 - 1e-9):
                nfull += 1
        edge_depth[rd] = d
        if n:
            edge_filled[rd] = nfull / n
        else:
            edge_filled[rd] = 1.0 if min(level[r_from[rd]], level[r_to[rd]]) >= fz[f0] + r_crown[rd] else 0.0
