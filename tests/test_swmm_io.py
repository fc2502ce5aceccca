"""SWMM .inp import/export (mines.formats.swmm) and the SWMM peer runner (swmm_run).

Tolerances: write_inp prints every float with repr(), which float() reads back to the
same double, so most round-trip quantities are compared exactly or to 1e-12 relative
(the CUSTOM trapezoid stores width/height ratios, which can lose an ulp on the way
back). Looser tolerances are justified where they appear.
"""
from __future__ import annotations

import glob
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import mines
from mines import MineError
from mines.formats.swmm import FLAT_CURVE_HEAD, FLOW_FACTORS, FT, SwmmImportWarning, read_inp, write_inp
from mines.model import Hydrograph, Inrush, Mine

DATA = Path(__file__).parent / "data"
DURATION = 3600.0          # s, simulated period written into exported files
REL = 1e-12


def _read_strict(path) -> Mine:
    """Read a file that must need no approximation: any SwmmImportWarning fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", SwmmImportWarning)
        return read_inp(path)


def _read_quiet(path) -> Mine:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SwmmImportWarning)
        return read_inp(path)


def _total_volume(inrushes, node, t0, t1) -> float:
    return sum(i.hydrograph.volume(t0, t1) for i in inrushes if i.node == node)


def _total_rate(inrushes, node, t) -> float:
    return sum(i.hydrograph.q(t) for i in inrushes if i.node == node)


# ------------------------------------------------------------------ round trips
@pytest.mark.parametrize("name", mines.builtin_names())
def test_round_trip_keeps_nodes_roadways_pumps_and_inflow_volumes(name, tmp_path):
    """Mine -> .inp -> Mine keeps node positions, elevations, kinds and storage, roadway
    ends, lengths, full areas, Manning n, offsets and losses, pump curves and switching
    depths, and the inrush volumes over the exported period; and reading our own
    export needs no approximation (no warning)."""
    m = mines.load(name)
    p = tmp_path / f"{name}.inp"
    write_inp(m, p, duration_s=DURATION)
    m2 = _read_strict(p)
    assert mines.validate(m2).errors == []
    assert m2.name == m.name

    a, b = {n.id: n for n in m.nodes}, {n.id: n for n in m2.nodes}
    assert set(a) == set(b)
    for nid, n in a.items():
        n2 = b[nid]
        assert (n2.x, n2.y, n2.z, n2.kind) == (n.x, n.y, n.z, n.kind), nid
        assert n2.area == n.area and n2.outlet == n.outlet and n2.fixed_level == n.fixed_level, nid
        if n.storage is not None:
            # the export appends a row at the max depth holding the last area: the same
            # piecewise-linear function, so volumes agree at every depth
            top = float(n.storage.depth[-1])
            for y in np.linspace(0.0, 3.0 * top, 31):
                assert n2.storage.volume(y) == pytest.approx(n.storage.volume(y), rel=REL, abs=1e-9), (nid, y)

    ra, rb = {r.id: r for r in m.roadways}, {r.id: r for r in m2.roadways}
    assert set(ra) == set(rb)
    idx = m.node_index()
    for rid, r in ra.items():
        r2 = rb[rid]
        assert (r2.from_node, r2.to_node, r2.section.shape) == (r.from_node, r.to_node, r.section.shape), rid
        assert r2.length == m.roadway_length(r, idx), rid
        assert r2.section.full_area == pytest.approx(r.section.full_area, rel=REL), rid
        assert (r2.section.width, r2.section.height) == pytest.approx((r.section.width, r.section.height), rel=REL)
        if r.section.shape == "trapezoid":
            assert r2.section.top_width == pytest.approx(r.section.top_width, rel=REL), rid
        assert (r2.manning_n, r2.offset_from, r2.offset_to, r2.entry_loss, r2.exit_loss) == \
               (r.manning_n, r.offset_from, r.offset_to, r.entry_loss, r.exit_loss), rid

    pa, pb = {p.id: p for p in m.pumps}, {p.id: p for p in m2.pumps}
    assert set(pa) == set(pb)
    for pid, pu in pa.items():
        pu2 = pb[pid]
        assert (pu2.node, pu2.to_node, pu2.on_depth, pu2.off_depth) == (pu.node, pu.to_node, pu.on_depth,
                                                                          pu.off_depth)
        for lift in np.linspace(0.0, float(pu.curve[-1, 0]), 53):
            assert pu2.flow(lift) == pytest.approx(pu.flow(lift), rel=REL, abs=1e-15), (pid, lift)

    # inflow volumes are exact up to every time-series point (constant and ramp pieces are
    # linear; a decay's samples are scaled so each segment's volume is exact: 1e-9 allows
    # for rounding over the sum); between points, and pointwise, a decay is within the
    # sampling tolerance of 1e-5
    for node in {i.node for i in m.inrushes}:
        knots = sorted({float(t) for i in m2.inrushes if i.node == node and i.hydrograph.kind == "table"
                        for t in i.hydrograph.times} | {DURATION})
        for t1 in knots:
            assert _total_volume(m2.inrushes, node, 0.0, t1) == pytest.approx(
                _total_volume(m.inrushes, node, 0.0, t1), rel=1e-9, abs=1e-12), (node, t1)
        for t in np.linspace(1.234, DURATION, 37):
            assert _total_volume(m2.inrushes, node, 0.0, t) == pytest.approx(
                _total_volume(m.inrushes, node, 0.0, t), rel=1e-5)
            assert _total_rate(m2.inrushes, node, t) == pytest.approx(_total_rate(m.inrushes, node, t), rel=1e-5)


def test_a_storage_chamber_keeps_its_roof_through_swmm(tmp_path):
    """The last row of a storage table is the chamber's roof. The export held the last area
    up to the head room, so SWMM's chamber, and the mine read back, were open above it (a
    refuge's first water 8 min later). Now SWMM's area drops to its minimum just above the
    roof, as for a chamber junction, even under a higher roadway crown (SWMM would raise a
    surcharged storage's full depth to it), and the table reads back row for row."""
    from mines.formats.swmm import _MIN_SURFAREA
    m = Mine("roof", source="<test>")
    m.nodes += [mines.Node("S", 0.0, 0.0, 0.0, "storage",
                           storage=mines.StorageCurve(np.array([0.0, 2.0]), np.array([100.0, 200.0]))),
                mines.Node("OUT", 50.0, 0.0, -0.5, "outlet")]
    m.roadways.append(mines.Roadway("R", "S", "OUT", mines.CrossSection("rectangle", 3.0, 3.0), manning_n=0.02))
    m.inrushes.append(Inrush("S", Hydrograph("constant", rate=1.0)))
    p = tmp_path / "roof.inp"
    write_inp(m, p, duration_s=DURATION)
    back = _read_strict(p).node("S").storage
    assert np.array_equal(back.depth, [0.0, 2.0]) and np.array_equal(back.area, [100.0, 200.0])
    rows = [ln.split() for ln in p.read_text().splitlines() if ln.startswith("mf_storage_1")]
    areas = [float(r[-1]) for r in rows]
    assert areas[:2] == [100.0, 200.0] and areas[2:] == pytest.approx([_MIN_SURFAREA] * 2, rel=REL)
    # the demo's chambers too
    d = mines.load("demo")
    write_inp(d, tmp_path / "demo.inp", duration_s=DURATION)
    b = _read_strict(tmp_path / "demo.inp")
    for n in (n for n in d.nodes if n.kind == "storage"):
        assert np.array_equal(b.node(n.id).storage.depth, n.storage.depth)
        assert np.array_equal(b.node(n.id).storage.area, n.storage.area)


def test_pump_out_of_the_mine_round_trips_through_a_tagged_discharge_outfall(tmp_path):
    """A pump with no delivery node is written as a pump into an added outfall at the
    mine's highest node floor (where floodnet measures its lift to), and comes back as a
    pump out of the mine without that node."""
    m = mines.load("demo")
    exp = write_inp(m, tmp_path / "demo.inp")
    out = exp.discharge_nodes["P1"]
    text = (tmp_path / "demo.inp").read_text()
    assert re.search(rf"^{re.escape(out)} \S+ FREE NO$", text, re.M)
    assert float(re.search(rf"^{re.escape(out)} (\S+) FREE", text, re.M).group(1)) == max(n.z for n in m.nodes)
    m2 = _read_strict(tmp_path / "demo.inp")
    assert out not in {n.id for n in m2.nodes}
    assert m2.pumps[0].to_node is None


def test_several_time_varying_inrushes_at_one_node_merge_into_one_exact_series(tmp_path):
    """SWMM takes one FLOW inflow per node, so the inrushes at a node are summed into
    one series plus baseline. At IN (a ramp that stops, a late-starting table, a
    constant) the volume up to every series point equals the hydrographs' to 1e-9
    relative: steps are 1 ms ramps centred on the step, exact but for a
    slope * (1 ms)^2 term, far below the 1e-8 m^3 allowed, while an uncentred 1 ms step
    would be off by ~5e-4 m^3. At H2 (a decay and a constant, both stopping, and a ramp)
    the volume at any time is within the decay's 1e-5 sampling tolerance."""
    m = mines.load("scene_horizontal")
    m.inrushes = [Inrush("IN", Hydrograph("ramp", rate=2.0, ramp_time=300.0, stop_time=1500.0)),
                  Inrush("IN", Hydrograph("table", times=np.array([600.0, 900.0, 2000.0]),
                                          rates=np.array([0.5, 1.0, 0.2]))),
                  Inrush("IN", Hydrograph("constant", rate=0.25)),
                  Inrush("H2", Hydrograph("decay", rate=1.5, tau=900.0, stop_time=2500.0)),
                  Inrush("H2", Hydrograph("constant", rate=0.1, stop_time=700.0)),
                  Inrush("H2", Hydrograph("ramp", rate=0.3, ramp_time=1000.0))]
    write_inp(m, tmp_path / "many.inp", duration_s=DURATION)
    m2 = _read_strict(tmp_path / "many.inp")
    for node in ("IN", "H2"):
        tables = [i.hydrograph for i in m2.inrushes if i.node == node and i.hydrograph.kind == "table"]
        assert len(tables) == 1
        knots = [float(t) for t in tables[0].times]
        assert any(1499.0 < k < 1500.0 for k in knots) if node == "IN" else any(2499 < k < 2500 for k in knots)
        rel = 1e-9 if node == "IN" else 1e-5
        for t1 in knots + list(np.linspace(7.0, DURATION, 41)):
            assert _total_volume(m2.inrushes, node, 0.0, t1) == pytest.approx(
                _total_volume(m.inrushes, node, 0.0, t1), rel=rel, abs=1e-8), (node, t1)


# ----------------------------------------------------------------------- units
def test_us_units_file_converts_lengths_areas_flows_and_times_to_si():
    """A hand-written CFS file with ELEVATION offsets: every length ft -> m, area
    ft^2 -> m^2, flow cfs -> m^3/s, H:MM and dated times -> s from START; to 1e-12."""
    with pytest.warns(SwmmImportWarning) as caught:
        m = read_inp(DATA / "swmm_us_units.inp")
    said = " ".join(str(w.message) for w in caught)
    # C2's slopes 1 and 2: its symmetric stand-in has shorter walls (less friction)
    assert "TRAPEZOIDAL is open-topped" in said and "unequal side slopes" in said and "C2 (1, 2)" in said
    assert mines.validate(m).errors == []
    cfs = FT ** 3
    n = {x.id: x for x in m.nodes}
    assert n["J1"].z == pytest.approx(100 * FT, rel=REL) and n["J2"].z == pytest.approx(95 * FT, rel=REL)
    assert (n["J2"].x, n["J2"].y) == pytest.approx((1000 * FT, 0.0), rel=REL)
    assert (n["SU"].x, n["SU"].y) == pytest.approx((1000 * FT, -500 * FT), rel=REL)
    assert n["OUT"].kind == "outlet" and n["OUT"].outlet == "fixed"
    assert n["OUT"].fixed_level == pytest.approx(92 * FT, rel=REL)
    assert n["SU"].kind == "storage"
    assert n["SU"].storage.depth == pytest.approx(np.array([0, 10, 20]) * FT, rel=REL)
    assert n["SU"].storage.area == pytest.approx(np.array([1000, 2000, 2000]) * FT ** 2, rel=REL)

    r = {x.id: x for x in m.roadways}
    assert set(r) == {"C1", "C2", "C3", "C3~b2"}          # two barrels -> two parallel roadways
    assert r["C1"].length == pytest.approx(400 * FT, rel=REL) and r["C1"].manning_n == 0.015
    assert (r["C1"].offset_from, r["C1"].offset_to) == pytest.approx((1 * FT, 0.0), rel=REL)   # 101 ft - 100 ft, '*'
    assert (r["C1"].entry_loss, r["C1"].exit_loss) == (0.5, 1.0)
    assert (r["C1"].section.shape, r["C1"].section.width, r["C1"].section.height) == \
           ("rectangle", pytest.approx(12 * FT, rel=REL), pytest.approx(10 * FT, rel=REL))
    c2 = r["C2"].section
    assert c2.shape == "trapezoid" and c2.top_width == pytest.approx((8 + (1 + 2) * 6) * FT, rel=REL)
    assert c2.full_area == pytest.approx((8 * 6 + 0.5 * (1 + 2) * 36) * FT ** 2, rel=REL)
    assert r["C2"].offset_to == pytest.approx(1 * FT, rel=REL)
    assert (r["C3"].offset_from, r["C3"].offset_to) == pytest.approx((0.5 * FT, 2 * FT), rel=REL)
    assert r["C3"].section.shape == "circle" and r["C3"].section.width == pytest.approx(4 * FT, rel=REL)

    p = m.pumps[0]
    assert (p.node, p.to_node) == ("SU", "J1")
    assert p.curve[:, 0] == pytest.approx(np.array([0, 50, 100]) * FT, rel=REL)
    assert p.curve[:, 1] == pytest.approx(np.array([10, 8, 0]) * cfs, rel=REL)
    assert (p.on_depth, p.off_depth) == pytest.approx((5 * FT, 1 * FT), rel=REL)

    tables = [i.hydrograph for i in m.inrushes if i.hydrograph.kind == "table"]
    consts = [i.hydrograph for i in m.inrushes if i.hydrograph.kind == "constant"]
    assert len(tables) == 1 and len(consts) == 1
    assert tables[0].times == pytest.approx([0.0, 5400.0, 10800.0, 21600.0], rel=REL)   # 12:00 is 6 h after 06:00
    assert tables[0].rates == pytest.approx(np.array([0, 20, 10, 0]) * cfs, rel=REL)    # scale factor 2
    assert consts[0].rate == pytest.approx(3 * cfs, rel=REL)


@pytest.mark.parametrize("units", list(FLOW_FACTORS))
def test_every_flow_unit_converts_inflows_with_its_factor_and_picks_ft_or_m(units, tmp_path):
    """Each FLOW_UNITS keyword scales flows by its factor and selects feet (US) or metres."""
    p = tmp_path / f"{units}.inp"
    p.write_text(f"[OPTIONS]\nFLOW_UNITS {units}\n[JUNCTIONS]\nA 10 2\n[OUTFALLS]\nB 9 FREE\n"
                 f"[CONDUITS]\nC A B 100 0.02 0 0\n[XSECTIONS]\nC CIRCULAR 1 0 0 0\n[DWF]\nA FLOW 2.5\n"
                 f"[COORDINATES]\nA 0 0\nB 100 0\n")
    m = _read_quiet(p)
    length = FT if units in ("CFS", "GPM", "MGD") else 1.0
    assert m.inrushes[0].hydrograph.rate == pytest.approx(2.5 * FLOW_FACTORS[units], rel=REL)
    assert m.nodes[0].z == pytest.approx(10 * length, rel=REL)
    assert m.roadways[0].length == pytest.approx(100 * length, rel=REL)


def test_section_headers_are_read_by_their_start_as_swmm_reads_them(tmp_path):
    """[OPTION], [JUNCTION], [XSECT], [INFLOW], [COORDINATE] are SWMM's [OPTIONS], ... (it
    matches a header by the start of its name): an [OPTION] section with FLOW_UNITS CMS
    was skipped and the file read in feet, and its [INFLOW] inrush lost."""
    p = tmp_path / "short.inp"
    p.write_text("[OPTION]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n[JUNCTION]\nA 10 2\n[OUTFALL]\nB 9 FREE\n"
                 "[CONDUIT]\nC A B 100 0.02 0 0\n[XSECT]\nC CIRCULAR 1 0 0 0\n"
                 "[INFLOW]\nA FLOW \"\" FLOW 1 1 0.5\n[COORDINATE]\nA 0 0\nB 100 0\n")
    m = _read_strict(p)
    assert m.nodes[0].z == 10.0 and m.roadways[0].length == 100.0      # metres, not feet
    assert m.roadways[0].section.width == 1.0
    assert m.inrushes[0].hydrograph.rate == pytest.approx(0.5, rel=REL)


def test_interface_files_the_import_cannot_read_are_named_in_a_warning(tmp_path):
    """[FILES] USE INFLOWS adds inflows SWMM reads from another file, USE HOTSTART sets the
    start state: both were dropped without a word (the forecast starts dry, without them)."""
    p = tmp_path / "files.inp"
    p.write_text("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n[FILES]\nUSE HOTSTART \"state.hsf\"\n"
                 "USE INFLOWS \"inflows.txt\"\nSAVE OUTFLOWS \"out.txt\"\n[JUNCTIONS]\nA 10 2\n[OUTFALLS]\nB 9 FREE\n"
                 "[CONDUITS]\nC A B 100 0.02 0 0\n[XSECTIONS]\nC CIRCULAR 1 0 0 0\n[COORDINATES]\nA 0 0\nB 100 0\n")
    with pytest.warns(SwmmImportWarning) as caught:
        read_inp(p)
    text = " ".join(str(w.message) for w in caught)
    assert "USE HOTSTART (line 5)" in text and "USE INFLOWS (line 6)" in text and "SAVE" not in text
    assert "the mine starts dry" in text


# ---------------------------------------------------------------------- errors
_ERR_BASE = ["[OPTIONS]", "FLOW_UNITS CMS", "[JUNCTIONS]", "A 0 2", "B -1 2", "[CONDUITS]", "{conduit}",
             "[XSECTIONS]", "{xsect}"]


def _bad_file(tmp_path, conduit="C1 A B 100 0.02 0 0", xsect="C1 RECT_CLOSED 2 3 0 0") -> Path:
    p = tmp_path / "bad.inp"
    p.write_text("\n".join(_ERR_BASE).format(conduit=conduit, xsect=xsect) + "\n")
    return p


@pytest.mark.parametrize("conduit, xsect, line, section, needles", [
    ("C1 A Q 100 0.02 0 0", "C1 RECT_CLOSED 2 3 0 0", 7, "CONDUITS", ("'C1'", "'Q'", "define the node")),
    ("C1 A B 100 0.02 0 0", "C1 HORIZ_ELLIPSE 2 3 0 0", 9, "XSECTIONS", ("'C1'", "HORIZ_ELLIPSE", "replace it")),
    # the barrels in field 5 (as the manual prints it) were read as one barrel; SWMM refuses the line
    ("C1 A B 100 0.02 0 0", "C1 CUSTOM 2 SC 3", 9, "XSECTIONS", ("'C1'", "field 7", "CUSTOM Geom1 Curve 0 0")),
    ("C1 A B long 0.02 0 0", "C1 RECT_CLOSED 2 3 0 0", 7, "CONDUITS", ("'C1'", "length", "'long'")),
    ("C1 A B 100", "C1 RECT_CLOSED 2 3 0 0", 7, "CONDUITS", ("'C1'", "expected at least 7 fields")),
    ("C1 A B 100 0.02 0 0", "C1 RECT_CLOSED 2 -3 0 0", 9, "XSECTIONS", ("'C1'", "width", "> 0")),
])
def test_errors_name_file_line_section_item_and_fix(tmp_path, conduit, xsect, line, section, needles):
    """Unknown node, unsupported shape and malformed lines raise MineError naming the
    file, the line, the section and the item, and saying what is wrong."""
    p = _bad_file(tmp_path, conduit, xsect)
    with pytest.raises(MineError) as e:
        read_inp(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}:{line}: [{section}]"), msg
    for s in needles:
        assert s in msg, msg


def test_ideal_pump_is_refused_by_name(tmp_path):
    """An ideal pump (curve *) has no head/flow curve: refused naming the pump and line."""
    p = tmp_path / "pump.inp"
    p.write_text("[JUNCTIONS]\nA 0 2\nB 5 2\n[PUMPS]\nP9 A B * ON 0 0\n")
    with pytest.raises(MineError, match=rf"^{re.escape(str(p))}:5: \[PUMPS\] pump 'P9': an ideal pump"):
        read_inp(p)


# ------------------------------------------------------------------ other import paths
def test_functional_storage_is_tabulated_to_its_closed_form_volume(tmp_path):
    """FUNCTIONAL A = a0 + a1*d^a2 (here 5 + 10 d^2, max depth 4 m) is tabulated so the
    stored volume at full depth is within 2e-6 of a0*D + a1*D^3/3 (the grid is refined
    until successive trapezoid volumes agree to 3e-6, i.e. an error near 1e-6)."""
    p = tmp_path / "fn.inp"
    p.write_text("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n"
                 "[STORAGE]\nS 0 4 0 FUNCTIONAL 10 2 5 0 0\n[COORDINATES]\nS 0 0\n")
    s = read_inp(p).nodes[0].storage
    assert s.depth[0] == 0.0 and s.depth[-1] == 4.0
    assert s.volume(4.0) == pytest.approx(5 * 4 + 10 * 4 ** 3 / 3, rel=2e-6)
    assert s.area[0] == 5.0 and s.area[-1] == pytest.approx(165.0, rel=REL)


def test_a_byte_order_mark_and_a_windows_code_page_are_read_as_swmm_reads_them(tmp_path):
    """A UTF-8 BOM was 'data before the first [SECTION] header'; a Windows-1252 file read as
    UTF-8 with replacement merged 'Schächt1' and 'Schöcht1' into one (duplicate) id."""
    body = ("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n[JUNCTIONS]\nSchächt1 10 2\nSchöcht1 10 2\n"
            "[OUTFALLS]\nB 9 FREE\n[CONDUITS]\nC1 Schächt1 B 100 0.02 0 0\nC2 Schöcht1 B 100 0.02 0 0\n"
            "[XSECTIONS]\nC1 CIRCULAR 1 0 0 0\nC2 CIRCULAR 1 0 0 0\n"
            "[COORDINATES]\nSchächt1 0 0\nSchöcht1 0 50\nB 100 0\n")
    p = tmp_path / "bom.inp"
    p.write_bytes(b"\xef\xbb\xbf" + body.encode("utf-8"))
    assert [n.id for n in _read_strict(p).nodes][:2] == ["Schächt1", "Schöcht1"]
    p = tmp_path / "cp1252.inp"
    p.write_bytes(body.encode("cp1252"))
    with pytest.warns(SwmmImportWarning, match="not UTF-8"):
        m = read_inp(p)
    assert [n.id for n in m.nodes][:2] == ["Schächt1", "Schöcht1"]


def test_dashed_dates_and_stale_coordinates_are_read_as_swmm_reads_them(tmp_path):
    """SWMM reads 01-01-2020 as 1 January (M-D-Y) and skips a [COORDINATES] line of a node
    it does not have; both were refused here."""
    p = tmp_path / "dash.inp"
    p.write_text("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\nSTART_DATE 01-01-2020\nSTART_TIME 00:00\n"
                 "[JUNCTIONS]\nA 10 2\n[OUTFALLS]\nB 9 FREE\n[CONDUITS]\nC A B 100 0.02 0 0\n"
                 "[XSECTIONS]\nC CIRCULAR 1 0 0 0\n[INFLOWS]\nA FLOW TS\n"
                 "[TIMESERIES]\nTS 01-01-2020 01:00 1.0\nTS 01-01-2020 02:00 2.0\n"
                 "[COORDINATES]\nA 0 0\nB 100 0\nGONE 50 50\n")
    with pytest.warns(SwmmImportWarning, match=r"GONE \(line 22\)"):
        m = read_inp(p)
    h = m.inrushes[0].hydrograph
    # 1 and 2 m3/s at 1:00 and 2:00 on the start day; nothing before the series begins
    assert (h.q(1800.0), h.q(5400.0), h.q(7200.0)) == pytest.approx((0.0, 1.5, 2.0), rel=REL)


def test_ids_are_matched_without_regard_to_case_as_swmm_matches_them(tmp_path):
    """SWMM compares ids upper-cased: a conduit from 'a' to 'b' joins the junction 'A' and the
    outfall 'B', its 'c' cross-section is conduit 'C''s, and the inflow at 'a' with series
    'ts' is 'TS' at 'A' (EPA SWMM 5.2 runs this file: 7,200 m3 in). The import refused it ('C' has no
    [XSECTIONS] entry). Two junctions 'A' and 'a' are one id declared twice to SWMM (its
    ERROR 207), and are refused here by name; so is a mine with such ids on export."""
    body = ("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\nSTART_DATE 01/01/2020\nSTART_TIME 00:00\n"
            "END_DATE 01/01/2020\nEND_TIME 02:00\n"
            "[JUNCTIONS]\nA 10 2\n[OUTFALLS]\nB 9 FREE\n[CONDUITS]\nC a b 100 0.02 0 0\n"
            "[XSECTIONS]\nc CIRCULAR 1 0 0 0\n[INFLOWS]\na FLOW ts\n"
            "[TIMESERIES]\nTS 0:00 1.0\nTS 2:00 1.0\n[COORDINATES]\na 0 0\nB 100 0\n")
    p = tmp_path / "case.inp"
    p.write_text(body)
    m = _read_strict(p)
    assert [n.id for n in m.nodes] == ["A", "B"]
    assert [(r.id, r.from_node, r.to_node) for r in m.roadways] == [("C", "A", "B")]
    assert [i.node for i in m.inrushes] == ["A"] and m.inrushes[0].hydrograph.q(3600.0) == pytest.approx(1.0)
    assert m.nodes[0].x == 0.0 and m.nodes[1].x == 100.0
    dup = tmp_path / "dup.inp"
    dup.write_text(body.replace("[OUTFALLS]", "a 10 2\n[OUTFALLS]"))
    with pytest.raises(MineError, match=r"dup.inp:10: \[JUNCTIONS\] node 'a': the same id as 'A'"):
        read_inp(dup)
    with pytest.raises(MineError, match="would be one id in SWMM"):
        write_inp(_case_clash(mines.load("demo")), tmp_path / "clash.inp")
    # SWMM folds a-z only: 'é' and 'É' are two junctions to it, and so here
    accents = tmp_path / "accents.inp"
    accents.write_text(body.replace("[OUTFALLS]", "é 10 2\nÉ 10 2\n[OUTFALLS]")
                       .replace("[COORDINATES]", "[CONDUITS]\nD é B 100 0.02 0 0\nE É B 100 0.02 0 0\n"
                                "[XSECTIONS]\nD CIRCULAR 1 0 0 0\nE CIRCULAR 1 0 0 0\n[COORDINATES]"),
                       encoding="utf-8")
    assert [n.id for n in _read_quiet(accents).nodes][:3] == ["A", "é", "É"]
    # a custom section's Shape curve is its fourth field
    custom = tmp_path / "custom.inp"
    custom.write_text(body.replace("c CIRCULAR 1 0 0 0", "c CUSTOM 1 sh 0 0 1")
                      + "[CURVES]\nSH Shape 0 1\nSH 1 1\n")
    assert _read_quiet(custom).roadways[0].section.height == pytest.approx(1.0)
    # the generated ids count too: a split of SHAFT_U makes node 'SHAFT_U~1'
    split = mines.load("demo")
    shaft = split.nodes[split.node_index()[split.roadways[0].from_node]]
    split.nodes.append(type(shaft)(id=f"{split.roadways[0].id.lower()}~1", x=shaft.x + 500.0, y=shaft.y, z=shaft.z))
    split.roadways.append(type(split.roadways[2])(**{**split.roadways[2].__dict__, "id": "X1",
                                                      "to_node": split.nodes[-1].id}))
    with pytest.raises(MineError, match="would be one id in SWMM"):
        write_inp(split, tmp_path / "split.inp", max_conduit_length=1.0)


def _case_clash(mine: Mine) -> Mine:
    """The mine with its second roadway renamed to the first's id in the other case."""
    mine.roadways[1].id = mine.roadways[0].id.swapcase()
    assert mine.roadways[1].id != mine.roadways[0].id
    return mine


def test_an_inflow_at_an_outfall_is_left_out_with_a_warning(tmp_path):
    """SWMM takes it (the water leaves at once); the mine refused an inrush at a boundary,
    which refused the whole file even with --inrush elsewhere."""
    p = tmp_path / "outin.inp"
    p.write_text("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n[JUNCTIONS]\nA 10 2\n[OUTFALLS]\nB 9 FREE\n"
                 "[CONDUITS]\nC A B 100 0.02 0 0\n[XSECTIONS]\nC CIRCULAR 1 0 0 0\n"
                 "[INFLOWS]\nB FLOW \"\" FLOW 1 1 0.5\nA FLOW \"\" FLOW 1 1 0.25\n[COORDINATES]\nA 0 0\nB 100 0\n")
    with pytest.warns(SwmmImportWarning, match=r"inflows at outfalls were left out.*: B$"):
        m = read_inp(p)
    assert [(i.node, i.hydrograph.rate) for i in m.inrushes] == [("A", 0.25)]
    assert mines.validate(m).errors == []


def test_parabolic_storage_is_read_by_swmms_keyword(tmp_path):
    """SWMM's keyword is PARABOLIC (it refuses PARABOLOID, which this reader asked for):
    a paraboloid 10 m long, 6 m wide, 4 m high has A = pi (5)(3)/4 d, linear, volume pi 15/8 D^2."""
    p = tmp_path / "par.inp"
    p.write_text("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n"
                 "[STORAGE]\nS 0 4 0 PARABOLIC 10 6 4 0 0\n[COORDINATES]\nS 0 0\n")
    s = read_inp(p).nodes[0].storage
    assert s.volume(4.0) == pytest.approx(math.pi * 15 / 8 * 16, rel=REL)


def test_missing_coordinates_get_a_seeded_layout_and_keep_file_lengths(tmp_path):
    """Without [COORDINATES] every node gets distinct finite x, y (the same on every
    read: the layout is seeded) and roadway lengths still come from the file."""
    p = tmp_path / "nocoords.inp"
    p.write_text("[OPTIONS]\nFLOW_UNITS CMS\nFLOW_ROUTING DYNWAVE\n"
                 "[JUNCTIONS]\nA 0 2\nB -1 2\nC -2 2\n[OUTFALLS]\nD -3 FREE\n"
                 "[CONDUITS]\nC1 A B 120 0.02 0 0\nC2 B C 80 0.02 0 0\nC3 C D 50 0.02 0 0\n"
                 "[XSECTIONS]\nC1 CIRCULAR 1 0 0 0\nC2 CIRCULAR 1 0 0 0\nC3 CIRCULAR 1 0 0 0\n")
    with pytest.warns(SwmmImportWarning, match="no \\[COORDINATES\\]"):
        m = read_inp(p)
    xy = np.array([(n.x, n.y) for n in m.nodes])
    assert np.all(np.isfinite(xy)) and len({tuple(v) for v in np.round(xy, 6)}) == 4
    assert [r.length for r in m.roadways] == [120.0, 80.0, 50.0]
    m2 = _read_quiet(p)
    assert [(n.x, n.y) for n in m2.nodes] == [(n.x, n.y) for n in m.nodes]


def test_loader_dispatches_inp_files_to_read_inp(tmp_path):
    """mines.load() on a .inp path returns the SWMM import."""
    write_inp(mines.load("scene_fork"), tmp_path / "fork.inp")
    m = mines.load(tmp_path / "fork.inp")
    assert m.source == str(tmp_path / "fork.inp") and {r.id for r in m.roadways} == {"STEM", "BL", "BR"}


# ---------------------------------------------------------- pyswmm example models
def _pyswmm_examples() -> list[str]:
    try:
        import pyswmm
    except ImportError:
        return []
    return sorted(glob.glob(os.path.join(os.path.dirname(pyswmm.__file__), "tests", "data", "*.inp")))


EXAMPLES = _pyswmm_examples()


@pytest.mark.skipif(not EXAMPLES, reason="pyswmm's example models are not installed")
@pytest.mark.parametrize("path", EXAMPLES, ids=[os.path.basename(p) for p in EXAMPLES])
def test_pyswmm_example_loads_and_validates_or_is_refused_by_name(path):
    """Every example model shipped with pyswmm either imports into a mine that
    validates without errors, or is refused with a MineError naming file, line,
    section and item."""
    try:
        m = _read_quiet(path)
    except MineError as e:
        assert re.match(rf"{re.escape(path)}:\d+: \[[A-Z_]+\] [a-z ]+ '[^']+': ", str(e)), str(e)
        return
    rep = mines.validate(m)
    assert rep.errors == [], rep.errors
    assert m.nodes


@pytest.mark.skipif(not EXAMPLES, reason="pyswmm's example models are not installed")
def test_pyswmm_examples_mostly_load_and_weirs_are_the_refusals():
    """The import is not vacuous: of pyswmm's examples the ones with only conduits,
    pumps and storage load; those refused are refused for their regulators (weirs,
    orifices), which mines have no counterpart for."""
    loaded, refused = [], {}
    for p in EXAMPLES:
        try:
            _read_quiet(p)
            loaded.append(os.path.basename(p))
        except MineError as e:
            refused[os.path.basename(p)] = str(e)
    assert len(loaded) >= 10, loaded
    assert "model_storage_pump.inp" in loaded and "model_lids.inp" in loaded
    for name, msg in refused.items():
        assert "[WEIRS]" in msg or "[ORIFICES]" in msg, (name, msg)


@pytest.mark.skipif(not EXAMPLES, reason="pyswmm's example models are not installed")
def test_pyswmm_cfs_and_mgd_versions_of_one_model_import_alike():
    """model_storage_pump in CFS and in MGD (its baseline given as 20 cfs and as
    12.9264 MGD) import to the same inflow (to the 6 digits the file gives) and
    geometry; the pump curve, written as 3 in both files, differs by the unit ratio."""
    d = os.path.dirname(EXAMPLES[0])
    a = _read_quiet(os.path.join(d, "model_storage_pump.inp"))
    b = _read_quiet(os.path.join(d, "model_storage_pump_MGD.inp"))
    qa = sum(i.hydrograph.rate for i in a.inrushes)
    qb = sum(i.hydrograph.rate for i in b.inrushes)
    assert qa == pytest.approx(20 * FT ** 3, rel=REL) and qb == pytest.approx(qa, rel=5e-6)
    assert [r.length for r in a.roadways] == [r.length for r in b.roadways]
    assert [(n.x, n.y, n.z) for n in a.nodes] == [(n.x, n.y, n.z) for n in b.nodes]
    assert b.pumps[0].curve[0, 1] / a.pumps[0].curve[0, 1] == pytest.approx(FLOW_FACTORS["MGD"] / FLOW_FACTORS["CFS"])
    assert a.pumps[0].curve[-1, 0] == FLAT_CURVE_HEAD     # the flat Pump4 curve became a constant-rate pump


# ----------------------------------------------------------------------- split
def test_split_pieces_are_short_and_keep_length_volume_losses_and_ends(tmp_path):
    """max_conduit_length = 25 m: every piece <= 25 m, the fewest such equal pieces,
    their lengths and volumes sum to the roadway's (to 1e-9 relative: n equal pieces
    of L/n), inner junctions lie on the straight line between the roadway's inverts,
    and entry/exit losses and end offsets sit on the first/last piece."""
    m = mines.load("demo")
    m.roadways[0].entry_loss, m.roadways[0].exit_loss = 0.5, 1.0
    exp = write_inp(m, tmp_path / "split.inp", max_conduit_length=25.0)
    m2 = _read_strict(tmp_path / "split.inp")
    pieces = {r.id: r for r in m2.roadways}
    nodes = {n.id: n for n in m2.nodes}
    idx = m.node_index()
    assert set(exp.piece_of) == set(pieces)
    for r in m.roadways:
        L = m.roadway_length(r, idx)
        ps = [pieces[k] for k in exp.pieces[r.id]]
        assert len(ps) == max(1, math.ceil(L / 25.0 - 1e-9)), r.id
        assert all(p.length <= 25.0 * (1 + 1e-12) for p in ps), r.id
        assert sum(p.length for p in ps) == pytest.approx(L, rel=1e-9)
        assert sum(p.section.full_area * p.length for p in ps) == pytest.approx(r.section.full_area * L, rel=1e-9)
        assert ps[0].from_node == r.from_node and ps[-1].to_node == r.to_node
        assert all(ps[k].to_node == ps[k + 1].from_node for k in range(len(ps) - 1))
        assert (ps[0].entry_loss, ps[-1].exit_loss) == (r.entry_loss, r.exit_loss)
        assert sum(p.entry_loss + p.exit_loss for p in ps) == r.entry_loss + r.exit_loss
        assert (ps[0].offset_from, ps[-1].offset_to) == (r.offset_from, r.offset_to)
        a, b = m.nodes[idx[r.from_node]], m.nodes[idx[r.to_node]]
        za, zb = a.z + r.offset_from, b.z + r.offset_to
        for k, nid in enumerate(exp.inner_nodes[r.id], start=1):
            f = k / len(ps)
            assert (nodes[nid].x, nodes[nid].y, nodes[nid].z) == pytest.approx(
                (a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), za + f * (zb - za)), rel=1e-12, abs=1e-9)


