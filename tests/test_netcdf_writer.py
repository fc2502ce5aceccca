"""The NetCDF writer against DESIGN.md §4: layout, CF/UGRID attributes, tools that read it,
fill values, incremental growth, bounded memory, atomicity and early path errors."""
from __future__ import annotations

import glob
import json
import os
import tracemalloc

import netCDF4
import numpy as np
import pytest
import xarray as xr

from coupling.writers import NetCDFWriter, OutputPathError
from coupling.writers.netcdf import FILL_DOUBLE, _cache_for, _series_chunks
from writer_helpers import tiny_mesh, tiny_snapshot, tiny_summary

TIMES = [0.0, 60.0, 120.0, 180.0]


def write_tiny(path, crs=None, times=TIMES, **kw):
    mesh = tiny_mesh(crs)
    kw.setdefault("scheme", "hll-slot")
    kw.setdefault("version", "0.1.0")
    kw.setdefault("scenario", {"inrush": {"node": "A", "rate": 1.5, "stop_time": float("inf")}, "duration_s": 180})
    with NetCDFWriter(path, **kw) as w:
        w.open(mesh)
        for t in times:
            w.write(tiny_snapshot(mesh, t))
        w.close(tiny_summary(mesh))
    return mesh


def leftovers(directory):
    return glob.glob(os.path.join(directory, ".*tmp*"))


@pytest.fixture
def nc(tmp_path):
    path = tmp_path / "out.nc"
    write_tiny(path, crs="EPSG:32633", start_time="2026-03-01T06:00:00+01:00")
    return path


def test_dimensions_and_mesh_topology_follow_design(nc):
    with netCDF4.Dataset(nc) as ds:
        assert ds.dimensions["time"].isunlimited() and len(ds.dimensions["time"]) == 4
        assert len(ds.dimensions["mesh1d_nNodes"]) == 5 and len(ds.dimensions["mesh1d_nEdges"]) == 4
        assert len(ds.dimensions["Two"]) == 2
        m = ds["mesh1d"]
        assert m.cf_role == "mesh_topology" and int(m.topology_dimension) == 1
        assert m.node_coordinates == "mesh1d_node_x mesh1d_node_y"
        assert m.edge_node_connectivity == "mesh1d_edge_nodes"
        assert m.node_dimension == "mesh1d_nNodes" and m.edge_dimension == "mesh1d_nEdges"
        assert m.edge_coordinates == "mesh1d_edge_x mesh1d_edge_y"
        en = ds["mesh1d_edge_nodes"]
        assert en.cf_role == "edge_node_connectivity" and int(en.start_index) == 0
        assert en.dimensions == ("mesh1d_nEdges", "Two")
        assert en[:].tolist() == [[0, 1], [1, 2], [1, 3], [3, 4]]
        assert ds["mesh1d_node_x"].standard_name == "projection_x_coordinate"
        assert ds["mesh1d_node_y"].standard_name == "projection_y_coordinate"
        assert list(ds["mesh1d_node_id"][:]) == ["A", "B", "C", "D", "E"]
        assert list(ds["mesh1d_edge_id"][:]) == ["r1", "r2", "r3", "r4"]
        assert list(ds["mesh1d_node_kind"][:]) == ["junction", "junction", "outlet", "refuge", "junction"]
        assert ds["mesh1d_node_z"].units == "m"


def test_variables_units_and_locations(nc):
    expect = {"water_depth": ("m", "node", ("time", "mesh1d_nNodes")),
              "water_level": ("m", "node", ("time", "mesh1d_nNodes")),
              "arrival_time": ("s", "node", ("mesh1d_nNodes",)),
              "impassable_time": ("s", "node", ("mesh1d_nNodes",)),
              "max_water_depth": ("m", "node", ("mesh1d_nNodes",)),
              "discharge": ("m3 s-1", "edge", ("time", "mesh1d_nEdges")),
              "velocity": ("m s-1", "edge", ("time", "mesh1d_nEdges")),
              "max_discharge": ("m3 s-1", "edge", ("mesh1d_nEdges",)),
              "filled_time": ("s", "edge", ("mesh1d_nEdges",))}
    with netCDF4.Dataset(nc) as ds:
        for name, (units, loc, dims) in expect.items():
            v = ds[name]
            assert v.units == units and v.location == loc and v.mesh == "mesh1d" and v.dimensions == dims, name
            assert v.long_name
        for name in ("flooded_volume", "inflow_volume", "outflow_volume"):
            assert ds[name].units == "m3" and ds[name].dimensions == ("time",)
        # standard names: only where CF has a fitting one (checked against the CF table)
        assert ds["water_level"].standard_name == "water_surface_height_above_reference_datum"
        for name in ("water_depth", "discharge", "velocity"):
            assert "standard_name" not in ds[name].ncattrs(), name
        assert ds["impassable_time"].impassable_depth == 0.5
        assert ds["impassable_time"].impassable_depth_velocity == 0.6
        assert ds["arrival_time"].arrival_depth == 0.05


