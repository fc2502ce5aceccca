"""The stable scheme's CFL number: speed against error, and where the step goes unstable.

    NUMBA_NUM_THREADS=1 python benchmarks/sph_time_step.py --out DIR [--cfl 0.25 0.4 ...]

dt = cfl h / (c0 + |v|max) with h = rc/2 (the force and viscous limits stay as
they are).  For each cfl, three runs of the stable scheme:

* the 2D n^2 = 2 dam break at a/dx = 20 to T = 3 (``sph_vs_pysph.py``'s scene):
  steps, wall time, front error against Koshizuka & Oka and Martin & Moyce;
* the hydrostatic tank of ``sph_hydrostatic_walls.py`` in 2D (16 rows) and 3D
  (8 rows), 2 s: largest pressure error, kinetic energy, particles out;
* the 2D roadway dip with its emitter and absorber (``sph.cases.roadway``,
  dx 0.05 m, 6 s): the mass balance initial + emitted - present - absorbed and
  the share of the emitted water that has left through the outlet by 6 s.

A run that goes unstable is a result (its status says when).  Writes
``time_step.json`` and ``time_step.md`` in DIR.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from sph import schemes
from sph.cases import dam_break as db
from sph.cases import roadway as rw
from sph.simulation import SimulationUnstable

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _out import write_results  # noqa: E402
from sph_hydrostatic_walls import one as hydrostatic  # noqa: E402
from sph_vs_pysph import A, G, errors  # noqa: E402


def dam_break(cfl, n=20):
    ts = math.sqrt(2 * G / A)
    t_end = 3.0 / ts
    sim = db.setup(schemes.stable().with_(cfl=cfl), dim=2, dx=A / n, width=A, length=5.5 * A)
    fr = db.FrontLog(t_end / 300)
    t0 = time.perf_counter()
    status = "ok"
    try:
        sim.run(t_end, observers=[fr])
    except SimulationUnstable:   # an unstable run is a result; any other error is a bug and stops the study
        status = f"unstable at t = {sim.t:.3f} s"
    f = np.array(fr.rows)
    err = errors(f[:, 0], f[:, 1], ts) if status == "ok" else None
    return {"status": status, "steps": sim.steps, "wall_s": time.perf_counter() - t0,
            "ko_exp": err and err["KO_exp"]["mean"], "mm": err and err["MM_n2"]["mean"]}


def roadway_dip(cfl, t_end=6.0):
    sim = rw.setup(schemes.stable().with_(cfl=cfl), piece="dip", dim=2, dx=0.05)
    m0 = float(sim.particles.m[sim.particles.kind == 0].sum())
    t0 = time.perf_counter()
    status = "ok"
    try:
        sim.run(t_end)
    except SimulationUnstable:
        status = f"unstable at t = {sim.t:.3f} s"
    present = float(sim.particles.m[sim.particles.kind == 0].sum())
    emitted = sum(e.mass_emitted for e in sim.emitters)
    absorbed = sum(a.mass_total for a in sim.absorbers)
    return {"status": status, "steps": sim.steps, "wall_s": time.perf_counter() - t0,
            "balance_kg": m0 + emitted - present - absorbed, "emitted_kg": emitted,
            "absorbed_over_emitted": absorbed / emitted if status == "ok" and emitted > 0 else None}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--cfl", type=float, nargs="+", default=[0.1, 0.25, 0.4, 0.5, 0.8, 1.0, 1.3, 1.6, 2.0])
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for cfl in args.cfl:
        r = {"cfl": cfl, "dam_break_2d": dam_break(cfl),
             "hydrostatic_2d": hydrostatic("stable", "eq11_adami", 2, cfl=cfl),
             "hydrostatic_3d": hydrostatic("stable", "eq11_adami", 3, cfl=cfl),
             "roadway_dip_2d": roadway_dip(cfl)}
        rows.append(r)
        print(json.dumps(r), flush=True)
    data = rows
    pct = lambda v: "—" if v is None else f"{100 * v:.1f} %"  # noqa: E731
    lines = ["| cfl | dam break: steps | wall s | front err. KO / MM | hydrostatic 2D: steps | max p err. | "
             "hydrostatic 3D: steps | max p err. | roadway dip: steps | wall s | balance kg | absorbed / emitted |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        d, h2, h3, w = r["dam_break_2d"], r["hydrostatic_2d"], r["hydrostatic_3d"], r["roadway_dip_2d"]
        st = lambda x: "" if x["status"] == "ok" else f" ({x['status']})"  # noqa: E731
        lines.append(
            f"| {r['cfl']} | {d['steps']}{st(d)} | {d['wall_s']:.1f} | {pct(d['ko_exp'])} / {pct(d['mm'])} | "
            f"{h2['steps']}{'' if h2['status'] == 'ok' else ' (' + h2['status'] + ')'} | {pct(h2['max_p_err'])} | "
            f"{h3['steps']}{'' if h3['status'] == 'ok' else ' (' + h3['status'] + ')'} | {pct(h3['max_p_err'])} | "
            f"{w['steps']}{st(w)} | {w['wall_s']:.1f} | {w['balance_kg']:.1e} | "
            f"{'—' if w['absorbed_over_emitted'] is None else format(w['absorbed_over_emitted'], '.3f')} |")
    write_results(args.out, "time_step", data, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
