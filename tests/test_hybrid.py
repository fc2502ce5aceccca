"""The hybrid 1D-3D model: an online SPH patch coupled into the network.

Specifications: every crossing is counted once by each side and the counts agree;
the hybrid conserves water; a patch that closes hands all its water to the network;
a level outlet holds the downstream water (backwater); a failing patch stops the run
naming it and the time, or -- when asked -- leaves its node to the network.
"""
import math

import numpy as np
import pytest

from floodnet.model import Scenario, Settings
from mines import CrossSection, Hydrograph, Inrush, Mine, MineError, Node, Roadway
from sph import geometry as geo
from sph import schemes
from sph.open_boundaries import LevelOutlet
from sph.particles import FLUID
from sph.simulation import Domain, Simulation

RECT = CrossSection("rectangle", 3.6, 3.0)
DX = 0.25   # the coarsest spacing a 3.6 m heading allows with a 2-row inflow face: cheap


def heading(with_shaft=False) -> Mine:
    """An inrush at the dead end of a level heading, 20 m to a free outlet."""
    m = Mine(name="heading")
    m.nodes = [Node("IN", 0, 0, 0.0), Node("END", 20, 0, -0.04, "outlet", outlet="free")]
    m.roadways = [Roadway("H", "IN", "END", RECT)]
    if with_shaft:
        m.nodes.append(Node("TOP", 0, 0, 40.0, "shaft_top"))
        m.roadways.append(Roadway("S", "IN", "TOP", CrossSection("circle", 4.0, 4.0)))
    m.inrushes = [Inrush("IN", Hydrograph("constant", rate=1.0))]
    return m


def hybrid(mine, t_end, **kw):
    from coupling.hybrid import HybridModel
    h = HybridModel(mine, Scenario(duration=60.0, report_interval=10.0), Settings(), ["IN"], dx=DX, **kw)
    h.advance_to(t_end)
    return h


@pytest.fixture(scope="module")
def run10():
    return hybrid(heading(), 10.0)


def test_each_crossing_is_counted_once_by_each_side_and_the_counts_agree(run10):
    h = run10
    (itf,) = h.patches[0].interfaces
    # water left the patch through its outlet within 10 s (7 m of stub at ~1 m/s)
    assert itf.role == "outflow" and itf.sph_m3 > 0.5
    # the network received exactly what the patch removed: the same numbers, added in
    # the same order on both sides, so only rounding of the rate x interval products
    assert abs(itf.mismatch_m3) <= 1e-12 * h.inflow_volume


def test_the_outlets_water_reaches_the_network_with_the_momentum_it_crossed_with(run10):
    h = run10
    (itf,) = h.patches[0].interfaces
    (outlet,) = [a for a in h.patches[0].layout.absorbers if a.name == itf.roadway]
    # the momentum along the roadway that crossed the outlet, as the SPH counts it, is the
    # interface's: the same particle sums (rounding only)
    assert itf.momentum_kgms == pytest.approx(outlet.momentum_total @ outlet.n, rel=1e-12)
    # the water leaves downstream, at a speed a stream 0.1-0.3 m deep in a 3.6 m heading
    # carrying 1 m^3/s has (1-3 m/s; the network's free-outfall stream there runs ~1.5 m/s)
    assert itf.last_speed is not None and 0.5 < itf.last_speed < 3.5, itf.last_speed
    # and the network's interface node takes it in with that speed
    v = h.net.mine.node_index()[itf.net_node]
    assert h.net._node_uin[v] == itf.last_speed


def test_hybrid_water_balance_closes_to_rounding(run10):
    h = run10
    # 10 m^3 came in through the patch's emitter (1 m^3/s for 10 s, exactly)
    assert h.inflow_volume == pytest.approx(10.0, rel=1e-12)
    # inflow - outflow - storage change (network + patch + inrush water owed to the
    # emitter): every term is a sum of the same particle masses and network volumes
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume


def test_closing_a_patch_hands_all_its_water_to_the_network():
    h = hybrid(heading(), 8.0)
    p = h.patches[0]
    before = h.storage_volume()
    in_patch = p.water_m3
    assert in_patch > 1.0
    h.close_patch(p, "test", h.time)
    # the same water, now in the network's volumes (the node and the interface node)
    assert h.storage_volume() == pytest.approx(before, rel=1e-12)
    assert not p.online and p.water_m3 == 0.0
    # the network carries on alone: the stub reopens, the inrush flows into the node
    h.advance_to(60.0)
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume
    assert h.inflow_volume == pytest.approx(60.0, rel=1e-9)
    snap = h.snapshot()
    assert snap.node_depth[0] > 0.05 and np.isfinite(snap.node_depth).all()