def test_global_attributes(nc):
    with netCDF4.Dataset(nc) as ds:
        assert ds.Conventions == "CF-1.8 UGRID-1.0"
        assert ds.mineflood_version == "0.1.0" and ds.scheme == "hll-slot"
        assert ds.mass_balance_relative_error == pytest.approx(2e-9, rel=1e-12)
        sc = json.loads(ds.scenario)          # strict JSON: inf becomes "inf"
        assert sc["inrush"] == {"node": "A", "rate": 1.5, "stop_time": "inf"}
        assert ds.inrush_nodes == "A"
        assert "title" in ds.ncattrs() and "NetCDFWriter" in ds.history
        assert json.loads(ds.summary_extra) == {"wall_time_s": 1.5}


def test_time_units_from_the_given_start_in_utc(nc):
    with netCDF4.Dataset(nc) as ds:
        # 06:00 at UTC+1 is 05:00 UTC: CF times are UTC by default
        assert ds["time"].units == "seconds since 2026-03-01 05:00:00"
        assert ds["time"][:].tolist() == TIMES
    ds = xr.open_dataset(nc)
    assert str(ds.time.values[1]) .startswith("2026-03-01T05:01:00")
    ds.close()


def test_default_time_origin_is_documented_default(tmp_path):
    """Without a start, CF still needs an origin; the file says its 1970 stands for the inrush
    start (a GIS tool shows 1970 dates, which are not when the water came). With a start
    (the ``nc`` fixture's, or the scenario's) there is nothing to explain."""
    p = tmp_path / "d.nc"
    write_tiny(p)
    with netCDF4.Dataset(p) as ds:
        assert ds["time"].units == "seconds since 1970-01-01 00:00:00"
        assert "no clock time was given" in ds["time"].comment and "not as dates" in ds["time"].comment
    write_tiny(tmp_path / "s.nc", scenario={"start_time": "2026-05-02T10:30:00"})
    write_tiny(tmp_path / "g.nc", start_time="2026-05-02T11:00:00")
    for name in ("s.nc", "g.nc"):
        with netCDF4.Dataset(tmp_path / name) as ds:
            assert "comment" not in ds["time"].ncattrs()


def test_values_round_trip_through_xarray(nc):
    mesh = tiny_mesh()
    ds = xr.open_dataset(nc)
    for k, t in enumerate(TIMES):
        s = tiny_snapshot(mesh, t)
        # float32 storage: 7 significant digits; depths here are <= 0.4 m -> 1e-7 m absolute
        np.testing.assert_allclose(ds.water_depth.values[k], s.node_depth, atol=1e-7)
        np.testing.assert_allclose(ds.water_level.values[k], s.node_level, atol=1e-6)
        np.testing.assert_allclose(ds.discharge.values[k], s.edge_discharge, rtol=1e-6)
        assert ds.flooded_volume.values[k] == s.flooded_volume          # float64: exact
    ds.close()


def test_never_reached_times_are_fill_values(nc):
    with netCDF4.Dataset(nc) as ds:
        v = ds["arrival_time"]
        assert v._FillValue == FILL_DOUBLE
        data = v[:]
        assert np.ma.is_masked(data) and data.mask.tolist() == [False, False, True, False, True]
        v.set_auto_mask(False)
        assert v[:][2] == FILL_DOUBLE                      # stored as the fill value, not NaN
        assert np.ma.getmaskarray(ds["filled_time"][:]).all()
    ds = xr.open_dataset(nc)
    assert np.isnan(ds.arrival_time.values[[2, 4]]).all() and ds.arrival_time.values[1] == 50.0
    assert np.isnan(ds.impassable_time.values[2:]).all()
    ds.close()


