"""Particle-steps per second of the 3D dam break (CPU backend), both schemes,
and PySPH's own 3D dam break run from the same script.

    NUMBA_NUM_THREADS=2 python benchmarks/sph_performance.py [--sizes 50000 200000] [--steps 20]
        [--pysph PYTHON] [--pysph-dx 0.03 0.02] [--no-pysph]

Particle-steps/s = (fluid + boundary particles) x steps / wall time of the
stepping loop (compilation excluded: one warm-up step first).  The results are
recorded in docs/benchmarks.md (section ## SPH).

PySPH (``pip install pysph``, a benchmark peer only, not a dependency: install
it in its own virtual environment, e.g. /work/pysph-venv) runs its stock
example ``pysph.examples.dam_break_3d`` in a subprocess of that environment's
PYTHON, unchanged except for ``--dx`` (its default 0.02 m gives 143,051
particles) and ``--max-steps``, with ``--openmp``, OMP_NUM_THREADS = this
process's Numba thread count, float64 (its Cython backend's default) and output
disabled.  Its stepping time is its own "Run took" (``cpu_time`` in its .info
file: solver loop only, after code generation/compilation and setup) minus its
``Integrator.initial_acceleration`` (the one force evaluation before the first
step, read from its profile_info.csv), i.e. the same warm-up exclusion as ours.
The subprocess inherits this process's niceness and environment (OMP_WAIT_POLICY
included, which also governs Numba's omp threading layer), so both codes
compete for the shared cores on equal terms.  On a loaded machine libgomp's
default spin-waiting at barriers matters: PySPH at 2 threads ran 2x slower than
at 1 thread with the policy unset, and as fast as 1 thread with
OMP_WAIT_POLICY=PASSIVE (docs/benchmarks.md).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import resource
import subprocess
import tempfile
import time

import numba

from sph import schemes
from sph.cases import dam_break as db

DEFAULT_PYSPH_PYTHON = "/work/pysph-venv/bin/python"

# What PySPH's stock dam_break_3d (1.0b2) runs, read from its source and log;
# printed with the table so the comparison states both codes' settings.
PYSPH_SETTINGS = (
    "PySPH dam_break_3d (stock example, SPHERIC test 2 geometry with obstacle): WCSPHScheme "
    "(Tait EOS gamma 7, continuity density, Monaghan artificial viscosity alpha 0.25, XSPH eps 0.5, "
    "Hughes-Graham correction on the dummy wall particles, nboundary_layers = 1), WendlandQuintic kernel with "
    "h = 1.3 dx (support 2h = 2.6 dx, ~74 neighbours), EPECIntegrator = 2 force evaluations per step "
    "(each one neighbour pass with continuity + momentum + XSPH), adaptive dt (cfl 0.3, n_damp 50), "
    "LinkedListNNPS, Cython backend float64, --openmp, output disabled")
MINEFLOOD_SETTINGS = (
    "mineflood dam break (column a x 2a x a, a = 0.146 m, no obstacle): kick-drift-kick leap-frog = "
    "1 force evaluation per step; stable: Wendland C2, rc = 3 dx (~113 neighbours), continuity + "
    "delta-SPH pass over the pairs the force pass recorded + force pass, both taking each moving pair once, "
    "cfl 0.4, 3 wall layers; paper: spiky, "
    "rc = 2 dx (~33 neighbours), summation density pass + force pass (2 neighbour passes/step), "
    "cfl 0.1, 2 wall layers")


def column_dx(n_total_target, a=0.146):
    """dx giving roughly n_total_target particles (fluid + walls) for a column
    a x 2a x a in a tank 4a x a x 3a."""
    # empirical: walls ~ 1.2 x fluid at these sizes for the stable scheme
    fluid = n_total_target / 2.2
    return (2 * a ** 3 / fluid) ** (1 / 3)


def measure(scheme, dx, steps, a=0.146):
    sim = db.setup(scheme, dim=3, dx=dx, width=a, depth_y=a)
    sim.step()  # compile + first evaluation
    # let the column start moving a little so neighbour counts are realistic
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    n = sim.particles.n
    return {"code": "mineflood", "scheme": scheme.name, "dx_m": dx, "fluid": sim.particles.n_fluid,
            "boundary": sim.particles.n_boundary, "particles": n, "steps": steps, "wall_s": wall,
            "cpu_s": cpu, "cores_used": cpu / wall, "particle_steps_per_s": n * steps / wall,
            "fluid_particle_steps_per_s": sim.particles.n_fluid * steps / wall,
            "threads": numba.get_num_threads(), "threading_layer": numba.threading_layer(),
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "unset"), "rc_over_dx": scheme.rc_over_dx,
            "force_evaluations_per_step": 1}


def _profile(path):
    """PySPH's profile_info.csv -> {function: (calls, seconds)} (level 0 and below)."""
    out = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            out[row["function"]] = (int(row["calls"]), float(row["time"]))
    return out


