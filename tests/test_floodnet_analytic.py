"""The network solver against exact solutions: dam breaks, uniform flow, a filling dip,
a roadway that fills to its roof."""
import math

import numpy as np
import pytest

from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Pump, Roadway
from floodnet.model import FloodModel, Scenario, Settings
from mines.errors import MineError

from floodnet_cases import dip, exact_dip_volume, ritter_depth, stoker_depth, straight


def _dam_break_error(dx, h1, limiter="van-leer"):
    """L1 depth error (m^2) of a 1 m dam break at x = 1000 m in a 2 km frictionless
    horizontal roadway after 100 s (waves stay 300 m clear of the ends)."""
    m = straight(length=2000.0, width=4.0, height=5.0, n=0.0)
    fm = FloodModel(m, Scenario(duration=100, report_interval=100), Settings(dx=dx, wave_courant=0.5, limiter=limiter))
    road, s = fm.cell_chainage()
    cells = road >= 0
    fm.set_levels(cells & (s < 1000.0), 1.0)
    if h1 > 0:
        fm.set_levels(cells & (s >= 1000.0), h1)
    fm.advance_to(100.0)
    depth = np.where(fm.V > 0, fm.eta - fm.net.vz0, 0.0)[cells]
    x = s[cells]
    exact = ritter_depth(x, 100.0, 1.0, 1000.0) if h1 == 0 else stoker_depth(x, 100.0, 1.0, h1, 1000.0)
    assert abs(fm.mass_balance_error()) < 1e-9
    return float(np.sum(np.abs(depth - exact)) * dx)


# L1 errors (m^2) at dx = 20, 10, 5, 2.5 m, default (van Leer) face depth / first-order upwind:
#   Ritter: 29.8, 16.0, 8.6, 4.6 (orders 0.90, 0.89, 0.89) / 42.1, 29.8, 22.9, 19.2 (0.50, 0.38, 0.26)
#   Stoker: 37.7, 27.4, 20.0, 15.8 (orders 0.46, 0.46, 0.33) / 46.3, 35.8, 28.1, 23.9 (0.37, 0.35, 0.23)
# On a dry bed the limited face depth converges at close to first order, as a TVD scheme does at
# a front; the bore of the wet bed stays at about 1/2, set by the first-order momentum advection.
@pytest.mark.parametrize("h1, name, order", [(0.0, "Ritter dry bed", 0.8), (0.1, "Stoker wet bed", 0.4)])
def test_dam_break_converges_to_the_exact_solution(h1, name, order):
    errs = [_dam_break_error(dx, h1) for dx in (20.0, 10.0, 5.0)]
    orders = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    # the measured orders less 0.06-0.1 (the order a halving shows moves by a few hundredths
    # with the position of the front within its cell), and a small error at 5 m cells: 3 % of
    # the 1000 m^2 of water released (measured 0.9 % and 2.0 %)
    assert all(o >= order for o in orders), (name, errs, orders)
    assert errs[-1] <= 0.03 * 1000.0, (name, errs)


def test_limited_face_depth_cuts_the_dry_bed_front_error_of_first_order_upwinding():
    # the reason for the limiter: at 5 m cells the Ritter front's L1 error is 8.6 m^2 against
    # 22.9 m^2 first order; demand at least a halving
    assert _dam_break_error(5.0, 0.0) < 0.5 * _dam_break_error(5.0, 0.0, limiter="upwind")


def test_a_face_depth_option_that_does_not_exist_is_refused_with_the_choices():
    with pytest.raises(MineError, match="upwind, minmod, van-leer"):
        FloodModel(straight(length=100.0), Scenario(duration=10), Settings(limiter="superbee"))


