"""The mine file round trip (write_mine -> read_mine) and the exact hydrograph volumes."""
from __future__ import annotations

import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

import mines
from mines.formats.toml_format import read_mine, write_mine
from mines.model import Hydrograph
from mines.errors import MineError


def node_record(n):
    st = None if n.storage is None else (tuple(n.storage.depth.tolist()), tuple(n.storage.area.tolist()))
    return (n.x, n.y, n.z, n.kind, st, n.outlet if n.kind == "outlet" else None, n.fixed_level, n.area)


def roadway_record(r):
    return (r.from_node, r.to_node, r.section, r.length, r.manning_n, r.entry_loss, r.exit_loss,
            r.offset_from, r.offset_to)


def assert_same_mine(a: mines.Mine, b: mines.Mine):
    """Every stored value survives exactly: floats are written with repr, which round-trips bit for bit."""
    assert (a.name, a.description, a.crs) == (b.name, b.description, b.crs)
    assert {n.id: node_record(n) for n in a.nodes} == {n.id: node_record(n) for n in b.nodes}
    assert len(a.nodes) == len(b.nodes)
    assert [r.id for r in a.roadways] == [r.id for r in b.roadways]
    assert [roadway_record(r) for r in a.roadways] == [roadway_record(r) for r in b.roadways]
    assert [(p.id, p.node, p.to_node, p.curve.tolist(), p.on_depth, p.off_depth) for p in a.pumps] == \
           [(p.id, p.node, p.to_node, p.curve.tolist(), p.on_depth, p.off_depth) for p in b.pumps]
    assert [(i.node, i.hydrograph.to_dict()) for i in a.inrushes] == [(i.node, i.hydrograph.to_dict())
                                                                      for i in b.inrushes]


@pytest.mark.parametrize("name", mines.builtin_names())
@pytest.mark.parametrize("csv_tables", [False, True], ids=["toml", "csv"])
def test_builtin_mine_round_trip(tmp_path, name, csv_tables):
    """Writing a built-in mine and reading it back gives the same mine, which still validates."""
    mine = mines.load(name)
    path = tmp_path / f"{name}.toml"
    write_mine(mine, path, csv_tables=csv_tables)
    back = mines.load(path)
    assert_same_mine(mine, back)
    assert mines.check(back) == mines.check(mine) == []
    assert (tmp_path / f"{name}_roadways.csv").exists() == csv_tables


def test_synthetic_mine_round_trip_with_csv_tables(tmp_path):
    """A generated mine written with CSV tables reads back identical (tables beside the TOML file)."""
    mine = mines.synthetic(3000, 11)
    path = tmp_path / "big.toml"
    write_mine(mine, path, csv_tables=True)
    nodes_csv, roads_csv = tmp_path / "big_nodes.csv", tmp_path / "big_roadways.csv"
    assert nodes_csv.exists() and roads_csv.exists()
    # one CSV row per plain node / per roadway, plus the header
    assert len(roads_csv.read_text().splitlines()) == len(mine.roadways) + 1
    back = read_mine(path)
    assert_same_mine(mine, back)
    assert mines.check(back) == []


def test_large_mine_defaults_to_csv_tables(tmp_path):
    """Over 500 roadways the writer moves nodes and roadways to CSV unless told otherwise."""
    mine = mines.synthetic(600, 2)
    write_mine(mine, tmp_path / "m.toml")
    assert (tmp_path / "m_roadways.csv").exists()
    assert "[tables]" in (tmp_path / "m.toml").read_text()


def test_numpy_floats_are_written_as_numbers(tmp_path):
    """Coordinates held as numpy floats must be written as plain numbers, not 'np.float64(..)'."""
    mine = mines.load("scene_dip")
    for n in mine.nodes:
        n.x, n.y, n.z = np.float64(n.x), np.float64(n.y), np.float64(n.z)
    write_mine(mine, tmp_path / "m.toml", csv_tables=True)
    text = (tmp_path / "m_nodes.csv").read_text() + (tmp_path / "m_roadways.csv").read_text()
    assert "np." not in text
    assert_same_mine(mines.load("scene_dip"), read_mine(tmp_path / "m.toml"))


