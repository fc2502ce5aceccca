"""``mineflood detail``: the piece built from the mine's geometry, bad input (exit 2), and a
short run end to end (outputs present, readable and consistent)."""
import csv
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

import mines
from coupling.cli import main
from mines.pieces import build_piece


def test_piece_follows_the_mine_geometry():
    mine = mines.load("demo")
    p = build_piece(mine, "DV1300_3")
    assert p.kind == "junction"
    assert {s.roadway for s in p.stubs} == {"DV1300_3", "DH1300E3_1", "DH1300W3_1"}
    # the water comes from the inrush at the end of heading DH1300E3_1
    assert p.inflow_stub.roadway == "DH1300E3_1" and p.inflow_m3s == pytest.approx(2.0)
    east = next(s for s in p.stubs if s.roadway == "DH1300E3_1")
    node, far = mine.node("DV1300_3"), mine.node("DH1300E3_1")
    plan = math.hypot(far.x - node.x, far.y - node.y)
    assert east.direction == pytest.approx(((far.x - node.x) / plan, (far.y - node.y) / plan))
    assert east.slope == pytest.approx((far.z - node.z) / plan)
    # RECT_HEADING 3.6 x 3.0 m; the panel arch 4.0 x 3.4 m has 1.4 m walls under its 2 m radius roof
    assert (east.width, east.wall_height, east.arched) == (3.6, 3.0, False)
    north = next(s for s in p.stubs if s.roadway == "DV1300_3")
    assert (north.width, north.wall_height, north.arched) == (4.0, pytest.approx(1.4), True)


@pytest.mark.parametrize("mine,node,kind,inflow_at", [
    ("scene_horizontal", "IN", "dead end", "dead end"),
    ("scene_dip", "DIP", "dip", "stub"),
    ("scene_slope", "S1", "slope", "stub"),
    ("scene_fork", "FORK", "junction", "stub"),
])
def test_the_paper_scenes(mine, node, kind, inflow_at):
    p = build_piece(mines.load(mine), node)
    assert (p.kind, p.inflow_at) == (kind, inflow_at)


def test_a_given_rate_replaces_the_inrush():
    p = build_piece(mines.load("scene_fork"), "FORK", rate=0.4)
    assert p.inflow_m3s == 0.4 and p.inflow_stub.roadway == "STEM"


def _detail(args, tmp_path):
    return CliRunner().invoke(main, ["detail", *args], catch_exceptions=False)


def test_node_not_in_the_mine_is_exit_2(tmp_path):
    r = _detail(["demo", "--at", "DV1300_9", "-o", str(tmp_path / "o")], tmp_path)
    assert r.exit_code == 2
    assert "DV1300_9" in r.output and "not in mine 'demo'" in r.output and "did you mean" in r.output
    assert not (tmp_path / "o").exists()


def test_too_coarse_a_resolution_is_exit_2(tmp_path):
    r = _detail(["demo", "--at", "DV1300_3", "--dx", "0.5", "-o", str(tmp_path / "o")], tmp_path)
    assert r.exit_code == 2
    # names the roadway and the spacing that would do: the 3.4 m high arch / 10
    assert "too coarse for roadway DV1300_3 (arch 4 x 3.4 m)" in r.output and "use --dx 0.34 or less" in r.output


def test_too_fine_a_resolution_is_exit_2_before_allocating(tmp_path):
    """--dx 0.0001 m asked for 1.4 PiB and ended in a MemoryError (exit 1)."""
    r = _detail(["demo", "--at", "DV1300_3", "--dx", "0.0001", "-o", str(tmp_path / "o")], tmp_path)
    assert r.exit_code == 2
    assert "--dx 0.0001: too fine" in r.output and "lattice of about" in r.output and "or more" in r.output
    # and the spacing it names is one the check takes
    import re
    import mines
    from coupling.detail import _check_lattice, _stub_shapes_and_box
    from mines.pieces import build_piece
    from sph import geometry as geo
    from sph import schemes
    suggested = float(re.search(r"use --dx ([0-9.]+) or more", r.output).group(1))
    piece, scheme = build_piece(mines.load("demo"), "DV1300_3"), schemes.get("stable")
    lo, hi = _stub_shapes_and_box(piece, suggested, geo.n_layers(scheme, suggested))[3:]
    _check_lattice(piece, suggested, scheme, lo, hi)


