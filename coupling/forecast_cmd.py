"""``mineflood forecast MINE``: run a flood forecast, write it (NetCDF or CSV) and summarise it.

The flow is one way and every check comes first, so bad input never leaves a file:

1. options that need no mine (durations, rates, thresholds, output path, format);
2. the mine: loaded, validated (errors: exit 2; warnings: stderr, the run goes on);
3. the scenario: inrush from the command line or the mine file, nodes named on the
   command line, then the model (which checks the scenario against the mine);
4. the run, with a writer observer (atomic: the file appears only when complete) and a
   progress bar on a terminal; Ctrl-C leaves no file and exits 130, a solver failure
   exits 1 naming where and when;
5. the summary (text, or ``--json``), computed by :func:`forecast_summary` from the
   model's :class:`floodnet.report.Summary` -- no physics here.

See docs/forecast.md for every option and the hazard definitions.
"""
from __future__ import annotations

import contextlib
import dataclasses
import difflib
import json
import math
import shlex
import signal
import sys
import threading
import time
from datetime import datetime, timedelta
from pathlib import Path

import click
import numpy as np

from floodnet.model import Settings

from .cli_errors import BadInput, RunFailed, reported_errors
from .units import ACCEPTED, format_clock, format_duration, parse_duration
from .writers._common import DEFAULT_START, has_clock

DEFAULT_DURATION = "6h"
DEFAULT_REPORT = 600.0                 # s, for runs of 1000 min and longer
NICE_REPORTS = (1, 2, 5, 10, 15, 20, 30, 60, 120, 300, 600)   # s
KEY_PLACES_SHOWN = 30                  # rows of the key-place table in the text summary
DEEPEST_SHOWN = 3                      # deepest nodes named in the summary
FILLED_SHOWN = 5                       # earliest roadways filled to the roof named in the summary


# ----------------------------------------------------------------------- option checks
def _duration(text: str, option: str, *, positive: bool = True) -> float:
    try:
        s = parse_duration(text)
    except ValueError as e:
        raise BadInput(f"{option} {text}: {e}") from None
    if positive and not s > 0:
        raise BadInput(f"{option} {text}: must be longer than zero; give {ACCEPTED}")
    return s


def default_report_interval(duration: float) -> float:
    """10 min, or for runs under 1000 min duration/100 rounded up to a round number of seconds."""
    target = duration / 100.0
    if target >= DEFAULT_REPORT:
        return DEFAULT_REPORT
    for r in NICE_REPORTS:
        if r >= target:
            return float(r)
    return DEFAULT_REPORT


def _positive(value: float, option: str, unit: str, example: str) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise BadInput(f"{option} {value!r}: must be a positive finite number of {unit} (e.g. {option} {example})")
    return float(value)


def _check_start(text: str | None) -> str:
    if text is None:
        return DEFAULT_START
    try:
        datetime.fromisoformat(text.strip())
    except ValueError:
        raise BadInput(f"--start {text}: not an ISO 8601 time; give e.g. --start 2026-03-01T06:00:00 "
                       f"(local to the mine's clock) or 2026-03-01T06:00:00+02:00") from None
    return text.strip()


def output_format(path: str, fmt: str | None) -> str:
    """The writer for ``path``: --format if given, else netcdf for .nc and csv otherwise."""
    suffix = Path(path).suffix.lower()
    fmt = fmt or ("netcdf" if suffix == ".nc" else "csv")
    if fmt == "csv" and suffix in (".nc", ".csv"):
        raise BadInput(f"-o {path}: --format csv writes a folder of CSV files or a .zip of them; "
                       f"give a folder name such as {Path(path).with_suffix('')}_csv or a name ending in .zip")
    if fmt == "netcdf" and suffix in (".zip", ".csv"):
        raise BadInput(f"-o {path}: --format netcdf writes one NetCDF file; give a name ending in .nc "
                       f"(or --format csv for CSV files)")
    return fmt


#: report times of one forecast: a day at 1 s; the demo mine's file would be ~10 GB at a million
MAX_REPORTS = 100_000


def check_output(path: str, fmt: str, inputs=()) -> Path:
    """Fail early (exit 2) when the output cannot be written, before the mine is even loaded;
    ``inputs`` are the files the run reads, which the output may not replace."""
    from .writers import OutputPathError
    from .writers._common import check_output_path

    zipped = fmt == "csv" and path.lower().endswith(".zip")
    try:
        p = check_output_path(path, kind="dir" if fmt == "csv" and not zipped else "file", inputs=inputs)
    except OutputPathError as e:
        raise BadInput(str(e)) from None
    if fmt == "csv" and not zipped:
        from .writers.csv_writer import check_replaceable_folder
        try:
            check_replaceable_folder(p)
        except OutputPathError as e:
            raise BadInput(f"-o {e}") from None
    return p


def refuse_input_files(out_path: Path, mine) -> None:
    """Exit 2 when the output is one of the files the mine was read from (its CSV tables
    and hydrograph files too, which only reading the mine names)."""
    from .writers import OutputPathError
    from .writers._common import refuse_inputs
    try:
        refuse_inputs(out_path, mine.files)
    except OutputPathError as e:
        raise BadInput(f"-o {e}") from None


