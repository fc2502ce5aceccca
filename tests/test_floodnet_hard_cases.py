"""Hard cases: the network solver must neither blow up nor make a NaN, and must conserve
water, where flows are violent, tiny, stiff or switching."""
import dataclasses
import math

import numpy as np
import pytest

from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Pump, Roadway, StorageCurve
from floodnet.model import LIMITERS, FloodModel, Scenario, Settings

from mines.synthetic import synthetic

from floodnet_cases import straight

ARCH = CrossSection("arch", 4.0, 3.5)
RECT = CrossSection("rectangle", 4.0, 3.0)


@pytest.fixture(params=LIMITERS)
def limiter(request):
    """Every hard case under every face-depth option: an option that blows up is a defect."""
    return request.param


def _run_and_check(mine, duration, report=None, settings=None, *, limiter):
    settings = dataclasses.replace(settings or Settings(), limiter=limiter)
    fm = FloodModel(mine, Scenario(duration=duration, report_interval=report or duration / 10), settings)
    res = fm.run()
    levels = res.series("node_level")
    assert np.all(np.isfinite(levels)) and np.all(np.isfinite(fm.V)) and np.all(np.isfinite(fm.Q))
    assert np.all(fm.V >= 0.0) and np.all(res.series("node_depth") >= 0.0)
    # the balance closes to rounding: every volume change is a sum of face discharges
    assert abs(fm.mass_balance_error()) <= 1e-10 * max(fm.inflow_volume, fm.storage0)
    return fm, res


def test_twenty_cubic_metres_per_second_onto_a_dry_thirty_percent_incline(limiter):
    m = straight(length=300.0, slope=0.30, width=4.0, height=3.5, n=0.03, inflow=20.0, outlet=True, pieces=3)
    fm, res = _run_and_check(m, 1200.0, limiter=limiter)
    # supercritical on the incline: the water reaches the foot within a couple of minutes
    assert res.summary.arrival_time[res.mesh.node_id.index("J2")] < 120.0
    # and, in steady state, everything that enters leaves at the foot (the incline holds little)
    q_out = (res.snapshots[-1].outflow_volume - res.snapshots[-2].outflow_volume) / 120.0
    assert abs(q_out - 20.0) <= 0.05 * 20.0


@pytest.mark.parametrize("diameter, drop, q", [(4.0, 1.0, 0.5), (1.0, 10.0, 0.05), (2.0, 30.0, 5.0)])
def test_a_sloping_circular_roadway_wetting_from_dry(limiter, diameter, drop, q):
    """A pipe 300 m long, dry, taking an inflow to a free outlet. With the van Leer face
    depths every such run stopped within seconds (level solver failure at the front; the
    circle's top width is 0 at its invert), at any cell size and rate, and so did most SWMM
    pipe networks read into mineflood; a failed step is now redone with first-order face
    depths. The stored water agrees with the first-order run's to 5 % (the limiters differ
    by the front's sharpness, within a few cells)."""
    m = Mine("pipe", source="<test pipe>")
    m.nodes += [Node("B", 0.0, 0.0, 0.0), Node("OUT", 300.0, 0.0, -drop, "outlet")]
    m.roadways.append(Roadway("PIPE", "B", "OUT", CrossSection("circle", diameter, diameter), manning_n=0.013))
    m.inrushes.append(Inrush("B", Hydrograph("constant", rate=q)))
    fm, res = _run_and_check(m, 1800.0, limiter=limiter)
    assert fm.storage_volume() > 0.0 and fm.outflow_volume > 0.0
    ref = FloodModel(m, Scenario(duration=1800.0, report_interval=180.0), Settings(limiter="upwind"))
    ref.run()
    assert fm.storage_volume() == pytest.approx(ref.storage_volume(), rel=0.05)


