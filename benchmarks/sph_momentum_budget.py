"""Why full-3D SPH runs shallow in a level roadway: the momentum budget of its water.

    NUMBA_NUM_THREADS=2 python benchmarks/sph_momentum_budget.py [--dx 0.25] [--spin-up 90]
        [--snapshots 20] [--out DIR]

The heading of ``benchmarks/hybrid_study.py`` (1 m^3/s entering at the dead end of a nearly
level 25 m roadway (0.2 % fall), 3.6 m x 3.0 m, rock of Manning n 0.030, a free outlet), full-3D SPH from dry
to a steady state, then ``--snapshots`` states 0.5 s apart. At each, the force pass is
evaluated twice on the same state, with the rough-wall law and without it: the difference
is the wall friction the law applies; a third evaluation without the artificial and laminar
viscosity parts what the viscosity does from what the pressure does (the rest, less
gravity). Summed over the particles of a control volume from S_A to S_B m along the roadway
(mean over the snapshots), each is set against its 1D counterpart:

* friction against Manning's, -rho g A n^2 u|u| / R^(4/3) per metre, from each 1 m slab's
  measured area A and discharge (R with the side walls, as floodnet's);
* the pressure push against the hydrostatic one on the control volume's end faces,
  rho g W (y_A^2 - y_B^2) / 2 (a rectangle; y the slab-mean depths there);
* the change of momentum flux rho Q^2 / A between the ends (a uniform speed across the
  section), which the forces and gravity along the floor must make up in a steady state
  (the residual says how steady, and how far from uniform the speed is).

CPU backend (the host particles are the state).

Prints the table and writes ``DIR/momentum_budget_dx{DX}.json`` and ``.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from floodnet_bench import load as load_average, machine_facts  # noqa: E402

RHO0 = 1000.0
G = 9.81
S_A, S_B = 3.0, 23.0           # m along the roadway: clear of the inrush's fall and of the brink


def slab_sums(sim, shape, width, edges, law_off):
    """Per slab between ``edges`` (m along ``shape``): fluid volume (m^3), volume flux
    (m^4/s: sum of V u_t), and the friction, viscosity, pressure and gravity forces (N,
    along the roadway), at the simulation's current state."""
    pa = sim.particles
    # the integrator's own forces (at its half-step velocities), put back afterwards
    acc0 = pa.acc.copy()
    sim.evaluate()
    a_law = pa.acc.copy()
    law, scheme = sim.wall_law, sim.scheme
    sim.wall_law = law_off
    try:
        sim.evaluate()
        a_off = pa.acc.copy()
        # and without the artificial and laminar viscosity: the pressure alone
        sim.scheme = scheme.with_(alpha=0.0, mu=0.0)
        sim.evaluate()
        a_p = pa.acc.copy()
    finally:
        sim.wall_law, sim.scheme = law, scheme
        pa.acc[:] = acc0
    fl = pa.kind == 0
    s, a, _ = shape.local(pa.pos)
    t = shape.t
    g_t = float(sim.gravity @ t)
    vol = pa.m / pa.rho
    ut = pa.vel @ t
    k = np.searchsorted(edges, s, side="right") - 1
    ok = fl & (k >= 0) & (k < len(edges) - 1) & (np.abs(a) < 0.5 * width)
    nb = len(edges) - 1

    def bin_sum(w):
        return np.bincount(k[ok], weights=w[ok], minlength=nb)

    m = pa.m
    return {"volume": bin_sum(vol), "flux": bin_sum(vol * ut), "friction": bin_sum(((a_law - a_off) @ t) * m),
            "viscosity": bin_sum(((a_off - a_p) @ t) * m), "pressure": bin_sum((a_p @ t - g_t) * m),
            "gravity": bin_sum(g_t * m)}


