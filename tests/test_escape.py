"""Escape routes and latest departures on hand-made forecasts whose answers are known by hand.

Times are seconds. Answers are compared to 1e-6 s: crossing times come from closed forms
in float64 (round-off ~1e-10 s at these magnitudes), and the solver's own time tolerance
is TOL = 1e-6 s, so agreement to 1e-6 s is exactness, not approximation.
"""
from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest

from coupling import escape as esc
from coupling.escape import Forecast, latest_departure

EXACT = 1e-6   # s, see the module docstring


def make(times, ids, kinds, edges, lengths, node_depth=None, edge_velocity=None, edge_depth=None):
    K, N, E = len(times), len(ids), len(edges)
    nd = np.zeros((K, N)) if node_depth is None else np.asarray(node_depth, float)
    ev = np.zeros((K, E)) if edge_velocity is None else np.asarray(edge_velocity, float)
    ed = np.zeros((K, E)) if edge_depth is None else np.asarray(edge_depth, float)
    return Forecast.from_arrays(np.asarray(times, float), ids, kinds, edges, lengths, nd, ev, ed,
                                edge_id=[f"{ids[a]}-{ids[b]}" for a, b in edges])


# ---------------------------------------------------------------------------------------
# O -- X -- R1 (short, 100 + 100 m) and O -- Y -- R2 (long, 300 + 300 m); X floods:
# depth 0 at t=0, 1.0 at t=1000 -> reaches 0.5 m at t = 500 exactly, and stays.
# ---------------------------------------------------------------------------------------
@pytest.fixture
def two_routes():
    t = [0.0, 1000.0, 5000.0]
    ids = ["O", "X", "R1", "Y", "R2"]
    kinds = ["junction", "junction", "refuge", "junction", "refuge"]
    edges = [(0, 1), (1, 2), (0, 3), (3, 4)]
    nd = np.zeros((3, 5))
    nd[:, 1] = [0.0, 1.0, 1.0]
    return make(t, ids, kinds, edges, [100.0, 100.0, 300.0, 300.0], nd)


def test_short_route_is_used_while_it_is_open(two_routes):
    r = latest_departure(two_routes, "O")
    assert r.now_route == ["O", "X", "R1"]
    assert r.now_arrival == pytest.approx(200.0, abs=EXACT)


def test_route_that_closes_before_you_reach_it_gives_the_other_route(two_routes):
    # Leaving at 400 s the walker would reach X at 500 s, as X reaches 0.5 m: the X-R1
    # roadway needs X passable over [500, 600] -> closed. The long route is dry.
    r = latest_departure(two_routes, "O", now=400.0)
    assert r.now_route == ["O", "Y", "R2"]
    assert r.now_arrival == pytest.approx(1000.0, abs=EXACT)
    assert math.isinf(r.deadline)            # the long route never closes


def test_deadline_of_a_closing_route_is_the_crossing_minus_the_walk(two_routes):
    # Only R1: X-R1 must be left by t=500 (X reaches 0.5 m) -> entered by 400 -> leave O by 300.
    r = latest_departure(two_routes, "O", ["R1"])
    assert r.deadline == pytest.approx(300.0, abs=EXACT)
    assert r.windows == [pytest.approx((0.0, 300.0), abs=EXACT)]
    assert r.route == ["O", "X", "R1"]
    assert r.arrival == pytest.approx(500.0, abs=EXACT)
    assert r.hazard_time == pytest.approx(500.0, abs=EXACT)
    assert "water at node X reaches 0.5 m deep" in r.hazard


def test_no_route_once_the_only_route_has_closed(two_routes):
    r = latest_departure(two_routes, "O", ["R1"], now=350.0)
    assert not r.feasible and r.deadline is None and r.route == []
    assert "NO ROUTE" in esc.format_text(r)


# ---------------------------------------------------------------------------------------
# A gauge that rises then falls. O -- X -- R, 100 m each. The gauge at X: 0 until 3000 s,
# 1.0 m at 7200 s, 0 again at 10800 s, i.e. above 0.5 m on (5100, 9000) by linear
# interpolation. In "reopening" the gauge is at O itself (a dip): nobody can wait there.
# ---------------------------------------------------------------------------------------
GAUGE_T = [0.0, 3000.0, 7200.0, 10800.0, 20000.0]
GAUGE = [0.0, 0.0, 1.0, 0.0, 0.0]


