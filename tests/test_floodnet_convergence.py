"""Grid convergence of the forecast: arrival times and peak depths on the demo mine settle
as the cells are refined from the default spacing (default settings otherwise)."""
import numpy as np

import mines
from floodnet.model import FloodModel, Scenario, Settings

HOURS = 3.0


def _forecast(dx):
    fm = FloodModel(mines.load("demo"), Scenario(duration=HOURS * 3600, report_interval=1800), Settings(dx=dx))
    return fm.run().summary


def _changes(coarse, fine):
    reached = np.isfinite(fine.arrival_time) & (fine.arrival_time > 60.0)
    arr_c = np.where(np.isfinite(coarse.arrival_time), coarse.arrival_time, HOURS * 3600)
    arrival = np.abs(arr_c[reached] - fine.arrival_time[reached]) / fine.arrival_time[reached]
    wet = fine.max_water_depth > 0.1
    peak = np.abs(coarse.max_water_depth[wet] - fine.max_water_depth[wet]) / fine.max_water_depth[wet]
    return arrival, peak


def test_arrival_times_and_peak_depths_converge_under_refinement():
    dx = Settings().dx                      # the default, 12 m
    s1, s2, s4 = _forecast(dx), _forecast(dx / 2), _forecast(dx / 4)
    arr_a, peak_a = _changes(s1, s2)
    arr_b, peak_b = _changes(s2, s4)
    # the same nodes are reached at every resolution
    assert np.array_equal(np.isfinite(s1.arrival_time), np.isfinite(s4.arrival_time))
    # halving the default cells moves every node's arrival time and peak depth by less than
    # 1.5 % (measured over the 33 nodes reached after the first minute: largest 1.35 % and
    # 0.52 %, median 0.21 % and 0.06 %; before a node's faces took the mean depth of its
    # half segments, kernels.node_face_depth, 1.78 % and 0.78 %). At 20 m cells the largest
    # arrival change was 3.5 % (10 -> 5 m: 1.96 %), which is why the default is 12 m.
    assert arr_a.max() < 0.015 and peak_a.max() < 0.015
    # the second halving changes the answers clearly less than the first (measured ratios:
    # median arrival 0.44, largest peak 0.47), and the largest arrival change shrinks too
    # (0.77: DV1300_1, reached at 970 s, 1.35 % then 1.03 %; it was 1.68 % then 1.00 %, the
    # largest first change then being two headings' at 1.78 %): the scheme converges
    assert np.median(arr_b) < 0.75 * np.median(arr_a)
    assert arr_b.max() < 0.85 * arr_a.max()
    assert peak_b.max() < 0.75 * peak_a.max()
