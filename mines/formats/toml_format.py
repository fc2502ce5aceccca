"""The mineflood mine file: TOML, with optional CSV tables of nodes and roadways.

See ``docs/mine-format.md`` for the full description. Reading uses the standard
library's ``tomllib``; writing uses the small emitter below (values are only strings,
numbers and lists of number pairs, so no general TOML writer is needed).
"""
from __future__ import annotations

import csv
import math
import os
import re
import tomllib
from pathlib import Path

import numpy as np

from ..errors import MineError
from ..model import CrossSection, Hydrograph, Inrush, Mine, Node, Pump, Roadway, StorageCurve, hydrograph_from_spec

ROADWAY_DEFAULTS = {"shape": "arch", "width": 4.0, "height": 3.5, "top_width": None, "manning_n": 0.025,
                    "entry_loss": 0.0, "exit_loss": 0.0, "offset_from": 0.0, "offset_to": 0.0}
NODE_KEYS = {"id", "x", "y", "z", "kind", "storage", "outlet", "level", "area"}
ROADWAY_KEYS = {"id", "from", "to", "length", *ROADWAY_DEFAULTS}
PUMP_KEYS = {"id", "node", "to", "curve", "capacity", "on_depth", "off_depth"}
INRUSH_KEYS = {"node", "kind", "rate", "ramp_time", "tau", "table", "stop_time", "file"}


DOCUMENT_KEYS = {"mine", "defaults", "tables", "node", "roadway", "pump", "inrush"}
MINE_KEYS = {"name", "crs", "description"}
TABLES_KEYS = {"nodes", "roadways"}

_HEADER = re.compile(r"\s*\[\[\s*([A-Za-z0-9_.-]+)\s*\]\]")
_TABLE_HEADER = re.compile(r"\s*\[\s*([A-Za-z0-9_.-]+)\s*\]")
_NAMING_KEY = {"inrush": "node"}   # the key that names an item (``id`` for the others)


def _item_lines(text: str) -> dict[str, list[int]]:
    """For each ``[[name]]`` array of tables, the line of each item in order.

    The line is that of the item's ``id = ...`` (``node = ...`` for an inrush), else
    of its ``[[name]]`` header. Counting items per table (not looking ids up) keeps a
    roadway from being reported at the line of a node with the same id, and gives a
    duplicate its own line rather than the first one's.
    """
    out: dict[str, list[int]] = {}
    current: str | None = None
    for k, line in enumerate(text.splitlines(), start=1):
        m = _HEADER.match(line)
        if m:
            current = m.group(1)
            out.setdefault(current, []).append(k)
            continue
        if _TABLE_HEADER.match(line):
            current = None
            continue
        if current is not None and re.match(rf"\s*{_NAMING_KEY.get(current, 'id')}\s*=", line):
            out[current][-1] = k
    return out


def _line(lines: dict[str, list[int]], table: str, k: int) -> int | None:
    rows = lines.get(table, [])
    return rows[k] if k < len(rows) else None


def _key_line(text: str, key: str) -> int | None:
    """The line where a top-level table or key ``key`` first appears."""
    pat = re.compile(rf"\s*(\[\[?\s*{re.escape(key)}\s*\]\]?|{re.escape(key)}\s*=)")
    for k, line in enumerate(text.splitlines(), start=1):
        if pat.match(line):
            return k
    return None


def _check_document_keys(doc: dict, src: str, text: str):
    """Unknown tables (``[[roadways]]`` for ``[[roadway]]``) would silently drop their items: refuse them."""
    checks = [("", doc, DOCUMENT_KEYS), (" in [mine]", doc.get("mine", {}), MINE_KEYS),
              (" in [tables]", doc.get("tables", {}), TABLES_KEYS)]
    for inside, table, allowed in checks:
        extra = sorted(set(table) - allowed) if isinstance(table, dict) else []
        if extra:
            line = _key_line(text, extra[0])
            where = f"{src}:{line}" if line else src
            raise MineError(f"{where}: unknown {'table or key' if not inside else 'key'} "
                            f"{', '.join(map(repr, extra))}{inside}; allowed: {', '.join(sorted(allowed))}")


