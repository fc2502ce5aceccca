"""``Simulation``: particles + scheme + domain, stepped with an adaptive time step."""
from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass

import numba
import numpy as np

from sph import backends
from sph import integrators
from sph import walls
from sph.neighbours import CellList, Grid
from sph.particles import BOUNDARY, FLUID, Particles
from sph.schemes import CONTINUITY, Scheme


def cfl_time_step(scheme: Scheme, dx: float, c0: float, vmax: float) -> float:
    """The CFL limit ``cfl h / (c0 + |v|max)`` (s), with h = rc/2 = rc_over_dx dx / 2."""
    return scheme.cfl * (0.5 * (scheme.rc_over_dx * dx)) / (c0 + vmax)


class SimulationUnstable(RuntimeError):
    """Raised when a run goes unstable; carries where and when."""

    def __init__(self, message, t=None, particle=None, position=None):
        super().__init__(message)
        self.t = t
        self.particle = particle
        self.position = position


@dataclass
class Domain:
    """Axis-aligned box that contains every particle for the whole run."""
    lo: tuple
    hi: tuple

    def __post_init__(self):
        self.lo = np.asarray(self.lo, dtype=float).reshape(3)
        self.hi = np.asarray(self.hi, dtype=float).reshape(3)
        if not (np.all(np.isfinite(self.lo)) and np.all(np.isfinite(self.hi))):
            raise ValueError(f"domain bounds must be finite, got {self.lo}, {self.hi}")


#: the mine format's bound (mines.validate: no roadway is rougher; a rubble-choked drift ~0.1).
#: The friction law saturates far below it (sph.walls.LOG_MIN).
MAX_MANNING_N = 1.0


def wall_friction(manning_n, scheme: Scheme, dx: float, dim: int, g: float = 9.81):
    """``(n, wall_av, wall_law)`` the force pass takes: without a roughness the artificial
    viscosity acts at walls (``wall_av``) and there is no friction law (``wall_law[0] = 0``);
    with one, ``wall_law = (C_f, g n^2 / dx^(1/3), s_row V_0, s_deep / s_row, 1 / dx,
    (FRICTION_TABLE - 1) / (FRICTION_REACH dx))`` (``V_0`` a particle's volume on the start
    lattice): the log law's and Manning's coefficients (Manning's at a depth of one
    spacing), the film sums, and the points per metre of ``sph.walls.friction_table``
    (``sph.walls``, "Wall friction"; ``g`` (m/s^2) is the simulation's gravity)."""
    if manning_n is None:
        return None, True, NO_WALL_LAW
    n = float(manning_n) if isinstance(manning_n, numbers.Real) and not isinstance(manning_n, (bool, np.bool_)) \
        else None
    if n is None or not math.isfinite(n) or not 0.0 <= n <= MAX_MANNING_N:
        raise ValueError(f"wall_manning_n (the walls' roughness) must be a Manning n in [0, {MAX_MANNING_N:g}] "
                         f"s/m^(1/3) (rock: 0.02-0.05), "
                         f"got {manning_n!r}")
    row, deep = walls.film_sums(scheme.rc_over_dx, dim)
    if row <= 0.0:
        raise ValueError(f"rough walls (wall_manning_n) need a support wider than one spacing to read the water's "
                         f"depth; the scheme has rc = {scheme.rc_over_dx:g} dx (use rc_over_dx > 1)")
    f_log = walls.skin_friction(n, 0.5 * dx)
    f_man = walls.manning_friction(n, dx, g)
    # a particle's volume on the start lattice: dx^d with continuity masses, 1 / sum W with
    # summation masses (geometry.build_particles); the depth is read in those volumes
    if scheme.density == CONTINUITY:
        vol = dx ** dim
    else:
        from sph.geometry import lattice_sum
        vol = 1.0 / lattice_sum(scheme.kernel_density, scheme.rc_over_dx * dx, dx, dim)
    scale = (walls.FRICTION_TABLE - 1) / (walls.FRICTION_REACH * dx)
    return n, False, (f_log, f_man, row * vol, deep, 1.0 / dx, scale)


