"""Figures of a forecast for rescue planners (PNG, matplotlib's Agg backend).

- :func:`plan_view`: the network in plan, each roadway half coloured by the water arrival
  time at its end node (hours after the inrush); grey where water never arrives; the
  inrush marked; outlets, shaft tops, refuges and named nodes labelled.
- :func:`hydrographs`: water depth and level against time (hours) at chosen nodes
  (default: refuges, the inrush node, the deepest node), with the impassable depth.
- :func:`volumes`: flooded, inflow and outflow volumes against time.
- :func:`profile`: a longitudinal section along a path of nodes: floor, roof (floor +
  roadway height), the water surface at several times and its highest level.

Time axes are in hours after the inrush (minutes when the whole forecast is shorter than
an hour). Every function takes an open :class:`coupling.writers.ncread.ForecastFile` and a PNG path
and returns the path; :func:`plot_all` makes them all from a file name.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")   # files only: never needs a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import colors as mcolors  # noqa: E402
from matplotlib import patheffects  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from mines.model import SAFE_KINDS  # noqa: E402

from .writers.ncread import ForecastFile, ForecastFileError  # noqa: E402

HOUR = 3600.0
NEVER_COLOUR = "#b8b8b8"
DRY_EPS = 0.01          # m: shallower water is not drawn in the profile (a film, not a surface)
MAX_LABELS = 40         # labels beyond this would overprint one another on a plan
_SAFE_STYLE = {"refuge": ("s", "#1a9850", "refuge"), "outlet": ("^", "#1a9850", "outlet / portal"),
               "shaft_top": ("v", "#006837", "shaft top")}
_HALO = [patheffects.withStroke(linewidth=3, foreground="white")]


def _arrival_cmap():
    # Early arrival reads as danger (dark red), late as yellow-orange; the pale end of
    # YlOrRd is cut so that late roadways stay visible on white paper.
    base = plt.get_cmap("YlOrRd_r")
    return mcolors.LinearSegmentedColormap.from_list("arrival", base(np.linspace(0.0, 0.78, 256)))


def _time_unit(ff: ForecastFile) -> tuple[float, str]:
    """(seconds per unit, unit name) for time axes: hours, or minutes for a forecast under an hour."""
    span = float(ff.times[-1] - ff.times[0]) if ff.times.size else 0.0
    return (HOUR, "hours") if span >= HOUR else (60.0, "minutes")


def _hours_label(t_s: float) -> str:
    if t_s < HOUR:
        return f"{t_s / 60.0:.3g} min"
    return f"{t_s / HOUR:.3g} h" if t_s < 10 * HOUR else f"{t_s / HOUR:.0f} h"


def _title(ff: ForecastFile) -> str:
    return str(ff.attrs.get("mine_name") or ff.attrs.get("title") or ff.path.stem)


def _label(ax, x, y, text, colour="black", size=8, dy=6):
    ax.annotate(text, (x, y), xytext=(0, dy), textcoords="offset points", ha="center", va="bottom",
                fontsize=size, color=colour, path_effects=_HALO, zorder=6)


# ======================================================================================
# Plan view
# ======================================================================================
def _plan_figsize(x, y, width=10.0) -> tuple[float, float]:
    """Figure size that fits the network's aspect (equal axes) without big empty bands."""
    dx = float(np.ptp(x)) if len(x) else 1.0
    dy = float(np.ptp(y)) if len(y) else 1.0
    ratio = (dy + 0.12 * max(dx, dy)) / (dx + 0.12 * max(dx, dy)) if dx + dy > 0 else 1.0
    # the colour bar takes ~1.3 in of the width; title and labels ~1.2 in of the height
    return width, float(np.clip((width - 1.3) * ratio + 1.2, 4.5, 11.0))