def test_steady_uniform_flow_has_manning_normal_depth():
    # 2 m3/s down a 4 m wide rectangular roadway at 0.5 % slope, n = 0.02: far from both
    # ends the flow is uniform, Q = A R^(2/3) S^(1/2) / n
    q, w, slope, n = 2.0, 4.0, 0.005, 0.02
    m = straight(length=3000.0, slope=slope, width=w, height=4.0, n=n, inflow=q, outlet=True)
    fm = FloodModel(m, Scenario(duration=4 * 3600, report_interval=3600), Settings(dx=20.0))
    fm.run()
    lo, hi = 0.0, 4.0
    for _ in range(100):
        y = 0.5 * (lo + hi)
        qq = w * y * (w * y / (w + 2 * y)) ** (2 / 3) * math.sqrt(slope) / n
        lo, hi = (y, hi) if qq < q else (lo, y)
    yn = 0.5 * (lo + hi)
    road, s = fm.cell_chainage()
    mid = np.nonzero((road == 0) & (np.abs(s - 1500.0) < 15.0))[0][0]
    bed_mid = 0.5 * (fm.net.vz0[mid] + fm.net.pz1[fm.net.vp0[mid]])
    y_model = fm.eta[mid] - bed_mid
    # 0.5 %: the tolerance; the scheme's steady state balances friction against
    # the level gradient exactly, so only the discretisation of the slope remains
    assert abs(y_model - yn) <= 0.005 * yn, (y_model, yn)
    # and the discharge there is the inflow
    f_mid = fm.net.r_face0[0] + int(np.argmin(np.abs(fm.net.fz[fm.net.r_face0[0]:fm.net.r_face0[0] + 150]
                                                         - fm.net.fz[fm.net.r_face0[0]] + slope * 1500.0)))
    assert abs(fm.Q[f_mid] - q) <= 1e-3 * q


@pytest.mark.parametrize("slope", [0.01, 0.02, 0.05])
def test_a_stream_down_a_slope_keeps_its_normal_depth_through_a_junction_and_at_its_head(slope):
    # 0.5 m3/s down 120 m of a 3.6 m roadway (n = 0.03) cut into two roadways at a junction
    # halfway, fed at its head node: mild (1 %), near critical (2 %: normal 0.1239 m, critical
    # 0.1253 m) and steep (5 %). Past the head the flow is uniform, so every cell's mean depth,
    # the junction's depth and the head node's depth are Manning's normal depth. A node holds
    # the half segments of its roadways at one level; where its faces took the water over
    # their invert from that level, a stream running down past a node met 20 % (2 %) to 40 %
    # (5 %) too much face area there, and the junction read 3.0 / 4.9 / 12.5 % deep and its
    # head node 4.0 / 6.5 / 12.8 % at 5 m cells (commit 77ad401). With the mean depth of its
    # half segment (kernels.node_face_depth) they are within 0.04 % at 5 and 2.5 m cells;
    # 0.5 % is the uniform-flow test's tolerance.
    # At 2.5 m cells and finer the head node reads deeper again (+3 % at 2 %, 2.5 m cells):
    # the water of the inflow arrives at rest, and at a dead end a stream fed from rest is
    # deeper than its normal depth (its momentum is built over the first metres), which
    # cells shorter than that begin to resolve; docs/floodnet.md.
    from floodnet.geometry import normal_depth
    from mines import sections
    q = 0.5
    yn = normal_depth(sections.RECTANGLE, 3.6, 3.0, 0.0, 0.03, slope, q)
    for dx in (5.0, 2.5):
        m = straight(length=120.0, slope=slope, width=3.6, height=3.0, n=0.03, inflow=q, outlet=True, pieces=2)
        fm = FloodModel(m, Scenario(duration=600.0, report_interval=600.0), Settings(dx=dx))
        fm.advance_to(600.0)
        net = fm.net
        depth = fm.node_depth()
        ids = [n.id for n in m.nodes]
        assert depth[ids.index("J1")] == pytest.approx(yn, rel=0.005), (dx, depth[ids.index("J1")], yn)
        if dx == 5.0:
            assert depth[ids.index("A")] == pytest.approx(yn, rel=0.005), (depth[ids.index("A")], yn)
        for rd in range(2):
            c0, n = int(net.r_cell0[rd]), int(net.r_ncell[rd])
            seg = 60.0 * math.hypot(1.0, slope) / (n + 1)
            y = fm.V[c0:c0 + n] / (seg * 3.6)
            # past the head's first 10 m (above); the last 15 m of the second roadway are drawn
            # down to the free outfall on a mild slope
            keep = slice(int(10.0 / seg), n) if rd == 0 else slice(0, n - int(15.0 / seg))
            assert np.allclose(y[keep], yn, rtol=0.005), (dx, rd, y / yn - 1.0)


