"""``mineflood ensemble MINE``: many uncertain inrush scenarios on Dask, reduced to flood
probabilities and arrival-time quantiles per node, written as NetCDF on the mine's mesh.

The flow, every check first so that bad input never starts a cluster or leaves a file:

1. options that need no mine (times, thresholds, distributions, output paths);
2. the mine (loaded, validated) and the candidate inrush nodes;
3. the scenarios, all drawn here from the seed (:func:`coupling.ensemble.sample_scenarios`);
4. the run: a LocalCluster on this machine, or ``--scheduler`` for an existing one; results
   reduced as they finish, with a progress bar on a terminal;
5. the file (atomic), the probability map, the summary (text or ``--json``).

See docs/ensemble.md.
"""
from __future__ import annotations

import contextlib
import json
import math
import shlex
import sys
import time
from pathlib import Path

import click
import numpy as np

from floodnet.model import Settings
from mines import MineError

from . import ensemble as E
from .cli_errors import BadInput, RunFailed, describe_failure
from .forecast_cmd import (DEFAULT_DURATION, _duration, _inrush_node_check, _load_mine, _node_check, _positive,
                           _version, default_report_interval, shaft_stations)
from .units import format_clock, format_duration, parse_duration

KEY_PLACES_SHOWN = 30


# ----------------------------------------------------------------------- the spec
def _near(mine, text: str, radius: float, spec: str) -> list[str]:
    """Candidate nodes within ``radius`` m (plan) of ``text``: "X,Y" in the mine's grid, or a node id."""
    parts = text.split(",")
    if len(parts) == 2:
        try:
            x, y = float(parts[0]), float(parts[1])
        except ValueError:
            raise BadInput(f"--near {text}: give a point as X,Y in metres of the mine grid (e.g. --near 1200,-340) "
                           f"or a node id") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise BadInput(f"--near {text}: the point must be finite")
        where = f"({x:g}, {y:g})"
    else:
        _node_check(mine, text, "--near", spec)
        n = mine.node(text)
        x, y, where = n.x, n.y, f"node {text}"
    found = E.nodes_within(mine, x, y, radius)
    if not found:
        near = min(mine.nodes, key=lambda n: math.hypot(n.x - x, n.y - y))
        raise BadInput(f"--near {text} --within {radius:g}: no node lies within {radius:g} m of {where}; the nearest, "
                       f"{near.id}, is {math.hypot(near.x - x, near.y - y):.0f} m away: give a larger --within")
    return found


def candidate_nodes(mine, inrush: tuple[str, ...], near: str | None, within: float | None, spec: str) -> list[str]:
    """--inrush nodes and those --within of --near, in mine order; else the mine file's inrush nodes."""
    if (near is None) != (within is None):
        raise BadInput("--near and --within go together: --near X,Y (or NODE) --within METRES")
    for n in inrush:
        _inrush_node_check(mine, n, spec)
    chosen = set(inrush)
    if near is not None:
        from mines.validate import BOUNDARY_KINDS
        found = _near(mine, near, within, spec)
        # outlets and shaft tops hold no water: an inrush sampled there would leave unseen
        inside = [n for n in found if mine.node(n).kind not in BOUNDARY_KINDS]
        if not inside and not chosen:
            raise BadInput(f"--near {near} --within {within:g}: the nodes there ({', '.join(found)}) are all outlets "
                           f"or shaft tops, where an inrush would leave the mine unseen; give a larger --within "
                           f"or a point inside the mine")
        chosen.update(inside)
    if not chosen:
        chosen = {i.node for i in mine.inrushes}
    if not chosen:
        raise BadInput(f"{mine.source}: no inrush: the mine file has none and none was given; give --inrush NODE "
                       f"(repeatable) or --near X,Y --within METRES")
    return [n.id for n in mine.nodes if n.id in chosen]