@pytest.fixture
def reopening():
    nd = np.zeros((5, 3))
    nd[:, 0] = GAUGE
    return make(GAUGE_T, ["O", "X", "R"], ["junction", "junction", "refuge"], [(0, 1), (1, 2)], [100.0, 100.0], nd)


def test_route_that_reopens_gives_two_departure_windows(reopening):
    r = latest_departure(reopening, "O")
    # Close: O-X is judged at both its ends while walked, so it must be left by 5100 ->
    # leave O by 5000. Reopen: O passable again from 9000. Bisection would miss the second window.
    assert len(r.windows) == 2
    assert r.windows[0] == pytest.approx((0.0, 5000.0), abs=EXACT)
    assert r.windows[1][0] == pytest.approx(9000.0, abs=EXACT) and math.isinf(r.windows[1][1])
    assert r.deadline == pytest.approx(5000.0, abs=EXACT)
    assert r.reopens == pytest.approx(9000.0, abs=EXACT)
    assert r.hazard_time == pytest.approx(5100.0, abs=EXACT)
    assert "node O" in r.hazard


def test_asking_inside_the_closure_gives_the_reopening(reopening):
    r = latest_departure(reopening, "O", now=6000.0)
    assert r.feasible and r.deadline is None
    assert r.reopens == pytest.approx(9000.0, abs=EXACT)
    assert r.route == ["O", "X", "R"] and r.arrival == pytest.approx(9200.0, abs=EXACT)


def test_flooding_ahead_with_a_dry_start_means_wait_there_and_a_direct_deadline():
    # The gauge at X instead: O stays dry, so waiting at O until X drains always works
    # (no deadline), but walking straight through needs X passable until the walker has
    # crossed X-R: leave by 5100 - 200 = 4900.
    nd = np.zeros((5, 3))
    nd[:, 1] = GAUGE
    fc = make(GAUGE_T, ["O", "X", "R"], ["junction", "junction", "refuge"], [(0, 1), (1, 2)], [100.0, 100.0], nd)
    r = latest_departure(fc, "O")
    assert math.isinf(r.deadline)
    assert r.now_direct_deadline == pytest.approx(4900.0, abs=EXACT)
    late = latest_departure(fc, "O", now=6000.0)
    assert late.legs[0].depart == pytest.approx(9000.0, abs=EXACT)      # waits at O until X drains
    assert late.arrival == pytest.approx(9200.0, abs=EXACT)


# ---------------------------------------------------------------------------------------
# Two refuges: O -- R1 (100 m) and O -- R2 (300 m).
# ---------------------------------------------------------------------------------------
def _two_refuges(r1_cross: float, r2_cross: float | None):
    """The roadway to R1 floods, its depth linear from 0 reaching 0.5 m at r1_cross; the one to
    R2 likewise at r2_cross (None: dry). The refuges themselves stay dry: a refuge that floods
    is no refuge (test_a_refuge_that_floods_is_not_a_safe_place)."""
    t = sorted({0.0, 2 * r1_cross, 2 * (r2_cross or r1_cross), 1e5})   # the kinks of min(t / 2c, 1)
    ed = np.zeros((len(t), 2))
    ed[:, 0] = np.minimum(np.array(t) / (2 * r1_cross), 1.0)
    if r2_cross is not None:
        ed[:, 1] = np.minimum(np.array(t) / (2 * r2_cross), 1.0)
    return make(t, ["O", "R1", "R2"], ["junction", "refuge", "refuge"], [(0, 1), (0, 2)], [100.0, 300.0],
                edge_depth=ed)


def test_nearer_refuge_closes_farther_stays_open():
    fc = _two_refuges(250.0, None)
    r = latest_departure(fc, "O")
    assert math.isinf(r.deadline)                      # R2 is always reachable
    assert r.now_route == ["O", "R1"]                  # but R1 is nearer while open (R1 at 100 s: 0.2 m)
    later = latest_departure(fc, "O", now=200.0)       # R1 closed: 200 + 100 > 250
    assert later.now_route == ["O", "R2"] and later.now_arrival == pytest.approx(500.0, abs=EXACT)
    only_r1 = latest_departure(fc, "O", ["R1"])
    assert only_r1.deadline == pytest.approx(150.0, abs=EXACT)