def plan_view(ff: ForecastFile, png, *, label_nodes=(), figsize=None, dpi=120) -> Path:
    """Plan of the network coloured by arrival time (hours); see the module docstring.

    ``figsize`` defaults to 10 in wide and as tall as the network's aspect needs (4.5-11 in).
    """
    for nid in [*label_nodes, *ff.inrush_nodes]:
        ff.node_index(nid)      # an unknown node: ForecastFileError naming it, before drawing
    unit, uname = _time_unit(ff)
    arr_h = ff.arrival_time / unit
    reached = np.isfinite(arr_h)
    horizon_h = float(ff.times[-1]) / unit if ff.times.size else 0.0
    vmax = float(np.nanmax(arr_h)) if reached.any() else max(horizon_h, 1.0)
    vmax = vmax if vmax > 0 else max(horizon_h, 1e-3)
    return plan_map(png, x=ff.node_x, y=ff.node_y, edge_nodes=ff.edge_nodes, node_id=ff.node_id,
                    node_kind=ff.node_kind, values=arr_h, cmap=_arrival_cmap(), norm=mcolors.Normalize(0.0, vmax),
                    colour_label=f"water arrival time ({uname} after the inrush)",
                    never_label=f"water never arrives (to {_hours_label(ff.times[-1])})",
                    title=f"{_title(ff)}: when water arrives", label_nodes=label_nodes,
                    marked_nodes=ff.inrush_nodes, figsize=figsize, dpi=dpi)


