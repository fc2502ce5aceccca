"""Hybrid 1D-3D study: network-only, hybrid online and full-3D SPH on scenes small
enough for full-3D SPH (issue: hybrid coupling).

Scenes (all start dry, a constant 1 m^3/s inrush):
  tee     -- an inrush heading runs 20 m into a T: straight on 20 m east, a side branch
             20 m north at 90 degrees, both falling 0.5 % to free outlets;
  fork    -- the paper's fork (built-in ``scene_fork``): a 30 m stem, a Y into two 30 m
             branches of unequal slope (1 % and 2 %);
  inrush  -- the inrush point: water bursts in at the dead end of a level 25 m heading
             (patch at the inrush node) and runs to a free outlet.

Models:
  network  -- floodnet alone at dx 20 m (one cell per roadway), 5 m and 1.25 m;
  hybrid   -- an online SPH patch at the junction (at the inrush node for ``inrush``), the
              network around it at dx 1.25 m (HYBRID_NET_DX: when water reaches the patch is
              the network's front arriving there, which 5 m cells bring 2 s early over the
              scenes' 10-16 m of roadway upstream; at 20 m a roadway is a single face and its
              far end sets the water at the patch's outlet);
  closure  -- the same patch run alone to quasi-steady, the node a junction table;
  full-3D  -- SPH over the whole scene: the same roadway pieces with every stub as long
              as its roadway, water entering through an emitter at the inrush end and
              leaving through free outlets.

Each is run with the scene's Manning n (0.030; the SPH walls are rock of that n, docs/sph.md)
and with n matched to what the full-3D SPH's roadways show (``sph_manning``: the rough-wall
law resists a stream one or two particles deep less than Manning's formula), so that the
coupling's own error shows apart from the two models' roadway friction.

Measured at each outflow stub's end (where the hybrid's patch hands over): the
discharge split (share of the outflow, mean over the last AVG_S seconds), the arrival
time (depth >= 0.05 m) and the mean depth over the last AVG_S; and the wall time.
Errors are against full-3D. The hybrid online reads its patch's own water there while
the patch runs (``stub_end_probes``), the network's interface node after that. A last
column gives each depth against the steady 1D depth of full-3D's discharge in that
roadway (``manning_depths``: Manning with the scene's n and the critical depth at the
outlet, integrated along the roadway), which carries neither model's discretisation:
it says how far each one, full-3D included, is from what the roughness implies.

    python benchmarks/hybrid_study.py [--dx 0.25] [--duration 50] [--scenes tee fork inrush]
        [--only-hybrid]     (rerun the online hybrid rows only, the rest kept from --out)
        [--refine DX]       (only full-3D again at a finer DX, a refined reference kept in --out)
        [--refine DX --refine-hybrid [--net-dx M]]   (and the hybrid with its patch at DX)
        [--refine DX --refine-closure]   (and the closure hybrid, its patch measured at DX)
        [--same-slab --duration 30]   (only full-3D read where the hybrid reads: arrivals)

prints a table and writes docs/hybrid_study.json and docs/hybrid_study.png.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from floodnet_bench import load as load_average, machine_facts  # noqa: E402

import mines  # noqa: E402
from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway  # noqa: E402

AVG_S = 20.0           # s, the window the split and depths are averaged over, at the end
SAMPLE_S = 0.1         # s, probe sampling
ARRIVAL_M = 0.05
RECT = CrossSection("rectangle", 3.6, 3.0)
N_ROCK = 0.030
#: m, the network's cell length around the hybrid's patch: 5 m cells smear the network's
#: front over the 10-16 m of roadway upstream of the patch and it reaches the patch 2.1-2.4 s
#: early (arrivals 8.5-10.5 % early against the refined full-3D, 2.1-4.5 % at 1.25 m); the
#: network costs under a second at either
HYBRID_NET_DX = 1.25


def scene(name: str) -> tuple[Mine, str]:
    """(mine, patch node)."""
    if name == "fork":
        return mines.load("scene_fork"), "FORK"
    m = Mine(name=f"study_{name}")
    if name == "tee":
        m.nodes = [Node("IN", 0, 0, 0.0), Node("T", 20, 0, -0.1),
                   Node("EAST", 40, 0, -0.2, "outlet", outlet="free"),
                   Node("NORTH", 20, 20, -0.2, "outlet", outlet="free")]
        m.roadways = [Roadway("STEM", "IN", "T", RECT, manning_n=N_ROCK),
                      Roadway("E", "T", "EAST", RECT, manning_n=N_ROCK),
                      Roadway("N", "T", "NORTH", RECT, manning_n=N_ROCK)]
        m.inrushes = [Inrush("IN", Hydrograph("constant", rate=1.0))]
        return m, "T"
    if name == "inrush":
        m.nodes = [Node("IN", 0, 0, 0.0), Node("END", 25, 0, -0.05, "outlet", outlet="free")]
        m.roadways = [Roadway("H", "IN", "END", RECT, manning_n=N_ROCK)]
        m.inrushes = [Inrush("IN", Hydrograph("constant", rate=1.0))]
        return m, "IN"
    raise SystemExit(f"unknown scene {name!r}")


def probe_points(mine: Mine, node: str):
    """(roadway, chainage from the node in plan m) of each outflow stub's end."""
    from mines.pieces import build_piece
    pc = build_piece(mine, node)
    return [(s.roadway, s.length) for s in pc.outflow_stubs], pc


