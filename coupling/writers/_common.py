"""Pieces shared by the writers: path checks, temporary names, metadata as JSON, shape checks."""
from __future__ import annotations

import json
import math
import os
import secrets
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

DEFAULT_START = "1970-01-01T00:00:00"


def has_clock(start_iso) -> bool:
    """Whether an inrush start is a clock time: not missing, and not the 1970-01-01 origin
    that stands for a start given none (floodnet's Scenario default, ``DEFAULT_START``)."""
    return bool(start_iso) and not str(start_iso).startswith(DEFAULT_START[:10])


class OutputPathError(OSError, ValueError):
    """The output path cannot be written. The message names the path and the fix.

    Both an ``OSError`` and a ``ValueError`` (like :class:`io.UnsupportedOperation`) so
    that a CLI catching either shows it as bad input (exit status 2).
    """


def check_output_path(path: str | os.PathLike, *, kind: str = "file", inputs=()) -> Path:
    """Check early that ``path`` can be created atomically; return it as an absolute Path.

    The temporary is written next to the target (same directory, hence same file system,
    so that :func:`os.replace` is atomic), so the directory must exist and take a new
    file: one is created there and removed (permission bits alone say nothing for root,
    nor for /proc). ``kind`` is ``"file"`` or ``"dir"`` (what the target will be).
    ``inputs``: files the run reads; the output may not be one of them.
    """
    p = Path(os.fspath(path)).expanduser()
    if str(p) == "" or p.name in ("", ".", ".."):
        raise OutputPathError(f"{path!s}: not a usable output {kind} name; give a name such as "
                              f"{'out.nc' if kind == 'file' else 'out_folder'}")
    p = p.absolute()
    parent = p.parent
    if not parent.exists():
        raise OutputPathError(f"{p}: the directory {parent} does not exist; create it first "
                              f"(mkdir -p {parent}) or write elsewhere")
    if not parent.is_dir():
        raise OutputPathError(f"{p}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{p}: the directory {parent} is not writable; choose another output path")
    probe = temp_sibling(p, ".probe")
    try:
        os.close(os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
    except OSError as e:
        raise OutputPathError(f"{p}: cannot create a file in {parent} ({e.strerror}); choose another output "
                              f"path") from None
    try:
        os.unlink(probe)
    except OSError as e:
        # the temporary could not be renamed over the target either (an append-only folder)
        raise OutputPathError(f"{p}: a file created in {parent} cannot be removed again ({e.strerror}), so the "
                              f"output cannot be written atomically there; choose another output path") from None
    # before the kind checks: an input file named as a CSV folder must not be called
    # something to "remove"
    refuse_inputs(p, inputs)
    if kind == "file" and p.is_dir():
        raise OutputPathError(f"{p}: is a directory; give a file name such as "
                              f"{p.parent / (p.stem + '_1' + (p.suffix or '.nc'))}")
    if kind == "dir" and p.exists() and not p.is_dir():
        raise OutputPathError(f"{p}: exists and is not a directory; remove it or choose another name")
    return p


def refuse_inputs(p: Path, inputs) -> None:
    """Raise OutputPathError when the output ``p`` is one of the files ``inputs`` (paths;
    None entries are skipped): writing there would destroy what the run reads."""
    for src in inputs:
        if src is None:
            continue
        try:
            same = p.exists() and Path(src).is_file() and os.path.samefile(p, src)
        except OSError:
            same = False
        if same:
            raise OutputPathError(f"{p}: is the input file {src}; writing there would destroy it. Give another "
                                  f"output name")


def temp_sibling(target: Path, suffix: str = "") -> Path:
    """A fresh hidden name in ``target``'s directory (``.NAME.tmp-PID-RANDOM``)."""
    return target.with_name(f".{target.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}{suffix}")


def fsync_dir(directory: Path) -> None:
    """Make a rename in ``directory`` durable (best effort: not every OS allows it)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def fsync_file(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def jsonable(obj):
    """A copy of ``obj`` that :func:`json.dumps` writes as strict JSON.

    numpy scalars and arrays become numbers and lists; NaN becomes null and +-inf the
    strings "inf"/"-inf" (strict JSON has neither); anything else unknown its ``str``.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if obj is None or isinstance(obj, str):
        return obj
    if hasattr(obj, "to_dict"):
        return jsonable(obj.to_dict())
    return str(obj)


def scenario_json(scenario: dict | None) -> str:
    return json.dumps(jsonable(scenario or {}), sort_keys=True)


def inrush_nodes_of(scenario: dict | None) -> list[str]:
    """Node ids where water breaks in, read from a scenario mapping (no physics: just names).

    Accepts ``{"inrush": "N1"}``, ``{"inrush": {"node": "N1", ...}}``, ``{"inrush": [..]}``
    and ``{"inrushes": [{"node": ...}, ...]}``.
    """
    if not scenario:
        return []
    out: list[str] = []

    def take(item):
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, dict) and isinstance(item.get("node"), str):
            out.append(item["node"])
        elif isinstance(item, (list, tuple)):
            for it in item:
                take(it)

    for key in ("inrush", "inrushes", "inrush_node", "inrush_nodes"):
        if key in scenario:
            take(scenario[key])
    seen = set()
    return [n for n in out if not (n in seen or seen.add(n))]


