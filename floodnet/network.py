"""Discretisation of a Mine into flat arrays of volumes and faces.

The scheme is staggered (Casulli & Stelling 2013; Stelling & Duinmeijer 2003): water
*volumes* carry the mass (mine nodes and roadway cells alike), *faces* carry the
discharge. A roadway of length L is cut into n cells of length L/n; its n+1 faces
are node_from | c0 | c1 | ... | c(n-1) | node_to. Volumes 0..n_nodes-1 are the mine's
nodes, in the mine's order; roadway cells follow, roadway by roadway.

Each roadway of length L is cut into n segments of length dx = L/n. Its n - 1
interior cells are volumes of their own; the half segments at its two ends belong to
the end nodes, so a junction's storage is the water standing in the roadways around
it (as in SWMM's node surface area) plus any chamber of its own. The roadway's n
faces sit at the segment midpoints, all dx apart from their neighbours' centres.

Every volume is a sum of *parts*, each one of:

* CELL  -- a piece of roadway whose floor slopes linearly from z_low to z_high; its
           volume is the exact integral of the section's area along it,
           V = dx/dz [F(eta - z_low) - F(eta - z_high)] (F: sections.area_integral);
* SHAFT -- a piece of a steep roadway (|dz|/L >= SHAFT_SLOPE): a vertical prism of
           the full section between z_low and z_high;
* BOX   -- a chamber of given plan area up to its roof (refuges, junction chambers),

and storage nodes add their area-depth table (closed at its last row, the roof). Volume kinds:
CELL (a roadway cell), BOX (a junction node), STORAGE, FIXED (a boundary of known
level: not an unknown), FREE (a free outfall: outlets and shaft tops).

Closed volumes (cells, shafts, boxes) keep a small elastic storage above the roof, a
Preissmann slot expressed as plan area P_slot = g V_full / a^2 (a: pressure-wave
celerity), so a full network still has a well-posed level. See docs/floodnet.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mines import Mine, sections
from mines.errors import MineError
from mines.measures import node_crowns, roadway_lengths

CELL, SHAFT, BOX, STORAGE, FIXED, FREE = 0, 1, 2, 3, 4, 5
FACE_NORMAL, FACE_SHAFT = 0, 1
SHAFT_SLOPE = 0.7      # |dz|/L above which a roadway is a shaft (about 35 degrees and steeper)
G = 9.81


@dataclass
class Network:
    """Flat arrays describing the discretised mine (SI units)."""

    n_nodes: int
    # volumes
    vkind: np.ndarray      # int64
    vz0: np.ndarray        # m, lowest floor point of the volume
    vfull: np.ndarray      # m^3, volume when every closed part is full (inf if open)
    vp0: np.ndarray        # int64, first part of the volume
    vp1: np.ndarray        # int64, one past its last part
    vtab0: np.ndarray      # int64, storage table slice
    vtab1: np.ndarray
    vroad: np.ndarray      # int64 roadway of a cell, -1 for nodes
    node_z: np.ndarray     # m, floor of each mine node (depths are reported from it)
    vslot: np.ndarray      # m^2, slot plan area above a storage chamber's roof
    # parts
    pkind: np.ndarray      # CELL / SHAFT / BOX
    pz0: np.ndarray        # m
    pz1: np.ndarray        # m
    plen: np.ndarray       # m length along the roadway; m^2 plan area for a BOX
    pheight: np.ndarray    # m section height (CELL/SHAFT) or chamber height (BOX)
    pshape: np.ndarray
    pw: np.ndarray
    ptop: np.ndarray
    pslot: np.ndarray      # m^2 slot plan area above the roof
    ppeak_eta: np.ndarray  # m, level of the part's largest plan area
    ppeak_V: np.ndarray
    ppeak_P: np.ndarray
    tab_d: np.ndarray
    tab_a: np.ndarray
    # faces
    fL: np.ndarray
    fR: np.ndarray
    fz: np.ndarray         # m, invert at the face
    fdx: np.ndarray        # m, distance between the two volume centres
    fkind: np.ndarray      # FACE_NORMAL / FACE_SHAFT
    fdrop: np.ndarray      # bool: may run as a free overfall (shaft faces, end offsets)
    fshape: np.ndarray
    fw: np.ndarray
    fh: np.ndarray
    ftop: np.ndarray
    fn: np.ndarray         # Manning n
    floss: np.ndarray      # local loss coefficient K
    froad: np.ndarray
    # roadways
    r_cell0: np.ndarray    # first cell volume
    r_ncell: np.ndarray    # number of interior cells (faces: r_ncell + 1)
    r_face0: np.ndarray
    r_from: np.ndarray
    r_to: np.ndarray
    r_length: np.ndarray   # m
    r_crown: np.ndarray    # m, section height
    node_adj_ptr: np.ndarray
    node_adj_face: np.ndarray
    celerity: float = 1000.0
    dx_target: float = 20.0

    @property
    def vfloor(self) -> np.ndarray:
        """Floor the storage table's depths are measured from: the node's own floor."""
        f = self.vz0.copy()
        f[:self.n_nodes] = self.node_z
        return f

    @property
    def vbed(self) -> np.ndarray:
        """Floor under each volume's centre (m): the node floor, or a cell's mid-length bed."""
        b = self.vz0.copy()
        b[:self.n_nodes] = self.node_z
        cells = np.arange(self.n_nodes, self.n_volumes)
        p = self.vp0[cells]
        b[cells] = 0.5 * (self.pz0[p] + self.pz1[p])
        return b

    @property
    def n_volumes(self) -> int:
        return len(self.vkind)

    @property
    def n_faces(self) -> int:
        return len(self.fL)

    @property
    def n_roadways(self) -> int:
        return len(self.r_cell0)

    def volume_tuple(self):
        return (self.vkind, self.vz0, self.vp0, self.vp1, self.pkind, self.pz0, self.pz1, self.plen, self.pheight,
                self.pshape, self.pw, self.ptop, self.pslot, self.ppeak_eta, self.ppeak_V, self.ppeak_P,
                self.vtab0, self.vtab1, self.tab_d, self.tab_a, self.vslot, self.vfloor)


# more cells than this is a cell length far too small for the mine (100,000 roadways at the
# default 12 m make about 2 million): refuse before building them, with the fix. Building
# takes about 1 kB and 25 us per cell (890 MB and 21 s for 0.88 million), so this is ~10 GB
MAX_CELLS = 10_000_000


def _check_cell_count(mine: Mine, idx: dict[str, int], dx_target: float) -> None:
    lengths = roadway_lengths(mine, idx)
    n = float(np.sum(np.maximum(np.round(lengths / dx_target), 1.0)))
    if n > MAX_CELLS:
        total = float(np.sum(lengths))
        raise MineError(f"{mine.source}: cells of {dx_target:g} m along {total:,.0f} m of roadway make {n:,.0f} "
                        f"cells, more than the {MAX_CELLS:,} the network model takes; give a cell length of at "
                        f"least {round_up(total / MAX_CELLS)} m (--dx; the default is 12 m)")


def round_up(x: float) -> str:
    """``x`` rounded up to two significant figures, as text: a size that surely fits (the
    cell length here, the particle spacing of coupling.detail)."""
    k = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10.0 ** k) * 10.0 ** k:.{max(0, -k)}f}"


def build_network(mine: Mine, dx_target: float = 20.0, celerity: float = 1000.0) -> Network:
    """Cut every roadway into segments of about ``dx_target`` metres (shafts: of height).

    ``celerity`` (m/s) is the pressure-wave speed in full roadways that sets the slot:
    P_slot = g V_full / a^2. 1000 m/s (water in a rock-lined tunnel; water hammer in
    rock tunnels is 1000-1400 m/s) stores 0.1 % extra volume per 100 m of head above
    the roof, so surcharged mines keep their volume-level relation to 0.1 %.
    """
    from .geometry import part_peaks

    if not (dx_target > 0 and math.isfinite(dx_target)):
        raise MineError(f"cell spacing must be a positive number of metres, got {dx_target!r}")
    if not (celerity > 0 and math.isfinite(celerity)):
        raise MineError(f"pressure-wave celerity must be a positive speed in m/s, got {celerity!r}")
    idx = mine.node_index()
    nn = len(mine.nodes)
    a2 = celerity ** 2
    crown = node_crowns(mine, idx)
    _check_cell_count(mine, idx, dx_target)

    # parts of each node, collected first; cells follow the nodes
    node_parts: list[list[tuple]] = [[] for _ in range(nn)]
    for i, n in enumerate(mine.nodes):
        if n.area is not None and n.kind not in ("outlet", "shaft_top"):
            node_parts[i].append((BOX, n.z, n.z, float(n.area), float(crown[i]), 0, 0.0, 0.0,
                                  G * n.area * crown[i] / a2))
    vk, vroad, cell_parts = [], [], []
    fL, fR, fz, fdx, fkind, fdrop, fshape, fw, fh, ftop, fnn, floss, froad = ([] for _ in range(13))
    r_cell0, r_ncell, r_face0, r_from, r_to, r_len, r_crown = ([] for _ in range(7))
    nv = nn
    for k, r in enumerate(mine.roadways):
        a, b = idx[r.from_node], idx[r.to_node]
        za = mine.nodes[a].z + r.offset_from
        zb = mine.nodes[b].z + r.offset_to
        L = mine.roadway_length(r, idx)
        code, w, h, top = r.section.params
        afull = sections.full_area(code, w, h, top)
        shaft = abs(zb - za) >= SHAFT_SLOPE * L
        nseg = max(int(round((abs(zb - za) if shaft else L) / dx_target)), 1)
        dx = L / nseg
        pk = SHAFT if shaft else CELL
        bed = lambda s: za + (zb - za) * s / L

        def part(s0, s1):
            lo, hi = min(bed(s0), bed(s1)), max(bed(s0), bed(s1))
            return (pk, lo, hi, s1 - s0, h, code, w, top, G * afull * (s1 - s0) / a2)

        node_parts[a].append(part(0.0, 0.5 * dx))
        node_parts[b].append(part(L - 0.5 * dx, L))
        c0 = nv
        for j in range(nseg - 1):
            vk.append(CELL)
            vroad.append(k)
            cell_parts.append(part((j + 0.5) * dx, (j + 1.5) * dx))
            nv += 1
        f0 = len(fL)
        for j in range(nseg):
            fL.append(a if j == 0 else c0 + j - 1)
            fR.append(b if j == nseg - 1 else c0 + j)
            fz.append(bed((j + 0.5) * dx))
            fdx.append(dx)
            fkind.append(FACE_SHAFT if shaft else FACE_NORMAL)
            end_offset = (j == 0 and r.offset_from > 0.01) or (j == nseg - 1 and r.offset_to > 0.01)
            fdrop.append(bool(shaft or end_offset))
            fshape.append(code); fw.append(w); fh.append(h); ftop.append(top); fnn.append(r.manning_n)
            floss.append((r.entry_loss if j == 0 else 0.0) + (r.exit_loss if j == nseg - 1 else 0.0))
            froad.append(k)
        r_cell0.append(c0); r_ncell.append(nseg - 1); r_face0.append(f0); r_from.append(a); r_to.append(b)
        r_len.append(L); r_crown.append(h)

    vkind_nodes, tab_d, tab_a, vt0, vt1 = [], [], [], [], []
    for i, n in enumerate(mine.nodes):
        if n.kind == "storage":
            a = np.asarray(n.storage.area, dtype=float)
            k0 = len(tab_d)
            tab_d.extend(float(x) for x in n.storage.depth)
            # the nested Newton split needs a plan area that does not shrink with depth;
            # a chamber narrowing upwards is stored by its running maximum (documented)
            tab_a.extend(float(x) for x in np.maximum.accumulate(a))
            vkind_nodes.append(STORAGE); vt0.append(k0); vt1.append(len(tab_d))
        elif n.kind == "outlet" and n.outlet == "fixed":
            vkind_nodes.append(FIXED); vt0.append(0); vt1.append(0)
        elif n.kind in ("outlet", "shaft_top"):
            vkind_nodes.append(FREE); vt0.append(0); vt1.append(0)
        else:
            vkind_nodes.append(BOX); vt0.append(0); vt1.append(0)
    vkind = np.asarray(vkind_nodes + vk, dtype=np.int64)
    vt0 += [0] * len(vk)
    vt1 += [0] * len(vk)
    all_parts = node_parts + [[p] for p in cell_parts]
    vp0 = np.zeros(nv, dtype=np.int64)
    vp1 = np.zeros(nv, dtype=np.int64)
    flat = []
    for v, plist in enumerate(all_parts):
        if vkind[v] in (FIXED, FREE):
            plist = []
        vp0[v] = len(flat)
        flat.extend(plist)
        vp1[v] = len(flat)
    P = np.array(flat, dtype=np.float64).reshape(-1, 9)
    pkind = P[:, 0].astype(np.int64)
    pshape = P[:, 5].astype(np.int64)
    pz0, pz1, plen, ph, pw, ptop, pslot = P[:, 1].copy(), P[:, 2].copy(), P[:, 3].copy(), P[:, 4].copy(), \
        P[:, 6].copy(), P[:, 7].copy(), P[:, 8].copy()
    peak_eta, peak_V, peak_P = part_peaks(pkind, pz0, pz1, plen, ph, pshape, pw, ptop)
    node_z = np.array([n.z for n in mine.nodes], dtype=np.float64)
    vslot = np.zeros(nv)
    for i, n in enumerate(mine.nodes):
        if n.kind == "storage":
            vslot[i] = G * n.storage.volume(float(n.storage.depth[-1])) / a2
    vz0 = np.zeros(nv)
    vfull = np.zeros(nv)
    for v in range(nv):
        lo = node_z[v] if v < nn else math.inf
        full = 0.0
        for p in range(vp0[v], vp1[v]):
            lo = min(lo, pz0[p])
            if pkind[p] == BOX:
                full += plen[p] * ph[p]
            elif pkind[p] == SHAFT:
                full += sections.full_area(pshape[p], pw[p], ph[p], ptop[p]) * (pz1[p] - pz0[p])
            else:
                full += sections.full_area(pshape[p], pw[p], ph[p], ptop[p]) * plen[p]
        vz0[v] = lo if math.isfinite(lo) else 0.0
        vfull[v] = math.inf if vkind[v] in (STORAGE, FIXED, FREE) else full

    i64 = lambda x: np.asarray(x, dtype=np.int64)
    f64 = lambda x: np.asarray(x, dtype=np.float64)
    fLa, fRa = i64(fL), i64(fR)
    counts = np.zeros(nn + 1, dtype=np.int64)
    for f in range(len(fLa)):
        for v in (fLa[f], fRa[f]):
            if v < nn:
                counts[v + 1] += 1
    ptr = np.cumsum(counts)
    adj = np.zeros(ptr[-1], dtype=np.int64)
    fill = ptr[:-1].copy()
    for f in range(len(fLa)):
        for v in (fLa[f], fRa[f]):
            if v < nn:
                adj[fill[v]] = f
                fill[v] += 1
    return Network(n_nodes=nn, vkind=vkind, vz0=vz0, vfull=vfull, vp0=vp0, vp1=vp1, vtab0=i64(vt0), vtab1=i64(vt1),
                   vroad=i64([-1] * nn + vroad), node_z=node_z, vslot=vslot, pkind=pkind, pz0=pz0, pz1=pz1, plen=plen,
                   pheight=ph, pshape=pshape, pw=pw, ptop=ptop, pslot=pslot, ppeak_eta=peak_eta, ppeak_V=peak_V,
                   ppeak_P=peak_P, tab_d=f64(tab_d), tab_a=f64(tab_a), fL=fLa, fR=fRa, fz=f64(fz), fdx=f64(fdx),
                   fkind=i64(fkind), fdrop=np.asarray(fdrop, dtype=np.bool_), fshape=i64(fshape), fw=f64(fw),
                   fh=f64(fh), ftop=f64(ftop), fn=f64(fnn), floss=f64(floss), froad=i64(froad),
                   r_cell0=i64(r_cell0), r_ncell=i64(r_ncell), r_face0=i64(r_face0), r_from=i64(r_from),
                   r_to=i64(r_to), r_length=f64(r_len), r_crown=f64(r_crown), node_adj_ptr=ptr, node_adj_face=adj,
                   celerity=celerity, dx_target=dx_target)