def test_a_shaft_foot_whose_drift_fills_during_a_step_stays_within_reach_of_the_collar():
    """2 m3/s into the foot of a 100 m shaft with a 300 m drift beside it. The step limit at
    the shaft's first face netted off the 0.9 m3/s the drift was taking; the drift filled in
    that step and stopped, and the node overfilled by 27 m3 into its slot: 634 m of head at a
    foot 100 m under the collar. Counting only inflows, the water stands at most a weir head
    and a surge over the collar (within 1 m at the foot)."""
    m = Mine("foot", source="<test foot>")
    m.nodes += [Node("TOP", 0.0, 0.0, 100.0, "shaft_top"), Node("BOTTOM", 0.0, 0.0, 0.0),
                Node("END", 300.0, 0.0, 1.0)]
    m.roadways += [Roadway("S", "BOTTOM", "TOP", CrossSection("circle", 5.0, 5.0), manning_n=0.02),
                   Roadway("D", "BOTTOM", "END", ARCH, manning_n=0.03)]
    m.inrushes.append(Inrush("BOTTOM", Hydrograph("constant", rate=2.0)))
    fm, res = _run_and_check(m, 7200.0, 600.0, limiter="van-leer")
    assert res.summary.max_water_depth[res.mesh.node_id.index("BOTTOM")] <= 101.0
    assert fm.outflow_volume > 0.0, "the shaft must overflow for this test to mean anything"


def test_a_one_second_pulse_into_a_dry_heading_does_not_read_kilometres_deep():
    """100 m3 in 2 s (peak 100 m3/s) after 10 dry minutes, into a 4 x 3 m heading falling
    1 m over 300 m to an outlet. The step limit took the mean rate over a 30 s step, and the
    shorter step it chose still held the whole pulse, which went into the node's slot: the
    heading read 39,644 m deep at most while 0.09 m at every report. Now the step shrinks
    until what arrives fits, and the peak depth does not depend on the report interval (to
    5 %: where the steps fall). 20 m bounds it: the head that drives 100 m3/s out through
    12 m2 of roadway is v^2/2g = 3.5 m over its 3 m roof, with losses."""
    m = Mine("pulse", source="<test pulse>")
    m.nodes += [Node("FACE", 0.0, 0.0, 1.0), Node("OUT", 300.0, 0.0, 0.0, "outlet")]
    m.roadways.append(Roadway("DRIFT", "FACE", "OUT", RECT, manning_n=0.02))
    m.inrushes.append(Inrush("FACE", Hydrograph("table", times=np.array([0.0, 600.0, 601.0, 602.0]),
                                                rates=np.array([0.0, 0.0, 100.0, 0.0]))))
    peaks = []
    for report in (1.0, 60.0, 300.0):
        fm, res = _run_and_check(m, 1800.0, report, limiter="van-leer")
        peaks.append(float(res.summary.max_water_depth[res.mesh.node_id.index("FACE")]))
    assert max(peaks) < 20.0, peaks
    assert max(peaks) == pytest.approx(min(peaks), rel=0.05), peaks


def test_water_falling_down_a_300_m_shaft_into_a_dry_roadway(limiter):
    m = Mine("shaft", source="<test shaft>")
    m.nodes += [Node("TOP", 0, 0, 300.0), Node("BOT", 0, 0, 0.0), Node("E", 500.0, 0, -1.0, "outlet")]
    m.roadways += [Roadway("SH", "BOT", "TOP", CrossSection("circle", 5.0, 5.0), manning_n=0.015),
                   Roadway("R", "BOT", "E", ARCH, manning_n=0.025)]
    m.inrushes.append(Inrush("TOP", Hydrograph("constant", rate=2.0)))
    fm, res = _run_and_check(m, 1800.0, limiter=limiter)
    ids = res.mesh.node_id
    assert res.summary.arrival_time[ids.index("BOT")] < 300.0
    assert np.isfinite(res.summary.arrival_time[ids.index("E")])
    # the shaft does not fill: the water cascades through it
    assert res.series("node_level")[-1, ids.index("BOT")] < 5.0


