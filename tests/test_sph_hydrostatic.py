"""Hydrostatic tank: a water column at rest must stay at rest with p = rho0 g (H - z).

Runs 2 s of physical time from the hydrostatic initial density field (2D: 16 x 16
particles; 3D: 8 x 8 x 8).  Reference: tests/data/sph/hydrostatic_tank_analytic.csv
(the analytic profile, case W).
"""
import csv
import os

import numpy as np
import pytest

from sph import schemes
from sph.cases import hydrostatic as hs
from sph.io import EnergyLog

DATA = os.path.join(os.path.dirname(__file__), "data", "sph")
RUNS = {}


def analytic():
    rows = [r for r in csv.reader(l for l in open(os.path.join(DATA, "hydrostatic_tank_analytic.csv"))
                                  if not l.startswith("#"))][1:]
    w = [r for r in rows if r[0] == "W"]
    return np.array([[float(r[4]), float(r[5])] for r in w]), float(w[0][1]), float(w[0][2]), float(w[0][3])


def run(scheme_name, wall, dim, depth=0.2, t_end=2.0):
    key = (scheme_name, wall, dim)
    if key not in RUNS:
        s = schemes.get(scheme_name).with_(wall=wall)
        dx = depth / 16 if dim == 2 else depth / 8
        sim = hs.setup(s, dim=dim, dx=dx, depth=depth, width=depth)
        log = EnergyLog(0.05)
        sim.run(t_end, observers=[log])
        RUNS[key] = (sim, log, depth)
    return RUNS[key]


CASES = [("stable", "eq11_adami", 2), ("stable", "eq11_adami", 3)]


def test_reference_profile_is_the_formula():
    # the copied reference data are p = rho0 g (H - z): a guard against a wrong copy
    prof, rho0, g, H = analytic()
    assert np.allclose(prof[:, 1], rho0 * g * (H - prof[:, 0]), rtol=1e-9)


@pytest.mark.parametrize("scheme_name,wall,dim", CASES)
def test_pressure_is_hydrostatic_away_from_the_surface(scheme_name, wall, dim):
    sim, log, depth = run(scheme_name, wall, dim)
    prof = hs.pressure_profile(sim, depth)
    _, rho0, g, _ = analytic()
    # "away from the surface": deeper than one kernel support, where every
    # particle has a full neighbourhood (the top layer's pressure is a few Pa)
    deep = prof[:, 0] > sim.rc
    expect = rho0 * g * prof[deep, 0]
    err = np.abs(prof[deep, 1] - expect) / expect
    # 3 %: the acceptance bound (measured: < 2 % in 2D)
    assert err.max() < 0.03, list(zip(prof[deep, 0], err))


@pytest.mark.parametrize("scheme_name,wall,dim", CASES)
def test_kinetic_energy_decays_after_start_up(scheme_name, wall, dim):
    sim, log, depth = run(scheme_name, wall, dim)
    ek = log.array("kinetic_energy_j")
    t = log.array("t_s")
    peak = ek.max()
    mass = log.array("mass_kg")[-1]
    # the water stays at rest: the start-up transient (the discrete initial
    # state is not exactly in equilibrium) never exceeds 1e-5 of m g H, i.e.
    # rms speeds below 0.5 % of sqrt(g H) ...
    assert peak < 1e-5 * mass * 9.81 * depth
    # ... and it is being damped: at the end it is below half its peak
    assert ek[-1] < 0.5 * peak
    assert t[-1] == pytest.approx(2.0, abs=1e-3)


@pytest.mark.parametrize("scheme_name,wall,dim", CASES)
def test_no_particle_crosses_a_wall(scheme_name, wall, dim):
    sim, log, depth = run(scheme_name, wall, dim)
    f = sim.fluid()["pos"]
    ax = [0, 2] if dim == 2 else [0, 1, 2]
    # walls are at 0 and at the tank width/depth on the side walls; the floor at z = 0
    assert (f[:, ax] > 0).all()
    assert (f[:, 0] < depth).all()
    if dim == 3:
        assert (f[:, 1] < depth).all()
    assert sim.particles.n_fluid == (16 * 16 if dim == 2 else 8 ** 3)


@pytest.mark.parametrize("scheme_name,wall,dim", CASES)
def test_mass_is_conserved_exactly(scheme_name, wall, dim):
    sim, log, depth = run(scheme_name, wall, dim)
    m = log.array("mass_kg")
    assert (m == m[0]).all()   # fixed particle masses, no particle lost: bitwise equal sums


def test_a_lake_on_a_sloped_floor_stays_at_rest():
    # Still water over a 10 % floor (2D section of a closed 1 m roadway, 0.12 m deep at
    # its low end): the floor's walls are sampled on the roadway's own lattice, so the
    # floor is a plane, not a staircase of the world lattice. What moves is the settling
    # of a fresh lattice under a level surface. Measured after 2 s: the fastest particle
    # 0.009 m/s with the roadway's lattice, 0.026 m/s with the world lattice's staircase;
    # the bound, 0.02 m/s, is 2 % of the long-wave speed sqrt(g H) = 1.1 m/s.
    from sph import geometry as geo
    from sph.particles import FLUID
    from sph.simulation import Domain, Simulation
    s = schemes.stable()
    dx, slope, length = 0.01, 0.1, 1.0
    nl = geo.n_layers(s, dx)
    road = geo.Roadway((0, 0, 0), (length, 0, -length * slope), 1.0, 0.4)
    lo, hi = np.array([0.0, 0.0, -length * slope]), np.array([length, 0.0, 0.4])
    wall = geo.sample_walls(road, lo, hi, dx, nl, 2)
    level = -length * slope + 0.12
    fluid, _ = geo.roadway_aligned(road, dx, nl, fill_height=1.0, dim=2)
    fluid = fluid[fluid[:, 2] < level]
    parts = geo.build_particles(fluid, wall, s, dx, 2, 1000.0, s.c0_factor * 2.0, 9.81, surface_z=level)
    sim = Simulation(parts, s, Domain(lo - 0.2, hi + 0.2), 2, dx, u_max=2.0)
    n0 = int((parts.kind == FLUID).sum())
    sim.run(2.0)
    pa = sim.particles
    fl = pa.kind == FLUID
    assert fl.sum() == n0
    assert np.linalg.norm(pa.vel[fl], axis=1).max() < 0.02
    # no water below the sloped floor (half a spacing: the first row's own place)
    assert road.local(pa.pos[fl])[2].min() > 0.0
