"""Headless PNG images of the water in a roadway piece (matplotlib, Agg).

Each image has two panels that answer "where is the water and how deep":

* left, a perspective view: the water surface mesh shaded by a light from above (a
  Lambert term on each triangle) and coloured by the depth of each point above the
  floor; the floor and the lower walls drawn in rock greys (the roof and the upper walls
  are left off so that the camera sees in), the stub names at their ends;
* right, the plan: water depth on a grid of one particle spacing, dry floor in light
  grey, the roadways' outline, an arrow where the water enters and where it leaves,
  and each probe's depth and discharge.

Both panels share one depth colour scale (``vmax``), the same for every frame of a run,
so that frames compare.  All triangles go into one ``Poly3DCollection``: matplotlib sorts
polygons for drawing only within a collection, so water and walls in separate ones
would hide each other wrongly.
"""
from __future__ import annotations

import math

import numpy as np

#: depth colour map: light to dark blue, deep water dark
DEPTH_CMAP = "Blues"
CMAP_RANGE = (0.3, 1.0)
LIGHT = np.array([-0.4, -0.5, 1.0]) / np.linalg.norm([-0.4, -0.5, 1.0])
FLOOR_RGB = np.array([0.45, 0.42, 0.38])
WALL_RGB = np.array([0.72, 0.70, 0.66])
DRY_RGB = (0.86, 0.85, 0.82)
#: walls are drawn up to this height above the floor (m), the rest is cut away
WALL_DRAWN_M = 1.0


def depth_colours(depth, vmax):
    """RGBA for depths (m) on the shared scale."""
    import matplotlib

    cmap = matplotlib.colormaps[DEPTH_CMAP]
    lo, hi = CMAP_RANGE
    x = np.clip(np.asarray(depth, float) / vmax, 0.0, 1.0)
    return cmap(lo + (hi - lo) * x)


def _lambert(normals):
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return 0.45 + 0.55 * np.abs(n @ LIGHT)


def _triangles(mesh):
    v = mesh.vertices[mesh.faces]
    return v, np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])


def scene_polygons(water, water_depth, room, room_height, vmax):
    """(polygons, RGBA colours) of water and room triangles for one collection."""
    polys, cols = [], []
    if room is not None and len(room.faces):
        v, n = _triangles(room)
        h = room_height
        keep = h < WALL_DRAWN_M
        floor = np.abs(n[:, 2]) > 0.8 * np.linalg.norm(n, axis=1)
        base = np.where(floor[:, None], FLOOR_RGB, WALL_RGB)
        rgb = base * _lambert(n)[:, None]
        alpha = np.where(floor, 1.0, 0.55)
        polys.append(v[keep])
        cols.append(np.column_stack([rgb, alpha])[keep])
    if water is not None and len(water.faces):
        v, n = _triangles(water)
        d = water_depth[water.faces].mean(axis=1)
        rgba = depth_colours(d, vmax)
        rgba[:, :3] *= _lambert(n)[:, None]
        rgba[:, 3] = 0.95
        polys.append(v)
        cols.append(rgba)
    if not polys:
        return np.zeros((0, 3, 3)), np.zeros((0, 4))
    return np.concatenate(polys), np.clip(np.concatenate(cols), 0.0, 1.0)


def plan_depth(pos, vol, lo, cell, shape):
    """Water depth (m) on a plan grid of ``shape`` (rows along y, columns along x) of cells
    of edge ``cell`` from corner ``lo`` (x, y): the water volume above each cell over its
    area (as the probes measure it); NaN where dry."""
    ny, nx = shape
    grid = np.zeros(nx * ny)
    if len(pos):
        ix = ((pos[:, 0] - lo[0]) / cell).astype(int)
        iy = ((pos[:, 1] - lo[1]) / cell).astype(int)
        ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        np.add.at(grid, iy[ok] * nx + ix[ok], np.asarray(vol)[ok])
    grid = grid.reshape(ny, nx) / cell ** 2
    return np.where(grid > 0, grid, np.nan)