def test_opens_in_xugrid_as_ugrid1d(nc):
    import xugrid

    uds = xugrid.open_dataset(nc)
    grid = uds.ugrid.grid
    assert isinstance(grid, xugrid.Ugrid1d)
    assert grid.n_node == 5 and grid.n_edge == 4
    np.testing.assert_array_equal(grid.edge_node_connectivity, [[0, 1], [1, 2], [1, 3], [3, 4]])
    depth = uds["water_depth"]
    assert isinstance(depth, xugrid.UgridDataArray)
    assert depth.shape == (4, 5) and grid.node_dimension in depth.dims
    assert isinstance(uds["discharge"], xugrid.UgridDataArray) and grid.edge_dimension in uds["discharge"].dims


def test_passes_ugrid_checks(nc):
    from ugrid_checks.check import check_dataset

    checker = check_dataset(str(nc), print_summary=False)
    records = checker.logger.report_statement_logrecords()
    assert checker.logger.N_FAILURES == 0, [r.msg for r in records]
    # The one advisory left: DESIGN.md §4 asks for `node_dimension`, which UGRID 1.0 does
    # not define (A106). Anything else is a regression.
    assert all("A106" in r.msg and "node_dimension" in r.msg for r in records), [r.msg for r in records]
    assert checker.logger.N_WARNINGS <= 1


def test_crs_variable_with_code_and_utm_parameters(nc):
    with netCDF4.Dataset(nc) as ds:
        crs = ds["crs"]
        assert crs.epsg_code == "EPSG:32633"
        assert crs.grid_mapping_name == "transverse_mercator"
        assert crs.longitude_of_central_meridian == 15.0     # zone 33: -183 + 6 * 33
        assert ds["water_depth"].grid_mapping == "crs"
        try:
            import pyproj  # noqa: F401
        except ImportError:
            assert "crs_wkt" not in crs.ncattrs()             # no WKT invented without pyproj


@pytest.mark.parametrize("code, meridian, north0, inv_f", [
    ("EPSG:25832", 9.0, 0.0, 298.257222101),          # ETRS89 / UTM 32N, the mine-format example
    ("EPSG:26917", -81.0, 0.0, 298.257222101),        # NAD83 / UTM 17N
    ("EPSG:28355", 147.0, 1e7, 298.257222101),        # GDA94 / MGA zone 55 (south)
])
def test_utm_codes_of_other_datums_have_their_grid_mapping(tmp_path, code, meridian, north0, inv_f):
    """CF requires grid_mapping_name; EPSG:25832 wrote only the code (no pyproj here)."""
    p = tmp_path / "u.nc"
    write_tiny(p, crs=code)
    with netCDF4.Dataset(p) as ds:
        crs = ds["crs"]
        assert crs.grid_mapping_name == "transverse_mercator" and ds["water_depth"].grid_mapping == "crs"
        assert crs.longitude_of_central_meridian == meridian and crs.false_northing == north0
        try:
            import pyproj  # noqa: F401
        except ImportError:
            assert crs.inverse_flattening == inv_f


def test_a_crs_known_only_by_its_code_is_kept_but_not_a_grid_mapping(tmp_path):
    try:
        import pyproj  # noqa: F401
        pytest.skip("pyproj describes any code")
    except ImportError:
        pass
    p = tmp_path / "k.nc"
    write_tiny(p, crs="EPSG:31467")       # DHDN / Gauss-Kruger zone 3: no parameters without pyproj
    with netCDF4.Dataset(p) as ds:
        assert ds["crs"].epsg_code == "EPSG:31467"
        assert "grid_mapping" not in ds["water_depth"].ncattrs()


def test_no_crs_variable_without_crs(tmp_path):
    p = tmp_path / "n.nc"
    write_tiny(p)
    with netCDF4.Dataset(p) as ds:
        assert "crs" not in ds.variables and "grid_mapping" not in ds["water_depth"].ncattrs()


# ---- incremental and bounded -------------------------------------------------------------
def test_time_dimension_grows_per_write_and_target_appears_at_close(tmp_path):
    p = tmp_path / "grow.nc"
    mesh = tiny_mesh()
    w = NetCDFWriter(p, scheme="s", version="v")
    w.open(mesh)
    for k, t in enumerate(TIMES):
        w.write(tiny_snapshot(mesh, t))
        assert len(w._ds.dimensions["time"]) == k + 1 == w.n_written
        assert w._ds["water_depth"].shape == (k + 1, 5)
        assert not p.exists() and w.tmp_path.exists() and w.tmp_path.parent == p.parent
    w.close(tiny_summary(mesh))
    assert p.exists() and not leftovers(tmp_path)


