"""Every problem a mine file can have is reported with the file, the item, its line and the fix.

Each test writes a small mine file to tmp_path, loads it through ``mines.load`` (as
the CLI does) and checks the message a person editing the file would read.
"""
from __future__ import annotations

import textwrap

import pytest

import mines

# A valid two-node mine; the tests append or substitute one mistake.
BASE = textwrap.dedent('''\
    [mine]
    name = "tiny"

    [[node]]
    id = "A"
    x = 0.0
    y = 0.0
    z = 0.0

    [[node]]
    id = "B"
    x = 50.0
    y = 0.0
    z = -1.0
    kind = "outlet"

    [[roadway]]
    id = "R1"
    from = "A"
    to = "B"
    ''')


def write(tmp_path, text: str, name: str = "mine.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def line_of(text: str, needle: str, occurrence: int = 1) -> int:
    """1-based line of the ``occurrence``-th line containing ``needle``."""
    hits = [k for k, line in enumerate(text.splitlines(), start=1) if needle in line]
    return hits[occurrence - 1]


def loc(path, text: str, needle: str, occurrence: int = 1) -> str:
    """``file:line`` of the ``occurrence``-th line containing ``needle``, as messages write it."""
    return f"{path}:{line_of(text, needle, occurrence)}"


def problems(path) -> str:
    """The message a user sees for a mine that does not load or does not validate."""
    with pytest.raises(mines.MineError) as e:
        mine = mines.load(path)
        mines.check(mine)
    return str(e.value)


def assert_names(msg: str, path, *fragments: str):
    assert str(path) in msg, f"message does not name the file {path}: {msg}"
    for f in fragments:
        assert f in msg, f"message lacks {f!r}: {msg}"


def test_base_mine_is_valid(tmp_path):
    """The fixture itself has no problem, so each failure below is caused by its one mistake."""
    mine = mines.load(write(tmp_path, BASE))
    assert mines.check(mine) == []


def test_roadway_to_unknown_node(tmp_path):
    text = BASE + '\n[[roadway]]\nid = "R2"\nfrom = "B"\nto = "C"\n'
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "R2"'), "roadway 'R2'", "'C'",
                 "not in the mine", "add the node or fix the id")


def test_duplicate_node_id_names_both_lines(tmp_path):
    text = BASE + '\n[[node]]\nid = "A"\nx = 10.0\ny = 20.0\nz = 0.0\n'
    path = write(tmp_path, text)
    msg = problems(path)
    second, first = line_of(text, 'id = "A"', 2), line_of(text, 'id = "A"', 1)
    assert_names(msg, path, f"{path}:{second}: node 'A'", "duplicate node id", f"first defined at {path}:{first}",
                 "give each node its own id")


def test_duplicate_roadway_id_names_both_lines(tmp_path):
    text = BASE + '\n[[roadway]]\nid = "R1"\nfrom = "B"\nto = "A"\n'
    path = write(tmp_path, text)
    msg = problems(path)
    second, first = line_of(text, 'id = "R1"', 2), line_of(text, 'id = "R1"', 1)
    assert_names(msg, path, f"{path}:{second}: roadway 'R1'", "duplicate roadway id",
                 f"first defined at {path}:{first}", "give each roadway its own id")


def test_roadway_sharing_a_node_id_is_reported_at_its_own_line(tmp_path):
    """Node and roadway ids are separate namespaces: a roadway called 'B' is not located at node B's line."""
    text = BASE + '\n[[roadway]]\nid = "B"\nfrom = "B"\nto = "B"\n'
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "B"', 2) + ": roadway 'B'")