def _file_hydrograph(mine, option: str):
    hs = [i.hydrograph for i in mine.inrushes]
    if not hs:
        raise BadInput(f"{mine.source}: the mine file has no inrush to take {option} from; give {option}")
    kinds = {h.kind for h in hs}
    if len(hs) > 1 and len({(h.kind, h.rate, h.tau, h.stop_time) for h in hs}) > 1:
        raise BadInput(f"{mine.source}: the mine file's {len(hs)} inrushes differ; give {option}")
    if kinds - {"constant", "decay"}:
        raise BadInput(f"{mine.source}: the mine file's inrush is a {hs[0].kind} hydrograph; an ensemble samples "
                       f"constant or decaying inflows: give --rate (and --decay)")
    return hs[0]


def build_spec(mine, nodes, rate, decay, stop, pump_failure) -> E.EnsembleSpec:
    """The distributions from the options; what is not given comes from the mine file's inrush."""
    time_dist = dict(parse=parse_duration)
    if rate is not None:
        rate_d = E.parse_distribution(rate, "--rate", example="2")
    else:
        rate_d = E.Distribution("fixed", float(_file_hydrograph(mine, "--rate").rate))
    if decay is not None:
        decay_d = E.parse_distribution(decay, "--decay", never="none", example="8h", **time_dist)
    elif rate is None:
        h = _file_hydrograph(mine, "--decay")
        decay_d = E.Distribution("fixed", float(h.tau) if h.kind == "decay" else math.inf)
    else:
        decay_d = E.Distribution("fixed", math.inf)
    if stop is not None:
        stop_d = E.parse_distribution(stop, "--stop", never="never", example="3h", **time_dist)
    elif rate is None:
        stop_d = E.Distribution("fixed", float(_file_hydrograph(mine, "--stop").stop_time))
    else:
        stop_d = E.Distribution("fixed", math.inf)
    pumps_d = E.parse_distribution(pump_failure, "--pump-failure", never="never", example="2h", **time_dist)
    spec = E.EnsembleSpec(tuple(nodes), rate_d, decay_d, stop_d, pumps_d)
    spec.check(mine)
    return spec