def test_water_rising_up_a_shaft_into_the_dry_junction_of_the_level_above():
    """10 m^3/s into a generated 100-roadway mine (seed 2) fills its lower level and rises
    up the shaft to the junction of the level above at about 2 h. That dry junction held a
    rounding residue of water (2e-14 m^3), and the level solver cycled between its floor,
    where the plan area was taken as 0, and 2e-5 m above it, where it is the shaft's
    16 m^2: the forecast stopped at t = 7225.5 s. With the floor's own plan area at the
    floor the solve converges and the water runs on out of the adit."""
    m = synthetic(100, seed=2)
    for r in m.inrushes:
        r.hydrograph = Hydrograph("constant", rate=10.0)
    # 12.5 m cells, reported every 10 minutes: the step sequence that met the cycle
    fm = FloodModel(m, Scenario(duration=4 * 3600.0, report_interval=600.0), Settings(dx=12.5))
    for t in np.arange(600.0, 9000.0 + 1.0, 600.0):
        fm.advance_to(float(t))
    assert np.all(np.isfinite(fm.eta)) and np.all(fm.V >= 0.0)
    assert abs(fm.mass_balance_error()) <= 1e-10 * fm.inflow_volume
    # the level above is reached through its shaft junction, and water leaves the mine
    ids = [nd.id for nd in m.nodes]
    assert np.isfinite(fm.summary().arrival_time[ids.index("L1_SHAFT")])
    assert fm.outflow_volume > 0.0


@pytest.mark.parametrize("q, dx", [(1.0, 12.0), (5.0, 12.0), (1.0, 5.0), (0.2, 25.0)])
def test_a_shaft_filling_from_below_rises_at_q_over_its_area_and_spills_over_its_collar(q, dx):
    """Q into the foot of a dry 53 m, 4 m circular shaft whose collar is a shaft top. A
    shaft face opened only once the level stood over it, so each step that filled the
    volume below past its top ran on into its pressure slot: 922 m of head at the first
    cell top, then surges of 1-95 km, and the collar's weir, linearised about those heads,
    drew 40,000 m^3 in from the surface over 700 s of a 700 m^3 inrush, with the balance
    still closing (it counts what crossed the boundary). Now a step ends when the rising
    water stands 1 cm over the face it rises to (kernels._shaft_fill_dt)."""
    m = Mine("shaft", source="<test shaft>")
    m.nodes += [Node("TOP", 0.0, 0.0, 53.0, "shaft_top"), Node("A", 0.0, 0.0, 0.0)]
    m.roadways += [Roadway("SH", "A", "TOP", CrossSection("circle", 4.0, 4.0), manning_n=0.02)]
    m.inrushes.append(Inrush("A", Hydrograph("constant", rate=q)))
    area = math.pi * 4.0
    t_half = 0.5 * 53.0 * area / q          # the level halfway up the shaft
    fm = FloodModel(m, Scenario(duration=2 * t_half, report_interval=t_half / 20), Settings(dx=dx))
    peak = 0.0
    for t in np.linspace(t_half / 20, 2 * t_half, 40):
        fm.advance_to(float(t))
        peak = max(peak, float(fm.node_level()[1]))
        if t <= t_half + 1e-9:
            # still water rising: its volume over the shaft's area, less what the full
            # cells below store in their pressure slot under the head above them
            # (g H / a^2 = 5e-4 of their volume at 53 m and a = 1000 m/s)
            assert fm.node_level()[1] == pytest.approx(q * t / area, rel=1e-3)
            assert fm.outflow_volume == 0.0
    # nothing comes in from the surface: the inflow is the inrush's, and the rest is stored
    assert fm.inflow_volume == pytest.approx(2 * t_half * q, rel=1e-12)
    assert abs(fm.mass_balance_error()) <= 1e-10 * fm.inflow_volume
    # the level never stood more than a weir's head over the 53 m collar (5 m: a weir of
    # the shaft's 12.6 m rim passes 5 m^3/s at ~0.3 m)
    assert peak <= 53.0 + 5.0, peak
    # the water spills over the collar before the shaft is full by the top node's half
    # segment, which the free outfall does not store: no more than that volume out early
    half_segment = area * (53.0 - fm.net.fz[-1])
    assert fm.outflow_volume <= half_segment + 1e-6
    assert fm.outflow_volume > 0.0


