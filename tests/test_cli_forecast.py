"""`mineflood forecast`: the real command (click's CliRunner on the `mineflood` group, and
subprocesses of `python -m coupling.cli`) on real mine files, built-in mines and outputs.

Kept short: 1 h of the demo, minutes of small mines written to tmp_path.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from coupling.cli import main
from coupling.forecast_cmd import default_report_interval
from coupling.units import format_clock, parse_duration

REPO = Path(__file__).resolve().parents[1]

# A small mine: the face where water breaks in, a drift falling to a dip, a rise to the
# station, a free-draining adit portal and a refuge above the station. Its own inrush:
# 0.4 m3/s at FACE.
LINE_MINE = """
[mine]
name = "line"

[defaults]
shape = "rectangle"
width = 3.0
height = 2.5
manning_n = 0.025

[[node]]
id = "FACE"
x = 0.0
y = 0.0
z = 2.0

[[node]]
id = "DIP"
x = 100.0
y = 0.0
z = -1.0

[[node]]
id = "STATION"
x = 200.0
y = 0.0
z = 0.0

[[node]]
id = "PORTAL"
x = 300.0
y = 0.0
z = -0.5
kind = "outlet"

[[node]]
id = "REFUGE"
x = 200.0
y = 60.0
z = 1.5
kind = "refuge"

[[roadway]]
id = "R1"
from = "FACE"
to = "DIP"

[[roadway]]
id = "R2"
from = "DIP"
to = "STATION"

[[roadway]]
id = "R3"
from = "STATION"
to = "PORTAL"

[[roadway]]
id = "R4"
from = "STATION"
to = "REFUGE"