def test_deadline_is_set_by_the_refuge_that_stays_open_longest():
    fc = _two_refuges(250.0, 2000.0)
    r = latest_departure(fc, "O")
    assert r.deadline == pytest.approx(2000.0 - 300.0, abs=EXACT)
    assert r.route == ["O", "R2"] and r.destination == "R2"
    assert "depth in roadway O-R2" in r.hazard


# ---------------------------------------------------------------------------------------
# Walk speed and exactness against interpolated crossings
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("speed", [0.75, 1.0, 2.0])
def test_deadline_scales_with_walk_speed(speed):
    # the one roadway, 600 m, reaches 0.5 m at t = 1000 s: deadline = 1000 - 600 / v.
    fc = make([0.0, 2000.0], ["O", "R"], ["junction", "refuge"], [(0, 1)], [600.0], edge_depth=[[0.0], [1.0]])
    r = latest_departure(fc, "O", walk_speed=speed)
    assert r.deadline == pytest.approx(1000.0 - 600.0 / speed, abs=EXACT)
    assert r.arrival == pytest.approx(1000.0, abs=EXACT)


def test_too_slow_a_walker_has_no_route():
    fc = make([0.0, 2000.0], ["O", "R"], ["junction", "refuge"], [(0, 1)], [600.0], edge_depth=[[0.0], [1.0]])
    r = latest_departure(fc, "O", walk_speed=0.5)       # 1200 s of walking > 1000 s available
    assert not r.feasible


def test_depth_crossing_between_irregular_reports_is_exact():
    t = np.array([0.0, 137.5, 911.3, 2000.0])
    h = np.array([0.0, 0.12, 0.93, 0.93])
    t_cross = 137.5 + (0.5 - 0.12) / (0.93 - 0.12) * (911.3 - 137.5)   # by hand: linear interpolation
    fc = make(t, ["O", "R"], ["junction", "refuge"], [(0, 1)], [250.0], edge_depth=h[:, None])
    r = latest_departure(fc, "O")
    assert r.deadline == pytest.approx(t_cross - 250.0, abs=EXACT)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_depth_velocity_hazard_crossing_is_exact(sign):
    # Roadway depth 0.2 -> 0.4 m and speed 1 -> 2 m/s over [0, 1000]: h·v = 0.6 where
    # 2e-7 t^2 + 4e-4 t - 0.4 = 0 (depth alone never reaches 0.5 m). Flow direction is irrelevant.
    t_star = (-4e-4 + math.sqrt(4e-4 ** 2 + 4 * 2e-7 * 0.4)) / (2 * 2e-7)
    fc = make([0.0, 1000.0], ["O", "R"], ["junction", "refuge"], [(0, 1)], [100.0],
              edge_velocity=sign * np.array([[1.0], [2.0]]), edge_depth=[[0.2], [0.4]])
    r = latest_departure(fc, "O")
    assert r.deadline == pytest.approx(t_star - 100.0, abs=EXACT)
    assert "depth x velocity" in r.hazard


def test_thresholds_can_be_overridden():
    fc = make([0.0, 2000.0], ["O", "R"], ["junction", "refuge"], [(0, 1)], [100.0], edge_depth=[[0.0], [1.0]])
    r = latest_departure(fc, "O", impassable_depth=0.3)     # crossing at 600 s instead of 1000 s
    assert r.deadline == pytest.approx(500.0, abs=EXACT)


# ---------------------------------------------------------------------------------------
# Waiting
# ---------------------------------------------------------------------------------------
def _wait_case(x_floods: bool):
    # O -- X -- R, 100 m each. The X-R roadway's deepest point floods: 0 -> 1 m over
    # [0, 1000], back to 0 at 2000: above 0.5 m on (500, 1500).
    t = [0.0, 1000.0, 2000.0, 9000.0]
    ed = np.zeros((4, 2))
    ed[:, 1] = [0.0, 1.0, 0.0, 0.0]
    nd = np.zeros((4, 3))
    if x_floods:                     # X itself: 0.5 m at t = 1000 and above after
        nd[:, 1] = [0.0, 0.5, 1.0, 1.0]
    return make(t, ["O", "X", "R"], ["junction", "junction", "refuge"], [(0, 1), (1, 2)], [100.0, 100.0],
                nd, edge_depth=ed)