def test_defaults_table_and_hydrograph_file(tmp_path):
    """[defaults] fills roadway keys left out, and an inrush can read its table from a CSV file."""
    (tmp_path / "inflow.csv").write_text("time_s,rate_m3s\n0,0\n600,2\n3600,1\n")
    (tmp_path / "m.toml").write_text(textwrap.dedent('''\
        [mine]
        name = "d"

        [defaults]
        shape = "rectangle"
        width = 3.6
        height = 3.0
        manning_n = 0.03

        [[node]]
        id = "A"
        x = 0.0
        y = 0.0
        z = 0.0

        [[node]]
        id = "B"
        x = 40.0
        y = 30.0
        z = -1.0

        [[roadway]]
        id = "R"
        from = "A"
        to = "B"

        [[inrush]]
        node = "A"
        file = "inflow.csv"
        '''))
    mine = mines.load(tmp_path / "m.toml")
    r = mine.roadways[0]
    assert (r.section.shape, r.section.width, r.section.height, r.manning_n) == ("rectangle", 3.6, 3.0, 0.03)
    # length left out: the 3D distance between the floors, sqrt(40^2 + 30^2 + 1^2)
    assert mine.roadway_length(r) == pytest.approx(math.sqrt(2501.0), rel=1e-15)
    h = mine.inrushes[0].hydrograph
    assert h.kind == "table" and h.times.tolist() == [0.0, 600.0, 3600.0]
    # trapezoids: 600 s rising 0 -> 2 m3/s, then 3000 s falling 2 -> 1 m3/s
    assert h.volume(0.0, 3600.0) == pytest.approx(0.5 * 2 * 600 + 0.5 * (2 + 1) * 3000, rel=1e-15)


# ----------------------------------------------------------------------- hydrograph volumes
# Closed forms and the model use the same double arithmetic on a handful of terms, so the
# volumes agree to a few ulps; rel=1e-13 is tight enough to catch any missing piece.
EXACT = 1e-13


@pytest.mark.parametrize("t0, t1", [(0.0, 3600.0), (100.0, 200.0), (-50.0, 50.0), (7200.0, 7200.0)])
def test_constant_volume(t0, t1):
    """V = Q (t1 - t0), counting only t >= 0."""
    h = Hydrograph("constant", rate=1.7)
    assert h.volume(t0, t1) == pytest.approx(1.7 * (max(t1, 0) - max(t0, 0)), rel=EXACT, abs=0.0)


@pytest.mark.parametrize("t0, t1", [(0.0, 600.0), (0.0, 1800.0), (300.0, 900.0), (1200.0, 5000.0)])
def test_ramp_volume(t0, t1):
    """Q = Qp t / T up to T, then Qp: V(t) = Qp t^2 / 2T below T, Qp (t - T/2) above."""
    qp, tr = 2.0, 1200.0

    def cumulative(t):
        return qp * t * t / (2 * tr) if t <= tr else qp * (t - tr / 2)

    h = Hydrograph("ramp", rate=qp, ramp_time=tr)
    assert h.volume(t0, t1) == pytest.approx(cumulative(t1) - cumulative(t0), rel=EXACT)


@pytest.mark.parametrize("t0, t1", [(0.0, 6 * 3600.0), (3600.0, 7200.0), (0.0, 1e7)])
def test_decay_volume(t0, t1):
    """Q = Q0 exp(-t/tau): V = Q0 tau (exp(-t0/tau) - exp(-t1/tau)); the whole inrush holds Q0 tau."""
    q0, tau = 2.0, 6 * 3600.0
    h = Hydrograph("decay", rate=q0, tau=tau)
    assert h.volume(t0, t1) == pytest.approx(q0 * tau * (math.exp(-t0 / tau) - math.exp(-t1 / tau)), rel=EXACT)


def test_decay_total_volume_is_rate_times_tau():
    h = Hydrograph("decay", rate=2.0, tau=21600.0)
    assert h.volume(0.0, 1e9) == pytest.approx(2.0 * 21600.0, rel=EXACT)


@pytest.mark.parametrize("t0, t1, expected", [
    (0.0, 600.0, 0.5 * (0 + 3) * 600),                    # first trapezoid
    (0.0, 1800.0, 0.5 * 3 * 600 + 0.5 * (3 + 1) * 1200),  # two trapezoids
    (300.0, 900.0, 0.5 * (1.5 + 3) * 300 + 0.5 * (3 + 2.5) * 300),  # partial at both ends
    (0.0, 9999.0, 0.5 * 3 * 600 + 0.5 * (3 + 1) * 1200),  # nothing after the last row
])
def test_table_volume(t0, t1, expected):
    """A table is linear between rows and zero after the last: V is a sum of trapezoids."""
    h = Hydrograph("table", times=np.array([0.0, 600.0, 1800.0]), rates=np.array([0.0, 3.0, 1.0]))
    assert h.volume(t0, t1) == pytest.approx(expected, rel=EXACT)