def _float(v, where: str, key: str, allow_none=False):
    if v is None:
        if allow_none:
            return None
        raise MineError(f"{where}: '{key}' is missing")
    if isinstance(v, str):
        v = v.strip()
        if v == "" and allow_none:
            return None
    if isinstance(v, bool):   # TOML true/false is not a number (float(True) would be 1)
        raise MineError(f"{where}: '{key}' must be a number, got {str(v).lower()}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        shown = repr(v) if isinstance(v, str) else str(v)   # a TOML date as written, not its repr
        raise MineError(f"{where}: '{key}' must be a number, got {shown}") from None
    return f


def _check_keys(d: dict, allowed: set[str], where: str):
    extra = sorted(set(d) - allowed)
    if extra:
        raise MineError(f"{where}: unknown key{'s' if len(extra) > 1 else ''} {', '.join(map(repr, extra))}; "
                        f"allowed: {', '.join(sorted(allowed))}")


def node_from_dict(d: dict, where: str, line: int | None) -> Node:
    if "id" not in d:
        raise MineError(f"{where}: a node needs an 'id'")
    nid = str(d["id"])
    w = f"{where}: node {nid!r}"
    kind = str(d.get("kind", "junction") or "junction")
    storage = None
    if d.get("storage") is not None:
        st = d["storage"]
        try:
            arr = np.asarray(st, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise ValueError
        except (TypeError, ValueError):
            raise MineError(f"{w}: 'storage' must be a list of [depth_m, area_m2] rows") from None
        storage = StorageCurve(arr[:, 0].copy(), arr[:, 1].copy())
    level = _float(d.get("level"), w, "level", allow_none=True)
    outlet = str(d.get("outlet", "fixed" if level is not None else "free"))
    return Node(id=nid, x=_float(d.get("x"), w, "x"), y=_float(d.get("y"), w, "y"), z=_float(d.get("z"), w, "z"),
                kind=kind, storage=storage, outlet=outlet, fixed_level=level,
                area=_float(d.get("area"), w, "area", allow_none=True), line=line)


def roadway_from_dict(d: dict, defaults: dict, where: str, line: int | None) -> Roadway:
    if "id" not in d:
        raise MineError(f"{where}: a roadway needs an 'id'")
    rid = str(d["id"])
    w = f"{where}: roadway {rid!r}"
    for k in ("from", "to"):
        if not d.get(k):
            raise MineError(f"{w}: needs '{k}' (a node id)")
    v = {**defaults, **{k: val for k, val in d.items() if val is not None and val != ""}}
    sec = CrossSection(shape=str(v["shape"]), width=_float(v["width"], w, "width"),
                       height=_float(v["height"], w, "height"),
                       top_width=_float(v.get("top_width"), w, "top_width", allow_none=True))
    return Roadway(id=rid, from_node=str(d["from"]), to_node=str(d["to"]), section=sec,
                   length=_float(v.get("length"), w, "length", allow_none=True),
                   manning_n=_float(v["manning_n"], w, "manning_n"),
                   entry_loss=_float(v["entry_loss"], w, "entry_loss"),
                   exit_loss=_float(v["exit_loss"], w, "exit_loss"),
                   offset_from=_float(v["offset_from"], w, "offset_from"),
                   offset_to=_float(v["offset_to"], w, "offset_to"), line=line)


def pump_from_dict(d: dict, where: str, line: int | None) -> Pump:
    pid = str(d.get("id", f"pump@{d.get('node')}"))
    w = f"{where}: pump {pid!r}"
    if "node" not in d:
        raise MineError(f"{w}: needs 'node' (the suction node)")
    if "curve" in d and "capacity" in d:
        raise MineError(f"{w}: has both a 'curve' and a 'capacity'; give one of them (a constant capacity is a "
                        f"curve of one row)")
    if "curve" in d:
        try:
            curve = np.asarray(d["curve"], dtype=float)
            if curve.ndim != 2 or curve.shape[1] != 2:
                raise ValueError
        except (TypeError, ValueError):
            raise MineError(f"{w}: 'curve' must be a list of [head_m, flow_m3s] rows") from None
    elif "capacity" in d:
        q = _float(d["capacity"], w, "capacity")
        curve = np.array([[0.0, q]])
    else:
        raise MineError(f"{w}: needs a 'curve' of [head_m, flow_m3s] rows or a constant 'capacity' (m^3/s)")
    return Pump(id=pid, node=str(d["node"]), to_node=(str(d["to"]) if d.get("to") else None), curve=curve,
                on_depth=_float(d.get("on_depth", 0.5), w, "on_depth"),
                off_depth=_float(d.get("off_depth", 0.1), w, "off_depth"), line=line)


def read_hydrograph_csv(path: Path, where: str) -> Hydrograph:
    """A hydrograph table from CSV: columns time_s, rate_m3s (a header row is allowed)."""
    try:
        text = path.read_text(encoding="utf-8-sig")   # -sig: a spreadsheet's "CSV UTF-8" starts with a BOM
    except OSError as e:
        raise MineError(f"{where}: cannot read hydrograph file {str(path)!r}: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise MineError(f"{path}: not a text file (byte {e.start} is not UTF-8); a hydrograph file is CSV text "
                        f"with columns time_s, rate_m3s") from None
    rows = []
    header = False
    for k, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or row[0].strip().startswith("#"):
            continue
        cells = [c.strip() for c in row]
        while cells and not cells[-1]:
            cells.pop()            # a spreadsheet's empty columns after the last value
        if not cells:
            continue
        shown = ",".join(row)
        numbers = [_is_number(c) for c in cells]
        if not rows and not header and not any(numbers):
            header = True          # one header row before the data: names, not numbers
            continue
        if len(cells) != 2 or not all(numbers):
            why = (f"{len(cells)} cells, a row is two: a decimal comma (1,5 for 1.5) splits a number in two, so "
                   f"write decimal points" if len(cells) > 2 and all(numbers) else
                   "a row is two numbers, time in s and rate in m3/s")
            raise MineError(f"{path}:{k}: expected 'time_s, rate_m3s', got {shown!r} ({why})")
        rows.append([float(cells[0]), float(cells[1])])
    return hydrograph_from_spec({"kind": "table", "table": rows}, str(path))


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def inrush_from_dict(d: dict, base: Path, where: str, line: int | None) -> Inrush:
    if "node" not in d:
        raise MineError(f"{where}: an inrush needs 'node'")
    w = f"{where}: inrush at {d['node']!r}"
    # a file is a table hydrograph: kind = "table" beside it agrees, anything else would be ignored
    shape_keys = [k for k in ("kind", "rate", "ramp_time", "tau", "table") if k in d
                  and not (k == "kind" and d[k] == "table")]
    if d.get("file") and shape_keys:
        both = ", ".join(repr(k) for k in shape_keys)
        raise MineError(f"{w}: has a hydrograph 'file' and also {both}; the file is the whole hydrograph, so give "
                        f"either the file or the keys")
    if d.get("file"):
        h = read_hydrograph_csv(base / d["file"], w)
        if d.get("stop_time") is not None:
            h.stop_time = _float(d["stop_time"], w, "stop_time")
    else:
        h = hydrograph_from_spec({k: v for k, v in d.items() if k not in ("node", "file")}, w)
    return Inrush(node=str(d["node"]), hydrograph=h, line=line)


def _read_csv_table(path: Path, required: tuple[str, ...], allowed: set[str]) -> list[tuple[int, dict]]:
    try:
        f = open(path, newline="", encoding="utf-8-sig")
    except OSError as e:
        raise MineError(f"{path}: cannot read table: {e.strerror}") from None
    try:
        with f:
            return _csv_rows(f, path, required, allowed)
    except UnicodeDecodeError as e:
        raise MineError(f"{path}: not a text file (byte {e.start} is not UTF-8); a table is CSV text whose first "
                        f"row names the columns ({', '.join(required)})") from None


def _csv_rows(f, path: Path, required: tuple[str, ...], allowed: set[str]) -> list[tuple[int, dict]]:
    """The rows of a CSV table after its header, each with its line number."""
    rd = csv.DictReader(f)
    if rd.fieldnames is None:
        raise MineError(f"{path}: empty table; the first row must name the columns ({', '.join(required)})")
    cols = [c.strip() for c in rd.fieldnames]
    missing = [c for c in required if c not in cols]
    if missing:
        raise MineError(f"{path}:1: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    extra = [c for c in cols if c not in allowed]
    if extra:
        raise MineError(f"{path}:1: unknown column{'s' if len(extra) > 1 else ''} {', '.join(map(repr, extra))}; "
                        f"allowed: {', '.join(sorted(allowed))}")
    rd.fieldnames = cols
    rows = []
    for row in rd:
        extra = [c for c in row.pop(None, None) or [] if c.strip()]
        if extra:   # csv.DictReader keeps cells beyond the header under the key None; blank ones
            # (a trailing comma from a spreadsheet) say nothing
            raise MineError(f"{path}:{rd.line_num}: {len(extra)} more cell(s) than the {len(cols)} columns "
                            f"named in the first row ({', '.join(extra)}); remove them or name their column")
        rows.append((rd.line_num, {k: (v.strip() if isinstance(v, str) else v) for k, v in row.items()}))
    return rows


def read_mine(path: str | os.PathLike) -> Mine:
    """Read a mine file. Raises MineError naming the file, item and line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise MineError(f"{path}: cannot read the mine file: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise MineError(f"{path}: not a text file (byte {e.start} is not UTF-8); a mine file is TOML text "
                        f"(docs/mine-format.md)") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise MineError(f"{path}: not valid TOML: {e}; fix the syntax there (see https://toml.io)") from None
    _check_document_keys(doc, str(path), text)
    return mine_from_document(doc, path, text)


def mine_from_document(doc: dict, path: Path, text: str = "") -> Mine:
    src = str(path)
    lines = _item_lines(text)

    def at(table: str, k: int) -> tuple[str, int | None]:
        line = _line(lines, table, k)
        return (f"{src}:{line}" if line else src), line

    def item(loc: str, kind: str, d: dict, key: str = "id") -> str:
        return f"{loc}: {kind} {str(d[key])!r}" if key in d else loc
    head = doc.get("mine", {})
    defaults = {**ROADWAY_DEFAULTS, **doc.get("defaults", {})}
    bad = sorted(set(doc.get("defaults", {})) - set(ROADWAY_DEFAULTS))
    if bad:
        raise MineError(f"{src}: [defaults] has unknown key(s) {', '.join(bad)}; allowed: {', '.join(ROADWAY_DEFAULTS)}")
    mine = Mine(name=str(head.get("name", path.stem)), crs=head.get("crs"), source=src,
                description=str(head.get("description", "")), files=[src])
    base = path.parent
    tables = doc.get("tables", {})
    for k, d in enumerate(doc.get("node", [])):
        loc, line = at("node", k)
        _check_keys(d, NODE_KEYS, item(loc, "node", d))
        mine.nodes.append(node_from_dict(d, loc, line))
    if "nodes" in tables:
        tp = base / tables["nodes"]
        mine.files.append(str(tp))
        for ln, row in _read_csv_table(tp, ("id", "x", "y", "z"), NODE_KEYS):
            d = {k: v for k, v in row.items() if v not in (None, "")}
            n = node_from_dict(d, f"{tp}:{ln}", ln)
            n.source_file = str(tp)   # validation messages name the CSV file, not the TOML one
            mine.nodes.append(n)
    for k, d in enumerate(doc.get("roadway", [])):
        loc, line = at("roadway", k)
        _check_keys(d, ROADWAY_KEYS, item(loc, "roadway", d))
        mine.roadways.append(roadway_from_dict(d, defaults, loc, line))
    if "roadways" in tables:
        tp = base / tables["roadways"]
        mine.files.append(str(tp))
        for ln, row in _read_csv_table(tp, ("id", "from", "to"), ROADWAY_KEYS):
            r = roadway_from_dict(row, defaults, f"{tp}:{ln}", ln)
            r.source_file = str(tp)
            mine.roadways.append(r)
    for k, d in enumerate(doc.get("pump", [])):
        loc, line = at("pump", k)
        _check_keys(d, PUMP_KEYS, item(loc, "pump", d))
        mine.pumps.append(pump_from_dict(d, loc, line))
    for k, d in enumerate(doc.get("inrush", [])):
        loc, line = at("inrush", k)
        _check_keys(d, INRUSH_KEYS, item(loc, "inrush at", d, "node"))
        mine.inrushes.append(inrush_from_dict(d, base, loc, line))
        if d.get("file"):
            mine.files.append(str(base / d["file"]))
    return mine


# ---------------------------------------------------------------------------- writing
def _val(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    raise TypeError(v)


def _table(name: str, d: dict) -> str:
    body = "\n".join(f"{k} = {_val(v)}" for k, v in d.items() if v is not None)
    return f"[[{name}]]\n{body}\n"


def node_to_dict(n: Node) -> dict:
    d = {"id": n.id, "x": n.x, "y": n.y, "z": n.z, "kind": n.kind}
    if n.storage is not None:
        d["storage"] = [[float(a), float(b)] for a, b in zip(n.storage.depth, n.storage.area)]
    if n.kind == "outlet":
        d["outlet"] = n.outlet
        if n.outlet == "fixed":
            d["level"] = n.fixed_level
    if n.area is not None:
        d["area"] = n.area
    return d


def roadway_to_dict(r: Roadway) -> dict:
    d = {"id": r.id, "from": r.from_node, "to": r.to_node, "shape": r.section.shape,
         "width": r.section.width, "height": r.section.height, "top_width": r.section.top_width,
         "length": r.length, "manning_n": r.manning_n}
    for k in ("entry_loss", "exit_loss", "offset_from", "offset_to"):
        if getattr(r, k):
            d[k] = getattr(r, k)
    return d


def _atomic_write(path: Path, text: str):
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")   # what the reader takes, whatever the locale
    os.replace(tmp, path)


def write_mine(mine: Mine, path: str | os.PathLike, csv_tables: bool | None = None) -> None:
    """Write a mine file; with ``csv_tables`` (default: over 500 roadways) nodes and
    roadways go to ``<stem>_nodes.csv`` and ``<stem>_roadways.csv`` beside it."""
    path = Path(path)
    if csv_tables is None:
        csv_tables = len(mine.roadways) > 500
    out = ["[mine]", f"name = {_val(mine.name)}"]
    if mine.description:
        out.append(f"description = {_val(mine.description)}")
    if mine.crs:
        out.append(f"crs = {_val(mine.crs)}")
    out.append("")
    special = [n for n in mine.nodes if n.storage is not None or n.kind == "outlet"]
    if csv_tables:
        nodes_csv = path.with_name(path.stem + "_nodes.csv")
        roads_csv = path.with_name(path.stem + "_roadways.csv")
        out += ["[tables]", f"nodes = {_val(nodes_csv.name)}", f"roadways = {_val(roads_csv.name)}", ""]
        plain = [n for n in mine.nodes if n not in special]
        import io

        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(["id", "x", "y", "z", "kind", "area"])
        for n in plain:
            wr.writerow([n.id, repr(float(n.x)), repr(float(n.y)), repr(float(n.z)), n.kind,
                         "" if n.area is None else repr(float(n.area))])
        _atomic_write(nodes_csv, buf.getvalue())
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        cols = ["id", "from", "to", "shape", "width", "height", "top_width", "length", "manning_n",
                "entry_loss", "exit_loss", "offset_from", "offset_to"]
        wr.writerow(cols)
        for r in mine.roadways:
            d = roadway_to_dict(r)
            # repr(float(..)): a numpy float's own repr is 'np.float64(..)', not a number
            wr.writerow(["" if d.get(c) is None else (repr(float(d[c])) if isinstance(d[c], float) else d[c])
                         for c in cols])
        _atomic_write(roads_csv, buf.getvalue())
        out += [_table("node", node_to_dict(n)) for n in special]
    else:
        out += [_table("node", node_to_dict(n)) for n in mine.nodes]
        out += [_table("roadway", roadway_to_dict(r)) for r in mine.roadways]
    for p in mine.pumps:
        d = {"id": p.id, "node": p.node, "to": p.to_node,
             "curve": [[float(a), float(b)] for a, b in p.curve], "on_depth": p.on_depth, "off_depth": p.off_depth}
        out.append(_table("pump", d))
    for i in mine.inrushes:
        out.append(_table("inrush", {"node": i.node, **i.hydrograph.to_dict()}))
    _atomic_write(path, "\n".join(out) + "\n")
