"""The forecast as one NetCDF-4 file: CF-1.8 + UGRID-1.0, a 1D network mesh (DESIGN.md §4).

Layout (``ncdump -h`` of a written file shows the same, with every attribute)::

    dimensions: time (unlimited), mesh1d_nNodes, mesh1d_nEdges, Two
    mesh1d                      topology (cf_role mesh_topology, topology_dimension 1)
    mesh1d_node_x/_y/_z         node coordinates (projected m) and floor elevation (m)
    mesh1d_node_id/_kind        node names (as in the mine file) and kinds (junction, storage,
                                outlet, shaft_top, refuge): string variables
    mesh1d_edge_nodes           (nEdges, Two) 0-based from/to node
    mesh1d_edge_id              roadway names
    mesh1d_edge_x/_y            roadway midpoints (edge_coordinates)
    mesh1d_edge_length/_height/_full_area   roadway geometry (m, m, m2)
    time                        s since the inrush start ("seconds since <start>")
    water_depth, water_level    (time, node) m
    discharge, velocity         (time, edge) m3 s-1, m s-1 (positive from -> to)
    edge_water_depth            (time, edge) m, deepest water in the roadway (cells and ends)
    arrival_time, impassable_time, max_water_depth          (node)
    max_discharge, filled_time                               (edge)
    flooded_volume, inflow_volume, outflow_volume           (time) m3
    crs                         grid mapping, only when the mesh has a CRS

Never-reached times (NaN in the Summary) are stored as ``_FillValue`` (the netCDF default
double fill, 9.969209968386869e36), so xarray and netCDF4 read them back as NaN / masked.

The file is written incrementally -- one time slice per :meth:`NetCDFWriter.write`, along
the unlimited ``time`` dimension, in chunks sized so that appending touches one row of
chunks held in a bounded chunk cache -- so memory does not grow with the number of
report times. It is written atomically: into a hidden temporary in the target's
directory, renamed over the target by :meth:`close`; :meth:`abort` (called by the context
manager on any exception, Ctrl-C included) deletes the temporary.
"""
from __future__ import annotations

import math
import os
import warnings
import weakref
from pathlib import Path

import numpy as np

from ._common import (OutputPathError, check_mesh, check_output_path, check_snapshot, check_summary, cf_time_units,
                      has_clock,
                      fsync_dir, fsync_file, inrush_nodes_of, scenario_json, temp_sibling, utc_now_iso)

MESH = "mesh1d"
NODE_DIM = "mesh1d_nNodes"
EDGE_DIM = "mesh1d_nEdges"
TIME_DIM = "time"
TWO = "Two"
FILL_DOUBLE = 9.969209968386869e36   # NC_FILL_DOUBLE: the value netCDF tools expect as "no data"

# CF standard names, checked against the CF standard-name table:
# - water_surface_height_above_reference_datum: "the height of the upper surface of a body
#   of liquid water ... above an arbitrary reference datum" -- the mine datum is such a
#   datum. Where a node is surcharged the level is piezometric (said in `comment`).
# - water_volume_transport_in_river_channel is defined for "the river channel and flood
#   plain"; a mine roadway is neither, so discharge carries no standard name.
# - no CF name fits a depth of water above a roadway floor (sea_floor_depth_below_sea_surface
#   is the ocean's depth), a roadway velocity or a mine's stored volume: none rather than wrong.
_SERIES_NODE = {
    "water_depth": dict(units="m", long_name="water depth above the node floor",
                        source="node_depth"),
    "water_level": dict(units="m", long_name="water level (piezometric) above the mine datum",
                        standard_name="water_surface_height_above_reference_datum",
                        comment="piezometric level where the node is surcharged (full to the roof)",
                        source="node_level"),
}
_SERIES_EDGE = {
    "discharge": dict(units="m3 s-1", long_name="discharge at roadway mid-length, positive from -> to",
                      source="edge_discharge"),
    "velocity": dict(units="m s-1", long_name="mean velocity at roadway mid-length, positive from -> to",
                     source="edge_velocity"),
    "edge_water_depth": dict(units="m", long_name="deepest water in the roadway, over its cells and at its end faces",
                             source="edge_depth"),
}
_VOLUMES = {
    "flooded_volume": dict(units="m3", long_name="volume of water in the mine", source="flooded_volume"),
    "inflow_volume": dict(units="m3", long_name="cumulative inflow volume since the inrush start",
                          source="inflow_volume"),
    "outflow_volume": dict(units="m3", long_name="cumulative outflow volume (outlets, pumps) since the inrush start",
                           source="outflow_volume"),
}