def test_report_is_on_the_mines_own_mesh(run10):
    h = run10
    mesh = h.mesh()
    assert mesh.node_id == ["IN", "END"] and mesh.edge_id == ["H"]
    assert mesh.edge_length[0] == pytest.approx(20.0, abs=1e-3)     # the roadway whole, not cut
    snap = h.snapshot()
    assert len(snap.node_depth) == 2 and len(snap.edge_depth) == 1
    # the patch reports the node's depth: the heading face is flooded after 10 s
    assert snap.node_depth[0] > 0.05
    assert snap.flooded_volume == pytest.approx(h.storage_volume(), rel=1e-12)


def test_a_failing_patch_stops_the_run_naming_it_and_the_time(monkeypatch):
    from coupling.hybrid import CouplingError, HybridModel
    from sph.simulation import SimulationUnstable

    h = HybridModel(heading(), Scenario(duration=20.0), Settings(), ["IN"], dx=DX)
    sim = h.patches[0].sim

    def boom(t_end, observers=()):
        if t_end > 2.0 and sim.t < 2.4:
            raise SimulationUnstable("particle 7 left the domain", t=t_end)
        return Simulation.run(sim, t_end, observers)

    monkeypatch.setattr(sim, "run", boom)
    with pytest.raises(CouplingError, match=r"patch at 'IN' failed at t = 2\.\d+ s"):
        h.advance_to(5.0)


def test_a_failing_patch_can_leave_its_node_to_the_network(monkeypatch):
    from coupling.hybrid import HybridModel
    from sph.simulation import SimulationUnstable

    h = HybridModel(heading(), Scenario(duration=20.0), Settings(), ["IN"], dx=DX, on_failure="network")
    sim = h.patches[0].sim

    def boom(t_end, observers=()):
        if t_end > 3.0:
            # half the interval runs (water crosses the outlet meanwhile), then it fails
            Simulation.run(sim, t_end - 0.25, observers)
            raise SimulationUnstable("particle 7 left the domain", t=t_end)
        return Simulation.run(sim, t_end, observers)

    monkeypatch.setattr(sim, "run", boom)
    h.advance_to(20.0)
    p = h.patches[0]
    assert not p.online and "failed" in p.closed_why
    assert any("patch at 'IN' failed" in w for w in h.warnings)
    assert "patch at 'IN' failed" in " ".join(h.summary().extra["warnings"])
    # the water that was in the patch is in the network, and the balance still closes
    assert h.inflow_volume == pytest.approx(20.0, rel=1e-9)
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume


def test_a_patch_needs_floor_bound_roadways_and_no_neighbour_patch():
    from coupling.hybrid import HybridModel
    with pytest.raises(MineError, match="shaft"):
        HybridModel(heading(with_shaft=True), Scenario(duration=10.0), Settings(), ["IN"], dx=DX)
    with pytest.raises(MineError, match="not in mine"):
        HybridModel(heading(), Scenario(duration=10.0), Settings(), ["NOWHERE"], dx=DX)


# ---------------------------------------------------------------------- level outlet
def lake(level, t_end=0.5):
    """2D: still water 0.1 m deep over a floor that runs on past an outlet plane at
    x = 0.6 m; a wall at x = 0.  The water beyond the plane (to 0.8 m) stands for the
    downstream water the outlet holds."""
    s = schemes.stable()
    dx = 0.02
    nl = geo.n_layers(s, dx)
    floor = geo.lattice((-nl * dx, 0, -nl * dx), (1.2, 0, 0), dx, 2)
    wall = geo.lattice((-nl * dx, 0, 0), (0.0, 0, 0.3), dx, 2)
    fluid = geo.fluid_block((0, 0, 0), (0.8, 0, 0.1), dx, 2)
    parts = geo.build_particles(fluid, np.vstack([floor, wall]), s, dx, 2, 1000.0, s.c0_factor * 2.0, 9.81,
                                surface_z=0.1)
    out = LevelOutlet((0.6, 0, 0), (1, 0, 0), (0, 0, 1), zone=0.3, interval=0.05)
    out.set_downstream(level, 0.0)
    sim = Simulation(parts, s, Domain((-0.3, 0, -0.2), (1.3, 0, 0.6)), 2, dx, u_max=2.0, absorbers=[out])
    m0 = parts.m[parts.kind == FLUID].sum()
    sim.run(t_end)
    return sim, out, m0