def _handed_over_stream(speed, dx, reversed_roadway):
    """1 m3/s handed over at node A of a level 40 m, 3.6 m roadway (n = 0.005: the
    momentum balance below neglects friction) held at 0.4 m by its outlet B, with
    ``speed`` (m/s into the roadway; None: no momentum); steady after 300 s."""
    m = Mine(name="handed_over_stream", source="handed_over_stream")
    m.nodes = [Node("A", 0, 0, 0.0), Node("B", 40, 0, 0.0, "outlet", outlet="fixed", fixed_level=0.4)]
    ends = ("B", "A") if reversed_roadway else ("A", "B")
    m.roadways = [Roadway("R", *ends, CrossSection("rectangle", 3.6, 3.0), manning_n=0.005)]
    fm = FloodModel(m, Scenario(duration=300.0, report_interval=300.0), Settings(dx=dx), exchange_nodes=["A"])
    fm.set_inflow_rate("A", 1.0, speed)
    fm.advance_to(300.0)
    road, s = fm.cell_chainage()
    s_from_a = 40.0 - s if reversed_roadway else s
    y = (fm.eta - fm.net.vz0)[(road >= 0) & (np.abs(s_from_a - 10.0) < 0.5 * dx + 1e-9)][0]
    return fm, float(fm.node_depth()[0]), float(y)


@pytest.mark.parametrize("reversed_roadway", [False, True])
def test_water_handed_over_with_its_speed_brings_its_momentum_into_the_roadway(reversed_roadway):
    # A coupled patch hands the network its outlet's water with the speed it crossed at
    # (FloodModel.set_inflow_rate(..., speed)). Steady, frictionless, over a level floor,
    # momentum is conserved between the node (depth y_s, the water entering at u_in) and
    # the stream 10 m on (depth y2, speed q / y2), q = Q / width:
    #     y_s^2 / 2 + q u_in / g = y2^2 / 2 + q^2 / (g y2)
    # so water handed over at the stream's own speed leaves the node at the stream's depth,
    # and faster water stands shallower at the node (a drowned jet).
    # Measured at 1 and 0.5 m cells, both roadway directions: at the stream's speed the node
    # is within 0.2 % of the stream's depth; at 2 m/s it is 0.275 m against 0.294 m, 6.5 %
    # shallow at every cell size (the network's pressure term takes the face's upwind depth
    # where the exact force takes the mean of the two depths), so 10 %. Beyond about 2.5 m/s
    # no node depth satisfies the network's balance and the jet runs free at the node (0.09 m
    # at 3 m/s, where the balance above says 0.17 m): a patch's outlet water crosses at
    # 0.5-1.5 times the network's speed there (docs/hybrid.md).
    g = 9.81
    q = 1.0 / 3.6
    for dx in (1.0, 0.5):
        fm, y_pool, y2_pool = _handed_over_stream(None, dx, reversed_roadway)
        # without a speed the node's pool passes the face's own speed on: the stream's depth
        assert y_pool == pytest.approx(y2_pool, rel=0.01), (dx, y_pool, y2_pool)
        fm, y_s, y2 = _handed_over_stream(q / 0.4, dx, reversed_roadway)
        assert y_s == pytest.approx(y2, rel=0.005), (dx, y_s, y2)
        fm, y_s, y2 = _handed_over_stream(2.0, dx, reversed_roadway)
        y_exact = math.sqrt(y2 ** 2 + 2.0 * q * q / (g * y2) - 2.0 * q * 2.0 / g)
        assert y_s == pytest.approx(y_exact, rel=0.10), (dx, y_s, y_exact)
        assert y_s < 0.8 * y2, (dx, y_s, y2)    # the momentum brought in is not lost: 27 % shallower exactly
        # every cubic metre handed over is in the roadway or has left it, to rounding
        assert abs(fm.mass_balance_error()) <= 1e-12 * fm.inflow_volume