class Series:
    def __init__(self, names):
        self.names = names
        self.t, self.depth, self.q = [], [], []

    def add(self, t, depth, q):
        self.t.append(t); self.depth.append(depth); self.q.append(q)

    def metrics(self, t_end):
        t = np.array(self.t)
        d = np.array(self.depth)
        q = np.array(self.q)
        late = t > t_end - AVG_S
        qm = q[late].mean(axis=0)
        share = qm / qm.sum() if qm.sum() > 0 else qm * np.nan
        arr = []
        for k in range(len(self.names)):
            hit = np.nonzero(d[:, k] >= ARRIVAL_M)[0]
            arr.append(float(t[hit[0]]) if len(hit) else float("nan"))
        return {"share": share.tolist(), "discharge_m3s": qm.tolist(), "arrival_s": arr,
                "depth_m": d[late].mean(axis=0).tolist()}


# ---------------------------------------------------------------------- network alone
def network_probe(model, mine, node, road, s_plan):
    """(depth m, discharge m^3/s away from the node) in the network at chainage s."""
    net = model.net
    rd = [r.id for r in mine.roadways].index(road)
    r = mine.roadways[rd]
    L = float(net.r_length[rd])
    idx = mine.node_index()
    a, b = mine.nodes[idx[r.from_node]], mine.nodes[idx[r.to_node]]
    plan = math.hypot(a.x - b.x, a.y - b.y)
    s = s_plan * L / plan
    if r.from_node != node:
        s = L - s
    n = int(net.r_ncell[rd])
    seg = L / (n + 1)
    # the nearest volume: a cell (centres at k * seg) or an end node
    k = int(round(s / seg))
    if k <= 0:
        v = idx[r.from_node]
    elif k >= n + 1:
        v = idx[r.to_node]
    else:
        v = int(net.r_cell0[rd]) + k - 1
    depth = float(model.node_depth()[v]) if v < net.n_nodes else max(float(model.eta[v] - net.vbed[v]), 0.0) \
        if model.V[v] > 0 else 0.0
    j = min(max(int(s / seg), 0), n)
    q = float(model.Q[int(net.r_face0[rd]) + j])
    return depth, (q if r.from_node == node else -q)


def run_network(mine, node, points, duration, dx):
    from floodnet.model import FloodModel, Scenario, Settings
    model = FloodModel(mine, Scenario(duration=duration, report_interval=duration), Settings(dx=dx))
    ser = Series([p[0] for p in points])
    w0 = time.perf_counter()
    t = 0.0
    while t < duration - 1e-9:
        t = min(t + SAMPLE_S, duration)
        model.advance_to(t)
        vals = [network_probe(model, mine, node, r, s) for r, s in points]
        ser.add(t, [v[0] for v in vals], [v[1] for v in vals])
    wall = time.perf_counter() - w0
    return {**ser.metrics(duration), "wall_s": wall, "balance_rel": abs(model.mass_balance_error()) /
            max(model.inflow_volume, 1e-300)}


