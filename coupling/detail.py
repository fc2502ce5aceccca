"""An SPH detail run of one roadway piece (``mines.pieces``): geometry to particles, the
run, probes, and the frames (water particles, free surface) that meshes and images are
made from.  No file is written here (``coupling.detail_cmd`` does the output).

Geometry.  Each stub is an ``sph.geometry.Roadway`` from the node along its roadway;
at a node where several roadways meet, each starts half its width behind the node so
that the union covers the crossing without a wall inside it.  Walls are sampled on the
lattice of each stub, aligned with it (``sph.geometry.sample_walls``), with the stub ends
left open.

Boundaries.  The water enters through an emitter (``sph.open_boundaries``) at the paper's
start speed of 1 m/s (faster when the face would fill more than half the roadway):
at the inflow stub's end, facing the node; at a dead-end inrush just in front of the
end wall; from the roof at a junction inrush.  Every open end has an absorber that
counts what leaves (behind the emitter, water that flows back over it).

Probes.  Near each stub end (at 80 % of its length), a slab across the roadway one
kernel support thick: the mean depth is the water volume in the slab over its plan
area, the discharge the slab's volume flux along the stub (positive away from the
node) -- the same particles for both; sampled every 0.02 s and averaged over each
output interval.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mines.errors import MineError
from mines.pieces import Piece, Stub

G = 9.81
RHO0 = 1000.0
#: the paper's inrush start velocity (m/s)
EMITTER_SPEED = 1.0
#: the inflow face may fill at most this fraction of the roadway's wall height
MAX_FACE_FILL = 0.5
#: the coarsest spacing a roadway allows: this many particles across its width and walls
CELLS_ACROSS = 10
#: the inflow face must be at least this many particles deep ...
FACE_MIN_CELLS = 2
#: ... for which the inflow may slow down to this speed (m/s)
MIN_SPEED = 0.25
#: walls reach this high above the highest floor point (and never above the roof): water
#: in a detail run stays lower (the frames check it), and walls the water never touches
#: only cost time -- the upper walls and the roof of a 4 m roadway are 2/3 of its wall
#: particles.  The roof is drawn in the images and written in the meshes, not simulated.
WALL_REACH_M = 1.5
#: probes sit at this fraction of each stub's length from the node
PROBE_AT = 0.8


@dataclass
class Layout:
    piece: Piece
    dx: float
    shapes: list                 # one sph.geometry.Roadway per stub (local coordinates)
    back: list                   # how far each shape starts behind the node (m)
    walls: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    emitter: object
    absorbers: list
    start_fluid: np.ndarray
    u_max: float
    face_height: float
    emitter_speed: float
    wall_top: float              # walls are sampled up to this height (m, local z)
    beyond: list                 # how far each shape runs past its stub end (the emitter's housing)

    @property
    def drawn_ends(self) -> list:
        """Each stub's end point: where the roadway goes on into the mine."""
        return [sh.start + (sh.length - e) * sh.t for sh, e in zip(self.shapes, self.beyond)]

    @property
    def open_ends(self) -> list:
        """(point, outward axis) of the ends where water enters or leaves."""
        return [(p, sh.t) for s, sh, p in zip(self.piece.stubs, self.shapes, self.drawn_ends)
                if s.role == "outflow" or self.piece.inflow_at == "stub"]

    @property
    def region(self):
        from sph import geometry as geo
        return geo.Union(*self.shapes) if len(self.shapes) > 1 else self.shapes[0]


# the largest wall lattice a detail run builds: its sampling peaked at 3.7 GB for 17 million
# points, and a run of that many particles would take days on a few cores
# (docs/benchmarks.md: ~1e6 particle-steps/s)
MAX_LATTICE_POINTS = 20_000_000


def _check_resolution(piece: Piece, dx: float) -> None:
    if not (isinstance(dx, (int, float)) and math.isfinite(dx) and dx > 0):
        raise MineError(f"--dx {dx!r}: the particle spacing must be a positive number of metres (e.g. --dx 0.1)")
    for s in piece.stubs:
        size = min(s.width, s.wall_height if not s.arched else s.clear_height)
        if dx > size / CELLS_ACROSS:
            raise MineError(f"--dx {dx:g}: too coarse for roadway {s.roadway} ({s.section}); a roadway needs "
                            f"{CELLS_ACROSS} particles across: use --dx {_round_down(size / CELLS_ACROSS)} or less")


