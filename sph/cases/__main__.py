"""python -m sph.cases NAME [--dim 2|3] [--dx M] [--scheme paper|stable] [--backend cpu|cuda]
[--t-end S] --out DIR

Cases: hydrostatic (--depth H), dam_break (--width A --height H [--length L]),
roadway pieces: roadway (straight), dip, t_junction, y_junction, obstacle.
Every case writes run.json (fluid, boundary, steps, wall_s, ...) and log.csv
(t_s, kinetic_energy_j, mass_kg, dt_s, ...); hydrostatic writes pressure.csv
(depth_m, pressure_pa), dam_break front.csv (t_s, front_x_m), roadway pieces
outflow.csv (per absorber and interval: mass and momentum that left).
Exit status 0 on success, 2 on bad input (also: --backend cuda without a GPU),
1 when the run goes unstable.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

from sph import backends, io, schemes
from sph.simulation import SimulationUnstable

CASES = ("hydrostatic", "dam_break", "roadway", "dip", "t_junction", "y_junction", "obstacle")


def parser():
    p = argparse.ArgumentParser(prog="python -m sph.cases", description=__doc__.split("\n\n")[0])
    p.add_argument("name", choices=CASES)
    p.add_argument("--dim", type=int, choices=(2, 3), default=2)
    p.add_argument("--dx", type=float, default=None, help="particle spacing (m)")
    p.add_argument("--scheme", choices=("paper", "stable"), default="stable")
    p.add_argument("--backend", choices=backends.BACKENDS, default="cpu",
                   help="cuda: NVIDIA GPU through numba-cuda (pip install 'mineflood[cuda]')")
    p.add_argument("--t-end", type=float, default=None, help="physical end time (s)")
    p.add_argument("--out", required=True)
    p.add_argument("--depth", type=float, default=0.2, help="hydrostatic: water depth H (m)")
    p.add_argument("--width", type=float, default=0.146, help="dam_break: column width a (m)")
    p.add_argument("--height", type=float, default=None, help="dam_break: column height (default 2a)")
    p.add_argument("--length", type=float, default=None, help="dam_break: tank length (default 4a); roadway length")
    p.add_argument("--tank-width", type=float, default=None, help="3D dam_break: tank width in y (default a)")
    p.add_argument("--log-interval", type=float, default=None)
    p.add_argument("--snapshot-interval", type=float, default=None)
    p.add_argument("--snapshot-format", choices=("vtu", "npz"), default="vtu")
    p.add_argument("--arched", action="store_true", help="roadway pieces: arched roof")
    p.add_argument("--slope", type=float, default=0.02, help="roadway floor slope (fall per metre)")
    p.add_argument("--wall-manning-n", type=float, default=None,
                   help="rough walls of this Manning n (s/m^(1/3)) with the "
                        "rough-wall friction law (docs/sph.md); default: the artificial viscosity acts at walls")
    return p


def _finite(name, v):
    if v is not None and not (math.isfinite(v) and v > 0):
        raise ValueError(f"--{name} must be a positive number, got {v}")


def run(args):
    for name in ("dx", "t_end", "depth", "width", "height", "length", "log_interval", "snapshot_interval"):
        _finite(name.replace("_", "-"), getattr(args, name))
    scheme = schemes.get(args.scheme)
    backends.get(args.backend)   # fail before any work if it cannot run here
    os.makedirs(args.out, exist_ok=True)
    observers = []
    if args.name == "hydrostatic":
        from sph.cases import hydrostatic as case
        dx = args.dx or args.depth / 20
        sim = case.setup(scheme, dim=args.dim, dx=dx, depth=args.depth, wall_manning_n=args.wall_manning_n)
        t_end = 2.0 if args.t_end is None else args.t_end
    elif args.name == "dam_break":
        from sph.cases import dam_break as case
        dx = args.dx or args.width / 20
        sim = case.setup(scheme, dim=args.dim, dx=dx, width=args.width, height=args.height,
                         length=args.length, depth_y=args.tank_width, wall_manning_n=args.wall_manning_n)
        t_end = 3.0 / math.sqrt(2 * 9.81 / args.width) if args.t_end is None else args.t_end
        front = case.FrontLog(interval=t_end / 200)
        observers.append(front)
    else:
        from sph.cases import roadway as case
        piece = "straight" if args.name == "roadway" else args.name
        dx = args.dx or 0.05
        sim = case.setup(scheme, piece=piece, dim=args.dim if piece in ("straight", "dip") else 3, dx=dx,
                         length=args.length or 4.0, slope=args.slope, arched=args.arched,
                         wall_manning_n=args.wall_manning_n)
        t_end = 2.0 if args.t_end is None else args.t_end
    sim.use_backend(args.backend)
    log = io.EnergyLog(interval=args.log_interval or t_end / 100)
    observers.append(log)
    if args.snapshot_interval:
        observers.append(io.Snapshots(os.path.join(args.out, "snapshots"), args.snapshot_interval,
                                      args.snapshot_format))
    # compile (cached after the first run) outside the timed loop
    sim.evaluate()
    sim.time_step()
    try:
        sim.run(t_end, observers=observers)
    finally:
        log.write(os.path.join(args.out, "log.csv"))
    extra = {"case": args.name, **getattr(sim, "case", {})}
    if args.name == "hydrostatic":
        prof = case.pressure_profile(sim, args.depth)
        io.write_csv(os.path.join(args.out, "pressure.csv"), ("depth_m", "pressure_pa"), prof)
    elif args.name == "dam_break":
        io.write_csv(os.path.join(args.out, "front.csv"), ("t_s", "front_x_m"), front.rows)
    else:
        rows = []
        for k, ab in enumerate(sim.absorbers):
            for r in ab.records:
                rows.append((k, *r))
        io.write_csv(os.path.join(args.out, "outflow.csv"),
                     ("absorber", "t_start_s", "t_end_s", "mass_kg", "momentum_x", "momentum_y", "momentum_z"),
                     rows)
        extra["mass_emitted_kg"] = sum(e.mass_emitted for e in sim.emitters)
        extra["mass_absorbed_kg"] = sum(a.mass_total for a in sim.absorbers)
    return io.write_run_json(os.path.join(args.out, "run.json"), sim, extra)


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        d = run(args)
    except SimulationUnstable as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{args.name}: {d['fluid']} fluid + {d['boundary']} boundary particles, {d['steps']} steps, "
          f"{d['wall_s']:.2f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
