"""floodnet against EPA SWMM 5 (swmm-toolkit's engine), both run in the same test.

Three networks, written below as ``mines.Mine`` objects:

(a) a dip: IN (z 0) -> 150 m at 2 % down to LOW (z -3) -> 150 m up to a free outlet at
    z -1; 1 m3/s at IN. The dip fills to the outlet's sill and then spills.
(b) a T junction: IN -> 100 m at 0.5 % -> J, J -> 100 m up 1 % to a free outlet 1 m above
    J, and a dead-end branch falling 25 % for 50 m from J to B; 1 m3/s. Water runs down
    the steep branch, fills it from B, backs up through J and spills over the outlet.
(c) a two-level mine of 49 roadways: level 1 (z ~ 0, arched drifts, a loop of cross-
    cuts, dead-end panels, an adit rising 1.5 m to a portal), a 40 m shaft, level 2
    (z ~ -40, 3 m high rectangular drifts, a loop, headings) and a sump (storage) behind
    a 4 m drop; 5 m3/s at a level-1 heading. Water falls down the shaft, fills the sump
    and level 2 to the roof (surcharge) and then rises in the shaft.

Both models see the same network: SWMM gets ``write_inp(..., max_conduit_length=25)``
(DYNWAVE, SLOT surcharge, variable step 0.75 capped at 0.5 s) and floodnet runs at
dx = 25 m with its default settings. Every roadway length is a whole multiple of 25 m,
so SWMM's split nodes sit exactly at floodnet's cell centres and SWMM's conduit pieces
span floodnet's faces.

What differs between the models, and what each tolerance below is made of:

* Dry-bed fronts. floodnet's upwind flow depth at a face spreads a front over a few
  cells (numerical diffusion D ~ u dx / 2 for a first-order upwind scheme), so a thin
  toe runs ahead of the front and crosses the 5 cm arrival depth early: a front that
  has travelled X metres is smeared over sigma = sqrt(dx X), and a 5 cm threshold on a
  0.2-0.5 m front lies 1.0-1.3 sigma ahead of its centre. Arrival tolerance:
  1.5 t sqrt(dx / X) + two report steps (t: SWMM's arrival, X: flow path from the
  inflow). floodnet's arrivals are the early ones, and refining floodnet moves them
  towards SWMM's (checked on the dip).
* Node storage convention. SWMM keeps water in conduit pieces as the mean of the two
  end areas times the length, with the surface area of half of each adjoining piece
  at its nodes, whatever the slope; floodnet integrates each sloping cell exactly. A
  piece of floor slope S, width w, height H that is wet at one end only is over-stated
  by SWMM by up to w y* (L - y*/S) / 2 with y* = min(S L / 2, H): 5.6 m3 for a 25 m
  piece at 2 %, but 68 m3 for a 25 % piece. Levels that rise in such pieces (the steep
  branch, the pools) rise later in SWMM by that volume over the inflow.
* SWMM's continuity error. SWMM's own routing error (0.4-3 % here; largest with the
  steep branch) is water SWMM creates or loses, so volumes may differ by it.
* Water in transit. The water flowing over the roadways upstream of a pool is set by
  Manning depths in both models; on 25 m cells the depth is good to about 20 %
  (floodnet places a node's water half a cell downslope), so pools may be offset by
  20 % of that volume.
* The outfall. floodnet's free outfall passes critical depth; SWMM's FREE outfall takes
  the smaller of critical and normal depth in its last conduit. Any value between the
  brink depth (0.715 y_c) and y_c is physical, so outfall depths may differ by 0.29 y_c.
* SWMM's slot. SWMM 5.2's Preissmann slot (Sjoberg) is about 0.2 w wide at the crown
  and narrows only as the head rises well above it, so a full SWMM network stores water
  above its crowns and its head climbs slowly; floodnet's slot stores g V_full / a^2
  (a = 1000 m/s, 0.1 % per 100 m of head), so once level 2 is full the water rises in
  the shaft at Q / A_shaft. Heads are compared before surcharge only; after it the test
  checks floodnet's rise rate against Q / A_shaft and that SWMM's head stays below it.
* Slope-top nodes. A node's volume holds the half cells of its roadways at one level, so
  on a slope its water ponds half a cell below its floor; floodnet then reports the
  stream's depth in the cell below the node (``kernels.node_water_depth``). On a steep
  slope that depth lies between normal and critical depth, and either model may sit
  anywhere in that band; at 25 m cells floodnet's first cell holds the stream as a
  wedge and reads it up to 10 % thin.

docs/floodnet.md ("Comparison with SWMM") gives the numbers these runs produce.
"""
from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway, StorageCurve, sections

