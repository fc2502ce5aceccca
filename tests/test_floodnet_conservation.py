"""The network solver conserves water, keeps depths non-negative and keeps still water still."""
import numpy as np
import pytest

import mines
from floodnet.model import FloodModel, Scenario, Settings

from floodnet_cases import dip, loop_mine


def _balance(fm):
    return abs(fm.mass_balance_error())


def test_demo_mine_conserves_mass_over_six_hours():
    # inflow - outflow - storage change is rounding noise: every volume change is the sum of
    # face discharges that leave one volume and enter another, so the only error is the
    # floating-point sum of ~1e5 steps; 1e-10 of the inflow leaves room for that and nothing else
    fm = FloodModel(mines.load("demo"), Scenario(duration=6 * 3600, report_interval=1800))
    res = fm.run()
    assert fm.inflow_volume > 1e4
    assert _balance(fm) <= 1e-10 * fm.inflow_volume
    assert res.summary.mass_balance_relative_error <= 1e-10
    # the water really went somewhere: the sump filled and the pump ran
    assert res.summary.max_water_depth[res.mesh.node_id.index("SUMP")] > 3.0


def test_looped_network_conserves_mass_through_surcharge():
    # 3 m3/s into 2.5 m high roadways fills the loop to the roof within the hour: the
    # balance must hold through the pressurised phase too
    fm = FloodModel(loop_mine(inflow=3.0), Scenario(duration=3 * 3600, report_interval=600))
    res = fm.run()
    full = res.series("edge_filled")
    assert full.max() == 1.0, "the scenario must surcharge some roadway for this test to mean anything"
    assert _balance(fm) <= 1e-10 * fm.inflow_volume


def test_depths_never_negative():
    # volumes are V(eta) >= 0 by construction and clipped residues are rounding-sized
    fm = FloodModel(loop_mine(inflow=3.0), Scenario(duration=3600, report_interval=300))
    res = fm.run()
    assert np.all(fm.V >= 0.0)
    assert np.all(res.series("node_depth") >= 0.0)
    assert fm.clipped_volume <= 1e-12 * fm.inflow_volume


def _max_speed(fm):
    a = np.maximum(fm._Af, 1e-12)
    return float(np.max(np.abs(fm.Q) / a * (fm._Af > 0)))


def test_lake_at_rest_in_a_dip_stays_at_rest():
    # still water half-way up a dip, with dry floor on both sides: the level gradient is
    # exactly zero in every wet face, so nothing may move; 1e-10 m/s is rounding of levels
    m = dip(depth=3.0, inflow=0.0)
    fm = FloodModel(m, Scenario(duration=3600, report_interval=600))
    fm.fill_to_level(-1.5)
    v0 = fm.V.copy()
    fm.run()
    assert _max_speed(fm) <= 1e-10
    assert np.allclose(fm.V, v0, rtol=0, atol=1e-9)


def test_lake_at_rest_in_a_full_network_stays_at_rest():
    # the loop mine filled above every roof on level 1 (a pressurised network) and level 2
    m = loop_mine(inflow=0.0)
    m.pumps.clear()
    fm = FloodModel(m, Scenario(duration=3600, report_interval=600))
    fm.fill_to_level(20.0)
    assert (fm.V >= fm.net.vfull * (1 - 1e-9))[fm.net.n_nodes:].any()
    fm.run()
    assert _max_speed(fm) <= 1e-10
    assert np.all(np.abs(fm.eta[fm.V > 0] - 20.0) <= 1e-8)


def test_water_pumped_to_a_shaft_top_leaves_the_mine_and_is_counted():
    # the loop mine's sump pump delivering to its shaft top (a boundary: it holds no water)
    # instead of to the surface. The pumped water was added to the boundary's volume and
    # dropped from the balance (a 40 % balance error in a SWMM model pumping to an outfall);
    # it must count as outflow, at the rate of the same pump lifting to the same height
    flat = np.array([[0.0, 0.3], [500.0, 0.3]])          # 0.3 m3/s at any lift: the same flow both ways
    runs = {}
    for to in (None, "TOP"):
        m = loop_mine(inflow=3.0)
        p = m.pumps[0]
        m.pumps[0] = mines.Pump(p.id, p.node, to, flat, on_depth=p.on_depth, off_depth=p.off_depth)
        fm = FloodModel(m, Scenario(duration=3 * 3600, report_interval=600))
        fm.run()
        runs[to] = fm
        assert _balance(fm) <= 1e-10 * fm.inflow_volume
    assert runs["TOP"].outflow_volume > 1e3, "the pump must have run for this test to mean anything"
    # the same pumping: the sump's history does not depend on where the water goes once out
    assert runs["TOP"].outflow_volume == pytest.approx(runs[None].outflow_volume, rel=1e-12)