def test_a_level_outlet_at_the_lakes_own_level_keeps_the_lake_at_rest():
    sim, out, m0 = lake(level=0.1)
    pa = sim.particles
    fl = pa.kind == FLUID
    # the downstream water holds the lake: at most a few particles of the top layer (at
    # 0.09 m, lifted by the settling of a fresh lattice) may spill; measured: none
    assert out.mass_total <= 0.005 * m0
    # still water: no flow towards the outlet beyond that settling (measured 1.3e-3 m/s;
    # the same lake behind a free outfall runs at 0.8 m/s)
    assert np.abs(pa.vel[fl, 0]).max() < 0.02
    # and what is there is all accounted for
    assert pa.m[fl].sum() + out.mass_total == pytest.approx(m0, rel=1e-12)


def test_a_level_outlet_with_no_water_downstream_is_a_free_outfall():
    sim, out, m0 = lake(level=0.0)
    # the lake runs out over the brink: in 0.5 s a dam-break front (~1 m/s) empties the
    # 0.2 m beyond the plane and draws down the lake behind it (measured: 44 % gone)
    assert out.mass_total >= 0.3 * m0


# ---------------------------------------------------------------------- closure
def entry(q, shares, stored, down=None, transit=0.0):
    from coupling.closure import ClosureEntry
    return ClosureEntry(q_in=q, shares=shares, stored_m3=stored, node_depth_m=0.2, inflow_depth_m=0.3,
                        downstream_depth_m=down or {}, steady=True, sim_time_s=20.0, wall_s=1.0, dx_m=0.25,
                        scheme="stable", transit_s=transit)


def test_a_junction_table_interpolates_between_measurements_and_knows_its_range():
    from coupling.closure import JunctionTable
    t = JunctionTable()
    t.add(entry(2.0, {"A": 0.7, "B": 0.3}, 20.0, {"A": 0.1}))
    t.add(entry(1.0, {"A": 0.6, "B": 0.4}, 12.0, {"A": 0.1}))
    shares, stored, _, _ = t.lookup(1.5)
    assert shares == pytest.approx({"A": 0.65, "B": 0.35}, abs=1e-12)
    assert stored == pytest.approx(16.0, abs=1e-12)
    # held within 30 % beyond the measured inflows, and only near the measured downstream depths
    assert t.covers(0.75, {"A": 0.1}) and t.covers(2.5, {"A": 0.1})
    assert not t.covers(0.6, {"A": 0.1}) and not t.covers(2.7, {"A": 0.1})
    assert not t.covers(1.5, {"A": 0.5})
    # below the smallest measurement the storage falls as q^(2/3) (critical depth) to zero
    _, s_half, _, _ = t.lookup(0.5)
    assert s_half == pytest.approx(12.0 * 0.5 ** (2 / 3), rel=1e-12)
    assert t.lookup(0.0)[1] == 0.0


def test_a_surrogate_holds_its_measured_storage_and_splits_by_the_measured_shares():
    from coupling.closure import JunctionTable, Surrogate
    t = JunctionTable()
    t.add(entry(1.0, {"A": 0.6, "B": 0.4}, 10.0))
    # at the measured state (10 m^3 held at 1 m^3/s: 10 s residence) 1 m^3 in over 1 s
    # sends 1 m^3 out, split 0.6 / 0.4, and leaves the storage at the measured 10 m^3
    sg = Surrogate(t, stored_m3=10.0, q_smooth=1.0)
    out = sg.step(1.0, 1.0)
    assert out["A"] == pytest.approx(0.6, rel=1e-12) and out["B"] == pytest.approx(0.4, rel=1e-12)
    assert sg.stored_m3 == pytest.approx(10.0, rel=1e-12)
    # what went in is what came out or is held, exactly
    assert 10.0 + 1.0 == sg.stored_m3 + out["A"] + out["B"]
    # a front: little has arrived (q_smooth small), so it is held for longer than 10 s
    front = Surrogate(t, stored_m3=0.0, q_smooth=0.0)
    out = front.step(0.2, 1.0)
    assert 0.0 < sum(out.values()) < 0.2 / 10.0