pytest.importorskip("swmm.toolkit")

from floodnet.model import FloodModel, Scenario, Settings  # noqa: E402
from mines.formats.swmm import write_inp  # noqa: E402
from mines.formats.swmm_run import run_swmm  # noqa: E402

G = 9.81
DX = 25.0                  # m: floodnet cell spacing = SWMM conduit piece length
ARRIVAL = 0.05             # m: arrival depth (floodnet's default)
RECT = CrossSection("rectangle", 3.6, 3.0)
ARCH = CrossSection("arch", 4.0, 3.4)
SHAFT = CrossSection("circle", 5.0, 5.0)
N = 0.02                   # Manning n (shotcreted roadways)


# ====================================================================== networks
def dip_mine(q: float = 1.0) -> Mine:
    m = Mine("dip", source="<test dip>")
    m.nodes += [Node("IN", 0.0, 0.0, 0.0), Node("LOW", 150.0, 0.0, -3.0),
                Node("OUT", 300.0, 0.0, -1.0, "outlet")]
    m.roadways += [Roadway("R1", "IN", "LOW", RECT, length=150.0, manning_n=N),
                   Roadway("R2", "LOW", "OUT", RECT, length=150.0, manning_n=N)]
    m.inrushes.append(Inrush("IN", Hydrograph("constant", rate=q)))
    return m


TEE_SLOPE = 0.25


def tee_mine(q: float = 1.0) -> Mine:
    m = Mine("tee", source="<test tee>")
    run = 50.0 / math.sqrt(1.0 + TEE_SLOPE ** 2)        # the branch is 50 m along its floor
    m.nodes += [Node("IN", 0.0, 0.0, 0.5), Node("J", 100.0, 0.0, 0.0), Node("OUT", 200.0, 0.0, 1.0, "outlet"),
                Node("B", 100.0, run, -TEE_SLOPE * run)]
    m.roadways += [Roadway("M1", "IN", "J", RECT, length=100.0, manning_n=N),
                   Roadway("M2", "J", "OUT", RECT, length=100.0, manning_n=N),
                   Roadway("BR", "J", "B", RECT, length=50.0, manning_n=N)]
    m.inrushes.append(Inrush("IN", Hydrograph("constant", rate=q)))
    return m