def test_waiting_at_a_dry_node_for_a_roadway_to_drain():
    r = latest_departure(_wait_case(False), "O", now=450.0)
    assert math.isinf(r.deadline)
    assert r.route == ["O", "X", "R"]
    wait_leg = r.legs[1]
    assert wait_leg.arrive == pytest.approx(550.0, abs=EXACT)
    assert wait_leg.depart == pytest.approx(1500.0, abs=EXACT)     # the roadway drains below 0.5 m
    assert r.arrival == pytest.approx(1600.0, abs=EXACT)


def test_no_waiting_where_the_node_itself_floods():
    # X reaches 0.5 m at 1000, before the roadway drains (1500): nobody can wait at X, and
    # X-R must be entered by 400 (left by 500, when its deepest point reaches 0.5 m).
    # Waiting at O does not help either: after 1000 X is impassable for good.
    r = latest_departure(_wait_case(True), "O")
    assert r.windows == [pytest.approx((0.0, 300.0), abs=EXACT)]


# ---------------------------------------------------------------------------------------
# Edge cases
# ---------------------------------------------------------------------------------------
def test_origin_that_is_safe_needs_no_route(two_routes):
    r = latest_departure(two_routes, "R1")
    assert r.route == ["R1"] and math.isinf(r.deadline)


def test_unknown_node_names_close_matches(two_routes):
    with pytest.raises(KeyError, match="did you mean R1"):
        latest_departure(two_routes, "R11")


def test_bad_walk_speed_is_refused(two_routes):
    with pytest.raises(ValueError, match="walk speed"):
        latest_departure(two_routes, "O", walk_speed=0.0)


def test_result_serialises_to_json(reopening):
    import json
    d = json.loads(json.dumps(latest_departure(reopening, "O").to_dict()))
    assert d["deadline_s"] == pytest.approx(5000.0, abs=EXACT) and d["windows_s"][1][1] == "inf"


# ---------------------------------------------------------------------------------------
# The streamed passable sets against the per-column reference, across slab boundaries
# ---------------------------------------------------------------------------------------
def test_streamed_sets_equal_reference_sets_across_slabs(monkeypatch):
    rng = np.random.default_rng(7)
    K, E = 41, 30
    t = np.cumsum(rng.uniform(10, 200, K))
    ed = np.clip(rng.normal(0.45, 0.25, (K, E)), 0, None)
    ev = rng.normal(0.0, 1.5, (K, E))
    ed[:, 0] = 0.5            # exactly at the threshold: never passable
    ed[5, 1] = 0.5            # touches the threshold at one report time
    fc = Forecast.from_arrays(t, [f"n{i}" for i in range(E + 1)], ["junction"] * (E + 1),
                              [(i, i + 1) for i in range(E)], np.ones(E), np.zeros((K, E + 1)), ev, ed)
    monkeypatch.setattr(esc, "SLAB_VALUES", 7 * E)     # several slabs, rows carried across them
    net = esc._Net(fc, 1.0, 0.5, 0.6, fc.reader())
    for j in range(E):
        ref = esc._passable_set(t, [esc._Cond("d", "lin", ed[:, j], 0.5), esc._Cond("dv", "prod", ed[:, j], 0.6, ev[:, j])])[0]
        got = net.edge_ok(j)
        assert len(got) == len(ref), (j, got, ref)
        for (a, b), (c, d) in zip(got, ref):
            assert a == pytest.approx(c, abs=EXACT) and (b == d or b == pytest.approx(d, abs=EXACT))


