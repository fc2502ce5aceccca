"""The CPU's force and density-rate passes evaluate each moving pair once and apply it to
both particles (``sph.backends.cpu.HalfPairs``).  These tests hold them to the plain
per-particle sums over whole lists (the gather bodies the CUDA backend runs) and to
what a pairwise evaluation promises: Newton's third law, and a result that does not
depend on how the particles are cut into chunks."""
import dataclasses

import numpy as np
import pytest
from numba import njit

from sph import equations as eq
from sph import schemes
from sph.backends import cpu
from sph.cases import dam_break as db
from sph.particles import BOUNDARY, BUFFER, FLUID
from sph.simulation import SimulationUnstable

# Both forms add the same terms in a different order (and the pair form multiplies
# m_i into the partner's share): a few ulp per term, ~100 terms a particle.  1e-12 of
# the field's largest value is 1e4 x that; a missed or doubled pair moves a particle's
# acceleration by ~1 % of the field's scale.
TOL = 1e-12


@njit
def gather_forces(pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, lap, avc, pg, laminar, mu,
                  alpha, wall_av, wall_law, table, normal, depth, active, off, nbr):
    for ii in range(active.shape[0]):
        cpu.forces_at(active[ii], pos, vel, rho, inv_rho, p, m, kind, acc, gx, gy, gz, kid, rc, dim, lap, avc, pg,
                      laminar, mu, alpha, wall_av, wall_law, table, normal, depth, off, nbr)


@njit
def gather_density_rate(pos, vel, rho, inv_rho, m, kind, drho, kid, rc, dim, delta, dc, hyd, active, off, nbr):
    for ii in range(active.shape[0]):
        cpu.density_rate_at(active[ii], pos, vel, rho, inv_rho, m, kind, drho, kid, rc, dim, delta, dc, hyd,
                            off, nbr)


def moving_state(name, dim, buffer_share=0.0, steps=30, wall_manning_n=None):
    """A dam break some steps in (the column moving, pressures uneven), unequal masses,
    and optionally some fluid particles turned into buffer particles (they move and feel
    forces, have no density rate of their own, but count in their neighbours')."""
    if name == "stable+morris":   # the Morris laminar term, which no built-in scheme uses
        s = dataclasses.replace(schemes.stable(), laminar=eq.LAM_MORRIS, mu=0.05)
    else:
        s = schemes.get(name)        # paper: mean pressure gradient, Mueller laminar term
    # wall_manning_n: rough walls, the friction law instead of the walls' artificial viscosity
    sim = db.setup(s, dim=dim, dx=0.146 / (10 if dim == 3 else 20), width=0.146, wall_manning_n=wall_manning_n)
    for _ in range(steps):
        sim.step()
    pa = sim.particles
    rng = np.random.default_rng(7)
    fluid = np.nonzero(pa.kind == FLUID)[0]
    pa.m[fluid] *= rng.uniform(0.9, 1.1, fluid.size)   # an unequal-mass pair must still act and react
    if buffer_share:
        pa.kind[rng.choice(fluid, int(buffer_share * fluid.size), replace=False)] = BUFFER
    sim.particles = pa
    sim.evaluate()
    return sim


def pair_and_gather(sim):
    pa, s, g = sim.state, sim.scheme, sim.gravity
    off, nbr = sim._lists
    inv = 1.0 / pa.rho
    acc = np.zeros_like(pa.acc)
    _, _, _, _, _, lap, avc = cpu.forces_constants(s.kernel, sim.rc, sim.dim, s.alpha, sim.c0)
    gather_forces(pa.pos, pa.vel, pa.rho, inv, pa.p, pa.m, pa.kind, acc, g[0], g[1], g[2], s.kernel, sim.rc,
                  sim.dim, lap, avc, s.pressure_gradient, s.laminar, s.mu, s.alpha, sim.wall_av, sim.wall_law,
                  sim._wall_table, pa.wall_normal, pa.wall_depth, sim._moving, off, nbr)
    out = {"acc": (pa.acc[sim._moving].copy(), acc[sim._moving])}
    if sim.continuity:
        sim.density_rate()
        drho = np.zeros_like(pa.drho)
        _, _, _, _, dc, hyd = cpu.density_rate_constants(s.kernel, sim.rc, sim.dim, s.delta, sim.rho0, sim.c0,
                                                         g[2])
        gather_density_rate(pa.pos, pa.vel, pa.rho, inv, pa.m, pa.kind, drho, s.kernel, sim.rc, sim.dim, s.delta,
                            dc, hyd, sim._fluid, off, nbr)
        out["drho"] = (pa.drho[sim._fluid].copy(), drho[sim._fluid])
    return out


@pytest.mark.parametrize("name,dim,buffer_share,n", [("stable", 3, 0.0, None), ("stable", 2, 0.2, None),
                                                      ("paper", 3, 0.0, None), ("paper", 2, 0.2, None),
                                                      ("stable+morris", 3, 0.0, None), ("stable", 3, 0.2, 0.03),
                                                      ("stable", 2, 0.0, 0.03)])