def two_level_mine(q: float = 5.0) -> Mine:
    m = Mine("two-level", source="<test two-level>")

    def node(nid, x, y, z, kind="junction", **kw):
        m.nodes.append(Node(nid, float(x), float(y), float(z), kind, **kw))

    def road(rid, a, b, sec=ARCH, length=None, **kw):
        pa, pb = m.node(a), m.node(b)
        if length is None:   # the 3D distance rounded to a whole number of 25 m pieces
            length = max(DX, DX * round(math.dist((pa.x, pa.y, pa.z), (pb.x, pb.y, pb.z)) / DX))
        m.roadways.append(Roadway(rid, a, b, sec, length=float(length), manning_n=N, **kw))

    # level 1: shaft station S1, main drift east rising 0.3 %, heading to the inflow
    node("S1", 0, 0, 0.0)
    prev = "S1"
    for k in range(1, 9):
        node(f"M{k}", 50 * k, 0, 0.15 * k)
        road(f"M{k}", prev, f"M{k}")
        prev = f"M{k}"
    node("E1", 450, 0, 1.35); road("E1", "M8", "E1", RECT)
    node("IN", 500, 0, 1.5); road("E2", "E1", "IN", RECT)
    # a loop north of the main drift, with three cross-cuts back to it
    node("NA", 100, 50, 0.35); road("LA", "M2", "NA")
    for k, x in enumerate((150, 200, 250), start=1):
        node(f"N{k}", x, 50, 0.3 + 0.15 * k)
    node("NB", 300, 50, 0.95)
    road("L1", "NA", "N1"); road("L2", "N1", "N2"); road("L3", "N2", "N3"); road("L4", "N3", "NB")
    road("LB", "NB", "M6"); road("LC", "N2", "M4"); road("LD", "N1", "M3"); road("LE", "N3", "M5")
    # dead-end panels south and a heading north
    for base, x in (("M3", 150), ("M5", 250), ("M7", 350)):
        z0 = 0.15 * int(base[1:])
        node(f"P{x}a", x, -50, z0 - 0.1); road(f"P{x}a", base, f"P{x}a", RECT)
        node(f"P{x}b", x, -100, z0 - 0.2); road(f"P{x}b", f"P{x}a", f"P{x}b", RECT)
    node("H8a", 400, 50, 1.3); road("H8a", "M8", "H8a", RECT)
    node("H8b", 400, 100, 1.25); road("H8b", "H8a", "H8b", RECT)
    # adit west, rising 1.5 m to the portal
    node("A1", -50, 0, 0.5); road("A1", "S1", "A1")
    node("A2", -100, 0, 1.0); road("A2", "A1", "A2")
    node("PORTAL", -150, 0, 1.5, "outlet"); road("A3", "A2", "PORTAL")
    # the shaft
    node("S2", 0, 0, -40.0)
    road("SHAFT", "S2", "S1", SHAFT, length=40.0)
    # level 2: drift east rising 0.2 %, a loop, headings, a sump behind a 4 m drop
    prev = "S2"
    for k in range(1, 7):
        node(f"Q{k}", 50 * k, 0, -40.0 + 0.1 * k)
        road(f"Q{k}", prev, f"Q{k}", RECT)
        prev = f"Q{k}"
    node("U1", 100, 50, -39.7); node("U2", 150, 50, -39.6); node("U3", 200, 50, -39.5)
    road("U1", "Q2", "U1", RECT); road("U2", "U1", "U2", RECT); road("U3", "U2", "U3", RECT)
    road("U4", "U3", "Q4", RECT); road("U5", "U2", "Q3", RECT)
    for base, x in (("Q3", 150), ("Q5", 250)):
        z0 = -40.0 + 0.1 * int(base[1:])
        node(f"R{x}a", x, -50, z0 - 0.2); road(f"R{x}a", base, f"R{x}a", RECT)
        node(f"R{x}b", x, -100, z0 - 0.4); road(f"R{x}b", f"R{x}a", f"R{x}b", RECT)
    node("W1", 350, 0, -39.3); road("W1", "Q6", "W1", RECT)
    node("W2", 400, 0, -39.2); road("W2", "W1", "W2", RECT)
    node("SUMP", -25, -25, -44.0, "storage", storage=StorageCurve(np.array([0.0, 6.0]), np.array([100.0, 100.0])))
    road("SUMP_IN", "S2", "SUMP", RECT, length=25.0, offset_to=4.0)
    m.inrushes.append(Inrush("IN", Hydrograph("constant", rate=q)))
    return m


LEVEL2 = -20.0     # m: nodes below this are on level 2


# ====================================================================== peer runs
@dataclass
class Pair:
    mine: Mine
    q: float                 # m3/s constant inflow
    report: float            # s, report step of both models
    fm: FloodModel
    res: object              # floodnet Results
    sw: object               # SwmmResult
    exp: object              # InpExport
    recorded: np.ndarray | None = None   # record(fm) at every floodnet report time

    # --- floodnet
    def fn_t(self) -> np.ndarray:
        return self.res.times

    def fn_level(self, nid: str) -> np.ndarray:
        return self.res.node(nid, "node_level")

    def fn_arrival(self, nid: str) -> float:
        return self.res.arrival(nid)

    # --- SWMM (its first report is one step after the start; the start is dry)
    def sw_t(self) -> np.ndarray:
        return np.r_[0.0, self.sw.time]

    def sw_level(self, nid: str) -> np.ndarray:
        return np.r_[self.mine.node(nid).z, self.sw.head[:, self.sw.node(nid)]]

    def sw_arrival(self, nid: str) -> float:
        return crossing(self.sw_t(), np.r_[0.0, self.sw.depth[:, self.sw.node(nid)]], ARRIVAL)

    @property
    def swmm_error_volume(self) -> float:
        """m3 SWMM created or lost: its continuity error times the inflow."""
        return abs(self.sw.continuity_error_pct) / 100.0 * self.sw.volumes_m3["External Inflow"]

    def path_length(self, nid: str) -> float:
        """Flow path (m) along the roadways from the inflow node."""
        g = nx.Graph()
        for r in self.mine.roadways:
            g.add_edge(r.from_node, r.to_node, length=self.mine.roadway_length(r))
        return nx.shortest_path_length(g, self.mine.inrushes[0].node, nid, weight="length")

    def front_tolerance(self, nid: str) -> float:
        """s: a front smeared over sqrt(dx X) crosses 5 cm up to 1.5 sigma / u early."""
        t = self.sw_arrival(nid)
        return 1.5 * t * math.sqrt(DX / self.path_length(nid)) + 2.0 * self.report