def test_a_handed_over_speed_must_be_a_finite_speed_of_water_entering_one_roadway():
    m = straight(length=100.0, pieces=2)
    fm = FloodModel(m, Scenario(duration=10), Settings(), exchange_nodes=["A", "J1"])
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(MineError, match="inflow speed at 'A'"):
            fm.set_inflow_rate("A", 1.0, bad)
    # a junction has two roadways to enter: the speed has no one direction there
    with pytest.raises(MineError, match="needs one open roadway there to enter, not 2 .R1, R2."):
        fm.set_inflow_rate("J1", 1.0, 1.0)
    fm.close_roadways(["R1"])
    fm.set_inflow_rate("J1", 1.0, 1.0)
    # an outflow (or no speed) hands over no momentum
    fm.set_inflow_rate("J1", -0.5, 1.0)
    assert math.isnan(fm._node_uin[1])


def test_the_backwater_reference_is_critical_at_the_brink_and_normal_far_upstream():
    # floodnet.geometry.backwater_depth, the steady 1D reference of benchmarks/hybrid_study.py:
    # 1 m3/s in a 3.6 m rectangle, n = 0.03. At the brink the critical depth (q^2 = g y^3 per
    # unit width); far up a mild slope the normal depth (to 0.1 %: the M2 curve approaches it
    # exponentially); on a steep slope the outfall controls nothing upstream: normal depth
    from floodnet.geometry import backwater_depth, normal_depth
    from mines import sections
    R = sections.RECTANGLE
    q, w = 1.0, 3.6
    yc = (q * q / (9.81 * w * w)) ** (1.0 / 3.0)
    assert backwater_depth(R, w, 3.0, 0.0, 0.03, 0.002, q, 0.0) == pytest.approx(yc, rel=1e-6)
    yn = normal_depth(R, w, 3.0, 0.0, 0.03, 0.002, q)
    assert backwater_depth(R, w, 3.0, 0.0, 0.03, 0.002, q, 2000.0) == pytest.approx(yn, rel=1e-3)
    profile = [backwater_depth(R, w, 3.0, 0.0, 0.03, 0.002, q, x) for x in (1.0, 5.0, 20.0, 100.0)]
    assert all(yc < a < b < yn for a, b in zip(profile, profile[1:]))
    yn_steep = normal_depth(R, w, 3.0, 0.0, 0.03, 0.05, q)
    assert yn_steep < yc
    assert backwater_depth(R, w, 3.0, 0.0, 0.03, 0.05, q, 10.0) == yn_steep


