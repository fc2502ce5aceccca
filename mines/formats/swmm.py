"""EPA SWMM 5 input files (``.inp``): import into a :class:`~mines.model.Mine` and export
for a SWMM peer run.

Units: a Mine is SI (m, m^2, m^3/s, s). SWMM files in CMS, LPS or MLD flow units use
metres; files in CFS, GPM or MGD use feet, and every length (ft -> 0.3048 m), area
(ft^2 -> m^2) and flow (-> m^3/s) is converted on import. Manning's n is the same
number in both systems (SWMM applies the 1.486 factor itself). Map coordinates follow
``[MAP] UNITS`` (Feet, Meters, Degrees; None or absent: the file's length unit).

Import mapping (``read_inp``)
-----------------------------
* The file is read as UTF-8 (a byte-order mark is dropped), or else in the Windows code
  page SWMM writes (a warning says so). A section header names the section whose SWMM
  word its name starts with, as SWMM reads it: ``[OPTION]``, ``[JUNCTION]``, ``[XSECT]``
  are ``[OPTIONS]``, ``[JUNCTIONS]``, ``[XSECTIONS]``.
* ``[JUNCTIONS]`` -> kind "junction". Invert elevation -> ``z``. SWMM's max depth,
  surcharge depth and ponded area have no counterpart (mine roadways are closed and
  water stands as high as the heads require) and are dropped. ``write_inp`` keeps the
  kinds SWMM lacks as ``[TAGS]`` ``Node <id> mineflood:<kind>``, read back here: a tagged
  junction is a refuge, a tagged outfall a shaft top, a storage unit tagged storage has
  the rows above its roof dropped, a storage unit tagged junction or refuge a chamber
  (a junction or refuge with the plan ``area`` of its first row).
* ``[OUTFALLS]``: FREE and NORMAL -> outlet "free"; FIXED -> outlet "fixed" at the stage
  elevation; TIDAL and TIMESERIES -> outlet "free" with a warning (mineflood has no
  time-varying outlet level). Flap gates are ignored with a warning.
* ``[STORAGE]`` -> kind "storage" with a :class:`StorageCurve`. TABULAR uses the Storage
  curve; a first row above depth 0 gets a (0, 0) row prepended, which is exactly SWMM's
  own rule (area linear from zero below the first row); above the last row SWMM
  extrapolates linearly, so a row at the node's max depth is appended when the last
  segment slopes. FUNCTIONAL (A = a0 + a1*d^a2), CYLINDRICAL, CONICAL, PARABOLIC and
  PYRAMIDAL are tabulated up to the max depth: exactly (two rows) when the area is
  constant or linear, otherwise on a grid refined until the stored volume at full depth
  matches the closed form to 1e-6.
* ``[CONDUITS]`` + ``[XSECTIONS]`` + ``[LOSSES]`` -> roadways. Length and Manning n are
  kept; offsets become ``offset_from``/``offset_to`` (LINK_OFFSETS ELEVATION is
  converted to heights above the node invert, ``*`` meaning 0; negative offsets become 0
  with a warning, as SWMM itself does). BARRELS n -> n parallel roadways
  (``C1``, ``C1~b2``, ...), which is exact. Average loss K is split half to the entry and
  half to the exit loss (a warning says so).
* Cross-sections: RECT_CLOSED -> rectangle; RECT_OPEN -> rectangle (SWMM's is open-
  topped: mineflood treats it as closed at its height, with the friction of SWMM's
  three-sided channel, geom3 = 0, whatever geom3 says; warning); CIRCULAR -> circle;
  FORCE_MAIN -> circle (same geometry; SWMM's full-pipe Hazen-Williams/Darcy friction is
  replaced by the conduit's Manning n; warning); TRAPEZOIDAL (geom1 height, geom2 bottom
  width, geom3/geom4 side slopes) -> trapezoid with ``top_width = bottom + (s1+s2)*height``
  (exact widths and areas; open-topped in SWMM, closed in mineflood; warning; with
  unequal side slopes the symmetric trapezoid's walls are shorter than SWMM's, so its
  friction is lower: 7 % more full flow for slopes 0 and 4 at height 2, width 3);
  MODBASKETHANDLE whose roof radius is width/2 (or less, which SWMM raises to width/2) ->
  arch, exactly; CUSTOM whose Shape curve has a linear width profile -> trapezoid (or
  rectangle). Every other shape (ellipses, egg, horseshoe, SWMM's ARCH pipe-arch table,
  IRREGULAR, STREET, ...) has no honest equivalent and is refused with a MineError.
* ``[PUMPS]`` + ``[CURVES]`` -> ``Pump(node=inlet, to_node=outlet)``. Pump3 (head vs
  flow) and Pump5 (Pump3 at speed setting 1) map directly to the head/flow curve. Pump1
  (wet-well volume vs flow), Pump2 (stepped depth vs flow) and Pump4 (depth vs flow) do
  not depend on the lift; when all their flows are equal the pump is a constant-rate
  pump and maps exactly to a flat curve out to ``FLAT_CURVE_HEAD``; otherwise it is
  refused. Ideal pumps (curve ``*``) are refused. Startup/shutoff depths ->
  ``on_depth``/``off_depth``. A pump into an outfall tagged ``mineflood:discharge``
  (written by ``write_inp`` for pumps that lift water out of the mine) gets
  ``to_node=None`` and that outfall is dropped; a pump into any other outfall delivers
  there, which takes the water out of the mine (``floodnet`` counts it as outflow).
* ``[INFLOWS]`` (FLOW only) with ``[TIMESERIES]`` -> inrushes: the scaled time series
  becomes a "table" hydrograph (times as decimal hours, H:MM[:SS] or with dates, all
  converted to seconds from the simulation start; SWMM's zero outside the series is
  kept); a baseline becomes a separate "constant" inrush. An inflow at an outfall is left
  out with a warning (its water leaves at once). ``[DWF]`` FLOW without time
  patterns -> a constant inrush. Patterns, external time-series files and negative
  inflows are refused.
* ``[COORDINATES]`` -> x, y (a line for a node the file does not define is skipped with
  a warning, as SWMM skips it). Nodes without coordinates get a seeded
  ``networkx.spring_layout`` position (a warning lists them); conduit lengths still come
  from the file.
* Weirs, orifices, outlets, dividers and street inlets are refused (no counterpart);
  subcatchments/rainfall, RDII, groundwater, controls, ``[FILES]`` USE lines (interface
  inflows and hot-start states are not read: the mine starts dry) and unknown sections
  are ignored with a warning; water quality, evaporation and map decoration are ignored
  silently. A CUSTOM cross-section line of fewer than 6 fields is refused (SWMM refuses
  it too, and reads barrels from field 7).

Every problem is a :class:`~mines.MineError` naming the file, the line, the section and
the item, and saying what to change. Warnings are issued as :class:`SwmmImportWarning`.

Export mapping (``write_inp``)
------------------------------
See :func:`write_inp`.
"""
from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np

from ..errors import MineError
from ..model import CrossSection, Hydrograph, Inrush, Mine, Node, Pump, Roadway, StorageCurve
from .toml_format import _atomic_write

FT = 0.3048                      # m per ft
US_GALLON = 3.785411784e-3       # m^3
FLOW_FACTORS = {                 # m^3/s per file flow unit
    "CMS": 1.0, "LPS": 1.0e-3, "MLD": 1.0e3 / 86400.0,
    "CFS": FT ** 3, "GPM": US_GALLON / 60.0, "MGD": 1.0e6 * US_GALLON / 86400.0,
}
US_FLOW_UNITS = ("CFS", "GPM", "MGD")

#: lift (m) out to which a constant-rate pump's flat head/flow curve is written: beyond
#: any mine's depth, so the pump never reaches the end of its curve.
FLAT_CURVE_HEAD = 1.0e4

TAG_PREFIX = "mineflood:"
DISCHARGE_TAG = TAG_PREFIX + "discharge"
_STEP_EPS = 1.0e-3               # s; width of the ramp that stands for a step in a time series
_MIN_SURFAREA = 12.566 * FT ** 2  # m^2; SWMM's default minimum nodal surface area
_CHAMBER_ROOF = 0.01             # m over which a chamber's area drops to _MIN_SURFAREA at its crown
_DEFAULT_CROWN = 3.0             # m; chamber height when no roadway joins it (floodnet's default)

_REFUSED_SECTIONS = {
    "WEIRS": "weir", "ORIFICES": "orifice", "OUTLETS": "outlet link", "DIVIDERS": "flow divider",
    "INLETS": "street inlet", "INLET_USAGE": "street inlet", "STREETS": "street",
}
# sections whose water would enter the drainage network; the rest of the hydrology
# (gages, subareas, infiltration, LID and aquifer definitions) only feeds these
_HYDROLOGY_SECTIONS = ("SUBCATCHMENTS", "LID_USAGE", "GROUNDWATER", "GWF")
_SILENT_SECTIONS = {"TITLE", "OPTIONS", "REPORT", "FILES", "EVAPORATION", "TEMPERATURE", "ADJUSTMENTS",
                    "RAINGAGES", "SUBAREAS", "INFILTRATION", "LID_CONTROLS", "AQUIFERS", "SNOWPACKS",
                    "POLLUTANTS", "LANDUSES", "COVERAGES", "LOADINGS", "BUILDUP", "WASHOFF", "TREATMENT",
                    "MAP", "POLYGONS", "SYMBOLS", "LABELS", "BACKDROP", "VERTICES", "PROFILES", "TAGS",
                    "PATTERNS", "TRANSECTS", "EVENTS"}
_USED_SECTIONS = {"JUNCTIONS", "OUTFALLS", "STORAGE", "CONDUITS", "XSECTIONS", "LOSSES", "PUMPS", "CURVES",
                  "TIMESERIES", "INFLOWS", "DWF", "COORDINATES"}


# SWMM matches a section header by the start of its name (EPA SWMM 5 text.h, ``ws_*``):
# [OPTION], [JUNCTION] or [XSECT] are its [OPTIONS], [JUNCTIONS] and [XSECTIONS]. Read
# by exact name, an [OPTION] section with FLOW_UNITS CMS was skipped and the file read
# in feet and cubic feet per second.
_SECTION_PREFIXES = {
    "TITLE": "TITLE", "OPTION": "OPTIONS", "FILE": "FILES", "RAINGAGE": "RAINGAGES", "TEMPERATURE": "TEMPERATURE",
    "EVAP": "EVAPORATION", "SUBCATCHMENT": "SUBCATCHMENTS", "SUBAREA": "SUBAREAS", "INFIL": "INFILTRATION",
    "AQUIFER": "AQUIFERS", "GROUNDWATER": "GROUNDWATER", "SNOWPACK": "SNOWPACKS", "JUNC": "JUNCTIONS",
    "OUTFALL": "OUTFALLS", "STORAGE": "STORAGE", "DIVIDER": "DIVIDERS", "CONDUIT": "CONDUITS", "PUMP": "PUMPS",
    "ORIFICE": "ORIFICES", "WEIR": "WEIRS", "OUTLET": "OUTLETS", "XSECT": "XSECTIONS", "TRANSECT": "TRANSECTS",
    "LOSS": "LOSSES", "CONTROL": "CONTROLS", "POLLUT": "POLLUTANTS", "LANDUSE": "LANDUSES", "BUILDUP": "BUILDUP",
    "WASHOFF": "WASHOFF", "COVERAGE": "COVERAGES", "INFLOW": "INFLOWS", "DWF": "DWF", "PATTERN": "PATTERNS",
    "RDII": "RDII", "HYDROGRAPH": "HYDROGRAPHS", "LOADING": "LOADINGS", "TREATMENT": "TREATMENT", "CURVE": "CURVES",
    "TIMESERIES": "TIMESERIES", "REPORT": "REPORT", "MAP": "MAP", "COORDINATE": "COORDINATES",
    "VERTICES": "VERTICES", "POLYGON": "POLYGONS", "SYMBOL": "SYMBOLS", "LABEL": "LABELS", "BACKDROP": "BACKDROP",
    "TAG": "TAGS", "PROFILE": "PROFILES", "LID_CONTROL": "LID_CONTROLS", "LID_USAGE": "LID_USAGE", "GWF": "GWF",
    "ADJUSTMENT": "ADJUSTMENTS", "EVENT": "EVENTS", "STREET": "STREETS", "INLET": "INLETS",
    "INLET_USAGE": "INLET_USAGE",
}


