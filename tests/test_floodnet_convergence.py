"""Grid convergence of the forecast: arrival times and peak depths on the demo mine settle
as the cells are refined (default settings otherwise)."""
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
    s20, s10, s5 = _forecast(20.0), _forecast(10.0), _forecast(5.0)
    arr_a, peak_a = _changes(s20, s10)
    arr_b, peak_b = _changes(s10, s5)
    # the same nodes are reached at every resolution
    assert np.array_equal(np.isfinite(s20.arrival_time), np.isfinite(s5.arrival_time))
    # halving the default 20 m cells moves the typical arrival time and peak depth by less
    # than 2 % (measured: 0.70 % and 0.32 %)
    assert np.median(arr_a) < 0.02 and np.median(peak_a) < 0.02
    # but not every node's: the largest arrival change is 3.5 % (DH700W3_2, a dead-end
    # heading the water reaches after an hour; 7 of the 39 nodes reached move by 2-3.5 %,
    # 4.5 % before the limited face depth). Guard the measured value with 0.5 % of room.
    assert arr_a.max() < 0.04
    # halving 10 m cells moves every node's arrival and peak depth by less than 2 %
    # (measured: largest 1.74 % and 0.79 %; median 0.39 % and 0.10 %)
    assert arr_b.max() < 0.02 and peak_b.max() < 0.02
    # the second halving changes the answers clearly less than the first (measured ratios
    # 0.3-0.6): the scheme converges
    assert np.median(arr_b) < 0.75 * np.median(arr_a)
    assert arr_b.max() < 0.75 * arr_a.max()
    assert peak_b.max() < 0.75 * peak_a.max()