# ----------------------------------------------------------------------- the summary
def _t(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def describe_sample(s: E.Sample, pump_ids, horizon: float) -> str:
    """The scenario in words; a pump failing after the ``horizon`` (s) is not mentioned: it
    runs throughout the forecast."""
    h = s.inrush().hydrograph.describe(format_duration)
    pumps = [f"{p} fails at {format_clock(t)}" for p, t in zip(pump_ids, s.pump_failure) if t < horizon]
    return f"inrush at {s.inrush_node}: {h}" + (f"; {', '.join(pumps)}" if pumps else "")


def ensemble_summary(mine, mesh, spec, setup, samples, result, *, seed, where, wall_s, output, plot) -> dict:
    """Everything the summary says, JSON-ready (SI units; times s since the inrush start, never = null)."""
    from mines import SAFE_KINDS

    pump_ids = [p.id for p in mine.pumps]
    stations = set(shaft_stations(mine))
    idx = {nid: i for i, nid in enumerate(mesh.node_id)}
    key_ids = [nid for nid, k in zip(mesh.node_id, mesh.node_kind) if k in SAFE_KINDS or nid in stations]
    key_ids += [n for n in spec.inrush_nodes if n not in key_ids] if len(spec.inrush_nodes) <= 5 else []
    q = result.quantile
    places = []
    for nid in key_ids:
        i = idx[nid]
        kind = mesh.node_kind[i] if mesh.node_kind[i] in SAFE_KINDS else (
            "shaft_station" if nid in stations else "inrush")
        places.append({"id": nid, "kind": kind, "flood_probability": float(result.flood_probability[-1, i]),
                       "arrival_probability": float(result.arrival_probability[i]),
                       "arrival_p10_s": _t(q[0.1][i]), "arrival_p50_s": _t(q[0.5][i]), "arrival_p90_s": _t(q[0.9][i])})
    places.sort(key=lambda p: (-p["flood_probability"], -p["arrival_probability"], p["id"]))

    def case(k: int) -> dict:
        s = samples[k]
        return {"scenario": k, "description": describe_sample(s, pump_ids, setup.duration),
                "inrush_node": s.inrush_node,
                "rate_m3s": s.rate, "decay_s": _t(s.tau), "stop_s": _t(s.stop_time),
                "pump_failure_s": {p: _t(t) for p, t in zip(pump_ids, s.pump_failure)},
                "nodes_flooded": int(result.scenario_nodes_flooded[k]),
                "flooded_volume_m3": float(result.scenario_flooded_volume[k])}

    vol = result.scenario_flooded_volume
    n = result.n_samples
    return {
        "mine": {"name": mine.name, "source": mine.source, "nodes": len(mesh.node_id), "roadways": len(mesh.edge_id)},
        "ensemble": {"samples": n, "seed": seed, **spec.to_dict(),
                     "descriptions": {"rate": spec.rate.describe(lambda v: f"{v:g} m3/s"),
                                      "decay": spec.decay.describe(_dur_or("none (constant inflow)")),
                                      "stop": spec.stop.describe(_dur_or("never")),
                                      "pump_failure": spec.pump_failure.describe(_dur_or("never"))}},
        "setup": setup.to_dict(), "pumps": pump_ids,
        "key_places": places,
        "nodes_ever_flooded": int((result.flood_probability[-1] > 0).sum()),
        "nodes_flooded_in_half": int((result.flood_probability[-1] >= 0.5).sum()),
        "expected_flooded_volume_m3": float(result.expected_flooded_volume[-1]),
        "flooded_volume_p10_p90_m3": [float(np.quantile(vol, 0.1)), float(np.quantile(vol, 0.9))],
        "most_likely": case(result.most_likely), "worst": case(result.worst),
        "run": {"where": where, "workers": len(result.workers), "worker_addresses": list(result.workers),
                "wall_s": wall_s,
                "scenarios_per_minute": 60.0 * n / wall_s if wall_s > 0 else None,
                "task_wall_s": result.task_wall_s, "steps": result.steps, "solver_warm_in_every_task": result.all_warm},
        "output": str(output) if output else None, "plot": str(plot) if plot else None,
        "warnings": confinement_warnings(result) + surge_warnings(result),
    }


def _which_scenarios(k, n: int) -> str:
    """'in 3 of 200 scenarios (scenario 4, 17, 90)': the first eight named."""
    shown = ", ".join(str(i) for i in k[:8]) + (", ..." if len(k) > 8 else "")
    return f"in {len(k)} of {n} scenarios (scenario {shown})"


def confinement_warnings(result) -> list[str]:
    """What the summary must say when scenarios forced water into a mine full everywhere:
    their levels after that are the slot's (floodnet.model.FloodModel.confinement_warning);
    their flood and arrival times, which come before, stand."""
    if not result.confined:
        return []
    return [f"{_which_scenarios(result.confined, result.n_samples)} the mine, or a closed part of it, was full everywhere "
            f"and water still flowed in faster than it left: their depths after that are not a forecast (a real inrush "
            f"would slow against that pressure), though when each place flooded stands. Run one of them with "
            f"'mineflood forecast' to see when and how high"]


def surge_warnings(result) -> list[str]:
    """What the summary must say when scenarios, not forced into a full mine, raised the
    water's head more than floodnet.model.SURGE_MARGIN_M over the mine's highest roof: the
    depths there are an inflow the roadways cannot carry, or a surge held in the slot,
    not a forecast (FloodModel.surge_warnings, which the forecast's summary gives)."""
    from floodnet.model import SURGE_MARGIN_M
    if not result.surged:
        return []
    return [f"{_which_scenarios(result.surged, result.n_samples)} the water's head somewhere stood more than "
            f"{SURGE_MARGIN_M:g} m over the mine's highest roof: the roadways there ran full, and a head that high is "
            f"what it would take to push an inflow they cannot carry, or a pressure surge held in their small elastic "
            f"storage; no mine's rock and no real inrush hold it, so the depths there are not a forecast. Check the "
            f"inflow's rate and units, and run one of them with 'mineflood forecast' to see where"]


def _dur_or(word: str):
    return lambda v: format_duration(v) if math.isfinite(v) else word


def _clock(x: float | None) -> str:
    return "never" if x is None else format_clock(x)


def format_summary(d: dict) -> str:
    m, e, st = d["mine"], d["ensemble"], d["setup"]
    out = [f"Ensemble for mine {m['name']} ({m['source']}: {m['nodes']} nodes, {m['roadways']} roadways)"]

    def row(label, text):
        out.append(f"  {label:<11} {text}")

    nodes = e["inrush_nodes"]
    row("scenarios", f"{e['samples']} (seed {e['seed']}), {d['run']['where']}")
    listed = ", ".join(nodes) if len(nodes) <= 6 else f"one of {len(nodes)} nodes ({', '.join(nodes[:4])}, ...)"
    row("inrush at", listed + (" (chosen uniformly)" if len(nodes) > 1 else ""))
    ds = e["descriptions"]
    row("rate", ds["rate"])
    row("decay", ds["decay"])
    row("inflow stop", ds["stop"])
    row("pumps fail", (ds["pump_failure"] + " (each pump)") if d["pumps"] else "(the mine has no pumps)")
    row("simulated", f"{format_duration(st['duration_s'])}, reported every {format_duration(st['report_interval_s'])}; "
                     f"flooded = depth >= {st['flood_depth_m']:g} m, water arrives at {st['arrival_depth_m']:g} m")
    out.append("")
    places = d["key_places"][:KEY_PLACES_SHOWN]
    out.append(f"Key places, most likely flooded first; P(flooded) by {format_clock(st['duration_s'])}, first water "
               f"P10 / P50 / P90 (h:mm:ss after the inrush start)")
    if places:
        w = max(5, *(len(p["id"]) for p in places))
        out.append(f"  {'place':<{w}}  {'kind':<13}  P(flooded)  P(water)  {'P10':>8}  {'P50':>8}  {'P90':>8}")
        for p in places:
            out.append(f"  {p['id']:<{w}}  {p['kind']:<13}  {p['flood_probability']:>10.2f}  "
                       f"{p['arrival_probability']:>8.2f}  {_clock(p['arrival_p10_s']):>8}  "
                       f"{_clock(p['arrival_p50_s']):>8}  {_clock(p['arrival_p90_s']):>8}")
        if len(d["key_places"]) > len(places):
            out.append(f"  ... and {len(d['key_places']) - len(places)} more (every node is in the output file)")
    else:
        out.append("  (the mine has no outlets, shaft tops, shaft stations or refuges)")
    out.append("")
    row("flooded", f"{d['nodes_ever_flooded']} of {m['nodes']} nodes in at least one scenario, "
                   f"{d['nodes_flooded_in_half']} in at least half")
    lo, hi = d["flooded_volume_p10_p90_m3"]
    row("water", f"{d['expected_flooded_volume_m3']:,.0f} m3 in the mine at the end, expected "
                 f"(P10 {lo:,.0f}, P90 {hi:,.0f} m3)")
    for label, key, note in (("most likely", "most_likely", "closest to the nodes flooded in at least half"),
                             ("worst", "worst", "the most nodes flooded")):
        c = d[key]
        row(label, f"scenario {c['scenario']} ({note}): {c['description']}; floods {c['nodes_flooded']} nodes, "
                   f"{c['flooded_volume_m3']:,.0f} m3 at the end")
    for w in d.get("warnings", []):
        row("warning", w)
    r = d["run"]
    spm = r["scenarios_per_minute"]
    row("run", f"{e['samples']} scenarios in {r['wall_s']:.1f} s" + (f" ({spm:,.0f} per minute)" if spm else "")
               + f" on {r['workers']} worker{'s' if r['workers'] != 1 else ''}; {r['steps']:,} solver steps")
    row("output", d["output"] or "none (give -o PATH.nc to keep the probabilities)")
    if d["plot"]:
        row("map", d["plot"])
    return "\n".join(out)


# ----------------------------------------------------------------------- the map
def probability_map(png, mesh, result, spec, flood_depth: float) -> Path:
    """Plan view coloured by the probability of being flooded by the end of the forecast."""
    from matplotlib import colors as mcolors
    import matplotlib.pyplot as plt

    from .plots import plan_map

    p = np.asarray(result.flood_probability[-1], float)
    # Never flooded in any scenario: grey, like never-reached roadways on the arrival map.
    values = np.where(p > 0, p, np.nan)
    cmap = mcolors.LinearSegmentedColormap.from_list("probability", plt.get_cmap("YlOrRd")(np.linspace(0.15, 1, 256)))
    horizon = format_duration(float(result.times[-1]))
    return plan_map(png, x=mesh.node_x, y=mesh.node_y, edge_nodes=mesh.edge_nodes, node_id=mesh.node_id,
                    node_kind=mesh.node_kind, values=values, cmap=cmap, norm=mcolors.Normalize(0.0, 1.0),
                    colour_label=f"probability of being flooded by {horizon} (depth >= {flood_depth:g} m)",
                    never_label=f"flooded in none of the {result.n_samples} scenarios",
                    title=f"{mesh.mine_name or 'mine'}: flood probability over {result.n_samples} scenarios",
                    marked_nodes=list(spec.inrush_nodes), marked_label="possible inrush",
                    label_marked=len(spec.inrush_nodes) <= 3,
                    # many candidates: small stars, so that the roadways between them stay visible
                    marked_size=260.0 if len(spec.inrush_nodes) <= 3 else 70.0)


def check_plot_path(path: str, inputs=()) -> Path:
    """The --plot PNG: writable, and not one of the files the run reads (``inputs``; after
    loading, the mine's tables and hydrograph files too)."""
    from .writers import OutputPathError
    from .writers._common import check_output_path

    if Path(path).suffix.lower() != ".png":
        raise BadInput(f"--plot {path}: the map is a PNG image; give a name ending in .png")
    try:
        return check_output_path(path, kind="file", inputs=inputs)
    except OutputPathError as e:
        raise BadInput(f"--plot {e}") from None


# ----------------------------------------------------------------------- the command
@click.command("ensemble")
@click.argument("mine", metavar="MINE")
@click.option("--samples", type=int, default=100, show_default=True, help="Number of scenarios (>= 1).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the scenario sampling (reproducible), a whole number >= 0.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Address of a running Dask scheduler (tcp://host:8786); default: a local cluster.")
@click.option("--workers", type=int, default=None, metavar="N",
              help="Worker processes of the local cluster (default one per core); not with --scheduler.")
@click.option("--connect-timeout", default="10s", show_default=True, metavar="TIME",
              help="How long to wait for --scheduler to answer.")
@click.option("--duration", default=DEFAULT_DURATION, show_default=True, metavar="TIME",
              help="Simulated time after the inrush starts (the same for every scenario).")
@click.option("--report", default=None, metavar="TIME",
              help="Interval of the probability times (default as for forecast).")
@click.option("--inrush", "inrush_nodes", multiple=True, metavar="NODE",
              help="A candidate inrush node (repeatable); each scenario picks one uniformly.")
@click.option("--near", default=None, metavar="X,Y|NODE",
              help="With --within: every node within a distance of a point is a candidate inrush node.")
@click.option("--within", type=float, default=None, metavar="M", help="Distance (m, in plan) from --near.")
@click.option("--rate", default=None, metavar="SPEC",
              help="Inflow in m3/s: Q, uniform:LO,HI or lognormal:MEDIAN,SIGMA (default: the mine file's).")
@click.option("--decay", default=None, metavar="SPEC",
              help="Decay time constant of Q*exp(-t/tau): TIME, uniform:LO,HI, lognormal:MEDIAN,SIGMA or none.")
@click.option("--stop", default=None, metavar="SPEC",
              help="Inflow duration: TIME, uniform:LO,HI, lognormal:MEDIAN,SIGMA or never.")
@click.option("--pump-failure", default="never", show_default=True, metavar="SPEC",
              help="Each pump's failure time: TIME, uniform:LO,HI, lognormal:MEDIAN,SIGMA or never.")
@click.option("--flood-depth", type=float, default=0.5, show_default=True,
              help="Depth (m) from which a node counts as flooded.")
@click.option("--arrival-depth", type=float, default=0.05, show_default=True,
              help="Depth (m) that counts as water arriving (arrival-time quantiles).")
@click.option("--dx", type=float, default=Settings.dx, show_default=True, help="Cell length along roadways (m).")
@click.option("--scheme", type=click.Choice(["saint-venant", "local-inertial"]), default="saint-venant",
              show_default=True)
@click.option("-o", "--output", default=None, metavar="PATH.nc", help="Write the probabilities (NetCDF) here.")
@click.option("--plot", default=None, metavar="PNG", help="Draw the flood-probability map here.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar (there is none when stderr is not a terminal).")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
def ensemble(mine, samples, seed, scheduler, workers, connect_timeout, duration, report, inrush_nodes, near, within,
             rate, decay, stop, pump_failure, flood_depth, arrival_depth, dx, scheme, output, plot, quiet, as_json):
    """Run many uncertain inrush scenarios of MINE on Dask and write flood probabilities.

    Example: 200 scenarios of an inrush somewhere within 300 m of DH1300E3_1, at a rate
    around 2 m3/s, with the pump failing some time in the first 6 h:

        mineflood ensemble demo --samples 200 --near DH1300E3_1 --within 300 \\
            --rate lognormal:2,0.5 --pump-failure uniform:0,6h -o ens.nc --plot ens.png

    Exit status: 0 done, 1 a scenario failed, 2 bad input, 130 interrupted. See docs/ensemble.md.
    """
    ctx = click.get_current_context()
    # 1. options that need no mine
    if samples < 1:
        raise MineError(f"--samples {samples}: an ensemble needs at least 1 scenario (e.g. --samples 100)")
    if scheduler is not None and workers is not None:
        raise BadInput("--workers sizes the local cluster; with --scheduler the cluster is yours: leave one out")
    if workers is not None and workers < 1:
        raise BadInput(f"--workers {workers}: give at least 1 worker process")
    dur = _duration(duration, "--duration")
    rep = _duration(report, "--report") if report is not None else default_report_interval(dur)
    if rep > dur:
        raise BadInput(f"--report {report}: longer than the duration ({format_duration(dur)}); give a shorter --report")
    timeout = _duration(connect_timeout, "--connect-timeout")
    _positive(flood_depth, "--flood-depth", "metres", "0.5")
    _positive(arrival_depth, "--arrival-depth", "metres", "0.05")
    if arrival_depth > flood_depth:
        raise BadInput(f"--arrival-depth {arrival_depth:g} is deeper than --flood-depth {flood_depth:g}: water must "
                       f"arrive at a place before it can flood it; give --arrival-depth at or below --flood-depth")
    _positive(dx, "--dx", "metres", f"{Settings.dx:g}")
    if within is not None:
        _positive(within, "--within", "metres", "300")
    out_path = None
    if output is not None:
        from .forecast_cmd import check_output
        if Path(output).suffix.lower() != ".nc":
            raise BadInput(f"-o {output}: an ensemble is written as one NetCDF file; give a name ending in .nc")
        out_path = check_output(output, "netcdf", inputs=(mine,))
    plot_path = check_plot_path(plot, inputs=(mine,)) if plot is not None else None

    # 2. the mine and what is uncertain
    the_mine, warns = _load_mine(mine)
    from .forecast_cmd import refuse_input_files
    for p in (out_path, plot_path):
        if p is not None:
            refuse_input_files(p, the_mine)
    for w in warns:
        click.echo(f"warning: {w}", err=True)
    nodes = candidate_nodes(the_mine, tuple(inrush_nodes), near, within, mine)
    spec = build_spec(the_mine, nodes, rate, decay, stop, pump_failure)
    setup = E.RunSetup(duration=dur, report_interval=rep, flood_depth=float(flood_depth),
                       arrival_depth=float(arrival_depth), dx=float(dx), scheme=scheme)

    # 3. the scenarios, and one model to check them against the mine and give the mesh
    drawn = E.sample_scenarios(spec, samples, seed, len(the_mine.pumps))
    from mines.validate import FLOW_LIMIT_M3S
    big = [k for k, s in enumerate(drawn) if not s.rate <= FLOW_LIMIT_M3S]
    if big:
        k = big[0]
        raise BadInput(f"--rate {rate}: scenario {k} draws {drawn[k].rate:g} m3/s ({len(big)} of {len(drawn)} beyond "
                       f"{FLOW_LIMIT_M3S:g} m3/s, the bound of 'mineflood forecast --rate': a unit slip, or a "
                       f"distribution with too wide a tail); give the rate in m3/s")
    mesh = E.build_model(the_mine, drawn[0], setup).mesh()

    # 4. the run
    acc = E.Accumulator(len(drawn), len(mesh.node_id), setup.report_times())
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm
        import shutil
        # a terminal that reports no size (0 x 0, e.g. a fresh pty) would otherwise get no bar at all
        size = shutil.get_terminal_size((100, 24))
        bar = tqdm(total=len(drawn), file=sys.stderr, leave=False, unit="scenario", desc="ensemble",
                   ncols=min(max(size.columns, 60), 160), nrows=max(size.lines, 4))
    wall0 = time.perf_counter()
    try:
        with _client(scheduler, workers, timeout) as (client, where):
            for r in E.run_on_client(client, the_mine, drawn, setup):
                acc.add(r)
                if bar is not None:
                    p = acc.probability_so_far()[-1]
                    bar.set_postfix_str(f"{int((p >= 0.5).sum())} nodes flooded in >= half so far", refresh=False)
                    bar.update(1)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        click.echo(f"interrupted after {acc.n_done} of {len(drawn)} scenarios; no output written", err=True)
        ctx.exit(130)
    except MineError:
        raise
    except Exception as e:  # noqa: BLE001 -- a scenario failed: say which, and how to see it alone
        s = getattr(e, "sample", None)
        if s is None:
            raise
        what = str(e) if isinstance(e, E.ScenarioFailed) else f"scenario {s.index} failed: {describe_failure(e)}"
        raise RunFailed(f"{what} ({describe_sample(s, [p.id for p in the_mine.pumps], dur)}). Nothing was written. "
                        f"Run it alone with 'mineflood forecast {shlex.quote(mine)} --inrush {s.inrush_node} "
                        f"--rate {s.rate:g}"
                        + (f" --decay {s.tau:g}" if math.isfinite(s.tau) else "")
                        + (f" --stop {s.stop_time:g}" if math.isfinite(s.stop_time) else "")
                        + f" --duration {dur:g} --dx {dx:g} --scheme {scheme}' (pump failures aside)") from e
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall0
    result = acc.result()

    # 5. the file, the map, the summary
    if out_path is not None:
        from .writers.ensemble_netcdf import write_ensemble
        write_ensemble(out_path, mesh, result, drawn, pump_ids=[p.id for p in the_mine.pumps], setup=setup,
                       spec=spec, seed=seed, version=_version(), history="mineflood " + shlex.join(sys.argv[1:]))
    if plot_path is not None:
        probability_map(plot_path, mesh, result, spec, setup.flood_depth)
    d = ensemble_summary(the_mine, mesh, spec, setup, drawn, result, seed=seed, where=where, wall_s=wall,
                         output=out_path, plot=plot_path)
    if as_json:
        from .writers._common import jsonable
        click.echo(json.dumps(jsonable(d), indent=2))
    else:
        click.echo(format_summary(d))


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None, timeout: float):
    """(client, where it runs, in words) of --scheduler's cluster or of a new local one; closed on exit."""
    if scheduler is None:
        with E.local_client(workers) as client:
            n = len(client.scheduler_info().get("workers", {}))
            yield client, f"on a local cluster of {n} worker process{'es' if n != 1 else ''}"
        return
    client = E.connect(scheduler, timeout)
    try:
        n = len(client.scheduler_info().get("workers", {}))
        if n == 0:
            raise MineError(f"--scheduler {scheduler}: the scheduler has no workers; start some with "
                            f"'dask worker {scheduler}'")
        yield client, f"on the cluster at {scheduler} ({n} worker{'s' if n != 1 else ''})"
    finally:
        client.close()
