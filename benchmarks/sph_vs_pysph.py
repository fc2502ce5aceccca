"""mineflood's stable scheme and PySPH's WCSPH scheme on the *same* dam-break scene:
surge-front error against the experiments, and wall time, side by side.

    NUMBA_NUM_THREADS=2 python benchmarks/sph_vs_pysph.py --out DIR [--dims 2 3] [--n 20 40]
        [--pysph PYTHON] [--pysph-layers N] [--alphas 0.02 0.25] [--pysph-alphas 0.25] [--repeats 1]

The scene is mineflood's n^2 = 2 dam break (``sph.cases.dam_break``): a column of
width a = 0.146 m and height 2a against the back wall of a tank 5.5 a long and
3 a high (a deep in 3D), run to T = t sqrt(2 g / a) = 3.  This script builds it,
writes the fluid lattice (with mineflood's hydrostatic start densities) and the
wall lattice to a file, and runs

* mineflood's ``stable`` scheme here, at its own artificial viscosity and at
  PySPH's alpha = 0.25 (``--alphas``: the front against the experiments depends
  mostly on this dissipation), and
* PySPH's stock WCSPH set-up (``benchmarks/pysph_dam_break.py``, in PySPH's own
  environment) on those very particles, with the wall depth of PySPH's own
  examples (1 layer in 3D, 2 in 2D; ``--pysph-layers`` to change it), at its
  stock alpha = 0.25 (``--pysph-alphas`` adds others, so that both codes also
  run at one artificial viscosity).

Both fronts are measured by one rule (``dam_break.front_of_positions``, the
rule of ``dam_break.front``) at the same 300 times and compared with the same
three reference series (Koshizuka & Oka 1996, its DualSPHysics digitisation,
Martin & Moyce 1952 n^2 = 2; ``tests/data/sph/``) as
``sph_dam_break_convergence.py``.  The wall time is the stepping loop only, the
first step excluded on both sides (compilation, code generation and set-up
come before it); with ``--repeats N`` mineflood's is the median of N runs,
which must give the same fronts to the bit (PySPH's runs are each run once:
they take 5-8 x as long, so a few seconds of noise weigh less).  Both codes run on the same number of threads, one after the
other in this process, float64.

The table reports, per code: particles, steps, wall time, wall time per
simulated second, particle-steps/s and the front errors.  The figure of merit
for "faster at equal accuracy" is the wall time of the same scene at the same
dx, with each code's own time step and particle count.  Writes
``sph_vs_pysph.json`` and ``sph_vs_pysph.md`` in DIR.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys

import numba
import numpy as np

from sph import schemes
from sph.cases import dam_break as db
from sph.particles import FLUID

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _out import write_results  # noqa: E402
from sph_dam_break_convergence import REFS_N2, ref  # noqa: E402

DEFAULT_PYSPH_PYTHON = "/work/pysph-venv/bin/python"
G = 9.81
A = 0.146
T_END = 3.0
PYSPH_ALPHA = 0.25      # the stock dam_break_3d's artificial viscosity
FRAMES = 300


def scene(dim, n, alpha=None):
    s = schemes.stable() if alpha is None else schemes.stable().with_(alpha=alpha)
    return db.setup(s, dim=dim, dx=A / n, width=A, length=5.5 * A)


def export_scene(sim, path, t_end, frame_dt):
    """The particles PySPH starts from: mineflood's fluid lattice and densities,
    and its wall lattice with each point's layer number (1 = next to the water)."""
    pa = sim.particles
    fl = pa.kind == FLUID
    wall = pa.pos[~fl]
    L, W, H = sim.case["length_m"], A if sim.dim == 3 else 0.0, 1.5 * sim.case["height_m"]
    out = np.maximum(np.maximum(-wall, wall - np.array([L, W, H])), 0.0)
    if sim.dim == 2:
        out[:, 1] = 0.0
    layer = np.ceil(np.sqrt((out ** 2).sum(axis=1)) / sim.dx - 1e-9).astype(int)
    np.savez(path, dim=sim.dim, dx=sim.dx, height=sim.case["height_m"], rho0=1000.0, g=G,
             t_end=t_end, frame_dt=frame_dt, fluid_pos=pa.pos[fl], fluid_rho=pa.rho[fl],
             wall_pos=wall, wall_layer=layer)