@pytest.mark.parametrize("slope", [0.0, 0.002, 0.005])
def test_steady_drawdown_to_a_free_outfall_converges_to_the_backwater_curve(slope):
    # 1 m3/s down 100 m (60 m when level) of a 3.6 m roadway to a free outfall, n = 0.03: the
    # cells' mean depths at 5, 20 and 40 m from the outfall against the gradually-varied-flow
    # profile from the critical depth at the brink. Measured (level floor / 0.2 % / 0.5 %) at
    # 5 m above the outfall: 5 m cells -1.4 / -1.1 / -0.7 %, 1 m cells -1.4 / -1.3 / -1.2 %,
    # 0.25 m cells -0.8 / -0.7 / -0.6 %; no point is off by more than 2.0 % at 5 m cells.
    # Before the brink's energy equation (geometry.brink_discharge) the 5 m cells read -30 %
    # at 5 m (critical depth at the last cell's centre), and before friction was linearised
    # about the speed reached (kernels._momentum_coefficients) the profile drifted up to +5 %
    # as the cells were refined. 2.5 % at 5 m cells and 1.5 % at 1 m cells bound those
    # measurements with room for rounding; the error must shrink from 1 m to 0.25 m cells
    from floodnet.geometry import backwater_depth
    from mines import sections
    length = 60.0 if slope == 0.0 else 100.0

    def errors(dx):
        m = straight(length=length, slope=slope, width=3.6, height=3.0, n=0.03, inflow=1.0, outlet=True)
        fm = FloodModel(m, Scenario(duration=1200.0, report_interval=1200.0), Settings(dx=dx))
        fm.advance_to(1200.0)
        assert abs(fm.mass_balance_error()) <= 1e-10 * fm.inflow_volume
        net = fm.net
        n = int(net.r_ncell[0])
        seg = length / (n + 1)
        y = fm.V[net.n_nodes:net.n_nodes + n] / (seg * 3.6)
        got = np.interp([length - d for d in (5.0, 20.0, 40.0)], np.arange(1, n + 1) * seg, y)
        exact = np.array([backwater_depth(sections.RECTANGLE, 3.6, 3.0, 0.0, 0.03, slope, 1.0, d)
                          for d in (5.0, 20.0, 40.0)])
        return got / exact - 1.0

    coarse, fine, finest = errors(5.0), errors(1.0), errors(0.25)
    assert np.all(np.abs(coarse) < 0.025), coarse
    assert np.all(np.abs(fine) < 0.015), fine
    assert abs(finest[0]) < abs(fine[0]), (finest, fine)


@pytest.mark.parametrize("q", [0.02, 0.2, 1.0, 5.0])
def test_the_brink_rule_puts_the_approaching_water_on_the_drawdown_curve(q):
    # geometry.brink_discharge at the face of a roadway's last cell: where the water a reach
    # upstream of a free brink stands at the exact gradually-varied-flow depth (the brink
    # critical), the rule must pass about q. Measured as the approaching depth at which it
    # passes exactly q, against the exact one, over rectangular, arched and circular
    # roadways, floors from -0.2 % to +0.6 % and reaches of 1-12 m: -5.7 / +3.4 % for
    # 0.2-5 m3/s, -12 / +10 % for 0.02 m3/s films (a film's drawdown is steep and short, and
    # one representative friction depth over the reach fits it least). The old rule, critical
    # flow for the cell's own energy, put the critical depth at the cell: -12 to -62 % in a
    # rectangle over 0.2-3 m3/s and these reaches
    from floodnet.geometry import backwater_depth, brink_discharge, critical_depth, normal_depth
    from mines import sections
    bound = 0.13 if q < 0.1 else 0.06
    shapes = [(sections.RECTANGLE, 3.6, 3.0, 0.0), (sections.ARCH, 4.0, 3.5, 1.0), (sections.CIRCLE, 3.0, 3.0, 0.0)]
    for shape, w, h, top in shapes:
        yc = critical_depth(shape, w, h, top, q)
        for slope in (-0.002, 0.0, 0.001, 0.003, 0.006):
            if slope > 0.0 and normal_depth(shape, w, h, top, 0.03, slope, q) <= yc:
                continue   # steep: the brink controls nothing upstream
            for reach in (1.0, 2.0, 5.0, 12.0):
                exact = backwater_depth(shape, w, h, top, 0.03, slope, q, reach)
                lo, hi = yc, h
                for _ in range(60):
                    y = 0.5 * (lo + hi)
                    qb, _ = brink_discharge(shape, w, h, top, 0.03, y, y + slope * reach, reach)
                    lo, hi = (lo, y) if (qb < 0.0 or qb > q) else (y, hi)
                got = 0.5 * (lo + hi)
                assert abs(got / exact - 1.0) < bound, (shape, slope, reach, got, exact)