def test_each_pair_once_gives_the_per_particle_sums(name, dim, buffer_share, n):
    sim = moving_state(name, dim, buffer_share, wall_manning_n=n)
    assert sim._pairs.off[-1] < 0.75 * (sim._lists[0][sim._moving + 1] - sim._lists[0][sim._moving]).sum()
    for field, (pair, gather) in pair_and_gather(sim).items():
        scale = np.abs(gather).max()
        assert scale > 0
        assert np.abs(pair - gather).max() <= TOL * scale, field


def test_internal_forces_cancel_pairwise():
    # Newton's third law: with the walls' share and gravity taken out, the momentum the
    # pair forces give the fluid sums to zero (to rounding of the largest single force)
    sim = moving_state("stable", 3)
    pa = sim.state
    pa.kind[pa.kind == BOUNDARY] = BUFFER          # walls become moving partners
    sim.particles = pa
    sim.evaluate()
    f = pa.m[sim._moving, None] * (pa.acc[sim._moving] - sim.gravity)
    assert np.abs(f.sum(axis=0)).max() <= 1e-11 * np.abs(f).max() * len(f) ** 0.5


def test_chunking_does_not_change_the_result_beyond_rounding():
    # the number of chunks only regroups the sums of the partners' shares
    sim = moving_state("stable", 3)
    pa, s, g = sim.state, sim.scheme, sim.gravity
    res = []
    for chunks in (1, 3, cpu.PAIR_CHUNKS):
        hp = cpu.HalfPairs(pa.kind, *sim._lists, sim._moving, True, chunks=chunks)
        assert hp.bounds[0] == 0 and hp.bounds[-1] == sim._moving.size and np.all(np.diff(hp.bounds) >= 0)
        acc = np.zeros_like(pa.acc)
        cpu.forces(pa.pos, pa.vel, pa.rho, 1.0 / pa.rho, pa.p, pa.m, pa.kind, acc, g[0], g[1], g[2], s.kernel,
                   sim.rc, sim.dim, s.pressure_gradient, s.laminar, s.mu, s.alpha, sim.c0, sim.wall_av, sim.wall_law,
                   sim._wall_table, pa.wall_normal, pa.wall_depth, sim._moving, hp)
        res.append(acc[sim._moving])
    for a in res[1:]:
        assert np.abs(a - res[0]).max() <= TOL * np.abs(res[0]).max()


def test_density_rate_without_recorded_pairs_is_refused():
    sim = moving_state("stable", 2, steps=1)
    pa, s = sim.state, sim.scheme
    hp = cpu.force_pairs(pa.kind, *sim._lists, sim._moving, False)
    with pytest.raises(ValueError, match="record=True"):
        cpu.density_rate(pa.pos, pa.vel, pa.rho, 1.0 / pa.rho, pa.m, pa.kind, pa.drho, -9.81, s.kernel, sim.rc,
                         sim.dim, s.delta, sim.rho0, sim.c0, sim._fluid, sim._moving, hp)


def test_a_kind_changed_in_place_does_not_reach_outside_the_chunk_rows():
    # kinds must change through Simulation.particles (or invalidate()); changed in place
    # after a list build, the pairwise passes keep to the kinds their rows were laid out
    # for, instead of sending a former wall's share to a row no chunk owns
    sim = moving_state("stable", 3, steps=5)
    pa = sim.state
    before = pa.acc.copy()
    walls = np.nonzero(pa.kind == BOUNDARY)[0]
    pa.kind[walls[: walls.size // 2]] = BUFFER        # in place: the lists are not rebuilt
    sim.evaluate()
    sim.density_rate()
    assert np.array_equal(pa.acc[sim._moving], before[sim._moving])
    assert np.all(np.isfinite(pa.drho))


def test_pairs_for_another_particle_set_are_refused():
    # the chunk rows are laid out for the moving particles in ascending order; any other
    # set would put a partner's share outside its chunk's rows
    sim = moving_state("stable", 2, steps=1)
    pa = sim.state
    for wrong in (sim._moving[::-1].copy(), sim._moving[1:], sim._fluid if sim._fluid.size < sim._moving.size
                  else np.concatenate((sim._moving, np.nonzero(pa.kind == BOUNDARY)[0][:1]))):
        with pytest.raises(ValueError, match="ascending order"):
            cpu.force_pairs(pa.kind, *sim._lists, wrong, True)


def test_a_non_finite_buffer_particle_spreads_nan_to_its_fluid_neighbours():
    """first_bad checks fluid particles only, and the lists are not rebuilt for a particle
    whose displacement is NaN, so a buffer particle (an emitter's) that went to NaN between
    two builds must poison the fluid around it through the force pass, or the run would
    go on with it.  The branch-free test of 'inside rc' dropped a pair at NaN distance (a
    NaN compares False both ways) until it counted NaN as inside."""
    sim = moving_state("stable", 2, buffer_share=0.2)
    builds = sim.rebuilds
    st = sim.state
    buf = np.nonzero(st.kind == BUFFER)[0][0]
    st.pos[buf] = np.nan            # in place, as a drift with a NaN velocity leaves it
    sim.evaluate()
    assert sim.rebuilds == builds   # the same lists: the NaN reached the force pass
    assert np.isnan(sim.state.acc[sim.state.kind == FLUID]).any()
    with pytest.raises(SimulationUnstable, match="went unstable"):
        sim._check_state()