def errors(t, x, ts):
    row = {}
    for rname, (fname, src) in REFS_N2.items():
        T, Z = ref(fname, src)
        mean, mx, k = db.front_error(t, x, A, T, Z, ts, z_max=4.0)
        row[rname] = {"mean": mean, "max": mx, "points": k}
    return row


def run_mineflood(dim, n, t_end, frame_dt, alpha):
    sim = scene(dim, n, alpha)
    sim.evaluate()
    sim.step()                      # warm-up: compilation and the first step excluded
    fr = db.FrontLog(frame_dt)
    sim.wall_s = 0.0
    steps0 = sim.steps
    sim.run(t_end, observers=[fr])
    f = np.array(fr.rows)
    steps = sim.steps - steps0
    return sim, f, {"code": f"mineflood stable, alpha {sim.scheme.alpha:g}", "particles": sim.particles.n,
                    "fluid": int(sim.particles.n_fluid), "steps": steps, "wall_s": sim.wall_s}


def run_pysph(python, sim, n, t_end, frame_dt, workdir, layers, threads, alpha=PYSPH_ALPHA):
    scn = os.path.join(workdir, f"scene_{sim.dim}d_n{n}.npz")
    export_scene(sim, scn, t_end, frame_dt)
    out = os.path.join(workdir, f"pysph_{sim.dim}d_n{n}" + ("" if alpha == PYSPH_ALPHA else f"_a{alpha:g}"))
    os.makedirs(out, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    cmd = [python, os.path.join(HERE, "pysph_dam_break.py"), "--scene", scn, "--out", out, "--alpha", str(alpha)]
    if layers is not None:
        cmd += ["--layers", str(layers)]
    if threads > 1:
        cmd += ["--openmp"]
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    timing = json.load(open(os.path.join(out, "timing.json")))
    fr = np.load(os.path.join(out, "frames.npz"))
    x = np.array([db.front_of_positions(p, sim.dx, sim.dim, sim.domain.lo, sim.domain.hi) for p in fr["pos"]])
    return np.stack([fr["t"], x], axis=1), {
        "code": f"PySPH WCSPH, alpha {alpha:g} ({timing['layers']} wall layer{'s' if timing['layers'] > 1 else ''})",
        "particles": timing["fluid"] + timing["boundary"], "fluid": timing["fluid"],
        # the first step is excluded from the wall time: count the steps it covers
        "steps": timing["timed_steps"], "wall_s": timing["wall_s"], "all_steps": timing["steps"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--n", type=int, nargs="+", default=[20, 40], help="a/dx")
    ap.add_argument("--n3d", type=int, nargs="+", default=None, help="a/dx in 3D (default: --n)")
    ap.add_argument("--pysph", default=DEFAULT_PYSPH_PYTHON)
    ap.add_argument("--pysph-layers", type=int, default=None)
    ap.add_argument("--t-end", type=float, default=T_END, help="end time in T = t sqrt(2g/a)")
    ap.add_argument("--alphas", type=float, nargs="+", default=[schemes.stable().alpha, 0.25],
                    help="artificial viscosity of mineflood's runs: the stable default, and PySPH's 0.25")
    ap.add_argument("--repeats", type=int, default=1,
                    help="runs of each mineflood case; the wall time is their median (the fronts must agree)")
    ap.add_argument("--pysph-alphas", type=float, nargs="+", default=[PYSPH_ALPHA],
                    help="artificial viscosity of PySPH's runs (its stock 0.25; others compare at one value)")
    args = ap.parse_args()
    if not os.path.exists(args.pysph):
        sys.exit(f"PySPH's python {args.pysph} not found: install PySPH in its own environment "
                 "(docs/benchmarks.md) or pass --pysph PYTHON")
    os.makedirs(args.out, exist_ok=True)
    threads = numba.config.NUMBA_NUM_THREADS
    ts = math.sqrt(2 * G / A)
    t_end = args.t_end / ts
    frame_dt = t_end / FRAMES
    rows = []
    for dim in args.dims:
        for n in (args.n3d or args.n) if dim == 3 else args.n:
            runs = []
            for alpha in args.alphas:
                walls = []
                f_first = None
                for _ in range(max(1, args.repeats)):
                    sim, f_ours, info = run_mineflood(dim, n, t_end, frame_dt, alpha)
                    walls.append(info["wall_s"])
                    # a repeat is the same run to the bit: its fronts must be too
                    if f_first is not None and not np.array_equal(f_ours, f_first):
                        sys.exit(f"mineflood's {dim}D run at a/dx {n}, alpha {alpha:g} differed between repeats")
                    f_first = f_ours
                info["wall_s"] = float(np.median(walls))
                info["wall_s_runs"] = walls
                np.savetxt(os.path.join(args.out, f"front_mineflood_a{alpha:g}_{dim}d_n{n}.csv"), f_ours,
                           delimiter=",", header="t_s,front_x_m", comments="")
                runs.append((f_ours, info))
            pys = []
            for alpha in args.pysph_alphas:
                f_py, info_py = run_pysph(args.pysph, scene(dim, n), n, t_end, frame_dt, args.out,
                                          args.pysph_layers, threads, alpha)
                np.savetxt(os.path.join(args.out, f"front_pysph_a{alpha:g}_{dim}d_n{n}.csv"), f_py, delimiter=",",
                           header="t_s,front_x_m", comments="")
                pys.append((f_py, info_py))
            for fr, inf in runs + pys:
                r = {"dim": dim, "a_over_dx": n, "threads": threads, **inf,
                     "s_per_simulated_s": inf["wall_s"] / t_end,
                     "particle_steps_per_s": inf["particles"] * inf["steps"] / inf["wall_s"],
                     "fluid_particle_steps_per_s": inf["fluid"] * inf["steps"] / inf["wall_s"],
                     "errors": errors(fr[:, 0], fr[:, 1], ts)}
                rows.append(r)
                print(json.dumps(r), flush=True)
    data = {"machine_threads": threads, "t_end_T": args.t_end, "rows": rows}
    lines = ["| dim | a/dx | code | particles | steps | wall s | s per simulated s | particle-steps/s | "
             "vs KO exp. | vs KO (DSPH) | vs Martin & Moyce |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        e = r["errors"]
        cell = lambda k: f"{100 * e[k]['mean']:.1f} % ({100 * e[k]['max']:.1f} %)"  # noqa: E731
        lines.append(f"| {r['dim']}D | {r['a_over_dx']} | {r['code']} | {r['particles']:,} | {r['steps']} | "
                     f"{r['wall_s']:.1f} | {r['s_per_simulated_s']:.0f} | {r['particle_steps_per_s']:.2e} | "
                     f"{cell('KO_exp')} | {cell('KO_DSPH')} | {cell('MM_n2')} |")
    k = len(args.alphas) + len(args.pysph_alphas)
    for i in range(0, len(rows), k):
        for py in rows[i + len(args.alphas):i + k]:
            for a in rows[i:i + len(args.alphas)]:
                lines.append(f"\n{a['dim']}D a/dx {a['a_over_dx']}, {a['code']} against {py['code']}: PySPH / "
                             f"mineflood wall time {py['wall_s'] / a['wall_s']:.2f}, particle-steps/s ratio "
                             f"{a['particle_steps_per_s'] / py['particle_steps_per_s']:.2f}")
    write_results(args.out, "sph_vs_pysph", data, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
