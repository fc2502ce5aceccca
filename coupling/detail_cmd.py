"""``mineflood detail MINE --at NODE``: an SPH run of the roadway piece around one node,
with water-surface meshes, images and probes.

1. checks that need no run: the output folder, the duration, the mine, the node, the
   resolution against every roadway of the piece and against the inflow (exit 2);
2. the run (``coupling.detail``), a progress bar on a terminal;
3. the output, written into a hidden sibling folder and renamed into place when
   complete (an earlier detail folder of that name is replaced; any other folder is
   refused)::

       DIR/run.json                the piece, the settings, counts, wall time, water balance
       DIR/probes.csv              depth and discharge near each stub end, per output time
       DIR/particles/water_NNN.vtu fluid particles (velocity, height above floor, free surface)
       DIR/particles/walls.vtu     the wall particles
       DIR/meshes/water_NNN.{ply,obj,vtu}   the water surface (depth_m on the vertices)
       DIR/meshes/roadway.{ply,obj,vtu}     the roadway's walls, floor and roof
       DIR/images/frame_NNN.png, DIR/images/detail.gif, DIR/images/final.png

Coordinates are metres from the node's floor point (x east, y north, z up); run.json
gives the node's position in the mine.  See docs/detail.md.
"""
from __future__ import annotations

import csv
import json
import math
import shutil
import sys
import time
from pathlib import Path

import click
import numpy as np

from .cli_errors import BadInput
from .units import ACCEPTED, parse_duration

DEFAULT_DURATION = "20s"
#: default particle spacing (m): 20 particles across a 4 m roadway, and a 20 s run of a
#: demo-mine junction in about 4 min on one core of this machine (docs/detail.md)
DEFAULT_DX = 0.2
DEFAULT_FRAMES = 10
#: plan depth cells are this many spacings wide: a column of 2 x 2 particles averages
#: out the gaps of a one-particle grid
PLAN_CELLS = 2
MARKER = "mineflood detail"


def check_output_dir(path: str) -> Path:
    """The output folder: its parent must be writable; an existing folder must be an
    earlier detail output (it is replaced) or empty."""
    from .writers import OutputPathError
    from .writers._common import check_output_path

    try:
        p = check_output_path(path, kind="dir")
    except OutputPathError as e:
        raise BadInput(f"-o {e}") from None
    if p.is_dir() and any(p.iterdir()):
        try:
            earlier = json.loads((p / "run.json").read_text()).get("written_by") == MARKER
        except (OSError, ValueError):
            earlier = False
        if not earlier:
            raise BadInput(f"-o {p}: the folder exists and is not an earlier 'mineflood detail' output "
                           f"(it would be replaced); give a new folder name")
    return p