def measure_pysph(python, dx, steps, threads, timeout=1800):
    """Run PySPH's stock dam_break_3d at spacing dx for `steps` steps; returns a
    row like measure()'s, or raises RuntimeError with PySPH's output tail."""
    with tempfile.TemporaryDirectory(prefix="pysph_db3d_") as out:
        cmd = [python, "-m", "pysph.examples.dam_break_3d", "--openmp", "--dx", repr(dx),
               "--max-steps", str(steps), "--disable-output", "-q", "-d", out]
        env = dict(os.environ, OMP_NUM_THREADS=str(threads))
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, cwd=out)
        total_wall = time.perf_counter() - t0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        total_cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}:\n{(p.stdout + p.stderr)[-3000:]}")
        with open(os.path.join(out, "dam_break_3d.log")) as f:
            log = f.read()
        with open(os.path.join(out, "dam_break_3d.info")) as f:
            info = json.load(f)
        prof = _profile(os.path.join(out, "profile_info.csv"))
        version = subprocess.run([python, "-c", "import pysph; print(pysph.__version__)"],
                                 capture_output=True, text=True).stdout.strip()
    counts = {k: int(v) for k, v in re.findall(r"^\s*(fluid|boundary|obstacle|Total): (\d+)\s*$", log, re.M)}
    setup = re.search(r"Setup took: ([0-9.]+) secs", log)
    if not info.get("completed") or "Total" not in counts:
        raise RuntimeError(f"PySPH run incomplete or log not understood:\n{log[-3000:]}")
    run_s = float(info["cpu_time"])
    initial_s = prof.get("Integrator.initial_acceleration", (0, 0.0))[1]
    evals = prof.get("acceleration_eval_0", (0, 0.0))[0]
    steps_done = prof.get("Integrator.stage1", (steps, 0.0))[0]  # EPEC: one stage1 per step
    wall = run_s - initial_s
    n = counts["Total"]
    return {"code": "pysph", "scheme": f"pysph {version} dam_break_3d", "dx_m": dx,
            "fluid": counts.get("fluid", 0),
            "boundary": counts.get("boundary", 0) + counts.get("obstacle", 0),
            "obstacle": counts.get("obstacle", 0), "particles": n, "steps": steps_done,
            "wall_s": wall, "run_took_s": run_s, "initial_acceleration_s": initial_s,
            "setup_s": float(setup.group(1)) if setup else None, "subprocess_wall_s": total_wall,
            "subprocess_cpu_s": total_cpu, "cores_used": total_cpu / total_wall,
            "particle_steps_per_s": n * steps_done / wall,
            "fluid_particle_steps_per_s": counts.get("fluid", 0) * steps_done / wall,
            "threads": threads, "omp_wait_policy": env.get("OMP_WAIT_POLICY", "unset"),
            "force_evaluations_per_step": evals / steps_done if steps_done else None,
            "rc_over_dx": 2 * 1.3}