def test_the_brink_rule_passes_supercritical_water_at_its_normal_flow():
    # where the floor falls to the brink more steeply than critical flow's friction slope the
    # brink controls nothing upstream: the water leaves as the uniform flow of its depth, so
    # a steep roadway's last cell holds the normal depth. Measured (100 m, 3.6 m wide,
    # n = 0.03, 5 m and 2 m cells): 3 % and 1 m3/s 0.1679 m against yn 0.1678 m, 5 % 0.1435
    # against 0.1433, 3 % and 3 m3/s 0.3354 against 0.3352. Handing on the last step's inflow
    # instead left the depth free: 0.055-0.096 m, 40-72 % under yn (a review's finding);
    # 0.5 % covers the last cell's few-mm drawdown into the brink
    from floodnet.geometry import normal_depth
    from mines import sections
    for slope, q in ((0.03, 1.0), (0.05, 1.0), (0.03, 3.0)):
        m = straight(length=100.0, slope=slope, width=3.6, height=3.0, n=0.03, inflow=q, outlet=True)
        fm = FloodModel(m, Scenario(duration=600.0, report_interval=600.0), Settings(dx=5.0))
        fm.advance_to(600.0)
        net = fm.net
        n = int(net.r_ncell[0])
        last = fm.V[net.n_nodes + n - 1] / (100.0 / (n + 1) * 3.6)
        yn = normal_depth(sections.RECTANGLE, 3.6, 3.0, 0.0, 0.03, slope, q)
        assert last == pytest.approx(yn, rel=0.005), (slope, q, last, yn)


def test_the_brink_rules_level_coefficient_is_its_change_with_the_level():
    # the implicit outfall is linearised in the approaching level: depth and head rise
    # together. 1 % against the change over 1 cm of a 1 m deep pool (the curve barely bends
    # over a centimetre); the head alone gave 53.7 m2/s against the true 15.2 (a review)
    from floodnet.geometry import brink_discharge
    from mines import sections
    R = sections.RECTANGLE
    q1, dq1 = brink_discharge(R, 3.6, 3.0, 0.0, 0.03, 1.0, 1.0, 1.0)
    q2, _ = brink_discharge(R, 3.6, 3.0, 0.0, 0.03, 1.01, 1.01, 1.0)
    assert 0.0 < q1 < q2
    assert dq1 == pytest.approx((q2 - q1) / 0.01, rel=0.01)
    # at the crown of a circle or an arch the top width vanishes: the rule stays finite
    for shape, w, h, top in ((sections.CIRCLE, 3.0, 3.0, 0.0), (sections.ARCH, 4.0, 3.5, 1.0)):
        q, dq = brink_discharge(shape, w, h, top, 0.03, h, h + 0.02, 5.0)
        assert np.isfinite(q) and q > 0.0 and np.isfinite(dq) and dq >= 0.0


def test_filling_dip_follows_its_exact_volume_level_relation():
    # a dead-end dip (no outlet) filled in four 10-minute pulses of 0.05 m3/s, each
    # followed by 10 minutes without inflow, so that at the end of each pause the water
    # is near rest in the pool (the film running down the arm, ~4 m3 while it flows, has
    # drained into it); the level must then be where the exact volume below it equals
    # the inflow so far
    depth, half, w, h, q = 3.0, 60.0, 3.6, 3.0, 0.05
    m = dip(depth=depth, half_length=half, width=w, height=h, inflow=0.0)
    rows = []
    for k in range(4):
        t0 = 1200.0 * k
        rows += [[t0 + 1.0, q], [t0 + 600.0, q], [t0 + 601.0, 0.0], [t0 + 1200.0, 0.0]]
    rows = [[0.0, 0.0]] + rows
    table = np.array(rows)
    m.inrushes.append(Inrush("A", Hydrograph("table", times=table[:, 0], rates=table[:, 1])))
    fm = FloodModel(m, Scenario(duration=4800, report_interval=1200), Settings(dx=5.0))
    res = fm.run()
    d = res.mesh.node_id.index("D")
    assert abs(fm.mass_balance_error()) <= 1e-10 * fm.inflow_volume
    for k, t in enumerate(res.times[1:], start=1):
        stored = m.inrushes[0].hydrograph.volume(0.0, t)
        lo, hi = -depth, 0.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if exact_dip_volume(mid, depth, half, w, h) < stored else (lo, mid)
        exact_level = 0.5 * (lo + hi)
        lev = res.series("node_level")[k, d]
        # 1 % of the pool depth, as the issue asks: the cells' volumes are exact integrals
        # of the sloping section, so what remains is the water still dribbling down
        assert abs(lev - exact_level) <= 0.01 * (exact_level + depth), (t, lev, exact_level)