def inflow_face_width(piece: Piece, dx: float) -> float:
    """Width (m) of the emitter's face: its roadway's width less a spacing on each side
    (the inflow stub's; the first stub's at a dead end; the narrowest roadway's for a
    jet from the roof)."""
    if piece.inflow_at == "roof":
        return min(s.width for s in piece.stubs) - 2 * dx
    stub = piece.inflow_stub if piece.inflow_stub is not None else piece.stubs[0]
    return stub.width - 2 * dx


def smallest_inflow(piece: Piece, dx: float) -> float:
    """The smallest inflow (m^3/s) a run of ``piece`` resolves at ``dx``: a face
    ``FACE_MIN_CELLS`` rows deep at ``MIN_SPEED`` (a square of that side for a jet from
    the roof); ``layout`` refuses less."""
    if piece.inflow_at == "roof":
        return (FACE_MIN_CELLS * dx) ** 2 * MIN_SPEED
    return inflow_face_width(piece, dx) * FACE_MIN_CELLS * dx * MIN_SPEED


def _round_down(x: float) -> str:
    e = 10 ** math.floor(math.log10(x) - 1)
    return f"{math.floor(x / e + 1e-9) * e:.3g}"


def _stub_shape(stub: Stub, back: float, beyond: float = 0.0):
    """The stub's Roadway, from ``back`` metres (in plan) behind the node to ``beyond``
    metres past the stub end."""
    from sph import geometry as geo

    # ``back`` metres (in plan) behind the node, on the stub's own floor slope
    start = np.array(stub.start) - back * np.array([stub.direction[0], stub.direction[1], stub.slope])
    end = np.array(stub.end) + beyond * np.array([stub.direction[0], stub.direction[1], stub.slope])
    return geo.Roadway(start, end, stub.width, stub.wall_height, arched=stub.arched)


def _stub_shapes_and_box(piece: Piece, dx: float, nl: int):
    """The stubs' shapes, how far each starts behind the node and runs past its end, and
    the box (lo, hi) the walls are sampled in at spacing ``dx`` with ``nl`` wall layers."""
    several = len(piece.stubs) > 1
    backs = [0.5 * s.width if several else 0.0 for s in piece.stubs]
    # every stub runs on past its end: the inflow stub under and around the emitter's
    # buffer particles (closed there), an outflow stub's floor and walls past its
    # absorber (open there): water leaves at the stub end with a floor still under it.
    # Without that lip, water at the very end crept down the floor's end face and
    # under the floor (measured: a demo junction lost particles below it after 8 s).
    beyond = [(nl + 2) * dx] * len(piece.stubs)
    shapes = [_stub_shape(s, b, e) for s, b, e in zip(piece.stubs, backs, beyond)]
    corners = []
    for sh, s in zip(shapes, piece.stubs):
        for p in (sh.start, sh.end):
            for a in (-0.5 * s.width, 0.5 * s.width):
                corners.append(p + a * sh.u)
                corners.append(p + a * sh.u + sh.top * sh.n)
    corners = np.array(corners)
    room = _box_room(nl, dx)
    return shapes, backs, beyond, corners.min(axis=0) - room, corners.max(axis=0) + room


def _box_room(nl: int, dx: float) -> float:
    """How far (m) the sampling box reaches past the stubs: the wall layers and 3 more."""
    return (nl + 3) * dx