@pytest.mark.parametrize("dt", [0.5, 2.0])
def test_a_tables_front_crosses_the_junction_in_its_measured_transit_time(dt):
    from coupling.closure import JunctionTable, Surrogate
    t = JunctionTable()
    # measured: 10 m^3 held at 1 m^3/s (10 s mean residence), of which 4 s is transit
    t.add(entry(1.0, {"A": 0.6, "B": 0.4}, 10.0, transit=4.0))
    # from dry, 1 m^3/s arriving: nothing leaves before the first water is 4 s old, and
    # every cubic metre is held or has left, to rounding
    sg = Surrogate(t)
    released, time = 0.0, 0.0
    while time < 4.0 - 1e-9:
        released += sum(sg.step(dt, dt).values())
        time += dt
    assert released == 0.0 and sg.stored_m3 == pytest.approx(time, rel=1e-12)
    for _ in range(int(40 / dt)):
        out = sg.step(dt, dt)
        released += sum(out.values())
        time += dt
    assert released > 0.0
    assert released + sg.stored_m3 == pytest.approx(time, rel=1e-12)
    # long after the front it is the measured junction: 10 m^3 held, 1 m^3/s passed on,
    # split 0.6 / 0.4 (the reservoir's transient has decayed to e^-7 of its size)
    assert sg.stored_m3 == pytest.approx(10.0, rel=0.01)
    assert out["A"] / dt == pytest.approx(0.6, rel=0.01) and out["B"] / dt == pytest.approx(0.4, rel=0.01)
    # a patch that becomes a table holding its measured water is at the table's steady
    # state at once, whatever the exchange interval: q in, q out, 10 m^3 held
    at = Surrogate(t, stored_m3=10.0, q_smooth=1.0)
    for _ in range(int(20 / dt)):
        out = at.step(dt, dt)
        assert sum(out.values()) == pytest.approx(dt, rel=1e-9)
    assert at.stored_m3 == pytest.approx(10.0, rel=1e-9)


def test_a_measured_transit_puts_the_tables_outflow_onset_where_the_patchs_was():
    from coupling.closure import transit_time
    # outflow records (start s, end s, kg) of a plug flow: nothing for 6 s, then all of
    # 1 m^3/s at once, 6 s mean residence: the transit is the whole residence time
    plug = [[(0.1 * k, 0.1 * (k + 1), (100.0 if k >= 60 else 0.0)) for k in range(300)]]
    assert transit_time(plug, 1.0, 6.0) == pytest.approx(6.0, abs=0.01)
    # a well-mixed pool of 8 s time constant (outflow 1 - e^(-t/8), two outlets half each):
    # no transit
    cum = lambda t: 1000.0 * (t - 8.0 * (1.0 - math.exp(-t / 8.0)))
    pool = [[(0.1 * k, 0.1 * (k + 1), 0.5 * (cum(0.1 * (k + 1)) - cum(0.1 * k))) for k in range(600)]] * 2
    assert transit_time(pool, 1.0, 8.0) == pytest.approx(0.0, abs=0.05)
    # a 3 s delay before a 5 s pool: the delay
    late = lambda t: cum8(t - 3.0) if t > 3.0 else 0.0
    cum8 = lambda t: 1000.0 * (t - 5.0 * (1.0 - math.exp(-t / 5.0)))
    both = [[(0.1 * k, 0.1 * (k + 1), late(0.1 * (k + 1)) - late(0.1 * k)) for k in range(600)]]
    assert transit_time(both, 1.0, 8.0) == pytest.approx(3.0, abs=0.05)
    # an outflow that never answers gives none
    assert transit_time([[(0.0, 0.1, 0.0)]], 1.0, 8.0) == 0.0


def test_a_backed_up_outflow_closes_and_the_open_ones_take_its_share():
    from coupling.closure import JunctionTable, Surrogate, outflow_openings
    # junction surface at 10.3 m: A's water stands 0.2 m lower (open), B's 6 cm higher
    # (closed), C's 2.5 cm higher (half open), D has only 1 cm of water on a floor above
    # the junction's surface (a rising roadway: open)
    op = outflow_openings(10.3, {"A": (0.4, 10.1), "B": (0.6, 10.36), "C": (0.3, 10.325), "D": (0.01, 10.5)})
    assert op == pytest.approx({"A": 1.0, "B": 0.0, "C": 0.5, "D": 1.0}, abs=1e-9)
    t = JunctionTable()
    t.add(entry(1.0, {"A": 0.5, "B": 0.3, "C": 0.2}, 10.0))
    sg = Surrogate(t, stored_m3=10.0, q_smooth=1.0)
    out = sg.step(1.0, 1.0, openings=op)
    # B takes nothing; A and C share its 0.3 in proportion 0.5 : 0.1
    assert out["B"] == 0.0 and out["A"] == pytest.approx(5 / 6, rel=1e-12)
    assert 10.0 + 1.0 == pytest.approx(sg.stored_m3 + sum(out.values()), abs=1e-15)
    # every roadway closed: the junction holds everything
    shut = Surrogate(t, stored_m3=9.0, q_smooth=1.0)
    assert sum(shut.step(1.0, 1.0, openings={"A": 0.0, "B": 0.0, "C": 0.0}).values()) == 0.0
    assert shut.stored_m3 == 10.0
    # an open roadway the table sends nothing to does not count: no open share is left
    # (the hybrid then hands the node to the network rather than hold water unseen)
    from coupling.closure import open_shares
    assert open_shares({"A": 1.0, "B": 0.0}, {"A": 0.0, "B": 1.0}) is None


