"""Output: run log (energy, mass, time step), particle snapshots (meshio VTU or a
compact ``.npz``), ``run.json``.  Writers never compute physics beyond sums."""
from __future__ import annotations

import csv
import json
import os

import numpy as np

from sph.particles import FLUID


class EnergyLog:
    """Observer recording ``t_s, kinetic_energy_j, mass_kg, dt_s`` (plus
    potential and elastic energy) every ``interval`` seconds."""

    columns = ("t_s", "kinetic_energy_j", "mass_kg", "dt_s", "potential_energy_j", "elastic_energy_j",
               "n_fluid")

    def __init__(self, interval: float = 0.0):
        self.interval = float(interval)
        self.rows = []

    def __call__(self, sim):
        e = sim.energies()
        self.rows.append((sim.t, e["kinetic_energy_j"], e["mass_kg"], sim.dt, e["potential_energy_j"],
                          e["elastic_energy_j"], sim.particles.n_fluid))

    def array(self, name):
        return np.array([r[self.columns.index(name)] for r in self.rows])

    def write(self, path):
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow([repr(float(v)) if k < 6 else int(v) for k, v in enumerate(r)])


class Snapshots:
    """Observer writing particle snapshots every ``interval`` seconds to ``out_dir``
    as ``fmt`` = 'vtu' (meshio, one file per snapshot) or 'npz' (float32
    positions/velocities, float32 density/pressure, int8 kind, int64 ids)."""

    def __init__(self, out_dir, interval: float, fmt: str = "vtu", fluid_only: bool = False):
        if fmt not in ("vtu", "npz"):
            raise ValueError(f"unknown snapshot format {fmt!r}; use 'vtu' or 'npz'")
        if not interval > 0:
            raise ValueError(f"snapshot interval must be positive, got {interval}")
        self.out_dir, self.interval, self.fmt, self.fluid_only = out_dir, float(interval), fmt, fluid_only
        self.count = 0
        self.files = []
        os.makedirs(out_dir, exist_ok=True)

    def __call__(self, sim):
        pa = sim.particles
        sel = pa.kind == FLUID if self.fluid_only else np.ones(pa.n, bool)
        name = os.path.join(self.out_dir, f"particles_{self.count:05d}.{self.fmt}")
        if self.fmt == "npz":
            np.savez_compressed(name, t=sim.t, pos=pa.pos[sel].astype(np.float32),
                                vel=pa.vel[sel].astype(np.float32), rho=pa.rho[sel].astype(np.float32),
                                p=pa.p[sel].astype(np.float32), kind=pa.kind[sel], ids=pa.ids[sel])
        else:
            write_vtu(name, pa.pos[sel], {"velocity": pa.vel[sel], "density": pa.rho[sel],
                                          "pressure": pa.p[sel], "kind": pa.kind[sel].astype(np.int32),
                                          "id": pa.ids[sel]})
        self.files.append((sim.t, name))
        self.count += 1


def write_vtu(path, pos, point_data):
    """Particles as a meshio vertex mesh (``.vtu``).  XDMF is not offered: meshio's
    XDMF writer needs h5py, which mineflood does not depend on."""
    import meshio

    n = len(pos)
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    mesh = meshio.Mesh(np.asarray(pos, float), cells,
                       point_data={k: np.asarray(v) for k, v in point_data.items()})
    meshio.write(path, mesh)


def read_npz(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def write_run_json(path, sim, extra=None):
    d = {"fluid": sim.particles.n_fluid, "boundary": sim.particles.n_boundary, "steps": sim.steps,
         "wall_s": sim.wall_s, "t_s": sim.t, "dim": sim.dim, "dx_m": sim.dx, "scheme": sim.scheme.name,
         "c0_m_s": sim.c0, "rc_m": sim.rc, "wall_manning_n": sim.wall_manning_n,
         "particle_steps_per_s": (sim.particles.n * sim.steps / sim.wall_s) if sim.wall_s > 0 else None}
    if extra:
        d.update(extra)
    with open(path, "w") as f:
        json.dump(d, f, indent=2)
    return d


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(v)) for v in r])