def test_chunks_sized_for_appending_and_cache_bounded():
    # 100,000 roadways, float32: chunks cut the row in two and hold 16 report times (4 MiB);
    # the cache per variable holds one row of chunks (+25 %), independent of the run length.
    chunks = _series_chunks(100_000, 4)
    assert chunks == (16, 65536)
    size, _ = _cache_for(chunks, 100_000, 4)
    assert size <= 11 * 2 ** 20
    assert _series_chunks(5, 4)[0] == 512        # small meshes: long time chunks, quick series reads


def test_memory_does_not_grow_with_the_number_of_report_times(tmp_path):
    # 5,000 nodes and edges: a slice is ~0.2 MB as float64 across the five series, so
    # holding 100 slices would take ~20 MB. Python-side allocations (numpy included) stay
    # flat, and the C-side chunk caches are capped per variable (checked on the open file).
    from floodnet.report import NetworkMesh, Snapshot, Summary

    n = 5_000
    mesh = NetworkMesh([f"n{i}" for i in range(n)], np.arange(n, dtype=float), np.zeros(n), np.zeros(n),
                       ["junction"] * n, [f"e{i}" for i in range(n - 1)],
                       np.c_[np.arange(n - 1), np.arange(1, n)], np.ones(n - 1), np.ones(n - 1), np.ones(n - 1))
    rng = np.random.default_rng(0)
    base = rng.random(n)
    w = NetCDFWriter(tmp_path / "big.nc", scheme="s", version="v")
    w.open(mesh)

    def snap(k):
        d = base * (k % 7)
        e = d[:-1]
        return Snapshot(60.0 * k, d, d, e, e, e, e, 1.0, 1.0, 0.0)

    for k in range(20):
        w.write(snap(k))
    tracemalloc.start()
    t0, _ = tracemalloc.get_traced_memory()
    for k in range(20, 120):
        w.write(snap(k))
    t1, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert t1 - t0 < 2 * 2 ** 20, "memory held grows with the number of slices"
    assert peak - t0 < 4 * 2 ** 20           # one slice's temporaries, not 100 slices
    for name in ("water_depth", "discharge"):
        size, _, _ = w._ds[name].get_var_chunk_cache()
        assert size <= 6 * 2 ** 20           # one row of chunks: one 4 MiB chunk (209 x 5000 x 4 B) + 25 %
    w.close(Summary(np.full(n, np.nan), np.full(n, np.nan), np.zeros(n), np.full(n - 1, np.nan), np.zeros(n - 1)))
    with netCDF4.Dataset(tmp_path / "big.nc") as ds:
        assert len(ds.dimensions["time"]) == 120


# ---- atomicity ---------------------------------------------------------------------------
def test_exception_in_context_leaves_no_file_and_no_temp(tmp_path):
    p = tmp_path / "fail.nc"
    mesh = tiny_mesh()
    with pytest.raises(RuntimeError, match="solver blew up"):
        with NetCDFWriter(p, scheme="s", version="v") as w:
            w.open(mesh)
            w.write(tiny_snapshot(mesh, 0.0))
            raise RuntimeError("solver blew up")
    assert not p.exists() and not leftovers(tmp_path) and os.listdir(tmp_path) == []


def test_ctrl_c_leaves_no_file(tmp_path):
    p = tmp_path / "int.nc"
    mesh = tiny_mesh()
    with pytest.raises(KeyboardInterrupt):
        with NetCDFWriter(p, scheme="s", version="v") as w:
            w.open(mesh)
            w.write(tiny_snapshot(mesh, 0.0))
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_bad_snapshot_aborts_inside_the_context(tmp_path):
    p = tmp_path / "bad.nc"
    mesh = tiny_mesh()
    with pytest.raises(ValueError, match="node_depth"):
        with NetCDFWriter(p, scheme="s", version="v") as w:
            w.open(mesh)
            s = tiny_snapshot(mesh, 0.0)
            s.node_depth = s.node_depth[:3]
            w.write(s)
    assert os.listdir(tmp_path) == []