@pytest.mark.parametrize("h", [
    Hydrograph("constant", rate=1.0, stop_time=5000.0),
    Hydrograph("ramp", rate=2.0, ramp_time=1200.0, stop_time=3000.0),
    Hydrograph("decay", rate=2.0, tau=21600.0, stop_time=10000.0),
    Hydrograph("table", times=np.array([0.0, 600.0, 1800.0]), rates=np.array([0.0, 3.0, 1.0]), stop_time=1000.0),
], ids=["constant", "ramp", "decay", "table"])
def test_volume_is_integral_of_rate_with_stop_time(h):
    """volume(t0, t1) equals the quadrature of q(t), which is zero from stop_time on.

    quad on these piecewise-smooth rates (break points given) converges to ~1e-12 relative.
    """
    breaks = [600.0, 1000.0, 1200.0, 1800.0, 3000.0, 5000.0, 10000.0]
    ref, _ = quad(h.q, 0.0, 12000.0, points=breaks, limit=200, epsabs=0.0, epsrel=1e-12)
    assert h.volume(0.0, 12000.0) == pytest.approx(ref, rel=1e-10)
    assert h.volume(h.stop_time, 1e9) == 0.0


def test_table_starting_late_rate_and_volume_agree():
    h = Hydrograph("table", times=np.array([600.0, 1200.0]), rates=np.array([1.0, 2.0]))
    ref, _ = quad(h.q, 0.0, 1200.0, points=[600.0], epsabs=0.0, epsrel=1e-12)
    assert h.volume(0.0, 1200.0) == pytest.approx(ref, rel=1e-10)


# ----------------------------------------------------------------------- the format document
DOC = Path(__file__).resolve().parents[1] / "docs" / "mine-format.md"


def test_documented_example_loads_and_validates(tmp_path):
    """The complete example in docs/mine-format.md is a valid, connected mine."""
    text = DOC.read_text()
    example = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    (tmp_path / "example.toml").write_text(example)
    mine = mines.load(tmp_path / "example.toml")
    assert mines.check(mine) == []
    assert {n.kind for n in mine.nodes} == {"junction", "storage", "shaft_top", "refuge"}
    assert mine.roadways[1].section.width == 4.5          # from [defaults]
    assert mine.inrushes[0].hydrograph.volume(0, 1e9) == pytest.approx(2.0 * 21600.0, rel=1e-13)


def test_every_key_the_reader_accepts_is_documented():
    """Keeps the document true to the reader: each accepted table and key appears in it as `key`."""
    from mines.formats import toml_format as tf

    text = DOC.read_text()
    keys = (tf.DOCUMENT_KEYS | tf.MINE_KEYS | tf.TABLES_KEYS | tf.NODE_KEYS | tf.ROADWAY_KEYS | tf.PUMP_KEYS
            | tf.INRUSH_KEYS | set(tf.ROADWAY_DEFAULTS))
    missing = sorted(k for k in keys if f"`{k}`" not in text and f"[{k}]" not in text and f"[[{k}]]" not in text)
    assert missing == []


def test_capacity_pump_delivers_its_capacity_at_any_lift(tmp_path):
    text = DOC.read_text()
    example = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    example = example.replace('curve = [[0.0, 0.25], [100.0, 0.22], [160.0, 0.0]]', 'capacity = 0.25')
    (tmp_path / "cap.toml").write_text(example)
    pump = mines.load(tmp_path / "cap.toml").pumps[0]
    assert pump.flow(125.0) == 0.25


# ------------------------------------------------------------ hydrograph CSV: no silent edits
@pytest.mark.parametrize("text, says", [
    # a European spreadsheet's decimal comma: 1,5 would be read as 1 with the 5 dropped
    ("time_s,rate_m3s\n0,1,5\n600,2,5\n", "decimal comma"),
    # a bad value right after the header is an error, not a second header
    ("time_s,rate_m3s\n0,abc\n300,1\n", ":2:"),
    # a first row with a number in it is data, not a header
    ("0,abc\n300,1\n600,2\n", ":1:"),
    # water before the inrush start would all arrive in the first step
    ("-600,1\n600,2\n", "before the inrush start"),
])
def test_a_hydrograph_file_that_would_be_misread_is_refused_naming_the_line(tmp_path, text, says):
    from mines.formats.toml_format import read_hydrograph_csv
    p = tmp_path / "h.csv"
    p.write_text(text)
    with pytest.raises(MineError, match=re.escape(says)):
        read_hydrograph_csv(p, "test")


def test_a_hydrograph_file_with_a_header_comments_and_empty_spreadsheet_columns_reads_as_written(tmp_path):
    from mines.formats.toml_format import read_hydrograph_csv
    p = tmp_path / "h.csv"
    p.write_text("# inrush at the face\ntime_s,rate_m3s,\n0,1.5,\n600,2.5,,\n\n3600,0.5\n")
    h = read_hydrograph_csv(p, "test")
    assert list(h.times) == [0.0, 600.0, 3600.0] and list(h.rates) == [1.5, 2.5, 0.5]