[[inrush]]
node = "FACE"
rate = 0.4
"""


@pytest.fixture()
def line_mine(tmp_path) -> Path:
    p = tmp_path / "mines" / "line.toml"
    p.parent.mkdir()
    p.write_text(LINE_MINE)
    return p


@pytest.fixture()
def out_dir(tmp_path) -> Path:
    d = tmp_path / "out"
    d.mkdir()
    return d


def run_cli(*args: str):
    return CliRunner().invoke(main, ["forecast", *map(str, args)])


def run_json(*args: str) -> dict:
    r = run_cli(*args, "--json", "-q")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def place(d: dict, node: str) -> dict:
    return next(p for p in d["key_places"] if p["id"] == node)


# ----------------------------------------------------------------------- units
@pytest.mark.parametrize("text,seconds", [("90s", 90), ("10min", 600), ("6h", 21600), ("2d", 172800),
                                          ("1h30min", 5400), ("3600", 3600), ("1.5h", 5400), ("2h 15m 10s", 8110),
                                          ("10 MIN", 600)])
def test_parse_duration_reads_human_units(text, seconds):
    assert parse_duration(text) == seconds


@pytest.mark.parametrize("text", ["5parsecs", "-5", "nan", "inf", "1e3", "h", "1h1h", "", "1h30", "six hours"])
def test_parse_duration_rejects_junk_naming_text_and_forms(text):
    with pytest.raises(ValueError) as e:
        parse_duration(text)
    msg = str(e.value)
    assert (repr(text) in msg or "empty" in msg) and "10min" in msg and "6h" in msg


def test_default_report_interval_is_ten_minutes_or_a_round_hundredth():
    assert default_report_interval(2 * 86400) == 600
    assert default_report_interval(6 * 3600) == 300        # 216 s rounded up
    assert default_report_interval(3600) == 60
    assert default_report_interval(90) == 1
    assert format_clock(3 * 3600 + 125.4) == "3:02:05" and format_clock(float("nan")) == "-"


# ----------------------------------------------------------------------- the README's command
def test_subprocess_demo_writes_summary_and_a_ugrid_file_that_opens_everywhere(out_dir):
    out = out_dir / "out.nc"
    p = subprocess.run([sys.executable, "-m", "coupling.cli", "forecast", "demo", "-o", str(out), "--duration", "1h"],
                       capture_output=True, text=True, timeout=300, cwd=REPO)
    assert p.returncode == 0, p.stderr
    text = p.stdout
    for expected in ("Forecast for mine demo", "at DH1300E3_1", "Key places", "first water", "impassable",
                     "REFUGE_1", "REFUGE_2", "SHAFT_TOP", "PORTAL", "L2_SHAFT", "balance", "real time", str(out)):
        assert expected in text, (expected, text)
    assert p.stderr == ""                                   # no progress bar off a terminal
    assert sorted(os.listdir(out_dir)) == ["out.nc"]        # no stray temporaries

    import xarray as xr
    import xugrid
    from ugrid_checks.check import check_dataset

    with xr.open_dataset(out) as ds:
        assert ds.sizes["time"] == 61                       # 1 h at the default 1 min reports, plus t = 0
        assert ds["time"].values[-1] - ds["time"].values[0] == np.timedelta64(3600, "s")
        assert ds.attrs["Conventions"] == "CF-1.8 UGRID-1.0"
        assert json.loads(ds.attrs["scenario"])["inrushes"][0]["node"] == "DH1300E3_1"
        assert ds["impassable_time"].attrs["impassable_depth"] == 0.5
        assert ds["impassable_time"].attrs["impassable_depth_velocity"] == 0.6
    uds = xugrid.open_dataset(out)
    assert isinstance(uds.ugrid.grid, xugrid.Ugrid1d) and uds.ugrid.grid.n_node == 96
    checker = check_dataset(str(out), print_summary=False)
    assert checker.logger.N_FAILURES == 0, [r.msg for r in checker.logger.report_statement_logrecords()]


# ----------------------------------------------------------------------- summary and scenario
def test_json_summary_lists_key_places_volumes_and_a_closed_balance(line_mine):
    d = run_json(line_mine, "--duration", "20min", "--node", "DIP")
    assert d["mine"]["name"] == "line" and d["mine"]["nodes"] == 5
    ids = [p["id"] for p in d["key_places"]]
    assert ids[:2] == ["FACE", "DIP"]                       # inrush, then the named node
    assert set(ids) == {"FACE", "DIP", "PORTAL", "REFUGE"}
    assert place(d, "FACE")["roles"] == ["inrush"] and place(d, "DIP")["roles"] == ["named"]
    dip = place(d, "DIP")
    assert 0 < dip["arrival_time_s"] < dip["impassable_time_s"] < 1200 and dip["max_depth_m"] > 0.5
    assert d["scenario"]["inrushes"][0] == {"node": "FACE", "hydrograph": {"kind": "constant", "rate": 0.4},
                                            "description": "constant 0.4 m3/s"}
    assert d["inflow_volume_m3"] == pytest.approx(0.4 * 1200, rel=1e-9)
    assert d["inflow_volume_m3"] - d["outflow_volume_m3"] == pytest.approx(d["flooded_volume_m3"], abs=1e-6)
    assert abs(d["mass_balance_error_m3"]) < 1e-6 and d["steps"] > 0 and d["wall_s"] > 0
    assert d["output"] is None


def test_text_summary_reads_at_a_glance(line_mine):
    r = run_cli(line_mine, "--duration", "20min", "--start", "2026-03-01T06:00:00")
    assert r.exit_code == 0, r.output
    t = r.stdout
    assert "inrush     at FACE: constant 0.4 m3/s" in t
    assert "simulated  20 min from 2026-03-01T06:00:00, reported every 15 s" in t
    assert "impassable on foot from 0.5 m deep or depth x speed 0.6 m2/s" in t
    assert "and clock times" in t and " 06:0" in t          # clock times beside the elapsed ones
    assert "REFUGE" in t and "not reached" in t
    assert "output     none" in t


def test_command_line_inrush_overrides_the_mine_files(line_mine):
    d = run_json(line_mine, "--duration", "10min", "--inrush", "STATION", "--rate", "0.2", "--decay", "1h",
                 "--stop", "5min")
    (inr,) = d["scenario"]["inrushes"]
    assert inr["node"] == "STATION"
    assert inr["hydrograph"] == {"kind": "decay", "rate": 0.2, "tau": 3600.0, "stop_time": 300.0}
    assert d["inflow_volume_m3"] == pytest.approx(0.2 * 3600 * -math.expm1(-300 / 3600), rel=1e-6)
    assert [p["id"] for p in d["key_places"]][0] == "STATION"


def test_rate_alone_keeps_the_files_inrush_node_and_ramp_shapes_it(line_mine):
    d = run_json(line_mine, "--duration", "10min", "--rate", "0.3", "--ramp", "2min")
    (inr,) = d["scenario"]["inrushes"]
    assert inr["node"] == "FACE" and inr["hydrograph"] == {"kind": "ramp", "rate": 0.3, "ramp_time": 120.0}
    assert d["inflow_volume_m3"] == pytest.approx(0.5 * 0.3 * 120 + 0.3 * 480, rel=1e-6)


def test_hydrograph_csv_is_the_inflow(line_mine, tmp_path):
    csv = tmp_path / "q.csv"
    csv.write_text("time_s,rate_m3s\n0,0\n300,0.6\n600,0\n")
    d = run_json(line_mine, "--duration", "15min", "--hydrograph", csv)
    assert d["scenario"]["inrushes"][0]["hydrograph"]["kind"] == "table"
    assert d["inflow_volume_m3"] == pytest.approx(0.5 * 600 * 0.6, rel=1e-6)


def test_csv_format_writes_the_csv_folder(line_mine, out_dir):
    target = out_dir / "fc"
    r = run_cli(line_mine, "--duration", "5min", "-o", target)          # no .nc suffix: csv
    assert r.exit_code == 0, r.output
    assert f"{target} (csv)" in r.stdout
    assert sorted(os.listdir(out_dir)) == ["fc"]
    names = set(os.listdir(target))
    assert {"nodes.csv", "edges.csv", "node_depth.csv", "volumes.csv", "metadata.json"} <= names
    rows = (target / "nodes.csv").read_text().splitlines()
    assert rows[0].startswith("node_id,kind") and len(rows) == 6
    meta = json.loads((target / "metadata.json").read_text())
    assert meta["scenario"]["inrushes"][0]["node"] == "FACE"
    # a second run replaces the earlier CSV forecast
    r = run_cli(line_mine, "--duration", "5min", "-o", target, "--format", "csv")
    assert r.exit_code == 0, r.output


def test_mine_warnings_go_to_stderr_and_the_run_goes_on(line_mine):
    text = line_mine.read_text() + '\n[[node]]\nid = "LOST"\nx = 500.0\ny = 500.0\nz = 0.0\n'
    line_mine.write_text(text)
    r = run_cli(line_mine, "--duration", "2min", "-q")
    assert r.exit_code == 0, r.output
    assert "warning:" in r.stderr and "not connected" in r.stderr and "LOST" in r.stderr
    assert r.stderr.count("warning:") == 1
    assert "Forecast for mine line" in r.stdout
    assert "warnings   1 about the mine" in r.stdout and "not connected" in r.stdout   # repeated in the summary


# ----------------------------------------------------------------------- bad input: exit 2, nothing written
BAD_CASES = {
    "unknown inrush node": (["--inrush", "NOPE", "--rate", "1"], ["NOPE", "--inrush", "not in the mine"]),
    "unknown report node": (["--node", "DIPP"], ["DIPP", "--node", "did you mean 'DIP'"]),
    # the water was dropped: 0 m3 flowed in and every place read 'not reached'
    "inrush at an outlet": (["--inrush", "PORTAL", "--rate", "1"], ["--inrush PORTAL", "is an outlet",
                                                                     "leave the mine unseen", "put the inrush there"]),
    "negative rate": (["--rate", "-1"], ["--rate", ">= 0"]),
    "NaN rate": (["--rate", "nan"], ["--rate", "nan", "finite"]),
    "rate beyond any inrush": (["--rate", "1e300"], ["--rate 1e+300", "beyond 10000 m3/s"]),
    "unparsable duration": (["--duration", "5parsecs"], ["--duration", "5parsecs", "10min"]),
    "zero duration": (["--duration", "0"], ["--duration", "longer than zero"]),
    "report longer than duration": (["--duration", "10min", "--report", "1h"], ["--report", "longer than"]),
    # 18 million report times: it ran until killed
    "report times beyond a file": (["--duration", "30min", "--report", "0.0001s"],
                                   ["--report 0.0001s", "18,000,000 report times", "--report 1s or longer"]),
    "decay without rate": (["--decay", "1h"], ["--decay", "--rate"]),
    "rate and hydrograph": (["--rate", "1", "--hydrograph", "q.csv"], ["--rate", "--hydrograph"]),
    "missing hydrograph file": (["--hydrograph", "none.csv"], ["none.csv"]),
    "bad start time": (["--start", "yesterday"], ["--start", "yesterday", "ISO 8601"]),
    "bad threshold": (["--impassable-depth", "0"], ["--impassable-depth", "positive"]),
    # a place 0.7 m deep was impassable and yet 'not reached' (arrival at 1 m)
    "arrival deeper than impassable": (["--arrival-depth", "1", "--impassable-depth", "0.5"],
                                       ["--arrival-depth 1", "--impassable-depth 0.5", "at or below"]),
    "patch at an unknown node": (["--patches", "DIPP"], ["--patches", "'DIPP'", "did you mean DIP"]),
    "bad patch mode": (["--patches", "DIP:fast"], ["--patches", "'fast'", "NODE:closure"]),
    "render without patches": (["--render", "{out}/images"], ["--render", "--patches"]),
    "zero detail budget": (["--patches", "DIP", "--detail-budget", "0"], ["--detail-budget", "positive"]),
    "patch spacing too coarse": (["--patches", "DIP", "--detail-dx", "0.5"], ["'DIP'", "--detail-dx 0.5", "too coarse", "or less"]),
    "csv format for a .nc name": (["-o", "{out}/x.nc", "--format", "csv"], ["x.nc", ".zip"]),
    "output in a missing directory": (["-o", "{out}/missing/out.nc"], ["missing", "does not exist", "mkdir -p"]),
    "output over a folder that is not a forecast": (["-o", "{tmp}", "--format", "csv"],
                                                    ["not an earlier mineflood CSV forecast"]),
    # /proc takes no new file even for root, whom the permission bits let through: the
    # check creates one, before the mine is read (it was exit 1 when the writer opened);
    # for other users the permission bits already refuse it
    "output where no file can be created": (["-o", "/proc/out.nc"], ["/proc", "choose another output path"]),
    "cell length too small for the mine": (["--dx", "1e-6"], ["--dx", "cells", "give a cell length of at least"]),
    "cell length longer than a kilometre": (["--dx", "1e300"], ["dx = 1e+300 m", "longer than 1 km"]),
    # the cache was only found unwritable after a measurement had been paid for (OSError)
    "closure cache that cannot be written": (["--patches", "DIP:closure", "--closure-cache", "/proc/nope"],
                                             ["--closure-cache /proc/nope", "cannot be kept", "--closure-cache none"]),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_input_exits_2_naming_the_item_and_writes_nothing(case, line_mine, out_dir, tmp_path):
    args, expected = BAD_CASES[case]
    args = [a.format(out=out_dir, tmp=tmp_path) for a in args]
    if "-o" not in args:
        args += ["-o", str(out_dir / "out.nc")]
    r = run_cli(line_mine, *args)
    assert r.exit_code == 2, (case, r.output)
    for e in expected:
        assert e in r.stderr, (case, e, r.stderr)
    assert r.stdout == ""
    assert os.listdir(out_dir) == []                        # no output, no temporary
    assert sorted(os.listdir(tmp_path)) == ["mines", "out"]


def test_a_hydrograph_file_beyond_any_inrush_is_refused_as_a_rate_is(line_mine, out_dir):
    """A table of 1e9 m3/s ran into a time step of 7e-8 s, with advice to refine --dx."""
    csv = line_mine.parent / "big.csv"
    csv.write_text("time_s,rate_m3s\n0,1e9\n600,1e9\n")
    r = run_cli(line_mine, "--duration", "10min", "--hydrograph", csv, "-o", out_dir / "out.nc")
    assert r.exit_code == 2, r.output
    assert "big.csv" in r.stderr and "beyond 10000 m3/s" in r.stderr and "m3/s" in r.stderr
    assert os.listdir(out_dir) == []


def test_the_mine_file_named_as_a_csv_output_folder_is_refused_as_the_input(line_mine):
    """-o naming the mine file (a CSV folder, by its name) was told to 'remove it'."""
    before = line_mine.read_text()
    r = run_cli(line_mine, "--duration", "2min", "-o", line_mine)
    assert r.exit_code == 2, r.output
    assert "is the input file" in r.stderr and "remove it" not in r.stderr
    assert line_mine.read_text() == before


def test_the_output_may_not_replace_the_mine_file(line_mine):
    """-o naming the input file with --format netcdf wrote the forecast over the mine."""
    before = line_mine.read_text()
    r = run_cli(line_mine, "--duration", "2min", "-o", line_mine, "--format", "netcdf")
    assert r.exit_code == 2, r.output
    assert "is the input file" in r.stderr and "would destroy it" in r.stderr
    assert line_mine.read_text() == before


def test_mine_with_a_validation_error_exits_2_naming_file_item_and_fix(line_mine, out_dir):
    line_mine.write_text(LINE_MINE.replace('to = "REFUGE"', 'to = "REFUGEE"'))
    r = run_cli(line_mine, "-o", out_dir / "out.nc")
    assert r.exit_code == 2
    assert str(line_mine) in r.stderr and "'R4'" in r.stderr and "REFUGEE" in r.stderr and "add the node" in r.stderr
    assert os.listdir(out_dir) == []


def test_inrush_alone_moves_the_files_hydrograph(line_mine):
    d = run_json(line_mine, "--duration", "5min", "--inrush", "STATION")
    assert d["scenario"]["inrushes"] == [{"node": "STATION", "hydrograph": {"kind": "constant", "rate": 0.4},
                                          "description": "constant 0.4 m3/s"}]


def test_no_inrush_anywhere_exits_2_naming_the_fix(tmp_path, out_dir):
    mine = tmp_path / "dry.toml"
    mine.write_text(LINE_MINE.split("[[inrush]]")[0])
    for extra in ([], ["--inrush", "FACE"]):
        r = run_cli(mine, "-o", out_dir / "out.nc", *extra)
        assert r.exit_code == 2
        assert str(mine) in r.stderr and "--rate Q" in r.stderr and "--hydrograph CSV" in r.stderr
        assert os.listdir(out_dir) == []


def test_solver_failure_exits_1_naming_where_and_when_and_writes_nothing(line_mine, out_dir, monkeypatch):
    from floodnet import model as fm

    real = fm.FloodModel.advance_to

    def failing(self, t_end, *a, **k):
        if t_end > 60:
            raise fm.SolverError("the level solver did not converge at t = 60.000 s in roadway 'R2' (cell 3 of 5)",
                                 60.0, "roadway 'R2' (cell 3 of 5)")
        return real(self, t_end, *a, **k)

    monkeypatch.setattr(fm.FloodModel, "advance_to", failing)
    r = run_cli(line_mine, "--duration", "5min", "-o", out_dir / "out.nc")
    assert r.exit_code == 1
    assert "solver failed" in r.stderr and "roadway 'R2'" in r.stderr and "t = 60.000 s" in r.stderr
    assert "Nothing was written" in r.stderr
    assert os.listdir(out_dir) == []


# ----------------------------------------------------------------------- interruption
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_whose_exception_was_lost_still_stops_the_run_at_the_next_report(sig):
    # a Ctrl-C during the first run's compilation can lose its exception inside the
    # compiler; the signal is kept, and the next report raises it again
    from coupling.forecast_cmd import _Interrupts, _Terminated
    intr = _Interrupts()
    try:
        intr.handler(sig, None)
    except BaseException:       # noqa: BLE001 -- swallowed, as inside the compiler
        pass
    reported = []
    with pytest.raises(_Terminated if sig == signal.SIGTERM else KeyboardInterrupt):
        intr.checked(lambda *a: reported.append(a))(60.0, 3600.0, 10, 0.5)
    assert reported == []       # the report after the signal is not shown as progress


@pytest.mark.parametrize("sig,status,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_interrupt_leaves_no_partial_file_and_exits_nonzero(sig, status, word, out_dir):
    out = out_dir / "long.nc"
    # A suite started as a background job inherits SIGINT ignored (shells do that), and Python
    # then installs no Ctrl-C handler in the child: give the child the default disposition a
    # user's terminal gives it (seen: a clean-clone run from a background job exited 0 here).
    p = subprocess.Popen([sys.executable, "-m", "coupling.cli", "forecast", "demo", "-o", str(out),
                          "--duration", "30d"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        t0 = time.monotonic()
        while not any(n.startswith(".long.nc.tmp-") for n in os.listdir(out_dir)):
            assert p.poll() is None, p.communicate()
            assert time.monotonic() - t0 < 120, "the temporary file never appeared"
            time.sleep(0.05)
        time.sleep(1.0)                                     # well into writing (30 days take ~30 s)
        p.send_signal(sig)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == status, stderr
    assert f"{word} at t = " in stderr and "no output written" in stderr
    assert stdout == ""
    assert os.listdir(out_dir) == []


def test_a_file_without_a_start_says_its_1970_origin_is_not_a_date(line_mine, tmp_path):
    """CF needs a time origin; without --start it is 1970-01-01, which GIS tools show as
    dates. The forecast's file says the origin stands for the inrush start; with --start
    its origin is that clock time and there is nothing to explain."""
    import netCDF4
    for args, name in (((), "none.nc"), (("--start", "2026-03-01T06:00:00"), "given.nc")):
        r = run_cli(line_mine, "--duration", "5min", *args, "-o", tmp_path / name, "-q")
        assert r.exit_code == 0, r.output
    with netCDF4.Dataset(tmp_path / "none.nc") as ds:
        assert ds["time"].units == "seconds since 1970-01-01 00:00:00"
        assert "no clock time was given" in ds["time"].comment
    with netCDF4.Dataset(tmp_path / "given.nc") as ds:
        assert ds["time"].units == "seconds since 2026-03-01 06:00:00"
        assert "comment" not in ds["time"].ncattrs()