def test_report_times_must_increase(tmp_path):
    mesh = tiny_mesh()
    w = NetCDFWriter(tmp_path / "t.nc", scheme="s", version="v")
    w.open(mesh)
    w.write(tiny_snapshot(mesh, 10.0))
    with pytest.raises(ValueError, match="increase strictly"):
        w.write(tiny_snapshot(mesh, 10.0))
    w.abort()
    assert os.listdir(tmp_path) == []


def test_leaving_the_block_without_close_writes_nothing(tmp_path):
    mesh = tiny_mesh()
    with pytest.raises(RuntimeError, match="without close"):
        with NetCDFWriter(tmp_path / "x.nc", scheme="s", version="v") as w:
            w.open(mesh)
            w.write(tiny_snapshot(mesh, 0.0))
    assert os.listdir(tmp_path) == []


def test_existing_target_is_replaced_only_at_close(tmp_path):
    p = tmp_path / "out.nc"
    p.write_bytes(b"old forecast")
    mesh = tiny_mesh()
    w = NetCDFWriter(p, scheme="s", version="v")
    w.open(mesh)
    w.write(tiny_snapshot(mesh, 0.0))
    assert p.read_bytes() == b"old forecast"
    w.close(tiny_summary(mesh))
    with netCDF4.Dataset(p) as ds:
        assert len(ds.dimensions["time"]) == 1
    # an aborted rewrite keeps the old file
    w2 = NetCDFWriter(p, scheme="s", version="v")
    w2.open(mesh)
    w2.abort()
    with netCDF4.Dataset(p) as ds:
        assert len(ds.dimensions["time"]) == 1
    assert not leftovers(tmp_path)


def test_dropped_writer_removes_its_temporary(tmp_path):
    import gc

    mesh = tiny_mesh()
    w = NetCDFWriter(tmp_path / "gc.nc", scheme="s", version="v")
    w.open(mesh)
    tmp = w.tmp_path
    assert tmp.exists()
    del w
    gc.collect()
    assert not tmp.exists()


# ---- path checks -------------------------------------------------------------------------
def test_missing_directory_is_a_clear_error_before_any_work(tmp_path):
    target = tmp_path / "no" / "such" / "out.nc"
    with pytest.raises(OutputPathError, match="does not exist") as e:
        NetCDFWriter(target, scheme="s", version="v")
    assert isinstance(e.value, OSError) and isinstance(e.value, ValueError)
    assert str(tmp_path / "no" / "such") in str(e.value)


def test_directory_as_target_is_refused(tmp_path):
    with pytest.raises(OutputPathError, match="is a directory"):
        NetCDFWriter(tmp_path, scheme="s", version="v")


def test_parent_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(OutputPathError, match="not a directory"):
        NetCDFWriter(f / "out.nc", scheme="s", version="v")


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_directory_is_refused(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="not writable"):
            NetCDFWriter(d / "out.nc", scheme="s", version="v")
    finally:
        d.chmod(0o700)


def test_bad_start_time_is_refused(tmp_path):
    with pytest.raises(ValueError, match="ISO 8601"):
        NetCDFWriter(tmp_path / "o.nc", scheme="s", version="v", start_time="yesterday")


def test_threshold_mismatch_warns_and_records_the_runs_value(tmp_path):
    p = tmp_path / "w.nc"
    with pytest.warns(UserWarning, match="impassable_depth"):
        write_tiny(p, impassable_depth=0.3)
    with netCDF4.Dataset(p) as ds:
        assert ds["impassable_time"].impassable_depth == 0.5


def test_start_time_and_inrush_nodes_from_a_floodnet_scenario(tmp_path):
    # floodnet's FloodModel.scenario_dict() carries "start_time" and "inrushes": [{"node": ...}]
    p = tmp_path / "s.nc"
    write_tiny(p, scenario={"start_time": "2026-05-02T10:30:00", "inrushes": [{"node": "B", "kind": "constant"}]})
    with netCDF4.Dataset(p) as ds:
        assert ds["time"].units == "seconds since 2026-05-02 10:30:00"
        assert ds.inrush_nodes == "B"
    q = tmp_path / "given.nc"       # an explicit start wins over the scenario's
    write_tiny(q, scenario={"start_time": "2026-05-02T10:30:00"}, start_time="2026-05-02T11:00:00")
    with netCDF4.Dataset(q) as ds:
        assert ds["time"].units == "seconds since 2026-05-02 11:00:00"