def test_too_thin_an_inflow_is_exit_2(tmp_path):
    r = _detail(["scene_fork", "--at", "FORK", "--rate", "0.01", "-o", str(tmp_path / "o")], tmp_path)
    assert r.exit_code == 2 and "--dx" in r.output and "particles" in r.output


def test_unwritable_output_is_exit_2(tmp_path):
    r = _detail(["demo", "--at", "DV1300_3", "-o", str(tmp_path / "missing" / "o")], tmp_path)
    assert r.exit_code == 2 and "does not exist" in r.output
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    r = _detail(["demo", "--at", "DV1300_3", "-o", str(other)], tmp_path)
    assert r.exit_code == 2 and "not an earlier 'mineflood detail' output" in r.output
    assert (other / "notes.txt").read_text() == "keep me"


def test_bad_duration_is_exit_2(tmp_path):
    r = _detail(["demo", "--at", "DV1300_3", "--duration", "soon", "-o", str(tmp_path / "o")], tmp_path)
    assert r.exit_code == 2 and "--duration" in r.output


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """0.6 s of the horizontal scene at its inrush (a dead end), 2 frames."""
    out = tmp_path_factory.mktemp("detail") / "run"
    r = CliRunner().invoke(main, ["detail", "scene_horizontal", "--at", "IN", "--duration", "0.6s", "--frames", "2",
                                  "-o", str(out), "--json"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return out, json.loads(r.output)


def test_short_run_writes_every_output(short_run):
    out, s = short_run
    for name in ("run.json", "probes.csv", "particles/walls.vtu", "particles/water_002.vtu",
                 "meshes/roadway.ply", "meshes/roadway.obj", "meshes/roadway.vtu",
                 "meshes/water_002.ply", "meshes/water_002.obj", "meshes/water_002.vtu",
                 "images/frame_000.png", "images/frame_002.png", "images/final.png", "images/detail.gif"):
        assert (out / name).is_file(), name
    assert json.loads((out / "run.json").read_text())["written_by"] == "mineflood detail"
    assert not any(p.name.startswith(".") for p in out.parent.iterdir())    # no temporary left


def test_short_run_balance_and_probes(short_run):
    out, s = short_run
    b = s["balance"]
    # mass is conserved exactly by the solver: what remains is rounding
    assert abs(b["imbalance_m3"]) < 1e-9
    # 1 m3/s through the emitter: its speed is trimmed to the whole particles of its face;
    # in 0.6 s it emits whole layers, so within one layer (Q dx / speed) of Q t
    q, v = s["emitter"]["discharge_m3_s"], s["emitter"]["speed_m_s"]
    assert q == pytest.approx(1.0, rel=1e-9)
    assert abs(b["emitted_m3"] - 0.6 * q) <= q * s["settings"]["dx_m"] / v + 1e-9
    rows = list(csv.reader(open(out / "probes.csv")))
    assert rows[0] == ["t_s", "depth_H1_m", "discharge_H1_m3_s"]
    assert len(rows) == 1 + 3


def test_meshes_share_one_frame_and_carry_depth(short_run):
    import meshio

    out, s = short_run
    water = meshio.read(out / "meshes" / "water_002.vtu")
    room = meshio.read(out / "meshes" / "roadway.ply")
    assert "depth_m" in water.point_data
    # the water lies inside the roadway's box (the same local coordinates), to within half
    # a spacing: where the water meets a wall the mesh follows the wall particles' surface,
    # and falling water presses its particles into the gap before the wall (0.4 dx measured)
    lo, hi = room.points.min(axis=0), room.points.max(axis=0)
    half = 0.5 * s["settings"]["dx_m"]
    assert np.all(water.points >= lo - half) and np.all(water.points <= hi + half)
    d = water.point_data["depth_m"]
    assert d.min() > -0.1 and d.max() < 1.0     # 0.6 s of a 0.3 m deep inflow


def test_cuda_backend_without_a_gpu_is_exit_2(tmp_path):
    from numba import cuda
    if cuda.is_available():
        pytest.skip("a GPU is present: the cuda backend runs")
    r = _detail(["scene_fork", "--at", "FORK", "--backend", "cuda", "--duration", "0.1s", "-o", str(tmp_path / "o")],
                tmp_path)
    assert r.exit_code == 2 and "--backend cuda" in r.output and "--backend cpu" in r.output
    assert not (tmp_path / "o").exists()


def test_the_paper_scheme_runs_the_piece(tmp_path):
    out = tmp_path / "paper"
    r = _detail(["scene_fork", "--at", "FORK", "--scheme", "paper", "--duration", "0.2s", "--frames", "1",
                 "-o", str(out), "--json"], tmp_path)
    assert r.exit_code == 0, r.output
    s = json.loads(r.output)
    assert s["settings"]["scheme"] == "paper" and s["steps"] > 0
    assert json.loads((out / "run.json").read_text())["settings"]["scheme"] == "paper"
    assert abs(s["balance"]["imbalance_m3"]) < 1e-9


def test_probe_slab_measures_depth_and_discharge():
    """A 0.4 m deep stream 2 m wide at 1.5 m/s along a roadway: depth 0.4 m, Q = 1.2 m3/s."""
    from coupling.detail import ProbeSection
    from sph import geometry as geo

    dx = 0.1
    road = geo.Roadway((0, 0, 0), (10, 0, 0), 2.0, 2.0)
    pts = geo.fluid_block((0, -1, 0), (10, 1, 0.4), dx, 3)
    vel = np.tile([1.5, 0.0, 0.0], (len(pts), 1))
    probe = ProbeSection("R", road, s=5.0, width=2.0, thickness=0.4)   # 4 whole particle rows
    depth, q = probe.measure(pts, vel, np.full(len(pts), dx ** 3))
    assert depth == pytest.approx(0.4, rel=1e-9) and q == pytest.approx(1.2, rel=1e-9)
    # the other way along the roadway is negative
    assert probe.measure(pts, -vel, np.full(len(pts), dx ** 3))[1] == pytest.approx(-1.2, rel=1e-9)


def test_an_inrush_at_a_junction_falls_from_the_roof():
    """A roadway with the inrush at a node in its middle: the water comes from the roof
    there and leaves through both stub ends."""
    from coupling.detail import run
    from mines.model import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway

    sec = CrossSection("rectangle", 3.0, 3.0)
    mine = Mine("line", nodes=[Node("W", -20, 0, 0), Node("J", 0, 0, 0), Node("E", 20, 0, 0)],
                roadways=[Roadway("RW", "W", "J", sec), Roadway("RE", "J", "E", sec)],
                inrushes=[Inrush("J", Hydrograph("constant", rate=0.5))])
    piece = build_piece(mine, "J")
    assert piece.inflow_at == "roof" and piece.inflow_stub is None
    result = run(piece, 0.3, 0.8, frames=1)
    em = result.layout.emitter
    assert em.n[2] == -1.0 and em.center[2] > 1.5          # 0.8 of the 3 m walls, facing down
    assert em.discharge == pytest.approx(0.5, rel=1e-9)
    b = result.balance()
    assert abs(b["imbalance_m3"]) < 1e-9 and b["emitted_m3"] > 0
    # the water has fallen to the floor around the node
    fr = result.recorder.frames[-1]
    assert fr.pos[:, 2].min() < 0.3 and np.abs(fr.pos[:, :2]).max() < 3.0


def test_the_smallest_inflow_a_piece_resolves_is_one_its_layout_accepts():
    # The hybrid measures a junction only above detail.smallest_inflow; the layout must
    # accept exactly that (the demo's DV700_2 is entered by a wider roadway than its
    # narrowest: sized by the narrowest, a closure patch there asked for 0.42 m^3/s, the
    # layout refused it and the forecast stopped), and refuse a little less.
    import dataclasses

    from coupling import detail
    from mines import MineError
    from sph import schemes
    dx = 0.25
    for node in ("DV700_2", "DV1300_1", "L2_6", "DH1300E3_1"):
        pc = build_piece(mines.load("demo"), node)
        q = detail.smallest_inflow(pc, dx)
        detail.layout(dataclasses.replace(pc, inflow_m3s=q * (1 + 1e-9)), dx, schemes.get("stable"))
        with pytest.raises(MineError, match="fewer than 2 particles"):
            detail.layout(dataclasses.replace(pc, inflow_m3s=q * 0.98), dx, schemes.get("stable"))


def test_water_that_comes_up_a_shaft_is_not_dropped_from_the_roof():
    """The demo's L1_SHAFT (z 0) is reached up SHAFT_L from L2_SHAFT, 60 m below: the piece
    had the water fall from its roof; it is refused, saying why and what to pick."""
    with pytest.raises(mines.MineError, match=r"arrives up the shaft 'SHAFT_L'.*60 m below"):
        build_piece(mines.load("demo"), "L1_SHAFT")