def _check_lattice(piece: Piece, dx: float, scheme, lo, hi) -> None:
    """Refuse a spacing whose wall lattice (the whole box, ``sph.geometry.sample_walls``)
    would pass MAX_LATTICE_POINTS, before it is allocated, naming the finest that fits."""
    from floodnet.network import round_up
    from sph import geometry as geo

    def points(d, box):
        return float(np.prod(np.maximum(np.asarray(box[1]) - np.asarray(box[0]), d) / d))

    n = points(dx, (lo, hi))
    if n <= MAX_LATTICE_POINTS:
        return
    fine = dx * (n / MAX_LATTICE_POINTS) ** (1.0 / 3.0)
    for _ in range(200):   # the box grows with the spacing (its wall layers): step up until it fits
        if points(fine, _stub_shapes_and_box(piece, fine, geo.n_layers(scheme, fine))[3:]) <= MAX_LATTICE_POINTS:
            break
        fine *= 1.02
    raise MineError(f"--dx {dx:g}: too fine for this piece: its walls would be sampled on a lattice of about "
                    f"{n:,.0f} points, more than the {MAX_LATTICE_POINTS:,} a run takes (memory, and days of "
                    f"stepping); use --dx {round_up(fine)} or more")


def layout(piece: Piece, dx: float, scheme, outlets: str = "free") -> Layout:
    """Shapes, walls, emitter and absorbers of ``piece`` at spacing ``dx`` (raises
    MineError when ``dx`` is too coarse for a roadway or for the inflow).  ``outlets``:
    ``"free"`` (free outfalls, a stand-alone detail run) or ``"level"`` (outlets that
    hold a downstream level, ``sph.open_boundaries.LevelOutlet``: a coupled patch)."""
    from sph import geometry as geo
    from sph.open_boundaries import Absorber, Emitter, LevelOutlet

    _check_resolution(piece, dx)
    nl = geo.n_layers(scheme, dx)
    shapes, backs, beyond, lo, hi = _stub_shapes_and_box(piece, dx, nl)
    _check_lattice(piece, dx, scheme, lo, hi)
    region = geo.Union(*shapes) if len(shapes) > 1 else shapes[0]

    # the inflow face spans the roadway: 1 m/s, faster when the face would fill more than
    # half the walls, slower (down to MIN_SPEED) when it would be under FACE_MIN_CELLS rows
    q = piece.inflow_m3s
    inflow = piece.inflow_stub
    face_w = inflow_face_width(piece, dx)
    if piece.inflow_at == "roof":
        room = min(face_w, MAX_FACE_FILL * min(s.wall_height for s in piece.stubs))
    else:
        stub = inflow if inflow is not None else piece.stubs[0]
        room = MAX_FACE_FILL * stub.wall_height
    speed = min(max(EMITTER_SPEED, q / (face_w * room)), max(MIN_SPEED, q / (face_w * FACE_MIN_CELLS * dx)))
    face_h = q / (speed * face_w)
    if face_h < FACE_MIN_CELLS * dx * (1 - 1e-9):
        raise MineError(f"--dx {dx:g}: the inflow of {q:g} m3/s enters {face_h:.3g} m deep at {speed:g} m/s, "
                        f"fewer than {FACE_MIN_CELLS} particles; use --dx {_round_down(face_h / FACE_MIN_CELLS)} "
                        f"or less (or a larger --rate)")
    if piece.inflow_at == "roof":   # a square jet from the roof of the same area
        face_h = math.sqrt(face_h * face_w)
        face_w = face_h
    # the emitter places whole particles across its face; the speed is trimmed so that
    # the discharge of that face is the inflow asked for (not the rounded face's)
    cols, rows = max(1, round(face_w / dx)), max(1, round(face_h / dx))
    face_w, face_h = cols * dx, rows * dx
    speed = q / (face_w * face_h)

    clips, absorbers = [], []
    for k, (s, sh) in enumerate(zip(piece.stubs, shapes)):
        if s.role == "outflow":
            clips.append((sh.end, sh.t))
            if outlets == "level":
                # the zone stops a spacing short of the floor's end
                absorbers.append(LevelOutlet(sh.end - beyond[k] * sh.t, sh.t, sh.n, (beyond[k] - dx), interval=0.1,
                                             name=s.roadway))
            else:
                absorbers.append(Absorber(sh.end - beyond[k] * sh.t, sh.t, interval=0.1, name=s.roadway))
    # the face rows sit on the particle lattice, the lowest half a spacing above the
    # floor, and the start water a spacing in front
    lift = 0.5 * face_h
    if piece.inflow_at == "stub":
        k = piece.stubs.index(inflow)
        sh = shapes[k]
        face = sh.start + (sh.length - beyond[k]) * sh.t
        emitter = Emitter(face + lift * sh.n, -sh.t, speed, width=face_w, height=face_h)
        # water that backs up over the face into the buffer is taken out there, counted
        absorbers.append(Absorber(face + 0.5 * dx * sh.t, sh.t, interval=0.1, name=f"{inflow.roadway} (back)"))
        fluid, _ = geo.roadway_aligned(sh, dx, nl, fill_height=face_h)
        s_of = (fluid - face) @ sh.t
        start_fluid = fluid[(s_of > -3 * dx) & (s_of < -0.5 * dx + 1e-9)]
    elif piece.inflow_at == "dead end":
        sh = shapes[0]
        face = sh.start + nl * dx * sh.t
        emitter = Emitter(face + lift * sh.n, sh.t, speed, width=face_w, height=face_h)
        # water that backs up over the face into the buffer, against the end wall, is
        # taken out there, counted (left in, the buffer refills into it and blows up:
        # measured on the horizontal scene after 13 s)
        absorbers.append(Absorber(face - 0.5 * dx * sh.t, -sh.t, interval=0.1, name=f"{piece.stubs[0].roadway} (back)"))
        fluid, _ = geo.roadway_aligned(sh, dx, nl, fill_height=face_h)
        s_of = (fluid - sh.start) @ sh.t
        start_fluid = fluid[(s_of > (nl + 0.4) * dx) & (s_of < (nl + 2.6) * dx)]
    else:  # roof
        z_face = 0.8 * min(s.floor_offset + s.wall_height for s in piece.stubs)
        emitter = Emitter((0.0, 0.0, z_face), (0.0, 0.0, -1.0), speed, width=face_h, height=face_h)
        absorbers.append(Absorber((0.0, 0.0, z_face + 0.5 * dx), (0.0, 0.0, 1.0), interval=0.1, name="roof (back)"))
        start_fluid = geo.fluid_block((-0.5 * face_h, -0.5 * face_h, z_face - 2 * dx),
                                      (0.5 * face_h, 0.5 * face_h, z_face), dx, 3)
    z_floor_top = max(max(sh.start[2], sh.end[2]) for sh in shapes)
    reach = WALL_REACH_M if piece.inflow_at != "roof" else emitter.center[2] + (nl + 2) * dx - z_floor_top
    wall_top = z_floor_top + max(reach, FACE_MIN_CELLS * face_h)
    walls = geo.sample_walls(region, lo, hi, dx, nl, 3, clips=clips + [((0.0, 0.0, wall_top), (0.0, 0.0, 1.0))])
    # the fastest water: free fall from the top of the inflow face to the lowest floor
    top = emitter.center[2] + 0.5 * face_h
    floor = min(min(sh.start[2], sh.end[2]) for sh in shapes)
    u_max = max(speed, math.sqrt(2 * G * max(top - floor, face_h)))
    hi[2] = min(hi[2], wall_top + _box_room(nl, dx))
    return Layout(piece, dx, shapes, backs, walls, lo, hi, emitter, absorbers, start_fluid, u_max, face_h, speed,
                  wall_top, beyond)