def _node_check(mine, node: str, option: str, spec: str) -> None:
    ids = mine.node_index()
    if node in ids:
        return
    close = difflib.get_close_matches(node, list(ids), n=3)
    hint = f"did you mean {', '.join(repr(c) for c in close)}? " if close else ""
    raise BadInput(f"{mine.source}: {option} names node {node!r}, which is not in the mine ({len(ids)} nodes); "
                   f"{hint}list them with 'mineflood info {shlex.quote(str(spec))} --json'")


def _inrush_node_check(mine, node: str, spec: str) -> None:
    """--inrush NODE names a node inside the mine, not a boundary the water would leave by."""
    from mines.validate import boundary_inrush_problem
    _node_check(mine, node, "--inrush", spec)
    why = boundary_inrush_problem(mine, node)
    if why is not None:
        raise BadInput(f"{mine.source}: --inrush {node}: {why}")


# ----------------------------------------------------------------------- the scenario
def build_inrushes(mine, *, node, rate, decay, ramp, hydrograph_csv, stop, spec="MINE"):
    """The inrushes of the run: the command line's (one) if any inrush option is given,
    else the mine file's. ``decay``, ``ramp`` and ``stop`` are seconds or None."""
    from mines import Hydrograph, Inrush
    from mines.formats.toml_format import read_hydrograph_csv

    if rate is not None and not (math.isfinite(rate) and rate >= 0):
        raise BadInput(f"--rate {rate!r}: the inflow rate must be a finite number >= 0 m3/s (e.g. --rate 2.5)")
    if rate is not None and hydrograph_csv is not None:
        raise BadInput("--rate and --hydrograph both give the inflow; use one of them")
    if decay is not None and ramp is not None:
        raise BadInput("--decay and --ramp both shape the inflow; use one of them")
    for opt, val in (("--decay", decay), ("--ramp", ramp)):
        if val is not None and rate is None:
            raise BadInput(f"{opt} shapes a --rate Q inflow; give --rate Q (m3/s) with it"
                           + (" (a --hydrograph table has its own shape)" if hydrograph_csv else ""))
    file_inr = list(mine.inrushes)
    shaped = rate is not None or hydrograph_csv is not None
    if node is not None:
        _inrush_node_check(mine, node, spec)
    if not shaped and node is None:
        inrushes = [Inrush(i.node, dataclasses.replace(i.hydrograph)) for i in file_inr]
    else:
        if node is None:
            if len(file_inr) != 1:
                raise BadInput(f"{mine.source}: the mine file has {len(file_inr) or 'no'} inrush"
                               f"{'es' if len(file_inr) != 1 else ''}; name where the water breaks in with "
                               f"--inrush NODE")
            node = file_inr[0].node
        if rate is not None:
            if decay is not None:
                h = Hydrograph("decay", rate=float(rate), tau=decay)
            elif ramp is not None:
                h = Hydrograph("ramp", rate=float(rate), ramp_time=ramp)
            else:
                h = Hydrograph("constant", rate=float(rate))
        elif hydrograph_csv is not None:
            h = read_hydrograph_csv(Path(hydrograph_csv), "--hydrograph")
            from mines.validate import FLOW_LIMIT_M3S
            if float(np.max(h.rates)) > FLOW_LIMIT_M3S:
                raise BadInput(f"{hydrograph_csv}: an inflow of {float(np.max(h.rates)):g} m3/s is beyond "
                               f"{FLOW_LIMIT_M3S:g} m3/s, a unit slip; give the rates in m3/s "
                               f"(1 m3/h = 1/3600 m3/s)")
        else:
            if len(file_inr) != 1:
                raise BadInput(f"{mine.source}: --inrush {node} needs an inflow: give --rate Q (m3/s) or "
                               f"--hydrograph CSV"
                               + (f" (the mine file has {len(file_inr)} inrushes, so none is moved)"
                                  if file_inr else ""))
            h = dataclasses.replace(file_inr[0].hydrograph)
        inrushes = [Inrush(node, h)]
    if not inrushes:
        raise BadInput(f"{mine.source}: no inrush: the mine file has none and none was given; add one with "
                       f"--inrush NODE --rate Q (m3/s) or --inrush NODE --hydrograph CSV, "
                       f"or an [[inrush]] table in the mine file")
    if stop is not None:
        for i in inrushes:
            i.hydrograph.stop_time = stop
    return inrushes


def describe_hydrograph(h) -> str:
    """The inflow in words, times in human units."""
    return h.describe(format_duration)