@pytest.mark.parametrize("report_s", [2.0, 600.0])
def test_a_dry_inrush_node_does_not_store_water_behind_its_shut_roadways(report_s):
    """The demo's 2 m^3/s inrush into its dry heading face. A roadway opens at the start of
    a step once the water at its end stands over its invert, so a first step of 25 s (the
    10-minute reports allow it) stored 21 m^3 in the face node and let it go as a dam
    break: 13.6 m^3/s in the face roadway. The first steps now fill the node only to just
    over its lowest roadway end. No roadway carries more than the inflow over the first
    10 minutes, whatever the reporting (5 %: the front's own steepening)."""
    import mines
    m = mines.load("demo")
    q_in = m.inrushes[0].hydrograph.rate
    fm = FloodModel(m, Scenario(duration=600.0, report_interval=report_s), Settings())
    fm.run()
    assert float(np.max(fm.summary().max_discharge)) <= 1.05 * q_in


def test_a_level_floor_spreads_the_first_water_over_its_whole_plan_area():
    """dV/deta at the floor of a vertical shaft piece, a chamber and a level rectangular
    cell is the plan area just above it (the right-hand derivative), and V is 0 there:
    the first water over a level floor spreads over all of it."""
    from floodnet.geometry import part_volume_and_area, storage_volume_and_area
    from floodnet.network import BOX, CELL, SHAFT
    from mines import sections
    circ, rect = sections.CIRCLE, sections.RECTANGLE
    z0 = 118.49241666666666
    shaft = part_volume_and_area(SHAFT, z0, z0 + 6.0, 6.0, 4.5, circ, 4.5, 0.0, 0.0, z0)
    assert shaft == (0.0, pytest.approx(math.pi * 4.5 ** 2 / 4, rel=1e-12))
    box = part_volume_and_area(BOX, z0, z0, 50.0, 3.0, rect, 0.0, 0.0, 0.0, z0)
    assert box == (0.0, 50.0)
    cell = part_volume_and_area(CELL, z0, z0, 12.5, 3.0, rect, 4.0, 0.0, 0.0, z0)
    assert cell == (0.0, 50.0)
    sump = storage_volume_and_area(np.array([0.0, 30.0]), np.array([80.0, 80.0]), 0, 2, 0.0, 0.0)
    assert sump == (0.0, 80.0)
    # and below the floor nothing
    assert part_volume_and_area(SHAFT, z0, z0 + 6.0, 6.0, 4.5, circ, 4.5, 0.0, 0.0, z0 - 1e-9) == (0.0, 0.0)


def test_fifty_roadways_meeting_at_one_node(limiter):
    m = Mine("star", source="<test star>")
    m.nodes.append(Node("C", 0.0, 0.0, 0.0))
    for k in range(50):
        a = 2 * math.pi * k / 50
        m.nodes.append(Node(f"E{k}", 150 * math.cos(a), 150 * math.sin(a), -0.02 * k))
        m.roadways.append(Roadway(f"R{k}", "C", f"E{k}", RECT, manning_n=0.025))
    m.inrushes.append(Inrush("C", Hydrograph("constant", rate=5.0)))
    fm, res = _run_and_check(m, 3600.0, limiter=limiter)
    # every arm is reached, the lower ones (larger k) first on average
    arr = res.summary.arrival_time[1:]
    assert np.all(np.isfinite(arr))
    assert np.mean(arr[25:]) <= np.mean(arr[:25])


def test_a_one_millimetre_film(limiter):
    # 2e-4 m3/s on a 1 % slope in a 4 m roadway: Manning normal depth about 1 mm
    m = straight(length=200.0, slope=0.01, width=4.0, height=3.0, n=0.02, inflow=2e-4, outlet=True, pieces=2)
    fm, res = _run_and_check(m, 3 * 3600.0, limiter=limiter)
    d = res.series("node_depth")[-1, res.mesh.node_id.index("J1")]
    assert 0.0005 < d < 0.003
    # the film creeps at about 5 cm/s, so it reaches the outlet after roughly an hour
    # and then drains there at the inflow rate: over 3 h, more than half has left
    assert fm.outflow_volume > 0.5 * fm.inflow_volume


