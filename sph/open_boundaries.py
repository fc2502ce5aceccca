"""Open boundaries: an emitter that injects fluid through a plane and an absorber
that removes it past a plane, both counting the mass and momentum that cross.

Emitter: a rectangular face (a segment in 2D) centred on ``center`` with
normal ``normal`` (the inflow direction).  Behind the face sit ``layers``
rows of BUFFER particles that move at the prescribed velocity ``speed *
normal``; they take part in the SPH sums like wall particles (pressure
extrapolated from the fluid, ``sph.walls``), so the fluid in front of the face
has a full kernel support and is pushed like by a piston.  A buffer particle
that crosses the face becomes fluid and a new one is placed a buffer depth
behind it.  The face is sampled at ``dx``; the discharge is therefore
quantised to ``n_face * dx^(dim-1) * speed`` and ``discharge`` reports the
value actually injected.  The paper's inrush source (40,000 particles/s at
1 m/s) is ``Emitter.from_particle_rate(40000, speed=1.0, ...)``.

Absorber: fluid particles with ``(x - point) . normal > 0`` are removed at the
end of a step; the removed mass and momentum are summed per ``interval``.

Both act on ``sim.state`` through the backend (``select_in_slab``, ``take``,
``convert``, ``remove``, ``state.append``), so that on the CUDA backend the
particles stay on the device: only the few that cross come to the host.
"""
from __future__ import annotations

import math

import numpy as np

from sph.particles import BUFFER, FLUID
from sph.schemes import CONTINUITY


def _frame(normal):
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    up = np.array([0.0, 0.0, 1.0])
    if abs(n @ up) > 0.9:
        up = np.array([1.0, 0.0, 0.0])
    e1 = np.cross(up, n)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return n, e1, e2


class Emitter:
    def __init__(self, center, normal, speed, width, height=None, layers=None):
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"emitter speed must be positive, got {speed}")
        if not (math.isfinite(width) and width > 0) or (height is not None and not height > 0):
            raise ValueError("emitter face must have a positive size")
        self.center = np.asarray(center, float)
        self.n, self.e1, self.e2 = _frame(normal)
        self.speed, self.width, self.height, self.layers = float(speed), float(width), height, layers
        self.mass_emitted = 0.0
        self.n_emitted = 0
        self.sim = None

    @classmethod
    def from_discharge(cls, center, normal, discharge, speed, aspect=1.0, dim=3, **kw):
        """Face sized so that face area x speed = discharge (m^3/s; m^2/s in 2D)."""
        area = discharge / speed
        if dim == 2:
            return cls(center, normal, speed, width=area, **kw)
        w = math.sqrt(area * aspect)
        return cls(center, normal, speed, width=w, height=area / w, **kw)

    @classmethod
    def from_particle_rate(cls, rate, speed, dx, center, normal, dim=3, **kw):
        """The paper's form: particles per second at a start speed."""
        return cls.from_discharge(center, normal, rate * dx ** dim, speed, dim=dim, **kw)

    def attach(self, sim):
        self.sim = sim
        dx = sim.dx
        if sim.dim == 2:
            if abs(self.n[1]) > 1e-12:
                raise ValueError("a 2D emitter normal must lie in the x-z plane")
            self.e1 = np.array([-self.n[2], 0.0, self.n[0]])
            na, nb = max(1, int(round(self.width / dx))), 1
        else:
            na = max(1, int(round(self.width / dx)))
            nb = max(1, int(round((self.height or self.width) / dx)))
        a = (np.arange(na) - 0.5 * (na - 1)) * dx
        b = (np.arange(nb) - 0.5 * (nb - 1)) * dx if sim.dim == 3 else np.zeros(1)
        A, B = np.meshgrid(a, b, indexing="ij")
        self.face = self.center + np.outer(A.ravel(), self.e1) + np.outer(B.ravel(), self.e2)
        self.n_face = len(self.face)
        self.layers = self.layers or int(math.ceil(sim.rc / dx))
        self.depth = self.layers * dx
        self.discharge = self.n_face * dx ** (sim.dim - 1) * self.speed
        if sim.scheme.density == CONTINUITY:
            self.mass = sim.rho0 * dx ** sim.dim
        else:
            from sph.geometry import lattice_sum
            self.mass = sim.rho0 / lattice_sum(sim.scheme.kernel_density, sim.rc, dx, sim.dim)
        pts = np.vstack([self.face - (k + 0.5) * dx * self.n for k in range(self.layers)])
        vel = np.tile(self.speed * self.n, (len(pts), 1))
        sim.particles.append(pts, vel, sim.rho0, self.mass, BUFFER)

    def set_speed(self, speed: float) -> None:
        """From now on the face injects at ``speed`` (m/s, >= 0; 0 closes it): the
        buffer particles already in place are set moving at the new speed too, so the
        discharge changes at once (a coupled patch's inflow follows the network's)."""
        if not (math.isfinite(speed) and speed >= 0.0):
            raise ValueError(f"emitter speed must be finite and >= 0, got {speed}")
        self.speed = float(speed)
        if self.sim is None:
            return
        sim = self.sim
        st, be = sim.state, sim.backend
        mine = be.select_in_slab(st.pos, st.kind, BUFFER, self.center, self.n, -self.depth - 0.5 * sim.dx, 0.0,
                                 self.e1, 0.5 * self.width + 1e-9 * sim.dx)
        if len(mine):
            be.convert(st, mine, BUFFER, self.speed * self.n)
            sim._stale = be.RESIDENT
        self.discharge = self.n_face * sim.dx ** (sim.dim - 1) * self.speed

    @property
    def face_area(self) -> float:
        """Area (m^2; m in 2D) of the face as sampled: discharge = face_area * speed."""
        return self.n_face * self.sim.dx ** (self.sim.dim - 1)

    def apply(self, sim, dt) -> bool:
        st, be = sim.state, sim.backend
        # buffer particles of this face that crossed the plane: 0 <= s < depth, |t| <= width/2
        crossed = be.select_in_slab(st.pos, st.kind, BUFFER, self.center, self.n, 0.0, self.depth,
                                    self.e1, 0.5 * self.width + 1e-9 * sim.dx)
        if len(crossed) == 0:
            return False
        be.convert(st, crossed, FLUID, self.speed * self.n)
        self.mass_emitted += float(be.take(st.m, crossed).sum())
        self.n_emitted += len(crossed)
        new = be.take(st.pos, crossed) - self.depth * self.n
        st.append(new, np.tile(self.speed * self.n, (len(new), 1)), sim.rho0, self.mass, BUFFER)
        return True