def _sci(x):
    e = int(math.floor(math.log10(x)))
    return f"{x / 10 ** e:.2f} × 10^{e}"


def print_table(rows):
    py = [r for r in rows if r["code"] == "pysph"]
    print()
    print("| code / scheme | dx (mm) | fluid | walls | all | force evals/step | steps | wall s "
          "| cores used | particle-steps/s | fluid-particle-steps/s | ÷ PySPH (nearest size) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = ""
        if r["code"] == "mineflood" and py:
            ref = min(py, key=lambda q: abs(math.log(q["particles"] / r["particles"])))
            ratio = f"{r['particle_steps_per_s'] / ref['particle_steps_per_s']:.2f} (vs {ref['particles']:,})"
        name = r["scheme"] if r["code"] == "pysph" else f"mineflood {r['scheme']}"
        print(f"| {name} | {1000 * r['dx_m']:.2f} | {r['fluid']:,} | {r['boundary']:,} | {r['particles']:,} "
              f"| {r['force_evaluations_per_step']:g} | {r['steps']} | {r['wall_s']:.2f} | {r['cores_used']:.2f} "
              f"| {_sci(r['particle_steps_per_s'])} | {_sci(r['fluid_particle_steps_per_s'])} | {ratio} |")
    print()
    print("Note: " + MINEFLOOD_SETTINGS + ".")
    if py:
        print("Note: " + PYSPH_SETTINGS + f"; OMP_NUM_THREADS={py[0]['threads']}, OMP_WAIT_POLICY "
              f"{py[0]['omp_wait_policy']} (inherited, as for Numba's threading layer "
              f"{rows[0].get('threading_layer', '?')}). PySPH 'walls' = "
              "boundary + obstacle particles. Compared: speed per step only, each code with its own "
              "example; the steps differ in size and in work (force evaluations, neighbours), and "
              "accuracy is not compared. 'cores used' = process CPU time / wall time: over the timed "
              "steps for mineflood, over the whole subprocess (start-up and setup included) for PySPH.")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[50000, 200000])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--out", default=None)
    ap.add_argument("--pysph", default=None, metavar="PYTHON",
                    help=f"python of a virtual environment with PySPH installed "
                         f"(default: {DEFAULT_PYSPH_PYTHON} if it exists, else PySPH is skipped)")
    ap.add_argument("--pysph-dx", type=float, nargs="+", default=[0.03, 0.02, 0.0175],
                    help="particle spacings for PySPH's dam_break_3d (its default 0.02 m: 143,051 "
                         "particles; 0.03 m: 46,656; 0.0175 m: about 210,000)")
    ap.add_argument("--pysph-steps", type=int, default=None, help="steps of each PySPH run (default: --steps)")
    ap.add_argument("--no-pysph", action="store_true", help="do not run PySPH")
    args = ap.parse_args()
    rows = []
    for size in args.sizes:
        dx = column_dx(size)
        for name in ("stable", "paper"):
            r = measure(schemes.get(name), dx, args.steps)
            rows.append(r)
            print(json.dumps(r), flush=True)
    python = args.pysph or (DEFAULT_PYSPH_PYTHON if os.path.exists(DEFAULT_PYSPH_PYTHON) else None)
    if args.no_pysph:
        pass
    elif python is None:
        print(f"note: PySPH skipped ({DEFAULT_PYSPH_PYTHON} does not exist; pass --pysph PYTHON)")
    else:
        for dx in args.pysph_dx:
            try:
                r = measure_pysph(python, dx, args.pysph_steps or args.steps, numba.get_num_threads())
            except (RuntimeError, OSError, subprocess.TimeoutExpired) as e:
                print(f"note: PySPH run at dx = {dx} failed: {e}")
                continue
            rows.append(r)
            print(json.dumps(r), flush=True)
    print_table(rows)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