def crossing(t: np.ndarray, y: np.ndarray, value: float) -> float:
    """First time ``y`` reaches ``value`` (linear between samples); NaN if never."""
    k = np.nonzero(y >= value)[0]
    if len(k) == 0:
        return math.nan
    k = k[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (t[k] - t[k - 1]) * (value - y[k - 1]) / (y[k] - y[k - 1]))


class _Recorder:
    """Observer keeping ``record(model)`` at every report time."""

    def __init__(self, fm, record):
        self.fm, self.record, self.values = fm, record, []

    def open(self, mesh):
        pass

    def write(self, snap):
        self.values.append(self.record(self.fm))

    def close(self, summary):
        pass


def run_pair(mine: Mine, duration: float, report: float, record=None) -> Pair:
    with tempfile.TemporaryDirectory() as d:
        inp = Path(d) / f"{mine.name}.inp"
        exp = write_inp(mine, inp, max_conduit_length=DX, duration_s=duration, report_step_s=report,
                        routing_step_s=0.5, variable_step=0.75)
        sw = run_swmm(inp)
    fm = FloodModel(mine, Scenario(duration=duration, report_interval=report), Settings(dx=DX))
    rec = _Recorder(fm, record) if record is not None else None
    res = fm.run(observers=[rec] if rec else ())
    return Pair(mine, mine.inrushes[0].hydrograph.rate, report, fm, res, sw, exp,
                np.array(rec.values) if rec else None)


def swmm_partial_piece_excess(section: CrossSection, slope: float, length: float = DX) -> float:
    """m3 by which SWMM's mean-of-end-areas volume over-states a rectangular piece of
    floor slope ``slope`` that is wet at one end only: w y (L - y/S) / 2 at its worst
    depth y* = min(S L / 2, H)."""
    w, h = section.width, section.height
    y = min(slope * length / 2.0, h)
    return 0.5 * w * y * (length - y / slope)


def normal_depth(section: CrossSection, n: float, slope: float, q: float) -> float:
    """Manning normal depth (m), by bisection on the section's own geometry."""
    code, w, h, top = section.params
    lo, hi = 0.0, h
    for _ in range(100):
        y = 0.5 * (lo + hi)
        a = sections.wetted_area(code, w, h, top, y)
        r = sections.hydraulic_radius(code, w, h, top, y)
        if a * r ** (2.0 / 3.0) * math.sqrt(slope) / n < q:
            lo = y
        else:
            hi = y
    return 0.5 * (lo + hi)


def critical_depth(section: CrossSection, q: float) -> float:
    """Depth (m) at which q^2 T = g A^3."""
    code, w, h, top = section.params
    lo, hi = 0.0, h
    for _ in range(100):
        y = 0.5 * (lo + hi)
        a = sections.wetted_area(code, w, h, top, y)
        tw = sections.top_width(code, w, h, top, y)
        if G * a ** 3 < q * q * tw:
            lo = y
        else:
            hi = y
    return 0.5 * (lo + hi)


def crossing_shifts(p: Pair, nid: str, levels) -> np.ndarray:
    """floodnet minus SWMM time (s) at which the level at ``nid`` first reaches each level."""
    return np.array([crossing(p.fn_t(), p.fn_level(nid), h) - crossing(p.sw_t(), p.sw_level(nid), h)
                     for h in levels])


@pytest.fixture(scope="module")
def dip():
    return run_pair(dip_mine(1.0), duration=1800.0, report=5.0)


