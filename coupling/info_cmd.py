"""``mineflood info MINE``: what a mine holds, whether it is valid, and where water would gather.

The summary is computed once (:func:`mine_summary`) and either printed for a person
(:func:`format_summary`) or written as JSON with the node and roadway lists. Everything
per item is vectorised so a 100,000-roadway mine takes a few seconds.
"""
from __future__ import annotations

import json
import math
import warnings
from collections import Counter

import click
import numpy as np

import mines
from mines import sections
from mines.measures import node_arrays, roadway_lengths, roadway_volume
from mines.model import NODE_KINDS, Mine

LOWEST_SHOWN = 5
COMPONENTS_SHOWN = 10
INRUSH_HORIZON = 24 * 3600.0    # s: inrush volume is reported over the first day


# ----------------------------------------------------------------------- per-item arrays
def component_sizes(mine: Mine, index: dict[str, int]) -> list[tuple[int, str]]:
    """(size, a member) of each connected component through roadways and pumps, largest first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ends = [(index[r.from_node], index[r.to_node]) for r in mine.roadways]
    ends += [(index[p.node], index[p.to_node]) for p in mine.pumps if p.to_node is not None]
    n = len(mine.nodes)
    e = np.array(ends, dtype=np.int64).reshape(-1, 2)
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    count, labels = connected_components(g, directed=False)
    sizes = np.bincount(labels, minlength=count)
    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n))
    order = sorted(range(count), key=lambda c: (-sizes[c], first[c]))
    return [(int(sizes[c]), mine.nodes[first[c]].id) for c in order]


# ----------------------------------------------------------------------- the summary
def pump_summary(p) -> dict:
    heads, flows = p.curve[:, 0], p.curve[:, 1]
    return {"id": p.id, "node": p.node, "to": p.to_node, "max_flow_m3s": float(flows.max()),
            "shutoff_head_m": float(heads[-1]) if flows[-1] == 0.0 else None,
            "on_depth_m": p.on_depth, "off_depth_m": p.off_depth}


def inrush_summary(i) -> dict:
    h = i.hydrograph
    return {"node": i.node, "hydrograph": h.to_dict(), "description": h.describe(),
            "volume_first_day_m3": h.volume(0.0, INRUSH_HORIZON)}


def load_noting_warnings(spec: str) -> tuple[Mine, list[str]]:
    """Load a mine; what a reader warns about (e.g. a SWMM feature approximated) is returned, not printed."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        mine = mines.load(spec)
    noted = []
    for w in caught:
        if issubclass(w.category, UserWarning):
            noted.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return mine, noted


def mine_summary(mine: Mine, report: mines.ValidationReport, read_warnings: list[str] = ()) -> dict:
    """Everything ``info`` reports about a valid mine, as plain JSON-ready values (SI units).

    ``read_warnings`` are those the file reader gave; they come before the validation warnings.
    """
    index = mine.node_index()
    x, y, z = node_arrays(mine)
    lengths = roadway_lengths(mine, index)
    volume = roadway_volume(mine, index)
    kinds = Counter(n.kind for n in mine.nodes)
    shapes = Counter(r.section.shape for r in mine.roadways)
    order = np.lexsort((np.arange(len(z)), z))[:LOWEST_SHOWN]
    comps = component_sizes(mine, index)
    return {
        "name": mine.name,
        "description": mine.description,
        "source": mine.source,
        "crs": mine.crs,
        "node_count": len(mine.nodes),
        "nodes_by_kind": {k: kinds[k] for k in NODE_KINDS if kinds[k]},
        "roadway_count": len(mine.roadways),
        "roadways_by_shape": {s: shapes[s] for s in sections.SHAPE_CODES if shapes[s]},
        "total_length_m": float(lengths.sum()),
        "total_volume_m3": volume,
        "elevation_min_m": float(z.min()),
        "elevation_max_m": float(z.max()),
        "lowest_nodes": [{"id": mine.nodes[k].id, "kind": mine.nodes[k].kind, "z": float(z[k])} for k in order],
        "components": {"count": len(comps), "sizes": [s for s, _ in comps]},
        "pumps": [pump_summary(p) for p in mine.pumps],
        "inrushes": [inrush_summary(i) for i in mine.inrushes],
        "warnings": [*read_warnings, *report.warnings],
    }


def mine_items(mine: Mine) -> dict:
    """The node and roadway lists of ``info --json``."""
    index = mine.node_index()
    lengths = roadway_lengths(mine, index).tolist()
    nodes = [{"id": n.id, "kind": n.kind, "x": n.x, "y": n.y, "z": n.z} for n in mine.nodes]
    roads = [{"id": r.id, "from": r.from_node, "to": r.to_node, "shape": r.section.shape,
              "width": r.section.width, "height": r.section.height, "length": length}
             for r, length in zip(mine.roadways, lengths)]
    return {"nodes": nodes, "roadways": roads}


# ----------------------------------------------------------------------- text
def _counts(d: dict) -> str:
    return ", ".join(f"{v} {k}" for k, v in d.items()) or "none"


