"""Images (coupling.render): the depth scale reads deeper = darker, and an image shows
water where there is water and none where there is none."""
import numpy as np
import pytest

pytest.importorskip("skimage")

from coupling import render
from sph import geometry as geo
from sph.reconstruct import reconstruct
from sph.surface import free_surface

DX = 0.1


def _luminance(rgba):
    return rgba[..., :3] @ np.array([0.299, 0.587, 0.114])


def test_deeper_water_is_darker():
    lum = _luminance(render.depth_colours(np.linspace(0, 1, 11), vmax=1.0))
    assert np.all(np.diff(lum) < 0)
    # beyond the scale the colour saturates instead of wrapping
    assert np.allclose(render.depth_colours([2.0], 1.0), render.depth_colours([1.0], 1.0))


def test_plan_depth_is_volume_over_area():
    # 4 x 4 particles of 0.1 m spacing stacked 3 high over a 0.2 m cell grid: 0.3 m of water
    pts = geo.fluid_block((0, 0, 0), (0.4, 0.4, 0.3), DX, 3)
    vol = np.full(len(pts), DX ** 3)
    assert np.allclose(render.plan_depth(pts, vol, (0, 0), 0.2, (2, 2)), 0.3)
    # a larger grid: dry beyond the water
    g = render.plan_depth(pts, vol, (0, 0), 0.2, (4, 5))
    assert np.allclose(g[:2, :2], 0.3) and np.isnan(g[2:]).all() and np.isnan(g[:, 2:]).all()


def _frame(tmp_path, name, water_pts):
    road = geo.Roadway((0, 0, 0), (6, 0, 0), 2.0, 1.5)
    from sph.reconstruct import march, SurfaceMesh
    lo, h = np.array([-0.5, -1.5, -0.5]), 0.1
    n = (np.array([7.0, 3.0, 2.5]) / h).astype(int)
    grid = lo + np.stack(np.meshgrid(*[np.arange(k) * h for k in n], indexing="ij"), -1).reshape(-1, 3)
    v, f = march(-road(grid).reshape(tuple(n)), lo, h, level=0.0)
    room = SurfaceMesh(v, f)
    room_height = road.local(v[f].mean(axis=1))[2]
    x = np.linspace(-1, 7, 80)
    y = np.linspace(-2, 2, 40)
    X, Y = np.meshgrid(x, y)
    footprint = (X > 0) & (X < 6) & (np.abs(Y) < 1)
    if len(water_pts):
        mask, _ = free_surface(water_pts, DX ** 3, 3, 3 * DX)
        water = reconstruct(water_pts, DX ** 3, mask, DX)
        depth = water.vertices[:, 2]
    else:
        water, depth = None, None
    plan = render.plan_depth(water_pts, np.full(len(water_pts), DX ** 3), (-1, -2), 0.1, (40, 80))
    path = tmp_path / f"{name}.png"
    render.render_frame(path, water=water, water_depth=depth, room=room, room_height=room_height, plan=plan,
                        plan_extent=(-1, 7, -2, 2), footprint=footprint, vmax=0.5, title=name)
    import imageio.v2 as imageio
    return path, imageio.imread(path)[..., :3] / 255.0


def test_water_shows_blue_and_a_dry_roadway_does_not(tmp_path):
    pool = geo.fluid_block((0, -1, 0), (3, 1, 0.4), DX, 3)        # the first half of the roadway, 0.4 m deep
    wet_path, wet = _frame(tmp_path, "wet", pool)
    _, dry = _frame(tmp_path, "dry", np.zeros((0, 3)))
    blue = lambda im: (im[..., 2] - im[..., 0] > 0.25)
    w = wet.shape[1]
    # the plan panel (right half, left of the colour bar) has water pixels only when wet
    assert blue(wet[:, w // 2: int(0.9 * w)]).sum() > 1000
    assert blue(dry[:, w // 2: int(0.9 * w)]).sum() == 0
    # so does the perspective view (left half)
    assert blue(wet[:, : w // 2]).sum() > 1000
    assert blue(dry[:, : w // 2]).sum() == 0
    assert wet_path.stat().st_size < 300_000
