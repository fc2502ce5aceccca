"""The depth the network reports for a roadway is water in that roadway: the deepest over
its cells and at its two ends. A dry roadway reads nothing, whatever its slope.

A node's volume holds the half segments of its roadways, so a roadway's end face lies
half a segment from the node, and where the roadway falls away from the node its invert
lies below the node's floor. Counting the node's floor over that invert as water made
every dry sloping roadway of the demo mine read 0.5-0.8 m (its shafts 6 m) from the first
report, over the 0.5 m at which a roadway is impassable on foot: `mineflood escape` found
no route out of parts of the mine that never saw water (``kernels.end_water_depth``).
"""
from __future__ import annotations

import numpy as np
import pytest

import mines
from floodnet.model import FloodModel, Scenario, Settings
from mines import CrossSection, Mine, Node, Roadway

RECT = CrossSection("rectangle", 3.6, 3.0)
SLOPE = 0.05
DX = 5.0


def test_a_dry_mine_reads_no_water_in_any_roadway_sloping_or_vertical():
    model = FloodModel(mines.load("demo"), Scenario(duration=600.0, report_interval=600.0), Settings())
    snap = model.snapshot()
    # nothing has flowed in yet: exactly zero, not a small number (the demo has shafts,
    # dips and roadways on up to ~50 % whose ends lie below their nodes' floors)
    assert np.all(np.asarray(snap.edge_depth) == 0.0)


def test_roadways_the_water_has_not_reached_read_dry_during_a_flood():
    mine = mines.load("demo")
    model = FloodModel(mine, Scenario(duration=600.0, report_interval=600.0), Settings())
    model.advance_to(600.0)
    net = model.net
    depth = np.asarray(model.snapshot().edge_depth)
    node_v = model.V[:net.n_nodes]
    dry = []
    for rd in range(net.n_roadways):
        c0, n = net.r_cell0[rd], net.r_ncell[rd]
        if (np.all(model.V[c0:c0 + n] <= 0.0) and node_v[net.r_from[rd]] <= 0.0
                and node_v[net.r_to[rd]] <= 0.0):
            dry.append(rd)
    # ten minutes of a 2 m^3/s inrush reach a dozen of the 97 roadways: most stay dry
    assert len(dry) > 50
    assert np.all(depth[dry] == 0.0)
    assert depth.max() > 0.5           # and the flooded ones do read their water


def sump_roadway() -> Mine:
    """A 40 m roadway falling 5 % from A to a dead end B (a sump)."""
    m = Mine(name="sump")
    m.nodes = [Node("A", 0.0, 0.0, 0.0), Node("B", 40.0, 0.0, -40.0 * SLOPE)]
    m.roadways = [Roadway("R", "A", "B", RECT, manning_n=0.03)]
    return m


@pytest.mark.parametrize("pool_m", [0.3, 1.2])
def test_a_pool_at_a_roadways_low_end_reads_its_depth_and_its_dry_high_end_nothing(pool_m):
    mine = sump_roadway()
    model = FloodModel(mine, Scenario(duration=10.0, report_interval=10.0), Settings(dx=DX))
    z_b = -40.0 * SLOPE
    model.fill_to_level(z_b + pool_m)
    depth = float(model.snapshot().edge_depth[0])
    # the roadway's end face lies half a cell up from B, so the deepest water the roadway
    # itself holds is the pool's depth at B less at most the floor's fall over that half
    # cell; the dry node A, 2 m above the pool, adds nothing
    half_cell_fall = SLOPE * DX / 2.0
    assert pool_m - half_cell_fall - 1e-9 <= depth <= pool_m + 1e-9
    # and water at rest stays where it is: the same reading after 10 s
    model.advance_to(10.0)
    assert float(model.snapshot().edge_depth[0]) == pytest.approx(depth, abs=1e-9)


