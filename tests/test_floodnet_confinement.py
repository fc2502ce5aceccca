"""A mine that fills to the roof: pressurised outflow through a free outlet, and a
forecast that forces water into a mine already full everywhere.

The network holds water above a roadway's roof in a Preissmann slot, whose plan area
(g V_full / a^2 at a 1000 m/s wave speed) is the elastic storage of water and rock: a
metre of head stores about 1e-5 of the roadway's volume. So once no volume has a free
surface, every further cubic metre forced in raises the head by tens of metres. Where the
water can leave, the head settles where the outflow matches the inflow; where it cannot,
the levels that follow are the slot's and the run must say so.
"""
from __future__ import annotations

import math

import pytest

import numpy as np

from floodnet.model import FloodModel, Scenario, Settings
from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway, StorageCurve
from mines.measures import highest_roof, water_capacity
from mines.validate import validate

from floodnet_cases import straight

G = 9.81


def run_to(model, t_end, every):
    t = 0.0
    while t < t_end:
        t = min(t + every, t_end)
        model.advance_to(t)
    return model


def drop_into_sump(inflow, width=4.0, height=1.0, length=100.0, n=0.03) -> Mine:
    """A level roadway from A whose far end opens 20 m above the floor of a large sump B
    (a drop: the roadway's invert offset at B)."""
    m = Mine("drop", source="<test drop>")
    sec = CrossSection("rectangle", width, height)
    m.nodes += [Node("A", 0.0, 0.0, 0.0),
                Node("B", length, 0.0, -20.0, "storage",
                     storage=StorageCurve(np.array([0.0, 30.0]), np.array([1e5, 1e5])))]
    m.roadways.append(Roadway("R1", "A", "B", sec, manning_n=n, offset_to=20.0))
    m.inrushes.append(Inrush("A", Hydrograph("constant", rate=inflow)))
    return m


@pytest.mark.parametrize("brink", ["free outlet", "drop into a sump"])
def test_a_surcharged_roadway_leaves_over_its_brink_like_an_orifice(brink):
    """20 m^3/s through a 4 x 1 m roadway, 100 m long, to a free outlet or over a 20 m
    drop into a sump: the full-bore jet leaves with Q^2 = Qc^2 + 2 g (y - h) A^2 (the
    brink's critical flow at the roof plus what the head over the roof adds), so the
    steady head at the inflow end is the roof, that exit head and Manning's friction over
    the roadway. Before, both brinks passed no more than the full section's critical flow
    (12.5 m^3/s) and pressed the rest into the slot: after 10 minutes 238 m of head at the
    outlet, and 1,206 km above the drop."""
    Q, w, h, L, n = 20.0, 4.0, 1.0, 100.0, 0.03
    m = (straight(length=L, width=w, height=h, n=n, inflow=Q, outlet=True) if brink == "free outlet"
         else drop_into_sump(Q, w, h, L, n))
    model = run_to(FloodModel(m, Scenario(duration=600, report_interval=60), Settings(dx=2.0)), 600.0, 60.0)
    # mass to rounding, whichever rule the brink used
    assert abs(model.mass_balance_error()) <= 1e-12 * model.inflow_volume
    # filling never overshoots into the slot: the highest level the run reports at the
    # inflow end is within 10 % of the steady one (4 % measured for both brinks: the surge
    # as the roadway fills). A drop that switched from its explicit rule only at the roof
    # reported 420 m here for a step.
    assert model.summary().max_water_depth[0] <= 1.1 * float(model.node_level()[0])
    A, R = w * h, w * h / (2 * (w + h))
    qc = A * math.sqrt(G * h)                          # critical flow of the full rectangle, E = 1.5 h
    exit_head = h + (Q * Q - qc * qc) / (2 * G * A * A)
    friction = n * n * (Q / A) ** 2 / R ** (4 / 3) * L
    level_a = float(model.node_level()[0])
    # steady: the brink passes the inflow (to 0.1 %, the last minutes' storage change)
    assert model.Q[-1] == pytest.approx(Q, rel=1e-3)
    # 3 %: the drop's rule takes the last cell's level, so the 2 m between that cell's centre
    # and the brink carry no friction (2 % of the roadway's 9.4 m of head); the free outlet's
    # brink rule charges them (measured 9.42 m against 9.41 m; 9.26 m before it did)
    assert level_a == pytest.approx(exit_head + friction, rel=0.03)
    assert model.summary().extra["warnings"] == []


