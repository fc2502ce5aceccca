"""``mineflood info``: the real command, through click's CliRunner and as a subprocess."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import mines
from coupling.cli import main
from mines.formats.toml_format import write_mine

REPO = Path(__file__).resolve().parents[1]
SCENES = ["scene_horizontal", "scene_dip", "scene_slope", "scene_fork"]
BROKEN = '''[mine]
name = "broken"

[[node]]
id = "A"
x = 0.0
y = 0.0
z = 0.0

[[roadway]]
id = "R_BAD"
from = "A"
to = "NOWHERE"
'''


def run(*args: str):
    return CliRunner().invoke(main, list(args))


def expected_totals(m: mines.Mine) -> tuple[float, float]:
    """Roadway length (m) and full volume (m^3) computed one roadway at a time, independently of info."""
    idx = m.node_index()
    lengths = [m.roadway_length(r, idx) for r in m.roadways]
    return sum(lengths), sum(L * r.section.full_area for L, r in zip(lengths, m.roadways))


def json_info(spec: str) -> dict:
    r = run("info", spec, "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


@pytest.mark.parametrize("spec", ["demo", *SCENES])
def test_info_on_builtin_mines(spec):
    """The summary names the mine and gives its counts; the exit status is 0."""
    m = mines.load(spec)
    r = run("info", spec)
    assert r.exit_code == 0, r.output
    assert f"mine {m.name}" in r.stdout
    assert f"nodes       {len(m.nodes)}:" in r.stdout
    assert f"roadways    {len(m.roadways)}:" in r.stdout
    assert "connected   yes, one component" in r.stdout
    for i in m.inrushes:
        assert f"at {i.node}: {i.hydrograph.describe()}" in r.stdout
    assert r.stderr == ""


def test_info_text_for_demo_has_every_section():
    r = run("info", "demo")
    m = mines.load("demo")
    length, volume = expected_totals(m)
    out = r.stdout
    assert "1 storage" in out and "1 outlet" in out and "1 shaft_top" in out and "2 refuge" in out
    assert f"{length / 1000:,.3f} km" in out
    assert f"{volume:,.0f} m3 when full" in out
    assert "lowest      SUMP -64.00 m (storage)" in out
    assert "P1: SUMP out of the mine" in out
    assert "warnings    none" in out


@pytest.mark.parametrize("spec", ["demo", "scene_fork", "synthetic:2000"])
def test_json_summary_matches_the_mine(spec):
    """--json parses and its numbers equal those computed roadway by roadway (1e-9 relative: sums of ~1e5 terms)."""
    m = mines.load(spec)
    doc = json_info(spec)
    length, volume = expected_totals(m)
    assert doc["name"] == m.name
    assert doc["node_count"] == len(doc["nodes"]) == len(m.nodes)
    assert doc["roadway_count"] == len(doc["roadways"]) == len(m.roadways)
    assert sum(doc["nodes_by_kind"].values()) == len(m.nodes)
    assert sum(doc["roadways_by_shape"].values()) == len(m.roadways)
    assert doc["total_length_m"] == pytest.approx(length, rel=1e-9)
    assert doc["total_volume_m3"] == pytest.approx(volume, rel=1e-9)
    assert doc["elevation_min_m"] == min(n.z for n in m.nodes)
    assert doc["elevation_max_m"] == max(n.z for n in m.nodes)
    lowest = sorted(m.nodes, key=lambda n: n.z)[:5]
    assert [n["z"] for n in doc["lowest_nodes"]] == [n.z for n in lowest]
    assert doc["components"] == {"count": 1, "sizes": [len(m.nodes)]}
    assert len(doc["pumps"]) == len(m.pumps) and len(doc["inrushes"]) == len(m.inrushes)
    idx = m.node_index()
    for row, r in zip(doc["roadways"], m.roadways):
        assert (row["id"], row["from"], row["to"], row["shape"]) == (r.id, r.from_node, r.to_node, r.section.shape)
        assert row["length"] == pytest.approx(m.roadway_length(r, idx), rel=1e-12)
    first = doc["nodes"][0]
    n0 = m.nodes[0]
    assert first == {"id": n0.id, "kind": n0.kind, "x": n0.x, "y": n0.y, "z": n0.z}


def test_inrush_volume_in_json_is_the_first_day():
    """Demo: 2 m3/s decaying with tau 8 h delivers Q tau (1 - exp(-24/8)) in 24 h."""
    doc = json_info("demo")
    tau = 8 * 3600.0
    assert doc["inrushes"][0]["volume_first_day_m3"] == pytest.approx(2.0 * tau * (1 - math.exp(-3.0)), rel=1e-12)


def test_info_on_a_toml_file(tmp_path):
    """A mine file gives the same summary as the built-in mine it was written from."""
    write_mine(mines.load("demo"), tmp_path / "demo.toml")
    from_file = json_info(str(tmp_path / "demo.toml"))
    builtin = json_info("demo")
    assert from_file["source"] == str(tmp_path / "demo.toml")
    for key in ("node_count", "roadway_count", "nodes_by_kind", "roadways_by_shape", "lowest_nodes", "pumps",
                "inrushes", "components", "total_length_m", "total_volume_m3"):
        assert from_file[key] == builtin[key], key


def test_info_on_synthetic_mine():
    r = run("info", "synthetic:2000")
    assert r.exit_code == 0, r.output
    assert "roadways    2000:" in r.stdout and "connected   yes" in r.stdout


def test_disconnected_mine_is_summarised_with_a_warning(tmp_path):
    m = mines.load("scene_fork")
    m.nodes.append(mines.Node("LOST", 500.0, 0.0, 0.0))
    write_mine(m, tmp_path / "lost.toml")
    doc = json_info(str(tmp_path / "lost.toml"))
    assert doc["components"] == {"count": 2, "sizes": [len(m.nodes) - 1, 1]}
    assert len(doc["warnings"]) == 1 and "LOST" in doc["warnings"][0]
    r = run("info", str(tmp_path / "lost.toml"))
    assert "connected   NO: 2 components" in r.stdout and "warnings    1" in r.stdout


def test_reader_warnings_join_the_summary(monkeypatch):
    """What a reader warns about (e.g. a SWMM feature approximated) is listed with the mine's warnings."""
    import warnings

    real_load = mines.load

    def load_with_a_warning(spec):
        warnings.warn("model.inp: an open channel is treated as a closed roadway", UserWarning)
        return real_load("scene_dip")

    monkeypatch.setattr(mines, "load", load_with_a_warning)
    doc = json_info("model.inp")
    assert doc["warnings"] == ["model.inp: an open channel is treated as a closed roadway"]
    r = run("info", "model.inp")
    assert "warnings    1" in r.stdout and "treated as a closed roadway" in r.stdout