def render_frame(path, *, water, water_depth, room, room_height, plan, plan_extent, footprint,
                 vmax, title, labels=(), arrows=(), probe_text=(), view=(38.0, -60.0), size=(12.0, 5.4), dpi=90):
    """One PNG: the perspective view and the plan.

    ``labels``: (xyz, text) placed in the 3D view; ``arrows``: (x, y, dx, dy, colour) in
    the plan; ``probe_text``: (x, y, text) in the plan; ``footprint``: a boolean plan
    mask of the roadways (same grid as ``plan``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, Normalize
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=size, dpi=dpi)
    ax3 = fig.add_axes([0.0, 0.02, 0.52, 0.88], projection="3d")
    polys, cols = scene_polygons(water, water_depth, room, room_height, vmax)
    # no antialiasing: with it the seams between triangles show as a grid of lines
    coll = Poly3DCollection(polys, facecolors=cols, edgecolors="none", linewidths=0, antialiased=False)
    ax3.add_collection3d(coll)
    pts = polys.reshape(-1, 3) if len(polys) else np.zeros((1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = hi - lo
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    # a true-scale box, the height stretched x2 so that shallow water reads
    ax3.set_box_aspect((max(span[0], 1e-3), max(span[1], 1e-3), max(2.0 * span[2], 1e-3)))
    ax3.view_init(elev=view[0], azim=view[1])
    ax3.set_axis_off()
    for xyz, text in labels:
        ax3.text(*xyz, text, fontsize=8, color="0.15", ha="center")

    ax2 = fig.add_axes([0.56, 0.1, 0.34, 0.78])
    x0, x1, y0, y1 = plan_extent
    bg = np.where(footprint, 1.0, np.nan)
    plan = _resample(plan, footprint.shape)
    ax2.imshow(bg, origin="lower", extent=plan_extent, cmap=ListedColormap([DRY_RGB]), interpolation="nearest")
    rgba = depth_colours(np.nan_to_num(plan), vmax)
    rgba[..., 3] = np.where(np.isfinite(plan) & footprint, 1.0, 0.0)
    ax2.imshow(rgba, origin="lower", extent=plan_extent, interpolation="nearest")
    ax2.contour(np.linspace(x0, x1, footprint.shape[1]), np.linspace(y0, y1, footprint.shape[0]),
                footprint.astype(float), levels=[0.5], colors="0.25", linewidths=1.0)
    for x, y, ddx, ddy, colour in arrows:
        ax2.annotate("", xy=(x + ddx, y + ddy), xytext=(x, y),
                     arrowprops=dict(arrowstyle="-|>", color=colour, lw=3, mutation_scale=22))
    for x, y, text in probe_text:
        ax2.text(x, y, text, fontsize=7.5, ha="center", va="center",
                 bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6", alpha=0.85))
    ax2.set_aspect("equal")
    ax2.set_xlabel("east of the node (m)")
    ax2.set_ylabel("north of the node (m)")
    ax2.set_xlim(x0, x1)
    ax2.set_ylim(y0, y1)
    cax = fig.add_axes([0.92, 0.15, 0.015, 0.68])
    sm = matplotlib.cm.ScalarMappable(norm=Normalize(0, vmax),
                                      cmap=ListedColormap(depth_colours(np.linspace(0, vmax, 64), vmax)))
    cb = fig.colorbar(sm, cax=cax)
    cb.set_label("water depth (m)")
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _resample(grid, shape):
    """A coarse plan grid repeated onto the footprint's finer cells (whole multiples)."""
    ry, rx = shape[0] // grid.shape[0], shape[1] // grid.shape[1]
    g = np.repeat(np.repeat(grid, ry, axis=0), rx, axis=1)
    out = np.full(shape, np.nan)
    out[:g.shape[0], :g.shape[1]] = g[:shape[0], :shape[1]]
    return out


def write_animation(path, frames, seconds_per_frame=0.5):
    """A GIF of the PNG frames (imageio with Pillow); returns the path."""
    import imageio.v2 as imageio

    images = [imageio.imread(f) for f in frames]
    imageio.mimsave(path, images, duration=seconds_per_frame, loop=0)
    return path