@pytest.mark.parametrize("key, value, fragment", [
    ("width", "0.0", "width must be a positive finite number of metres"),
    ("width", "-3.0", "width must be a positive finite number of metres"),
    ("width", "nan", "width must be a positive finite number of metres"),
    ("height", "0.0", "height must be a positive finite number of metres"),
    ("height", "-2.0", "height must be a positive finite number of metres"),
    ("height", "nan", "height must be a positive finite number of metres"),
    ("length", "0.0", "length must be a positive number of metres"),
    ("length", "-10.0", "length must be a positive number of metres"),
    ("length", "nan", "length must be a positive number of metres"),
    ("manning_n", "0.0", "Manning n must be a positive number"),
    ("manning_n", "-0.02", "Manning n must be a positive number"),
    ("manning_n", "nan", "Manning n must be a positive number"),
])
def test_bad_roadway_dimension(tmp_path, key, value, fragment):
    """Zero, negative and NaN sizes and roughness are refused, naming the value (the fix: a positive number)."""
    shape = 'shape = "rectangle"\n' if key == "height" else ""   # an arch would also fail its height >= width/2
    text = BASE + shape + f"{key} = {value}\n"
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "R1"') + ": roadway 'R1'", fragment, f"got {value}")


def test_roadway_ends_coincide_in_space(tmp_path):
    text = BASE.replace("x = 50.0", "x = 0.0").replace("z = -1.0", "z = 0.0")
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "R1"') + ": roadway 'R1'", "coincide",
                 "move a node or give a 'length'")


def test_roadway_with_the_same_node_at_both_ends(tmp_path):
    text = BASE.replace('to = "B"', 'to = "A"')
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "R1"') + ": roadway 'R1'", "both ends are node 'A'",
                 "must join two different nodes")


def test_disconnected_network_is_a_warning_listing_the_components(tmp_path):
    text = BASE + textwrap.dedent('''
        [[node]]
        id = "C"
        x = 0.0
        y = 100.0
        z = 0.0

        [[node]]
        id = "D"
        x = 0.0
        y = 150.0
        z = 0.0

        [[roadway]]
        id = "R9"
        from = "C"
        to = "D"
        ''')
    path = write(tmp_path, text)
    warnings = mines.check(mines.load(path))      # a warning, not an error: check() does not raise
    assert len(warnings) == 1
    assert_names(warnings[0], path, "not connected", "2 components", "2 nodes (A, B)", "2 nodes (C, D)",
                 "join them with a roadway")


@pytest.mark.parametrize("node, fragments", [
    ("Q", ["inrush", "'Q' is not in the mine", "name an existing node"]),
    # an outlet holds no water: an inrush there was dropped (0 m3 in, every place 'not reached')
    ("B", ["'B' is an outlet", "leave the mine unseen", "A (by roadway R1)"]),
])
def test_an_inrush_where_no_water_can_enter_is_refused(tmp_path, node, fragments):
    text = BASE + f'\n[[inrush]]\nnode = "{node}"\nkind = "constant"\nrate = 1.0\n'
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, f'node = "{node}"'), *fragments)


def test_storage_table_that_does_not_increase(tmp_path):
    text = BASE + textwrap.dedent('''
        [[node]]
        id = "SUMP"
        x = 0.0
        y = 30.0
        z = -3.0
        kind = "storage"
        storage = [[0.0, 100.0], [2.0, 150.0], [1.5, 150.0]]

        [[roadway]]
        id = "RS"
        from = "A"
        to = "SUMP"
        ''')
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "SUMP"') + ": node 'SUMP'", "depths must increase",
                 "row 3: 1.5 m after 2 m")


def test_pump_at_a_missing_node(tmp_path):
    text = BASE + '\n[[pump]]\nid = "P1"\nnode = "Z"\ncapacity = 0.1\n'
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "P1"') + ": pump 'P1'", "suction node 'Z'",
                 "not in the mine", "name an existing node")


def test_pump_delivering_to_a_missing_node(tmp_path):
    text = BASE + '\n[[pump]]\nid = "P1"\nnode = "A"\nto = "NOWHERE"\ncapacity = 0.1\n'
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, "pump 'P1'", "delivery node 'NOWHERE'", "leave 'to' out to pump out of the mine")


def test_bad_toml_syntax_names_the_line(tmp_path):
    text = BASE + '\n[[roadway]\nid = "R3"\n'
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, "not valid TOML", f"line {line_of(text, '[[roadway]', 2)}",
                 "fix the syntax")