def test_invalid_mine_exits_2_naming_the_item(tmp_path):
    """Validation errors go to stderr, one per problem, and the exit status is 2."""
    path = tmp_path / "broken.toml"
    path.write_text(BROKEN)
    r = run("info", str(path))
    assert r.exit_code == 2
    assert r.stdout == ""
    assert f"{path}:11: roadway 'R_BAD'" in r.stderr and "'NOWHERE'" in r.stderr


@pytest.mark.parametrize("args", [["info", "no_such_mine.toml"], ["info", "not-a-mine"], ["info", "synthetic:3"],
                                  ["info"], ["info", "--frobnicate"]])
def test_bad_input_exits_2(args):
    r = run(*args)
    assert r.exit_code == 2
    assert "Error:" in r.stderr


def test_failed_run_exits_1(monkeypatch):
    """Anything other than bad input is a failed run: exit 1, a one-line reason, no traceback."""
    def boom(mine):
        raise RuntimeError("solver blew up")

    monkeypatch.setattr(mines, "validate", boom)
    r = run("info", "demo")
    assert r.exit_code == 1
    assert "the run failed: RuntimeError: solver blew up" in r.stderr
    assert "Traceback" not in r.stderr
    r = run("--debug", "info", "demo")               # --debug lets the exception through
    assert r.exit_code == 1 and isinstance(r.exception, RuntimeError)


def test_list_and_version():
    r = run("info", "--list")
    assert r.exit_code == 0
    for name in mines.builtin_names():
        assert name in r.stdout
    assert "synthetic:N[:SEED]" in r.stdout
    r = run("--version")
    assert r.exit_code == 0 and "mineflood, version" in r.stdout
    r = run("--help")
    assert r.exit_code == 0 and "info" in r.stdout


def test_list_as_json_is_json():
    """``info --list --json`` printed the text listing."""
    r = run("info", "--list", "--json")
    assert r.exit_code == 0
    doc = json.loads(r.stdout)
    assert [b["name"] for b in doc["builtin"]] == list(mines.builtin_names())
    assert doc["synthetic"]["roadways_max"] == 1_000_000


def test_as_a_subprocess(tmp_path):
    """``python -m coupling.cli`` is the same command: exit 0 with the summary, 2 with the problem on stderr."""
    ok = subprocess.run([sys.executable, "-m", "coupling.cli", "info", "scene_dip", "--json"], cwd=REPO,
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["name"] == "scene_dip"
    path = tmp_path / "broken.toml"
    path.write_text(BROKEN)
    bad = subprocess.run([sys.executable, "-m", "coupling", "info", str(path)], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert "R_BAD" in bad.stderr and bad.stdout == ""


def test_a_folder_named_like_a_builtin_mine_does_not_hide_it(tmp_path, monkeypatch):
    # `mineflood detail demo -o demo/` leaves a folder called demo in the working directory;
    # `mineflood info demo` there must still mean the built-in mine
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demo").mkdir()
    assert len(mines.load("demo").roadways) == 97
    # any other folder is refused by name, with the fix
    (tmp_path / "workings").mkdir()
    r = CliRunner().invoke(main, ["info", "workings"])
    assert r.exit_code == 2
    assert "workings: is a folder, not a mine file" in r.output