def _series_chunks(n: int, itemsize: int, target_bytes: int = 1 << 22) -> tuple[int, int]:
    """Chunk shape (time, space) for a (time, n) variable appended one time row at a time.

    Space is cut in pieces of at most 65536 values; time so that a chunk holds about
    ``target_bytes`` (4 MiB), between 1 and 512 rows. Appending a row touches
    ceil(n / space) chunks; reading one node's series touches n_times / time chunks.
    """
    n = max(int(n), 1)
    space = min(n, 65536)
    rows = target_bytes // (space * itemsize)
    return int(max(1, min(512, rows))), int(space)


def _cache_for(chunks: tuple[int, int], n: int, itemsize: int) -> tuple[int, int]:
    """Chunk-cache (bytes, slots) for one variable: one row of chunks, plus a margin.

    Bounding the cache is what keeps memory flat: the library default (64 MiB a variable
    in netCDF-C 4.10) would otherwise fill with finished chunks.
    """
    n_space = -(-max(n, 1) // chunks[1])
    chunk_bytes = chunks[0] * chunks[1] * itemsize
    size = int(n_space * chunk_bytes * 1.25) + (1 << 16)
    slots = max(101, 10 * n_space + 1)
    return size, slots


#: UTM families by EPSG code range: (first, last, datum name, zone of the first code,
#: south, inverse flattening: WGS 84's, or GRS 80's for the datums fixed to a plate)
_UTM_FAMILIES = (
    (32601, 32660, "WGS 84", 1, False, 298.257223563),
    (32701, 32760, "WGS 84", 1, True, 298.257223563),
    (25828, 25838, "ETRS89", 28, False, 298.257222101),      # Europe
    (26901, 26923, "NAD83", 1, False, 298.257222101),        # North America
    (28348, 28358, "GDA94 / MGA", 48, True, 298.257222101),  # Australia
    (7846, 7859, "GDA2020 / MGA", 46, True, 298.257222101),
)


def _utm_grid_mapping(code: str) -> dict | None:
    """CF grid-mapping attributes for a UTM code of WGS 84 (EPSG:326zz north, 327zz south),
    ETRS89 (258zz), NAD83 (269zz), GDA94 / GDA2020 MGA (283zz, 78zz).

    Written without pyproj: UTM is fully described by its zone, hemisphere and ellipsoid
    (these datums differ by under a metre or so, which a mine grid does not resolve).
    """
    try:
        auth, num = code.split(":")
        num = int(num)
    except ValueError:
        return None
    if auth.upper() != "EPSG":
        return None
    for first, last, datum, zone0, south, inv_f in _UTM_FAMILIES:
        if first <= num <= last:
            zone = zone0 + num - first
            break
    else:
        return None
    name = f"{datum} zone {zone}" if "MGA" in datum else f"{datum} / UTM zone {zone}{'S' if south else 'N'}"
    return {
        "grid_mapping_name": "transverse_mercator",
        "longitude_of_central_meridian": float(-183 + 6 * zone),
        "latitude_of_projection_origin": 0.0,
        "scale_factor_at_central_meridian": 0.9996,
        "false_easting": 500000.0,
        "false_northing": 10000000.0 if south else 0.0,
        "semi_major_axis": 6378137.0,
        "inverse_flattening": inv_f,
        "longitude_of_prime_meridian": 0.0,
        "projected_crs_name": name,
    }


def crs_attributes(code: str) -> dict:
    """Attributes of the ``crs`` grid-mapping variable for a CRS code such as "EPSG:32633".

    With pyproj importable: its CF attributes, ``crs_wkt`` and ``spatial_ref`` (GDAL's
    name). Without: the code in ``epsg_code``, plus full CF transverse-Mercator parameters
    for UTM codes; no WKT is invented.
    """
    attrs: dict = {"epsg_code": code, "long_name": "coordinate reference system of the mine grid"}
    try:
        import pyproj  # optional
    except ImportError:
        pyproj = None
    if pyproj is not None:
        try:
            crs = pyproj.CRS.from_user_input(code)
            cf = crs.to_cf()
            attrs.update({k: v for k, v in cf.items() if v is not None})
            wkt = crs.to_wkt()
            attrs["crs_wkt"] = wkt
            attrs["spatial_ref"] = wkt
            return attrs
        except Exception:  # pyproj cannot read it: fall back to what we know without it
            pass
    utm = _utm_grid_mapping(code)
    if utm:
        attrs.update(utm)
    return attrs


NODE_LOCATION = dict(mesh=MESH, location="node", coordinates="mesh1d_node_x mesh1d_node_y")
EDGE_LOCATION = dict(mesh=MESH, location="edge", coordinates="mesh1d_edge_x mesh1d_edge_y")


def define_variable(ds, name, dtype, dim, data=None, *, grid_mapping: str | None = None, **attrs):
    """Create variable ``name`` over ``dim`` (a name or a tuple), set its attributes and write
    ``data`` (None: written later). A variable on the mesh (a ``location`` attribute) gets the
    ``grid_mapping`` when the mesh has one; ``_FillValue`` goes to the variable's creation."""
    fill = attrs.pop("_FillValue", None)
    var = ds.createVariable(name, dtype, (dim,) if isinstance(dim, str) else dim, fill_value=fill)
    if grid_mapping and attrs.get("location"):
        attrs["grid_mapping"] = grid_mapping
    var.setncatts(attrs)
    if data is not None:
        var[:] = data
    return var


def write_mesh(ds, mesh) -> str | None:
    """The UGRID-1D mesh of the mine (DESIGN.md §4) into the open Dataset ``ds``: the node,
    edge and Two dimensions, the ``mesh1d`` topology, node and edge coordinates, floor
    elevations, ids, kinds and roadway geometry, and the ``crs`` grid mapping when the mesh
    has a CRS. Every mineflood file on the mine's mesh (forecast, ensemble) is written by
    this one function. Returns the grid-mapping variable's name, or None."""
    n, e = len(mesh.node_id), len(mesh.edge_id)
    ds.createDimension(NODE_DIM, n)
    ds.createDimension(EDGE_DIM, e)
    ds.createDimension(TWO, 2)
    crs_name = None
    if mesh.crs:
        v = ds.createVariable("crs", "i4")
        attrs = crs_attributes(str(mesh.crs))
        v.setncatts(attrs)
        # CF: a grid mapping needs its grid_mapping_name; a code known only by number (no
        # pyproj, not a UTM family above) is kept in the crs variable, but not pointed to
        crs_name = "crs" if "grid_mapping_name" in attrs else None

    topo = ds.createVariable(MESH, "i4")
    topo.setncatts({
        "cf_role": "mesh_topology",
        "long_name": "Topology data of the 1D mine network (nodes and roadways)",
        "topology_dimension": np.int32(1),
        "node_coordinates": "mesh1d_node_x mesh1d_node_y",
        "edge_coordinates": "mesh1d_edge_x mesh1d_edge_y",
        "edge_node_connectivity": "mesh1d_edge_nodes",
        "node_dimension": NODE_DIM,
        "edge_dimension": EDGE_DIM,
    })

    def static(name, dtype, dim, data, **attrs):
        return define_variable(ds, name, dtype, dim, data, grid_mapping=crs_name, **attrs)

    x = np.asarray(mesh.node_x, float)
    y = np.asarray(mesh.node_y, float)
    en = np.asarray(mesh.edge_nodes, dtype=np.int32).reshape(e, 2)
    static("mesh1d_node_x", "f8", NODE_DIM, x, units="m", standard_name="projection_x_coordinate",
           long_name="x of the node (easting)")
    static("mesh1d_node_y", "f8", NODE_DIM, y, units="m", standard_name="projection_y_coordinate",
           long_name="y of the node (northing)")
    ex = 0.5 * (x[en[:, 0]] + x[en[:, 1]]) if e else np.zeros(0)
    ey = 0.5 * (y[en[:, 0]] + y[en[:, 1]]) if e else np.zeros(0)
    static("mesh1d_edge_x", "f8", EDGE_DIM, ex, units="m", standard_name="projection_x_coordinate",
           long_name="x of the roadway midpoint (mean of its end nodes)")
    static("mesh1d_edge_y", "f8", EDGE_DIM, ey, units="m", standard_name="projection_y_coordinate",
           long_name="y of the roadway midpoint (mean of its end nodes)")
    node_loc, edge_loc = NODE_LOCATION, EDGE_LOCATION
    # Floor elevation: an elevation above the mine's datum, which need not be the
    # geoid, so no CF "altitude"/"height_above_*" name is claimed.
    static("mesh1d_node_z", "f8", NODE_DIM, np.asarray(mesh.node_z, float), units="m",
           long_name="floor (invert) elevation of the node above the mine datum", **node_loc)
    static("mesh1d_node_id", str, NODE_DIM, np.array(list(mesh.node_id), dtype=object),
           long_name="node name as in the mine file", **node_loc)
    static("mesh1d_node_kind", str, NODE_DIM, np.array(list(mesh.node_kind), dtype=object),
           long_name="node kind", allowed_values="junction storage outlet shaft_top refuge",
           safe_kinds="outlet shaft_top refuge", **node_loc)
    conn = ds.createVariable("mesh1d_edge_nodes", "i4", (EDGE_DIM, TWO))
    conn.setncatts({"cf_role": "edge_node_connectivity", "start_index": np.int32(0),
                    "long_name": "start and end node of each roadway (from, to), 0-based"})
    if e:
        conn[:] = en
    static("mesh1d_edge_id", str, EDGE_DIM, np.array(list(mesh.edge_id), dtype=object),
           long_name="roadway name as in the mine file", **edge_loc)
    static("mesh1d_edge_length", "f8", EDGE_DIM, np.asarray(mesh.edge_length, float), units="m",
           long_name="roadway length along its axis", **edge_loc)
    static("mesh1d_edge_height", "f8", EDGE_DIM, np.asarray(mesh.edge_height, float), units="m",
           long_name="clear height of the roadway (floor to roof)", **edge_loc)
    static("mesh1d_edge_full_area", "f8", EDGE_DIM, np.asarray(mesh.edge_full_area, float), units="m2",
           long_name="cross-section area of the full roadway", **edge_loc)
    return crs_name


def define_time(ds, units: str, start_given: bool = True):
    """The ``time`` coordinate (s since the inrush start, CF ``units``) over the existing
    ``time`` dimension.  Without a clock time for the inrush start (``start_given``
    False) CF still needs an origin, and the file says that its 1970 stands for one, so
    that no tool's 1970 dates are read as when the water came."""
    t = ds.createVariable("time", "f8", (TIME_DIM,), chunksizes=(4096,))
    t.setncatts({"units": units, "calendar": "standard", "standard_name": "time",
                 "long_name": "time since the inrush start", "axis": "T"})
    if not start_given:
        t.comment = ("no clock time was given for the inrush start (mineflood forecast --start): the origin of "
                     "these units stands for it, so read the times as seconds after the inrush started, not as "
                     "dates")
    return t


class NetCDFWriter:
    """Writes a forecast to ``path`` as CF-1.8 / UGRID-1.0 NetCDF-4; see the module docstring.

    Parameters
    ----------
    path : target file; its directory must exist and be writable (checked here, so the
        CLI can fail early with exit status 2 on an :class:`OutputPathError`).
    title : the file's ``title`` attribute (default: "mineflood forecast: <mine name>").
    scheme : name of the numerical scheme (``scheme`` attribute).
    scenario : the scenario as a mapping; stored as JSON text (``scenario`` attribute).
        Inrush node ids found in it (``inrush``/``inrushes`` with ``node``) also go to the
        ``inrush_nodes`` attribute for plots, unless ``inrush_nodes`` is given.
    version : the mineflood version (``mineflood_version`` attribute).
    start_time : ISO 8601 time of the inrush start, the origin of ``time``; default the
        scenario's ``start_time``, else "1970-01-01T00:00:00" (times then read as plain
        seconds after the inrush). A time with a UTC offset is stored in UTC.
    arrival_depth, impassable_depth, impassable_depth_velocity : thresholds (m, m, m2 s-1)
        for the metric attributes. The Summary carries the values the run used and wins;
        a different value given here only raises a warning at ``close``.
    dtype : storage type of the (time, node|edge) series, "f4" (default: float32 keeps mm
        at water levels of thousands of metres and halves the file) or "f8".
    compression : zlib level for the series (0 to switch off); dry mines compress to little.
    """

    def __init__(self, path, *, title: str | None = None, scheme: str = "", scenario: dict | None = None,
                 version: str = "", start_time: str | None = None, arrival_depth: float | None = None,
                 impassable_depth: float | None = None, impassable_depth_velocity: float | None = None,
                 inrush_nodes: list[str] | None = None, dtype: str = "f4", compression: int = 1,
                 history: str | None = None):
        self.path = check_output_path(path, kind="file")
        if dtype not in ("f4", "f8"):
            raise ValueError(f"dtype must be 'f4' or 'f8', got {dtype!r}")
        self.title = title
        self.scheme = str(scheme)
        self.scenario = dict(scenario or {})
        self.version = str(version)
        # The start: given here, else the scenario's "start_time" (floodnet's scenario_dict has one).
        self._start_given = start_time is not None
        self.time_units, self.start_iso = cf_time_units(start_time if self._start_given
                                                        else self.scenario.get("start_time"))
        self.thresholds = {"arrival_depth": arrival_depth, "impassable_depth": impassable_depth,
                           "impassable_depth_velocity": impassable_depth_velocity}
        self.inrush_nodes = list(inrush_nodes) if inrush_nodes is not None else inrush_nodes_of(self.scenario)
        self.dtype = dtype
        self.compression = int(compression)
        self.history = history
        self.tmp_path: Path | None = None
        self._ds = None
        self._mesh = None
        self._n_nodes = self._n_edges = 0
        self._last_time: float | None = None
        self._k = 0
        self._state = "new"      # new -> open -> closed | aborted
        self._finalizer = None

    # -- context manager -------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.abort()
            return False
        if self._state == "open" or self._state == "new":
            self.abort()
            raise RuntimeError(f"{self.path}: the writer left its with-block without close(summary); "
                               "nothing was written")
        return False

    @property
    def n_written(self) -> int:
        """Number of time slices written so far."""
        return self._k

    # -- protocol ---------------------------------------------------------------------
    def open(self, mesh, **metadata) -> None:
        """Create the temporary file and write the mesh; ``metadata`` overrides __init__ keywords
        (scheme, scenario, version, title, start_time, inrush_nodes)."""
        import netCDF4

        if self._state != "new":
            raise RuntimeError(f"{self.path}: open() called twice (writer is {self._state})")
        for key, value in metadata.items():
            if key == "start_time":
                self.time_units, self.start_iso = cf_time_units(value)
                self._start_given = True
            elif key == "scenario":
                self.scenario = dict(value or {})
                if "inrush_nodes" not in metadata:
                    self.inrush_nodes = inrush_nodes_of(self.scenario)
                if "start_time" not in metadata and not self._start_given:
                    self.time_units, self.start_iso = cf_time_units(self.scenario.get("start_time"))
            elif key in ("scheme", "version", "title", "inrush_nodes", "history"):
                setattr(self, key, value)
            else:
                raise TypeError(f"open() got an unexpected keyword {key!r}")
        check_mesh(mesh)
        self._mesh = mesh
        self._n_nodes, self._n_edges = len(mesh.node_id), len(mesh.edge_id)
        self.tmp_path = temp_sibling(self.path)
        try:
            ds = netCDF4.Dataset(self.tmp_path, "w", format="NETCDF4")
        except OSError as e:
            raise OutputPathError(f"{self.path}: cannot create a file in {self.path.parent}: {e}") from e
        self._ds = ds
        self._state = "open"
        # Remove the temporary if the writer is dropped or the interpreter exits unclosed.
        self._finalizer = weakref.finalize(self, _discard, ds, str(self.tmp_path))
        try:
            self._define(ds, mesh)
        except BaseException:
            self.abort()
            raise

    def write(self, snap) -> None:
        """Append one report time (a :class:`floodnet.report.Snapshot`)."""
        if self._state != "open":
            raise RuntimeError(f"{self.path}: write() on a writer that is {self._state}; call open(mesh) first")
        check_snapshot(snap, self._n_nodes, self._n_edges, self._last_time)
        ds, k = self._ds, self._k
        try:
            ds["time"][k] = float(snap.time)
            for name, spec in _SERIES_NODE.items():
                ds[name][k, :] = np.asarray(getattr(snap, spec["source"]), dtype=float)
            for name, spec in _SERIES_EDGE.items():
                ds[name][k, :] = np.asarray(getattr(snap, spec["source"]), dtype=float)
            for name, spec in _VOLUMES.items():
                ds[name][k] = float(getattr(snap, spec["source"]))
            if self._mesh.interfaces:
                ds["patch_interface_discharge"][k, :] = np.asarray(snap.interface_discharge, dtype=float)
                ds["patch_interface_online"][k, :] = np.asarray(snap.interface_online, dtype=np.int8)
        except BaseException:
            self.abort()
            raise
        self._k += 1
        self._last_time = float(snap.time)

    def close(self, summary) -> Path:
        """Write the Summary, finish the file and move it into place; returns the path."""
        if self._state != "open":
            raise RuntimeError(f"{self.path}: close() on a writer that is {self._state}")
        try:
            check_summary(summary, self._n_nodes, self._n_edges)
            self._write_summary(self._ds, summary)
            self._ds.close()
            fsync_file(self.tmp_path)
            os.replace(self.tmp_path, self.path)
            fsync_dir(self.path.parent)
        except BaseException:
            self.abort()
            raise
        self._state = "closed"
        if self._finalizer is not None:
            self._finalizer.detach()
        return self.path

    def abort(self) -> None:
        """Drop the partial output: close and delete the temporary. Safe to call at any time."""
        if self._state in ("closed", "aborted"):
            return
        self._state = "aborted"
        if self._finalizer is not None:
            self._finalizer.detach()
        _discard(self._ds, str(self.tmp_path) if self.tmp_path else None)
        self._ds = None

    # -- file layout --------------------------------------------------------------------
    def _define(self, ds, mesh) -> None:
        n, e = self._n_nodes, self._n_edges
        ds.createDimension(TIME_DIM, None)
        crs_name = write_mesh(ds, mesh)
        node_loc, edge_loc = NODE_LOCATION, EDGE_LOCATION

        def static(name, dtype, dim, data, **attrs):
            return define_variable(ds, name, dtype, dim, data, grid_mapping=crs_name, **attrs)

        define_time(ds, self.time_units, has_clock(self.start_iso))

        itemsize = np.dtype(self.dtype).itemsize
        comp = dict(zlib=True, complevel=self.compression, shuffle=True) if self.compression > 0 else {}
        for specs, dim, loc in ((_SERIES_NODE, NODE_DIM, node_loc), (_SERIES_EDGE, EDGE_DIM, edge_loc)):
            size = n if dim == NODE_DIM else e
            chunks = _series_chunks(size, itemsize)
            for name, spec in specs.items():
                # No _FillValue: every slice is written whole, and NaN stays NaN.
                var = ds.createVariable(name, self.dtype, (TIME_DIM, dim), chunksizes=chunks,
                                        fill_value=False, **comp)
                var.set_var_chunk_cache(*_cache_for(chunks, size, itemsize), 0.75)
                attrs = {k: v for k, v in spec.items() if k != "source"}
                attrs.update(loc)
                if crs_name:
                    attrs["grid_mapping"] = crs_name
                var.setncatts(attrs)
        for name, spec in _VOLUMES.items():
            var = ds.createVariable(name, "f8", (TIME_DIM,), chunksizes=(4096,))
            var.setncatts({k: v for k, v in spec.items() if k != "source"})

        if mesh.interfaces:
            self._define_patches(ds, mesh)

        # Metrics are defined now (so the layout is complete) and filled at close().
        metric = dict(units="s", _FillValue=FILL_DOUBLE)
        static("arrival_time", "f8", NODE_DIM, None,
               long_name="time of first water arrival since the inrush start (depth >= arrival_depth); "
                         "fill value where water never arrives", **metric, **node_loc)
        static("impassable_time", "f8", NODE_DIM, None,
               long_name="time the node first becomes impassable since the inrush start "
                         "(depth >= impassable_depth or depth*speed >= impassable_depth_velocity); "
                         "fill value where never", **metric, **node_loc)
        static("impassable_depth_time", "f8", NODE_DIM, None,
               long_name="time the water at the node first reaches impassable_depth since the inrush start; "
                         "fill value where never", **metric, **node_loc)
        static("impassable_depth_velocity_time", "f8", NODE_DIM, None,
               long_name="time depth*speed at the node first reaches impassable_depth_velocity since the "
                         "inrush start; fill value where never", **metric, **node_loc)
        static("max_water_depth", "f8", NODE_DIM, None, units="m",
               long_name="largest water depth over the forecast", **node_loc)
        static("max_discharge", "f8", EDGE_DIM, None, units="m3 s-1",
               long_name="largest absolute discharge over the forecast", **edge_loc)
        static("filled_time", "f8", EDGE_DIM, None,
               long_name="time the roadway first fills to the roof somewhere since the inrush start; "
                         "fill value where never", **metric, **edge_loc)

        ds.setncatts({
            "Conventions": "CF-1.8 UGRID-1.0",
            "title": self.title or f"mineflood forecast: {mesh.mine_name or 'mine'}",
            "institution": "mineflood",
            "source": f"mineflood {self.version}".strip() + (f", scheme {self.scheme}" if self.scheme else ""),
            "history": (self.history + "\n" if self.history else "")
            + f"{utc_now_iso()}: written by mineflood {self.version} (coupling.writers.NetCDFWriter)",
            "mineflood_version": self.version,
            "scheme": self.scheme,
            "scenario": scenario_json(self.scenario),
            "mine_name": mesh.mine_name or "",
            "inrush_start": self.start_iso,
            "inrush_nodes": " ".join(self.inrush_nodes),
        })

    def _define_patches(self, ds, mesh) -> None:
        """The coupled SPH patches' interfaces: where each hands water to the network, and
        the discharge across it over time (the patch's discharge split)."""
        ni = len(mesh.interfaces)
        ds.createDimension("patch_interface", ni)
        for name, col, long in (("patch_interface_node", 0, "node the SPH patch covers"),
                                ("patch_interface_roadway", 1, "roadway whose stub ends at the interface"),
                                ("patch_interface_role", 2, "inflow (water from the network into the patch) "
                                                            "or outflow (from the patch into the network)")):
            v = ds.createVariable(name, str, ("patch_interface",))
            v.long_name = long
            for k, it in enumerate(mesh.interfaces):
                v[k] = str(it[col])
        v = ds.createVariable("patch_interface_discharge", "f8", (TIME_DIM, "patch_interface"), fill_value=False)
        v.setncatts({"units": "m3 s-1", "long_name": "discharge from the SPH patch into the network across the "
                     "interface, mean over the report interval ending at this time (negative: into the patch)"})
        v = ds.createVariable("patch_interface_online", "i1", (TIME_DIM, "patch_interface"), fill_value=False)
        v.setncatts({"long_name": "what computes the interface's node: 0 the network, 1 the SPH patch online, "
                                  "2 the junction table measured by the patch (closure)",
                     "flag_values": np.array([0, 1, 2], dtype=np.int8), "flag_meanings": "network sph_online "
                                                                                        "junction_table"})

    def _write_summary(self, ds, summary) -> None:
        def masked(a):
            a = np.asarray(a, dtype=float)
            return np.ma.masked_invalid(a)

        ds["arrival_time"][:] = masked(summary.arrival_time)
        ds["impassable_time"][:] = masked(summary.impassable_time)
        for name in ("impassable_depth_time", "impassable_depth_velocity_time"):
            value = getattr(summary, name, None)
            # a Summary that does not tell the two hazards apart leaves them all fill
            ds[name][:] = masked(value) if value is not None else np.ma.masked_all(len(summary.impassable_time))
        ds["max_water_depth"][:] = np.asarray(summary.max_water_depth, float)
        ds["max_discharge"][:] = np.asarray(summary.max_discharge, float)
        ds["filled_time"][:] = masked(summary.filled_time)
        used = {"arrival_depth": float(summary.arrival_depth), "impassable_depth": float(summary.impassable_depth),
                "impassable_depth_velocity": float(summary.impassable_depth_velocity)}
        for key, given in self.thresholds.items():
            if given is not None and not math.isclose(float(given), used[key], rel_tol=1e-12, abs_tol=0.0):
                warnings.warn(f"{self.path}: {key} given to the writer ({given:g}) differs from the run's "
                              f"({used[key]:g}); the file records the run's value", stacklevel=3)
        ds["arrival_time"].setncatts({"arrival_depth": used["arrival_depth"], "arrival_depth_units": "m"})
        ds["impassable_time"].setncatts({
            "impassable_depth": used["impassable_depth"], "impassable_depth_units": "m",
            "impassable_depth_velocity": used["impassable_depth_velocity"],
            "impassable_depth_velocity_units": "m2 s-1"})
        ds.setncatts({
            "mass_balance_relative_error": float(summary.mass_balance_relative_error),
            "mass_balance_error": float(summary.mass_balance_error),
            "mass_balance_error_units": "m3",
            "arrival_depth": used["arrival_depth"],
            "impassable_depth": used["impassable_depth"],
            "impassable_depth_velocity": used["impassable_depth_velocity"],
            "n_report_times": np.int32(self._k),
        })
        if summary.extra:
            ds.setncattr("summary_extra", scenario_json(summary.extra))


def _discard(ds, tmp: str | None) -> None:
    """Close ``ds`` (ignoring errors) and delete the temporary file ``tmp``."""
    if ds is not None:
        try:
            if ds.isopen():
                ds.close()
        except Exception:
            pass
    if tmp:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        except OSError:
            pass
