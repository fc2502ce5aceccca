"""The depth the network reports at a node is the water's depth there, for a stream
running past it as for a pool standing over it.

A node's volume holds the half segments of its roadways at one level. Where the water
stands still that level is its surface; where it runs down a slope past the node, the
stream's surface falls with the floor and the node's level says little about the depth
at the node: on a 2 % roadway carrying a stream 0.13 m deep, the level over the floor of
a node between two roadways read 0.094 m at 5 m cells and 0.046 m at the default 12 m
(under the 5 cm arrival depth), and a front reaching such a node went unreported.
``kernels.node_water_depth`` takes the deepest of the pool, each arriving stream's flow
depth and each leaving stream's depth in the cell it runs into (weighted by how much of
the floor's fall the surface there follows).
"""
from __future__ import annotations

import numpy as np
import pytest

from floodnet.model import FloodModel, Scenario, Settings
from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway

RECT = CrossSection("rectangle", 3.6, 3.0)
N_ROCK = 0.03
SLOPE = 0.02
Q = 0.5                 # m^3/s: a stream 0.124 m deep at normal depth (Manning, 3.6 m wide)
STEADY_S = 400.0        # s: the 60 m roadway is steady long before (its water crosses it in ~60 s)


def sloping_roadway(mid_node: bool, q=Q, stop_time=np.inf, dead_end=False) -> Mine:
    """60 m at 2 % from A (inflow) down to B (free outlet, or a dead end); with
    ``mid_node`` it is two 30 m roadways meeting at M."""
    m = Mine(name="slope")
    b = Node("B", 60.0, 0.0, -60.0 * SLOPE) if dead_end else \
        Node("B", 60.0, 0.0, -60.0 * SLOPE, "outlet", outlet="free")
    if mid_node:
        m.nodes = [Node("A", 0.0, 0.0, 0.0), Node("M", 30.0, 0.0, -30.0 * SLOPE), b]
        m.roadways = [Roadway("R1", "A", "M", RECT, manning_n=N_ROCK),
                      Roadway("R2", "M", "B", RECT, manning_n=N_ROCK)]
    else:
        m.nodes = [Node("A", 0.0, 0.0, 0.0), b]
        m.roadways = [Roadway("R", "A", "B", RECT, manning_n=N_ROCK)]
    m.inrushes = [Inrush("A", Hydrograph("constant", rate=q, stop_time=stop_time))]
    return m


def steady_node_depth(mine: Mine, node: str, dx: float) -> float:
    model = FloodModel(mine, Scenario(duration=STEADY_S, report_interval=STEADY_S), Settings(dx=dx))
    model.advance_to(STEADY_S)
    return float(model.node_depth()[mine.node_index()[node]])


@pytest.fixture(scope="module")
def converged():
    """Both node depths at 0.5 m cells (their change from 1 m cells is under 1 %)."""
    return {"M": steady_node_depth(sloping_roadway(True), "M", 0.5),
            "A": steady_node_depth(sloping_roadway(False), "A", 0.5)}


@pytest.mark.parametrize("dx", [2.0, 5.0, 12.0])
def test_a_stream_past_a_junction_on_a_slope_reads_its_depth_at_every_cell_size(converged, dx):
    # measured: the normal depth, 0.1239 m, at 0.5, 2, 5 and 12 m cells (the node's level over
    # its floor: 0.121 / 0.094 / 0.046 m at 2 / 5 / 12 m). Before a node's faces took the mean
    # depth of its half segments (kernels.node_face_depth) the stream stood 9 % deep past the
    # node even at 0.5 m cells (0.1350 m; 0.1348 / 0.1335 / 0.1275 m at 2 / 5 / 12 m): the
    # face leaving the node had the area of the level over its invert, too much for the
    # stream, and slowed it. 1 %: rounding of the steady state, with room
    d = steady_node_depth(sloping_roadway(True), "M", dx)
    assert d == pytest.approx(converged["M"], rel=0.01), (dx, d, converged["M"])


@pytest.mark.parametrize("dx", [2.0, 5.0, 12.0])
def test_the_dead_end_an_inrush_runs_down_from_reads_the_streams_depth(converged, dx):
    # measured: 0.1313 / 0.1239 / 0.1239 m against 0.1353 m at 0.5 m cells (the level over the
    # floor: 0.130 / 0.094 / 0.028 m; before kernels.node_face_depth 0.1399 / 0.1335 /
    # 0.1310 against 0.1429 m); 10 %: the water arrives at rest, and a stream fed from rest at
    # a dead end is deeper there than its normal depth (0.124 m) over its first metres, which
    # fine cells resolve and the depth read, the first cell's mean, averages over coarse ones
    d = steady_node_depth(sloping_roadway(False), "A", dx)
    assert d == pytest.approx(converged["A"], rel=0.10), (dx, d, converged["A"])