# ---------------------------------------------------------------------- hybrid
def run_hybrid(mine, node, points, duration, dx_sph, interval, mode="online", cache=None, net_dx=HYBRID_NET_DX):
    """The hybrid on ``mine``; the patch's SPH walls keep the scene's roughness
    (``N_ROCK``, every scene's n) when ``mine`` carries the matched n, which is meant for
    the network alone."""
    from floodnet.model import Scenario, Settings
    from coupling.hybrid import HybridModel
    w0 = time.perf_counter()
    h = HybridModel(mine, Scenario(duration=duration, report_interval=duration), Settings(dx=net_dx), [node],
                    dx=dx_sph,
                    interval=interval, modes={node: mode}, closure_cache=cache, patch_wall_manning_n=N_ROCK)
    p = h.patches[0]
    by_road = {i.roadway: i for i in p.interfaces}
    end = stub_end_probes(p, [r for r, _ in points], h._scheme.rc_over_dx * dx_sph) if mode == "online" else None
    if end is not None:
        p.observers.append(end)
    ser = Series([q[0] for q in points])
    t = 0.0
    sph_reads = 0
    while t < duration - 1e-9:
        t0, t = t, min(t + max(SAMPLE_S, interval), duration)
        h.advance_to(t)
        rates = [by_road[r].last_rate for r, _ in points]
        # rows every SAMPLE_S, as full-3D's: an arrival read once per coupling interval
        # came up to an interval late (the heading's 3.6 s front read as 4.0 s)
        n_sub = max(int(round((t - t0) / SAMPLE_S)), 1)
        samples = end.take() if end is not None else []
        if samples:
            # the patch ran this interval: the stub's end is the patch's water
            sph_reads += 1
            ts = np.array([r[0] for r in samples])
            vals = np.array([r[1] for r in samples])
            last = vals[0]
            for b in range(n_sub):
                tb = t0 + (b + 1) * (t - t0) / n_sub
                sel = (ts > tb - (t - t0) / n_sub + 1e-9) & (ts <= tb + 1e-9)
                last = vals[sel].mean(axis=0) if sel.any() else last
                ser.add(tb, list(last), rates)
        else:
            depth = h.net.node_depth()
            depth_at = [float(depth[by_road[r].net_index]) for r, _ in points]
            for b in range(n_sub):
                ser.add(t0 + (b + 1) * (t - t0) / n_sub, depth_at, rates)
    wall = time.perf_counter() - w0
    bal = h.balance()
    extra = {}
    if mode == "closure":
        extra = {"measurements": [{"q_in": e.q_in, "shares": e.shares, "steady": e.steady, "sim_s": e.sim_time_s,
                                   "wall_s": e.wall_s, "cached": e.cached} for e in p.measurements]}
    if end is not None:
        extra["depth_from_patch_intervals"] = sph_reads
    return {**ser.metrics(duration), **extra, "wall_s": wall, "sph_wall_s": p.wall_s, "sph_steps": p.steps,
            "particles": p.peak_particles, "balance_rel": abs(bal["imbalance_m3"]) / max(bal["inflow_m3"], 1e-300),
            "interface_mismatch_m3": max(abs(i["mismatch_m3"]) for i in bal["interfaces"])}


class StubEndSamples:
    """Observer: each probe's depth (m) every ``detail.PROBE_SAMPLE_S`` s, kept with its time
    until ``take`` (the study bins them into its SAMPLE_S rows)."""

    def __init__(self, probes):
        from coupling import detail
        self.probes = probes
        self.interval = detail.PROBE_SAMPLE_S
        self.rows = []

    def __call__(self, sim):
        from sph.particles import FLUID
        pa = sim.particles
        fl = pa.kind == FLUID
        pos, vel, vol = pa.pos[fl], pa.vel[fl], (pa.m / pa.rho)[fl]
        self.rows.append((sim.t, [p.measure(pos, vel, vol)[0] for p in self.probes]))

    def take(self):
        rows, self.rows = self.rows, []
        return rows


def stub_end_probes(p, roads, thickness):
    """Probe sections of an online patch just inside the end of each outflow stub in
    ``roads`` (a slab ``thickness`` thick whose far face is the outlet plane): while the
    patch runs, the stub's end is the patch's own water, which is what the hybrid forecast
    reports for that stretch of roadway (coupling.hybrid). Full-3D reads the same place
    with its slab centred on the stub's end, half a slab further on (0.375 m at dx 0.25 m)."""
    from coupling import detail
    lay = p.layout
    k_of = {s.roadway: k for k, s in enumerate(lay.piece.stubs)}
    sections = []
    for r in roads:
        k = k_of[r]
        st, sh = lay.piece.stubs[k], lay.shapes[k]
        sections.append(detail.ProbeSection(r, sh, lay.back[k] + st.length * math.hypot(1.0, st.slope)
                                            - 0.5 * thickness, st.width, thickness))
    return StubEndSamples(sections)


# ---------------------------------------------------------------------- full 3D
def full3d_layout(mine, node, dx_sph):
    """(piece, layout, scheme) of full-3D SPH over the whole scene: the roadway piece at
    ``node`` with every stub as long as its roadway, starting dry, free outlets."""
    from coupling import detail
    from mines.pieces import build_piece
    from sph import schemes
    idx = mine.node_index()
    plan = {}
    for r in mine.roadways:
        if node in (r.from_node, r.to_node):
            a, b = mine.nodes[idx[r.from_node]], mine.nodes[idx[r.to_node]]
            plan[r.id] = math.hypot(a.x - b.x, a.y - b.y)
    pc = build_piece(mine, node, stub_lengths=plan)
    scheme = schemes.get("stable")
    lay = detail.layout(pc, dx_sph, scheme, outlets="free")
    lay.start_fluid = np.zeros((0, 3))
    return pc, lay, scheme


def run_full3d(mine, node, points, duration, dx_sph, probe_back_m=0.0):
    """Full-3D SPH over the scene, read at each stub end's slab; ``probe_back_m`` moves
    the slabs that far back towards the node (half a slab: the hybrid's slab)."""
    from coupling import detail
    pc, lay, scheme = full3d_layout(mine, node, dx_sph)
    sim = detail.build_simulation(lay, scheme)
    k_of = {s.roadway: k for k, s in enumerate(pc.stubs)}
    sections = []
    for r, s_plan in points:
        k = k_of[r]
        st, sh = pc.stubs[k], lay.shapes[k]
        sections.append(detail.ProbeSection(r, sh, lay.back[k] + s_plan * math.hypot(1.0, st.slope) - probe_back_m,
                                            st.width, scheme.rc_over_dx * dx_sph))
    means = detail.ProbeMeans(sections)
    ser = Series([q[0] for q in points])
    w0 = time.perf_counter()
    t = 0.0
    n_peak = 0
    while t < duration - 1e-9:
        t = min(t + SAMPLE_S, duration)
        sim.run(max(t, sim.t), observers=[means])
        vals = means.take()
        ser.add(t, vals[0::2], vals[1::2])
        n_peak = max(n_peak, sim.particles.n)
    wall = time.perf_counter() - w0
    return {**ser.metrics(duration), "wall_s": wall, "sph_steps": sim.steps, "particles": n_peak}