def test_a_junction_table_sends_nothing_into_a_dead_end_that_has_filled(monkeypatch):
    # A junction run by its table splits 1 m^3/s half and half between a 20 m dead-end
    # heading and a roadway to a free outlet. Forced at its measured share, the heading
    # would fill (216 m^3 in about 430 s) and then pressurise without bound: water
    # pushed into a closed full conduit. Its share must close when its water reaches
    # the junction's surface (here the table's 0.3 m at the inflow stub), so that it
    # stays about that deep (measured 0.355 m: the share closes over the 5 cm above it;
    # bound 0.5 m, well below its 3 m roof) and the outlet takes the rest (without the
    # rule: a head of 205 km after 20 min).
    import coupling.closure as closure
    from coupling.hybrid import HybridModel

    m = Mine(name="dead end")
    m.nodes = [Node("IN", -20, 0, 0.1), Node("J", 0, 0, 0.0), Node("DEAD", 0, 20, 0.0),
               Node("END", 20, 0, -0.1, "outlet", outlet="free")]
    m.roadways = [Roadway("H", "IN", "J", RECT), Roadway("D", "J", "DEAD", RECT), Roadway("O", "J", "END", RECT)]
    m.inrushes = [Inrush("IN", Hydrograph("constant", rate=1.0))]

    def measured(piece, q, downstream, **kw):
        return entry(q, {"D": 0.5, "O": 0.5}, 10.0)

    monkeypatch.setattr(closure, "measure", measured)
    h = HybridModel(m, Scenario(duration=1200.0), Settings(), ["J"], dx=DX, modes={"J": "closure"})
    idx = m.node_index()
    deepest = 0.0
    for t in np.arange(60.0, 1200.0 + 1e-9, 60.0):
        h.advance_to(float(t))
        deepest = max(deepest, float(h.snapshot().node_depth[idx["DEAD"]]))
    assert h.patches[0].phase == "table" and h.patches[0].online
    assert deepest < 0.5
    # the dead end holds what reached it before it backed up; the outlet took the rest
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume
    assert h.outflow_volume >= 0.7 * h.inflow_volume


def test_a_measurement_that_saw_no_split_is_not_used_and_the_patch_measures_no_more(monkeypatch):
    # Cut short by its budget, a measurement from dry at a low inflow had passed nothing
    # out of the patch (the demo's auto run: 10 s at 0.46-0.97 m^3/s) and its split had
    # fallen back to equal shares, which the table then used. Under half the inflow out
    # (USABLE_OUTFLOW), it must not enter the table; the node stays the network's, the
    # summary says so, and no further measurement is started.
    import coupling.closure as closure
    from coupling.hybrid import HybridModel

    calls = []

    def measured(piece, q, downstream, **kw):
        calls.append(q)
        e = entry(q, {"H": 1.0}, 2.0)
        e.steady, e.outflow_fraction = False, 0.1
        return e

    monkeypatch.setattr(closure, "measure", measured)
    h = HybridModel(heading(), Scenario(duration=60.0), Settings(), ["IN"], dx=DX, modes={"IN": "closure"})
    h.advance_to(60.0)
    p = h.patches[0]
    assert len(calls) == 1 and p.measuring_stopped
    assert not p.table.entries and p.phase == "network"
    assert any("10% of its inflow leaving" in w and "not used" in w for w in h.warnings)
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume


def test_a_measurement_the_budget_left_cannot_pay_for_is_not_started(monkeypatch):
    # Two windows (MIN_RUN_S) are the least a measurement runs; at the cost per simulated
    # second of the patch's last measurement (here 50 s of wall time for 10 s), 30 s of
    # budget left cannot pay for them, so the table keeps what it has.
    import coupling.closure as closure
    from coupling.hybrid import HybridModel

    calls = []

    def measured(piece, q, downstream, **kw):
        calls.append(kw["wall_limit_s"])
        e = entry(q, {"H": 1.0}, 2.0)
        e.wall_s, e.sim_time_s = 50.0, 10.0
        return e

    monkeypatch.setattr(closure, "measure", measured)
    h = HybridModel(heading(), Scenario(duration=60.0), Settings(), ["IN"], dx=DX, modes={"IN": "closure"},
                    budget_s=80.0)
    p = h.patches[0]
    assert h._measure(p, 1.0, 0.0) and p.wall_s == 50.0
    assert not h._measure(p, 0.5, 10.0)
    assert calls == [80.0]


def test_a_cached_entry_gives_the_budget_check_its_cost(monkeypatch):
    # With every earlier entry from the cache (no wall time spent here), the check had no
    # cost to go by and started any measurement: 20 s of budget cannot pay for two windows
    # at the 50 s per 10 s the cached entry took when it was measured.
    import coupling.closure as closure
    from coupling.hybrid import HybridModel

    calls = []

    def measured(piece, q, downstream, **kw):
        calls.append(q)
        e = entry(q, {"H": 1.0}, 2.0)
        e.wall_s, e.sim_time_s, e.cached = 50.0, 10.0, True
        return e

    monkeypatch.setattr(closure, "measure", measured)
    h = HybridModel(heading(), Scenario(duration=60.0), Settings(), ["IN"], dx=DX, modes={"IN": "closure"},
                    budget_s=20.0)
    p = h.patches[0]
    assert h._measure(p, 1.0, 0.0) and p.wall_s == 0.0     # from the cache: free
    assert not h._measure(p, 0.5, 10.0)
    assert calls == [1.0]


def test_a_cache_that_cannot_be_written_costs_no_measurement(tmp_path):
    """A full or read-only cache folder raised OSError after the measurement it was to
    keep had been paid for; now the entry is kept in memory, the cache says why, and no
    further write is tried."""
    from coupling.closure import ClosureCache, check_cache_dir
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    cache = ClosureCache(blocker / "closure")          # a folder under a file: never creatable
    cache.put(entry(1.0, {"H": 1.0}, 2.0))
    assert cache.error is not None and str(blocker) in cache.error
    assert check_cache_dir(blocker / "closure") is not None
    assert check_cache_dir(tmp_path / "fine") is None and (tmp_path / "fine").is_dir()
    assert list((tmp_path / "fine").iterdir()) == []     # the probe is gone


@pytest.fixture(scope="module")
def closure_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("closure")


def test_a_closure_patch_conserves_water_and_reuses_its_measurement(closure_cache):
    from coupling.hybrid import HybridModel

    def run():
        h = HybridModel(heading(), Scenario(duration=40.0), Settings(), ["IN"], dx=DX, modes={"IN": "closure"},
                        closure_cache=closure_cache)
        h.advance_to(40.0)
        return h

    h = run()
    p = h.patches[0]
    (e,) = p.measurements
    # measured at the inrush's 1 m^3/s (the emitter's face rounds it to whole particles)
    assert e.q_in == pytest.approx(1.0, rel=0.05) and not e.cached and e.wall_s > 0
    # one outflow roadway takes everything; the junction holds water
    assert e.shares == {"H": pytest.approx(1.0, abs=1e-12)} and e.stored_m3 > 1.0
    # quasi-steady: its last window passes the inflow to 5 %, the one before still rose
    # (0.94 of the inflow over both, measured; 0.85 leaves room for that rise); never
    # more out than in
    assert e.usable and 0.85 < e.outflow_fraction <= 1.05
    # the front needs time to cross the 7 m stub from the face to the outlet (1-3 m/s), and
    # the transit is part of the water's mean residence, never all of it here (a pool forms
    # at the face): measured 2.2 s of 8.1 s
    assert 1.0 < e.transit_s < e.stored_m3 / e.q_in, (e.transit_s, e.stored_m3 / e.q_in)
    (itf,) = p.interfaces
    assert abs(itf.mismatch_m3) <= 1e-12 * h.inflow_volume
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume
    # the same junction again: from the cache, no SPH, the same forecast to the bit
    h2 = run()
    (e2,) = h2.patches[0].measurements
    assert e2.cached and h2.patches[0].wall_s == 0.0
    np.testing.assert_array_equal(h2.snapshot().node_depth, h.snapshot().node_depth)