@pytest.mark.parametrize("shape, q", [("circle", 40.0), ("arch", 60.0)])
def test_a_round_roadway_running_full_into_a_free_outfall_leaves_full(shape, q):
    # a circle's or an arch's top width vanishes at the crown, and with it the critical
    # energy the brink rule divides by: a 3 m circle passing 40 m3/s (an arch, 60 m3/s) into
    # a free outfall stopped with a ZeroDivisionError (a review). It must run, fill, and
    # balance to rounding
    m = straight(length=60.0, width=3.0, height=3.0, n=0.03, shape=shape, inflow=q, outlet=True)
    model = run_to(FloodModel(m, Scenario(duration=300, report_interval=60)), 300.0, 60.0)
    assert np.all(np.isfinite(model.eta))
    assert model.node_level()[0] > 3.0, "the roadway must run full for this to mean anything"
    assert abs(model.mass_balance_error()) <= 1e-10 * model.inflow_volume


def test_a_pressurised_outlet_is_continuous_with_the_free_surface_rule():
    """The steady head at the inflow end rises smoothly through the discharge at which the
    roadway starts to run full (about 12.5 m^3/s): no jump where the rule changes."""
    levels = []
    flows = [10.0, 11.5, 12.5, 13.5, 15.0]
    for q in flows:
        m = straight(length=100.0, width=4.0, height=1.0, n=0.03, inflow=q, outlet=True)
        model = run_to(FloodModel(m, Scenario(duration=600, report_interval=60)), 600.0, 60.0)
        levels.append(float(model.node_level()[0]))
    slopes = [(b - a) / (qb - qa) for a, b, qa, qb in zip(levels, levels[1:], flows, flows[1:])]
    # head rises with discharge, and no step is more than twice as steep as its neighbour
    # (the friction head alone grows like Q^2: neighbouring slopes differ by ~10-20 %)
    assert all(s > 0 for s in slopes)
    assert max(b / a for a, b in zip(slopes, slopes[1:])) < 2.0


def test_a_mine_with_no_way_out_is_named_with_what_it_holds():
    """A closed heading (no outlet, shaft top or pump) gets a warning on reading, with its
    capacity: 4 x 3 m over 100 m is 1,200 m^3."""
    m = straight(length=100.0, width=4.0, height=3.0, n=0.03, inflow=1.0)
    assert water_capacity(m) == pytest.approx(1200.0, rel=1e-12)
    assert highest_roof(m) == pytest.approx(3.0)
    warns = [w for w in validate(m).warnings if "cannot leave" in w]
    assert len(warns) == 1 and "1,200 m3" in warns[0]
    with_outlet = straight(length=100.0, width=4.0, height=3.0, n=0.03, inflow=1.0, outlet=True)
    assert not [w for w in validate(with_outlet).warnings if "cannot leave" in w]


def test_what_a_mine_is_said_to_hold_is_what_the_network_model_holds_full():
    """The reading warning's capacity and the model's full volumes are one measure: the
    roadway's 1,200 m^3 plus a junction room of 50 m^2 up to the 3 m crown."""
    m = straight(length=100.0, width=4.0, height=3.0, n=0.03, inflow=1.0)
    m.nodes[0] = Node("A", 0.0, 0.0, 0.0, "junction", area=50.0)
    net = FloodModel(m, Scenario(duration=10.0)).net
    assert water_capacity(m) == pytest.approx(1350.0, rel=1e-12)
    assert water_capacity(m) == pytest.approx(float(np.sum(net.vfull[np.isfinite(net.vfull)])), rel=1e-12)