@pytest.fixture(scope="module")
def filling_pool():
    """60 m^3 run down into a dead end: the front reaches M at ~23 s, a stream 0.13 m deep
    passes it, the pool it fills drowns it from ~90 s, and after the inflow stops (120 s)
    the pool settles 0.22 m over M's floor. Sampled every 0.5 s to 400 s, then run on to
    1500 s."""
    mine = sloping_roadway(True, stop_time=120.0, dead_end=True)
    model = FloodModel(mine, Scenario(duration=1500.0, report_interval=1500.0), Settings(dx=5.0))
    iM = mine.node_index()["M"]
    depth = []
    for tt in np.arange(0.5, 400.0 + 1e-9, 0.5):
        model.advance_to(float(tt))
        depth.append(float(model.node_depth()[iM]))
    model.advance_to(1500.0)
    return mine, model, np.array(depth)


def test_the_depth_is_continuous_from_front_to_stream_to_pool(filling_pool):
    # the level-over-floor rule dropped by 4.2 cm in one 0.5 s sample when the node's level
    # passed its floor behind the front (from the face's depth to the level's); the steepest
    # real change is the front's own rise, 8 mm per sample, and 2 cm is half the old drop
    mine, model, depth = filling_pool
    jumps = np.abs(np.diff(depth))
    assert depth.max() > 0.12, "the stream must have passed M"
    assert jumps.max() < 0.02, (int(np.argmax(jumps)), jumps.max())


def test_water_at_rest_over_a_slope_node_reads_its_level(filling_pool):
    # once the pool has settled M reads its level over its floor, to rounding, and the
    # surface is level from M to the dead end
    mine, model, depth = filling_pool
    idx = mine.node_index()
    z = mine.nodes[idx["M"]].z
    d = float(model.node_depth()[idx["M"]])
    assert d == pytest.approx(float(model.eta[idx["M"]]) - z, abs=1e-9)
    assert 0.15 < d < 0.3, "60 m^3 stand 0.22 m over M's floor"
    level = model.node_level()
    assert level[idx["M"]] == pytest.approx(level[idx["B"]], abs=1e-4)


@pytest.mark.parametrize("slope, pool", [(0.15, 0.05), (0.15, 0.5), (0.30, 0.05), (0.10, 2.0)])
def test_still_water_over_a_drowned_incline_reads_its_level_with_a_trickle_leaving(slope, pool):
    # a pool standing over M, halfway down a 120 m incline whose lower cells stand over their
    # roofs. A trickle leaving M downhill must not make it read as a stream: the cells' surface is
    # their level, not floor plus a depth capped at the roof (which read a 0.05 m pool on a 15 %
    # incline as 0.72 m). Rounding: the trickle is the only thing not at rest
    m = Mine(name="incline")
    m.nodes = [Node("A", 0.0, 0.0, 0.0), Node("M", 60.0, 0.0, -60.0 * slope), Node("B", 120.0, 0.0, -120.0 * slope)]
    m.roadways = [Roadway("R1", "A", "M", RECT, manning_n=N_ROCK), Roadway("R2", "M", "B", RECT, manning_n=N_ROCK)]
    model = FloodModel(m, Scenario(duration=1.0, report_interval=1.0), Settings(dx=12.0))
    iM = m.node_index()["M"]
    model.set_levels(np.arange(model.net.n_volumes), m.nodes[iM].z + pool)
    model.advance_to(1.0)
    f = int(model.net.r_face0[1])              # R2's first face, leaving M downhill
    assert model.net.fL[f] == iM
    model.Q[f] = 1e-6
    assert model.node_depth()[iM] == pytest.approx(pool, abs=1e-9)


def test_a_pool_below_a_step_at_the_far_end_does_not_drown_the_stream_above_it():
    # a 24 m roadway at 2 % (one cell at 12 m cells) ends 2 m above the floor of a chamber; the
    # chamber's pool, still below the step, cannot reach the stream, so the dead end A reads the
    # stream's depth in the cell below it (a pool 1.5 m deep in the chamber had cut the reading
    # from 0.13 to 0.05 m, measured from the chamber's floor instead of the roadway's end)
    m = Mine(name="step")
    m.nodes = [Node("A", 0.0, 0.0, 0.0), Node("B", 24.0, 0.0, -0.48 - 2.0, area=20.0)]
    m.roadways = [Roadway("R", "A", "B", RECT, manning_n=N_ROCK, offset_to=2.0)]
    m.inrushes = [Inrush("A", Hydrograph("constant", rate=Q))]
    model = FloodModel(m, Scenario(duration=60.0, report_interval=60.0), Settings(dx=12.0))
    model.advance_to(60.0)
    net = model.net
    iB = m.node_index()["B"]
    assert 1.0 < model.eta[iB] - net.node_z[iB] < 2.0, "the chamber's pool must stand below the step"
    cell = net.n_nodes                          # the roadway's one cell
    y_cell = model.V[cell] / (net.plen[net.vp0[cell]] * 3.6)
    assert model.node_depth()[0] == pytest.approx(y_cell, rel=0.02)