class Progress:
    """A tqdm bar of simulated seconds on stderr (only on a terminal)."""

    interval = 0.05

    def __init__(self, duration: float, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=round(duration, 2), file=sys.stderr, leave=False, unit="s sim",
                            bar_format="{l_bar}{bar}| {n:.1f}/{total:.0f} s simulated [{elapsed}<{remaining}{postfix}]")

    def __call__(self, sim):
        if self.bar is not None:
            self.bar.n = round(sim.t, 2)
            self.bar.set_postfix_str(f"{sim.particles.n_fluid} water particles", refresh=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


@click.command("detail")
@click.argument("mine", metavar="MINE")
@click.option("--at", "node", required=True, metavar="NODE",
              help="The node the piece is built around: a junction, dip, slope or the inrush point.")
@click.option("--duration", default=DEFAULT_DURATION, show_default=True, metavar="TIME",
              help=f"Simulated time: {ACCEPTED}.")
@click.option("--dx", type=float, default=DEFAULT_DX, show_default=True,
              help="Particle spacing in m (at least 10 particles across each roadway).")
@click.option("--scheme", type=click.Choice(["stable", "paper"]), default="stable", show_default=True,
              help="SPH scheme (docs/sph.md): the stabilised one, or the seed paper's.")
@click.option("--backend", type=click.Choice(["cpu", "cuda"]), default="cpu", show_default=True,
              help="SPH backend.")
@click.option("--rate", type=float, default=None, metavar="Q",
              help="Inflow in m3/s (default: the mine's inrush rate at its start).")
@click.option("--frames", type=click.IntRange(1, 200), default=DEFAULT_FRAMES, show_default=True,
              help="Output times after the start (particles, meshes and an image at each).")
@click.option("-o", "--output", required=True, metavar="DIR", help="Output folder.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar (there is none when stderr is not a terminal).")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
def detail(mine, node, duration, dx, scheme, backend, rate, frames, output, quiet, as_json):
    """An SPH detail run of the roadway piece around NODE of MINE, with meshes, images and probes."""
    out = check_output_dir(output)
    try:
        seconds = parse_duration(duration)
    except ValueError as e:
        raise BadInput(f"--duration {duration}: {e}") from None
    if not seconds > 0:
        raise BadInput(f"--duration {duration}: must be longer than zero; give {ACCEPTED}")
    from mines.validate import FLOW_LIMIT_M3S
    if rate is not None and rate > FLOW_LIMIT_M3S:
        # the same bound as the forecast's: 1e9 m3/s ran silently for minutes
        raise BadInput(f"--rate {rate:g}: an inflow beyond {FLOW_LIMIT_M3S:g} m3/s is a unit slip; give the rate in "
                       f"m3/s (1 m3/h = 1/3600 m3/s)")
    from mines.pieces import build_piece
    from .detail import run
    from .forecast_cmd import _load_mine

    m, _warnings = _load_mine(mine)
    piece = build_piece(m, node, rate=rate)
    progress = Progress(seconds, enabled=not quiet and sys.stderr.isatty())
    t0 = time.perf_counter()
    try:
        result = run(piece, dx, seconds, scheme, backend, frames=frames, progress=progress)
    finally:
        progress.close()
    run_s = time.perf_counter() - t0
    summary = write_outputs(result, out, mine_spec=mine, settings={
        "duration_s": seconds, "dx_m": dx, "scheme": scheme, "backend": backend, "frames": frames,
        "rate_m3_s": rate}, run_s=run_s)
    summary["wall_s"] = time.perf_counter() - t0
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(format_summary(summary))


# ----------------------------------------------------------------------- output
def write_outputs(result, out: Path, *, mine_spec: str, settings: dict, run_s: float) -> dict:
    from .writers._common import fsync_dir, jsonable, temp_sibling
    from .writers.csv_writer import _replace_dir

    tmp = temp_sibling(out)
    tmp.mkdir()
    try:
        summary = _write_all(result, tmp, mine_spec=mine_spec, settings=settings, run_s=run_s)
        summary["output"] = str(out)
        (tmp / "run.json").write_text(json.dumps(jsonable(summary), indent=2))
        _replace_dir(tmp, out)
        fsync_dir(out.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return summary


def _write_all(result, d: Path, *, mine_spec, settings, run_s) -> dict:
    from sph.io import write_vtu

    from . import render
    from .detail import floor_heights, roadway_surface
    from .writers.meshes import write_mesh

    lay, sim, rec = result.layout, result.sim, result.recorder
    piece, dx = lay.piece, lay.dx
    for sub in ("particles", "meshes", "images"):
        (d / sub).mkdir()
    with open(d / "probes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(rec.header())
        for row in rec.rows:
            w.writerow([f"{row[0]:.4f}"] + [f"{v:.5g}" for v in row[1:]])
    write_vtu(d / "particles" / "walls.vtu", lay.walls, {"kind": np.ones(len(lay.walls), dtype=np.int32)})
    room = roadway_surface(lay, dx)
    write_mesh(d / "meshes" / "roadway", room.vertices, room.faces)
    room_height, _ = floor_heights(lay.shapes, room.vertices[room.faces].mean(axis=1))

    meshes, heights, pngs, vmax = draw_frames(lay, rec.frames, rec.rows, d, room=room, room_height=room_height,
                                              particles=True)
    shutil.copyfile(pngs[-1], d / "images" / "final.png")
    render.write_animation(d / "images" / "detail.gif", pngs)

    bal = result.balance()
    return {"written_by": MARKER, "mine": mine_spec, "piece": piece.describe(), "settings": settings,
            "emitter": {"discharge_m3_s": float(lay.emitter.discharge), "speed_m_s": lay.emitter_speed,
                        "face_height_m": lay.face_height},
            "walls_up_to_m": lay.wall_top, "wall_particles": int(len(lay.walls)),
            "water_particles_end": int(sim.particles.n_fluid), "steps": int(sim.steps),
            "run_s": run_s, "stepping_s": sim.wall_s, "u_max_m_s": lay.u_max,
            "balance": bal, "depth_scale_max_m": vmax,
            "max_height_above_floor_m": float(max((h.max() for h in heights if len(h)), default=0.0)),
            # water that got under a floor would be a leak in the walls: counted, not hidden
            "water_below_floor_end": int((heights[-1] < -dx).sum()) if len(heights[-1]) else 0,
            "probes": dict(zip(rec.header(), rec.rows[-1])),
            "meshes": [m.stats if m is not None else None for m, _ in meshes]}


def draw_frames(lay, frames, rows, d: Path, *, room=None, room_height=None, particles=False, title=None):
    """Meshes and images of ``frames`` (``coupling.detail.Frame``) of a piece laid out as
    ``lay``, written under ``d`` (``meshes/``, ``images/``, with ``particles`` also
    ``particles/``); ``rows``: the probes' [t, depth, discharge, ...] at each frame.
    Returns (meshes, heights above the floor, image paths, depth colour scale)."""
    from sph.io import write_vtu
    from sph.reconstruct import reconstruct

    from . import render
    from .detail import floor_heights, roadway_surface
    from .writers.meshes import write_mesh

    piece, dx = lay.piece, lay.dx
    for sub in ("meshes", "images") + (("particles",) if particles else ()):
        (d / sub).mkdir(exist_ok=True)
    if room is None:
        room = roadway_surface(lay, dx)
        room_height, _ = floor_heights(lay.shapes, room.vertices[room.faces].mean(axis=1))
    # the water of every frame: height above the floor, surface mesh, plan depth
    ext, footprint = plan_grid(lay)
    meshes, plans, heights = [], [], []
    for k, fr in enumerate(frames):
        hgt, _ = floor_heights(lay.shapes, fr.pos) if len(fr.pos) else (np.zeros(0), None)
        heights.append(hgt)
        if particles:
            write_vtu(d / "particles" / f"water_{k:03d}.vtu", fr.pos,
                      {"velocity": fr.vel, "height_above_floor_m": hgt, "free_surface": fr.surface.astype(np.int32)})
        mesh = reconstruct(fr.pos, fr.vol, fr.surface, dx) if len(fr.pos) >= 2 else None
        depth = floor_heights(lay.shapes, mesh.vertices)[0] if mesh is not None and len(mesh.vertices) else None
        if mesh is not None:
            write_mesh(d / "meshes" / f"water_{k:03d}", mesh.vertices, mesh.faces,
                       {"depth_m": depth} if depth is not None else None)
        meshes.append((mesh, depth))
        plans.append(render.plan_depth(fr.pos, fr.vol, (ext[0], ext[2]), PLAN_CELLS * dx,
                                       (footprint.shape[0] // PLAN_CELLS, footprint.shape[1] // PLAN_CELLS)))
    finite = [p[np.isfinite(p)] for p in plans if np.isfinite(p).any()]
    top = max((float(np.percentile(p, 99)) for p in finite), default=0.1)
    vmax = max(0.1, math.ceil(top * 10) / 10)
    pngs = []
    for k, fr in enumerate(frames):
        mesh, depth = meshes[k]
        path = d / "images" / f"frame_{k:03d}.png"
        head = title or f"{piece.mine}: {piece.node} ({piece.kind})"
        render.render_frame(path, water=mesh, water_depth=depth, room=room, room_height=room_height,
                            plan=plans[k], plan_extent=ext, footprint=footprint, vmax=vmax,
                            title=f"{head}, t = {fr.t:.1f} s, inflow {piece.inflow_m3s:g} m\u00b3/s",
                            labels=stub_labels(lay), arrows=flow_arrows(lay), probe_text=probe_labels(lay, rows[k]))
        pngs.append(path)
    return meshes, heights, pngs, vmax


def plan_grid(lay):
    """Plan extent (x0, x1, y0, y1) around the piece and the roadways' footprint mask on
    cells of one spacing."""
    dx = lay.dx
    ends = np.array([p for sh in lay.shapes for p in (sh.start, sh.end)])
    half = max(sh.width for sh in lay.shapes)
    x0, y0 = ends[:, :2].min(axis=0) - half
    x1, y1 = ends[:, :2].max(axis=0) + half
    # whole plan-depth cells of PLAN_CELLS spacings each
    nx = PLAN_CELLS * int(math.ceil((x1 - x0) / (PLAN_CELLS * dx)))
    ny = PLAN_CELLS * int(math.ceil((y1 - y0) / (PLAN_CELLS * dx)))
    x1, y1 = x0 + nx * dx, y0 + ny * dx
    X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dx)
    inside = np.zeros(X.shape, dtype=bool)
    for sh, p in zip(lay.shapes, lay.drawn_ends):
        run = sh.t[:2] / np.hypot(*sh.t[:2])
        sx = (X - sh.start[0]) * run[0] + (Y - sh.start[1]) * run[1]
        a = (X - sh.start[0]) * sh.u[0] + (Y - sh.start[1]) * sh.u[1]
        length = (p[0] - sh.start[0]) * run[0] + (p[1] - sh.start[1]) * run[1]
        inside |= (sx >= 0) & (sx <= length) & (np.abs(a) <= 0.5 * sh.width)
    return (x0, x1, y0, y1), inside


def stub_labels(lay):
    labels = []
    for s, sh, p in zip(lay.piece.stubs, lay.shapes, lay.drawn_ends):
        tag = "in" if s.role == "inflow" else "out"
        labels.append((p + np.array([0.0, 0.0, 1.2]), f"{s.roadway} ({tag})\nto {s.far_node}"))
    if lay.piece.inflow_at in ("roof", "dead end"):
        labels.append((np.asarray(lay.emitter.center) + np.array([0, 0, 0.8]), "inflow"))
    return labels


def flow_arrows(lay, length=1.5):
    """Plan arrows just outside each open end: into the piece where water enters, out of
    it where it leaves."""
    arrows = []
    for s, sh, p in zip(lay.piece.stubs, lay.shapes, lay.drawn_ends):
        d = sh.t[:2] / np.hypot(*sh.t[:2])
        if s.role == "inflow":
            tail = p[:2] + (length + 0.2) * d
            arrows.append((tail[0], tail[1], -length * d[0], -length * d[1], "#1d7874"))
        else:
            tail = p[:2] + 0.2 * d
            arrows.append((tail[0], tail[1], length * d[0], length * d[1], "#c0392b"))
    if lay.piece.inflow_at == "dead end":
        sh = lay.shapes[0]
        d = sh.t[:2] / np.hypot(*sh.t[:2])
        tail = sh.start[:2] - (length + 0.2) * d
        arrows.append((tail[0], tail[1], length * d[0], length * d[1], "#1d7874"))
    return arrows


def probe_labels(lay, row):
    from .detail import PROBE_AT

    out = []
    for k, (s, sh, back) in enumerate(zip(lay.piece.stubs, lay.shapes, lay.back)):
        depth, q = row[1 + 2 * k], row[2 + 2 * k]
        p = sh.start + (back + PROBE_AT * s.length * math.hypot(1.0, s.slope)) * sh.t
        out.append((p[0], p[1], f"{depth:.2f} m\n{q:+.2f} m\u00b3/s"))
    return out


def _walls_line(piece) -> str:
    n = piece.get("wall_manning_n")
    if n is None:
        return "  walls       no roughness given: the scheme's artificial viscosity acts at the walls"
    return f"  walls       rock, Manning n {n:.3f} (the roadways'; rough-wall friction law, docs/sph.md)"


def format_summary(s: dict) -> str:
    p = s["piece"]
    lines = [f"{p['mine']}: piece around {p['node']} ({p['kind']}), {len(p['stubs'])} roadway stub(s)",
             f"  inflow      {p['inflow_source']}; emitter {s['emitter']['discharge_m3_s']:.3g} m3/s at "
             f"{s['emitter']['speed_m_s']:.2g} m/s",
             f"  run         {s['settings']['duration_s']:g} s simulated, dx {s['settings']['dx_m']:g} m, "
             f"{s['settings']['scheme']} scheme, {s['steps']} steps, {s['water_particles_end']} water + "
             f"{s['wall_particles']} wall particles at the end, wall time {s['wall_s']:.0f} s",
             _walls_line(p)]
    for k, st in enumerate(p["stubs"]):
        d = s["probes"].get(f"depth_{st['roadway']}_m", float("nan"))
        q = s["probes"].get(f"discharge_{st['roadway']}_m3_s", float("nan"))
        lines.append(f"  {st['roadway']:<12} ({st['role']}, to {st['far_node']}): depth {d:.2f} m, "
                     f"discharge {q:+.3f} m3/s (positive away from the node)")
    b = s["balance"]
    lines.append(f"  water       emitted {b['emitted_m3']:.2f} m3, out {sum(b['absorbed_m3'].values()):.2f} m3, "
                 f"in the piece {b['in_piece_m3']:.2f} m3 (imbalance {b['imbalance_m3']:.1e} m3)")
    if s["water_below_floor_end"]:
        lines.append(f"  warning     {s['water_below_floor_end']} water particles lie below the floor at the end "
                     f"(a leak in the wall particles; the probes there are wrong)")
    for n in p["notes"]:
        lines.append(f"  note        {n}")
    lines.append(f"  output      {s['output']} (images/final.png, images/detail.gif, meshes/, probes.csv)")
    return "\n".join(lines)