def test_water_forced_into_a_full_mine_is_reported_and_not_before():
    """1 m^3/s into the closed 1,200 m^3 heading. For 20 minutes the water has a free
    surface and nothing is said. After that every volume is full; what flows in after
    that is counted exactly (mass: inflow = storage) and the summary says from when the
    levels are the slot's, how much was forced in and how high the levels went."""
    m = straight(length=100.0, width=4.0, height=3.0, n=0.03, inflow=1.0)
    model = FloodModel(m, Scenario(duration=2400, report_interval=60))
    run_to(model, 1140.0, 60.0)
    assert model.summary().extra["confined"] is None
    assert model.summary().extra["warnings"] == []
    for t in range(1200, 2401, 60):
        model.advance_to(float(t))
    c = model.summary().extra["confined"]
    # noticed at the first check (every 60 s here) after the heading is full at 1200 s
    assert 1200.0 <= c["since_s"] <= 1260.0
    # what was forced in after that is the inflow less what the heading held then, to
    # rounding (no outflow)
    assert c["forced_m3"] == pytest.approx(2400.0 - c["storage_m3"], rel=1e-9)
    assert c["storage_m3"] == pytest.approx(c["since_s"], rel=1e-9)
    # far above any roof: ~1,140 m^3 in a slot of g V / a^2 = 0.012 m^2
    assert c["level_max_m"] > 1e4
    (w,) = model.summary().extra["warnings"]
    assert "full everywhere" in w and "not a forecast" in w and f"{c['forced_m3']:,.0f} m3" in w


def test_a_full_mine_whose_outlet_takes_the_inflow_is_not_flagged():
    """Full everywhere is not wrong in itself: the 4 x 1 m roadway running full to its
    outlet at 20 m^3/s has no free surface, but the water it takes in leaves, so nothing
    is forced in (less than 1e-9 m^3 after the first minute) and nothing is said."""
    m = straight(length=100.0, width=4.0, height=1.0, n=0.03, inflow=20.0, outlet=True)
    model = run_to(FloodModel(m, Scenario(duration=600, report_interval=60)), 600.0, 60.0)
    c = model.summary().extra["confined"]
    assert c is not None and c["forced_m3"] < 1e-9
    assert model.summary().extra["warnings"] == []


def test_water_forced_into_a_full_closed_part_beside_an_open_mine_is_reported():
    """A closed 1,200 m^3 heading (no roadway to the rest) beside a roadway that drains
    to its outlet. The inrush fills the heading in 20 minutes; the rest of the mine stays
    open, so the whole-mine check never fires, but the part's levels after that are the
    pressure slot's (tens of km) and the summary must say so, naming the part."""
    m = straight(length=100.0, width=4.0, height=3.0, n=0.03, inflow=1.0)
    sec = CrossSection("rectangle", 4.0, 3.0)
    m.nodes += [Node("P", 500.0, 0.0, 0.0), Node("OUT", 600.0, 0.0, -1.0, "outlet")]
    m.roadways.append(Roadway("DRAIN", "P", "OUT", sec, manning_n=0.03))
    model = FloodModel(m, Scenario(duration=2400, report_interval=60))
    run_to(model, 1140.0, 60.0)
    assert model.summary().extra["confined_parts"] == []
    for t in range(1200, 2401, 60):
        model.advance_to(float(t))
    extra = model.summary().extra
    assert extra["confined"] is None            # the drained part keeps a free surface
    (c,) = extra["confined_parts"]
    assert "A, B" in c["part"] and 1200.0 <= c["since_s"] <= 1260.0
    # no outflow from the part: what was forced in is the inflow less what it held then
    assert c["forced_m3"] == pytest.approx(2400.0 - c["storage_m3"], rel=1e-9)
    (w,) = extra["warnings"]
    assert "closed part of 2 nodes (A, B)" in w and "not a forecast" in w
    # the part's highest roof, not the mine's: the heading's 3 m roof
    assert "highest roof is at 3.0 m" in w


def test_a_surge_far_over_every_roof_of_an_open_mine_is_named_as_such():
    """1,000 m3 in about a second into the demo, which is open to the surface: the head at
    the inrush node reached 1,705 m over its floor without a word, 1,489 m over the mine's
    highest roof. No water stands there; it is a surge held in the slot, and the summary now
    says so (past 100 m over every roof; a roadway running full to its outlet under 11 m of
    head is not flagged, the test above). The demo's own 2 m3/s forecast has no such warning."""
    import mines
    m = mines.load("demo")
    node = m.inrushes[0].node
    surge = FloodModel(m, Scenario(duration=1800, report_interval=600,
                                   inrushes=[Inrush(node, Hydrograph("decay", rate=1000.0, tau=1.0))]))
    words = surge.run().summary.extra["warnings"]
    assert any("DH1300E3_1" in w and "pressure surge" in w and "not a forecast" in w for w in words), words
    calm = FloodModel(m, Scenario(duration=6 * 3600, report_interval=1800))
    assert not any("pressure surge" in w for w in calm.run().summary.extra["warnings"])
