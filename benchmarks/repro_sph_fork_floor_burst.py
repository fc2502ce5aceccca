"""Reproducer: water particles burst through the floor of the fork scene's long sloped stem.

The full-3D run of benchmarks/hybrid_study.py's fork (the built-in ``scene_fork``: a 30 m
stem rising 1 % away from the fork, water entering through an emitter at its far end at
1 m^3/s; two 30 m branches falling 1 % and 2 % to free outlets) stopped at t = 64 s with a
particle outside the domain below the stem. Measured on 2026-12-15 with this script:

* at dx = 0.25 m, between t = 58 and 59 s the fastest particle went from 1.6 to 5.5 m/s,
  and four particles about 5 m downstream of the emitter (x = -24.8 to -28 m) stood
  0.3-0.64 m below the stem's floor, moving down at up to 3.2 m/s;
* at dx = 0.3 m nothing went below the floor by more than one spacing in 77 s;
* the stem's wall particles are complete: every lattice column under its floor has the
  three layers the kernel support needs, the top one 0.001-0.249 m below the nominal
  floor (the staircase of a sloped plane on the world lattice), so this is an instability
  of the flow a few metres below the emitter, not a hole; its cause is not yet known.

Again on 2026-12-15 after the stable scheme moved to cfl 0.4 (and its continuity pass to
the recorded pairs), dx = 0.25 m, 80 s, ``--below 2``: no burst; the fastest particle
stayed under 2.3 m/s; the lowest water was 0.28 m below the nominal floor at t = 66 s,
at x = -25 m, where the floor crosses a lattice level: there the top wall layer lies a
whole spacing (0.249 m) under the nominal floor and steps up by one spacing just
upstream, so water at that terrace reads as "one spacing below the floor" (the default
``--below 1`` stops there, at t = 58 s).  With the wall pressure clamped at >= 0 (not
kept) a particle went 0.51 m below at the stem's side wall at t = 45 s.  Whether the
burst is gone or only moved by the different steps is not known.

Fixed on 2026-12-15 (later): the walls of each roadway are now sampled on the roadway's
own lattice (``sph.geometry.sample_walls``), so the stem's floor is a plane of particles
half a spacing below it instead of the world lattice's staircase. dx = 0.25 m, 100 s,
``--below 1``, with the walls of d04c129 (seams that overlap): passed; the lowest water was
0.010 m below the nominal floor (t = 33 s) and from 35 s on within 0.001 m below to
0.023 m above it; the fastest particle 2.27 m/s (t = 1 s); 744 s on one thread. (The
first aligned version, whose seams could open a slot, gave 0.040 m and 2.27 m/s.)

Run: python benchmarks/repro_sph_fork_floor_burst.py [--dx 0.25] [--t-end 100]
(exit status 1 when a water particle goes more than one spacing below a floor; about
12 min on one core of the 2-core machine at dx 0.25 m)
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mines  # noqa: E402
from coupling import detail  # noqa: E402
from hybrid_study import full3d_layout  # noqa: E402
from sph.particles import FLUID  # noqa: E402
from sph.simulation import SimulationUnstable  # noqa: E402


def fork_full3d(dx: float):
    """The fork's full-3D layout and simulation, as benchmarks/hybrid_study.py builds them."""
    _, lay, scheme = full3d_layout(mines.load("scene_fork"), "FORK", dx)
    return lay, detail.build_simulation(lay, scheme)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=float, default=0.25, help="particle spacing (m)")
    ap.add_argument("--t-end", type=float, default=100.0, help="s of flow")
    ap.add_argument("--below", type=float, default=1.0,
                    help="stop when a water particle is this many spacings below a floor (default 1; "
                         "the top wall layer of a sloped floor lies up to one spacing below it)")
    args = ap.parse_args(argv)
    lay, sim = fork_full3d(args.dx)
    w0 = time.perf_counter()
    t = 0.0
    while t < args.t_end - 1e-9:
        t = min(t + 1.0, args.t_end)
        try:
            sim.run(t)
        except SimulationUnstable as e:
            print(f"unstable: {e}")
            return 1
        pa = sim.particles
        f = pa.kind == FLUID
        if not f.any():
            continue
        h, k = detail.floor_heights(lay.shapes, pa.pos[f])
        speed = np.linalg.norm(pa.vel[f], axis=1)
        below = h < -args.below * args.dx
        print(f"t {t:5.1f} s  water particles {int(f.sum()):6d}  lowest {h.min():+.3f} m from the floor  "
              f"fastest {speed.max():.2f} m/s  wall {time.perf_counter() - w0:.0f} s", flush=True)
        if below.any():
            for i in np.nonzero(below)[0][:8]:
                print(f"  particle {pa.ids[f][i]} at {np.round(pa.pos[f][i], 3)} m, velocity "
                      f"{np.round(pa.vel[f][i], 2)} m/s, {-h[i]:.3f} m below the floor of stub {k[i]}")
            return 1
    print(f"no water particle went more than {args.below:g} spacing(s) below a floor")
    return 0


if __name__ == "__main__":
    sys.exit(main())
