"""Triangle meshes to PLY, OBJ and VTU through meshio: the water surface at each output
time and the roadway's wall geometry, in one coordinate frame so that they open together
(ParaView: open the .vtu files; Blender: import the .ply or .obj files).

Point data (e.g. ``depth_m``) goes into PLY and VTU; OBJ carries the geometry only.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

MESH_FORMATS = ("ply", "obj", "vtu")


def write_mesh(stem: str | Path, vertices, faces, point_data: dict | None = None,
               formats=MESH_FORMATS) -> list[Path]:
    """Write ``stem.ply``, ``stem.obj``, ``stem.vtu``; returns the paths written."""
    import meshio

    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    # 32-bit indices: PLY readers (and meshio's writer) take no 64-bit ones
    faces = np.asarray(faces, dtype=np.int32).reshape(-1, 3)
    data = {k: np.asarray(v, dtype=np.float64) for k, v in (point_data or {}).items()}
    for k, v in data.items():
        if len(v) != len(vertices):
            raise ValueError(f"point data {k!r} has {len(v)} values for {len(vertices)} vertices")
    mesh = meshio.Mesh(vertices, [("triangle", faces)], point_data=data)
    out = []
    for fmt in formats:
        if fmt not in MESH_FORMATS:
            raise ValueError(f"unknown mesh format {fmt!r}; use one of {', '.join(MESH_FORMATS)}")
        path = Path(f"{stem}.{fmt}")
        meshio.write(path, mesh, file_format=fmt if fmt != "obj" else "obj")
        out.append(path)
    return out
