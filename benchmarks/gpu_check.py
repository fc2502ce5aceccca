"""GPU check of the SPH CUDA backend: its results against the CPU backend's, and
its throughput at 0.1, 1 and 4 million particles.  One short run (< 5 min on an
H100/H200 machine with 16 cores):

    python benchmarks/gpu_check.py [OUT_DIR]          # OUT_DIR defaults to $OUT
    NUMBA_ENABLE_CUDASIM=1 python benchmarks/gpu_check.py --smoke OUT_DIR   # no GPU: tiny, simulator

Case: the 3D dam break (``sph.cases.dam_break``, column a x 2a x a, a = 0.146 m,
tank 4a x a x 3a), stable scheme, dx chosen for the particle count (fluid +
walls).  At each size both backends start from the same particles and take the
same steps; the GPU steps are timed with CUDA events around ``Simulation.step``
(everything a step does: kernels, the host's time-step logic, the three small
copies per step; neighbour-list rebuilds as they fall), after warm-up steps
that compile the kernels.  One forced rebuild (cell sort + lists + a force
evaluation) is timed on its own.  The CPU backend (all cores) runs the same
steps, timed with ``time.perf_counter``, up to ``--cpu-max`` particles (default
1.5 million; larger CPU runs would not fit the 5 minutes -- the table says so).

Check: where both ran, the states after the same steps must agree to
``TOL`` of each quantity's scale (``scales``).  Both compute in
float64 with the same sort, lists and summation order; they differ by how
the compilers fuse multiply-adds (the CPU also reassociates under fast-math),
a few ulp per operation, which the steps carry and amplify mildly: 1e-9 leaves
room for that and still fails on any real defect (1e-4 and more).  Exit status
1 if the check fails.

Writes ``gpu_check.md`` (the table) and ``gpu_check.json`` into the output directory.
See docs/benchmarks.md, "SPH on the GPU (expected throughput)", to judge the figures.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numba
import numpy as np

from sph import backends, schemes
from sph import equations as eq
from sph.cases import dam_break as db

TOL = 1e-9
A = 0.146


def dam_break(n_target, dim=3):
    """A 3D dam break with about ``n_target`` particles (fluid + walls)."""
    scheme = schemes.stable()
    fluid = n_target / 2.2                 # walls ~ 1.2 x fluid at 0.1M (3 layers)
    dx = (2 * A ** 3 / fluid) ** (1 / 3)
    sim = db.setup(scheme, dim=dim, dx=dx, width=A, depth_y=A)
    # walls scale as dx^-2, fluid as dx^-3: correct dx once with the mean exponent
    dx *= (sim.particles.n / n_target) ** (1 / 2.5)
    return db.setup(scheme, dim=dim, dx=dx, width=A, depth_y=A)


def smoke_case(n_target):
    """Tiny 2D dam break for the simulator (its threads are Python threads)."""
    return db.setup(schemes.stable(), dim=2, dx=0.01, width=0.03)


def state(sim):
    pa = sim.particles
    o = np.argsort(pa.ids)
    return {f: getattr(pa, f)[o] for f in ("ids", "pos", "vel", "rho", "p")}


def scales(sim):
    """What a difference of each quantity is judged against: dx, c0, rho0 and, for the
    pressure, the change that a density change of rho0 makes (rho0 dp/drho: rho0 c0^2
    for Tait, rho0^2 c0^2 for the paper's linear EOS p = rho0 c0^2 (rho - rho0), whose
    stiffness turns a rounding of the density into a 1000x larger one of the pressure)."""
    e = 1e-6
    p0 = eq.eos(sim.scheme.eos, sim.rho0, sim.rho0, sim.c0)
    dp = (eq.eos(sim.scheme.eos, sim.rho0 * (1.0 + e), sim.rho0, sim.c0) - p0) / e
    return {"pos": sim.dx, "vel": sim.c0, "rho": sim.rho0, "p": dp}


def compare(cpu, gpu, sim):
    """Largest difference of each quantity over its scale (inf if the particles differ)."""
    if not np.array_equal(cpu["ids"], gpu["ids"]):
        return {f: math.inf for f in ("pos", "vel", "rho", "p")}
    return {f: float(np.abs(cpu[f] - gpu[f]).max() / s) for f, s in scales(sim).items()}


def gpu_ms(work):
    """Milliseconds of ``work()`` between two CUDA events."""
    from numba import cuda

    start, end = cuda.event(), cuda.event()
    start.record()
    work()
    end.record()
    end.synchronize()
    return start.elapsed_time(end)


def time_gpu(sim, steps, warmup):
    """(ms per step, list rebuilds among the timed steps)."""
    for _ in range(warmup):          # compiles every kernel on the first step
        sim.step()
    r0 = sim.rebuilds
    ms = gpu_ms(lambda: [sim.step() for _ in range(steps)])
    return ms / steps, sim.rebuilds - r0


def forced_rebuild(sim):
    """Cell sort, lists, active sets and the force evaluation after them."""
    sim.invalidate()
    sim.evaluate()


def time_cpu(sim, steps, warmup):
    for _ in range(warmup):
        sim.step()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return 1e3 * (time.perf_counter() - t0) / steps


def run_size(n_target, args, make):
    steps, warmup = args.steps, args.warmup
    t_build = time.perf_counter()
    gpu = make(n_target)
    gpu.use_backend("cuda")
    build_s = time.perf_counter() - t_build
    n = gpu.particles.n
    row = {"target": n_target, "particles": n, "fluid": gpu.particles.n_fluid, "dx_m": gpu.dx,
           "steps": steps, "build_s": build_s}
    row["gpu_ms_per_step"], row["gpu_rebuilds"] = time_gpu(gpu, steps, warmup)
    row["gpu_particle_steps_per_s"] = n / (row["gpu_ms_per_step"] * 1e-3)
    after = state(gpu)
    row["gpu_rebuild_ms"] = gpu_ms(lambda: forced_rebuild(gpu))
    row["cpu_particle_steps_per_s"] = None
    if n <= args.cpu_max:
        cpu = make(n_target)
        row["cpu_ms_per_step"] = time_cpu(cpu, steps, warmup)
        row["cpu_particle_steps_per_s"] = n / (row["cpu_ms_per_step"] * 1e-3)
        row["cpu_threads"] = numba.get_num_threads()
        row["max_diff_over_scale"] = compare(state(cpu), after, gpu)
        row["t_s"], row["t_s_gpu"] = cpu.t, gpu.t
    return row


def _fmt_cpu(r):
    if r["cpu_particle_steps_per_s"] is None:
        return "not run (too slow for 5 min)", "—"
    cpu = r["cpu_particle_steps_per_s"]
    return f"{cpu:.3g} ({r['cpu_threads']} threads)", f"{r['gpu_particle_steps_per_s'] / cpu:.1f}"


def table(rows, device, smoke):
    where = "simulator smoke run: 2D, timings meaningless" if smoke else f"{device}, 3D dam break"
    lines = [f"SPH CUDA backend check ({where}), stable scheme, float64; "
             f"steps timed with CUDA events after warm-up", "",
             "| particles | fluid | dx (mm) | steps | GPU ms/step | GPU particle-steps/s | rebuilds in timed steps "
             "| forced rebuild (ms) | CPU particle-steps/s | GPU / CPU | max diff / scale |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cpu, ratio = _fmt_cpu(r)
        diff = f"{max(r['max_diff_over_scale'].values()):.1e}" if "max_diff_over_scale" in r else "—"
        lines.append(
            f"| {r['particles']:,} | {r['fluid']:,} | {1e3 * r['dx_m']:.2f} | {r['steps']} "
            f"| {r['gpu_ms_per_step']:.3f} | {r['gpu_particle_steps_per_s']:.3g} | {r['gpu_rebuilds']} "
            f"| {r['gpu_rebuild_ms']:.2f} | {cpu} | {ratio} | {diff} |")
    lines += ["", f"check: states after the same steps agree to {TOL:g} of dx, c0, rho0, rho0 dp/drho where both ran"]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", nargs="?", default=os.environ.get("OUT"), help="output directory (default $OUT)")
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e5, 1e6, 4e6], help="particle counts")
    ap.add_argument("--steps", type=int, default=10, help="timed steps per size")
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--cpu-max", type=float, default=1.5e6, help="largest size the CPU also runs")
    ap.add_argument("--smoke", action="store_true", help="tiny 2D case, 1 + 1 steps (for the simulator, in tests)")
    args = ap.parse_args(argv)
    if not args.out:
        ap.error("give an output directory or set $OUT")
    why = backends.cuda_unavailable()
    if why:
        print(f"error: {why}", file=sys.stderr)
        return 2
    make = dam_break
    if args.smoke:
        args.sizes, args.steps, args.warmup, make = [0], 1, 1, smoke_case
    from numba import cuda

    device = "simulator" if args.smoke else cuda.get_current_device().name
    device = device.decode() if isinstance(device, bytes) else str(device)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    for size in args.sizes:
        rows.append(run_size(int(size), args, make))
        print(json.dumps(rows[-1]), flush=True)
    text = table(rows, device, args.smoke)
    print(text)
    ok = all(max(r["max_diff_over_scale"].values()) <= TOL for r in rows if "max_diff_over_scale" in r)
    with open(os.path.join(args.out, "gpu_check.md"), "w") as f:
        f.write(text)
    with open(os.path.join(args.out, "gpu_check.json"), "w") as f:
        json.dump({"device": device, "rows": rows, "tolerance": TOL, "ok": ok,
                   "wall_s": time.perf_counter() - t0}, f, indent=2)
    print(f"{'ok' if ok else 'FAILED'}: CUDA against CPU, tolerance {TOL:g} of scale; "
          f"{time.perf_counter() - t0:.0f} s in all -> {args.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