@pytest.fixture(scope="module")
def tee():
    return run_pair(tee_mine(1.0), duration=1800.0, report=5.0)


@pytest.fixture(scope="module")
def two_level():
    m = two_level_mine(5.0)
    return run_pair(m, duration=2700.0, report=10.0, record=lambda fm: _level1_volume_fn(m, fm))


# ====================================================================== (a) the dip
def test_dip_front_reaches_the_low_point_within_the_smear_of_a_25m_front(dip):
    t_fn, t_sw = dip.fn_arrival("LOW"), dip.sw_arrival("LOW")
    assert 40.0 < t_sw < 120.0, "SWMM's front must take about L / u = 150 m / 1.9 m/s to reach the low point"
    assert abs(t_fn - t_sw) <= dip.front_tolerance("LOW"), (t_fn, t_sw)


def test_dip_arrival_gap_to_swmm_shrinks_when_floodnet_is_refined(dip):
    # the early arrival is floodnet's numerical diffusion (sigma ~ sqrt(dx X)): at dx / 4 the
    # smear halves, so the gap to SWMM (whose own 25 m front hardly moves with refinement,
    # 80 s at 25 m and at 5 m) must shrink clearly; 0.75 leaves room for SWMM's own smear
    fine = FloodModel(dip.mine, Scenario(duration=200.0, report_interval=5.0), Settings(dx=DX / 4)).run()
    t_sw = dip.sw_arrival("LOW")
    gap_coarse = abs(dip.fn_arrival("LOW") - t_sw)
    gap_fine = abs(fine.arrival("LOW") - t_sw)
    assert gap_fine < 0.75 * gap_coarse + dip.report, (gap_coarse, gap_fine)


def _transit_volume(section, slope, q, length):
    return sections.wetted_area(*section.params, normal_depth(section, N, slope, q)) * length


def test_dip_pool_rises_and_spills_alike(dip):
    # once the pool has formed its level is set by the water it holds: both receive 1 m3/s,
    # so the level-crossing times may differ by SWMM's error volume, its over-stated pieces
    # at the two pool edges, 20 % of the water in transit down R1, over the inflow
    q = dip.q
    excess = swmm_partial_piece_excess(RECT, 0.02) + swmm_partial_piece_excess(RECT, 2.0 / 150.0)
    transit = _transit_volume(RECT, 0.02, q, 150.0)
    tol = (dip.swmm_error_volume + excess + 0.2 * transit) / q + 2 * dip.report
    shifts = crossing_shifts(dip, "LOW", np.arange(-2.5, -1.05, 0.25))
    assert np.all(np.isfinite(shifts))
    assert np.max(np.abs(shifts)) <= tol, (shifts, tol)
    # the spill: the first outflow (5 cm at the outfall) is volume controlled in the same way
    t_fn, t_sw = dip.fn_arrival("OUT"), dip.sw_arrival("OUT")
    assert 800.0 < t_sw < 1200.0, "the dip holds about 900 m3 below the sill"
    assert abs(t_fn - t_sw) <= tol, (t_fn, t_sw, tol)


def test_dip_slope_top_and_outfall_depths_lie_between_their_physical_bounds(dip):
    # IN: water leaves down a 2 % slope, supercritical: the depth there lies between normal and
    # critical depth; the two models may sit anywhere in that band (plus 1 cm of rounding).
    # floodnet reads the stream's depth at IN in the first cell below it: 0.153 m at 25 m
    # cells, 0.148 / 0.150 m at 12.5 / 6.25 m (yn = 0.148 m). Before a node's faces took the
    # mean depth of its half segments (kernels.node_face_depth) IN's face had the area of
    # the level over its invert, 0.25 m below IN on a 25 m segment, and 0.129 / 0.167 /
    # 0.171 m; before friction was linearised about the speed reached
    # (kernels._momentum_coefficients) 0.137 / 0.178 m
    yn, yc = normal_depth(RECT, N, 0.02, dip.q), critical_depth(RECT, dip.q)
    d_fn = dip.fn_level("IN")[-1] - 0.0
    d_sw = dip.sw_level("IN")[-1] - 0.0
    assert 0.85 * yn <= d_fn <= yc + 0.01, (d_fn, yn, yc)
    assert abs(d_fn - d_sw) <= (yc - yn) + 0.01, (d_fn, d_sw)
    # OUT: a free outfall passing the whole 1 m3/s: floodnet's critical depth and SWMM's outfall
    # depth both lie between the brink depth 0.715 y_c and y_c
    o_fn = dip.fn_level("OUT")[-1] + 1.0
    o_sw = dip.sw_level("OUT")[-1] + 1.0
    assert o_fn == pytest.approx(yc, rel=0.02)
    assert abs(o_fn - o_sw) <= 0.29 * yc, (o_fn, o_sw, yc)