def section_name(header: str) -> str:
    """The section a header names, as SWMM reads it: by the longest SWMM section word
    its name starts with ("OPTION" -> "OPTIONS"); a name no word starts is kept."""
    name = header.strip().upper()
    best = ""
    for prefix in _SECTION_PREFIXES:
        if name.startswith(prefix) and len(prefix) > len(best):
            best = prefix
    return _SECTION_PREFIXES[best] if best else name


class SwmmImportWarning(UserWarning):
    """Something in a SWMM file that mineflood approximates or ignores."""


# =========================================================================== parsing
@dataclass
class _Row:
    line: int
    toks: list[str]


def _tokens(line: str) -> list[str]:
    """Split an .inp line like SWMM: whitespace-separated, "quoted" tokens (``""`` is an
    empty token), everything after ``;`` is a comment."""
    out: list[str] = []
    i, n = 0, len(line)
    while i < n:
        c = line[i]
        if c in " \t\r\n":
            i += 1
        elif c == ";":
            break
        elif c == '"':
            j = line.find('"', i + 1)
            j = n if j < 0 else j
            out.append(line[i + 1:j])
            i = j + 1
        else:
            j = i
            while j < n and line[j] not in ' \t\r\n;"':
                j += 1
            out.append(line[i:j])
            i = j
    return out


def _split_sections(text: str, src: str) -> dict[str, list[_Row]]:
    """Section name (upper case) -> data rows with their line numbers."""
    sections: dict[str, list[_Row]] = {}
    current = None
    for k, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if s.startswith("["):
            end = s.find("]")
            if end < 0:
                raise MineError(f"{src}:{k}: malformed section header {s!r}; write it as [NAME]")
            current = section_name(s[1:end])
            sections.setdefault(current, [])
            continue
        if current == "TITLE":
            # the title is free text: keep each line whole
            if s and not s.startswith(";"):
                sections[current].append(_Row(k, [s]))
            continue
        toks = _tokens(raw)
        if not toks:
            continue
        if current is None:
            raise MineError(f"{src}:{k}: data before the first [SECTION] header: {s!r}; "
                            f"put it under a section such as [OPTIONS] or remove it")
        sections[current].append(_Row(k, toks))
    return sections


#: where each section names an object, by the kind of object: (section, token index, kind).
#: SWMM matches ids without regard to case (its hash tables compare upper-cased names),
#: so a file may declare J1 and route a conduit to j1.
_DECLARED = (("JUNCTIONS", 0, "node"), ("OUTFALLS", 0, "node"), ("STORAGE", 0, "node"), ("DIVIDERS", 0, "node"),
             ("CONDUITS", 0, "link"), ("PUMPS", 0, "link"), ("ORIFICES", 0, "link"), ("WEIRS", 0, "link"),
             ("OUTLETS", 0, "link"), ("CURVES", 0, "curve"), ("TIMESERIES", 0, "series"))
_REFERENCED = (("CONDUITS", 1, "node"), ("CONDUITS", 2, "node"), ("PUMPS", 1, "node"), ("PUMPS", 2, "node"),
               ("PUMPS", 3, "curve"), ("ORIFICES", 1, "node"), ("ORIFICES", 2, "node"), ("WEIRS", 1, "node"),
               ("WEIRS", 2, "node"), ("OUTLETS", 1, "node"), ("OUTLETS", 2, "node"), ("XSECTIONS", 0, "link"),
               ("LOSSES", 0, "link"), ("INFLOWS", 0, "node"), ("INFLOWS", 2, "series"), ("DWF", 0, "node"),
               ("COORDINATES", 0, "node"), ("VERTICES", 0, "link"))


_ASCII_UPPER = str.maketrans("abcdefghijklmnopqrstuvwxyz", "ABCDEFGHIJKLMNOPQRSTUVWXYZ")


def swmm_id_key(item_id: str) -> str:
    """The id as SWMM compares it: a-z upper-cased, nothing else ('é' and 'É', 'ß' and 'SS'
    stay apart, as in SWMM's hash tables)."""
    return item_id.translate(_ASCII_UPPER)


def _canonical_ids(sections: dict[str, list[_Row]], src: str) -> None:
    """Writes every reference to an object with the spelling of its first declaration,
    as SWMM matches them (case-insensitively); the mine keeps the declared spelling.
    Two nodes or links declared with ids that differ only in case are one id to SWMM,
    which refuses the second (ERROR 207), and so does this."""
    spelling: dict[tuple[str, str], tuple[str, str, int]] = {}
    for sec, i, kind in _DECLARED:
        for row in sections.get(sec, []):
            if len(row.toks) <= i:
                continue
            first = spelling.setdefault((kind, swmm_id_key(row.toks[i])), (row.toks[i], sec, row.line))
            if kind in ("node", "link") and first[0] != row.toks[i]:
                raise MineError(f"{src}:{row.line}: [{sec}] {kind} {row.toks[i]!r}: the same id as {first[0]!r} "
                                f"([{first[1]}], line {first[2]}) to SWMM, which ignores case in ids; give each "
                                f"{kind} its own id")
    spelling = {k: v[0] for k, v in spelling.items()}

    def fix(row, i, kind):
        if len(row.toks) > i:
            row.toks[i] = spelling.get((kind, swmm_id_key(row.toks[i])), row.toks[i])

    for sec, i, kind in _DECLARED + _REFERENCED:
        for row in sections.get(sec, []):
            fix(row, i, kind)
    # references whose place depends on a keyword before them
    for row in sections.get("STORAGE", []):
        if len(row.toks) > 5 and row.toks[4].upper() == "TABULAR":
            fix(row, 5, "curve")
    for row in sections.get("OUTFALLS", []):
        if len(row.toks) > 3 and row.toks[2].upper() in ("TIDAL", "TIMESERIES"):
            fix(row, 3, "curve" if row.toks[2].upper() == "TIDAL" else "series")
    for row in sections.get("XSECTIONS", []):
        if len(row.toks) > 3 and row.toks[1].upper() == "CUSTOM":
            fix(row, 3, "curve")
    for row in sections.get("TAGS", []):
        if len(row.toks) > 1 and row.toks[0].upper() in ("NODE", "LINK"):
            fix(row, 1, row.toks[0].lower())


@dataclass
class _Units:
    name: str       # FLOW_UNITS keyword
    length: float   # m per file length unit
    flow: float     # m^3/s per file flow unit

    @property
    def area(self) -> float:
        return self.length ** 2


@dataclass
class _Ctx:
    """What every section reader needs: the file name for messages, units, options."""

    src: str
    sections: dict[str, list[_Row]]
    units: _Units
    elevation_offsets: bool
    start: datetime | None
    notes: dict[str, list[str]] = field(default_factory=dict)

    def where(self, sec: str, row: _Row | None, what: str, item: str | None) -> str:
        loc = f"{self.src}:{row.line}" if row is not None else self.src
        return f"{loc}: [{sec}] {what} {item!r}" if item is not None else f"{loc}: [{sec}]"

    def error(self, sec: str, row: _Row | None, what: str, item: str | None, msg: str) -> MineError:
        return MineError(f"{self.where(sec, row, what, item)}: {msg}")

    def note(self, key: str, item: str):
        """Collect a warning; one warning per kind is issued at the end of the import."""
        self.notes.setdefault(key, []).append(item)

    def num(self, sec: str, row: _Row, what: str, item: str, idx: int, name: str, *,
            default: float | None = None, nonneg: bool = False, positive: bool = False) -> float:
        if idx >= len(row.toks) or row.toks[idx] == "":
            if default is not None:
                return default
            raise self.error(sec, row, what, item, f"the {name} (field {idx + 1}) is missing")
        tok = row.toks[idx]
        try:
            v = float(tok)
        except ValueError:
            raise self.error(sec, row, what, item, f"the {name} (field {idx + 1}) must be a number, "
                                                   f"got {tok!r}") from None
        if not math.isfinite(v):
            raise self.error(sec, row, what, item, f"the {name} must be finite, got {tok!r}")
        if positive and v <= 0.0:
            raise self.error(sec, row, what, item, f"the {name} must be > 0, got {tok!r}")
        if nonneg and v < 0.0:
            raise self.error(sec, row, what, item, f"the {name} must be >= 0, got {tok!r}")
        return v

    def need(self, sec: str, row: _Row, what: str, n: int, fmt: str):
        if len(row.toks) < n:
            item = row.toks[0] if row.toks else None
            raise self.error(sec, row, what, item, f"expected at least {n} fields ({fmt}), "
                                                   f"got {len(row.toks)}: {' '.join(row.toks)!r}")


_NOTE_TEXT = {
    "rect_open": "RECT_OPEN is open-topped in SWMM; mineflood treats it as a closed rectangle of height geom1",
    "trapezoidal": "TRAPEZOIDAL is open-topped in SWMM; mineflood treats it as a closed trapezoid of height geom1",
    "force_main": "FORCE_MAIN becomes a circle; SWMM's full-pipe Hazen-Williams/Darcy friction is replaced "
                  "by the conduit's Manning n",
    "neg_offset": "negative conduit offsets were set to 0 (as SWMM does)",
    "avg_loss": "the average loss coefficient was split half to the entry and half to the exit loss",
    "flap_gate": "flap gates (no backflow) are ignored: mineflood roadways pass flow both ways",
    "seepage": "conduit seepage losses are ignored",
    "culvert": "culvert inlet-control codes are ignored",
    "max_flow": "conduit maximum-flow limits are ignored",
    "init_flow": "initial conduit flows are ignored: mineflood starts dry",
    "init_depth": "initial node depths are ignored: mineflood starts dry",
    "tidal_outfall": "TIDAL/TIMESERIES outfalls are treated as free outlets (no time-varying level)",
    "outfall_gate": "outfall flap gates are ignored",
    "storage_loss": "storage evaporation/exfiltration losses are ignored",
    "pump_curve_end": "SWMM holds the last flow of these pump curves beyond their last head; mineflood "
                      "stops the pump there",
    "pump_no_restart": "these pumps have a shutoff but no startup depth (SWMM never restarts them); "
                       "mineflood restarts them at the shutoff depth",
    "pump_never_on": "these pumps start OFF with no startup depth and never run without [CONTROLS]; left out",
    "inflow_replaced": "a later [INFLOWS] FLOW line for the same node replaces the earlier one (as in SWMM)",
    "routing": "the file's FLOW_ROUTING is not DYNWAVE; mineflood solves the full dynamic equations, "
               "so results will differ from SWMM's run of this file",
    "no_coords": "no [COORDINATES]; placed by a seeded spring layout (conduit lengths come from the file)",
    "degrees": "[MAP] UNITS DEGREES: coordinates projected to metres about their centroid (equirectangular)",
    "hydrology": "surface hydrology (rain gages, subcatchments, LIDs, groundwater) is ignored: its runoff "
                 "does not enter the mine",
    "rdii": "RDII inflows are ignored",
    "controls": "[CONTROLS] rules are ignored (pumps follow their startup/shutoff depths only)",
    "unknown_section": "unknown sections were ignored",
    "trapezoid_slopes": "TRAPEZOIDAL sections with unequal side slopes become the symmetric trapezoid of the "
                        "same widths and areas, whose walls are shorter: less friction (7 % more full flow for "
                        "slopes 0 and 4 at height 2, width 3)",
    "outfall_inflow": "inflows at outfalls were left out: their water leaves the mine at once (in SWMM too)",
    "orphan_coords": "[COORDINATES] lines for nodes the file does not define were skipped, as SWMM does",
    "encoding": "the file is not UTF-8; it was read in the Windows code page SWMM writes (check non-ASCII ids)",
    "use_file": "[FILES] USE lines name SWMM interface files, which mineflood does not read: the inflows of "
                "USE INFLOWS / RUNOFF / RDII / RAINFALL are left out, and a USE HOTSTART state is not taken "
                "(the mine starts dry); give the inflow as [INFLOWS] or with --inrush and --hydrograph",
}


def _emit_notes(ctx: _Ctx):
    for key, items in ctx.notes.items():
        uniq = list(dict.fromkeys(items))
        shown = ", ".join(uniq[:6]) + (f", ... ({len(uniq)} in all)" if len(uniq) > 6 else "")
        warnings.warn(f"{ctx.src}: {_NOTE_TEXT[key]}: {shown}", SwmmImportWarning, stacklevel=3)


# --------------------------------------------------------------------------- options
_MONTHS = {m: k for k, m in enumerate(("JAN", "FEB", "MAR", "APR", "MAY", "JUN", "JUL", "AUG", "SEP", "OCT",
                                       "NOV", "DEC"), start=1)}


