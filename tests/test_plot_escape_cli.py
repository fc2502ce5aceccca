"""`mineflood plot` and `mineflood escape` through click's CliRunner on real forecast files."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from coupling.escape_cmd import escape, parse_time
from coupling.plot_cmd import plot
from floodnet.report import NetworkMesh, Snapshot, Summary
from writer_helpers import demo_forecast_file, write_nc


@pytest.fixture(scope="module")
def demo_nc(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "demo.nc"
    demo_forecast_file(path, hours=3.0, step_min=20.0)
    return path


@pytest.fixture(scope="module")
def line_nc(tmp_path_factory):
    """O -- X -- R (refuge), 100 m each; X reaches 0.5 m at t = 500 s (0 -> 1 m over 1000 s)."""
    path = tmp_path_factory.mktemp("cli") / "line.nc"
    mesh = NetworkMesh(["O", "X", "R"], np.array([0.0, 100.0, 200.0]), np.zeros(3), np.zeros(3),
                       ["junction", "junction", "refuge"], ["OX", "XR"], np.array([[0, 1], [1, 2]]),
                       np.array([100.0, 100.0]), np.array([3.0, 3.0]), np.array([10.0, 10.0]), mine_name="line")
    snaps = []
    for t in (0.0, 1000.0, 2000.0):
        d = np.array([0.0, min(t / 1000.0, 1.0), 0.0])
        snaps.append(Snapshot(t, d, d, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), 0.0, 0.0, 0.0))
    summ = Summary(np.array([np.nan, 50.0, np.nan]), np.array([np.nan, 500.0, np.nan]), np.array([0.0, 1.0, 0.0]),
                   np.full(2, np.nan), np.zeros(2))
    return write_nc(path, mesh, snaps, summ, start_time="2026-03-01T06:00:00")


def test_plot_writes_pngs_and_lists_them(demo_nc, tmp_path):
    r = CliRunner().invoke(plot, [str(demo_nc), "-o", str(tmp_path), "--nodes", "L2_5,REFUGE_2",
                                  "--path", "DH1300E3_1,REFUGE_2", "--times", "0.5,1h,3", "--dpi", "50"])
    assert r.exit_code == 0, r.output
    listed = r.output.split()
    assert len(listed) == 4 and all(p.endswith(".png") for p in listed)
    for p in listed:
        assert open(p, "rb").read(8) == b"\x89PNG\r\n\x1a\n"


def test_plot_makes_its_figures_folder_as_the_readme_tour_uses_it(demo_nc, tmp_path):
    """`mineflood plot demo.nc -o figures/` failed with "create it first"."""
    r = CliRunner().invoke(plot, [str(demo_nc), "-o", str(tmp_path / "figures"), "--dpi", "50"])
    assert r.exit_code == 0, r.output
    assert len(list((tmp_path / "figures").glob("*.png"))) == 4
    # one level only: a missing parent is refused, and nothing is made
    r = CliRunner().invoke(plot, [str(demo_nc), "-o", str(tmp_path / "nope" / "figures")])
    assert r.exit_code == 2 and "does not exist" in r.output and not (tmp_path / "nope").exists()
    # and a bad request makes no folder either
    r = CliRunner().invoke(plot, [str(demo_nc), "-o", str(tmp_path / "figs2"), "--nodes", "L2_55"])
    assert r.exit_code == 2 and not (tmp_path / "figs2").exists()


def test_plot_bad_node_exits_2_naming_it(demo_nc, tmp_path):
    r = CliRunner().invoke(plot, [str(demo_nc), "-o", str(tmp_path), "--nodes", "L2_55"])
    assert r.exit_code == 2 and "L2_55" in r.output and "did you mean" in r.output


def test_plot_missing_file_exits_2(tmp_path):
    r = CliRunner().invoke(plot, [str(tmp_path / "none.nc")])
    assert r.exit_code == 2 and "no such file" in r.output


def test_plot_not_a_forecast_exits_2(tmp_path):
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    r = CliRunner().invoke(plot, [str(bad)])
    assert r.exit_code == 2 and "not a NetCDF file" in r.output


def test_escape_text_names_route_deadline_and_hazard(line_nc):
    r = CliRunner().invoke(escape, [str(line_nc), "--from", "O"])
    assert r.exit_code == 0, r.output
    # X reaches 0.5 m at 500 s; X-R is left at 500 at the latest -> leave O by 300 s = T+00:05:00
    assert "Departure deadline: T+00:05:00 (2026-03-01 06:05:00 UTC)" in r.output
    assert "Route: O -> X -> R" in r.output
    assert "water at node X reaches 0.5 m deep" in r.output


def test_escape_json_and_walk_speed(line_nc):
    r = CliRunner().invoke(escape, [str(line_nc), "--from", "O", "--walk-speed", "2", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["deadline_s"] == pytest.approx(400.0, abs=1e-6)        # 500 - 200 m / 2 m/s
    assert d["route"] == ["O", "X", "R"] and d["destination"] == "R" and d["feasible"] is True
    assert d["arrival_s"] == pytest.approx(500.0, abs=1e-6)


def test_escape_now_after_the_deadline_reports_no_route(line_nc):
    r = CliRunner().invoke(escape, [str(line_nc), "--from", "O", "--now", "6min", "--json"])
    assert r.exit_code == 0
    assert json.loads(r.output)["feasible"] is False


@pytest.mark.parametrize("now, fragment", [("-5", "after the inrush start"), ("nan", "after the inrush start"),
                                           ("99h", "outside the forecast")])
def test_escape_now_outside_the_forecast_exits_2(line_nc, now, fragment):
    """A negative, NaN or past-the-end --now was answered (NaN as now_s: null)."""
    r = CliRunner().invoke(escape, [str(line_nc), "--from", "O", "--now", now])
    assert r.exit_code == 2 and fragment in r.output, r.output


@pytest.mark.parametrize("times", ["-1", "99", "nan"])
def test_plot_times_outside_the_forecast_exit_2_drawing_nothing(line_nc, tmp_path, times):
    """They were snapped to the nearest report time without a word (NaN to t = 0)."""
    r = CliRunner().invoke(plot, [str(line_nc), "-o", str(tmp_path), "--times", times])
    assert r.exit_code == 2 and "outside the forecast" in r.output, r.output
    assert list(tmp_path.iterdir()) == []


def test_plot_times_within_half_a_report_of_an_end_are_that_end(line_nc, tmp_path):
    """Each profile time is drawn at its nearest report: a time rounded a little past the
    end (under half a report interval) is the end, not an error."""
    from coupling.writers.ncread import ForecastFile
    with ForecastFile(line_nc) as ff:
        t = ff.times
    past = float(t[-1] + 0.4 * (t[1] - t[0])) / 3600.0
    r = CliRunner().invoke(plot, [str(line_nc), "-o", str(tmp_path), "--times", f"{past!r}"])
    assert r.exit_code == 0, r.output


def test_escape_bad_node_exits_2(line_nc):
    r = CliRunner().invoke(escape, [str(line_nc), "--from", "Q"])
    assert r.exit_code == 2 and "no node 'Q'" in r.output


def test_escape_bad_target_and_speed_exit_2(line_nc):
    assert CliRunner().invoke(escape, [str(line_nc), "--from", "O", "--to", "Z"]).exit_code == 2
    r = CliRunner().invoke(escape, [str(line_nc), "--from", "O", "--walk-speed", "-1"])
    assert r.exit_code == 2 and "walk speed" in r.output


def test_escape_on_the_demo_mine(demo_nc):
    r = CliRunner().invoke(escape, [str(demo_nc), "--from", "L2_5", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["feasible"] and d["route"][0] == "L2_5" and d["destination"] in d["targets"]


@pytest.mark.parametrize("text,seconds", [("5400", 5400.0), ("90min", 5400.0), ("1.5h", 5400.0),
                                          ("1h30m", 5400.0), ("2h 15m 10s", 8110.0)])
def test_time_parsing(text, seconds):
    assert parse_time(text) == seconds


def test_time_parsing_rejects_junk():
    with pytest.raises(ValueError):
        parse_time("soon")
    assert CliRunner().invoke(escape, ["x.nc", "--from", "O", "--now", "soon"]).exit_code == 2