def build_simulation(lay: Layout, scheme, backend: str = "cpu"):
    from sph import geometry as geo
    from sph.simulation import Domain, Simulation

    c0 = scheme.c0_factor * lay.u_max
    parts = geo.build_particles(lay.start_fluid, lay.walls, scheme, lay.dx, 3, RHO0, c0, G,
                                fluid_vel=tuple(lay.emitter.speed * lay.emitter.n),
                                allow_empty=len(lay.start_fluid) == 0, wall_shape=lay.region)
    pad = 2 * lay.dx
    # rock walls: the roadways' Manning n sets the shear they exert (sph.walls), not the
    # scheme's artificial viscosity, which at dx 0.25 m acted as n = 0.05-0.08 on a slope
    return Simulation(parts, scheme, Domain(lay.lo - pad, lay.hi + pad), 3, lay.dx, u_max=lay.u_max,
                      rho0=RHO0, gravity=(0.0, 0.0, -G), emitters=[lay.emitter], absorbers=lay.absorbers,
                      backend=backend, wall_manning_n=lay.piece.wall_manning_n)


# ----------------------------------------------------------------------- probes
def floor_heights(shapes, points):
    """Height (m) of each point above the floor of the roadway it lies deepest in
    (the one whose signed distance is lowest), and that roadway's index."""
    points = np.asarray(points, float).reshape(-1, 3)
    d = np.stack([sh(points) for sh in shapes], axis=1)
    k = np.argmin(d, axis=1)
    b = np.stack([sh.local(points)[2] for sh in shapes], axis=1)
    return b[np.arange(len(points)), k], k