def _parse_date(tok: str) -> datetime | None:
    """SWMM dates: M/D/Y (default, also M-D-Y as SWMM reads it), Y-M-D, MMM-DD-YYYY;
    None when ``tok`` is not a date."""
    m = re.fullmatch(r"(\d{1,2})([/-])(\d{1,2})\2(\d{2,4})", tok)
    try:
        if m:
            y = int(m.group(4))
            return datetime(y + 2000 if y < 100 else y, int(m.group(1)), int(m.group(3)))
        m = re.fullmatch(r"(\d{4})-(\d{1,2})-(\d{1,2})", tok)
        if m:
            return datetime(int(m.group(1)), int(m.group(2)), int(m.group(3)))
        m = re.fullmatch(r"([A-Za-z]{3})-(\d{1,2})-(\d{4})", tok)
        if m and m.group(1).upper() in _MONTHS:
            return datetime(int(m.group(3)), _MONTHS[m.group(1).upper()], int(m.group(2)))
    except ValueError:
        return None
    return None


def _parse_hours(tok: str) -> float | None:
    """A time of day or duration: decimal hours or H:MM[:SS] (hours may exceed 24); in hours."""
    try:
        return float(tok)
    except ValueError:
        pass
    m = re.fullmatch(r"(\d+):(\d{1,2})(?::(\d{1,2}(?:\.\d*)?))?", tok)
    if not m:
        return None
    return int(m.group(1)) + int(m.group(2)) / 60.0 + (float(m.group(3)) if m.group(3) else 0.0) / 3600.0


def _read_options(sections: dict[str, list[_Row]], src: str) -> tuple[_Units, bool, datetime | None, str]:
    opts = {}
    for row in sections.get("OPTIONS", []):
        opts[row.toks[0].upper()] = (row, row.toks[1] if len(row.toks) > 1 else "")
    units_name = opts.get("FLOW_UNITS", (None, "CFS"))[1].upper()   # SWMM's default is CFS
    if units_name not in FLOW_FACTORS:
        row = opts["FLOW_UNITS"][0]
        raise MineError(f"{src}:{row.line}: [OPTIONS] FLOW_UNITS {units_name!r}: unknown flow units; "
                        f"use one of {', '.join(FLOW_FACTORS)}")
    units = _Units(units_name, FT if units_name in US_FLOW_UNITS else 1.0, FLOW_FACTORS[units_name])
    offsets = opts.get("LINK_OFFSETS", (None, "DEPTH"))[1].upper()
    if offsets not in ("DEPTH", "ELEVATION"):
        row = opts["LINK_OFFSETS"][0]
        raise MineError(f"{src}:{row.line}: [OPTIONS] LINK_OFFSETS {offsets!r}: use DEPTH or ELEVATION")
    start = None
    if "START_DATE" in opts:
        row, tok = opts["START_DATE"]
        start = _parse_date(tok)
        if start is None:
            raise MineError(f"{src}:{row.line}: [OPTIONS] START_DATE {tok!r}: not a date; write it as MM/DD/YYYY")
        if "START_TIME" in opts:
            row, tok = opts["START_TIME"]
            h = _parse_hours(tok)
            if h is None:
                raise MineError(f"{src}:{row.line}: [OPTIONS] START_TIME {tok!r}: not a time; write it as HH:MM:SS")
            start += timedelta(hours=h)
    routing = opts.get("FLOW_ROUTING", (None, "KINWAVE"))[1].upper()
    return units, offsets == "ELEVATION", start, routing


# ---------------------------------------------------------------------- curves, series
@dataclass
class _Curve:
    name: str
    kind: str                     # upper-case SWMM curve type
    row: _Row                     # first line, for messages
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)


_CURVE_TYPES = ("STORAGE", "SHAPE", "DIVERSION", "TIDAL", "PUMP1", "PUMP2", "PUMP3", "PUMP4", "PUMP5",
                "RATING", "CONTROL", "WEIR")


def _read_curves(ctx: _Ctx) -> dict[str, _Curve]:
    curves: dict[str, _Curve] = {}
    for row in ctx.sections.get("CURVES", []):
        name = row.toks[0]
        first = 1                      # index of the first x value on the line
        has_type = len(row.toks) > 1 and row.toks[1].upper() in _CURVE_TYPES
        if name not in curves:
            if not has_type:
                got = row.toks[1] if len(row.toks) > 1 else "nothing"
                raise ctx.error("CURVES", row, "curve", name,
                                f"the first line of a curve must give its type ({', '.join(_CURVE_TYPES)}), "
                                f"got {got!r}")
            curves[name] = _Curve(name, row.toks[1].upper(), row)
        if has_type:
            first = 2                  # continuation lines may repeat the type word
        n_vals = len(row.toks) - first
        if n_vals % 2:
            raise ctx.error("CURVES", row, "curve", name,
                            f"values must come in x y pairs, got {' '.join(row.toks[first:])!r}")
        c = curves[name]
        for k in range(first, len(row.toks), 2):
            c.x.append(ctx.num("CURVES", row, "curve", name, k, "x value"))
            c.y.append(ctx.num("CURVES", row, "curve", name, k + 1, "y value"))
            if len(c.x) > 1 and c.x[-1] <= c.x[-2]:
                raise ctx.error("CURVES", row, "curve", name,
                                f"x values must increase (got {c.x[-1]:g} after {c.x[-2]:g})")
    return curves


@dataclass
class _Series:
    name: str
    row: _Row
    t: list[float] = field(default_factory=list)   # s from the simulation start
    v: list[float] = field(default_factory=list)
    file: str | None = None


def _read_timeseries(ctx: _Ctx) -> dict[str, _Series]:
    """Time series with times in seconds from the simulation start. Undated times are
    relative to the start (SWMM's rule, START_TIME included); a date on a line applies to
    the following undated lines of the same series, as in SWMM."""
    series: dict[str, _Series] = {}
    last_date: dict[str, datetime] = {}
    for row in ctx.sections.get("TIMESERIES", []):
        name = row.toks[0]
        s = series.setdefault(name, _Series(name, row))
        if len(row.toks) >= 2 and row.toks[1].upper() == "FILE":
            s.file = row.toks[2] if len(row.toks) > 2 else ""
            continue
        k = 1
        while k < len(row.toks):
            d = _parse_date(row.toks[k])
            if d is not None:
                last_date[name] = d
                k += 1
            if k >= len(row.toks):
                raise ctx.error("TIMESERIES", row, "time series", name, "a date must be followed by a time and a value")
            h = _parse_hours(row.toks[k])
            if h is None:
                raise ctx.error("TIMESERIES", row, "time series", name,
                                f"field {k + 1} must be a time (decimal hours or H:MM), got {row.toks[k]!r}")
            if k + 1 >= len(row.toks):
                raise ctx.error("TIMESERIES", row, "time series", name, f"the time {row.toks[k]!r} has no value")
            val = ctx.num("TIMESERIES", row, "time series", name, k + 1, "value")
            if name in last_date:
                if ctx.start is None:
                    raise ctx.error("TIMESERIES", row, "time series", name,
                                    "dated entries need [OPTIONS] START_DATE to know when the simulation starts")
                t = (last_date[name] + timedelta(hours=h) - ctx.start).total_seconds()
            else:
                t = h * 3600.0
            if s.t and t <= s.t[-1]:
                raise ctx.error("TIMESERIES", row, "time series", name,
                                f"times must increase (got {t / 3600:g} h after {s.t[-1] / 3600:g} h from the start)")
            s.t.append(t)
            s.v.append(val)
            k += 2
    return series


# ------------------------------------------------------------------------------ nodes
@dataclass
class _NodeRec:
    node: Node
    sec: str
    row: _Row
    max_depth: float = 0.0        # m, SWMM's max depth (storage tabulation height)
    storage_spec: tuple | None = None  # deferred storage-curve data (needs conduit crowns)


def _node_basics(ctx: _Ctx, sec: str, row: _Row, what: str) -> tuple[str, float]:
    nid = row.toks[0]
    return nid, ctx.num(sec, row, what, nid, 1, "invert elevation") * ctx.units.length


def _read_junctions(ctx: _Ctx) -> list[_NodeRec]:
    out = []
    for row in ctx.sections.get("JUNCTIONS", []):
        ctx.need("JUNCTIONS", row, "junction", 2, "Name Elev MaxDepth InitDepth SurDepth Aponded")
        nid, z = _node_basics(ctx, "JUNCTIONS", row, "junction")
        ymax = ctx.num("JUNCTIONS", row, "junction", nid, 2, "max depth", default=0.0, nonneg=True)
        if ctx.num("JUNCTIONS", row, "junction", nid, 3, "initial depth", default=0.0) > 0:
            ctx.note("init_depth", nid)
        out.append(_NodeRec(Node(nid, 0.0, 0.0, z, "junction", line=row.line), "JUNCTIONS", row,
                            max_depth=ymax * ctx.units.length))
    return out


def _read_outfalls(ctx: _Ctx) -> list[_NodeRec]:
    out = []
    for row in ctx.sections.get("OUTFALLS", []):
        ctx.need("OUTFALLS", row, "outfall", 3, "Name Elev Type [Stage] Gated")
        nid, z = _node_basics(ctx, "OUTFALLS", row, "outfall")
        kind = row.toks[2].upper()
        node = Node(nid, 0.0, 0.0, z, "outlet", outlet="free", line=row.line)
        gate_idx = 3
        if kind == "FIXED":
            node.outlet = "fixed"
            node.fixed_level = ctx.num("OUTFALLS", row, "outfall", nid, 3, "fixed stage elevation") * ctx.units.length
            gate_idx = 4
        elif kind in ("TIDAL", "TIMESERIES"):
            ctx.note("tidal_outfall", nid)
            gate_idx = 4
        elif kind not in ("FREE", "NORMAL"):
            raise ctx.error("OUTFALLS", row, "outfall", nid,
                            f"unknown outfall type {row.toks[2]!r}; use FREE, NORMAL, FIXED, TIDAL or TIMESERIES")
        if len(row.toks) > gate_idx and row.toks[gate_idx].upper() == "YES":
            ctx.note("outfall_gate", nid)
        out.append(_NodeRec(node, "OUTFALLS", row))
    return out


def _read_storage(ctx: _Ctx, curves: dict[str, _Curve]) -> list[_NodeRec]:
    out = []
    fmt = "Name Elev MaxDepth InitDepth Shape Curve|Params SurDepth Fevap"
    for row in ctx.sections.get("STORAGE", []):
        ctx.need("STORAGE", row, "storage unit", 6, fmt)
        nid, z = _node_basics(ctx, "STORAGE", row, "storage unit")
        ymax = ctx.num("STORAGE", row, "storage unit", nid, 2, "max depth", nonneg=True)
        if ctx.num("STORAGE", row, "storage unit", nid, 3, "initial depth", nonneg=True) > 0:
            ctx.note("init_depth", nid)
        shape = row.toks[4].upper()
        if shape == "TABULAR":
            cname = row.toks[5]
            c = curves.get(cname)
            if c is None:
                raise ctx.error("STORAGE", row, "storage unit", nid,
                                f"storage curve {cname!r} is not in [CURVES]; add it (type Storage) or fix the name")
            if c.kind != "STORAGE":
                raise ctx.error("STORAGE", row, "storage unit", nid,
                                f"curve {cname!r} is of type {c.kind}, not Storage")
            spec = ("TABULAR", c)
            n_used = 6
        elif shape in ("FUNCTIONAL", "CYLINDRICAL", "CONICAL", "PARABOLIC", "PARABOLOID", "PYRAMIDAL"):
            # PARABOLIC is SWMM's keyword; PARABOLOID, which SWMM refuses, was this reader's
            shape = "PARABOLIC" if shape == "PARABOLOID" else shape
            ctx.need("STORAGE", row, "storage unit", 8, fmt)
            p = [ctx.num("STORAGE", row, "storage unit", nid, k, f"{shape} parameter {k - 4}") for k in (5, 6, 7)]
            spec = (shape, p)
            n_used = 8
        else:
            raise ctx.error("STORAGE", row, "storage unit", nid,
                            f"unknown storage shape {row.toks[4]!r}; use TABULAR, FUNCTIONAL, CYLINDRICAL, "
                            f"CONICAL, PARABOLIC or PYRAMIDAL")
        extra = [t for t in row.toks[n_used + 1:] if t not in ("", "0", "0.0")]
        if extra:
            ctx.note("storage_loss", nid)
        rec = _NodeRec(Node(nid, 0.0, 0.0, z, "storage", line=row.line), "STORAGE", row,
                       max_depth=ymax * ctx.units.length, storage_spec=spec)
        out.append(rec)
    return out


