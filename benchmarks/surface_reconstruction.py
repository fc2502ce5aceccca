"""Octree against uniform-grid surface reconstruction (sph.reconstruct): triangles, field
evaluations, time and the error against the exact surface.

Cases (lattices of spacing dx = 5 cm; colour support 2 dx; finest cells h = dx/2):

* sphere    -- a drop of radius 0.5 m, grid box = the drop plus a margin;
* sphere-4m -- the same drop in a 4 m box (a drop in a chamber: most of the box is air);
* pool      -- 8 x 4 m of water 0.5 m deep on a floor in a 3 m high tank (wall particles
               under and around it), grid box = the tank: the roadway situation, where
               the water fills a thin layer of a tall space.

Error: for the drop, |r - R| at the vertices and the relative area and volume error; for
the pool, |z - H| at the vertices of the free surface away from the walls (the octree
meshes only the free surface; the uniform grid also meshes the water's contact with the
walls, which the pool's vertex error leaves out).

* junction  -- (with ``--frame DIR/particles/water_NNN.vtu`` of a ``mineflood detail`` run)
               the water of a real frame, grid box = the water's box up to 1.5 m above the
               floor; no exact surface, so no error column.

    python benchmarks/surface_reconstruction.py [--frame VTU --frame-dx DX] [--write-docs]

``--write-docs`` replaces the section "## Surface reconstruction" of docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import math
import re
import subprocess
import time
from pathlib import Path

import numpy as np

from sph import geometry as geo
from sph.particles import BOUNDARY, FLUID
from sph.reconstruct import ColourField, octree_mesh, uniform_mesh
from sph.surface import free_surface

DX = 0.05
H = 0.5 * DX
RC = 2 * DX


def sphere_case(box_half=None):
    r = 0.5
    pts = geo.lattice((-r,) * 3, (r,) * 3, DX, 3)
    pts = pts[np.linalg.norm(pts, axis=1) < r]
    mask, _ = free_surface(pts, DX ** 3, 3, 3 * DX)
    if box_half is None:
        lo, hi = pts.min(axis=0) - RC - 2 * H, pts.max(axis=0) + RC + 2 * H
    else:
        lo, hi = np.full(3, -box_half), np.full(3, box_half)

    def error(mesh):
        rad = np.linalg.norm(mesh.vertices, axis=1)
        return {"mean_dist_dx": float(np.abs(rad - r).mean() / DX), "max_dist_dx": float(np.abs(rad - r).max() / DX),
                "area_err": mesh.area() / (4 * math.pi * r * r) - 1,
                "volume_err": mesh.enclosed_volume() / (4 / 3 * math.pi * r ** 3) - 1}
    return pts, mask, lo, hi, error


def pool_case():
    length, width, depth, height = 8.0, 4.0, 0.5, 3.0
    fluid = geo.fluid_block((0, 0, 0), (length, width, depth), DX, 3)
    walls = geo.tank_walls((0, 0, 0), (length, width, height), DX, 3, 3)
    pos = np.vstack([fluid, walls])
    kind = np.r_[np.full(len(fluid), FLUID), np.full(len(walls), BOUNDARY)].astype(np.int8)
    mask, _ = free_surface(pos, DX ** 3, 3, 3 * DX, kind=kind)
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([length, width, height])

    def error(mesh):
        v = mesh.vertices
        top = (v[:, 2] > depth - DX) & np.all((v[:, :2] > 3 * DX) & (v[:, :2] < [length - 3 * DX, width - 3 * DX]), 1)
        dz = np.abs(v[top, 2] - depth)
        return {"mean_dist_dx": float(dz.mean() / DX), "max_dist_dx": float(dz.max() / DX),
                "area_err": None, "volume_err": None}
    return fluid, mask[: len(fluid)], lo, hi, error


def frame_case(path, dx):
    import meshio

    m = meshio.read(path)
    pts = np.asarray(m.points, float)
    mask = np.asarray(m.point_data["free_surface"]).astype(bool)
    lo = pts.min(axis=0) - 2 * dx
    hi = pts.max(axis=0) + 2 * dx
    hi[2] = max(hi[2], lo[2] + 1.5)

    def error(mesh):
        return {"mean_dist_dx": None, "max_dist_dx": None, "area_err": None, "volume_err": None}
    return pts, mask, lo, hi, error, dx


def run_case(name, pts, mask, lo, hi, error, dx=DX):
    rows = []
    f = ColourField(pts, dx ** 3, 2 * dx)
    f(pts[:10])                                     # compile outside the timings
    h = 0.5 * dx
    for method in ("octree", "uniform"):
        best = None
        for _ in range(2):                          # best of two: the machine is shared
            t0 = time.perf_counter()
            mesh = octree_mesh(f, pts[mask], lo, hi, h) if method == "octree" else uniform_mesh(f, lo, hi, h)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        rows.append({"case": name, "method": method, "particles": len(pts), "triangles": mesh.n_triangles,
                     "evaluations": mesh.stats["field_evaluations"], "seconds": best, **error(mesh),
                     "blocks": mesh.stats.get("blocks")})
    return rows


def table(rows):
    out = ["| case | method | particles | field evaluations | triangles | time (s) | mean / max vertex error (dx) "
           "| area error | volume error |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pct = lambda x: "—" if x is None else f"{100 * x:+.1f} %"
        dist = "—" if r["mean_dist_dx"] is None else f"{r['mean_dist_dx']:.3f} / {r['max_dist_dx']:.3f}"
        out.append(f"| {r['case']} | {r['method']} | {r['particles']} | {r['evaluations']:,} | {r['triangles']:,} "
                   f"| {r['seconds']:.2f} | {dist} | {pct(r['area_err'])} "
                   f"| {pct(r['volume_err'])} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write-docs", action="store_true")
    ap.add_argument("--frame", default=None, help="water particles (VTU) of a mineflood detail frame")
    ap.add_argument("--frame-dx", type=float, default=0.2, help="that run's particle spacing (m)")
    a = ap.parse_args()
    rows = []
    rows += run_case("sphere", *sphere_case())
    rows += run_case("sphere-4m", *sphere_case(box_half=2.0))
    rows += run_case("pool", *pool_case())
    if a.frame:
        rows += run_case(f"junction (dx {a.frame_dx:g} m)", *frame_case(a.frame, a.frame_dx))
    text = table(rows)
    print(text)
    if a.write_docs:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
        section = (f"## Surface reconstruction\n\nProduced by `benchmarks/surface_reconstruction.py` at commit "
                   f"{commit} (dx = 5 cm unless noted, colour support 2 dx, finest cells dx/2, octree blocks of 8^3 "
                   f"cells; best of two runs on the shared 2-core machine, 1 thread).\n\n{text}\n\n{READING}\n")
        path = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
        doc = path.read_text()
        pat = re.compile(r"^## Surface reconstruction\n.*?(?=^## |\Z)", re.S | re.M)
        doc = pat.sub(section, doc) if pat.search(doc) else doc.rstrip() + "\n\n" + section
        path.write_text(doc)


READING = """Reading: where the octree refines, it samples the same field at the same points as
the uniform grid, so where the whole surface lies in its band (the drop; the junction, whose
water is thinner than the band and is meshed to the floor) the two meshes are the same
triangles with the same errors. The octree evaluates the field at far fewer points when the
surface is small against the box: 18x fewer for the drop in a 4 m box (2.2-2.3x faster), 3.3x
fewer for the pool, where it also meshes only the free surface (the grid meshes the water's
contact with the floor and walls too: 402k triangles against 236k). Its time is not always
lower: each block is one marching-cubes call (about 1 ms of fixed cost), and when the field is
cheap (the pool: 0.3 us per point) the calls cost more than the evaluations they save, so
on the pool and on tight boxes the single uniform call is faster. Memory follows the
evaluations: the grid holds every point of the box at once (6.3M for the pool), the octree
one block at a time."""


if __name__ == "__main__":
    main()