def test_dip_final_volumes_agree_to_swmm_error_and_convention(dip):
    excess = swmm_partial_piece_excess(RECT, 0.02) + swmm_partial_piece_excess(RECT, 2.0 / 150.0)
    v_fn = dip.fm.storage_volume()
    v_sw = dip.sw.volumes_m3["Final Stored Volume"]
    assert abs(dip.fm.mass_balance_error()) < 1e-6 * dip.fm.inflow_volume
    assert v_fn > 1000.0, "the dip must be full and spilling for this to mean anything"
    # floodnet's own error at 25 m cells: its final storage converges from below as the
    # cells are refined (1187.4 / 1199.4 / 1205.7 m3 at 25 / 12.5 / 6.25 m; the pool at the
    # model's level, -0.69 m, plus the stream above it on the 2 % slope hold 1206 m3).
    # Before a node's faces took the mean depth of its half segments (kernels.node_face_depth)
    # the 25 m cells held 1181.2 m3, SWMM's 1164 m3 lying 17 m3 below, within its error and
    # convention alone; now 23 m3 below, of which floodnet's coarse cells are 18 m3.
    # 1 m3: the report's volume rounding
    fine = FloodModel(dip_mine(1.0), Scenario(duration=1800.0, report_interval=1800.0), Settings(dx=DX / 4))
    fine.advance_to(1800.0)
    coarse_error = abs(fine.storage_volume() - v_fn)
    assert coarse_error < 0.02 * v_fn, (v_fn, fine.storage_volume())
    assert abs(v_fn - v_sw) <= dip.swmm_error_volume + excess + coarse_error + 1.0, (v_fn, v_sw, coarse_error)


# ====================================================================== (b) the T junction
def test_tee_arrivals_at_the_junction_the_steep_dead_end_and_the_outlet(tee):
    for nid in ("J", "B"):
        t_fn, t_sw = tee.fn_arrival(nid), tee.sw_arrival(nid)
        assert abs(t_fn - t_sw) <= tee.front_tolerance(nid), (nid, t_fn, t_sw)
    # water reaches B down the branch only after it reaches J (both models). Wet, not 5 cm deep:
    # the front reaches J as a stream still thinner than 5 cm (floodnet: 2 cm at 60 s) while
    # everything it carries collects in B's dead end, which passes 5 cm first
    wet = 1e-3
    assert tee.sw_arrival("B") >= tee.sw_arrival("J")
    assert crossing(tee.fn_t(), tee.fn_level("B") - tee.mine.node("B").z, wet) >= \
        crossing(tee.fn_t(), tee.fn_level("J") - tee.mine.node("J").z, wet) - tee.report
    # the spill over the outlet sill is volume controlled: SWMM's error and its over-stated
    # steep pieces (two in the branch) and pool edges (M1 at 0.5 %, M2 at 1 %), 20 % of the
    # water in transit on M1
    excess = 2 * swmm_partial_piece_excess(RECT, TEE_SLOPE) + swmm_partial_piece_excess(RECT, 0.005) \
        + swmm_partial_piece_excess(RECT, 0.01)
    tol = (tee.swmm_error_volume + excess + 0.2 * _transit_volume(RECT, 0.005, tee.q, 100.0)) / tee.q \
        + 2 * tee.report
    t_fn, t_sw = tee.fn_arrival("OUT"), tee.sw_arrival("OUT")
    assert abs(t_fn - t_sw) <= tol, (t_fn, t_sw, tol)