def test_a_one_metre_roadway_beside_a_two_kilometre_one(limiter):
    m = Mine("short-long", source="<test short-long>")
    m.nodes += [Node("A", 0, 0, 0.0), Node("B", 1.0, 0, -0.001), Node("C", 2001.0, 0, -4.0, "outlet")]
    m.roadways += [Roadway("SHORT", "A", "B", RECT, manning_n=0.02), Roadway("LONG", "B", "C", RECT, manning_n=0.02)]
    m.inrushes.append(Inrush("A", Hydrograph("constant", rate=1.0)))
    fm, res = _run_and_check(m, 7200.0, limiter=limiter)
    assert np.isfinite(res.summary.arrival_time[res.mesh.node_id.index("C")])
    # the short roadway must not force tiny steps: the run takes a sensible number of them
    assert fm.steps < 20000


def _sump_with_pump():
    """0.1 m3/s into a 50 m2 sump whose pump lifts 0.25 m3/s between 2 m (on) and 0.5 m (off)."""
    m = Mine("pump", source="<test pump>")
    m.nodes += [Node("A", 0, 0, 0.0), Node("S", 100, 0, -3.0, "storage",
                                           storage=StorageCurve(np.array([0.0, 4.0]), np.array([50.0, 50.0])))]
    m.roadways.append(Roadway("R", "A", "S", RECT, manning_n=0.02))
    m.pumps.append(Pump("P", "S", None, np.array([[0.0, 0.25], [100.0, 0.2]]), on_depth=2.0, off_depth=0.5))
    m.inrushes.append(Inrush("A", Hydrograph("constant", rate=0.1)))
    return m


def test_a_pump_switching_on_and_off(limiter):
    # 0.1 m3/s into a sump whose pump lifts 0.25 m3/s between 2 m (on) and 0.5 m (off)
    m = _sump_with_pump()
    fm, res = _run_and_check(m, 6 * 3600.0, report=60.0, limiter=limiter)
    depth = res.series("node_depth")[:, res.mesh.node_id.index("S")]
    # the sump cycles between the pump's levels: several crossings of both
    late = depth[len(depth) // 3:]
    ups = np.sum((late[1:] > 1.5) & (late[:-1] <= 1.5))
    assert ups >= 3
    assert late.max() <= 2.3 and late.min() >= 0.3
    assert fm.outflow_volume > 0.5 * fm.inflow_volume


def test_inflow_stopping_and_the_network_draining_to_dry(limiter):
    m = straight(length=600.0, slope=0.02, width=4.0, height=3.0, n=0.025, outlet=True, pieces=3)
    m.inrushes.append(Inrush("A", Hydrograph("constant", rate=3.0, stop_time=600.0)))
    fm, res = _run_and_check(m, 6 * 3600.0, limiter=limiter)
    # a monotone slope to a free outfall holds nothing once the inflow has stopped;
    # what remains after 6 h is a film of less than 1 % of the inflow
    assert fm.storage_volume() < 0.01 * fm.inflow_volume
    assert res.series("node_depth")[-1].max() < 0.01


def test_a_pump_that_fails_stays_off_and_the_sump_fills(limiter):
    # the sump of the switching test; its pump fails after 2 h: from then on nothing is
    # pumped, nothing else leaves (no outlet), so the mine stores all that flows in
    m = _sump_with_pump()
    fm = FloodModel(m, Scenario(duration=4 * 3600.0, report_interval=600.0), Settings(limiter=limiter))
    fm.advance_to(7200.0)
    pumped = fm.outflow_volume
    assert pumped > 0.0, "the pump must have run before it fails for this test to mean anything"
    stored = fm.storage_volume()
    fm.fail_pump("P")
    fm.advance_to(4 * 3600.0)
    # nothing more leaves the mine, and the 720 m3 that came in since is stored (the
    # balance closes to rounding, ~1e-12 m3 here; 1e-6 m3 leaves room for summation order)
    assert fm.outflow_volume == pumped
    assert abs((fm.storage_volume() - stored) - 0.1 * (4 * 3600.0 - 7200.0)) <= 1e-6
    with pytest.raises(Exception, match="pump 'Q' is not in this run"):
        fm.fail_pump("Q")