def _storage_area_fn(ctx: _Ctx, rec: _NodeRec):
    """Area (file units) as a function of depth (file units) for an analytic storage
    shape, using SWMM's own conversion of the shape parameters (node.c)."""
    shape, (p0, p1, p2) = rec.storage_spec
    nid = rec.node.id
    if shape == "FUNCTIONAL":
        a1, a2, a0 = p0, p1, p2
        if a2 < 0 and a1 != 0:
            raise ctx.error("STORAGE", rec.row, "storage unit", nid,
                            f"FUNCTIONAL exponent {a2:g} < 0 gives an infinite area at depth 0; use an exponent >= 0")
        if a0 < 0:
            raise ctx.error("STORAGE", rec.row, "storage unit", nid,
                            "FUNCTIONAL constant (area at depth 0) must be >= 0")
        return (lambda d: a0 + a1 * d ** a2), (a2 in (0.0, 1.0) or a1 == 0.0)
    if p0 <= 0 or p1 <= 0 or p2 < 0 or (shape == "PARABOLIC" and p2 == 0):
        raise ctx.error("STORAGE", rec.row, "storage unit", nid,
                        f"{shape} needs positive length and width and a non-negative third parameter")
    if shape == "CYLINDRICAL":
        a0 = math.pi * p0 * p1 / 4.0
        return (lambda d: a0 + 0.0 * d), True
    if shape == "CONICAL":
        A, B, Z = p0 / 2, p1 / 2, p2
        a0, a1, a2 = math.pi * A * B, 2 * math.pi * B * Z, math.pi * B / A * Z * Z
        return (lambda d: a0 + a1 * d + a2 * d * d), a2 == 0.0
    if shape == "PARABOLIC":
        a1 = math.pi * (p0 / 2) * (p1 / 2) / p2
        return (lambda d: a1 * d), True
    L, W, Z = p0, p1, p2  # PYRAMIDAL
    return (lambda d: L * W + 2 * (L + W) * Z * d + 4 * Z * Z * d * d), Z == 0.0


def _tabulate(fn, linear: bool, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows (depth, area) for a piecewise-linear table of ``fn`` on [0, depth]: two rows
    when the area is linear, else a uniform grid refined until the trapezoidal volume at
    ``depth`` agrees with the finest grid's Richardson estimate to 1e-6."""
    if linear:
        d = np.array([0.0, depth])
        return d, np.array([fn(0.0), fn(depth)])
    prev = None
    for n in (16, 32, 64, 128, 256, 512, 1024, 2048, 4096):
        d = np.linspace(0.0, depth, n + 1)
        a = np.array([fn(x) for x in d])
        v = float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(d)))
        if prev is not None and abs(v - prev) <= 3e-6 * max(abs(v), 1e-300):
            break
        prev = v
    return d, a


def _storage_curve(ctx: _Ctx, rec: _NodeRec, crown: float) -> StorageCurve:
    """The node's StorageCurve in SI; ``crown`` (m) is the highest adjoining conduit crown
    above the invert, used as the tabulation height when SWMM's max depth is 0."""
    L, A = ctx.units.length, ctx.units.area
    height = max(rec.max_depth, crown) / L
    kind = rec.storage_spec[0]
    if kind == "TABULAR":
        c: _Curve = rec.storage_spec[1]
        d, a = list(c.x), list(c.y)
        if len(d) < 1:
            raise ctx.error("STORAGE", rec.row, "storage unit", rec.node.id, f"storage curve {c.name!r} has no rows")
        if d[0] < 0 or any(v < 0 for v in a):
            raise ctx.error("CURVES", c.row, "curve", c.name, "storage depths and areas must be >= 0")
        if d[0] > 0:
            d, a = [0.0] + d, [0.0] + a       # SWMM: area linear from 0 below the first row
        if len(d) == 1:
            d, a = [0.0, max(height, 1.0)], [a[0], a[0]]
        if height > d[-1] and a[-1] != a[-2]:
            # SWMM extrapolates the last segment up to the max depth; mineflood holds the
            # last area, so the extrapolated area becomes a row at the max depth
            slope = (a[-1] - a[-2]) / (d[-1] - d[-2])
            a_top = a[-1] + slope * (height - d[-1])
            d.append(height)
            a.append(max(a_top, 0.0))
        if a[-1] <= 0:
            raise ctx.error("CURVES", c.row, "curve", c.name, "the top area of a storage curve must be > 0")
        return StorageCurve(np.asarray(d) * L, np.asarray(a) * A)
    fn, linear = _storage_area_fn(ctx, rec)
    if height <= 0:
        height = 1.0 / L  # no max depth and no conduit: any height tabulates a constant area
    d, a = _tabulate(fn, linear, height)
    if a[-1] <= 0:
        raise ctx.error("STORAGE", rec.row, "storage unit", rec.node.id, "the storage area is 0 at full depth")
    return StorageCurve(d * L, a * A)


# ------------------------------------------------------------------------------ links
_REFUSED_SHAPES = {
    "FILLED_CIRCULAR": "a circle with a sediment-filled floor",
    "HORIZ_ELLIPSE": "a horizontal ellipse", "VERT_ELLIPSE": "a vertical ellipse",
    "ARCH": "SWMM's corrugated pipe-arch (a tabulated profile, not a rectangle with a semicircular roof)",
    "EGG": "an egg shape", "HORSESHOE": "a horseshoe", "GOTHIC": "a gothic arch", "CATENARY": "a catenary",
    "SEMIELLIPTICAL": "a semi-ellipse", "BASKETHANDLE": "a basket-handle", "SEMICIRCULAR": "a semicircle",
    "RECT_TRIANGULAR": "a rectangle with a V floor", "RECT_ROUND": "a rectangle with a rounded floor",
    "TRIANGULAR": "an open triangle", "PARABOLIC": "an open parabola", "POWER": "an open power-law channel",
    "IRREGULAR": "a natural channel transect", "STREET": "a street", "DUMMY": "a dummy link with no geometry",
}


def _section_from_xsect(ctx: _Ctx, row: _Row, curves: dict[str, _Curve]) -> tuple[CrossSection, int]:
    """(CrossSection in m, barrels) from an [XSECTIONS] row."""
    lid = row.toks[0]
    ctx.need("XSECTIONS", row, "conduit", 3, "Link Shape Geom1 Geom2 Geom3 Geom4 Barrels")
    shape = row.toks[1].upper()
    L = ctx.units.length
    if shape in _REFUSED_SHAPES:
        raise ctx.error("XSECTIONS", row, "conduit", lid,
                        f"shape {shape} ({_REFUSED_SHAPES[shape]}) has no equivalent among mineflood's roadway "
                        f"shapes (rectangle, arch, trapezoid, circle); replace it by RECT_CLOSED, CIRCULAR, "
                        f"TRAPEZOIDAL or MODBASKETHANDLE of similar area and height")
    ctx.need("XSECTIONS", row, "conduit", 6 if shape != "CUSTOM" else 4,
             "Link Shape Geom1 Geom2 Geom3 Geom4 Barrels")
    if shape == "CUSTOM" and len(row.toks) < 6:
        # the manual prints 'Link CUSTOM Geom1 Curve (Barrels)', but SWMM refuses any
        # [XSECTIONS] line of fewer than 6 fields (its error 203) and reads the barrels from
        # field 7; a 5-field line's barrels were read as one here
        raise ctx.error("XSECTIONS", row, "conduit", lid,
                        f"a CUSTOM line with {len(row.toks)} fields: SWMM needs 6 and reads the number of barrels "
                        f"from field 7; write 'Link CUSTOM Geom1 Curve 0 0 Barrels'")
    g1 = ctx.num("XSECTIONS", row, "conduit", lid, 2, "geom1 (full height)", positive=True) * L
    barrels = 1
    if len(row.toks) >= 7 and row.toks[6] != "":
        b = ctx.num("XSECTIONS", row, "conduit", lid, 6, "number of barrels", positive=True)
        if b != int(b):
            raise ctx.error("XSECTIONS", row, "conduit", lid,
                            f"the number of barrels must be a whole number, got {b:g}")
        barrels = int(b)
    if len(row.toks) >= 8 and row.toks[7] not in ("", "0"):
        ctx.note("culvert", lid)
    if shape == "CIRCULAR":
        return CrossSection("circle", g1, g1), barrels
    if shape == "FORCE_MAIN":
        ctx.note("force_main", lid)
        return CrossSection("circle", g1, g1), barrels
    if shape in ("RECT_CLOSED", "RECT_OPEN"):
        w = ctx.num("XSECTIONS", row, "conduit", lid, 3, "geom2 (width)", positive=True) * L
        if shape == "RECT_OPEN":
            ctx.note("rect_open", lid)
        return CrossSection("rectangle", w, g1), barrels
    if shape == "TRAPEZOIDAL":
        b = ctx.num("XSECTIONS", row, "conduit", lid, 3, "geom2 (bottom width)", positive=True) * L
        s1 = ctx.num("XSECTIONS", row, "conduit", lid, 4, "geom3 (left side slope)", nonneg=True)
        s2 = ctx.num("XSECTIONS", row, "conduit", lid, 5, "geom4 (right side slope)", nonneg=True)
        ctx.note("trapezoidal", lid)
        if s1 != s2:
            ctx.note("trapezoid_slopes", f"{lid} ({s1:g}, {s2:g})")
        # width at depth y is b + (s1 + s2) y for any pair of slopes: the symmetric
        # mineflood trapezoid with the same top width has the same widths and areas (and,
        # with unequal slopes, shorter walls: less friction)
        return CrossSection("trapezoid", b, g1, top_width=b + (s1 + s2) * g1), barrels
    if shape == "MODBASKETHANDLE":
        w = ctx.num("XSECTIONS", row, "conduit", lid, 3, "geom2 (width)", positive=True) * L
        r = ctx.num("XSECTIONS", row, "conduit", lid, 4, "geom3 (roof radius)", default=0.0, nonneg=True) * L
        if r > 0.5 * w * (1 + 1e-9):
            raise ctx.error("XSECTIONS", row, "conduit", lid,
                            f"MODBASKETHANDLE with a roof radius {r:g} m larger than half the width ({0.5 * w:g} m) "
                            f"is a flat arch with no mineflood equivalent; use radius = width/2 (a semicircular roof)")
        if g1 < 0.5 * w:
            raise ctx.error("XSECTIONS", row, "conduit", lid,
                            f"MODBASKETHANDLE height {g1:g} m is below the roof radius {0.5 * w:g} m")
        return CrossSection("arch", w, g1), barrels
    if shape == "CUSTOM":
        cname = row.toks[3]
        c = curves.get(cname)
        if c is None or c.kind != "SHAPE":
            raise ctx.error("XSECTIONS", row, "conduit", lid,
                            f"CUSTOM shape curve {cname!r} is not a Shape curve in [CURVES]; add it or fix the name")
        return _custom_section(ctx, row, lid, c, g1), barrels
    raise ctx.error("XSECTIONS", row, "conduit", lid, f"unknown cross-section shape {row.toks[1]!r}")


def _custom_section(ctx: _Ctx, row: _Row, lid: str, c: _Curve, height: float) -> CrossSection:
    """A CUSTOM shape (width/height against depth/height) whose width profile, as SWMM
    completes it (width 0 at depth 0 when the curve starts higher, last width held to the
    top), is linear: a trapezoid, or a rectangle when the width is constant."""
    y = [v for v in c.x if v <= 1.0]          # SWMM stops the shape at depth/height 1
    w = list(c.y[:len(y)])
    if len(y) < len(c.x) and y:
        y.append(1.0)
        w.append(float(np.interp(1.0, c.x, c.y)))
    if y and y[0] > 0:
        y, w = [0.0] + y, [0.0] + w
    if y and y[-1] < 1.0:
        y, w = y + [1.0], w + [w[-1]]
    y, w = np.asarray(y), np.asarray(w)
    if len(y) < 2 or y[0] != 0.0 or np.any(w < 0):
        raise ctx.error("XSECTIONS", row, "conduit", lid, f"Shape curve {c.name!r} is not a valid SWMM shape curve")
    w0, w1 = w[0], np.interp(1.0, y, w)
    lin = w0 + (w1 - w0) * y
    if np.max(np.abs(w - lin)) > 1e-6 * max(w0, w1) or min(w0, w1) <= 0:
        raise ctx.error("XSECTIONS", row, "conduit", lid,
                        f"CUSTOM shape {c.name!r} has a width profile that is not linear (or pinches to zero); "
                        f"mineflood has rectangles, arches, trapezoids and circles only: replace it by the "
                        f"closest of those (e.g. RECT_CLOSED of equal area and height)")
    if abs(w1 - w0) <= 1e-9 * w0:
        return CrossSection("rectangle", w0 * height, height)
    return CrossSection("trapezoid", w0 * height, height, top_width=w1 * height)