def _save(out, path):
    tmp = Path(path).with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=1))
    os.replace(tmp, path)


def sph_manning(mine, node, points, full):
    """The Manning n that gives the full-3D SPH's depth for its discharge at each probe,
    the median over the probes: the roadway resistance SPH has at this spacing, with its
    walls of the mine's n. Read through the steady 1D profile to the free outlet
    (``floodnet.geometry.backwater_depth``, which is deeper for a larger n), not as uniform
    flow: the probes lie 13-18 m above their outlets, inside the drawdown, where uniform
    flow read the heading's 0.2 % floor as n 0.015."""
    from floodnet.geometry import backwater_depth
    idx = mine.node_index()
    vals = []
    for (road, s_plan), y, q in zip(points, full["depth_m"], full["discharge_m3s"]):
        r = next(x for x in mine.roadways if x.id == road)
        a, b = mine.nodes[idx[r.from_node]], mine.nodes[idx[r.to_node]]
        za, zb = a.z + r.offset_from, b.z + r.offset_to
        drop = (za - zb) if r.from_node == node else (zb - za)
        length = mine.roadway_length(r, idx)
        plan = math.hypot(a.x - b.x, a.y - b.y)
        if q <= 0 or y <= 0:
            continue
        code, w, h, top = r.section.params
        distance = length * (1.0 - s_plan / plan)
        lo, hi = 0.003, 0.3
        if not backwater_depth(code, w, h, top, lo, drop / length, q, distance) < y < \
                backwater_depth(code, w, h, top, hi, drop / length, q, distance):
            continue   # no roughness gives that depth (a run that has not filled)
        for _ in range(50):
            n = math.sqrt(lo * hi)
            lo, hi = (n, hi) if backwater_depth(code, w, h, top, n, drop / length, q, distance) < y else (lo, n)
        vals.append(math.sqrt(lo * hi))
    return float(np.median(vals)) if vals else float(mine.roadways[0].manning_n)