@pytest.mark.parametrize("addition, needle, fragments", [
    ("elevation = 3.0\n", 'id = "R1"', ["roadway 'R1'", "unknown key 'elevation'", "allowed:", "width"]),
    ('\n[[pump]]\nid = "P1"\nnode = "A"\ncapacity = 0.1\nrate = 3\n', 'id = "P1"',
     ["pump 'P1'", "unknown key 'rate'", "allowed:", "capacity"]),
    ('\n[[inrush]]\nnode = "A"\nrate = 1.0\nduration = 5\n', 'node = "A"',
     ["inrush at 'A'", "unknown key 'duration'", "stop_time"]),
    ('\n[[roadways]]\nid = "R5"\nfrom = "A"\nto = "B"\n', "[[roadways]]",
     ["unknown table or key 'roadways'", "allowed:", "roadway"]),
])
def test_unknown_keys_are_refused(tmp_path, addition, needle, fragments):
    """A misspelt key or table would silently fall back to a default (or drop items): it is an error."""
    text = BASE + addition
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, f"{path}:{line_of(text, needle)}", *fragments)


def test_unknown_node_key(tmp_path):
    text = BASE.replace("z = 0.0\n", "z = 0.0\nelevation = 3.0\n", 1)
    path = write(tmp_path, text)
    msg = problems(path)
    assert_names(msg, path, loc(path, text, 'id = "A"') + ": node 'A'", "unknown key 'elevation'",
                 "allowed:", "z")


def test_unknown_key_in_mine_and_defaults_tables(tmp_path):
    text = BASE.replace('name = "tiny"', 'name = "tiny"\nnmae = "x"')
    path = write(tmp_path, text)
    assert_names(problems(path), path, loc(path, text, 'nmae'), "unknown key 'nmae' in [mine]",
                 "allowed: crs, description, name")
    path = write(tmp_path, '[defaults]\nshap = "arch"\n\n' + BASE, "defaults.toml")
    assert_names(problems(path), path, "[defaults]", "shap", "allowed:", "shape")


def test_unknown_cross_section_shape(tmp_path):
    text = BASE + 'shape = "oval"\n'
    path = write(tmp_path, text)
    assert_names(problems(path), path, "roadway 'R1'", "unknown cross-section shape 'oval'",
                 "use one of rectangle, arch, trapezoid, circle")


def test_non_numeric_value(tmp_path):
    text = BASE + 'width = "wide"\n'
    path = write(tmp_path, text)
    assert_names(problems(path), path, loc(path, text, 'id = "R1"') + ": roadway 'R1'",
                 "'width' must be a number, got 'wide'")


# ----------------------------------------------------------------------- CSV tables
CSV_MINE = textwrap.dedent('''\
    [mine]
    name = "tabled"

    [tables]
    nodes = "nodes.csv"
    roadways = "roadways.csv"
    ''')


def test_csv_problems_name_the_csv_file_and_row(tmp_path):
    """A roadway read from a CSV table is reported at that table's line, not in the TOML file."""
    (tmp_path / "nodes.csv").write_text("id,x,y,z\nA,0,0,0\nB,50,0,-1\n")
    (tmp_path / "roadways.csv").write_text("id,from,to\nR1,A,B\nR2,B,GHOST\n")
    path = write(tmp_path, CSV_MINE)
    msg = problems(path)
    assert f"{tmp_path / 'roadways.csv'}:3: roadway 'R2'" in msg
    assert "'GHOST', which is not in the mine; add the node or fix the id" in msg


def test_csv_unknown_column(tmp_path):
    (tmp_path / "nodes.csv").write_text("id,x,y,z,elevation\nA,0,0,0,1\nB,50,0,-1,1\n")
    (tmp_path / "roadways.csv").write_text("id,from,to\nR1,A,B\n")
    path = write(tmp_path, CSV_MINE)
    msg = problems(path)
    assert f"{tmp_path / 'nodes.csv'}:1: unknown column 'elevation'" in msg and "allowed:" in msg