@dataclass
class _LinkRec:
    roadways: list[Roadway]
    row: _Row


def _read_conduits(ctx: _Ctx, node_recs: dict[str, _NodeRec], curves: dict[str, _Curve]) -> list[_LinkRec]:
    L = ctx.units.length
    xsects: dict[str, _Row] = {}
    for row in ctx.sections.get("XSECTIONS", []):
        xsects[row.toks[0]] = row
    losses: dict[str, _Row] = {}
    for row in ctx.sections.get("LOSSES", []):
        losses[row.toks[0]] = row
    fmt = "Name FromNode ToNode Length Roughness InOffset OutOffset InitFlow MaxFlow"
    out = []
    conduit_ids = set()
    for row in ctx.sections.get("CONDUITS", []):
        ctx.need("CONDUITS", row, "conduit", 7, fmt)
        cid = row.toks[0]
        if cid in conduit_ids:
            raise ctx.error("CONDUITS", row, "conduit", cid, "duplicate conduit id; give each link its own id")
        conduit_ids.add(cid)
        ends = []
        for idx, end in ((1, "from"), (2, "to")):
            nid = row.toks[idx]
            if nid not in node_recs:
                raise ctx.error("CONDUITS", row, "conduit", cid,
                                f"its {end} node {nid!r} is not defined in [JUNCTIONS], [OUTFALLS] or [STORAGE]; "
                                f"define the node or fix the name")
            ends.append(nid)
        length = ctx.num("CONDUITS", row, "conduit", cid, 3, "length", positive=True) * L
        n = ctx.num("CONDUITS", row, "conduit", cid, 4, "Manning roughness", positive=True)
        offs = []
        for idx, nid in ((5, ends[0]), (6, ends[1])):
            if ctx.elevation_offsets and row.toks[idx] == "*":
                offs.append(0.0)
                continue
            v = ctx.num("CONDUITS", row, "conduit", cid, idx, "offset") * L
            if ctx.elevation_offsets:
                v -= node_recs[nid].node.z
                if -0.001 * FT <= v < 0.0:   # SWMM's MIN_DELTA_Z tolerance
                    v = 0.0
            if v < 0:
                ctx.note("neg_offset", cid)
                v = 0.0
            offs.append(v)
        if ctx.num("CONDUITS", row, "conduit", cid, 7, "initial flow", default=0.0) != 0:
            ctx.note("init_flow", cid)
        if ctx.num("CONDUITS", row, "conduit", cid, 8, "maximum flow", default=0.0) > 0:
            ctx.note("max_flow", cid)
        xrow = xsects.get(cid)
        if xrow is None:
            raise ctx.error("CONDUITS", row, "conduit", cid, "has no [XSECTIONS] entry; add its cross-section")
        section, barrels = _section_from_xsect(ctx, xrow, curves)
        k_in = k_out = 0.0
        lrow = losses.get(cid)
        if lrow is not None:
            ctx.need("LOSSES", lrow, "conduit", 4, "Link Kentry Kexit Kavg FlapGate Seepage")
            k_in = ctx.num("LOSSES", lrow, "conduit", cid, 1, "entry loss", nonneg=True)
            k_out = ctx.num("LOSSES", lrow, "conduit", cid, 2, "exit loss", nonneg=True)
            k_avg = ctx.num("LOSSES", lrow, "conduit", cid, 3, "average loss", nonneg=True)
            if k_avg > 0:
                ctx.note("avg_loss", cid)
                k_in += 0.5 * k_avg
                k_out += 0.5 * k_avg
            if len(lrow.toks) > 4 and lrow.toks[4].upper() == "YES":
                ctx.note("flap_gate", cid)
            if ctx.num("LOSSES", lrow, "conduit", cid, 5, "seepage rate", default=0.0) > 0:
                ctx.note("seepage", cid)
        roads = [Roadway(cid if b == 0 else f"{cid}~b{b + 1}", ends[0], ends[1], section, length=length,
                         manning_n=n, entry_loss=k_in, exit_loss=k_out, offset_from=offs[0], offset_to=offs[1],
                         line=row.line) for b in range(barrels)]
        out.append(_LinkRec(roads, row))
    for lid, xrow in xsects.items():
        if lid not in conduit_ids:
            raise ctx.error("XSECTIONS", xrow, "link", lid,
                            "is not a conduit in [CONDUITS]; remove the line or fix the name")
    for lid, lrow in losses.items():
        if lid not in conduit_ids:
            raise ctx.error("LOSSES", lrow, "link", lid,
                            "is not a conduit in [CONDUITS]; remove the line or fix the name")
    return out


def _pump_curve(ctx: _Ctx, row: _Row, pid: str, c: _Curve) -> np.ndarray:
    """(head m, flow m^3/s) rows for a SWMM pump curve; see the module docstring."""
    x = np.asarray(c.x) * (ctx.units.length if c.kind in ("PUMP2", "PUMP3", "PUMP4", "PUMP5") else ctx.units.area
                           * ctx.units.length)
    q = np.asarray(c.y) * ctx.units.flow
    if len(q) == 0:
        raise ctx.error("CURVES", c.row, "curve", c.name, "pump curve has no rows")
    if np.any(q < 0):
        raise ctx.error("CURVES", c.row, "curve", c.name, "pump flows must be >= 0")
    if c.kind in ("PUMP3", "PUMP5"):
        if q[-1] > 0:
            ctx.note("pump_curve_end", pid)
        if len(q) == 1:
            return np.array([[max(x[0], 0.0), q[0]], [FLAT_CURVE_HEAD, q[0]]])
        return np.column_stack([x, q])
    if np.all(np.abs(q - q[0]) <= 1e-12 * max(q[0], 1e-300)):
        return np.array([[0.0, q[0]], [FLAT_CURVE_HEAD, q[0]]])
    raise ctx.error("PUMPS", row, "pump", pid,
                    f"curve {c.name!r} is a {c.kind.title()} curve (flow by wet-well "
                    f"{'volume' if c.kind == 'PUMP1' else 'depth'}) whose flow varies; mineflood pumps follow a "
                    f"head/flow curve: give it a Pump3 curve, or a constant flow")


def _read_pumps(ctx: _Ctx, node_recs: dict[str, _NodeRec], curves: dict[str, _Curve]) -> list[tuple[Pump, _Row]]:
    out = []
    L = ctx.units.length
    for row in ctx.sections.get("PUMPS", []):
        ctx.need("PUMPS", row, "pump", 4, "Name InletNode OutletNode Curve Status Startup Shutoff")
        pid = row.toks[0]
        for idx, end in ((1, "inlet"), (2, "outlet")):
            if row.toks[idx] not in node_recs:
                raise ctx.error("PUMPS", row, "pump", pid,
                                f"its {end} node {row.toks[idx]!r} is not defined in [JUNCTIONS], [OUTFALLS] or "
                                f"[STORAGE]; define the node or fix the name")
        cname = row.toks[3]
        if cname == "*":
            raise ctx.error("PUMPS", row, "pump", pid,
                            "an ideal pump (curve *) pumps whatever flows in; mineflood pumps need a head/flow "
                            "curve: give it a Pump3 curve")
        c = curves.get(cname)
        if c is None or not c.kind.startswith("PUMP"):
            raise ctx.error("PUMPS", row, "pump", pid, f"pump curve {cname!r} is not a Pump1..Pump5 curve in [CURVES]")
        curve = _pump_curve(ctx, row, pid, c)
        status = row.toks[4].upper() if len(row.toks) > 4 and row.toks[4] else "ON"
        if status not in ("ON", "OFF"):
            raise ctx.error("PUMPS", row, "pump", pid, f"initial status must be ON or OFF, got {row.toks[4]!r}")
        y_on = ctx.num("PUMPS", row, "pump", pid, 5, "startup depth", default=0.0, nonneg=True) * L
        y_off = ctx.num("PUMPS", row, "pump", pid, 6, "shutoff depth", default=0.0, nonneg=True) * L
        if y_on > 0 and y_on <= y_off:
            raise ctx.error("PUMPS", row, "pump", pid, "the startup depth must exceed the shutoff depth")
        if y_on == 0:
            if status == "OFF":
                ctx.note("pump_never_on", pid)
                continue
            if y_off > 0:
                ctx.note("pump_no_restart", pid)
            y_on = y_off
        out.append((Pump(pid, row.toks[1], row.toks[2], curve, on_depth=y_on, off_depth=y_off, line=row.line), row))
    return out


# ---------------------------------------------------------------------------- inflows
def _read_inflows(ctx: _Ctx, node_recs: dict[str, _NodeRec], series: dict[str, _Series]) -> list[Inrush]:
    flows: dict[str, tuple[_Row, Inrush | None, Inrush | None]] = {}
    for row in ctx.sections.get("INFLOWS", []):
        ctx.need("INFLOWS", row, "inflow at node", 3,
                 "Node Constituent TimeSeries Type Mfactor Sfactor Baseline Pattern")
        nid = row.toks[0]
        if row.toks[1].upper() != "FLOW":
            continue  # a pollutant inflow: water quality is not modelled
        if nid not in node_recs:
            raise ctx.error("INFLOWS", row, "inflow at node", nid, "the node is not defined; define it or fix the name")
        if len(row.toks) > 7 and row.toks[7] != "":
            raise ctx.error("INFLOWS", row, "inflow at node", nid,
                            f"baseline time pattern {row.toks[7]!r} is not supported; remove it or fold it into "
                            f"the time series")
        sf = ctx.num("INFLOWS", row, "inflow at node", nid, 5, "scale factor", default=1.0)
        base = ctx.num("INFLOWS", row, "inflow at node", nid, 6, "baseline", default=0.0) * ctx.units.flow
        if base < 0:
            raise ctx.error("INFLOWS", row, "inflow at node", nid,
                            "a negative baseline (a withdrawal) is not an inrush; remove it")
        table = None
        if row.toks[2] != "":
            s = series.get(row.toks[2])
            if s is None:
                raise ctx.error("INFLOWS", row, "inflow at node", nid,
                                f"time series {row.toks[2]!r} is not in [TIMESERIES]; add it or fix the name")
            table = _series_hydrograph(ctx, row, nid, s, sf)
        const = Inrush(nid, Hydrograph("constant", rate=base), line=row.line) if base > 0 else None
        if nid in flows:
            ctx.note("inflow_replaced", nid)
        flows[nid] = (row, table, const)
    out = [i for _, a, b in flows.values() for i in (a, b) if i is not None]
    for row in ctx.sections.get("DWF", []):
        ctx.need("DWF", row, "dry weather flow at node", 3, "Node Constituent Average Pat1 Pat2 Pat3 Pat4")
        nid = row.toks[0]
        if row.toks[1].upper() != "FLOW":
            continue
        if nid not in node_recs:
            raise ctx.error("DWF", row, "dry weather flow at node", nid,
                            "the node is not defined; define it or fix the name")
        pats = [t for t in row.toks[3:] if t != ""]
        if pats:
            raise ctx.error("DWF", row, "dry weather flow at node", nid,
                            f"time patterns ({', '.join(pats)}) are not supported; remove them for a constant flow")
        q = ctx.num("DWF", row, "dry weather flow at node", nid, 2, "average value", nonneg=True) * ctx.units.flow
        if q > 0:
            out.append(Inrush(nid, Hydrograph("constant", rate=q), line=row.line))
    return out


