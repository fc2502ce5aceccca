"""Result files of the SPH studies: JSON and a markdown table, each written to a
temporary file first and renamed, so a study stopped half-way leaves no half file."""
from __future__ import annotations

import json
import os


def _atomic(path: str, text: str) -> None:
    tmp = os.path.join(os.path.dirname(path), "." + os.path.basename(path) + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def write_results(out: str, stem: str, data, table: str) -> None:
    """``OUT/STEM.json`` (``data``) and ``OUT/STEM.md`` (``table``); prints the table."""
    _atomic(os.path.join(out, stem + ".json"), json.dumps(data, indent=1))
    _atomic(os.path.join(out, stem + ".md"), table)
    print(table)