def _pump_line(p: dict) -> str:
    to = f"to {p['to']}" if p["to"] else "out of the mine"
    s = f"{p['id']}: {p['node']} {to}, up to {p['max_flow_m3s']:g} m3/s"
    if p["shutoff_head_m"] is not None:
        s += f", shut-off head {p['shutoff_head_m']:g} m"
    return s + f"; starts at {p['on_depth_m']:g} m depth, stops below {p['off_depth_m']:g} m"


def format_summary(s: dict) -> str:
    """The human-readable summary printed by ``mineflood info``."""
    out = [f"mine {s['name']}" + (f" -- {s['description']}" if s["description"] else "")]

    def row(label: str, text: str):
        out.append(f"  {label:<12}{text}")

    row("source", s["source"] + (f" (CRS {s['crs']})" if s["crs"] else ""))
    row("nodes", f"{s['node_count']}: {_counts(s['nodes_by_kind'])}")
    row("roadways", f"{s['roadway_count']}: {_counts(s['roadways_by_shape'])}")
    row("length", f"{s['total_length_m'] / 1000.0:,.3f} km of roadway")
    row("volume", f"{s['total_volume_m3']:,.0f} m3 when full (length x full cross-section)")
    row("elevation", f"{s['elevation_min_m']:.2f} m to {s['elevation_max_m']:.2f} m (node floors)")
    row("lowest", ", ".join(f"{n['id']} {n['z']:.2f} m" + (f" ({n['kind']})" if n["kind"] != "junction" else "")
                            for n in s["lowest_nodes"]))
    c = s["components"]
    if c["count"] == 1:
        row("connected", f"yes, one component of {c['sizes'][0]} nodes")
    else:
        shown = ", ".join(map(str, c["sizes"][:COMPONENTS_SHOWN])) + (", ..." if c["count"] > COMPONENTS_SHOWN else "")
        row("connected", f"NO: {c['count']} components of {shown} nodes")
    row("pumps", str(len(s["pumps"])) if s["pumps"] else "none")
    out += [f"    {_pump_line(p)}" for p in s["pumps"]]
    row("inrushes", str(len(s["inrushes"])) if s["inrushes"] else "none")
    out += [f"    at {i['node']}: {i['description']} ({i['volume_first_day_m3']:,.0f} m3 in the first 24 h)"
            for i in s["inrushes"]]
    row("warnings", str(len(s["warnings"])) if s["warnings"] else "none")
    out += [f"    - {w}" for w in s["warnings"]]
    return "\n".join(out)


SYNTHETIC_RANGE = (10, 1_000_000)


def builtin_mines() -> list[dict]:
    """The built-in mines: name, roadway count and description each."""
    out = []
    for name in mines.builtin_names():
        m = mines.load(name)
        out.append({"name": name, "roadways": len(m.roadways), "description": m.description})
    return out


def builtin_listing() -> str:
    lines = ["built-in mines:"]
    for b in builtin_mines():
        lines.append(f"  {b['name']:<18}{b['roadways']:>5} roadways  {b['description']}")
    lines.append(f"  {'synthetic:N[:SEED]':<18}{'N':>5} roadways  generated multi-level mine (N from "
                 f"{SYNTHETIC_RANGE[0]} to {SYNTHETIC_RANGE[1]})")
    return "\n".join(lines)


def _json_default(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


def _finite_or_none(d):
    """JSON has no infinity or NaN: write null for them (e.g. a hydrograph that never stops)."""
    if isinstance(d, dict):
        return {k: _finite_or_none(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_finite_or_none(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d


@click.command("info")
@click.argument("mine", required=False, metavar="[MINE]")
@click.option("--json", "as_json", is_flag=True, help="Print the summary, nodes and roadways as JSON.")
@click.option("--list", "list_builtin", is_flag=True, help="List the built-in mines and exit.")
def info(mine: str | None, as_json: bool, list_builtin: bool) -> None:
    """Summarise MINE: counts, lengths, volume, low points, connectivity, pumps, inrushes, warnings.

    MINE is a .toml mine file, a SWMM .inp, a built-in name (see --list) or
    synthetic:N[:SEED]. A mine that fails validation is listed problem by problem
    and the exit status is 2.
    """
    if list_builtin:
        if as_json:
            click.echo(json.dumps({"builtin": builtin_mines(),
                                   "synthetic": {"spec": "synthetic:N[:SEED]", "roadways_min": SYNTHETIC_RANGE[0],
                                                 "roadways_max": SYNTHETIC_RANGE[1]}}))
        else:
            click.echo(builtin_listing())
        return
    if mine is None:
        raise click.UsageError("give a MINE (a .toml or .inp file, a built-in name or synthetic:N[:SEED]), "
                               "or --list to see the built-in mines")
    m, read_warnings = load_noting_warnings(mine)
    report = mines.validate(m)
    if report.errors:
        raise mines.MineValidationError(m.source, report.errors)
    summary = mine_summary(m, report, read_warnings)
    if as_json:
        doc = {**summary, **mine_items(m)}
        click.echo(json.dumps(_finite_or_none(doc), default=_json_default))
    else:
        click.echo(format_summary(summary))