def test_a_fixed_level_outlet_reads_its_own_water_in_the_hazards():
    """An outlet held 1 m over its floor stood 1 m deep at every report, yet its hazards read
    'not reached', 0 m deep (an outlet is a safe place to escape): it holds that water from
    the start, so it is reached and impassable (1 m > 0.5 m) at t = 0 and 1 m deep at most."""
    m = Mine("fixed", source="<test>")
    m.nodes += [Node("OUT", 0.0, 0.0, 0.0, "outlet", outlet="fixed", fixed_level=1.0),
                Node("A", 100.0, 0.0, -0.5), Node("B", 200.0, 0.0, -1.0)]
    sec = CrossSection("rectangle", 3.0, 3.0)
    m.roadways += [Roadway("R1", "OUT", "A", sec, manning_n=0.02), Roadway("R2", "A", "B", sec, manning_n=0.02)]
    m.inrushes.append(Inrush("B", Hydrograph("constant", rate=0.0)))
    res = FloodModel(m, Scenario(duration=600, report_interval=60)).run()
    k = res.mesh.node_id.index("OUT")
    s = res.summary
    assert s.arrival_time[k] == 0.0 and s.impassable_time[k] == 0.0
    assert s.max_water_depth[k] == pytest.approx(1.0, abs=1e-12)
    # and the water it lets in floods the dip behind it
    assert s.arrival_time[res.mesh.node_id.index("B")] > 0.0


def test_a_drift_is_filled_to_the_roof_when_the_water_closes_its_mouth_at_any_cell_size():
    """A drift rising 3.6 % from a flooding junction to a dead end is closed to the roof once
    the junction's level passes the drift's crown there. Read from its cells alone that came
    when a whole cell was full, the level over the crown at the cell's far edge: 1 m over it
    at 20 m cells (the demo's refuge drift filled at 12,808 s at 20 m cells, 10,778 s at
    2.5 m; with its mouth, 10,408 / 10,392 s)."""
    m = Mine("drift", source="<test>")
    m.nodes += [Node("J", 0.0, 0.0, 0.0), Node("E", 94.0, 0.0, 3.4)]
    m.roadways.append(Roadway("D", "J", "E", RECT, manning_n=N_ROCK))
    m.inrushes.append(Inrush("J", Hydrograph("constant", rate=1.0)))
    times = {}
    for dx in (20.0, 5.0):
        model = FloodModel(m, Scenario(duration=900, report_interval=5), Settings(dx=dx))
        res = model.run()
        t_f = float(res.summary.filled_time[0])
        level = res.series("node_level")[:, res.mesh.node_id.index("J")]
        k = int(np.searchsorted(res.times, t_f))
        # the 3 m crown at J passed within the step that set the time (5 s reports; the level
        # rises ~1 cm per second here)
        assert level[k - 1] < RECT.height <= level[k] + 1e-9, (dx, t_f, level[k - 1], level[k])
        times[dx] = t_f
    assert times[20.0] == pytest.approx(times[5.0], rel=0.02)


def test_a_short_drift_of_one_segment_is_filled_when_its_mouth_closes_as_a_longer_one_is():
    """A 20 m drift rising 4 m from a flooding junction: with 5 m cells it was filled at
    2,245 s, with 25 m cells (one segment, no cell) at 2,350 s, when both its ends stood
    over its crown at its middle. The junction's level closing its mouth decides both."""
    m = Mine("short", source="<test>")
    m.nodes += [Node("J", 0.0, 0.0, 0.0), Node("E", 20.0, 0.0, 4.0), Node("F", 0.0, 30.0, -0.5)]
    m.roadways += [Roadway("D", "J", "E", RECT, manning_n=N_ROCK), Roadway("G", "F", "J", RECT, manning_n=N_ROCK)]
    m.inrushes.append(Inrush("J", Hydrograph("constant", rate=0.2)))
    times = [float(FloodModel(m, Scenario(duration=3600, report_interval=60), Settings(dx=dx)).run()
                   .summary.filled_time[0]) for dx in (5.0, 25.0)]
    assert np.isfinite(times).all()
    # one step apart at most (the steps here are a few seconds)
    assert times[1] == pytest.approx(times[0], abs=10.0), times
