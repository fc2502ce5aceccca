"""`mineflood forecast --patches`: the hybrid run through the real command, on a small
mine file: the patch's choice and cost in the summary, its interface in the NetCDF,
the balance, and images with --render."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from coupling.cli import main

from test_cli_forecast import LINE_MINE


@pytest.fixture(scope="module")
def hybrid_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("hybrid")
    mine = d / "line.toml"
    mine.write_text(LINE_MINE)
    out = d / "out.nc"
    r = CliRunner().invoke(main, ["forecast", str(mine), "--duration", "30s", "--report", "10s", "--patches",
                                  "FACE", "--closure-cache", str(d / "cache"), "--render", str(d / "img"),
                                  "-o", str(out), "--json", "-q"])
    return r, out, d


def test_a_forecast_with_a_patch_states_it_and_its_balance(hybrid_run):
    r, out, d = hybrid_run
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    p = s["patches"]
    assert [c["node"] for c in p["chosen"]] == ["FACE"] and p["chosen"][0]["mode"] == "online"
    (run,) = p["runs"]
    # water crossed into the network within 30 s and both sides counted the same
    (itf,) = run["interfaces"]
    assert itf["crossed_sph_m3"] > 0.5
    # and the momentum it crossed with, downstream (positive along the roadway)
    assert itf["crossed_momentum_kg_m_s"] > 0.0
    assert abs(itf["mismatch_m3"]) <= 1e-12 * s["inflow_volume_m3"]
    # 0.4 m3/s for 30 s came in, and the hybrid balance closes (network + patch)
    assert s["inflow_volume_m3"] == pytest.approx(12.0, rel=1e-9)
    assert s["mass_balance_relative_error"] <= 1e-9
    assert p["sph_wall_s"] > 0


def test_the_netcdf_has_the_patch_interfaces_over_time(hybrid_run):
    import xarray as xr
    r, out, d = hybrid_run
    with xr.open_dataset(out) as ds:
        assert list(ds["patch_interface_node"].values) == ["FACE"]
        assert list(ds["patch_interface_role"].values) == ["outflow"]
        q = ds["patch_interface_discharge"].values[:, 0]
        # nothing has crossed at t = 0; by 30 s the patch passes on most of the 0.4 m3/s
        assert q[0] == 0.0 and 0.1 < q[-1] < 0.6
        assert set(np.unique(ds["patch_interface_online"].values)) <= {0, 1, 2}
        # the mesh is the mine's own: its 5 nodes and 4 roadways, no interface node, no stub
        assert ds.sizes["mesh1d_nNodes"] == 5 and ds.sizes["mesh1d_nEdges"] == 4


def test_render_draws_the_patch_at_each_report_time(hybrid_run):
    r, out, d = hybrid_run
    pngs = sorted((d / "img" / "FACE" / "images").glob("frame_*.png"))
    assert len(pngs) >= 2 and all(p.stat().st_size > 10_000 for p in pngs)
