"""An ensemble's probabilities as one NetCDF-4 file on the forecast's UGRID-1D mesh.

The mesh (dimensions, ``mesh1d`` topology, coordinates, ids, ``crs``) and the ``time``
coordinate are written by the forecast writer's own functions
(:func:`coupling.writers.netcdf.write_mesh`, :func:`~coupling.writers.netcdf.define_time`),
so an ensemble file and a forecast file of the same mine share one mesh layout. Variables
on the mesh are 1D or 2D only, so GIS tools (QGIS's mesh layer, xugrid) read them::

    flood_probability(time, mesh1d_nNodes)   fraction of scenarios with depth >= flood_depth
                                             at the node at or before each time
    arrival_probability(mesh1d_nNodes)       fraction of scenarios in which water arrives
    arrival_time_p10/_p50/_p90(mesh1d_nNodes) s; _FillValue where that quantile is "never"
    expected_flooded_volume(time)            m3, mean over the scenarios
    scenario_* (scenario[, pump])            each scenario's parameters and outcome

Written atomically: a hidden temporary beside the target, renamed over it when complete;
on any failure the temporary is deleted and no file appears.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._common import (cf_time_units, check_output_path, fsync_dir, fsync_file, scenario_json, temp_sibling,
                      utc_now_iso)
from .netcdf import (FILL_DOUBLE, NODE_DIM, NODE_LOCATION, TIME_DIM, define_time, define_variable,
                     write_mesh)

SCENARIO_DIM = "scenario"
PUMP_DIM = "pump"
QUANTILE_NAMES = {0.1: "arrival_time_p10", 0.5: "arrival_time_p50", 0.9: "arrival_time_p90"}


def _filled(a) -> np.ma.MaskedArray:
    """+inf and NaN (never) as the fill value."""
    a = np.asarray(a, dtype=float)
    return np.ma.masked_where(~np.isfinite(a), a)


#: CF time units of a file whose inrush start has no clock time
DEFAULT_TIME_UNITS = cf_time_units(None)[0]


def write_ensemble(path, mesh, result, samples, *, pump_ids=(), setup=None, spec=None, seed=None,
                   version: str = "", history: str | None = None, time_units: str = DEFAULT_TIME_UNITS,
                   title: str | None = None) -> Path:
    """Write ``result`` (a :class:`coupling.ensemble.EnsembleResult`) of ``samples`` on
    ``mesh`` (a :class:`floodnet.report.NetworkMesh`) to ``path``; returns the path."""
    import netCDF4

    target = check_output_path(path, kind="file")
    tmp = temp_sibling(target)
    ds = None
    try:
        ds = netCDF4.Dataset(tmp, "w", format="NETCDF4")
        _define_and_write(ds, mesh, result, samples, list(pump_ids), setup, spec, seed, version, history,
                          time_units, title)
        ds.close()
        ds = None
        fsync_file(tmp)
        os.replace(tmp, target)
        fsync_dir(target.parent)
    except BaseException:
        if ds is not None:
            try:
                ds.close()
            except Exception:  # noqa: BLE001 -- already failing; the temporary goes anyway
                pass
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return target


def _define_and_write(ds, mesh, result, samples, pump_ids, setup, spec, seed, version, history, time_units,
                      title) -> None:
    n_t = len(result.times)
    ds.createDimension(TIME_DIM, None)
    crs = write_mesh(ds, mesh)
    ds.createDimension(SCENARIO_DIM, len(samples))
    if pump_ids:
        ds.createDimension(PUMP_DIM, len(pump_ids))
    define_time(ds, time_units, time_units != DEFAULT_TIME_UNITS)[:] = np.asarray(result.times, float)

    def var(name, dtype, dims, data, **attrs):
        return define_variable(ds, name, dtype, dims, data, grid_mapping=crs, **attrs)

    flood_depth = float(setup.flood_depth) if setup is not None else np.nan
    arrival_depth = float(setup.arrival_depth) if setup is not None else np.nan
    v = var("flood_probability", "f8", (TIME_DIM, NODE_DIM), None, units="1", valid_range=np.array([0.0, 1.0]),
            long_name="probability that the node has been flooded (water depth >= flood_depth) at or before "
                      "the time, over the ensemble's scenarios",
            flood_depth=flood_depth, flood_depth_units="m", **NODE_LOCATION)
    v[:n_t, :] = np.asarray(result.flood_probability, float)
    var("arrival_probability", "f8", NODE_DIM, np.asarray(result.arrival_probability, float), units="1",
        valid_range=np.array([0.0, 1.0]),
        long_name="probability that water arrives at the node (depth >= arrival_depth) within the forecast",
        arrival_depth=arrival_depth, arrival_depth_units="m", **NODE_LOCATION)
    for q, values in result.quantile.items():
        var(QUANTILE_NAMES[q], "f8", NODE_DIM, _filled(values), units="s", _FillValue=FILL_DOUBLE,
            long_name=f"P{round(q * 100)} over the scenarios of the time of first water arrival since the inrush "
                      f"start (depth >= arrival_depth); a scenario in which water never arrives counts as later "
                      f"than any time; fill value where the quantile is never",
            arrival_depth=arrival_depth, arrival_depth_units="m", **NODE_LOCATION)
    v = var("expected_flooded_volume", "f8", TIME_DIM, None, units="m3",
            long_name="volume of water in the mine, mean over the scenarios")
    v[:n_t] = np.asarray(result.expected_flooded_volume, float)

    var("scenario_inrush_node", str, SCENARIO_DIM, np.array([s.inrush_node for s in samples], dtype=object),
        long_name="node where the water breaks in")
    var("scenario_rate", "f8", SCENARIO_DIM, np.array([s.rate for s in samples]), units="m3 s-1",
        long_name="inflow rate at the inrush start")
    var("scenario_decay_time", "f8", SCENARIO_DIM, _filled([s.tau for s in samples]), units="s",
        _FillValue=FILL_DOUBLE, long_name="time constant tau of the inflow rate * exp(-t/tau); fill value: constant")
    var("scenario_stop_time", "f8", SCENARIO_DIM, _filled([s.stop_time for s in samples]), units="s",
        _FillValue=FILL_DOUBLE, long_name="time after which no water flows in; fill value: never")
    if pump_ids:
        var("pump_id", str, PUMP_DIM, np.array(list(pump_ids), dtype=object), long_name="pump name as in the mine file")
        var("scenario_pump_failure_time", "f8", (SCENARIO_DIM, PUMP_DIM),
            _filled([list(s.pump_failure) for s in samples]), units="s", _FillValue=FILL_DOUBLE,
            long_name="time the pump fails and stays off; fill value: it keeps running")
    var("scenario_flooded_volume", "f8", SCENARIO_DIM, np.asarray(result.scenario_flooded_volume, float), units="m3",
        long_name="volume of water in the mine at the end of the forecast")
    var("scenario_nodes_flooded", "i4", SCENARIO_DIM, np.asarray(result.scenario_nodes_flooded, np.int32),
        long_name="number of nodes flooded (depth >= flood_depth) by the end of the forecast")
    var("scenario_inflow_volume", "f8", SCENARIO_DIM, np.asarray(result.scenario_inflow_volume, float), units="m3",
        long_name="volume that flowed in over the forecast")

    candidates = list(spec.inrush_nodes) if spec is not None else sorted({s.inrush_node for s in samples})
    ds.setncatts({
        "Conventions": "CF-1.8 UGRID-1.0",
        "title": title or f"mineflood ensemble: {mesh.mine_name or 'mine'}",
        "institution": "mineflood",
        "source": f"mineflood {version}".strip() + " ensemble",
        "history": (history + "\n" if history else "")
        + f"{utc_now_iso()}: written by mineflood {version} (coupling.writers.ensemble_netcdf)",
        "mineflood_version": version,
        "mine_name": mesh.mine_name or "",
        "inrush_nodes": " ".join(candidates),
        "n_samples": np.int32(len(samples)),
        "seed": str(seed) if seed is not None else "",
        "flood_depth": flood_depth,
        "arrival_depth": arrival_depth,
        "most_likely_scenario": np.int32(result.most_likely),
        "worst_scenario": np.int32(result.worst),
        # scenarios whose depths, once the mine was full everywhere, are the slot's
        "confined_scenarios": " ".join(str(k) for k in result.confined),
        # scenarios whose head stood more than 100 m over the highest roof, not confined
        # (floodnet.model.FloodModel.surge_warnings): their depths there are not a forecast
        "surged_scenarios": " ".join(str(k) for k in result.surged),
        "ensemble": scenario_json({"spec": spec.to_dict() if spec is not None else None,
                                   "setup": setup.to_dict() if setup is not None else None,
                                   "samples": len(samples), "seed": seed}),
    })


__all__ = ["write_ensemble", "QUANTILE_NAMES"]