# ------------------------------------------------------------------ SWMM peer runs
def _swmm():
    return pytest.importorskip("swmm.toolkit.solver")


def _xsection_summary(rpt: Path) -> dict[str, tuple[float, float]]:
    """Conduit -> (full depth, full area) from the report's Cross Section Summary."""
    lines = rpt.read_text().split("Cross Section Summary", 1)[1].splitlines()
    start = next(k for k, ln in enumerate(lines) if ln.strip().startswith("-----")) + 1
    out = {}
    for ln in lines[start:]:
        f = ln.split()
        if not f:
            break
        out[f[0]] = (float(f[2]), float(f[3]))
    return out


@pytest.mark.parametrize("name", mines.builtin_names())
def test_swmm_accepts_every_builtin_export_with_the_same_full_areas(name, tmp_path):
    """SWMM reads and runs each exported built-in mine without error, and its own Cross Section
    Summary gives every conduit mineflood's full depth and area (to the report's two
    decimals: 0.006 m^2 absolute), which checks the arch -> MODBASKETHANDLE and
    trapezoid -> CUSTOM mappings inside SWMM itself."""
    _swmm()
    from mines.formats.swmm_run import run_swmm

    m = mines.load(name)
    p = tmp_path / f"{name}.inp"
    write_inp(m, p, duration_s=60)
    p.write_text(p.read_text().replace("INPUT NO", "INPUT YES"))
    res = run_swmm(p)
    got = _xsection_summary(res.report_path)
    for r in m.roadways:
        depth, area = got[r.id]
        assert depth == pytest.approx(r.section.height, abs=0.006), r.id
        assert area == pytest.approx(r.section.full_area, abs=0.006), r.id