def manning_normal_depth(q, width, n, slope):
    """Normal depth (m) of a rectangular channel, by bisection on Manning's equation."""
    lo, hi = 1e-6, 10.0
    for _ in range(200):
        y = 0.5 * (lo + hi)
        a, p = width * y, width + 2 * y
        if a / n * (a / p) ** (2.0 / 3.0) * slope ** 0.5 < q:
            lo = y
        else:
            hi = y
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("slope, dx", [(0.10, 12.0), (0.10, 5.0), (0.02, 12.0)])
def test_a_stream_down_an_incline_reads_its_flow_depth_not_the_level_of_a_pool(slope, dx):
    # a cell holds its water at one level: on a 10 % incline with 12 m cells a stream
    # 0.17 m deep holds the level of a pool 0.63 m deep at the cell's low end, which read
    # as 0.65 m and closed the incline to walkers (over the 0.5 m impassable depth)
    q, width, n = 3.0, 3.0, 0.015
    m = Mine(name="incline")
    xs = [0.0, 100.0, 200.0, 300.0]
    m.nodes = [Node(f"N{k}", x, 0.0, -slope * x) for k, x in enumerate(xs)]
    m.nodes[-1] = Node("N3", xs[-1], 0.0, -slope * xs[-1], "outlet", outlet="free")
    m.roadways = [Roadway(f"R{k}", f"N{k}", f"N{k + 1}", CrossSection("rectangle", width, 3.0), manning_n=n)
                  for k in range(3)]
    m.inrushes = [mines.Inrush("N0", mines.Hydrograph("constant", rate=q))]
    model = FloodModel(m, Scenario(duration=900.0, report_interval=900.0), Settings(dx=dx))
    model.advance_to(900.0)
    yn = manning_normal_depth(q, width, n, slope)
    depth = np.asarray(model.snapshot().edge_depth)
    # the middle roadway is in uniform flow; 3 %: the model's own normal depth at these
    # cells (the node-depth tests hold it to 0.5 % on 1-5 % slopes) and the reading's
    # weighting by the surface's fall, which is not quite the floor's at a cell's ends
    assert depth[1] == pytest.approx(yn, rel=0.03), (depth, yn)


def test_a_node_is_impassable_when_the_first_of_its_two_criteria_is_met_not_before():
    # the demo's inrush at 5 m3/s floods its headings by depth and runs fast down its
    # inclines (depth x speed); the combined time was interpolated from the larger of the
    # two criteria, which lies above both over a step, and came before either
    # (DH1300W3_2: 146.045 s against the depth's 146.070 s)
    mine = mines.load("demo")
    inr = [mines.Inrush(mine.inrushes[0].node, mines.Hydrograph("constant", rate=5.0))]
    model = FloodModel(mine, Scenario(duration=1800.0, report_interval=600.0, inrushes=inr), Settings())
    model.advance_to(1800.0)
    s = model.summary()
    both = np.fmin(s.impassable_depth_time, s.impassable_depth_velocity_time)
    assert np.isfinite(s.impassable_time).sum() > 10
    # the same numbers, NaN where neither was met
    np.testing.assert_array_equal(s.impassable_time, both)


@pytest.mark.parametrize("dx", [20.0, 12.0, 5.0])
def test_a_stream_pouring_into_a_shaft_is_seen_at_the_shaft_station(dx):
    # 1 m^3/s along a 200 m drift (4 m wide, 0.5 %, normal depth 0.21 m, critical 0.185 m)
    # into the top of a dry 50 m shaft: the station at the brink read 0.04-0.05 m at 12-20 m
    # cells, under the 5 cm arrival depth, so water pouring through it 'never reached' it
    m = Mine(name="brink")
    m.nodes = [Node("IN", -200.0, 0.0, 51.0), Node("S1", 0.0, 0.0, 50.0), Node("BOT", 0.0, 0.0, 0.0),
               Node("END", 200.0, 0.0, 0.0)]
    m.roadways = [Roadway("R1", "IN", "S1", CrossSection("rectangle", 4.0, 3.0), manning_n=0.02),
                  Roadway("SH", "S1", "BOT", CrossSection("circle", 4.0, 4.0), manning_n=0.02),
                  Roadway("R2", "BOT", "END", CrossSection("rectangle", 4.0, 3.0), manning_n=0.02)]
    m.inrushes = [mines.Inrush("IN", mines.Hydrograph("constant", rate=1.0))]
    model = FloodModel(m, Scenario(duration=600.0, report_interval=60.0), Settings(dx=dx))
    res = model.run()
    s1 = m.node_index()["S1"]
    depth = float(model.node_depth()[s1])
    # between the brink's ~0.7 y_c (0.13 m) and y_c; 0.08 m: the last cell's mean depth,
    # drawn down towards the fall, which the reading may not exceed (a supercritical
    # stream passes the brink at its own depth)
    assert 0.08 <= depth <= 0.185 + 1e-6, depth
    assert np.isfinite(res.summary.arrival_time[s1])