class Absorber:
    def __init__(self, point, normal, interval=0.1, name="outlet"):
        self.point = np.asarray(point, float)
        n = np.asarray(normal, float)
        self.n = n / np.linalg.norm(n)
        self.interval = float(interval)
        if not self.interval > 0:
            raise ValueError("absorber interval must be positive")
        self.name = name
        self.records = []     # (t_start, t_end, mass_kg, momentum x, y, z)
        self._t0 = 0.0
        self._m = 0.0
        self._p = np.zeros(3)
        self.mass_total = 0.0
        self.momentum_total = np.zeros(3)   # kg m/s that crossed since the start

    def apply(self, sim, dt) -> bool:
        st, be = sim.state, sim.backend
        out = be.select_in_slab(st.pos, st.kind, FLUID, self.point, self.n, 0.0, math.inf, self.n, math.inf,
                                strict=True)
        changed = len(out) > 0
        if changed:
            self._take_out(sim, out)
        self._close_interval(sim)
        return changed

    def _take_out(self, sim, idx):
        """Remove particles ``idx``, counting their mass and momentum as crossed."""
        st, be = sim.state, sim.backend
        m = be.take(st.m, idx)
        self._m += float(m.sum())
        p = (m[:, None] * be.take(st.vel, idx)).sum(axis=0)
        self._p += p
        self.mass_total += float(m.sum())
        self.momentum_total += p
        be.remove(st, idx)

    def _close_interval(self, sim):
        if sim.t >= self._t0 + self.interval - 1e-12:
            self.records.append((self._t0, sim.t, self._m, *self._p))
            self._t0 = sim.t
            self._m = 0.0
            self._p = np.zeros(3)


class LevelOutlet(Absorber):
    """An absorber that holds a downstream water level: the outlet of a coupled patch,
    where the network's water at the stub end sets the condition (backwater).

    Past the plane lies a zone ``zone`` metres long (the roadway goes on there).  Fluid
    in the zone below ``level`` (m above the floor at the plane, along ``up``) stands for
    the downstream water: it moves at ``out_speed`` (m/s along the normal, the network's
    velocity there) and is removed when it leaves the zone's far end.  Fluid past the
    plane above ``level`` spills out at once.  With ``level = 0`` this is a free outfall,
    the plain ``Absorber``; with the downstream water deep and slow, the zone fills to
    that level and its hydrostatic pressure holds the patch's water back.  Everything
    removed is counted as crossing, whichever way it left."""

    def __init__(self, point, normal, up, zone, interval=0.1, name="outlet"):
        super().__init__(point, normal, interval, name)
        u = np.asarray(up, float)
        u = u - (u @ self.n) * self.n
        self.up = u / np.linalg.norm(u)
        if not (math.isfinite(zone) and zone > 0):
            raise ValueError("level outlet zone must have a positive length")
        self.zone = float(zone)
        self.level = 0.0
        self.out_speed = 0.0

    def set_downstream(self, level: float, speed: float) -> None:
        """Depth (m above the floor at the plane) and speed (m/s, leaving) of the water
        beyond the outlet, from now on."""
        if not (math.isfinite(level) and level >= 0.0 and math.isfinite(speed)):
            raise ValueError(f"downstream level must be >= 0 and speed finite, got {level}, {speed}")
        self.level = float(level)
        self.out_speed = max(float(speed), 0.0)

    def apply(self, sim, dt) -> bool:
        st, be = sim.state, sim.backend
        big = 1e6
        changed = False
        beyond = be.select_in_slab(st.pos, st.kind, FLUID, self.point, self.n, self.zone, math.inf, self.n,
                                   math.inf, strict=True)
        if len(beyond):
            self._take_out(sim, beyond)
            changed = True
        # above the downstream surface: |(x - p - (level + big) up) . up| <= big
        spill = be.select_in_slab(st.pos, st.kind, FLUID, self.point + (self.level + big) * self.up, self.n, 0.0,
                                  self.zone, self.up, big, strict=True)
        if len(spill):
            self._take_out(sim, spill)
            changed = True
        if self.level > 0.0:
            # never faster than the scene's design speed, which sets its sound speed: a
            # steep roadway's supercritical water beyond holds nothing back anyway
            speed = min(self.out_speed, sim.u_max)
            held = be.select_in_slab(st.pos, st.kind, FLUID, self.point + 0.5 * self.level * self.up, self.n, 0.0,
                                     self.zone, self.up, 0.5 * self.level, strict=True)
            if len(held):
                be.convert(st, held, FLUID, speed * self.n)
                sim._stale = be.RESIDENT
        self._close_interval(sim)
        return changed