def _riser_mine(inflow):
    """A 200 m horizontal roadway, 3 m high, dead-ended at E, fed at A where a vertical
    shaft rises 30 m to the surface."""
    m = Mine("riser", source="<test riser>")
    m.nodes += [Node("TOP", 0.0, 0.0, 30.0, "shaft_top"), Node("A", 0.0, 0.0, 0.0), Node("E", 200.0, 0.0, 0.0)]
    m.roadways += [Roadway("SH", "A", "TOP", CrossSection("circle", 3.0, 3.0), manning_n=0.015),
                   Roadway("R", "A", "E", CrossSection("rectangle", 3.0, 3.0), manning_n=0.025)]
    m.inrushes.append(Inrush("A", Hydrograph("constant", rate=inflow, stop_time=1800.0)))
    m.pumps.append(Pump("P", "A", None, np.array([[0.0, 1.0]]), on_depth=10.0, off_depth=1.0))
    return m


def test_roadway_fills_to_the_roof_pressurises_and_drains_back():
    fm = FloodModel(_riser_mine(inflow=2.0), Scenario(duration=7200, report_interval=60))
    res = fm.run()
    ids = res.mesh.node_id
    level = res.series("node_level")
    a, e = ids.index("A"), ids.index("E")
    filled = res.series("edge_filled")[:, res.mesh.edge_id.index("R")]
    assert filled.max() == 1.0, "the roadway must run full for this test to mean anything"
    # 3600 m3 in; the roadway holds 1800 m3 and the shaft 7.07 m2 per m: the water stands
    # about 250 m3 / 7.07 m2 = 35 m up... capped by the collar at 30 m, so some spills
    i_peak = int(np.argmax(level[:, a]))
    assert level[i_peak, a] > 10.0
    # at rest in the full roadway the head at its dead end equals the head at A
    # (hydrostatic); 1 cm allows for the slow drift of the draining shaft
    k = int(np.searchsorted(res.times, 1800.0 + 600.0))
    assert abs(level[k, e] - level[k, a]) <= 0.01
    # the pump then draws it down below the roof again: free surface, no blow-up
    assert filled[-1] < 1.0
    assert np.all(np.isfinite(level))
    # no oscillation: once the inflow has stopped the level at A only falls, but for the
    # surge when the pump stops: a sudden stop of dQ = 1 m3/s in a 3 m wide roadway 1 m
    # deep sends back a wave of at most dQ / (w sqrt(g h)) = 0.11 m; nothing larger may
    # swing back
    surge = 1.0 / (3.0 * math.sqrt(9.81 * 1.0))
    after = level[res.times > 1860.0, a]
    assert np.all(np.diff(after) <= surge)
    assert after[-1] <= after[0]
    # the pump stopped at its off depth (1 m) and the water settled flat
    assert abs(level[-1, a] - level[-1, e]) <= 1e-3
    assert 0.95 <= level[-1, a] <= 1.1
    assert abs(fm.mass_balance_error()) <= 1e-10 * fm.inflow_volume
    # the draining full roadway is where the warm-started level solver can fail and must
    # fall back to the cold start (kernels.step); this case exercises that path
    assert res.summary.extra["newton_cold_restarts"] > 0