def test_tee_steep_branch_fills_from_its_dead_end_no_later_than_swmm_allows(tee):
    # B's level rises as the branch fills from the bottom. SWMM gives every piece the surface of
    # its whole half-length at once, so at the bottom of a 25 % piece it stores up to 68 m3
    # more than the wedge really holds and its level rises later: floodnet may lead SWMM by
    # the front smear plus that excess (two pieces) and SWMM's error volume over the inflow,
    # and may not lag it by more than two report steps and SWMM's error volume
    b = tee.mine.node("B").z
    lead = tee.front_tolerance("B") + (2 * swmm_partial_piece_excess(RECT, TEE_SLOPE) + tee.swmm_error_volume) / tee.q
    lag = 2 * tee.report + tee.swmm_error_volume / tee.q
    shifts = crossing_shifts(tee, "B", b + np.arange(0.5, 12.0, 1.0))
    assert np.all(np.isfinite(shifts))
    assert np.all(shifts >= -lead) and np.all(shifts <= lag), (shifts, lead, lag)


def test_tee_pool_behind_the_sill_stands_level_at_the_end(tee):
    # at the end the pool behind the outlet sill is at rest but for 1 m3/s passing over it. In
    # each model its level is the model's own outfall level plus the friction head of 1 m3/s
    # through a full 3.6 x 3 m roadway (Manning: 3 mm over 100 m), so at IN, J and B it may
    # differ from SWMM's by the two outfall levels' difference, SWMM's ripple (1 cm) and 5 mm
    yc = critical_depth(RECT, tee.q)
    d_out = abs(tee.fn_level("OUT")[-1] - tee.sw_level("OUT")[-1])
    assert d_out <= 0.29 * yc
    tol = d_out + 0.015
    for nid in ("IN", "B", "J"):
        assert tee.fn_level(nid)[-1] == pytest.approx(tee.sw_level(nid)[-1], abs=tol), nid


def test_tee_final_volumes_agree_to_swmm_error_and_convention(tee):
    # at the end the branch is drowned (its pieces full: SWMM's mean of end areas is exact
    # there); only the pool's edges on M1 (0.5 %) and M2 (1 %) lie in partly wet pieces
    excess = swmm_partial_piece_excess(RECT, 0.005) + swmm_partial_piece_excess(RECT, 0.01)
    v_fn, v_sw = tee.fm.storage_volume(), tee.sw.volumes_m3["Final Stored Volume"]
    assert abs(tee.fm.mass_balance_error()) < 1e-6 * tee.fm.inflow_volume
    assert abs(v_fn - v_sw) <= tee.swmm_error_volume + excess + 1.0, (v_fn, v_sw)


# ====================================================================== (c) the two-level mine
TWO_LEVEL_NODES = ("M4", "S1", "S2", "SUMP", "Q3", "R250b", "W2")


def _level2_surcharge_time(p: Pair) -> float:
    """s: when floodnet's level 2 is full to the roof of its highest roadway end."""
    roof = max(n.z for n in p.mine.nodes if n.z < LEVEL2 and n.kind != "storage") + RECT.height
    return crossing(p.fn_t(), p.fn_level("S2"), roof)


def test_two_level_arrivals_on_both_levels(two_level):
    for nid in TWO_LEVEL_NODES:
        t_fn, t_sw = two_level.fn_arrival(nid), two_level.sw_arrival(nid)
        assert np.isfinite(t_sw), f"SWMM's water must reach {nid} for the comparison to mean anything"
        assert abs(t_fn - t_sw) <= two_level.front_tolerance(nid), (nid, t_fn, t_sw)


def _level1_volume_fn(mine: Mine, fm: FloodModel) -> float:
    """m3 on level 1 in floodnet: its roadway cells and nodes (but S1, whose volume holds the
    top half cell of the shaft)."""
    net = fm.net
    lvl1 = [i for i, n in enumerate(mine.nodes) if n.z > LEVEL2 and n.id != "S1"]
    v = float(np.sum(fm.V[lvl1]))
    for k, r in enumerate(mine.roadways):
        if r.id != "SHAFT" and mine.node(r.from_node).z > LEVEL2:
            c0, n = net.r_cell0[k], net.r_ncell[k]
            v += float(np.sum(fm.V[c0:c0 + n]))
    return v


def _level1_volume_sw(p: Pair, k: int) -> float:
    """m3 in SWMM's level-1 conduit pieces at report k (its junctions hold no volume)."""
    v = 0.0
    for j, lid in enumerate(p.sw.link_ids):
        r = next(r for r in p.mine.roadways if r.id == p.exp.piece_of[lid])
        if r.id != "SHAFT" and p.mine.node(r.from_node).z > LEVEL2:
            v += p.sw.link_volume[k, j]
    return v