def plan_map(png, *, x, y, edge_nodes, node_id, node_kind, values, cmap, norm, colour_label, never_label, title,
             label_nodes=(), marked_nodes=(), marked_label="inrush", label_marked=True, marked_size=260.0,
             figsize=None, dpi=120) -> Path:
    """The network in plan, each roadway half coloured by ``values`` at its end node (NaN:
    grey, ``never_label``), safe places drawn and labelled, ``label_nodes`` circled and
    named, ``marked_nodes`` starred (``marked_label`` in the legend; named when
    ``label_marked``; ``marked_size`` in points^2). Shared by the forecast's arrival map and the
    ensemble's probability map.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    en = np.asarray(edge_nodes).reshape(-1, 2)
    val_n = np.asarray(values, float)
    index = {nid: i for i, nid in enumerate(node_id)}
    figsize = figsize or _plan_figsize(x, y)
    reached = np.isfinite(val_n)

    fig, ax = plt.subplots(figsize=figsize, dpi=dpi, layout="constrained")
    # Each roadway is drawn as two halves, each coloured by its own end node's value.
    a, b = en[:, 0], en[:, 1]
    mx, my = 0.5 * (x[a] + x[b]), 0.5 * (y[a] + y[b])
    seg = np.concatenate([np.stack([np.c_[x[a], y[a]], np.c_[mx, my]], axis=1),
                          np.stack([np.c_[mx, my], np.c_[x[b], y[b]]], axis=1)]) if len(en) else np.zeros((0, 2, 2))
    val = np.concatenate([val_n[a], val_n[b]]) if len(en) else np.zeros(0)
    never = ~np.isfinite(val)
    lw = 2.6 if len(en) < 2000 else 1.2
    if never.any():
        ax.add_collection(LineCollection(seg[never], colors=NEVER_COLOUR, linewidths=lw * 0.6, zorder=1,
                                         capstyle="round"))
    if (~never).any():
        lc = LineCollection(seg[~never], cmap=cmap, norm=norm, linewidths=lw, zorder=2, capstyle="round")
        lc.set_array(val[~never])
        ax.add_collection(lc)
    ms = 14 if len(x) < 2000 else 3
    ax.scatter(x[~reached], y[~reached], s=ms, facecolors="white", edgecolors=NEVER_COLOUR, linewidths=0.8,
               zorder=3)
    ax.scatter(x[reached], y[reached], s=ms, c=val_n[reached], cmap=cmap, norm=norm, edgecolors="black",
               linewidths=0.3, zorder=3)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, shrink=0.85, pad=0.01)
    cb.set_label(colour_label)

    handles = [Line2D([], [], color=NEVER_COLOUR, lw=2, label=never_label)]
    labelled = set()
    n_labels = 0
    for kind, (marker, colour, text) in _SAFE_STYLE.items():
        idx = [i for i, k in enumerate(node_kind) if k == kind]
        if not idx:
            continue
        ax.scatter(x[idx], y[idx], s=70, marker=marker, c=colour, edgecolors="black", linewidths=0.6, zorder=5)
        handles.append(Line2D([], [], ls="", marker=marker, color=colour, markeredgecolor="black", ms=8, label=text))
        for i in idx:
            if n_labels < MAX_LABELS and i not in labelled:
                _label(ax, x[i], y[i], node_id[i], colour="#00441b")
                labelled.add(i)
                n_labels += 1
    for nid in label_nodes:
        i = index[nid]
        if i not in labelled:
            ax.scatter([x[i]], [y[i]], s=40, marker="o", facecolors="none", edgecolors="black", linewidths=1.2,
                       zorder=5)
            _label(ax, x[i], y[i], node_id[i])
            labelled.add(i)
    for nid in marked_nodes:
        i = index[nid]
        ax.scatter([x[i]], [y[i]], s=marked_size, marker="*", c="#2166ac", edgecolors="white", linewidths=1.0,
                   zorder=7)
        if label_marked:
            _label(ax, x[i], y[i], f"{marked_label} {nid}", colour="#2166ac", size=9, dy=9)
    if len(marked_nodes):
        handles.append(Line2D([], [], ls="", marker="*", color="#2166ac", ms=13, label=marked_label))

    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.margins(0.06)
    ax.set_xlabel("easting (m)")
    ax.set_ylabel("northing (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.set_title(title)
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.9)
    return _save(fig, png)


# ======================================================================================
# Hydrographs
# ======================================================================================
def default_hydrograph_nodes(ff: ForecastFile, limit: int = 8) -> list[str]:
    """Refuges, the inrush node(s) and the deepest node (lowest floor), at most ``limit``."""
    out: list[str] = []
    for n in ff.inrush_nodes:
        out.append(n)
    out += [ff.node_id[i] for i, k in enumerate(ff.node_kind) if k == "refuge"]
    if ff.n_nodes:
        out.append(ff.node_id[int(np.argmin(ff.node_z))])
    seen: set[str] = set()
    return [n for n in out if not (n in seen or seen.add(n))][:limit]


def hydrographs(ff: ForecastFile, png, nodes=None, *, figsize=(11.0, 7.0), dpi=120) -> Path:
    """Depth and level against time (hours) at ``nodes`` (default :func:`default_hydrograph_nodes`)."""
    names = list(nodes) if nodes else default_hydrograph_nodes(ff)
    idx = [ff.node_index(n) for n in names]
    unit, uname = _time_unit(ff)
    th = ff.times / unit
    depth = ff.series("water_depth", idx)
    level = ff.series("water_level", idx)
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=figsize, dpi=dpi, layout="constrained")
    colours = plt.get_cmap("tab10")
    for k, (n, i) in enumerate(zip(names, idx)):
        kind = "inrush" if n in ff.inrush_nodes else ff.node_kind[i]
        dry = not np.any(depth[:, k] > DRY_EPS)
        tag = f"{n}\n  {kind}, floor {ff.node_z[i]:.1f} m" + (", dry throughout" if dry else "")
        c = colours(k % 10)
        a1.plot(th, depth[:, k], color=c, lw=1.8, label=tag, ls=":" if dry else "-")
        wet = depth[:, k] > DRY_EPS
        a2.plot(th, np.where(wet, level[:, k], np.nan), color=c, lw=1.8)
        if not dry:     # a dry node's floor would only stretch the axis away from the water
            a2.axhline(ff.node_z[i], color=c, lw=0.8, ls=":")
    thr = ff.impassable_depth
    a1.axhline(thr, color="#b2182b", ls="--", lw=1.2)
    a1.annotate(f"impassable at {thr:g} m", (0.995, thr), xycoords=("axes fraction", "data"), ha="right",
                xytext=(0, 3), textcoords="offset points", color="#b2182b", fontsize=8)
    top = max(thr * 1.25, float(np.nanmax(depth, initial=0.0)) * 1.05)
    a1.set_ylim(0, top)
    a1.set_ylabel("water depth (m)")
    a1.grid(True, lw=0.3)
    a1.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0, frameon=False)
    a1.set_title(f"{_title(ff)}: water at chosen nodes")
    a2.set_ylabel("water level (m above datum)\n(dotted: node floor)")
    a2.set_xlabel(f"time after the inrush ({uname})")
    a2.grid(True, lw=0.3)
    a2.set_xlim(th[0], th[-1] if th[-1] > th[0] else th[0] + 1)
    return _save(fig, png)


# ======================================================================================
# Volumes
# ======================================================================================
def volumes(ff: ForecastFile, png, *, figsize=(10.0, 5.0), dpi=120) -> Path:
    """Flooded, cumulative inflow and outflow volumes against time (hours)."""
    unit, uname = _time_unit(ff)
    th = ff.times / unit
    series = [("inflow_volume", "inflow (cumulative)", "#2166ac", "-"),
              ("flooded_volume", "water in the mine", "#b2182b", "-"),
              ("outflow_volume", "outflow via outlets and pumps (cumulative)", "#1a9850", "--")]
    data = {k: ff.scalar_series(k) for k, *_ in series}
    peak = max((np.nanmax(v) for v in data.values() if np.isfinite(v).any()), default=0.0)
    scale, vunit = (1e3, "thousand m³") if peak >= 1e4 else (1.0, "m³")
    fig, ax = plt.subplots(figsize=figsize, dpi=dpi, layout="constrained")
    for k, label, c, ls in series:
        ax.plot(th, data[k] / scale, color=c, ls=ls, lw=2, label=label)
    ax.set_xlabel(f"time after the inrush ({uname})")
    ax.set_ylabel(f"volume ({vunit})")
    ax.set_ylim(bottom=0)
    ax.set_xlim(th[0], th[-1] if th[-1] > th[0] else th[0] + 1)
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", fontsize=9)
    err = ff.attrs.get("mass_balance_relative_error")
    sub = f" (mass balance error {float(err):.1e})" if err is not None else ""
    ax.set_title(f"{_title(ff)}: flooded volume{sub}")
    return _save(fig, png)


# ======================================================================================
# Longitudinal profile
# ======================================================================================
def _graph(ff: ForecastFile):
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(range(ff.n_nodes))
    for j, (a, b) in enumerate(ff.edge_nodes):
        a, b = int(a), int(b)
        w = float(ff.edge_length[j])
        if not g.has_edge(a, b) or g[a][b]["length"] > w:
            g.add_edge(a, b, length=w, edge=j)
    return g


def expand_path(ff: ForecastFile, waypoints) -> tuple[list[int], list[int]]:
    """Node and edge indices along ``waypoints`` (node ids), joining non-adjacent waypoints
    by the shortest route (by roadway length). Raises ForecastFileError naming the gap."""
    import networkx as nx

    pts = [ff.node_index(n) for n in waypoints]
    if len(pts) < 2:
        raise ForecastFileError(f"{ff.path}: a profile path needs at least two nodes, got {list(waypoints)}")
    g = _graph(ff)
    nodes = [pts[0]]
    for p, q in zip(pts[:-1], pts[1:]):
        try:
            leg = nx.shortest_path(g, p, q, weight="length")
        except nx.NetworkXNoPath:
            raise ForecastFileError(f"{ff.path}: no roadway connects {ff.node_id[p]} and {ff.node_id[q]}") from None
        nodes += leg[1:]
    edges = [g[a][b]["edge"] for a, b in zip(nodes[:-1], nodes[1:])]
    return nodes, edges


def default_profile_path(ff: ForecastFile) -> list[str]:
    """From the inrush node (else the deepest node) to the nearest safe node by roadway length."""
    import networkx as nx

    if ff.n_nodes < 2:
        return list(ff.node_id)
    start = ff.node_index(ff.inrush_nodes[0]) if ff.inrush_nodes else int(np.argmin(ff.node_z))
    g = _graph(ff)
    dist = nx.single_source_dijkstra_path_length(g, start, weight="length")
    safe = [i for i, k in enumerate(ff.node_kind) if k in SAFE_KINDS and i in dist and i != start]
    if not safe:
        far = max(dist, key=dist.get)
        return [ff.node_id[start], ff.node_id[far]] if far != start else list(ff.node_id[:2])
    end = min(safe, key=dist.get)
    return [ff.node_id[start], ff.node_id[end]]


def _profile_times(ff: ForecastFile, times_h) -> list[int]:
    t = ff.times
    if times_h:
        want = [float(h) * HOUR for h in times_h]
    else:
        want = [t[0] + f * (t[-1] - t[0]) for f in (0.25, 0.5, 0.75, 1.0)]
    idx = sorted({int(np.argmin(np.abs(t - w))) for w in want})
    return idx


def profile(ff: ForecastFile, png, path=None, *, times_h=None, figsize=(12.0, 6.5), dpi=120) -> Path:
    """Longitudinal section along ``path`` (node ids; default :func:`default_profile_path`).

    Floor: node floor elevations, straight between nodes. Roof: floor + the roadway's
    clear height. Water: the level at the nodes where water stands (deeper than 1 cm),
    straight between nodes, at several report times (``times_h`` hours; default a
    quarter, half, three quarters and the end of the forecast) and the highest level.
    """
    nodes, edges = expand_path(ff, path or default_profile_path(ff))
    z = ff.node_z[nodes]
    ch = np.concatenate([[0.0], np.cumsum(ff.edge_length[edges])])
    height = ff.edge_height[edges]
    kidx = _profile_times(ff, times_h)
    depth = ff.series("water_depth", nodes)[kidx]
    level = ff.series("water_level", nodes)[kidx]

    fig, ax = plt.subplots(figsize=figsize, dpi=dpi, layout="constrained")
    roof_x, roof_y = [], []
    for k in range(len(edges)):
        h = height[k] if np.isfinite(height[k]) else np.nan
        roof_x += [ch[k], ch[k + 1], np.nan]
        roof_y += [z[k] + h, z[k + 1] + h, np.nan]
    lo = float(np.nanmin(z))
    ax.plot(ch, z, color="#5a4632", lw=2, label="floor", zorder=3)
    ax.plot(roof_x, roof_y, color="#5a4632", lw=1.2, ls="--", label="roof (floor + roadway height)", zorder=3)
    ax.fill_between(ch, z, lo - 0.05 * max(1.0, np.ptp(z)), color="#d9c8a9", zorder=0, lw=0)
    cmap = plt.get_cmap("Blues")
    for n, k in enumerate(kidx):
        wet = depth[n] > DRY_EPS
        surf = np.where(wet, level[n], np.nan)
        c = cmap(0.45 + 0.55 * (n + 1) / len(kidx))
        ax.plot(ch, surf, color=c, lw=2, marker="o", ms=3, label=f"water level at {_hours_label(ff.times[k])}",
                zorder=4)
        if n == len(kidx) - 1:
            # Water fills each roadway up to its own roof; a level above it is a pressure head.
            # A dry end closes the wedge at its floor.
            labelled = False
            for e in range(len(edges)):
                h = height[e] if np.isfinite(height[e]) else np.inf
                ends = [z[e + m] if not wet[e + m] else min(surf[e + m], z[e + m] + h) for m in (0, 1)]
                if wet[e] or wet[e + 1]:
                    ax.fill_between(ch[e:e + 2], z[e:e + 2], ends, color="#6baed6", alpha=0.4, zorder=2, lw=0,
                                    label=None if labelled else f"water at {_hours_label(ff.times[k])}")
                    labelled = True
    if np.isfinite(ff.max_water_depth[nodes]).any():
        mx = np.where(ff.max_water_depth[nodes] > DRY_EPS, z + ff.max_water_depth[nodes], np.nan)
        ax.plot(ch, mx, color="#08306b", lw=1, ls=":", label="highest level in the forecast", zorder=4)
    never = ~np.isfinite(ff.arrival_time[nodes])
    if never.any():
        ax.plot(ch[never], z[never], ls="", marker="o", mfc="white", mec="#666666", ms=6, zorder=5,
                label="water never arrives")
    # Node names along the top edge, where they cannot collide with the water lines.
    step = max(1, len(nodes) // 30)    # keep them legible on long paths
    top_ax = ax.secondary_xaxis("top")
    top_ax.set_xticks(ch[::step], [ff.node_id[i] for i in nodes[::step]], rotation=90, fontsize=7)
    top_ax.tick_params(length=3)
    ax.set_xlabel("distance along the path (m)")
    ax.set_ylabel("elevation (m above datum)")
    ax.grid(True, lw=0.3)
    ax.set_xlim(ch[0], ch[-1] if ch[-1] > ch[0] else ch[0] + 1)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0, frameon=False)
    ax.set_title(f"{_title(ff)}: profile {ff.node_id[nodes[0]]} → {ff.node_id[nodes[-1]]}\n"
                 "(levels above the roof are pressure heads: the roadway is full)", fontsize=10)
    return _save(fig, png)


def _save(fig, png) -> Path:
    p = Path(png)
    fig.savefig(p)
    plt.close(fig)
    return p


def plot_all(nc_path, out_dir=None, *, nodes=None, path=None, times_h=None, dpi=120) -> list[Path]:
    """All four figures of ``nc_path`` into ``out_dir`` (default: the file's folder) as
    ``<stem>_plan.png``, ``_hydrographs.png``, ``_volumes.png``, ``_profile.png``."""
    nc_path = Path(nc_path)
    out = Path(out_dir) if out_dir is not None else nc_path.parent
    # a new folder for the figures is made (after the checks below), one level only: a
    # missing parent is more likely a typing slip than a wish for a tree of folders
    if out.exists() and not out.is_dir():
        raise ForecastFileError(f"{out}: is a file, not a directory for the figures; give a directory")
    if not out.exists() and not out.absolute().parent.is_dir():
        raise ForecastFileError(f"{out}: its parent directory {out.absolute().parent} does not exist; create it "
                                f"first (mkdir -p {out}) or give another directory")
    if not os.access(out if out.exists() else out.absolute().parent, os.W_OK):
        raise ForecastFileError(f"{out}: the directory is not writable")
    stem = nc_path.stem
    with ForecastFile(nc_path) as ff:
        for n in list(nodes or []) + list(path or []):
            ff.node_index(n)      # fail on a bad node before drawing anything
        # ... and on a profile time the forecast does not hold; each time is drawn at its
        # nearest report, so up to half a report interval past either end is that end
        slack = 0.5 * float(ff.times[1] - ff.times[0]) if len(ff.times) > 1 else 0.0
        for h in (times_h or []) if ff.n_edges else []:
            if not (math.isfinite(h) and ff.times[0] - slack <= h * HOUR <= ff.times[-1] + slack):
                raise ForecastFileError(f"{nc_path}: --times {h:g} h is outside the forecast, which covers "
                                        f"{ff.times[0] / HOUR:g} to {ff.times[-1] / HOUR:g} h; give times within it")
        out.mkdir(exist_ok=True)
        made = [plan_view(ff, out / f"{stem}_plan.png", label_nodes=nodes or (), dpi=dpi),
                hydrographs(ff, out / f"{stem}_hydrographs.png", nodes, dpi=dpi),
                volumes(ff, out / f"{stem}_volumes.png", dpi=dpi)]
        if ff.n_edges:
            made.append(profile(ff, out / f"{stem}_profile.png", path, times_h=times_h, dpi=dpi))
    return made


__all__ = ["plan_view", "plan_map", "hydrographs", "volumes", "profile", "plot_all", "expand_path",
           "default_profile_path", "default_hydrograph_nodes", "ForecastFileError"]