# ---------------------------------------------------------------------------------------
# Random networks: every route returned obeys the rule (soundness), and every departure
# that some simple path makes without waiting lies in a feasible window (completeness).
# The checker is independent of the solver: the largest value of a condition over a time
# interval is taken at the interval ends, the report times inside, or (for h·v) the
# vertex of the quadratic in each report interval.
# ---------------------------------------------------------------------------------------
def _max_over(t, a, b, lo, hi):
    """max over [lo, hi] of a(t) (b None) or |a(t) b(t)|, series linear between times t."""
    pts = [lo, hi] + [x for x in t if lo < x < hi]
    if b is not None:
        for k in range(len(t) - 1):
            t0, t1 = t[k], t[k + 1]
            da, db = (a[k + 1] - a[k]) / (t1 - t0), (b[k + 1] - b[k]) / (t1 - t0)
            if da * db != 0:
                s = -(a[k] * db + b[k] * da) / (2 * da * db)
                if 0 < s < t1 - t0 and lo < t0 + s < hi:
                    pts.append(t0 + s)
    pts = np.array(pts)
    va = np.interp(pts, t, a)
    return float(np.max(va if b is None else np.abs(va * np.interp(pts, t, b))))


def _random_case(seed):
    rng = np.random.default_rng(seed)
    n = 7
    g = nx.connected_watts_strogatz_graph(n, 3, 0.4, seed=seed)
    edges = sorted(g.edges())
    K = 12
    t = np.cumsum(rng.uniform(50, 150, K)) - 50
    nd = np.clip(rng.normal(0.3, 0.3, (K, n)), 0, None)
    ed = np.clip(rng.normal(0.3, 0.3, (K, len(edges))), 0, None)
    # speeds such that the nodes' depth x speed (their fastest roadway's) closes some nodes
    # some of the time, not all of them all the time
    ev = rng.normal(0, 0.8, (K, len(edges)))
    kinds = ["junction"] * n
    kinds[n - 1] = "refuge"
    kinds[n - 2] = "outlet"
    if seed % 2 == 0:
        nd[:, 0] = np.minimum(nd[:, 0], 0.2)      # the origin always passable (else it floods and drains)
    lengths = rng.uniform(30, 150, len(edges))
    fc = Forecast.from_arrays(t, [f"n{i}" for i in range(n)], kinds, edges, lengths, nd, ev, ed)
    return fc, t, nd, ed, ev, edges, lengths


def _node_speed(ev, edges, n):
    """At each report, a node's fastest roadway (|v|, m/s): the speed of its depth x speed."""
    u = np.zeros((ev.shape[0], n))
    for j, (a, b) in enumerate(edges):
        u[:, a] = np.maximum(u[:, a], np.abs(ev[:, j]))
        u[:, b] = np.maximum(u[:, b], np.abs(ev[:, j]))
    return u


def _node_ok_over(t, nd, ev, edges, i, lo, hi, margin=0.0):
    u = _node_speed(ev, edges, nd.shape[1])
    return (_max_over(t, nd[:, i], None, lo, hi) < 0.5 - margin
            and _max_over(t, nd[:, i], u[:, i], lo, hi) < 0.6 - margin)


def _edge_ok_over(t, nd, ed, ev, edges, j, lo, hi, margin=0.0):
    a, b = edges[j]
    return (_node_ok_over(t, nd, ev, edges, a, lo, hi, margin) and _node_ok_over(t, nd, ev, edges, b, lo, hi, margin)
            and _max_over(t, ed[:, j], None, lo, hi) < 0.5 - margin
            and _max_over(t, ed[:, j], ev[:, j], lo, hi) < 0.6 - margin)