def node_water(piece, fluid) -> tuple[float, float]:
    """(mean depth m, plan speed m/s) of the water over a disc at the node as wide as its
    narrowest roadway; ``fluid``: ``Simulation.fluid()``."""
    r = 0.5 * min(s.width for s in piece.stubs)
    pos = fluid["pos"]
    near = np.hypot(pos[:, 0], pos[:, 1]) < r if len(pos) else np.zeros(0, bool)
    if not near.any():
        return 0.0, 0.0
    depth = float((fluid["m"][near] / fluid["rho"][near]).sum() / (math.pi * r * r))
    return depth, float(np.linalg.norm(fluid["vel"][near, :2].mean(axis=0)))


@dataclass
class ProbeSection:
    stub: str
    shape: object
    s: float                     # along the shape's axis (m from its start)
    width: float
    thickness: float

    def measure(self, pos, vel, vol):
        s, a, b = self.shape.local(pos)
        inside = (np.abs(s - self.s) < 0.5 * self.thickness) & (np.abs(a) < 0.5 * self.width)
        v = vol[inside]
        depth = float(v.sum() / (self.thickness * self.width))
        discharge = float((v * (vel[inside] @ self.shape.t)).sum() / self.thickness)
        return depth, discharge


def probe_sections(lay: Layout, thickness: float) -> list[ProbeSection]:
    return [ProbeSection(s.roadway, sh, back + PROBE_AT * s.length * math.hypot(1.0, s.slope), s.width, thickness)
            for s, sh, back in zip(lay.piece.stubs, lay.shapes, lay.back)]


# ----------------------------------------------------------------------- frames
@dataclass
class Frame:
    t: float
    pos: np.ndarray              # fluid positions (m, local)
    vel: np.ndarray
    vol: np.ndarray              # fluid volumes m / rho (m^3)
    surface: np.ndarray          # free-surface mask over the fluid (sph.surface)


#: probes are sampled this often (s) and averaged over each output interval: a slab at
#: dx = 0.2 m holds tens of particles and an emitter releases its water a layer at a time,
#: so one snapshot scatters by tens of per cent on a thin stream (measured: 0.21-0.63 m3/s
#: for a steady 0.5 m3/s in the dip scene)
PROBE_SAMPLE_S = 0.02


@dataclass
class ProbeMeans:
    """Observer: the probes' depth and discharge every PROBE_SAMPLE_S, time-weighted
    means collected until ``take`` is called."""
    probes: list
    interval: float = PROBE_SAMPLE_S
    _sum: np.ndarray = None
    _weight: float = 0.0
    _last: float = None

    def __call__(self, sim):
        from sph.particles import FLUID

        pa = sim.particles
        fl = pa.kind == FLUID
        pos, vel, vol = pa.pos[fl], pa.vel[fl], (pa.m / pa.rho)[fl]
        vals = np.array([v for p in self.probes for v in p.measure(pos, vel, vol)])
        w = 0.0 if self._last is None else sim.t - self._last
        self._last = sim.t
        self._sum = vals * w if self._sum is None else self._sum + vals * w
        self._weight += w

    @property
    def sampled(self) -> bool:
        """Whether time has passed over samples since the last ``take``."""
        return self._weight > 0

    def take(self):
        """The means since the last take (zeros before any time has passed)."""
        out = self._sum / self._weight if self._weight > 0 else np.zeros(2 * len(self.probes))
        self._sum, self._weight = None, 0.0
        return out.tolist()