def _series_hydrograph(ctx: _Ctx, row: _Row, nid: str, s: _Series, sf: float) -> Inrush | None:
    """A table hydrograph of ``sf`` times the series (m^3/s); SWMM gives 0 outside the
    series, so a series that starts after t = 0 gets a near-step up at its first time."""
    if s.file is not None:
        raise ctx.error("INFLOWS", row, "inflow at node", nid,
                        f"time series {s.name!r} reads the external file {s.file!r}; paste its values into "
                        f"[TIMESERIES] instead")
    t = np.asarray(s.t, dtype=float)
    q = np.asarray(s.v, dtype=float) * sf * ctx.units.flow
    if np.any(q < 0):
        raise ctx.error("TIMESERIES", s.row, "time series", s.name,
                        f"gives a negative inflow at node {nid!r} (a withdrawal); mineflood inrushes are >= 0")
    keep = t >= 0.0
    if not np.all(keep):
        # entries before the start: keep the value interpolated at t = 0
        q0 = float(np.interp(0.0, t, q)) if t[-1] >= 0 else 0.0
        t, q = np.concatenate([[0.0], t[keep]]), np.concatenate([[q0], q[keep]])
    if len(t) == 0 or not np.any(q > 0):
        return None
    if t[0] > 0.0:
        eps = min(_STEP_EPS, 0.5 * t[0])
        t = np.concatenate([[0.0, t[0] - eps], t])
        q = np.concatenate([[0.0, 0.0], q])
    if len(t) == 1:
        t, q = np.array([0.0, _STEP_EPS]), np.array([q[0], 0.0])
    return Inrush(nid, Hydrograph("table", times=t, rates=q), line=row.line)


# ------------------------------------------------------------------------ coordinates
def _read_coordinates(ctx: _Ctx, node_recs: dict[str, _NodeRec]) -> dict[str, tuple[float, float]]:
    raw: dict[str, tuple[float, float]] = {}
    for row in ctx.sections.get("COORDINATES", []):
        ctx.need("COORDINATES", row, "node", 3, "Node X Y")
        nid = row.toks[0]
        if nid not in node_recs:
            # SWMM skips them too (a model edited in its GUI keeps a deleted node's line)
            ctx.note("orphan_coords", f"{nid} (line {row.line})")
            continue
        raw[nid] = (ctx.num("COORDINATES", row, "node", nid, 1, "x"), ctx.num("COORDINATES", row, "node", nid, 2, "y"))
    units = None
    for row in ctx.sections.get("MAP", []):
        if row.toks[0].upper() == "UNITS" and len(row.toks) > 1:
            units = row.toks[1].upper()
    if units == "DEGREES" and raw:
        ctx.note("degrees", f"{len(raw)} nodes")
        return _project_degrees(raw)
    f = {"FEET": FT, "METERS": 1.0}.get(units, ctx.units.length)
    return {k: (x * f, y * f) for k, (x, y) in raw.items()}