def test_csv_missing_column(tmp_path):
    (tmp_path / "nodes.csv").write_text("id,x,y\nA,0,0\n")
    (tmp_path / "roadways.csv").write_text("id,from,to\n")
    path = write(tmp_path, CSV_MINE)
    assert f"{tmp_path / 'nodes.csv'}:1: missing column z" in problems(path)


def test_missing_file(tmp_path):
    path = tmp_path / "absent.toml"
    assert_names(problems(path), path, "no such mine file")


# ------------------------------------------------------ values out of any mine's range
@pytest.mark.parametrize("key, value, fragment", [
    # a slip of the exponent: refused with the range, not an overflow, a division by zero
    # or a network of 1e300 cells (which hung building its cells)
    ("width", "1e300", "width = 1e+300 m is outside 0.01-1000 m"),
    ("width", "1e-300", "width = 1e-300 m is outside 0.01-1000 m"),
    ("length", "1e300", "length 1e+300 m is beyond 1e+06 m"),
    ("offset_to", "1e300", "offset_to = 1e+300 m is beyond 10000 m"),
    ("manning_n", "1e300", "Manning n = 1e+300 s m^-1/3 is beyond any roadway's"),
])
def test_a_roadway_value_beyond_any_mine_is_refused_with_its_range(tmp_path, key, value, fragment):
    text = BASE + f"{key} = {value}\n"
    path = write(tmp_path, text)
    assert_names(problems(path), path, loc(path, text, 'id = "R1"') + ": roadway 'R1'", fragment)


@pytest.mark.parametrize("coordinate", ["x", "z"])
def test_a_coordinate_beyond_any_mine_is_refused(tmp_path, coordinate):
    """1e300 m used to overflow while the roadway's length was computed (OverflowError)."""
    text = BASE.replace(f"{coordinate} = 50.0" if coordinate == "x" else "z = -1.0", f"{coordinate} = 1e300")
    path = write(tmp_path, text)
    assert_names(problems(path), path, loc(path, text, 'id = "B"') + ": node 'B'",
                 f"coordinate {coordinate} = 1e+300 m is beyond 1e+08 m")


def test_a_boolean_is_not_a_number(tmp_path):
    """TOML true would have been read as 1 (m^3/s, m): a number is asked for, and said so."""
    text = BASE + 'width = true\n'
    path = write(tmp_path, text)
    assert_names(problems(path), path, "roadway 'R1'", "'width' must be a number, got true")
    text = BASE + '\n[[inrush]]\nnode = "A"\nrate = true\n'
    path = write(tmp_path, text, "rate.toml")
    assert_names(problems(path), path, "inrush at 'A'", "'rate' must be a number, got true")


def test_a_short_hydrograph_row_is_named(tmp_path):
    text = BASE + '\n[[inrush]]\nnode = "A"\nkind = "table"\ntable = [[0.0, 1.0], [600.0, 2.0], [900.0]]\n'
    path = write(tmp_path, text)
    assert_names(problems(path), path, "inrush at 'A'", "[time_s, rate_m3s] pairs", "row 3: [900.0]")


@pytest.mark.parametrize("addition, fragment", [
    ('\n[[pump]]\nid = "P"\nnode = "A"\ncurve = [[0.0, 0.3]]\ncapacity = 0.3\n',
     "pump 'P': has both a 'curve' and a 'capacity'"),
    ('\n[[inrush]]\nnode = "A"\nfile = "h.csv"\ntable = [[0.0, 1.0], [60.0, 1.0]]\n',
     "inrush at 'A': has a hydrograph 'file' and also 'table'"),
])
def test_two_keys_that_say_the_same_thing_are_refused(tmp_path, addition, fragment):
    """One would have been ignored without a word."""
    (tmp_path / "h.csv").write_text("time_s,rate_m3s\n0,1\n60,1\n")
    text = BASE + addition
    path = write(tmp_path, text)
    assert_names(problems(path), path, fragment)