@pytest.mark.parametrize("seed", range(16))
def test_random_networks_routes_are_valid_and_windows_complete(seed):
    fc, t, nd, ed, ev, edges, lengths = _random_case(seed)
    targets = {5, 6}
    eidx = {tuple(sorted(e)): j for j, e in enumerate(edges)}
    r = latest_departure(fc, "n0")
    net = esc._Net(fc, 1.0, 0.5, 0.6, fc.reader())
    targets = {i for i in targets if net.safe_from(i) is not None}     # as latest_departure takes them
    G = net.reach_sets(targets)
    inside = 1e-4   # s: closed-interval ends are passable by the rule; check just inside them
    for tdep in np.linspace(t[0], t[-1], 60):
        in_window = any(lo - EXACT <= tdep <= hi + EXACT for lo, hi in r.windows)
        # completeness: any simple path walked without waiting, with a margin on the thresholds
        for path in nx.all_simple_paths(nx.Graph(edges), 0, list(targets)):
            s, ok = tdep, True
            for u, v in zip(path[:-1], path[1:]):
                j = eidx[tuple(sorted((u, v)))]
                if not _edge_ok_over(t, nd, ed, ev, edges, j, s, s + lengths[j], margin=1e-9):
                    ok = False
                    break
                s += lengths[j]
            # a safe place must stay passable from the arrival to the end of the forecast
            if ok and _node_ok_over(t, nd, ev, edges, path[-1], s, t[-1], margin=1e-9):
                assert in_window, (seed, tdep, path, r.windows)
                break
        # soundness: the route the solver gives for this departure obeys the rule
        if in_window:
            found = net.earliest_arrival(0, float(tdep), targets, G)
            assert found is not None, (seed, tdep)
            prev_end = tdep
            for j, a, t_arr, s, arr in found[1]:
                assert t_arr == pytest.approx(prev_end, abs=EXACT)
                assert s >= t_arr - EXACT and arr == pytest.approx(s + lengths[j], abs=EXACT)
                if s - t_arr > 2 * inside:                                # waited at node a
                    assert _node_ok_over(t, nd, ev, edges, a, t_arr + inside, s - inside)
                if lengths[j] > 2 * inside:
                    assert _edge_ok_over(t, nd, ed, ev, edges, j, s + inside, arr - inside)
                prev_end = arr
            assert found[0] in targets
            assert _node_ok_over(t, nd, ev, edges, found[0], prev_end + inside, t[-1])


# ---------------------------------------------------------------------------------------
# Found by a review against the model's own answers (2026-12-22)
# ---------------------------------------------------------------------------------------
def test_a_junction_crossed_by_a_fast_stream_is_impassable_by_depth_times_speed():
    # O -- B -- R1 (100 + 100 m), O -- Y -- R2 (300 + 300 m); a stream passes B along
    # U -- B -- W at 4 m/s, 0.2 m deep at B: 0.8 m2/s >= 0.6, though 0.2 m < 0.5 m
    t = [0.0, 5000.0]
    ids = ["O", "B", "R1", "Y", "R2", "U", "W"]
    kinds = ["junction", "junction", "refuge", "junction", "refuge", "junction", "junction"]
    edges = [(0, 1), (1, 2), (0, 3), (3, 4), (5, 1), (1, 6)]
    nd = np.zeros((2, 7))
    nd[:, 1] = 0.2
    ev = np.zeros((2, 6))
    ev[:, 4] = ev[:, 5] = 4.0
    fc = make(t, ids, kinds, edges, [100.0, 100.0, 300.0, 300.0, 50.0, 50.0], nd, ev)
    r = latest_departure(fc, "O")
    assert r.now_route == ["O", "Y", "R2"]
    # at 2 m/s the stream is 0.4 m2/s: B is passable and the short way is taken
    ev[:, 4] = ev[:, 5] = 2.0
    fc = make(t, ids, kinds, edges, [100.0, 100.0, 300.0, 300.0, 50.0, 50.0], nd, ev)
    assert latest_departure(fc, "O").now_route == ["O", "B", "R1"]


def test_the_models_own_impassable_time_closes_a_node_the_reports_close_late():
    # reports every 600 s; X's depth 0 at 0 s, 0.6 m at 600 s: interpolated, 0.5 m at
    # 500 s; the model, stepping every few seconds, found 0.5 m at 300 s (a fast rise
    # that then levelled off). The walk to R through X (100 + 100 m) must leave by 200 s.
    t = [0.0, 600.0, 1200.0]
    nd = np.zeros((3, 3))
    nd[:, 1] = [0.0, 0.6, 0.6]
    kw = dict(edge_id=["O-X", "X-R"])
    base = Forecast.from_arrays(t, ["O", "X", "R"], ["junction", "junction", "refuge"], [(0, 1), (1, 2)],
                                [100.0, 100.0], nd, np.zeros((3, 2)), np.zeros((3, 2)), **kw)
    assert latest_departure(base, "O").deadline == pytest.approx(300.0, abs=EXACT)   # 500 - 200
    exact = Forecast.from_arrays(t, ["O", "X", "R"], ["junction", "junction", "refuge"], [(0, 1), (1, 2)],
                                 [100.0, 100.0], nd, np.zeros((3, 2)), np.zeros((3, 2)),
                                 impassable_time=[np.nan, 300.0, np.nan], **kw)
    assert latest_departure(exact, "O").deadline == pytest.approx(100.0, abs=EXACT)  # 300 - 200
    # other thresholds than the forecast's: the model's time does not apply to them
    r = latest_departure(exact, "O", impassable_depth=0.55)
    assert r.deadline == pytest.approx(550.0 - 200.0, abs=EXACT)