@dataclass
class Recorder:
    """Observer: a Frame every ``interval`` seconds, with the probes' means over the
    interval that ends there (``means`` must be called before it, every sample)."""
    interval: float
    means: ProbeMeans
    frames: list = field(default_factory=list)
    rows: list = field(default_factory=list)

    @property
    def probes(self):
        return self.means.probes

    def __call__(self, sim):
        from sph.particles import FLUID
        from sph.surface import simulation_surface

        pa = sim.particles
        fl = pa.kind == FLUID
        mask, _ = simulation_surface(sim)
        pos, vel, vol = pa.pos[fl].copy(), pa.vel[fl].copy(), (pa.m / pa.rho)[fl]
        self.frames.append(Frame(sim.t, pos, vel, vol, mask[fl]))
        self.rows.append([sim.t] + self.means.take())

    def header(self):
        h = ["t_s"]
        for p in self.probes:
            h += [f"depth_{p.stub}_m", f"discharge_{p.stub}_m3_s"]
        return h


@dataclass
class DetailRun:
    layout: Layout
    sim: object
    recorder: Recorder

    initial_m3: float

    def balance(self) -> dict:
        """Water volumes (m^3 at rho0): at the start, in through the emitter, out per
        absorber, in the piece at the end, and what is left over (rounding only)."""
        em = self.layout.emitter
        out = {a.name: a.mass_total / RHO0 for a in self.layout.absorbers}
        present = self.sim.energies()["mass_kg"] / RHO0
        inflow = em.mass_emitted / RHO0
        return {"initial_m3": self.initial_m3, "emitted_m3": inflow, "absorbed_m3": out, "in_piece_m3": present,
                "imbalance_m3": self.initial_m3 + inflow - sum(out.values()) - present}


def run(piece: Piece, dx: float, duration: float, scheme_name: str = "stable", backend: str = "cpu",
        frames: int = 10, progress=None) -> DetailRun:
    """Build and run the piece for ``duration`` s, recording ``frames`` + 1 frames."""
    from sph import schemes

    scheme = schemes.get(scheme_name)
    lay = layout(piece, dx, scheme)
    try:
        sim = build_simulation(lay, scheme, backend)
    except ValueError as e:      # a backend that is not available here, a bad parameter
        raise MineError(f"--backend {backend}: {e}" if "backend" in str(e) else str(e)) from None
    means = ProbeMeans(probe_sections(lay, scheme.rc_over_dx * dx))
    rec = Recorder(duration / frames, means)
    initial = sim.energies()["mass_kg"] / RHO0
    # the means sample before the recorder reads them (observers run in this order)
    sim.run(duration, observers=[means, rec] + ([progress] if progress is not None else []))
    return DetailRun(lay, sim, rec, initial)


# ----------------------------------------------------------------------- meshes
def roadway_surface(lay: Layout, h: float):
    """The roadway's wall, floor and roof as a triangle mesh (the zero level of the
    pieces' signed distance, sampled at ``h``), with the caps of the open ends cut out.
    Returns a ``sph.reconstruct.SurfaceMesh`` whose normals point into the roadway."""
    from sph.reconstruct import SurfaceMesh, march

    lo = lay.lo - 2 * h
    n = np.ceil((lay.hi + 2 * h - lo) / h).astype(int) + 1
    n[2] = int(np.ceil((max(sh.start[2] + sh.top for sh in lay.shapes) + 2 * h - lo[2]) / h)) + 1
    axes = [lo[k] + np.arange(n[k]) * h for k in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = -lay.region(pts).reshape(tuple(n))      # high inside: normals towards the rock ...
    v, f = march(inside, lo, h, level=0.0)
    f = f[:, ::-1]                                    # ... turned to face the water and the viewer
    c = v[f].mean(axis=1)
    keep = np.ones(len(f), dtype=bool)
    for p, t in lay.open_ends:
        keep &= (c - p) @ t < -0.25 * h       # the caps (and the emitter's housing) lie beyond
    return SurfaceMesh(v, f[keep].copy())