# ----------------------------------------------------------------------- the summary
def _t(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def shaft_stations(mine) -> list[str]:
    """Nodes at the lower end of a shaft (a roadway at least as steep as floodnet's
    SHAFT_SLOPE) that are not themselves shaft tops: where people wait for the cage."""
    from floodnet.network import SHAFT_SLOPE

    idx = mine.node_index()
    out: list[str] = []
    for r in mine.roadways:
        a, b = mine.nodes[idx[r.from_node]], mine.nodes[idx[r.to_node]]
        za, zb = a.z + r.offset_from, b.z + r.offset_to
        length = mine.roadway_length(r, idx)
        if length > 0 and abs(zb - za) >= SHAFT_SLOPE * length:
            low = a if za < zb else b
            if low.kind != "shaft_top" and low.id not in out:
                out.append(low.id)
    return out


def _compiled_this_run() -> bool | None:
    """Whether this process compiled the solver's time-stepping kernel (a first run after an
    install or an update of floodnet), so that the wall time includes compilation; None if unknown."""
    try:
        from floodnet import kernels
        return sum(kernels.advance.stats.cache_misses.values()) > 0
    except Exception:  # noqa: BLE001 -- numba internals: informative only
        return None


def _clock_at(start: str, t: float | None) -> str | None:
    """ISO clock time of ``t`` s after ``start`` (None for never or no start)."""
    if t is None or not has_clock(start):
        return None
    return (datetime.fromisoformat(start) + timedelta(seconds=round(t))).isoformat(timespec="seconds")


def forecast_summary(model, results, *, extra_nodes=(), output=None, fmt=None, warnings=()) -> dict:
    """Everything the summary says, as JSON-ready values (SI units, s since the inrush start)."""
    from mines import SAFE_KINDS

    s = results.summary
    mesh = results.mesh
    idx = {nid: i for i, nid in enumerate(mesh.node_id)}
    sc = model.scenario
    roles: dict[str, list[str]] = {}
    for i in model.inrushes:
        roles.setdefault(i.node, []).append("inrush")
    for n in extra_nodes:
        roles.setdefault(n, []).append("named")
    stations = set(shaft_stations(model.mine))
    safe = [nid for nid, k in zip(mesh.node_id, mesh.node_kind)
            if (k in SAFE_KINDS or nid in stations) and nid not in roles]
    arr = np.asarray(s.arrival_time, float)
    imp = np.asarray(s.impassable_time, float)

    def key(nid):
        a = arr[idx[nid]]
        return (0, a, nid) if math.isfinite(a) else (1, 0.0, nid)

    places = []
    for nid in [*roles, *sorted(safe, key=key)]:
        i = idx[nid]
        kind = "shaft_station" if nid in stations and mesh.node_kind[i] not in SAFE_KINDS else mesh.node_kind[i]
        places.append({"id": nid, "kind": kind, "roles": roles.get(nid, []),
                       "floor_z_m": float(mesh.node_z[i]), "arrival_time_s": _t(arr[i]),
                       "impassable_time_s": _t(imp[i]), "max_depth_m": float(s.max_water_depth[i]),
                       "arrival_clock": _clock_at(sc.start_time, _t(arr[i])),
                       "impassable_clock": _clock_at(sc.start_time, _t(imp[i]))})
    maxd = np.asarray(s.max_water_depth, float)
    deep = [k for k in np.lexsort((np.arange(len(maxd)), -maxd))[:DEEPEST_SHOWN] if maxd[k] > 0]
    ft = np.asarray(s.filled_time, float)
    filled = np.nonzero(np.isfinite(ft))[0]
    filled = filled[np.lexsort((filled, ft[filled]))]
    wall = float(s.extra.get("wall_s", float("nan")))
    snaps = results.snapshots
    last = snaps[-1]
    inflow, outflow = float(last.inflow_volume), float(last.outflow_volume)
    return {
        "mine": {"name": model.mine.name, "source": model.mine.source, "nodes": len(mesh.node_id),
                 "roadways": len(mesh.edge_id)},
        "scenario": {
            "inrushes": [{"node": i.node, "hydrograph": i.hydrograph.to_dict(),
                          "description": describe_hydrograph(i.hydrograph)} for i in model.inrushes],
            "duration_s": sc.duration, "report_interval_s": sc.report_interval, "start_time": sc.start_time,
            "pumps": sc.pumps, "pump_count": len(model.mine.pumps) if sc.pumps else 0,
            "scheme": model.settings.scheme, "dx_m": model.settings.dx,
        },
        "thresholds": {"arrival_depth_m": s.arrival_depth, "impassable_depth_m": s.impassable_depth,
                       "impassable_depth_velocity_m2s": s.impassable_depth_velocity},
        "key_places": places,
        "deepest": [{"id": mesh.node_id[k], "kind": mesh.node_kind[k], "max_depth_m": float(maxd[k])} for k in deep],
        "nodes_reached": int(np.isfinite(arr).sum()),
        "nodes_impassable": int(np.isfinite(imp).sum()),
        "roadways_filled": {"count": int(len(filled)),
                            "first": [{"id": mesh.edge_id[j], "filled_time_s": float(ft[j])}
                                      for j in filled[:FILLED_SHOWN]]},
        "end_time_s": float(last.time),
        "flooded_volume_m3": float(last.flooded_volume),
        "inflow_volume_m3": inflow,
        "outflow_volume_m3": outflow,
        "mass_balance_error_m3": float(s.mass_balance_error),
        "mass_balance_relative_error": float(s.mass_balance_relative_error),
        "steps": int(s.extra.get("steps", model.steps)),
        "wall_s": wall,
        "speedup": float(last.time) / wall if wall > 0 else None,
        "compiled_solver": _compiled_this_run(),
        "output": {"path": str(output), "format": fmt} if output else None,
        "warnings": list(warnings),
    }


def _clock(x) -> str:
    return "not reached" if x is None else format_clock(x)


def _vol(v: float) -> str:
    return f"{v:,.0f} m3" if abs(v) >= 10 else f"{v:.3g} m3"


def _wall_clock(iso: str | None, multi_day: bool) -> str:
    if iso is None:
        return ""
    dt = datetime.fromisoformat(iso)
    return dt.strftime("%a %H:%M" if multi_day else "%H:%M")


def _depth(d: float) -> str:
    return f"{d:.2f} m" if d >= 0.005 or d == 0 else "<0.01 m"


def format_summary(d: dict) -> str:
    """The plain-text summary printed at the end of a forecast."""
    sc, th = d["scenario"], d["thresholds"]
    m = d["mine"]
    out = [f"Forecast for mine {m['name']} ({m['source']}: {m['nodes']} nodes, {m['roadways']} roadways)"]

    def row(label, text):
        out.append(f"  {label:<10} {text}")

    for i in sc["inrushes"]:
        row("inrush", f"at {i['node']}: {i['description']}")
    clock = has_clock(sc["start_time"])
    start = f" from {sc['start_time']}" if clock else ""
    row("simulated", f"{format_duration(sc['duration_s'])}{start}, reported every "
                     f"{format_duration(sc['report_interval_s'])}")
    if not sc["pumps"]:
        pumps = "all pumps off"
    elif sc["pump_count"]:
        pumps = f"{sc['pump_count']} pump{'s' if sc['pump_count'] != 1 else ''} in service"
    else:
        pumps = "no pumps"
    row("model", f"{sc['scheme']}, cells of {sc['dx_m']:g} m, {pumps}")
    row("hazards", f"water arrives at {th['arrival_depth_m']:g} m deep; a place is impassable on foot from "
                   f"{th['impassable_depth_m']:g} m deep or depth x speed {th['impassable_depth_velocity_m2s']:g} m2/s")
    out.append("")
    places = d["key_places"]
    shown = places[:KEY_PLACES_SHOWN]
    t0 = datetime.fromisoformat(sc["start_time"]) if clock else None
    multi_day = clock and t0.date() != (t0 + timedelta(seconds=sc["duration_s"])).date()
    from .escape import clock_zone
    zone = (clock_zone(t0).strip() or "the mine's clock") if clock else ""
    out.append("Key places, times after the inrush start (h:mm:ss)" + (f" and clock times ({zone})" if clock else "")
               + f"; not reached = not within the {format_duration(sc['duration_s'])} forecast")
    w = max([len("place"), *(len(p["id"]) for p in shown)])
    kinds = [("inrush" if "inrush" in p["roles"] else p["kind"]).replace("_", " ") for p in shown]
    wk = max([len("kind"), *(len(k) for k in kinds)])
    wc = (9 if multi_day else 5) if clock else 0
    wt = 11 + (wc + 1 if wc else 0)
    out.append(f"  {'place':<{w}}  {'kind':<{wk}}  {'first water':<{wt}}  {'impassable':<{wt}}  {'max depth':>9}")

    def cell(t, iso):
        txt = f"{_clock(t):>11}"
        if wc:
            txt += " " + f"{_wall_clock(iso, multi_day):<{wc}}"
        return txt

    for p, k in zip(shown, kinds):
        out.append(f"  {p['id']:<{w}}  {k:<{wk}}  {cell(p['arrival_time_s'], p['arrival_clock'])}  "
                   f"{cell(p['impassable_time_s'], p['impassable_clock'])}  {_depth(p['max_depth_m']):>9}")
    if len(places) > len(shown):
        out.append(f"  ... and {len(places) - len(shown)} more (every node is in the output file)")
    out.append("")
    row("reached", f"water reached {d['nodes_reached']} of {m['nodes']} nodes; "
                   f"{d['nodes_impassable']} became impassable")
    if d["deepest"]:
        row("deepest", ", ".join(f"{x['id']} {x['max_depth_m']:.2f} m" for x in d["deepest"]))
    rf = d["roadways_filled"]
    if rf["count"]:
        first = ", ".join(f"{r['id']} at {format_clock(r['filled_time_s'])}" for r in rf["first"])
        more = ", ..." if rf["count"] > len(rf["first"]) else ""
        row("to roof", f"{rf['count']} roadway{'s' if rf['count'] != 1 else ''} filled to the roof: {first}{more}")
    else:
        row("to roof", "no roadway filled to the roof")
    row("water", f"{_vol(d['flooded_volume_m3'])} in the mine at {format_clock(d['end_time_s'])}; "
                 f"{_vol(d['inflow_volume_m3'])} flowed in, {_vol(d['outflow_volume_m3'])} out (outlets and pumps)")
    err, rel = d["mass_balance_error_m3"], d["mass_balance_relative_error"]
    row("balance", f"inflow - outflow - stored = {err:.2g} m3 ({rel:.1g} relative)")
    sp = d["speedup"]
    row("run", f"{d['steps']:,} steps in {d['wall_s']:.1f} s"
               + (" (including compiling the solver: first run only)" if d.get("compiled_solver") else "")
               + (f", {sp:,.0f}x real time" if sp else ""))
    if d.get("patches") is not None:
        out += _format_patches(d["patches"])
    if d["warnings"]:
        n = len(d["warnings"])
        row("warnings", f"{n} about the mine:" if d.get("patches") is None else f"{n} (the mine and the patches):")
        out += [f"    - {w}" for w in d["warnings"]]
    o = d["output"]
    row("output", f"{o['path']} ({o['format']})" if o else "none (give -o PATH to keep the forecast)")
    return "\n".join(out)


def _format_patches(pd: dict) -> list[str]:
    """The detail-patch block: what was chosen and why, what it did and cost, what was left out."""
    out = [f"  {'patches':<10} --patches {pd['asked']}: {len(pd['chosen'])} chosen, "
           f"{pd['sph_wall_s']:.0f} s of SPH (budget {pd['budget_s']:g} s)"]
    runs = {r["node"]: r for r in pd["runs"]}
    for c in pd["chosen"]:
        r = runs.get(c["node"], {})
        est = f", estimated {c['estimated_wall_s']:.0f} s" if c.get("estimated_wall_s") else ""
        out.append(f"    - {c['node']} ({c['mode']}{est}): {c['reason']}")
        if r:
            what = []
            if r.get("quasi_steady_at_s") is not None:
                what.append(f"quasi-steady at {format_clock(r['quasi_steady_at_s'])}, then a junction table")
            for m in r.get("measurements", []):
                src = "from the cache" if m["from_cache"] else f"{m['wall_s']:.0f} s"
                sh = ", ".join(f"{k} {v:.2f}" for k, v in m["shares"].items())
                cross = f", a front crosses it in {m['transit_s']:.0f} s" if m.get("transit_s") else ""
                what.append(f"measured at {m['q_in_m3_s']:.3g} m3/s ({src}): split {sh}{cross}")
            if r.get("closed_at_s") is not None:
                what.append(f"handed to the network at {format_clock(r['closed_at_s'])} ({r['closed_because']})")
            worst = max((abs(i["mismatch_m3"]) for i in r.get("interfaces", [])), default=0.0)
            crossed = sum(abs(i["crossed_sph_m3"]) for i in r.get("interfaces", []))
            what.append(f"{r['wall_s']:.0f} s of SPH; the two sides' counts of the {crossed:.4g} m3 that crossed "
                        f"agree to {worst:.1g} m3")
            out += [f"        {w}" for w in what]
    for n in pd["left_out"]:
        out.append(f"    - {n}")
    return out


# ----------------------------------------------------------------------- running
class Progress:
    """A tqdm bar on stderr: simulated time, speed-up over real time, ETA; None when off."""

    def __init__(self, duration: float, enabled: bool):
        self.duration = duration
        self.bar = None
        self._rate = None       # smoothed wall s per simulated s
        self._last = (0.0, 0.0)
        if enabled:
            from tqdm import tqdm
            import shutil
            # a terminal that reports no size (0 x 0) would otherwise get no bar at all
            size = shutil.get_terminal_size((100, 24))
            self.bar = tqdm(total=round(duration), file=sys.stderr, leave=False, ncols=min(max(size.columns, 60), 160),
                            nrows=max(size.lines, 4),
                            bar_format="forecast {percentage:3.0f}%|{bar}| {desc}")
            self.bar.set_description_str(f"t = 0:00 of {format_clock(duration, False)} (a first run compiles "
                                         f"the solver: about a minute)", refresh=True)

    def __call__(self, t, duration, steps, wall_s):
        if self.bar is None:
            return
        t0, w0 = self._last
        if t > t0:
            r = (wall_s - w0) / (t - t0)
            self._rate = r if self._rate is None else 0.7 * self._rate + 0.3 * r
        self._last = (t, wall_s)
        speed = t / wall_s if wall_s > 0 else float("inf")
        eta = (duration - t) * self._rate if self._rate is not None else float("nan")
        eta_txt = format_clock(eta) if math.isfinite(eta) else "?"
        self.bar.n = min(round(t), self.bar.total)
        self.bar.set_description_str(f"t = {format_clock(t, False)} of {format_clock(duration, False)} simulated, "
                                     f"{speed:,.0f}x real time, ETA {eta_txt}", refresh=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class _Terminated(BaseException):
    """SIGTERM during a run: handled like Ctrl-C (no partial file), exit 128 + 15."""


class _Interrupts:
    """Ctrl-C (SIGINT) and SIGTERM during a run, as exceptions: ``KeyboardInterrupt`` and
    ``_Terminated``.  The handler raises at once, as Python's own does, and it also keeps
    the signal: ``check`` raises it again, and the run calls it after every report.  A first run compiles its kernels for about a minute, and a Ctrl-C that lands
    there can lose its exception inside the compiler: the run then went on and wrote its
    file (seen on clean clones: the interrupt test exited 0 instead of 130 or 143)."""

    def __init__(self):
        self.signum = None

    @staticmethod
    def _error(signum) -> BaseException:
        return _Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    def handler(self, signum, frame):
        self.signum = signum
        raise self._error(signum)

    def check(self) -> None:
        if self.signum is not None:
            raise self._error(self.signum)

    def checked(self, progress):
        """``progress`` with ``check`` before it."""
        def call(*args):
            self.check()
            progress(*args)
        return call


@contextlib.contextmanager
def _interrupts():
    intr = _Interrupts()
    if threading.current_thread() is not threading.main_thread():   # signals reach the main thread only
        yield intr
        return
    # a SIGINT ignored by whoever started us (a background job) stays ignored
    sigs = [s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not signal.SIG_IGN]
    old = {s: signal.signal(s, intr.handler) for s in sigs}
    try:
        yield intr
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _history() -> str | None:
    argv = sys.argv[1:]
    if "forecast" in argv[:2]:
        return "mineflood " + shlex.join(argv)
    return None


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("mineflood")
    except Exception:  # noqa: BLE001 -- running from a source tree
        return ""


def _build_model(mine, scenario, settings, patches: str, backend: str, detail: dict, quiet: bool):
    """(model, notes): the network alone for --patches none (notes None), else the hybrid
    model with the patches asked for or chosen, and what was chosen and left out."""
    from floodnet.model import FloodModel
    from mines import MineError

    from . import patches as P
    from .hybrid import PATCH_DX_M, HybridModel

    try:
        spec = P.parse(patches, mine)
    except MineError as e:
        raise BadInput(str(e)) from None
    if spec == []:
        return FloodModel(mine, scenario, settings), None
    budget = float(detail.get("budget", 600.0))
    pdx = float(detail["dx"]) if detail.get("dx") is not None else PATCH_DX_M
    if spec == "auto":
        if not quiet:
            click.echo("choosing patches: a network-only run first ...", err=True)
        chosen, notes = P.choose(mine, scenario, settings, budget_s=budget, dx=pdx)
        nodes = [(c.node, c.mode) for c in chosen]
        chosen_d = [c.to_dict() for c in chosen]
    else:
        nodes, notes = spec, []
        chosen_d = [{"node": n, "mode": md, "reason": "asked for (--patches)", "estimated_wall_s": None}
                    for n, md in nodes]
    if not nodes:
        return FloodModel(mine, scenario, settings), {"chosen": [], "notes": notes}
    from .closure import check_cache_dir, default_cache_dir
    cache = detail.get("cache")
    cache_note = None
    if cache is None:
        cache = default_cache_dir()
        why = check_cache_dir(cache)
        if why is not None:
            # the default may be unusable (a read-only home): the run goes on without it;
            # an explicit --closure-cache was checked with the options
            cache_note = (f"closure measurements are not kept for later runs: the default cache cannot be "
                          f"written ({why}); give --closure-cache DIR")
            cache = None
    elif str(cache).lower() == "none":
        cache = None
    kw = {"interval": float(detail["interval"])} if detail.get("interval") is not None else {}
    est = {c["node"]: c["estimated_wall_s"] for c in chosen_d}
    if all(v is not None for v in est.values()) and sum(est.values()) > 0:
        # auto: each patch's share of the budget in proportion to its estimated cost
        shares = {n: budget * est[n] / sum(est.values()) for n, _ in nodes}
    else:
        shares = {n: budget / len(nodes) for n, _ in nodes}
    model = HybridModel(mine, scenario, settings, [n for n, _ in nodes], dx=pdx, backend=backend,
                        budget_s=shares, on_failure=detail.get("on_failure", "stop"),
                        modes=dict(nodes), closure_cache=cache, record_frames=detail.get("render") is not None,
                        **kw)
    if cache_note is not None:
        model.warnings.append(cache_note)
    return model, {"chosen": chosen_d, "notes": notes}


def _load_mine(spec: str):
    import mines
    from .info_cmd import load_noting_warnings

    mine, read_warnings = load_noting_warnings(spec)
    report = mines.validate(mine)
    if report.errors:
        raise mines.MineValidationError(mine.source, report.errors)
    return mine, [*read_warnings, *report.warnings]


@click.command("forecast")
@click.argument("mine", metavar="MINE")
@click.option("--duration", default=DEFAULT_DURATION, show_default=True, metavar="TIME",
              help="Simulated time after the inrush starts: 90s, 10min, 6h, 2d, 1h30min or seconds.")
@click.option("--report", "report", default=None, metavar="TIME",
              help="Report interval of the output (default 10min; for runs under 1000 min, "
                   "duration/100 rounded up to a round number).")
@click.option("--inrush", "inrush_node", default=None, metavar="NODE",
              help="Node where the water breaks in (replaces the mine file's inrushes).")
@click.option("--rate", type=float, default=None, metavar="Q",
              help="Inflow rate in m3/s (constant unless --decay or --ramp).")
@click.option("--decay", default=None, metavar="TAU", help="With --rate: inflow Q*exp(-t/TAU), e.g. --decay 8h.")
@click.option("--ramp", default=None, metavar="T", help="With --rate: inflow rises linearly to Q over T, then holds.")
@click.option("--hydrograph", "hydrograph_csv", default=None, metavar="CSV",
              help="Inflow table: CSV with columns time_s, rate_m3s (a header row is allowed).")
@click.option("--stop", default=None, metavar="AFTER", help="The inflow stops after this time (e.g. --stop 3h).")
@click.option("--node", "nodes", multiple=True, metavar="NODE",
              help="A node to report in the summary besides outlets, shaft tops and stations, refuges and "
                   "the inrush (repeatable).")
@click.option("--arrival-depth", type=float, default=0.05, show_default=True,
              help="Depth (m) that counts as water arriving at a node.")
@click.option("--impassable-depth", type=float, default=0.5, show_default=True,
              help="Depth (m) at which a place is impassable on foot.")
@click.option("--impassable-dv", type=float, default=0.6, show_default=True,
              help="Depth x speed (m2/s) at which a place is impassable on foot.")
@click.option("--dx", type=float, default=None, help=f"Cell length along roadways in m (default {Settings.dx:g}).")
@click.option("--scheme", type=click.Choice(["saint-venant", "local-inertial"]), default="saint-venant",
              show_default=True, help="Full Saint-Venant, or the faster local-inertial approximation.")
@click.option("--no-pumps", is_flag=True, help="Run with every pump off (a power failure).")
@click.option("--start", default=None, metavar="ISO-TIME",
              help="Clock time of the inrush start, e.g. 2026-03-01T06:00:00 (the output's time origin).")
@click.option("-o", "--output", default=None, metavar="PATH",
              help="Write the forecast here: .nc for NetCDF; a folder or .zip for CSV.")
@click.option("--format", "fmt", type=click.Choice(["netcdf", "csv"]), default=None,
              help="Output format (default: netcdf for a .nc path, csv otherwise).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar (there is none when stderr is not a terminal).")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
@click.option("--patches", default="none", show_default=True, metavar="none|auto|NODE[:MODE],...",
              help="SPH detail patches coupled into the network: none (the network alone), auto (where the "
                   "scene needs them, within --detail-budget), or nodes, each online (default) or closure, "
                   "e.g. --patches DV1300_1,L2_6:closure. See docs/hybrid.md.")
@click.option("--detail-budget", "detail_budget", type=float, default=600.0, show_default=True, metavar="SECONDS",
              help="Wall seconds of SPH all patches together may spend; an online patch that spends its share "
                   "hands its node to the network.")
@click.option("--detail-dx", "detail_dx", type=float, default=None, metavar="M",
              help="Particle spacing of the patches in m (default 0.25).")
@click.option("--coupling-interval", "coupling_interval", type=float, default=None, metavar="S",
              help="Seconds between exchanges of patch and network (default 0.5).")
@click.option("--on-patch-failure", "on_patch_failure", type=click.Choice(["stop", "network"]), default="stop",
              show_default=True, help="A patch that fails: stop the run naming it, or let the network take its "
                                      "node over (a warning in the summary and the file).")
@click.option("--closure-cache", "closure_cache", default=None, metavar="DIR",
              help="Where closure measurements are kept and reused (default ~/.cache/mineflood/closure; "
                   "'none' keeps nothing).")
@click.option("--render", "render_dir", default=None, metavar="DIR",
              help="With patches: images of each patch's water at every report time while it runs.")
@click.option("--backend", default="cpu", show_default=True, type=click.Choice(["cpu", "cuda"]),
              help="SPH backend of the patches (the network always runs on the CPU).")
def forecast(mine, duration, report, inrush_node, rate, decay, ramp, hydrograph_csv, stop, nodes, arrival_depth,
             impassable_depth, impassable_dv, dx, scheme, no_pumps, start, output, fmt, quiet, as_json, patches,
             detail_budget, detail_dx, coupling_interval, on_patch_failure, closure_cache, render_dir, backend):
    """Forecast the flood in MINE after an inrush, write it and print a summary.

    MINE is a mine file (.toml), a SWMM model (.inp), 'demo' or another built-in mine
    ('mineflood info --list'), or synthetic:N[:SEED]. The inrush comes from the mine file
    unless --inrush/--rate/--hydrograph give one. Example:

        mineflood forecast demo -o demo.nc

    Exit status: 0 done, 1 the solver failed, 2 bad input (nothing written), 130
    interrupted (143 terminated). Options, output and hazard definitions: docs/forecast.md.
    """
    ctx = click.get_current_context()
    debug = bool(ctx.find_root().params.get("debug"))
    try:
        with reported_errors(debug=debug):
            _forecast(ctx, mine, duration, report, inrush_node, rate, decay, ramp, hydrograph_csv, stop, nodes,
                      arrival_depth, impassable_depth, impassable_dv, dx, scheme, no_pumps, start, output, fmt,
                      quiet, as_json, patches, backend,
                      detail=dict(budget=detail_budget, dx=detail_dx, interval=coupling_interval,
                                  on_failure=on_patch_failure, cache=closure_cache, render=render_dir))
    except KeyboardInterrupt:          # before the run started (loading, checking, building the model)
        click.echo("interrupted before the run started; no output written", err=True)
        ctx.exit(130)


def _forecast(ctx, mine_spec, duration, report, inrush_node, rate, decay, ramp, hydrograph_csv, stop, nodes,
              arrival_depth, impassable_depth, impassable_dv, dx, scheme, no_pumps, start, output, fmt, quiet,
              as_json, patches, backend, detail=None):
    # 1. options that need no mine
    detail = detail or {}
    _positive(detail.get("budget", 600.0), "--detail-budget", "seconds", "600")
    if detail.get("dx") is not None:
        _positive(detail["dx"], "--detail-dx", "metres", "0.25")
    if detail.get("interval") is not None:
        _positive(detail["interval"], "--coupling-interval", "seconds", "0.5")
    cache_dir = detail.get("cache")
    if cache_dir is not None and str(cache_dir).lower() != "none" and patches.strip().lower() != "none":
        from .closure import check_cache_dir
        why = check_cache_dir(Path(cache_dir))
        if why is not None:
            raise BadInput(f"--closure-cache {cache_dir}: closure measurements cannot be kept there ({why}); give "
                           f"a folder that can be written, or --closure-cache none")
    render_dir = None
    if detail.get("render") is not None:
        if patches.strip().lower() == "none":
            raise BadInput("--render DIR draws the SPH patches: give --patches auto or --patches NODE as well")
        from .detail_cmd import check_output_dir
        render_dir = check_output_dir(detail["render"])
    dur = _duration(duration, "--duration")
    rep = _duration(report, "--report") if report is not None else default_report_interval(dur)
    if rep > dur:
        raise BadInput(f"--report {report}: the report interval ({format_duration(rep)}) is longer than the "
                       f"duration ({format_duration(dur)}); give a shorter --report")
    if dur / rep > MAX_REPORTS:
        raise BadInput(f"--report {report}: {dur / rep:,.0f} report times over {format_duration(dur)}, more than "
                       f"the {MAX_REPORTS:,} a forecast file holds; give --report "
                       f"{math.ceil(dur / MAX_REPORTS)}s or longer")
    tau = _duration(decay, "--decay") if decay is not None else None
    ramp_s = _duration(ramp, "--ramp", positive=False) if ramp is not None else None
    stop_s = _duration(stop, "--stop") if stop is not None else None
    _positive(arrival_depth, "--arrival-depth", "metres", "0.05")
    _positive(impassable_depth, "--impassable-depth", "metres", "0.5")
    _positive(impassable_dv, "--impassable-dv", "m2/s", "0.6")
    if arrival_depth > impassable_depth:
        raise BadInput(f"--arrival-depth {arrival_depth:g} is deeper than --impassable-depth {impassable_depth:g}: "
                       f"water must arrive at a place before it can make it impassable, or the forecast calls an "
                       f"impassable place 'not reached'; give --arrival-depth at or below --impassable-depth")
    if dx is not None:
        _positive(dx, "--dx", "metres", "20")
    start_iso = _check_start(start)
    if rate is not None and not (math.isfinite(rate) and rate >= 0):
        raise BadInput(f"--rate {rate!r}: the inflow rate must be a finite number >= 0 m3/s (e.g. --rate 2.5)")
    from mines.validate import FLOW_LIMIT_M3S
    if rate is not None and rate > FLOW_LIMIT_M3S:
        raise BadInput(f"--rate {rate:g}: an inflow beyond {FLOW_LIMIT_M3S:g} m3/s is a unit slip; give the rate in "
                       f"m3/s (1 m3/h = 1/3600 m3/s)")
    if fmt is not None and output is None:
        raise BadInput(f"--format {fmt} needs -o PATH (where to write the forecast)")
    out_path = None
    if output is not None:
        fmt = output_format(output, fmt)
        out_path = check_output(output, fmt, inputs=(mine_spec, hydrograph_csv))

    # 2. the mine
    mine, warns = _load_mine(mine_spec)
    if out_path is not None:
        refuse_input_files(out_path, mine)
    for w in warns:
        click.echo(f"warning: {w}", err=True)

    # 3. the scenario and the model
    inrushes = build_inrushes(mine, node=inrush_node, rate=rate, decay=tau, ramp=ramp_s,
                              hydrograph_csv=hydrograph_csv, stop=stop_s, spec=mine_spec)
    for n in nodes:
        _node_check(mine, n, "--node", mine_spec)
    from floodnet.model import FloodModel, Scenario, Settings, SolverError

    from .hybrid import CouplingError

    settings = Settings(advection=(scheme == "saint-venant"), **({"dx": float(dx)} if dx is not None else {}))
    scenario = Scenario(duration=dur, report_interval=rep, inrushes=inrushes, start_time=start_iso,
                        arrival_depth=float(arrival_depth), impassable_depth=float(impassable_depth),
                        impassable_depth_velocity=float(impassable_dv), pumps=not no_pumps)
    model, patch_notes = _build_model(mine, scenario, settings, patches, backend, detail, quiet)

    writer = None
    if out_path is not None:
        from .writers import CSVWriter, NetCDFWriter

        meta = {**model.scenario_dict(), "patches": patches.strip(), "backend": backend, "source": mine.source}
        kw = dict(scheme=settings.scheme, scenario=meta, version=_version(), start_time=start_iso,
                  arrival_depth=arrival_depth, impassable_depth=impassable_depth,
                  impassable_depth_velocity=impassable_dv)
        writer = (NetCDFWriter(out_path, history=_history(), **kw) if fmt == "netcdf"
                  else CSVWriter(out_path, **kw))

    # 4. the run
    progress = Progress(dur, enabled=not quiet and sys.stderr.isatty())
    wall0 = time.perf_counter()
    try:
        with _interrupts() as intr, (writer if writer is not None else contextlib.nullcontext()):
            # checked before each report's progress line, the last report's included: a signal
            # after that is too late to matter, the file is complete and moved into place
            results = model.run(observers=[writer] if writer is not None else [], progress=intr.checked(progress))
    except (KeyboardInterrupt, _Terminated) as e:
        progress.close()
        what = "terminated" if isinstance(e, _Terminated) else "interrupted"
        click.echo(f"{what} at t = {format_clock(model.time)} of {format_clock(dur)} (simulated), after "
                   f"{time.perf_counter() - wall0:.1f} s; no output written", err=True)
        ctx.exit(128 + signal.SIGTERM if isinstance(e, _Terminated) else 130)
    except CouplingError as e:          # a SolverError of a patch: its own advice
        progress.close()
        raise RunFailed(f"{mine.source}: {e}. Nothing was written.") from e
    except SolverError as e:
        progress.close()
        raise RunFailed(f"{mine.source}: the solver failed: {e}. Nothing was written. Try a smaller --dx or "
                        f"--scheme local-inertial, and check the mine there with 'mineflood info'") from e
    finally:
        progress.close()
    if render_dir is not None:
        from .hybrid import render_patches
        render_patches(model, render_dir)

    # 5. the summary
    d = forecast_summary(model, results, extra_nodes=nodes, output=out_path, fmt=fmt,
                         warnings=[*warns, *results.summary.extra.get("warnings", [])])
    if patch_notes is not None:
        d["patches"] = {"asked": patches.strip(), "chosen": patch_notes["chosen"], "left_out": patch_notes["notes"],
                        "runs": results.summary.extra.get("patches", []),
                        "sph_wall_s": results.summary.extra.get("patch_wall_s", 0.0),
                        "budget_s": detail.get("budget", 600.0)}
    if as_json:
        from .writers._common import jsonable
        click.echo(json.dumps(jsonable(d), indent=2))
    else:
        click.echo(format_summary(d))