def test_scene_dip_peer_run_conserves_water_and_reaches_the_far_end(tmp_path):
    """scene_dip through SWMM: routing continuity error under 0.5 %, SWMM's inflow
    volume equal to the hydrograph's (to the report's 1 m^3 rounding), and water
    leaving at END. The run lasts 900 s, not 600 s: the dip holds 2 x 3.6 m x 45 m^2 =
    324 m^3 below the sill at RISE, which 0.5 m^3/s fills only after 648 s."""
    _swmm()
    from mines.formats.swmm_run import run_swmm

    m = mines.load("scene_dip")
    exp = write_inp(m, tmp_path / "dip.inp", duration_s=900, report_step_s=10, max_conduit_length=10.0)
    res = run_swmm(tmp_path / "dip.inp")
    assert res.time[0] == 10.0 and res.time[-1] == 900.0
    assert abs(res.continuity_error_pct) < 0.5
    assert res.volumes_m3["External Inflow"] == pytest.approx(m.inrushes[0].hydrograph.volume(0, 900), abs=1.0)
    assert res.volumes_m3["Flooding Loss"] == 0.0
    q_end = res.flow[:, res.link(exp.pieces["D3"][-1])]
    assert q_end[-1] > 0.1                                    # m^3/s leaving through END
    assert np.all(q_end[res.time < 600.0] < 1e-3)             # and not before the dip filled
    assert res.depth.shape == (len(res.time), len(res.node_ids)) and res.wall_time_s > 0
    assert re.search(r"Surcharge Method \.+ SLOT", res.report_path.read_text())   # the engine took SLOT
