"""Hydrostatic tank: which scheme and wall treatment keep p = rho0 g (H - z).

    NUMBA_NUM_THREADS=1 python benchmarks/sph_hydrostatic_walls.py --out DIR

Tank H = W = 0.2 m, 2 s, 16 particle rows (2D) and 8 rows (3D); schemes
paper / stable x walls eq. (11) alone / eq. (11) + Adami term.  Reports the
largest layer-averaged pressure error deeper than one kernel support, the
kinetic-energy peak and end value (relative to m g H), and whether a particle
crossed a wall or the run stopped.  Writes hydrostatic_walls.csv / .md.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import time

import numpy as np

from sph import schemes
from sph.cases import hydrostatic as hs
from sph.io import EnergyLog


def one(name, wall, dim, H=0.2, t_end=2.0, **scheme_kw):
    """One tank; ``scheme_kw`` changes further scheme parameters (e.g. ``cfl``)."""
    s = schemes.get(name).with_(wall=wall, **scheme_kw)
    dx = H / (16 if dim == 2 else 8)
    sim = hs.setup(s, dim=dim, dx=dx, depth=H, width=H)
    log = EnergyLog(0.05)
    t0 = time.perf_counter()
    status = "ok"
    try:
        sim.run(t_end, observers=[log])
    except Exception as e:
        status = f"stopped at t = {sim.t:.3f} s: {type(e).__name__}"
    prof = hs.pressure_profile(sim, H)
    deep = prof[:, 0] > sim.rc
    err = np.abs(prof[deep, 1] - 1000 * 9.81 * prof[deep, 0]) / (1000 * 9.81 * prof[deep, 0])
    f = sim.fluid()["pos"]
    ax = [0, 2] if dim == 2 else [0, 1, 2]
    crossed = int(np.sum(np.any(f[:, ax] < 0, axis=1) | (f[:, 0] > H) | ((f[:, 1] > H) if dim == 3 else False)))
    ek = log.array("kinetic_energy_j")
    mgh = log.array("mass_kg")[0] * 9.81 * H
    return {"scheme": name, "wall": wall, "dim": dim, "status": status, "t_s": sim.t,
            "max_p_err": float(err.max()) if len(err) else float("nan"),
            "mean_p_err": float(err.mean()) if len(err) else float("nan"),
            "ek_peak_over_mgh": float(ek.max() / mgh), "ek_end_over_mgh": float(ek[-1] / mgh),
            "crossed": crossed, "wall_s": time.perf_counter() - t0, "steps": sim.steps}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for dim in (2, 3):
        for name in ("stable", "paper"):
            for wall in ("eq11_adami", "eq11"):
                r = one(name, wall, dim)
                rows.append(r)
                print(json.dumps(r), flush=True)
    with open(os.path.join(args.out, "hydrostatic_walls.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(args.out, "hydrostatic_walls.md"), "w") as f:
        f.write("| dim | scheme | walls | max p error (depth > rc) | Ek peak / mgH | Ek end / mgH | crossed | status |\n"
                "|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['dim']}D | {r['scheme']} | {r['wall']} | {100 * r['max_p_err']:.1f} % | "
                    f"{r['ek_peak_over_mgh']:.1e} | {r['ek_end_over_mgh']:.1e} | {r['crossed']} | {r['status']} |\n")


if __name__ == "__main__":
    main()