def _project_degrees(lonlat: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """Equirectangular projection (m) about the centroid; fine over a mine's extent."""
    r = 6371008.8
    lon0 = float(np.mean([p[0] for p in lonlat.values()]))
    lat0 = float(np.mean([p[1] for p in lonlat.values()]))
    c = math.cos(math.radians(lat0))
    return {k: (r * c * math.radians(lon - lon0), r * math.radians(lat - lat0)) for k, (lon, lat) in lonlat.items()}


def _layout(node_ids: list[str], edges: list[tuple[str, str, float]],
            known: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """Positions for nodes without coordinates: a seeded spring layout with the known
    nodes fixed, spaced at the median conduit length (m)."""
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(node_ids)
    for a, b, length in edges:
        if a != b:
            g.add_edge(a, b)
    lengths = [e[2] for e in edges if e[2] > 0]
    k = float(np.median(lengths)) if lengths else 10.0
    if not known:
        pos = nx.spring_layout(g, seed=0)
        pts = np.array([pos[n] for n in node_ids])
        d = [np.linalg.norm(pos[a] - pos[b]) for a, b, _ in edges if a != b]
        scale = k / float(np.median(d)) if d and np.median(d) > 0 else k
        return {n: (float(p[0] * scale), float(p[1] * scale)) for n, p in zip(node_ids, pts - pts.mean(axis=0))}
    rng = np.random.default_rng(0)
    centre = np.mean(np.array(list(known.values())), axis=0)
    init = {n: np.asarray(p, dtype=float) for n, p in known.items()}
    for n in node_ids:
        if n not in init:
            nb = [init[m] for m in g.neighbors(n) if m in init]
            base = np.mean(nb, axis=0) if nb else centre
            init[n] = base + rng.normal(scale=k, size=2)
    pos = nx.spring_layout(g, pos=init, fixed=list(known), k=k, seed=0)
    return {n: (float(pos[n][0]), float(pos[n][1])) for n in node_ids}


# ------------------------------------------------------------------------------- tags
def _read_tags(ctx: _Ctx) -> dict[str, str]:
    """Node id -> mineflood tag (without the prefix) from [TAGS] ``Node <id> mineflood:<x>``."""
    out = {}
    for row in ctx.sections.get("TAGS", []):
        if len(row.toks) >= 3 and row.toks[0].upper() == "NODE" and row.toks[2].startswith(TAG_PREFIX):
            out[row.toks[1]] = row.toks[2][len(TAG_PREFIX):]
    return out


# --------------------------------------------------------------------------- read_inp
def _check_sections(ctx: _Ctx, routing: str):
    for sec, rows in ctx.sections.items():
        if not rows:
            continue
        if sec in _REFUSED_SECTIONS:
            row = rows[0]
            raise ctx.error(sec, row, _REFUSED_SECTIONS[sec], row.toks[0],
                            f"mineflood has no {_REFUSED_SECTIONS[sec]}s (regulators and street drainage have no "
                            f"counterpart in a mine); replace it by a conduit or remove it")
        if sec in _HYDROLOGY_SECTIONS:
            ctx.note("hydrology", f"[{sec}]")
        elif sec in ("RDII", "HYDROGRAPHS"):
            ctx.note("rdii", f"[{sec}]")
        elif sec == "CONTROLS":
            ctx.note("controls", "[CONTROLS]")
        elif sec == "FILES":
            for row in rows:
                if row.toks[0].upper() == "USE" and len(row.toks) > 1:
                    ctx.note("use_file", f"USE {row.toks[1].upper()} (line {row.line})")
        elif sec not in _SILENT_SECTIONS and sec not in _USED_SECTIONS:
            ctx.note("unknown_section", f"[{sec}]")
    if routing != "DYNWAVE":
        ctx.note("routing", routing)


def _crowns(links: list[_LinkRec]) -> dict[str, float]:
    """Node id -> highest adjoining conduit crown above the node invert (m)."""
    out: dict[str, float] = {}
    for lr in links:
        r = lr.roadways[0]
        out[r.from_node] = max(out.get(r.from_node, 0.0), r.offset_from + r.section.height)
        out[r.to_node] = max(out.get(r.to_node, 0.0), r.offset_to + r.section.height)
    return out


def read_inp(path: str | os.PathLike) -> Mine:
    """Read a SWMM 5 ``.inp`` file into a Mine (SI units); see the module docstring for
    the mapping. Raises MineError naming file, line, section and item; approximations
    and ignored parts are reported as :class:`SwmmImportWarning`."""
    path = Path(path)
    src = str(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise MineError(f"{src}: cannot read the SWMM file: {e.strerror}") from None
    # SWMM's GUI writes files in the Windows code page: decoded as UTF-8 with
    # replacement, 'Schächt1' and 'Schöcht1' both became one id (a duplicate)
    try:
        text, encoding = raw.decode("utf-8-sig"), None
    except UnicodeDecodeError:
        text, encoding = raw.decode("cp1252", errors="replace"), "Windows-1252"
    sections = _split_sections(text, src)
    _canonical_ids(sections, src)
    units, elev_offsets, start, routing = _read_options(sections, src)
    ctx = _Ctx(src, sections, units, elev_offsets, start)
    if encoding:
        ctx.note("encoding", encoding)
    _check_sections(ctx, routing)
    curves = _read_curves(ctx)
    series = _read_timeseries(ctx)

    recs: dict[str, _NodeRec] = {}
    for rec in _read_junctions(ctx) + _read_outfalls(ctx) + _read_storage(ctx, curves):
        if rec.node.id in recs:
            first = recs[rec.node.id]
            raise ctx.error(rec.sec, rec.row, "node", rec.node.id,
                            f"duplicate node id (already defined in [{first.sec}] at line {first.row.line}); "
                            f"give each node its own id")
        recs[rec.node.id] = rec
    links = _read_conduits(ctx, recs, curves)
    pumps = _read_pumps(ctx, recs, curves)
    link_ids = {r.id: lr.row for lr in links for r in lr.roadways}
    for p, row in pumps:
        if p.id in link_ids:
            raise ctx.error("PUMPS", row, "pump", p.id,
                            f"id already used by the conduit at line {link_ids[p.id].line}; give each link its own id")
    inrushes = _read_inflows(ctx, recs, series)

    crowns = _crowns(links)
    tags = _read_tags(ctx)
    for nid, rec in recs.items():
        if rec.storage_spec is not None:
            storage = _storage_curve(ctx, rec, crowns.get(nid, 0.0))
            kind = tags.get(nid)
            if kind in ("junction", "refuge"):
                # a chamber written by write_inp: its plan area up to the crown
                rec.node.kind, rec.node.area = kind, float(storage.area[0])
            elif kind == "storage" and len(storage.depth) >= 4:
                # a storage chamber written by write_inp: its own rows, then its roof (the
                # two rows of SWMM's minimum area above the last one)
                rec.node.storage = StorageCurve(storage.depth[:-2].copy(), storage.area[:-2].copy())
            else:
                rec.node.storage = storage
        elif rec.sec == "JUNCTIONS" and tags.get(nid) == "refuge":
            rec.node.kind = "refuge"
        elif rec.sec == "OUTFALLS" and tags.get(nid) == "shaft_top":
            rec.node.kind, rec.node.outlet = "shaft_top", "free"

    # SWMM takes an inflow at an outfall (the water just leaves); a mine refuses an inrush
    # at a boundary, which would have refused the whole file
    at_outfall = [i for i in inrushes if recs[i.node].node.kind in ("outlet", "shaft_top")]
    if at_outfall:
        ctx.note("outfall_inflow", ", ".join(sorted({i.node for i in at_outfall})))
        inrushes = [i for i in inrushes if recs[i.node].node.kind not in ("outlet", "shaft_top")]

    # pumps lifting out of the mine were written as a pump into a tagged outfall
    conduit_ends = {n for lr in links for n in (lr.roadways[0].from_node, lr.roadways[0].to_node)}
    dropped = {nid for nid, t in tags.items() if t == "discharge" and nid in recs and recs[nid].sec == "OUTFALLS"
               and nid not in conduit_ends and not any(p.node == nid for p, _ in pumps)
               and not any(i.node == nid for i in inrushes)}
    for p, _ in pumps:
        if p.to_node in dropped:
            p.to_node = None

    coords = _read_coordinates(ctx, recs)
    ids = [nid for nid in recs if nid not in dropped]
    missing = [nid for nid in ids if nid not in coords]
    if missing:
        ctx.note("no_coords", ", ".join(missing) if len(missing) <= 6 else f"{', '.join(missing[:6])}, ... "
                                                                           f"({len(missing)} nodes)")
        edges = [(r.from_node, r.to_node, r.length) for lr in links for r in lr.roadways[:1]]
        edges += [(p.node, p.to_node, 0.0) for p, _ in pumps if p.to_node is not None]
        coords = _layout(ids, edges, {k: v for k, v in coords.items() if k in ids})
    nodes = []
    for nid in ids:
        n = recs[nid].node
        n.x, n.y = coords[nid]
        nodes.append(n)

    title = [r.toks[0] for r in sections.get("TITLE", [])]
    mine = Mine(name=title[0] if title else path.stem, nodes=nodes,
                roadways=[r for lr in links for r in lr.roadways], pumps=[p for p, _ in pumps],
                inrushes=inrushes, source=src, description="\n".join(title[1:]), files=[str(path)])
    _emit_notes(ctx)
    return mine


# =========================================================================== writing
@dataclass
class InpExport:
    """What :func:`write_inp` wrote: the file, and how roadways map to SWMM links.

    ``pieces[roadway_id]`` lists the SWMM conduit ids of the roadway from its from-node
    to its to-node (one id, the roadway's own, when it was not split); ``piece_of`` is
    the inverse. ``inner_nodes[roadway_id]`` lists the junctions added inside it.
    ``discharge_nodes[pump_id]`` is the outfall added for a pump lifting out of the mine.
    """

    path: Path
    pieces: dict[str, list[str]] = field(default_factory=dict)
    piece_of: dict[str, str] = field(default_factory=dict)
    inner_nodes: dict[str, list[str]] = field(default_factory=dict)
    discharge_nodes: dict[str, str] = field(default_factory=dict)
    start: datetime = datetime(2000, 1, 1)
    duration_s: float = 0.0


def _f(v: float) -> str:
    """A float written so that SWMM reads back the same double."""
    v = float(v)
    return "0" if v == 0.0 else repr(v)


def _check_id(kind: str, item_id: str, mine: Mine):
    if not item_id or re.search(r'[\s";]', item_id) or item_id[0] == "[":
        raise MineError(f"{mine.source}: {kind} {item_id!r}: SWMM ids cannot contain spaces, quotes or ';' nor "
                        f"start with '['; rename it before exporting to SWMM")


def _check_written_ids(mine: Mine, kind: str, ids: list[str]):
    """Every id of one SWMM namespace (nodes, or links) distinct as SWMM compares them."""
    seen: dict[str, str] = {}
    for item_id in ids:
        key = swmm_id_key(item_id)
        if key in seen:
            raise MineError(f"{mine.source}: {kind}s {seen[key]!r} and {item_id!r} would be one id in SWMM, which "
                            f"ignores case in ids and names roadways, their split pieces ('<id>~s<k>', nodes "
                            f"'<id>~<k>') and pumps (discharge nodes '<id>~out') alike; rename one before "
                            f"exporting to SWMM")
        seen[key] = item_id


def _end_crowns(mine: Mine) -> dict[str, float]:
    """Node id -> highest adjoining roadway crown above the node floor (m)."""
    out = {n.id: 0.0 for n in mine.nodes}
    for r in mine.roadways:
        out[r.from_node] = max(out[r.from_node], r.offset_from + r.section.height)
        out[r.to_node] = max(out[r.to_node], r.offset_to + r.section.height)
    return out


def _xsection(sec: CrossSection, shape_curves: dict[tuple, str]) -> str:
    """Geometry fields of an [XSECTIONS] line (m) for a mineflood cross-section.

    * rectangle -> RECT_CLOSED height width; circle -> CIRCULAR diameter: identical.
    * arch -> MODBASKETHANDLE height width width/2: SWMM's modified basket-handle with a
      roof radius of half the width *is* a rectangle topped by a semicircle, so the
      export is exact (SWMM's ARCH is a tabulated pipe-arch of another profile, and a
      RECT_CLOSED or CUSTOM stand-in would only approximate what is available exactly).
    * trapezoid -> CUSTOM height with a Shape curve (depth/height, width/height) of two
      rows (0, floor/height) and (1, roof/height). SWMM's TRAPEZOIDAL shape is open-topped
      (no Preissmann slot, it cannot run full and floods at its top) and cannot narrow
      upwards (negative side slopes); the CUSTOM shape is closed and SWMM integrates a
      piecewise-linear width exactly, so both orientations keep their widths, areas and
      full area (up to SWMM's 51-level area table between depths).
    """
    if sec.shape == "rectangle":
        return f"RECT_CLOSED {_f(sec.height)} {_f(sec.width)} 0 0 1"
    if sec.shape == "circle":
        return f"CIRCULAR {_f(sec.width)} 0 0 0 1"
    if sec.shape == "arch":
        return f"MODBASKETHANDLE {_f(sec.height)} {_f(sec.width)} {_f(0.5 * sec.width)} 0 1"
    key = (float(sec.width / sec.height), float(sec.top_width / sec.height))
    name = shape_curves.setdefault(key, f"mf_shape_{len(shape_curves) + 1}")
    return f"CUSTOM {_f(sec.height)} {name} 0 0 1"


def _pl_hydrograph(h: Hydrograph, t_end: float, rtol: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """A piecewise-linear (t s, q m^3/s) version of ``h`` on [0, t_end] whose integral up
    to every point equals ``h.volume`` (steps become ramps 1 ms wide centred on the step,
    exact up to a term of order slope * (1 ms)^2).

    Decays are sampled uniformly with n segments such that the pointwise error is below
    ``rtol``; on a uniform grid the trapezoid rule overestimates every segment of an
    exponential by the same factor (x/2)coth(x/2), x = dt/tau, so dividing the samples by
    it makes every segment's volume exact. After the last point the series is 0 (SWMM).
    """
    stop = min(h.stop_time, t_end)
    if h.kind == "constant":
        t, q = np.array([0.0, stop]), np.array([h.rate, h.rate])
    elif h.kind == "ramp":
        tr = h.ramp_time
        if tr <= 0:
            t, q = np.array([0.0, stop]), np.array([h.rate, h.rate])
        elif tr >= stop:
            t, q = np.array([0.0, stop]), np.array([0.0, h.rate * stop / tr])
        else:
            t, q = np.array([0.0, tr, stop]), np.array([0.0, h.rate, h.rate])
    elif h.kind == "decay":
        span = stop / h.tau
        n = int(min(max(math.ceil(span / math.sqrt(8.0 * rtol)), 8), 20000))
        t = np.linspace(0.0, stop, n + 1)
        x = (stop / n) / h.tau
        corr = 1.0 if x < 1e-12 else 1.0 / (0.5 * x / math.tanh(0.5 * x))
        q = h.rate * np.exp(-t / h.tau) * corr
    else:
        tt, qq = np.asarray(h.times, float), np.asarray(h.rates, float)
        end = min(stop, tt[-1])
        inside = (tt > 0.0) & (tt < end)
        t, q = _dedupe(np.concatenate([[max(tt[0], 0.0)], tt[inside], [end]]), None)
        q = np.interp(t, tt, qq)
        if tt[0] > 0.0 and q[0] > 0.0 and len(t) > 1:
            # Hydrograph.volume counts nothing before the first row: a step up there,
            # written as a ramp centred on it so that the volume is kept
            eps = min(_STEP_EPS, tt[0], 0.5 * (t[1] - t[0]))
            t1 = t[0] + 0.5 * eps
            t = np.concatenate([[0.0, t[0] - 0.5 * eps, t1], t[1:]])
            q = np.concatenate([[0.0, 0.0, np.interp(t1, tt, qq)], q[1:]])
        elif tt[0] > 0.0:
            t, q = np.concatenate([[0.0], t]), np.concatenate([[0.0], q])
    if t[-1] < t_end and q[-1] > 0.0:
        # after its last point a SWMM series is 0: the step down becomes a ramp centred
        # on the stop time, which keeps the volume on both sides of it
        eps = min(_STEP_EPS, 0.5 * (t[-1] - t[-2])) if len(t) > 1 else _STEP_EPS
        te = t[-1] - 0.5 * eps
        qe = float(np.interp(te, t, q))
        t = np.concatenate([t[:-1], [te, t[-1] + 0.5 * eps]])
        q = np.concatenate([q[:-1], [qe, 0.0]])
    return t, q


def _dedupe(t: np.ndarray, q: np.ndarray | None):
    """Drop repeated times (SWMM requires strictly increasing series times)."""
    keep = np.concatenate([[True], np.diff(t) > 0])
    return t[keep], (None if q is None else q[keep])


def _node_inflows(mine: Mine, t_end: float) -> dict[str, tuple[float, np.ndarray | None, np.ndarray | None]]:
    """Node id -> (baseline m^3/s, times s, rates m^3/s): SWMM takes one FLOW inflow per
    node, so all inrushes at a node are summed; constant inrushes without a stop time go
    to the baseline (exact for all times), the rest to one time series."""
    parts: dict[str, list] = {}
    base: dict[str, float] = {}
    for inr in mine.inrushes:
        h = inr.hydrograph
        if h.kind == "constant" and not math.isfinite(h.stop_time):
            base[inr.node] = base.get(inr.node, 0.0) + h.rate
        else:
            parts.setdefault(inr.node, []).append(_pl_hydrograph(h, t_end))
    out = {}
    for nid in dict.fromkeys([i.node for i in mine.inrushes]):
        fns = parts.get(nid, [])
        if fns:
            t = np.unique(np.concatenate([f[0] for f in fns]))
            q = np.sum([np.interp(t, ft, fq, left=0.0, right=0.0) for ft, fq in fns], axis=0)
            out[nid] = (base.get(nid, 0.0), t, q)
        else:
            out[nid] = (base.get(nid, 0.0), None, None)
    return out


def _pump_rows(p: Pump) -> np.ndarray:
    """Pump3 (head, flow) rows reproducing ``Pump.flow``: heads below the first row give
    the first flow (as in SWMM), and the flow drops to 0 just past the last head (SWMM
    would hold the last flow). A single row is the TOML 'capacity' convention: a
    constant-rate pump, written as a flat curve out to ``FLAT_CURVE_HEAD``."""
    c = np.asarray(p.curve, dtype=float)
    if len(c) == 1:
        return np.array([[0.0, c[0, 1]], [FLAT_CURVE_HEAD, c[0, 1]]])
    if c[-1, 1] > 0.0:
        c = np.vstack([c, [c[-1, 0] + 1e-3 * max(1.0, abs(c[-1, 0])), 0.0]])
    return c


def _split_roadway(mine: Mine, r: Roadway, index: dict[str, int], max_len: float | None):
    """(pieces, inner nodes) for roadway ``r``: equal pieces no longer than ``max_len``;
    inner junctions at linearly interpolated x, y and invert elevation. Offsets stay at
    the original ends; entry loss on the first piece, exit loss on the last."""
    length = mine.roadway_length(r, index)
    n = 1 if not max_len else max(1, math.ceil(length / max_len * (1.0 - 1e-12)))
    if n == 1:
        return [Roadway(r.id, r.from_node, r.to_node, r.section, length=length, manning_n=r.manning_n,
                        entry_loss=r.entry_loss, exit_loss=r.exit_loss, offset_from=r.offset_from,
                        offset_to=r.offset_to)], []
    a, b = mine.nodes[index[r.from_node]], mine.nodes[index[r.to_node]]
    za, zb = a.z + r.offset_from, b.z + r.offset_to
    inner = [Node(f"{r.id}~{k}", a.x + (b.x - a.x) * k / n, a.y + (b.y - a.y) * k / n, za + (zb - za) * k / n)
             for k in range(1, n)]
    ends = [r.from_node] + [x.id for x in inner] + [r.to_node]
    pieces = [Roadway(f"{r.id}~s{k + 1}", ends[k], ends[k + 1], r.section, length=length / n, manning_n=r.manning_n,
                      entry_loss=r.entry_loss if k == 0 else 0.0, exit_loss=r.exit_loss if k == n - 1 else 0.0,
                      offset_from=r.offset_from if k == 0 else 0.0, offset_to=r.offset_to if k == n - 1 else 0.0)
              for k in range(n)]
    return pieces, inner


def _clock(d: datetime) -> tuple[str, str]:
    return d.strftime("%m/%d/%Y"), d.strftime("%H:%M:%S")


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600:02d}:{s % 3600 // 60:02d}:{s % 60:02d}"


def write_inp(mine: Mine, path: str | os.PathLike, *, max_conduit_length: float | None = None,
              duration_s: float = 3600, report_step_s: float = 60, routing_step_s: float = 1.0,
              variable_step: float = 0.75, start: datetime = datetime(2000, 1, 1)) -> InpExport:
    """Write ``mine`` as a SWMM 5 DYNWAVE model in CMS units; returns an :class:`InpExport`.

    * Options: DYNWAVE, SURCHARGE_METHOD SLOT (SWMM 5.2's Preissmann slot, so full
      roadways pressurise smoothly), FORCE_MAIN_EQUATION H-W (no force mains are
      written), LENGTHENING_STEP 0 (no artificial conduit lengthening), variable step
      ``variable_step`` (Courant factor) capped at ``routing_step_s``; the run lasts
      ``duration_s`` from ``start`` and reports every ``report_step_s`` (whole seconds).
    * Nodes: junction/refuge -> [JUNCTIONS] with MAX_DEPTH at the highest adjoining
      crown and a SUR_DEPTH reaching one mine relief above the mine's highest crown, so
      water can stand above crowns (surcharge) without SWMM calling it flooding. A
      junction or refuge with a plan ``area`` (a chamber; SWMM junctions have no area of
      their own) -> TABULAR [STORAGE] of that area up to its crown, closed there: above
      the crown the area drops to SWMM's minimum nodal area (12.566 ft^2), as for any
      surcharged SWMM junction. Storage nodes -> TABULAR storage with their curve up to
      its last row, their roof, then SWMM's minimum area up to the same head room, tagged
      ``mineflood:storage`` so that the reader drops the rows above the roof. Outlets -> FREE or FIXED outfalls; a shaft top -> a FREE outfall (the
      mouth of the shaft is a free boundary, as in floodnet). Kinds SWMM lacks are kept
      in [TAGS] as ``mineflood:<kind>``; outlets' and shaft tops' plan areas are not
      written (they are free boundaries).
    * Roadways -> conduits with the cross-sections of :func:`_xsection`, length (the
      given one or the 3D distance), Manning n, offsets (LINK_OFFSETS DEPTH) and entry/
      exit losses. With ``max_conduit_length`` (m) each is split into equal pieces no
      longer than that (SWMM keeps one volume per conduit, so peer comparisons need
      short conduits); see :func:`_split_roadway`.
    * Pumps -> Pump3 head/flow curves (:func:`_pump_rows`); on/off depths -> startup/
      shutoff depths, status OFF until the startup depth (ON when on_depth is 0); on ==
      off > 0 is written with the startup 1 mm above the shutoff (SWMM requires it
      higher). A pump out of the mine delivers to an added FREE outfall
      ``<pump>~out`` (tag ``mineflood:discharge``) at the mine's highest node floor, the
      level floodnet measures such a pump's lift to.
    * Inrushes -> one [TIMESERIES] per node (decimal hours from the start) plus the
      [INFLOWS] baseline, integrating exactly to each hydrograph's volume
      (:func:`_pl_hydrograph`).
    """
    from ..validate import check

    check(mine)
    path = Path(path)
    if duration_s <= 0 or report_step_s < 1 or routing_step_s <= 0:
        raise MineError(f"{path}: duration, report step (>= 1 s) and routing step must be positive")
    for kind, items in (("node", mine.nodes), ("roadway", mine.roadways), ("pump", mine.pumps)):
        for it in items:
            _check_id(kind, it.id, mine)
    index = mine.node_index()
    crowns = _end_crowns(mine)
    top = max(n.z + crowns[n.id] for n in mine.nodes)
    z_surface = max(n.z for n in mine.nodes)    # where floodnet delivers pumps out of the mine
    relief = top - min(n.z for n in mine.nodes)
    head_room = top + max(relief, 1.0)          # highest water level before SWMM floods a node

    exp = InpExport(path, start=start, duration_s=float(duration_s))
    conduits: list[Roadway] = []
    inner_nodes: list[Node] = []
    for r in mine.roadways:
        pieces, inner = _split_roadway(mine, r, index, max_conduit_length)
        conduits += pieces
        inner_nodes += inner
        exp.pieces[r.id] = [p.id for p in pieces]
        exp.piece_of.update({p.id: r.id for p in pieces})
        exp.inner_nodes[r.id] = [x.id for x in inner]
    used_nodes = set(index)
    for x in inner_nodes:
        if x.id in used_nodes:
            raise MineError(f"{mine.source}: split node id {x.id!r} clashes with an existing node; rename the node")
        used_nodes.add(x.id)
    used_links = {r.id for r in mine.roadways}
    for c in conduits:
        if c.id != exp.piece_of[c.id] and c.id in used_links:
            raise MineError(f"{mine.source}: split conduit id {c.id!r} clashes with a roadway; rename the roadway")
    # SWMM matches ids without regard to (a-z) case, and roadways, their pieces and pumps
    # are all its links: check the ids the file will hold, the generated ones included
    discharge = [f"{p.id}~out" for p in mine.pumps if p.to_node is None]
    _check_written_ids(mine, "node", [n.id for n in mine.nodes] + [x.id for x in inner_nodes] + discharge)
    _check_written_ids(mine, "link", [c.id for c in conduits] + [p.id for p in mine.pumps])
    inner_height = {x_id: r.section.height for r in mine.roadways for x_id in exp.inner_nodes[r.id]}

    junc, stor, outf, tags, coords = [], [], [], [], []
    curves_out: list[str] = []
    for n in mine.nodes + inner_nodes:
        coords.append(f"{n.id} {_f(n.x)} {_f(n.y)}")
        ymax = crowns.get(n.id, inner_height.get(n.id, 0.0))
        if n.kind in ("outlet", "shaft_top"):
            if n.kind == "outlet" and n.outlet == "fixed":
                outf.append(f"{n.id} {_f(n.z)} FIXED {_f(n.fixed_level)} NO")
            else:
                outf.append(f"{n.id} {_f(n.z)} FREE NO")
            if n.kind == "shaft_top":
                tags.append(f"Node {n.id} {TAG_PREFIX}shaft_top")
        elif n.kind == "storage":
            # the chamber's roof is its table's last row (floodnet closes it there): above
            # it the area drops to SWMM's minimum nodal area, as for a chamber junction, up
            # to the head room. Holding the last area up there made SWMM's chamber, and the
            # mine read back from this file, open above its roof (a forecast 8-28 min later
            # at a refuge behind a sump); a surcharge depth does not close it, since SWMM
            # then raises the storage's full depth to its highest adjoining crown and
            # extends the table there. The tag has the reader drop the rows above the roof.
            d, a = list(map(float, n.storage.depth)), list(map(float, n.storage.area))
            full = max(head_room - n.z, d[-1] + 2 * _CHAMBER_ROOF)
            rows = list(zip(d, a)) + [(d[-1] + _CHAMBER_ROOF, _MIN_SURFAREA), (full, _MIN_SURFAREA)]
            cname = f"mf_storage_{len(stor) + 1}"
            curves_out += [f"{cname} Storage {_f(rows[0][0])} {_f(rows[0][1])}"] + [f"{cname} {_f(x)} {_f(y)}"
                                                                                   for x, y in rows[1:]]
            stor.append(f"{n.id} {_f(n.z)} {_f(full)} 0 TABULAR {cname} 0 0")
            tags.append(f"Node {n.id} {TAG_PREFIX}storage")
        elif n.area is not None:
            crown = ymax if ymax > 0 else _DEFAULT_CROWN
            full = max(head_room - n.z, crown + 2 * _CHAMBER_ROOF)
            cname = f"mf_storage_{len(stor) + 1}"
            rows = [(0.0, n.area), (crown, n.area), (crown + _CHAMBER_ROOF, _MIN_SURFAREA), (full, _MIN_SURFAREA)]
            curves_out += [f"{cname} Storage {_f(rows[0][0])} {_f(rows[0][1])}"] + [f"{cname} {_f(x)} {_f(y)}"
                                                                                   for x, y in rows[1:]]
            stor.append(f"{n.id} {_f(n.z)} {_f(full)} 0 TABULAR {cname} 0 0")
            tags.append(f"Node {n.id} {TAG_PREFIX}{n.kind}")
        else:
            sur = max(head_room - (n.z + ymax), 0.0)
            junc.append(f"{n.id} {_f(n.z)} {_f(ymax)} 0 {_f(sur)} 0")
            if n.kind != "junction":
                tags.append(f"Node {n.id} {TAG_PREFIX}{n.kind}")

    shape_curves: dict[tuple, str] = {}
    cond, xsec, loss = [], [], []
    for c in conduits:
        cond.append(f"{c.id} {c.from_node} {c.to_node} {_f(c.length)} {_f(c.manning_n)} {_f(c.offset_from)} "
                    f"{_f(c.offset_to)} 0 0")
        xsec.append(f"{c.id} {_xsection(c.section, shape_curves)}")
        if c.entry_loss or c.exit_loss:
            loss.append(f"{c.id} {_f(c.entry_loss)} {_f(c.exit_loss)} 0 NO 0")
    for (w, t), name in shape_curves.items():
        curves_out += [f"{name} Shape 0 {_f(w)}", f"{name} 1 {_f(t)}"]

    pumps = []
    for p in mine.pumps:
        to = p.to_node
        if to is None:
            to = f"{p.id}~out"
            if to in used_nodes:
                raise MineError(f"{mine.source}: discharge node id {to!r} clashes with a node; rename the node")
            used_nodes.add(to)
            a = mine.nodes[index[p.node]]
            outf.append(f"{to} {_f(z_surface)} FREE NO")
            coords.append(f"{to} {_f(a.x)} {_f(a.y)}")
            tags.append(f"Node {to} {DISCHARGE_TAG}")
            exp.discharge_nodes[p.id] = to
        cname = f"mf_pump_{len(pumps) + 1}"
        rows = _pump_rows(p)
        curves_out += [f"{cname} Pump3 {_f(rows[0, 0])} {_f(rows[0, 1])}"] + [f"{cname} {_f(h)} {_f(q)}"
                                                                               for h, q in rows[1:]]
        on, off = float(p.on_depth), float(p.off_depth)
        if on > 0 and on <= off:
            on = off + 1e-3
        pumps.append(f"{p.id} {p.node} {to} {cname} {'ON' if on == 0 else 'OFF'} {_f(on)} {_f(off)}")

    ts, infl = [], []
    for k, (nid, (base, t, q)) in enumerate(_node_inflows(mine, float(duration_s)).items(), start=1):
        name = '""'
        if t is not None:
            name = f"mf_inflow_{k}"
            ts += [f"{name} {_f(tk / 3600.0)} {_f(qk)}" for tk, qk in zip(t, q)]
        infl.append(f"{nid} FLOW {name} FLOW 1.0 1.0 {_f(base)}")

    end = start + timedelta(seconds=round(duration_s))
    sd, st = _clock(start)
    ed, et = _clock(end)
    title = [mine.name] + ([ln for ln in mine.description.splitlines() if ln.strip()] if mine.description else [])
    options = [("FLOW_UNITS", "CMS"), ("FLOW_ROUTING", "DYNWAVE"), ("LINK_OFFSETS", "DEPTH"),
               ("FORCE_MAIN_EQUATION", "H-W"), ("SURCHARGE_METHOD", "SLOT"), ("ALLOW_PONDING", "NO"),
               ("SKIP_STEADY_STATE", "NO"), ("START_DATE", sd), ("START_TIME", st), ("REPORT_START_DATE", sd),
               ("REPORT_START_TIME", st), ("END_DATE", ed), ("END_TIME", et), ("DRY_DAYS", "0"),
               ("REPORT_STEP", _hms(report_step_s)), ("WET_STEP", "00:05:00"), ("DRY_STEP", "01:00:00"),
               ("ROUTING_STEP", _f(routing_step_s)), ("VARIABLE_STEP", _f(variable_step)),
               ("LENGTHENING_STEP", "0"), ("MIN_SLOPE", "0"), ("INERTIAL_DAMPING", "PARTIAL"),
               ("NORMAL_FLOW_LIMITED", "BOTH"), ("MAX_TRIALS", "8"), ("HEAD_TOLERANCE", "0.0015"),
               ("THREADS", "1")]
    out = ["[TITLE]"] + [ln.replace("[", "(").replace("]", ")") for ln in title] + [""]
    out += ["[OPTIONS]"] + [f"{k:<20} {v}" for k, v in options] + [""]

    def section(name, rows, header):
        return [f"[{name}]", f";;{header}"] + rows + [""] if rows else []

    out += section("JUNCTIONS", junc, "Name Elev MaxDepth InitDepth SurDepth Aponded")
    out += section("OUTFALLS", outf, "Name Elev Type Stage Gated")
    out += section("STORAGE", stor, "Name Elev MaxDepth InitDepth Shape Curve/Params SurDepth Fevap")
    out += section("CONDUITS", cond, "Name From To Length Roughness InOffset OutOffset InitFlow MaxFlow")
    out += section("PUMPS", pumps, "Name From To Curve Status Startup Shutoff")
    out += section("XSECTIONS", xsec, "Link Shape Geom1 Geom2 Geom3 Geom4 Barrels")
    out += section("LOSSES", loss, "Link Kentry Kexit Kavg FlapGate Seepage")
    out += section("CURVES", curves_out, "Name Type X Y")
    out += section("TIMESERIES", ts, "Name Time(h) Value(m3/s)")
    out += section("INFLOWS", infl, "Node Constituent TimeSeries Type Mfactor Sfactor Baseline")
    out += ["[REPORT]", "INPUT NO", "CONTROLS NO", "NODES ALL", "LINKS ALL", ""]
    out += section("TAGS", tags, "Object Id Tag")
    out += ["[MAP]", "UNITS Meters", ""]
    out += section("COORDINATES", coords, "Node X Y")
    _atomic_write(path, "\n".join(out) + "\n")
    return exp