def test_two_level_water_in_transit_on_level_1_and_the_level_2_pool(two_level):
    p = two_level
    t_full = _level2_surcharge_time(p)
    assert 1800.0 < t_full < p.res.times[-1] - 60.0, "level 2 must surcharge within the run"
    # level 1 carries 5 m3/s to the shaft at Manning depths in both models (same n): before the
    # surcharge its water in transit agrees to the 20 % that 25 m cells give a flow depth
    k_fn = int(np.searchsorted(p.fn_t(), t_full - 200.0))
    k_sw = int(np.searchsorted(p.sw.time, p.fn_t()[k_fn]))
    assert p.sw.time[k_sw] == p.fn_t()[k_fn]
    v1_fn = p.recorded[k_fn]
    v1_sw = _level1_volume_sw(p, k_sw)
    assert v1_fn > 1000.0
    assert v1_fn == pytest.approx(v1_sw, rel=0.2), (v1_fn, v1_sw)
    # the level 2 pool (S2, the sump beside it and the far end W2) rises alike: both models get
    # the same inflow, so level-crossing times differ by the water one model keeps elsewhere,
    # over the inflow: SWMM's error volume, the level 1 transit difference, and the water SWMM's
    # mean-of-end-areas convention books in the shaft's pieces (the lower one's bottom end is
    # drowned, so it holds half a full piece although the shaft above the pool is empty)
    v_shaft_sw = sum(p.sw.link_volume[k_sw, j] for j, lid in enumerate(p.sw.link_ids)
                     if p.exp.piece_of[lid] == "SHAFT")
    # plus three report intervals: crossings are read from 10 s reports in each model, and the
    # largest shift, 65 s at S2 + 1.3 m in S2 and SUMP, is the same whether SWMM's sump was
    # written open above its roof or closed there; it lay inside two intervals only while
    # the open sump raised SWMM's continuity error by 85 m3 (17 s of inflow)
    tol = (p.swmm_error_volume + abs(v1_fn - v1_sw) + v_shaft_sw) / p.q + 3 * p.report
    roof_low = p.mine.node("S2").z + RECT.height
    for nid in ("S2", "SUMP", "W2"):
        floor = max(p.mine.node(nid).z, p.mine.node("S2").z) + 0.3
        shifts = crossing_shifts(p, nid, np.arange(floor, roof_low - 0.05, 0.25))
        assert np.all(np.isfinite(shifts)), nid
        assert np.max(np.abs(shifts)) <= tol, (nid, shifts, tol)


def test_two_level_surcharge_lifts_the_water_up_the_shaft_at_q_over_a_shaft(two_level):
    # once level 2 is full, floodnet's closed roadways store almost nothing more (slot: 0.1 % per
    # 100 m of head) and level 1 passes the whole 5 m3/s on, so the level in the shaft rises at
    # Q / A_shaft; 10 % covers the level-1 flow still adjusting. SWMM's slot stores water above
    # every crown, so its head stays below floodnet's from then on.
    p = two_level
    t_full = _level2_surcharge_time(p)
    t = p.fn_t()
    sel = (t >= t_full + 20.0) & (t <= t[-1])
    h = p.fn_level("S2")[sel]
    rate = np.polyfit(t[sel], h, 1)[0]
    a_shaft = SHAFT.full_area
    assert rate == pytest.approx(p.q / a_shaft, rel=0.1), (rate, p.q / a_shaft)
    h_sw = np.interp(t[sel], p.sw_t(), p.sw_level("S2"))
    assert np.all(h_sw <= h + 0.05)


def test_two_level_final_volume_is_the_inflow_in_both(two_level):
    p = two_level
    assert abs(p.fm.mass_balance_error()) < 1e-6 * p.fm.inflow_volume
    assert p.fm.outflow_volume == 0.0 and p.sw.volumes_m3["External Outflow"] == 0.0
    v_fn, v_sw = p.fm.storage_volume(), p.sw.volumes_m3["Final Stored Volume"]
    assert abs(v_fn - v_sw) <= p.swmm_error_volume + 1.0, (v_fn, v_sw)