#: the force pass's friction law when the walls have no stated roughness (none)
NO_WALL_LAW = (0.0, 0.0, 1.0, 2.0, 0.0, 0.0)


def _positive(name, v, allow_none=False):
    if v is None and allow_none:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be positive and finite, got {v}")
    return v


class Simulation:
    """A weakly-compressible SPH run.

    Parameters
    ----------
    particles : Particles (fluid, boundary and buffer particles)
    scheme : Scheme (``sph.schemes.paper()`` or ``stable()`` or a variant)
    domain : Domain or (lo, hi); particles leaving it stop the run with an error
    dim : 2 (x-z plane) or 3
    dx : particle spacing (m); the kernel support is ``scheme.rc_over_dx * dx``
    u_max : largest expected flow speed (m/s); ``c0 = scheme.c0_factor * u_max``
    dt_max : optional upper limit of the time step (s)
    backend : ``"cpu"`` or ``"cuda"`` (``sph.backends``; ``"cuda"`` raises ``ValueError`` without a GPU)
    emitters, absorbers : open boundaries (``sph.open_boundaries``)
    wall_manning_n : roughness of the walls (Manning n, s m^-1/3): the fluid feels the
        rough-wall friction law of ``sph.walls`` there and the artificial viscosity
        does not act with wall particles.  None (the default): no friction law; the
        scheme's artificial viscosity acts with wall particles as with fluid ones.

    The backend computes on ``state`` (for ``"cpu"`` the ``Particles`` themselves; for
    ``"cuda"`` device arrays); ``particles`` is the host copy, brought up to date when
    read (output times).  With the CUDA backend, change particles by assigning
    ``sim.particles``, not in place.
    """

    def __init__(self, particles: Particles, scheme: Scheme, domain, dim: int, dx: float,
                 u_max: float, rho0: float = 1000.0, gravity=(0.0, 0.0, -9.81),
                 dt_max: float | None = None, c0: float | None = None, backend: str = "cpu",
                 integrator: str = "leapfrog", emitters=(), absorbers=(), skin: float = 0.15,
                 threads: int | None = None, parallel_min: int = 20000,
                 wall_manning_n: float | None = None):
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        scheme.validate()
        self.dim = dim
        self.dx = _positive("dx", dx)
        self.u_max = _positive("u_max", u_max)
        self.rho0 = _positive("rho0", rho0)
        self.dt_max = _positive("dt_max (time step limit)", dt_max, allow_none=True)
        self.gravity = np.asarray(gravity, dtype=float).reshape(3)
        if not np.all(np.isfinite(self.gravity)):
            raise ValueError(f"gravity must be finite, got {self.gravity}")
        if dim == 2 and self.gravity[1] != 0.0:
            raise ValueError("in 2D (x-z plane) gravity must have no y component")
        self.scheme = scheme
        self.c0 = _positive("c0", c0) if c0 is not None else scheme.c0_factor * self.u_max
        self.rc = scheme.rc_over_dx * self.dx
        self.h = 0.5 * self.rc
        self.wall_manning_n, self.wall_av, self.wall_law = wall_friction(wall_manning_n, scheme, self.dx, dim,
                                                                        float(np.linalg.norm(self.gravity)))
        # the per-pair table of the wall a fluid particle covers (sph.walls.wall_cover)
        self._wall_table_host = walls.friction_table(scheme.kernel, scheme.rc_over_dx, dim, self.dx) \
            if self.wall_law[0] > 0.0 else np.zeros(walls.FRICTION_TABLE)
        if not (math.isfinite(skin) and 0.0 <= skin <= 1.0):
            raise ValueError(f"skin must be in [0, 1] (a fraction of rc), got {skin}")
        self.skin = skin * self.rc
        if threads is not None and not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads must be a positive integer, got {threads!r}")
        self.threads = threads
        self.parallel_min = int(parallel_min)
        self.rebuilds = 0
        self._lists = None
        self._ref = None
        if not isinstance(domain, Domain):
            domain = Domain(*domain)
        self.domain = domain
        size = (domain.hi - domain.lo)[[0, 2] if dim == 2 else [0, 1, 2]]
        if np.any(size <= 0):
            raise ValueError(f"domain is empty: lo={domain.lo}, hi={domain.hi}")
        if self.dx > size.min():
            raise ValueError(f"dx = {self.dx} m is larger than the domain ({size.min()} m across)")
        self.grid = Grid.for_domain(domain.lo, domain.hi, self.rc + self.skin, dim)
        self.cells = CellList(self.grid)
        self._stale = False
        self.integrator = integrators.get(integrator)
        self.continuity = scheme.density == CONTINUITY
        self.particles = particles
        if particles.n_fluid == 0 and not emitters:
            raise ValueError("no fluid particles (is dx larger than the fluid block?)")
        if dim == 2 and particles.n and np.any(particles.pos[:, 1] != 0.0):
            raise ValueError("2D particles must lie in the x-z plane (y = 0)")
        self.emitters = list(emitters)
        self.absorbers = list(absorbers)
        for em in self.emitters:
            em.attach(self)
        self.t = 0.0
        self.steps = 0
        self.dt = 0.0
        self.wall_s = 0.0
        self._wall_acc = np.zeros(3)
        self._p_floor = -1e300 if scheme.pressure_floor is None else float(scheme.pressure_floor)
        self._evaluated = False
        self.use_backend(backend)

    # ------------------------------------------------------------------
    @property
    def particles(self) -> Particles:
        """The particles in host memory, copied back from the backend's state if that
        has changed since (on the CPU backend they are the state)."""
        if self._stale:
            self.backend.download(self.state, self._particles)
            self._stale = False
        return self._particles

    def _check_wall_faces(self, particles: Particles) -> None:
        """Rough walls read the fluid's height above each wall particle's face: walls none
        of whose particles has a face would exert no friction at all.  (Single wall
        particles without one, on a ridge of the rock, exert none: ``geometry.wall_feet``.)"""
        wall = particles.kind == BOUNDARY
        if self.wall_law[0] > 0.0 and wall.any() and not np.any(particles.wall_depth[wall] > 0.0):
            raise ValueError("rough walls (wall_manning_n) need each wall particle's face (its normal and depth "
                             "below it): build the particles with sph.geometry.build_particles(..., "
                             "wall_shape=<the void the walls bound>) or set Particles.wall_normal and "
                             "wall_depth (sph.geometry.wall_feet)")

    @particles.setter
    def particles(self, value: Particles):
        self._check_wall_faces(value)
        self._particles = value
        self._stale = False
        if hasattr(self, "state"):
            self.state = self.backend.upload(value)
            self.invalidate()
            self._evaluated = False

    def use_backend(self, name: str) -> None:
        """Compute on backend ``name`` from now on (``sph.backends``; ``ValueError`` if
        it cannot run here): the particles move to its memory."""
        new = backends.get(name)
        pa = self.particles
        self.backend = new
        self.state = new.upload(pa)
        self._wall_table = new.constant_array(self._wall_table_host)
        self.invalidate()
        self._evaluated = False

    def _check_domain(self):
        pa = self.particles
        lo, hi = self.domain.lo, self.domain.hi
        ax = [0, 2] if self.dim == 2 else [0, 1, 2]
        bad = np.nonzero(np.any((pa.pos[:, ax] < lo[ax]) | (pa.pos[:, ax] > hi[ax])
                                | ~np.isfinite(pa.pos[:, ax]), axis=1))[0]
        if len(bad):
            i = bad[0]
            raise SimulationUnstable(
                f"particle {pa.ids[i]} left the domain at t = {self.t:.6g} s, position {pa.pos[i]}"
                f" (the run is unstable or the domain is too small)",
                t=self.t, particle=int(pa.ids[i]), position=pa.pos[i].copy())

    def invalidate(self):
        """Force a re-sort and new neighbour lists (particles added or removed)."""
        self._lists = None

    def _neighbours(self):
        """Verlet lists within rc + skin, rebuilt (after re-sorting the particles
        by cell) once some particle has moved skin/2 since the last build."""
        st, be = self.state, self.backend
        if (self._lists is not None and self._ref.shape == st.pos.shape
                and 2.0 * be.max_displacement(st.pos, self._ref, st.kind) < self.skin):
            return self._lists
        be.sort_by_cell(st, self.cells, self._check_domain)
        self._stale = be.RESIDENT
        self._lists = be.build_lists(st.pos, st.kind, self.rc + self.skin, self.cells)
        self._ref = be.copy(st.pos)
        self._fluid, self._moving, self._walls = be.active_sets(st.kind, self._lists[0])
        # the pairs the force (and density-rate) pass walks, in the backend's form
        self._pairs = be.force_pairs(st.kind, *self._lists, self._moving, self.continuity)
        self.rebuilds += 1
        return self._lists

    def evaluate(self):
        """Neighbours, then density/pressure, wall pressure and forces."""
        off, nbr = self._neighbours()
        pa = self.state
        be, s = self.backend, self.scheme
        g = self.gravity
        if self.continuity:
            be.eos_update(pa.rho, pa.kind, pa.p, s.eos, self.rho0, self.c0, self._p_floor)
        else:
            be.summation_density(pa.pos, pa.m, pa.kind, pa.rho, pa.p, s.kernel_density, self.rc,
                                 self.dim, self.rho0, self.c0, s.eos, self._p_floor, self._fluid, off, nbr)
        be.wall_pressure(pa.pos, pa.rho, pa.p, pa.kind, self._wall_acc, g[0], g[1], g[2], s.wall,
                         s.kernel, self.rc, self.dim, s.eos, self.rho0, self.c0, self._walls, off, nbr)
        be.forces(pa.pos, pa.vel, pa.rho, be.reciprocal(pa.rho), pa.p, pa.m, pa.kind, pa.acc, g[0], g[1], g[2],
                  s.kernel, self.rc, self.dim, s.pressure_gradient, s.laminar, s.mu, s.alpha,
                  self.c0, self.wall_av, self.wall_law, self._wall_table, pa.wall_normal,
                  pa.wall_depth, self._moving, self._pairs)
        self._evaluated = True
        self._stale = be.RESIDENT

    def density_rate(self):
        """d rho/dt (continuity + delta-SPH) at the current velocities and at the
        positions of the last evaluation (whose recorded pairs inside rc it may walk):
        call it after ``evaluate`` and before the positions move."""
        pa, s, be = self.state, self.scheme, self.backend
        be.density_rate(pa.pos, pa.vel, pa.rho, be.reciprocal(pa.rho), pa.m, pa.kind, pa.drho, self.gravity[2],
                        s.kernel, self.rc, self.dim, s.delta, self.rho0, self.c0,
                        self._fluid, self._moving, self._pairs)

    def time_step(self) -> float:
        """min of the CFL, force and viscous limits (and ``dt_max``)."""
        s = self.scheme
        vmax, amax = self.backend.extrema(self.state.vel, self.state.acc, self.state.kind)
        dt = cfl_time_step(s, self.dx, self.c0, vmax)
        if amax > 0:
            dt = min(dt, s.force_factor * math.sqrt(self.h / amax))
        if s.laminar and s.mu > 0:
            dt = min(dt, s.visc_factor * self.h * self.h * self.rho0 / s.mu)
        if self.dt_max is not None:
            dt = min(dt, self.dt_max)
        return dt

    def _check_state(self):
        st = self.state
        i = self.backend.first_bad(st.pos, st.vel, st.rho, st.acc, st.kind, self.c0, self.rho0,
                                   self.continuity)
        if i >= 0:
            pa = self.particles
            raise SimulationUnstable(
                f"run went unstable at t = {self.t:.6g} s (step {self.steps}): particle {pa.ids[i]} "
                f"at {pa.pos[i]} has velocity {pa.vel[i]}, density {pa.rho[i]:.6g}"
                f" (|v| limit c0 = {self.c0:.3g} m/s"
                f"{', density within 50 % of rho0' if self.continuity else ''}); "
                f"reduce dt (scheme.cfl) or dx, or use the 'stable' scheme",
                t=self.t, particle=int(pa.ids[i]), position=pa.pos[i].copy())

    def _n_threads(self) -> int:
        """Threads for the loops: ``threads`` if given; otherwise one thread below
        ``parallel_min`` particles (a parallel region costs a thread wake-up per
        loop, ~5 per step: measured 0.5 ms/step on 1 thread against 18 ms/step
        on 2 for a 430-particle tank on a loaded 2-core machine), all above."""
        if self.threads is not None:
            return min(self.threads, numba.config.NUMBA_NUM_THREADS)
        return 1 if self.particles.n < self.parallel_min else numba.config.NUMBA_NUM_THREADS

    def step(self) -> float:
        nt = self._n_threads()
        old = numba.get_num_threads()
        if nt != old:
            numba.set_num_threads(nt)
        try:
            return self._step()
        finally:
            if nt != old:
                numba.set_num_threads(old)

    def _step(self) -> float:
        if not self._evaluated:
            self.evaluate()
        dt = self.time_step()
        if not (dt > 0.0) or not math.isfinite(dt):
            raise SimulationUnstable(f"time step {dt} at t = {self.t:.6g} s", t=self.t)
        self.integrator.step(self, dt)
        self._stale = self.backend.RESIDENT
        self.t += dt
        self.steps += 1
        self.dt = dt
        self._check_state()
        changed = False
        for ob in self.absorbers:
            changed |= ob.apply(self, dt)
        for em in self.emitters:
            changed |= em.apply(self, dt)
        if changed:
            self._stale = self.backend.RESIDENT
            self.invalidate()
            self.evaluate()
        return dt

    def run(self, t_end: float, observers=()):
        """Step until ``t`` reaches ``t_end``; each observer is called as
        ``obs(sim)`` at t = 0 and then whenever ``sim.t`` passes its next
        ``obs.interval`` (every step if it has none).  Returns ``self``.
        ``wall_s`` accumulates the wall time of the stepping (first-call
        compilation excluded when the kernels are cached or warmed)."""
        t_end = float(t_end)
        if not math.isfinite(t_end) or t_end < self.t:
            raise ValueError(f"t_end must be finite and >= the current time, got {t_end}")
        if not self._evaluated:
            self.evaluate()
        nexts = []
        for ob in observers:
            ob(self)
            nexts.append(self.t + getattr(ob, "interval", 0.0) if getattr(ob, "interval", 0.0) else None)
        t0 = time.perf_counter()
        while self.t < t_end - 1e-12:
            self.step()
            for k, ob in enumerate(observers):
                if nexts[k] is None or self.t >= nexts[k] - 1e-12 or self.t >= t_end - 1e-12:
                    ob(self)
                    if nexts[k] is not None:
                        while nexts[k] <= self.t + 1e-12:
                            nexts[k] += ob.interval
        self.wall_s += time.perf_counter() - t0
        return self

    # ------------------------------------------------------------------
    def energies(self):
        """dict of fluid kinetic, potential (relative to z = 0), elastic energy and mass."""
        pa = self.particles
        g = self.gravity
        ek, ep, ee, m = self.backend.energies(pa.pos, pa.vel, pa.rho, pa.m, pa.kind, g[0], g[1], g[2],
                                              self.scheme.eos, self.rho0, self.c0, self._p_floor)
        # the mass as a correctly rounded sum: independent of the particle order,
        # so a constant set of masses reports a bitwise constant total
        m = math.fsum(pa.m[pa.kind == FLUID].tolist())
        return {"kinetic_energy_j": ek, "potential_energy_j": ep, "elastic_energy_j": ee, "mass_kg": m}

    def fluid(self):
        """Views of the fluid particles (copies)."""
        pa = self.particles
        k = pa.kind == FLUID
        return {"pos": pa.pos[k].copy(), "vel": pa.vel[k].copy(), "rho": pa.rho[k].copy(),
                "p": pa.p[k].copy(), "m": pa.m[k].copy(), "ids": pa.ids[k].copy()}