def test_a_patch_that_becomes_a_table_takes_the_inflow_that_reached_it_not_whole_emitter_layers():
    # The emitter injects whole layers of particles (0.375 m^3 at this face), so what it
    # took over a 5 s window of a steady 1 m^3/s reads 0.975 or 1.05 m^3/s. A table
    # started at such a rate releases it until its stored water has drained (the fork of
    # benchmarks/hybrid_study.py: 1.06-1.11 m^3/s at the switch, 1.04 over the next 20 s for
    # 1.00 coming in). The windows count the water that reached the patch instead: here
    # the inrush's own volume.
    h = hybrid(heading(), 45.0)
    p = h.patches[0]
    assert p.switched_at is not None and p.phase == "table"
    (e,) = p.measurements
    # the inrush's rate to rounding (a sum of ten 0.5 s volumes of a constant 1 m^3/s)
    assert e.q_in == pytest.approx(1.0, rel=1e-12)
    # the table holds what the patch held: its water and what was owed to its emitter
    assert e.stored_m3 > 1.0
    # and the water is still counted once: each crossing by both sides, the whole balance
    (itf,) = p.interfaces
    assert abs(itf.mismatch_m3) <= 1e-12 * h.inflow_volume
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume


def tee() -> Mine:
    """An inrush heading runs 20 m into a T; one branch goes straight on 20 m, the other
    leaves 20 m at 90 degrees, both falling 0.5 % to free outlets (benchmarks/hybrid_study.py)."""
    m = Mine(name="tee")
    m.nodes = [Node("IN", 0, 0, 0.0), Node("T", 20, 0, -0.1),
               Node("EAST", 40, 0, -0.2, "outlet", outlet="free"),
               Node("NORTH", 20, 20, -0.2, "outlet", outlet="free")]
    m.roadways = [Roadway("STEM", "IN", "T", RECT, manning_n=0.03),
                  Roadway("E", "T", "EAST", RECT, manning_n=0.03),
                  Roadway("N", "T", "NORTH", RECT, manning_n=0.03)]
    m.inrushes = [Inrush("IN", Hydrograph("constant", rate=1.0))]
    return m


def test_a_junction_patch_fed_by_the_network_becomes_a_table_that_passes_on_what_reaches_it():
    # A patch at a junction takes its water from the network's interface node at the end of
    # the roadway that feeds it. Its quasi-steady windows count what the network delivered
    # there; the network's own storage says the same independently: what entered the
    # network (the inrush at IN) less what the roadway from IN to the interface node gained.
    # Once the patch is a table, it releases what reaches it: the water the patch kept at
    # the interface node (backwater, 1.5 emitter layers) stays there, neither drained into
    # the table at once nor held for good (a first version kept the last interval's
    # delivery as well, 0.5-0.9 m^3 held for good on the study's fork).
    from coupling.hybrid import HybridModel
    h = HybridModel(tee(), Scenario(duration=80.0, report_interval=10.0), Settings(dx=5.0), ["T"], dx=DX)
    p = h.patches[0]
    inflow = next(i for i in p.interfaces if i.role == "inflow")
    net = h.net
    cut = h.cut_mine
    k_stem = next(k for k, r in enumerate(cut.roadways) if "IN" in (r.from_node, r.to_node))
    c0, nc = int(net.net.r_cell0[k_stem]), int(net.net.r_ncell[k_stem])
    i_in = cut.node_index()["IN"]
    t, rows = 0.0, []
    while p.switched_at is None and t < 80.0 - 1e-9:
        t += 0.5
        h.advance_to(t)
        # the inrush's volume (1 m^3/s from t = 0) and the water upstream of the interface node
        rows.append((t, 1.0 * t, float(net.V[i_in] + net.V[c0:c0 + nc].sum())))
    assert p.switched_at is not None and p.phase == "table", "the tee must become a table within 80 s"
    (e,) = p.measurements
    # the last window, [switch - 5 s, switch]: the network's account of what it delivered
    rows = np.array(rows)
    a, b = np.searchsorted(rows[:, 0], [p.switched_at - 5.0, p.switched_at])
    delivered = (rows[b, 1] - rows[a, 1]) - (rows[b, 2] - rows[a, 2])
    # rounding of sums over ten 0.5 s intervals; what the emitter injected differs from it
    # by up to a layer of particles (0.375 m^3 in 5 s: 7.5 %)
    assert e.q_in == pytest.approx(delivered / 5.0, rel=1e-9), (e.q_in, delivered / 5.0)
    # as a table for 20 s more: over the last 10 s it passes on what reaches it. Measured:
    # 0.5 % over (the rest of a layer of particles the emitter had not taken, 0.28 m^3, taken
    # by the table at once); 1.7 % over while the table released from its storage before the
    # step, which at the measured state holds a step's inflow less than the patch did, so
    # that step's inflow went on top (closure.Surrogate)
    t_switch = p.switched_at
    for tt in np.arange(t_switch + 0.5, t_switch + 20.0 + 1e-9, 0.5):
        h.advance_to(float(tt))
    late = lambda i: math.fsum(r * 0.5 for tr, r in i.series if tr > t_switch + 10.0 + 1e-9)
    out = math.fsum(late(i) for i in p.interfaces if i.role == "outflow")
    came = -late(inflow)           # the table draws on the interface node (a negative rate into it)
    assert out == pytest.approx(came, rel=0.01), (out, came)
    assert abs(h.mass_balance_error()) <= 1e-9 * h.inflow_volume
    for i in p.interfaces:
        assert abs(i.mismatch_m3) <= 1e-12 * h.inflow_volume


