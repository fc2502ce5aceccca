"""PySPH's WCSPH scheme on mineflood's dam-break scene (run by ``sph_vs_pysph.py``).

    PYSPH_PYTHON benchmarks/pysph_dam_break.py --scene SCENE.npz --out DIR [--layers N] [--openmp]

Runs in PySPH's own virtual environment (mineflood is not installed there), so it
reads everything from ``SCENE.npz``, written by ``sph_vs_pysph.py``: the fluid lattice
and hydrostatic densities mineflood starts from, the wall lattice with each point's
layer number, dx, the column height and the end time.  The scheme is PySPH's stock
``dam_break_3d`` set-up unchanged: ``WCSPHScheme`` (Tait gamma = 7, continuity
density, Monaghan artificial viscosity alpha = 0.25, Hughes-Graham wall correction),
the ``WendlandQuintic`` kernel with h = 1.3 dx, ``EPECIntegrator``, adaptive dt with
n_damp = 50, c0 = 10 sqrt(2 g H) (``--alpha`` sets another artificial viscosity,
to compare the codes at one value).  Only the geometry is mineflood's; the wall depth
is PySPH's own choice, ``--layers`` (its examples use 1 in 3D and 2 in 2D).

Writes ``frames.npz`` (fluid positions in mineflood's axes at every ``--frame-dt``)
and ``timing.json``: steps, wall time of the stepping loop from the end of the first
step to the end of the last (code generation, compilation, set-up and the first
step excluded, as on mineflood's side), and the particle counts.
"""
import argparse
import json
import os
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--layers", type=int, default=None)
    ap.add_argument("--frame-dt", type=float, default=None)
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--max-steps", type=int, default=None)
    # the stock example's 0.25 unless asked: other values compare the two codes at one
    # artificial viscosity
    ap.add_argument("--alpha", type=float, default=0.25)
    args, rest = ap.parse_known_args()

    from pysph.base.kernels import WendlandQuintic
    from pysph.base.utils import get_particle_array_wcsph
    from pysph.solver.application import Application
    from pysph.sph.integrator import EPECIntegrator
    from pysph.sph.scheme import WCSPHScheme

    sc = np.load(args.scene)
    dim = int(sc["dim"])
    dx = float(sc["dx"])
    height = float(sc["height"])
    rho0 = float(sc["rho0"])
    g = float(sc["g"])
    t_end = float(sc["t_end"]) if args.t_end is None else args.t_end
    frame_dt = float(sc["frame_dt"]) if args.frame_dt is None else args.frame_dt
    layers = args.layers if args.layers is not None else (1 if dim == 3 else 2)
    hdx = 1.3
    h0 = hdx * dx
    c0 = 10.0 * np.sqrt(2.0 * g * height)
    fluid_xyz = sc["fluid_pos"]
    wall_xyz = sc["wall_pos"][sc["wall_layer"] <= layers]
    vol = dx ** dim

    def axes(p):
        # PySPH's 2D plane is (x, y) with gravity along -y; mineflood's is (x, z)
        return (p[:, 0], p[:, 2], np.zeros(len(p))) if dim == 2 else (p[:, 0], p[:, 1], p[:, 2])

    class Scene(Application):
        def create_scheme(self):
            grav = dict(gy=-g) if dim == 2 else dict(gz=-g)
            return WCSPHScheme(["fluid"], ["boundary"], dim=dim, rho0=rho0, c0=c0, h0=h0, hdx=hdx,
                               alpha=args.alpha, beta=0.0, gamma=7.0, hg_correction=True,
                               tensile_correction=False, **grav)

        def configure_scheme(self):
            self.scheme.configure(h0=h0, hdx=hdx)
            self.scheme.configure_solver(kernel=WendlandQuintic(dim=dim), integrator_cls=EPECIntegrator,
                                         tf=t_end, dt=0.25 * h0 / (1.1 * c0), adaptive_timestep=True,
                                         n_damp=50)

        def create_particles(self):
            x, y, z = axes(fluid_xyz)
            fluid = get_particle_array_wcsph(name="fluid", x=x, y=y, z=z)
            fluid.rho[:] = sc["fluid_rho"]          # the same hydrostatic start as mineflood's
            fluid.m[:] = sc["fluid_rho"] * vol
            fluid.h[:] = h0
            x, y, z = axes(wall_xyz)
            wall = get_particle_array_wcsph(name="boundary", x=x, y=y, z=z)
            wall.rho[:] = rho0
            wall.m[:] = rho0 * vol
            wall.h[:] = h0
            return [fluid, wall]

    app = Scene(fname="pysph_dam_break", output_dir=args.out)
    rec = {"t": [], "pos": [], "t_first": None, "steps": 0, "t_last": None}
    next_frame = [0.0]

    def frame(solver):
        t = solver.t + solver.dt            # post-step callbacks run before t is advanced
        rec["steps"] += 1
        now = time.perf_counter()
        if rec["t_first"] is None:
            rec["t_first"] = now
        rec["t_last"] = now
        if t >= next_frame[0] - 1e-12:
            f = app.particles[0]
            p = np.stack([f.x, f.y, f.z], axis=1).copy() if dim == 3 else \
                np.stack([f.x, np.zeros(len(f.x)), f.y], axis=1).copy()
            rec["t"].append(t)
            rec["pos"].append(p)
            next_frame[0] += frame_dt

    argv = ["--disable-output", "-q", "-d", args.out] + rest
    if args.max_steps:
        argv += ["--max-steps", str(args.max_steps)]
    app.setup(argv)
    app.solver.add_post_step_callback(frame)
    t0 = time.perf_counter()
    app.solver.solve(show_progress=False)
    total = time.perf_counter() - t0
    n_f = app.particles[0].get_number_of_particles()
    n_b = app.particles[1].get_number_of_particles()
    np.savez(os.path.join(args.out, "frames.npz"), t=np.array(rec["t"]), pos=np.array(rec["pos"]))
    timing = {"fluid": n_f, "boundary": n_b, "layers": layers, "steps": rec["steps"],
              "t_end": t_end, "solve_s": total,
              "wall_s": (rec["t_last"] - rec["t_first"]) if rec["steps"] > 1 else None,
              "timed_steps": rec["steps"] - 1, "dx": dx, "h": h0, "c0": c0,
              "threads": os.environ.get("OMP_NUM_THREADS")}
    with open(os.path.join(args.out, "timing.json"), "w") as fh:
        json.dump(timing, fh, indent=1)
    print(json.dumps(timing))


if __name__ == "__main__":
    main()
