"""Dam break of a water column of width a and height 2a against the back wall
of a tank (Martin & Moyce 1952, n^2 = 2; Koshizuka & Oka 1996), 2D, a = 0.1 m,
dx = a/20, until T = t sqrt(2g/a) = 3 (the front near Z = x/a = 4).

The error table against particle spacing, and the square column, are in
benchmarks/sph_dam_break_convergence.py and docs/sph.md.
"""
import csv
import math
import os

import numpy as np
import pytest

from sph import schemes
from sph.cases import dam_break as db
from sph.io import EnergyLog

DATA = os.path.join(os.path.dirname(__file__), "data", "sph")
A = 0.1
G = 9.81
TS = math.sqrt(2 * G / A)
RUNS = {}


def reference(fname, source):
    rows = [r for r in csv.reader(l for l in open(os.path.join(DATA, fname)) if not l.startswith("#"))][1:]
    sel = [r for r in rows if r[0] in source]
    return np.array([float(r[1]) for r in sel]), np.array([float(r[2]) for r in sel])


def run(name):
    if name not in RUNS:
        sim = db.setup(schemes.get(name), dim=2, dx=A / 20, width=A)
        front = db.FrontLog(0.002)
        log = EnergyLog(0.002)
        sim.run(3.0 / TS, observers=[front, log])
        RUNS[name] = (sim, np.array(front.rows), log)
    return RUNS[name]


SCHEMES = ["stable", "paper"]


@pytest.mark.parametrize("name", SCHEMES)
def test_surge_front_follows_the_experiments(name):
    sim, fr, log = run(name)
    t, x = fr[:, 0], fr[:, 1]
    # the front starts at the column width and never moves back by much.  How far
    # the tip may step back is a property of the scheme: the stable scheme's front
    # stepped back at most 0.11 dx in each of 10 runs whose start positions differed
    # by 0 to 1e-10 relative; the paper scheme's splashing tip breaks off in groups,
    # and its worst step back in the same 10 runs ranged over 0.28-3.77 dx (which
    # splash happens is decided by rounding)
    assert x[0] == pytest.approx(A, rel=1e-9)
    assert np.all(np.diff(x) >= -(0.5 if name == "stable" else 5.0) * sim.dx)
    assert x[-1] > 3.0 * A
    for fname, src in (("koshizuka_oka_1996_dam_break_front.csv", ("KO_exp",)),
                       ("martin_moyce_1952_n2_2_surge_front.csv", ("P1", "P2"))):
        T, Z = reference(fname, src)
        mean, mx, n = db.front_error(t, x, A, T, Z, TS, z_max=4.0)
        assert n >= 4
        # 15 % mean: at dx = a/20 the simulated front leads the experiments by
        # ~10 % (the measured table in docs/sph.md); the experiments' own
        # scatter (gate opening, two digitisations) is up to ~8 %
        assert mean < 0.15, (fname, mean, mx)


@pytest.mark.parametrize("name", SCHEMES)
def test_mass_is_conserved_exactly(name):
    sim, fr, log = run(name)
    m = log.array("mass_kg")
    assert (m == m[0]).all() and sim.particles.n_fluid == 20 * 40


def test_energy_budget_is_dissipative_for_the_stable_scheme():
    sim, fr, log = run("stable")
    e = log.array("kinetic_energy_j") + log.array("potential_energy_j") + log.array("elastic_energy_j")
    scale = log.array("mass_kg")[0] * G * A   # initial potential energy of the column (m g H/2, H = 2a)
    # the conservative part is time-reversible and artificial viscosity only
    # removes energy: the total may not rise above its start by more than the
    # integrator's O(dt^2) fluctuation (0.5 % of the scale), and by T = 3 it
    # has dissipated something but far from everything
    assert e.max() <= e[0] + 5e-3 * scale
    assert 0.0 < e[0] - e[-1] < 0.5 * scale


def test_square_column_front_follows_martin_moyce():
    # square column (n^2 = 1): Martin & Moyce's T = n t sqrt(g/a) = t sqrt(g/a).
    # Stable scheme only: the paper scheme gains energy and here throws spray
    # over the back wall (out of the domain at t = 0.29 s); its square-column
    # error at a = 0.146 m is in docs/sph.md
    sim = db.setup(schemes.stable(), dim=2, dx=A / 20, width=A, height=A)
    front = db.FrontLog(0.002)
    ts = math.sqrt(G / A)
    sim.run(3.3 / ts, observers=[front])
    fr = np.array(front.rows)
    T, Z = reference("martin_moyce_1952_square_column_surge_front.csv", ("A",))
    mean, mx, n = db.front_error(fr[:, 0], fr[:, 1], A, T, Z, ts, z_max=4.0)
    # measured at a/dx = 20: 4.8 % mean (a = 0.146 m); 12 % leaves room
    # for the front-detection jitter of one particle spacing (5 % of a)
    assert n >= 10 and mean < 0.12, (mean, mx)