# ---------------------------------------------------------------------- cutting a roadway
def test_cutting_a_roadway_keeps_its_floor_its_length_and_its_losses():
    from mines.edit import cut_roadway
    m = Mine(name="cut")
    m.nodes = [Node("A", 0, 0, 0.0), Node("B", 30, 40, -5.0)]            # 50 m in plan, falling 5 m
    m.roadways = [Roadway("R", "A", "B", RECT, length=60.0, entry_loss=0.5, exit_loss=1.0, offset_to=1.0)]
    c = cut_roadway(m, "R", "B", 10.0)                                    # 10 m (plan) from B
    cut = c.node("B~R")
    # on the roadway's floor, 10/50 of the way from B's end (its invert is 1 m above B's floor)
    assert (cut.x, cut.y) == pytest.approx((24.0, 32.0)) and cut.z == pytest.approx(-4.0 + 0.2 * 4.0)
    rest, stub = c.roadways
    assert (rest.id, rest.from_node, rest.to_node) == ("R", "A", "B~R")
    assert (stub.id, stub.from_node, stub.to_node) == ("R~stub", "B~R", "B")
    # the given length is shared in proportion; each end keeps its own loss and offset
    assert rest.length + stub.length == pytest.approx(60.0) and stub.length == pytest.approx(12.0)
    assert (rest.entry_loss, rest.exit_loss, stub.entry_loss, stub.exit_loss) == (0.5, 0.0, 0.0, 1.0)
    assert (stub.offset_from, stub.offset_to) == (0.0, 1.0)
    # the mine given is left alone
    assert [r.id for r in m.roadways] == ["R"] and len(m.nodes) == 2
    with pytest.raises(MineError, match="at least 1 m"):
        cut_roadway(m, "R", "A", 49.5)


# ---------------------------------------------------------------------- --patches auto
def test_auto_places_the_inrush_patch_first_and_keeps_to_the_budget():
    import mines
    from coupling.patches import choose
    m = mines.load("demo")
    chosen, notes = choose(m, Scenario(duration=2 * 3600.0), Settings(), budget_s=300.0, dx=DX)
    # the jet at the inrush face first, online; junctions as closure patches
    assert chosen[0].node == "DH1300E3_1" and chosen[0].mode == "online"
    assert all(c.mode == "closure" for c in chosen[1:])
    assert sum(c.estimated_wall_s for c in chosen) <= 300.0
    # every candidate left out is named with its reason
    assert any("exceed the --detail-budget" in n for n in notes) or len(chosen) > 1
    assert all(": no patch (" in n or n.startswith("no node") for n in notes)
    # no two patches share a roadway
    ends = {(r.from_node, r.to_node) for r in m.roadways}
    names = [c.node for c in chosen]
    assert not any((a, b) in ends or (b, a) in ends for a in names for b in names if a != b)


def test_a_patch_has_rock_walls_of_its_roadways_roughness_unless_told_otherwise():
    # the patch's SPH walls exert the friction law with the roadways' Manning n (and no
    # artificial viscosity); a study may set them apart from the network's n
    from coupling.hybrid import HybridModel
    mine = heading()
    mine.roadways[0].manning_n = 0.025
    own = HybridModel(mine, Scenario(duration=10.0), Settings(), ["IN"], dx=DX).patches[0].sim
    assert own.wall_manning_n == pytest.approx(0.025) and not own.wall_av and own.wall_law[0] > 0
    told = HybridModel(mine, Scenario(duration=10.0), Settings(), ["IN"], dx=DX,
                       patch_wall_manning_n=0.04).patches[0].sim
    assert told.wall_manning_n == pytest.approx(0.04) and told.wall_law[0] > own.wall_law[0]