def with_manning(mine, n):
    import copy
    m = copy.deepcopy(mine)
    for r in m.roadways:
        r.manning_n = n
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=["tee", "fork", "inrush"])
    ap.add_argument("--dx", type=float, default=0.25, help="SPH particle spacing (m)")
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--interval", type=float, default=0.5, help="coupling interval (s)")
    ap.add_argument("--out", default=str(HERE.parent / "docs" / "hybrid_study.json"))
    ap.add_argument("--skip-full", action="store_true", help="reuse full-3D results from --out")
    ap.add_argument("--only-hybrid", action="store_true",
                    help="rerun only the online hybrid rows; every other row is reused from --out")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                    help="only combine earlier results (scenes from each file) into --out and report them")
    ap.add_argument("--refine", type=float, default=None, metavar="DX",
                    help="only run full-3D again at this finer spacing (m) for --scenes, kept in --out beside "
                         "the study's rows as a refined reference (16 x the cost per halving)")
    ap.add_argument("--refine-hybrid", action="store_true",
                    help="with --refine: run the online hybrid at that spacing too (its patch's SPH), kept as "
                         "'refined hybrid, dx DX' and compared with the refined full-3D (a refined full-3D "
                         "already in --out is kept, not run again)")
    ap.add_argument("--refine-closure", action="store_true",
                    help="with --refine: run the closure hybrid at that spacing too (its patch measured at it), "
                         "kept as 'refined closure, dx DX' (a refined full-3D already in --out is kept)")
    ap.add_argument("--net-dx", type=float, default=HYBRID_NET_DX,
                    help="with --refine-hybrid: the network's cell length (m) of that hybrid; other than the "
                         f"study's {HYBRID_NET_DX:g} m it is kept as 'refined hybrid, dx DX, network dx NET_DX' (the "
                         "network's front smear upstream of the patch sets when water reaches it)")
    ap.add_argument("--same-slab", action="store_true",
                    help="only run full-3D for --duration with its slabs half a slab back, where the hybrid reads "
                         "(kept as \"full-3D, hybrid's slab\"; with --refine DX at that spacing, as \"full-3D, "
                         "hybrid's slab, dx DX\"): arrivals compared at one place")
    args = ap.parse_args()
    if args.net_dx != HYBRID_NET_DX and not (args.refine and (args.refine_hybrid or args.refine_closure)) \
            and not args.same_slab:
        ap.error("--net-dx is the network's cell length of --refine ... --refine-hybrid; give both")
    if args.same_slab:
        from sph import schemes
        out = json.loads(Path(args.out).read_text())
        dx = args.refine or args.dx
        back = 0.5 * schemes.get("stable").rc_over_dx * dx
        ref, hyb, key = ("full-3D", "hybrid", "full-3D, hybrid's slab") if not args.refine else \
            (f"refined full-3D, dx {dx:g}", f"refined hybrid, dx {dx:g}", f"full-3D, hybrid's slab, dx {dx:g}")
        for name in args.scenes:
            mine, node = scene(name)
            points, _ = probe_points(mine, node)
            r = run_full3d(mine, node, points, args.duration, dx, probe_back_m=back)
            r.update(duration_s=args.duration, probe_back_m=back, load=load_average(), machine=machine_facts(),
                     date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
            res = out["scenes"][name]
            res[key] = r
            print(f"{name}: arrival at the stub end's slab, {ref} {res[ref]['arrival_s']} s; half a slab back "
                  f"({back:.3f} m), full-3D {r['arrival_s']} s, {hyb} {res.get(hyb, {}).get('arrival_s')} s",
                  flush=True)
            _save(out, args.out)
        same_slab_report(out)
        return
    if args.refine:
        out = json.loads(Path(args.out).read_text())
        for name in args.scenes:
            mine, node = scene(name)
            points, _ = probe_points(mine, node)
            runs = []
            if not ((args.refine_hybrid or args.refine_closure) and
                    f"refined full-3D, dx {args.refine:g}" in out["scenes"][name]):
                runs.append(("full-3D", lambda: run_full3d(mine, node, points, args.duration, args.refine)))
            tag = "" if args.net_dx == HYBRID_NET_DX else f", network dx {args.net_dx:g}"
            if args.refine_hybrid:
                runs.append(("hybrid", lambda: run_hybrid(mine, node, points, args.duration, args.refine,
                                                          args.interval, net_dx=args.net_dx)))
            if args.refine_closure:
                def closure_run():
                    import tempfile
                    with tempfile.TemporaryDirectory() as cache:
                        return run_hybrid(mine, node, points, args.duration, args.refine, args.interval, "closure",
                                          cache, net_dx=args.net_dx)
                runs.append(("closure", closure_run))
            if args.refine_hybrid or args.refine_closure:
                if f"network dx {args.net_dx:g}" not in out["scenes"][name]:
                    run_network(mine, node, points, 5.0, args.net_dx)      # compile
                    out["scenes"][name][f"network dx {args.net_dx:g}"] = run_network(mine, node, points,
                                                                                    args.duration, args.net_dx)
            for what, run in runs:
                r = run()
                r.update(load=load_average(), machine=machine_facts(),
                         date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
                out["scenes"][name][f"refined {what}, dx {args.refine:g}" + (tag if what != "full-3D" else "")] = r
                print(f"{name}: {what} at dx {args.refine:g}:", r, flush=True)
                _save(out, args.out)
        report(out, Path(args.out).with_suffix(".png"))
        return
    if args.merge:
        out = None
        for f in args.merge:
            d = json.loads(Path(f).read_text())
            if out is None:
                out = d
            else:
                out["scenes"].update(d["scenes"])
                out["load_end"] = d.get("load_end")
        _save(out, args.out)
        report(out, Path(args.out).with_suffix(".png"))
        return
    old = json.loads(Path(args.out).read_text()) if Path(args.out).exists() else {}
    if args.only_hybrid and not all(n in old.get("scenes", {}) for n in args.scenes):
        sys.exit(f"--only-hybrid needs every scene's earlier results in {args.out}; run the whole study first")
    out = {"machine": machine_facts(), "load_start": load_average(), "dx_sph_m": args.dx,
           "duration_s": args.duration, "avg_window_s": AVG_S, "coupling_interval_s": args.interval, "scenes": {}}
    for name in args.scenes:
        mine, node = scene(name)
        points, _ = probe_points(mine, node)
        res = {"patch_node": node, "probes": [{"roadway": r, "from_node_m": s} for r, s in points]}
        print(f"## {name}: patch at {node}, probes {points}", flush=True)
        if args.only_hybrid:
            # the reused rows keep the machine and commit they were measured with
            out["machine_hybrid_rows"] = out["machine"]
            out["machine"] = old.get("machine", out["machine"])
            out["note"] = (f"online hybrid rows rerun on {time.strftime('%Y-%m-%d')} (--only-hybrid); the other "
                           f"rows are those of the run that began at load {old.get('load_start')}")
            res = dict(old["scenes"][name])
            n_sph = res["sph_equivalent_manning_n"]
            for tag, m in (("", mine), (", n matched", with_manning(mine, n_sph))):
                res[f"hybrid{tag}"] = run_hybrid(m, node, points, args.duration, args.dx, args.interval)
                print(f"hybrid{tag}:", res[f"hybrid{tag}"], flush=True)
            out["scenes"][name] = res
            out["load_end"] = load_average()
            _save(out, args.out)
            continue
        if args.skip_full and name in old.get("scenes", {}):
            res["full-3D"] = old["scenes"][name]["full-3D"]
            # refined references (--refine) are SPH alone too: they stay
            res.update({k: v for k, v in old["scenes"][name].items()
                        if k.startswith(("refined ", "full-3D, hybrid's slab"))})
        else:
            res["full-3D"] = run_full3d(mine, node, points, args.duration, args.dx)
        print("full-3D:", res["full-3D"], flush=True)
        out["scenes"][name] = res          # kept at once: the full-3D run is the long one
        _save(out, args.out)
        n_sph = sph_manning(mine, node, points, res["full-3D"])
        res["sph_equivalent_manning_n"] = n_sph
        print(f"SPH roadways behave like Manning n = {n_sph:.3f} (the mine's: "
              f"{mine.roadways[0].manning_n:g})", flush=True)
        for tag, m in (("", mine), (", n matched", with_manning(mine, n_sph))):
            for dx in (20.0, 5.0, HYBRID_NET_DX):
                run_network(m, node, points, 5.0, dx)                    # compile
                res[f"network dx {dx:g}{tag}"] = run_network(m, node, points, args.duration, dx)
                print(f"network dx {dx:g}{tag}:", res[f"network dx {dx:g}{tag}"], flush=True)
            res[f"hybrid{tag}"] = run_hybrid(m, node, points, args.duration, args.dx, args.interval)
            print(f"hybrid{tag}:", res[f"hybrid{tag}"], flush=True)
            import tempfile
            with tempfile.TemporaryDirectory() as cache:
                res[f"closure{tag}"] = run_hybrid(m, node, points, args.duration, args.dx, args.interval, "closure",
                                                  cache)
                print(f"closure{tag}:", res[f"closure{tag}"], flush=True)
                if not tag:
                    res["closure, cached"] = run_hybrid(m, node, points, args.duration, args.dx, args.interval,
                                                        "closure", cache)
                    print("closure, cached:", res["closure, cached"], flush=True)
        out["scenes"][name] = res
        out["load_end"] = load_average()
        _save(out, args.out)
    report(out, Path(args.out).with_suffix(".png"))


def same_slab_report(out):
    """Arrivals read at one place, the hybrid's slab (half a slab nearer the node than
    full-3D's own): each hybrid against the full-3D run there at its own spacing."""
    for name, res in out["scenes"].items():
        for key in [k for k in res if k.startswith("full-3D, hybrid's slab")]:
            ref = res[key]
            dx = key.rsplit(" ", 1)[1] if key.endswith(tuple("0123456789")) else None
            hybrids = ["hybrid"] if dx is None else [k for k in res if k.startswith(f"refined hybrid, dx {dx}")]
            for h in hybrids:
                if h not in res:
                    continue
                ea = np.abs(np.array(res[h]["arrival_s"]) - ref["arrival_s"]) / np.array(ref["arrival_s"])
                print(f"{name}: {h} arrival {' / '.join(f'{x:.1f}' for x in res[h]['arrival_s'])} s against {key} "
                      f"{' / '.join(f'{x:.1f}' for x in ref['arrival_s'])} s: {float(np.nanmax(ea)):.1%}")


def manning_depths(name, res):
    """The steady 1D depth at each probe for full-3D's discharge in that roadway
    (``floodnet.geometry.backwater_depth``): Manning with the roadway's n, the critical
    depth at its free outlet, the M2 curve between (the normal depth on a steep floor).
    It is what the scene's roughness says, with neither model's discretisation in it."""
    from floodnet.geometry import backwater_depth
    mine, node = scene(name)
    idx = mine.node_index()
    out = []
    for p, q in zip(res["probes"], res["full-3D"]["discharge_m3s"]):
        r = next(r for r in mine.roadways if r.id == p["roadway"])
        a, b = mine.nodes[idx[r.from_node]], mine.nodes[idx[r.to_node]]
        length = mine.roadway_length(r, idx)
        plan = math.hypot(a.x - b.x, a.y - b.y)
        fall = (a.z - b.z) if r.from_node == node else (b.z - a.z)
        code, w, h, top = r.section.params
        out.append(backwater_depth(code, w, h, top, r.manning_n, fall / length, q,
                                   length * (1.0 - p["from_node_m"] / plan)))
    return out


def errors(res):
    ref = res["full-3D"]
    rows = []
    for model in [k for k in res if k.startswith(("network", "hybrid", "closure"))] + ["full-3D"]:
        if not isinstance(res[model], dict):
            continue
        r = res[model]
        share = np.array(r["share"])
        err_share = float(np.nanmax(np.abs(share - np.array(ref["share"])))) if len(share) > 1 else float("nan")
        arr = np.array(r["arrival_s"])
        arr_ref = np.array(ref["arrival_s"])
        err_arr = float(np.nanmax(np.abs(arr - arr_ref) / arr_ref))
        d = np.array(r["depth_m"])
        d_ref = np.array(ref["depth_m"])
        err_d = float(np.nanmax(np.abs(d - d_ref) / d_ref))
        d_1d = np.array(res["steady_1d_depth_m"]) if "steady_1d_depth_m" in res else d * np.nan
        err_1d = float(np.nanmax(np.abs(d - d_1d) / d_1d))
        rows.append((model, r, err_share, err_arr, err_d, err_1d))
    return rows


def report(out, png):
    lines = ["| scene | model | wall s | split (share per outflow) | split error | arrival s | arrival error | "
             "depth m | depth error | depth against steady 1D |", "|---|---|---|---|---|---|---|---|---|---|"]
    fmt = lambda a, f: " / ".join(f"{x:{f}}" for x in a)
    for name, res in out["scenes"].items():
        res["steady_1d_depth_m"] = manning_depths(name, res)
        for model, r, es, ea, ed, e1 in errors(res):
            lines.append(f"| {name} | {model} | {r['wall_s']:.3g} | {fmt(r['share'], '.3f')} | "
                         f"{'' if math.isnan(es) else f'{es:.3f}'} | {fmt(r['arrival_s'], '.1f')} | {ea:.1%} | "
                         f"{fmt(r['depth_m'], '.3f')} | {ed:.1%} | {e1:.1%} |")
        lines.append(f"| {name} | steady 1D (Manning n {scene(name)[0].roadways[0].manning_n:g}, full-3D's "
                     f"discharges) | | | | | | {fmt(res['steady_1d_depth_m'], '.3f')} | | |")
    print("\n".join(lines))
    # a refined full-3D reference, where one was run (--refine): the study's rows against it
    for name, res in out["scenes"].items():
        for key in [k for k in res if k.startswith("refined full-3D")]:
            ref = res[key]
            print(f"\n{name}, against {key} (wall {ref['wall_s']:.0f} s, {ref['particles']} particles; "
                  f"depth {fmt(ref['depth_m'], '.3f')} m, arrival {fmt(ref['arrival_s'], '.1f')} s):")
            same = (key.replace("refined full-3D", "refined hybrid"), key.replace("refined full-3D", "refined closure"))
            finer = [k for k in res if k.startswith("network dx ") and not k.endswith("matched")
                     and k not in ("network dx 20", "network dx 5")]
            for model in ("network dx 5", "hybrid", "closure", "full-3D", *finer,
                          *[k for k in res if k.startswith(same)]):
                r = res[model]
                ed = float(np.nanmax(np.abs(np.array(r["depth_m"]) - ref["depth_m"]) / np.array(ref["depth_m"])))
                ea = float(np.nanmax(np.abs(np.array(r["arrival_s"]) - ref["arrival_s"]) / np.array(ref["arrival_s"])))
                es = float(np.max(np.abs(np.array(r["share"]) - ref["share"]))) if len(ref["share"]) > 1 else math.nan
                print(f"  {model}: split {fmt(r['share'], '.3f')}" + ("" if math.isnan(es) else f" ({es:.3f})") +
                      f", depth {fmt(r['depth_m'], '.3f')} m ({ed:.1%}), arrival "
                      f"{fmt(r['arrival_s'], '.1f')} s ({ea:.1%}), wall {r['wall_s']:.3g} s")
    print()
    same_slab_report(out)
    # the spacing-converged full-3D depth, where three spacings allow it (converged_full3d)
    for name, res in out["scenes"].items():
        est = converged_full3d(out["dx_sph_m"], res)
        if est is None:
            continue
        print(f"\n{name}, full-3D depth against spacing: " + ", ".join(
            f"dx {dx:g} {fmt(d, '.3f')} m" for dx, d in est["series"]) +
            f"; order {fmt(est['order'], '.2f')} ({est['order_from']}); converged {fmt(est['depth_m'], '.3f')} m "
            f"(last change {fmt(est['band_m'], '.3f')} m)")
        for model in ("network dx 5", "hybrid", "closure", "full-3D"):
            r = res[model]
            ed = float(np.nanmax(np.abs(np.array(r["depth_m"]) - est["depth_m"]) / est["depth_m"]))
            print(f"  {model}: depth {fmt(r['depth_m'], '.3f')} m ({ed:.1%} off the converged full-3D)")
    try:
        plot(out, png)
    except Exception as e:  # noqa: BLE001 -- the table is the result; a plot failure is reported
        print(f"plot failed: {e}")


def converged_full3d(dx0, res):
    """The full-3D depths at zero spacing, estimated from the study's row (at dx0) and at
    least two refined ones: ``{"series": [(dx, depths)], "order", "order_from", "depth_m",
    "band_m"}``, or None with fewer than three spacings (two fix no order, and assuming one
    is a guess: the heading's depth changed by +0.040 m and then -0.004 m). Where the two
    last changes keep one sign the estimate is Richardson's, d0 = d_h + (d_h - d_rh) /
    (r^p - 1) from the two finest spacings (ratio r), with each probe's order p observed
    over the three finest (clipped to 0.5-2). Where they alternate (the solution
    oscillates as it converges) no order exists: the estimate is the finest run, and
    band_m, the last change, says how far the converged depth may lie from it."""
    runs = [(dx0, np.array(res["full-3D"]["depth_m"]))]
    for key in res:
        if key.startswith("refined full-3D, dx "):
            runs.append((float(key.rsplit(" ", 1)[1]), np.array(res[key]["depth_m"])))
    if len(runs) < 3:
        return None
    runs.sort(key=lambda t: -t[0])
    (h3, d3), (h2, d2), (h1, d1) = runs[-3:]
    r = h2 / h1
    mono = (d3 - d2) * (d2 - d1) > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.log(np.abs((d3 - d2) / (d2 - d1))) / np.log(h3 / h2)
    order = np.where(mono, np.clip(p, 0.5, 2.0), np.nan)
    source = ("observed over three spacings" if mono.all() else
              "observed over three spacings; none where the changes alternate (finest run kept)")
    depth = np.where(mono, d1 + (d1 - d2) / (r ** np.where(mono, order, 1.0) - 1.0), d1)
    return {"series": [(h, d) for h, d in runs], "order": order, "order_from": source, "depth_m": depth,
            "band_m": np.abs(d1 - d2)}


def refined_errors(res):
    """(model, row, split error, arrival error, depth error) of the refined hybrids
    (online and closure) against the refined full-3D at their spacing."""
    rows = []
    for key in [k for k in res if k.startswith("refined full-3D, dx ")]:
        ref = res[key]
        for model in [k for k in res if k.startswith((key.replace("refined full-3D", "refined hybrid"),
                                                        key.replace("refined full-3D", "refined closure")))]:
            r = res[model]
            es = float(np.max(np.abs(np.array(r["share"]) - ref["share"]))) if len(ref["share"]) > 1 else math.nan
            ea = float(np.nanmax(np.abs(np.array(r["arrival_s"]) - ref["arrival_s"]) / np.array(ref["arrival_s"])))
            ed = float(np.nanmax(np.abs(np.array(r["depth_m"]) - ref["depth_m"]) / np.array(ref["depth_m"])))
            rows.append((model, r, es, ea, ed))
    return rows


def plot(out, png):
    """Error against wall time, split / depth / arrival: a colour per model, a marker per
    scene, one legend of each below the panels (the labelled points do not fit beside
    them). The refined hybrids are plotted against the refined full-3D."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    models = ["network dx 20", "network dx 5", "hybrid", "closure", "closure, cached", "network dx 20, n matched",
              "network dx 5, n matched", "hybrid, n matched", "closure, n matched"]
    # a network run at a finer spacing (--net-dx) is plotted too
    models += sorted({m for res in out["scenes"].values() for m in res
                      if m.startswith("network dx ") and m not in models})
    vs = lambda m: m.replace("refined hybrid", "refined hybrid vs refined full-3D").replace(
        "refined closure", "refined closure vs refined full-3D")
    refined = sorted({vs(m) for res in out["scenes"].values() for m in res
                      if m.startswith(("refined hybrid", "refined closure"))})
    models += refined
    colours = {m: plt.get_cmap("tab10" if len(models) <= 10 else "tab20")(k) for k, m in enumerate(models)}
    scene_marks = dict(zip(out["scenes"], "os^DvP"))
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4))
    for name, res in out["scenes"].items():
        points = [(m, r, es, ea, ed) for m, r, es, ea, ed, _ in errors(res) if m != "full-3D"]
        points += [(vs(m), r, es, ea, ed) for m, r, es, ea, ed in refined_errors(res)]
        for model, r, es, ea, ed in points:
            for ax, e in zip(axes, (es, ed, ea)):
                if not math.isnan(e):
                    ax.scatter(r["wall_s"], max(e, 1e-4), marker=scene_marks[name], s=55, color=colours[model],
                               edgecolors="k", linewidths=0.4)
    for ax, what in zip(axes, ("largest error in discharge share", "largest relative depth error",
                               "largest relative arrival error")):
        ax.set_xscale("log"); ax.set_yscale("log")
        ax.set_xlabel("wall time (s)"); ax.set_ylabel(what); ax.grid(True, which="both", alpha=0.3)
    model_keys = [Line2D([], [], ls="", marker="o", color=colours[m], markeredgecolor="k", label=m) for m in models]
    scene_keys = [Line2D([], [], ls="", marker=mk, color="0.6", markeredgecolor="k", label=f"scene {n}")
                  for n, mk in scene_marks.items()]
    fig.legend(handles=model_keys + scene_keys, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"hybrid 1D-3D against full-3D SPH: error against wall time (reference: full-3D at dx "
                 f"{out['dx_sph_m']:g} m; refined hybrids against the refined full-3D)")
    fig.tight_layout(rect=(0, 0.22, 1, 1))
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    main()