def cf_time_units(start: str | datetime | None) -> tuple[str, str]:
    """CF time units ``"seconds since YYYY-MM-DD HH:MM:SS"`` and the ISO start.

    ``start`` is an ISO 8601 time (the inrush start); a time with a UTC offset is turned
    into UTC, a naive one is taken as UTC (the CF default). Raises ValueError on junk.
    """
    if start is None:
        start = DEFAULT_START
    if isinstance(start, datetime):
        dt = start
    else:
        try:
            dt = datetime.fromisoformat(str(start).strip())
        except ValueError:
            raise ValueError(f"start time {start!r} is not an ISO 8601 time such as 2026-03-01T06:00:00") from None
    if dt.tzinfo is not None:
        dt = dt.astimezone(timezone.utc).replace(tzinfo=None)
    iso = dt.isoformat(sep=" ", timespec="seconds" if dt.microsecond == 0 else "microseconds")
    return f"seconds since {iso}", dt.isoformat(timespec="seconds" if dt.microsecond == 0 else "microseconds")


def check_mesh(mesh) -> None:
    """Shape checks on a NetworkMesh (the writer's input contract), with clear messages."""
    n = len(mesh.node_id)
    e = len(mesh.edge_id)
    for name in ("node_x", "node_y", "node_z"):
        a = np.asarray(getattr(mesh, name))
        if a.shape != (n,):
            raise ValueError(f"NetworkMesh.{name} has shape {a.shape}, expected ({n},) (one per node)")
    if len(mesh.node_kind) != n:
        raise ValueError(f"NetworkMesh.node_kind has {len(mesh.node_kind)} entries for {n} nodes")
    en = np.asarray(mesh.edge_nodes)
    if en.shape != (e, 2):
        raise ValueError(f"NetworkMesh.edge_nodes has shape {en.shape}, expected ({e}, 2)")
    if e and (en.min() < 0 or en.max() >= n):
        raise ValueError("NetworkMesh.edge_nodes holds a node index outside 0..n_nodes-1 (0-based)")
    for name in ("edge_length", "edge_height", "edge_full_area"):
        a = np.asarray(getattr(mesh, name))
        if a.shape != (e,):
            raise ValueError(f"NetworkMesh.{name} has shape {a.shape}, expected ({e},) (one per edge)")
    if len(set(mesh.node_id)) != n:
        raise ValueError("NetworkMesh.node_id holds duplicate ids")


def check_snapshot(snap, n_nodes: int, n_edges: int, last_time: float | None) -> None:
    for name, size in (("node_depth", n_nodes), ("node_level", n_nodes), ("edge_discharge", n_edges),
                       ("edge_velocity", n_edges), ("edge_depth", n_edges)):
        a = np.asarray(getattr(snap, name))
        if a.shape != (size,):
            raise ValueError(f"Snapshot.{name} at t = {snap.time:g} s has shape {a.shape}, expected ({size},)")
    t = float(snap.time)
    if not math.isfinite(t):
        raise ValueError(f"Snapshot.time {snap.time!r} is not finite")
    if last_time is not None and not t > last_time:
        raise ValueError(f"Snapshot.time {t:g} s does not follow the previous report time {last_time:g} s; "
                         "report times must increase strictly")


def check_summary(summary, n_nodes: int, n_edges: int) -> None:
    for name, size in (("arrival_time", n_nodes), ("impassable_time", n_nodes), ("max_water_depth", n_nodes),
                       ("filled_time", n_edges), ("max_discharge", n_edges)):
        a = np.asarray(getattr(summary, name))
        if a.shape != (size,):
            raise ValueError(f"Summary.{name} has shape {a.shape}, expected ({size},)")


def utc_now_iso() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