def budget(sums, edges, width, n):
    """The control volume's budget from slab means (N) and its 1D counterparts."""
    c = 0.5 * (edges[:-1] + edges[1:])
    ds = np.diff(edges)
    area = sums["volume"] / ds
    q = sums["flux"] / ds
    y = area / width
    u = q / area
    r = area / (width + 2.0 * y)
    manning = -RHO0 * G * area * n * n * u * np.abs(u) / r ** (4.0 / 3.0) * ds
    cv = (c > S_A) & (c < S_B)
    ia, ib = np.nonzero(cv)[0][[0, -1]]
    # the end faces at the first and last slab's centres; the forces of the slabs between
    # them, the two end slabs by half
    wgt = cv.astype(float)
    wgt[ia] = wgt[ib] = 0.5
    hydro = RHO0 * G * width * (y[ia] ** 2 - y[ib] ** 2) / 2.0
    flux_change = RHO0 * (q[ib] ** 2 / area[ib] - q[ia] ** 2 / area[ia])
    f = {k: float((sums[k] * wgt).sum()) for k in ("friction", "viscosity", "pressure", "gravity")}
    f_man = float((manning * wgt).sum())
    return {"from_m": float(c[ia]), "to_m": float(c[ib]), "depth_from_m": float(y[ia]), "depth_to_m": float(y[ib]),
            "discharge_m3s": float(np.mean(q[cv])), "friction_n": f["friction"], "manning_friction_n": f_man,
            "pressure_push_n": f["pressure"], "hydrostatic_push_n": float(hydro), "viscosity_n": f["viscosity"],
            "gravity_n": f["gravity"],
            "momentum_flux_change_n": float(flux_change),
            "residual_n": f["friction"] + f["viscosity"] + f["pressure"] + f["gravity"] - float(flux_change),
            "slabs": {"s_m": c.tolist(), "depth_m": y.tolist(), "discharge_m3s": q.tolist(),
                      "friction_n": sums["friction"].tolist(), "manning_friction_n": manning.tolist(),
                      "pressure_n": sums["pressure"].tolist(), "viscosity_n": sums["viscosity"].tolist()}}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=float, default=0.25, help="SPH particle spacing (m)")
    ap.add_argument("--spin-up", type=float, default=90.0, help="simulated seconds before the budget (s)")
    ap.add_argument("--snapshots", type=int, default=20, help="states 0.5 s apart the budget is averaged over")
    ap.add_argument("--out", default=str(HERE.parent / "docs"))
    args = ap.parse_args()
    if not (args.dx > 0 and args.spin_up > 0 and args.snapshots >= 1):
        sys.exit("--dx and --spin-up must be positive and --snapshots at least 1")
    import hybrid_study as hs
    from coupling import detail
    from sph.simulation import NO_WALL_LAW

    mine, node = hs.scene("inrush")
    pc, lay, scheme = hs.full3d_layout(mine, node, args.dx)
    sim = detail.build_simulation(lay, scheme)
    st, shape = pc.stubs[0], lay.shapes[0]
    edges = lay.back[0] + np.arange(0.0, st.length + 1e-9, 1.0)
    w0 = time.perf_counter()
    t_next = 10.0
    while sim.t < args.spin_up - 1e-9:
        sim.run(min(t_next, args.spin_up))
        print(f"  t {sim.t:5.1f} s  {sim.particles.n} particles  wall {time.perf_counter() - w0:.0f} s", flush=True)
        t_next += 10.0
    total = None
    for _ in range(args.snapshots):
        sim.run(sim.t + 0.5)
        sums = slab_sums(sim, shape, st.width, edges, NO_WALL_LAW)
        total = sums if total is None else {k: total[k] + sums[k] for k in total}
    sums = {k: v / args.snapshots for k, v in total.items()}
    edges_local = edges - lay.back[0]
    b = budget(sums, edges_local, st.width, hs.N_ROCK)
    res = {"dx_m": args.dx, "spin_up_s": args.spin_up, "snapshots": args.snapshots, "wall_s": time.perf_counter() - w0,
           "steps": sim.steps, "machine": machine_facts(), "load": load_average(),
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), **b}
    lines = [f"Momentum budget of the full-3D heading, dx {args.dx:g} m, {b['from_m']:.1f}-{b['to_m']:.1f} m from "
             f"the dead end, mean of {args.snapshots} states at {args.spin_up + 0.5:g}-"
             f"{args.spin_up + 0.5 * args.snapshots:g} s ({res['date']}):", "",
             "| force along the roadway (N) | SPH | 1D | SPH / 1D |", "|---|---|---|---|",
             f"| wall friction | {b['friction_n']:.0f} | {b['manning_friction_n']:.0f} (Manning, n {hs.N_ROCK:g}) | "
             f"{b['friction_n'] / b['manning_friction_n']:.2f} |",
             f"| pressure | {b['pressure_push_n']:.0f} | {b['hydrostatic_push_n']:.0f} (hydrostatic, "
             f"depths {b['depth_from_m']:.3f} -> {b['depth_to_m']:.3f} m) | "
             f"{b['pressure_push_n'] / b['hydrostatic_push_n']:.2f} |",
             f"| artificial and laminar viscosity | {b['viscosity_n']:.0f} | 0 (the 1D has none) | |",
             f"| gravity along the floor | {b['gravity_n']:.0f} | | |",
             f"| momentum flux out - in | {b['momentum_flux_change_n']:.0f} | | |",
             f"| residual (forces - flux change) | {b['residual_n']:.0f} | | |"]
    text = "\n".join(lines)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"momentum_budget_dx{args.dx:g}"
    for suffix, body in ((".json", json.dumps(res, indent=1)), (".md", text + "\n")):
        tmp = out / (stem + suffix + ".tmp")
        tmp.write_text(body)
        os.replace(tmp, out / (stem + suffix))


if __name__ == "__main__":
    main()