def test_a_pump_delivering_to_its_own_suction_node(tmp_path):
    text = BASE + '\n[[pump]]\nid = "P"\nnode = "A"\nto = "A"\ncapacity = 0.3\n'
    path = write(tmp_path, text)
    assert_names(problems(path), path, "pump 'P'", "delivers to its own suction node 'A'")


def test_csv_row_with_more_cells_than_columns(tmp_path):
    """csv.DictReader keeps the extra cells under a None key: they were dropped silently."""
    (tmp_path / "nodes.csv").write_text("id,x,y,z\nA,0,0,0\nB,50,0,-1,7,8\n")
    (tmp_path / "roadways.csv").write_text("id,from,to\nR1,A,B\n")
    path = write(tmp_path, CSV_MINE)
    assert f"{tmp_path / 'nodes.csv'}:3: 2 more cell(s) than the 4 columns" in problems(path)


@pytest.mark.parametrize("what", ["mine", "table", "hydrograph"])
def test_a_file_that_is_not_text_is_named(tmp_path, what):
    """Bytes that are not UTF-8 were reported as a crash (UnicodeDecodeError, exit 1)."""
    garbage = bytes(range(128, 256)) * 4
    if what == "mine":
        path = tmp_path / "mine.toml"
        path.write_bytes(garbage)
        bad = path
    elif what == "table":
        (tmp_path / "nodes.csv").write_bytes(garbage)
        (tmp_path / "roadways.csv").write_text("id,from,to\n")
        path = write(tmp_path, CSV_MINE)
        bad = tmp_path / "nodes.csv"
    else:
        (tmp_path / "h.csv").write_bytes(garbage)
        path = write(tmp_path, BASE + '\n[[inrush]]\nnode = "A"\nfile = "h.csv"\n')
        bad = tmp_path / "h.csv"
    msg = problems(path)
    assert f"{bad}: not a text file" in msg and "UTF-8" in msg


def test_a_part_fed_only_by_a_pump_from_a_drained_part_is_named_as_closed(tmp_path):
    """A pump runs one way: water pumped from A (which drains by its outlet B) into the
    closed heading C-D cannot come back. Joined through the pump into one part, the mine
    looked as if C-D could drain by B; C-D is named with what it holds (4 x 3.5 m arch
    over 30 m); a second pump, from C-D back to A, gives it its way out."""
    closed = BASE + textwrap.dedent('''
        [[node]]
        id = "C"
        x = 0.0
        y = 40.0
        z = 5.0

        [[node]]
        id = "D"
        x = 30.0
        y = 40.0
        z = 5.0

        [[roadway]]
        id = "R2"
        from = "C"
        to = "D"
        shape = "rectangle"
        width = 4.0
        height = 3.0

        [[inrush]]
        node = "A"
        rate = 1.0
        ''')
    into = closed + '\n[[pump]]\nid = "P"\nnode = "A"\nto = "C"\ncapacity = 0.5\n'
    warns = [w for w in mines.validate(mines.load(write(tmp_path, into))).warnings if "cannot leave" in w]
    assert len(warns) == 1 and "the part of 2 nodes (C, D)" in warns[0] and "360 m3" in warns[0]
    out = into + '\n[[pump]]\nid = "P2"\nnode = "C"\nto = "A"\ncapacity = 0.5\n'
    path = write(tmp_path, out, "out.toml")
    assert not [w for w in mines.validate(mines.load(path)).warnings if "cannot leave" in w]