def test_no_one_walks_up_a_shaft_and_its_station_is_where_the_cage_takes_people_out():
    # FACE -- 200 m level -- STATION (z 0) -- 100 m vertical shaft -- TOP (shaft_top, z 100)
    t = [0.0, 3600.0]
    ids, kinds = ["FACE", "STATION", "TOP"], ["junction", "junction", "shaft_top"]
    fc = Forecast.from_arrays(t, ids, kinds, [(0, 1), (1, 2)], [200.0, 100.0], np.zeros((2, 3)),
                              np.zeros((2, 2)), np.zeros((2, 2)), node_z=[0.0, 0.0, 100.0],
                              edge_id=["LEVEL", "SHAFT"])
    assert list(fc.shafts()) == [False, True] and fc.shaft_stations() == [1]
    r = latest_departure(fc, "FACE")
    assert r.route == ["FACE", "STATION"] and r.arrival == pytest.approx(200.0, abs=EXACT)
    assert r.shaft_stations == ["STATION"] and "cage" in esc.format_text(r)
    # asked for the shaft top itself, there is no walking route: the shaft is not walked
    assert not latest_departure(fc, "FACE", ["TOP"]).feasible


def test_a_refuge_that_floods_is_not_a_safe_place():
    # R1 (100 m) floods from 700 s to 2 m; R2 (300 m) stays dry
    t = [0.0, 600.0, 1200.0, 3600.0]
    nd = np.zeros((4, 3))
    nd[:, 1] = [0.0, 0.3, 1.0, 2.0]
    fc = make(t, ["O", "R1", "R2"], ["junction", "refuge", "refuge"], [(0, 1), (0, 2)], [100.0, 300.0], nd)
    r = latest_departure(fc, "O")
    assert r.now_route == ["O", "R2"] and any("R1 is not counted as a safe place" in n for n in r.notes)
    # standing in it, one must leave it, not be told it is safe
    inside = latest_departure(fc, "R1")
    assert inside.route[:2] == ["R1", "O"] and inside.destination == "R2"
    assert inside.deadline == pytest.approx(600.0 + (0.5 - 0.3) / 0.7 * 600.0 - 100.0, abs=EXACT)


def test_a_deadline_already_passed_is_reported_as_passed_not_as_never():
    fc = make([0.0, 2000.0], ["O", "R"], ["junction", "refuge"], [(0, 1)], [600.0], edge_depth=[[0.0], [1.0]])
    r = latest_departure(fc, "O", now=500.0)          # the deadline was 1000 - 600 = 400 s
    assert not r.feasible and r.last_deadline == pytest.approx(400.0, abs=EXACT)
    assert "the last departure that got through was T+00:06:40" in r.message


def test_a_deadline_is_shown_to_the_second_before_it():
    # 91.8 s rounded to T+00:01:32 would send the walker out too late
    assert esc.fmt_time(91.8, deadline=True) == "T+00:01:31"
    assert esc.fmt_time(91.8) == "T+00:01:32"
    assert esc.fmt_time(92.0, deadline=True) == "T+00:01:32"


def test_a_walker_standing_in_water_is_told_so():
    nd = np.zeros((2, 2))
    nd[:, 0] = 0.7
    fc = make([0.0, 1000.0], ["O", "R"], ["junction", "refuge"], [(0, 1)], [100.0], nd)
    r = latest_departure(fc, "O")
    assert not r.feasible and any("O itself is impassable" in n for n in r.notes)
    assert "O itself is impassable" in esc.format_text(r)
