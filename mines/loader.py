"""One entry point for every way to name a mine: a file, a SWMM .inp, or a built-in name."""
from __future__ import annotations

import os
from pathlib import Path

from .errors import MineError
from .model import Mine


def builtin_names() -> list[str]:
    from . import builtin
    return builtin.names()


SYNTHETIC_PREFIX = "synthetic:"


def synthetic_from_spec(s: str) -> Mine:
    """A generated mine from ``synthetic:N`` or ``synthetic:N:SEED`` (N roadways, seed 0 by default)."""
    from .synthetic import synthetic

    parts = s[len(SYNTHETIC_PREFIX):].split(":")
    if len(parts) > 2 or not all(p.strip().isdigit() for p in parts):
        raise MineError(f"{s}: a generated mine is named synthetic:N or synthetic:N:SEED, with N roadways "
                        f"and SEED whole numbers (e.g. synthetic:2000 or synthetic:100000:7)")
    n = int(parts[0])
    seed = int(parts[1]) if len(parts) == 2 else 0
    try:
        return synthetic(n, seed)
    except MineError as e:
        raise MineError(f"{s}: {str(e).removeprefix('synthetic mine: ')}") from None


def load(spec: str | os.PathLike) -> Mine:
    """Load a mine: a built-in name (``demo``, ``scene_*``), ``synthetic:N[:SEED]``, a ``.toml`` file or a SWMM ``.inp``."""
    from . import builtin

    s = str(spec)
    p = Path(s)
    # a file of that name wins over a built-in mine, a folder does not: `mineflood detail
    # demo -o demo/` leaves a folder named demo that must not hide the demo mine
    if not p.is_file() and s in builtin.names():
        return builtin.get(s)
    if not p.is_file() and s.startswith(SYNTHETIC_PREFIX):
        return synthetic_from_spec(s)
    if p.is_dir():
        raise MineError(f"{s}: is a folder, not a mine file (give a .toml or .inp file inside it, or a built-in "
                        f"mine: {', '.join(builtin.names())})")
    if p.suffix.lower() == ".inp":
        if not p.exists():
            raise MineError(f"{s}: no such SWMM file")
        from .formats.swmm import read_inp
        return read_inp(p)
    if p.suffix.lower() == ".toml" or p.exists():
        if not p.exists():
            raise MineError(f"{s}: no such mine file")
        from .formats.toml_format import read_mine
        return read_mine(p)
    raise MineError(f"{s}: not a mine file, a SWMM .inp, a built-in mine or synthetic:N[:SEED]; "
                    f"built-in mines are: {', '.join(builtin.names())}")