def test_what_spreadsheets_write_is_read(tmp_path):
    """A trailing comma (a blank cell past the header) and Excel's "CSV UTF-8" byte-order
    mark are no mistakes; a hydrograph file beside kind = "table" says the same thing."""
    (tmp_path / "nodes.csv").write_bytes("\ufeffid,x,y,z\nA,0,0,0,\nB,50,0,-1,\n".encode("utf-8"))
    (tmp_path / "roadways.csv").write_text("id,from,to\nR1,A,B\n")
    mine = mines.load(write(tmp_path, CSV_MINE))
    assert [n.id for n in mine.nodes] == ["A", "B"] and mines.validate(mine).errors == []
    (tmp_path / "h.csv").write_text("time_s,rate_m3s\n0,1\n60,2\n")
    text = BASE + '\n[[inrush]]\nnode = "A"\nkind = "table"\nfile = "h.csv"\n'
    m = mines.load(write(tmp_path, text, "hyd.toml"))
    assert m.inrushes[0].hydrograph.kind == "table" and list(m.inrushes[0].hydrograph.rates) == [1.0, 2.0]
    assert str(tmp_path / "h.csv") in m.files


@pytest.mark.parametrize("addition, fragment", [
    ("entry_loss = 1e300\n", "entry_loss = 1e+300 is beyond 100"),
    ('\n[[pump]]\nid = "P"\nnode = "A"\ncapacity = 1e300\n', "pump 'P': curve holds a flow over 10000 m^3/s"),
    ('\n[[inrush]]\nnode = "A"\nrate = 1e300\n', "an inflow of 1e+300 m^3/s is beyond 10000 m^3/s"),
])
def test_a_flow_or_loss_beyond_any_mine_is_refused(tmp_path, addition, fragment):
    text = BASE + addition
    path = write(tmp_path, text)
    assert_names(problems(path), path, fragment)


def test_a_junction_room_beyond_any_mine_is_refused(tmp_path):
    text = BASE.replace('z = 0.0\n', 'z = 0.0\narea = 1e300\n', 1)
    path = write(tmp_path, text)
    assert_names(problems(path), path, "node 'A'", "junction plan area 1e+300 m^2 is beyond")


def test_a_roadway_shorter_than_its_fall_is_refused(tmp_path):
    """R1 falls 1 m (z 0 to -1): a length of 0.1 m would be steeper than vertical, and
    the network solver's time step collapsed on such a roadway."""
    text = BASE + "length = 0.1\n"
    path = write(tmp_path, text)
    assert_names(problems(path), path, "roadway 'R1'", "length 0.1 m is shorter than the 1 m its inverts differ")
    ok = write(tmp_path, BASE + "length = 1.5\n", "ok.toml")
    assert mines.validate(mines.load(ok)).errors == []


def test_a_scenario_whose_water_arrives_deeper_than_it_turns_impassable_is_refused():
    """arrival 1 m, impassable 0.5 m: a place 0.7 m deep would be impassable and 'not reached'."""
    from floodnet.model import FloodModel, Scenario
    with pytest.raises(mines.MineError, match="arrival_depth 1 m is deeper than impassable_depth 0.5 m"):
        FloodModel(mines.load("demo"), Scenario(duration=600, report_interval=60, arrival_depth=1.0,
                                                impassable_depth=0.5))


def test_a_mines_own_inrush_at_an_outlet_is_refused_by_the_model_too():
    """A mine read without validation (a SWMM file, the Python API) with its own inrush at
    an outlet ran with 0 m3 in: the model checks the inrushes it uses, not only a scenario's."""
    from floodnet.model import FloodModel, Scenario
    from mines import Hydrograph, Inrush
    m = mines.load("demo")
    m.inrushes = [Inrush("PORTAL", Hydrograph("constant", rate=1.0))]
    with pytest.raises(mines.MineError, match="'PORTAL' is an outlet"):
        FloodModel(m, Scenario(duration=600, report_interval=60))


def test_a_scenario_inrush_at_a_shaft_top_is_refused():
    """The demo's shaft top is open to the surface; water let in there was never counted."""
    from floodnet.model import FloodModel, Scenario
    from mines import Hydrograph, Inrush
    with pytest.raises(mines.MineError, match=r"'SHAFT_TOP' is a shaft top.*L1_SHAFT \(by roadway SHAFT_U\)"):
        FloodModel(mines.load("demo"), Scenario(duration=600, report_interval=60,
                                                inrushes=[Inrush("SHAFT_TOP", Hydrograph("constant", rate=1.0))]))
