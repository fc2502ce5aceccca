"""SPH roadways of rock against Manning's formula: depth at uniform flow.

    NUMBA_NUM_THREADS=2 python benchmarks/sph_uniform_flow.py --out DIR [--cases ...]

A straight rectangular roadway (3.6 m x 3.0 m, the hybrid study's), falling at slope S,
water entering at its dead end at a constant Q and leaving over a free outlet; full-3D
SPH (stable scheme, dx 0.25 m by default) with walls of the roadway's Manning n
(``Simulation(wall_manning_n=n)``, ``sph.walls``, "Wall friction").  Once the flow is
steady, the mean depth and discharge over the last 15 s in 1 m slabs at 40, 55, 70 and
85 % of the roadway are compared with the normal depth of Manning's formula for the
same roadway (``floodnet.geometry``, the network's own hydraulic radius): the depth
error, and the n that gives the measured depth for the measured discharge.  A
supercritical slope (2 %) keeps the outlet's drawdown from reaching the probes; on the
subcritical one (1 %) it reaches the last probe, so every case is also compared with the
steady gradually-varied depth above the free outlet (``floodnet.geometry.backwater_depth``,
the normal depth on the supercritical slopes).  Writes ``uniform_flow.json`` and
``uniform_flow.md``.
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

from mines import CrossSection, Hydrograph, Inrush, Mine, Node, Roadway  # noqa: E402

SECTION = CrossSection("rectangle", 3.6, 3.0)
PROBES = (0.40, 0.55, 0.70, 0.85)
AVG_S = 15.0
#: (Q m^3/s, n, slope, roadway length m, duration s)
CASES = {"q0.5": (0.5, 0.030, 0.02, 50.0, 60.0), "q1": (1.0, 0.030, 0.02, 50.0, 50.0),
         "q2": (2.0, 0.030, 0.02, 50.0, 45.0), "q4": (4.0, 0.030, 0.02, 50.0, 40.0),
         "n0.015": (1.0, 0.015, 0.02, 50.0, 45.0), "s1": (1.0, 0.030, 0.01, 50.0, 90.0)}


def normal_depth(q, n, slope, section=SECTION):
    """Manning's normal depth (m) of discharge q (m^3/s) in ``section`` at ``slope``:
    the network's own (``floodnet.geometry.normal_depth``)."""
    from floodnet.geometry import normal_depth as network_normal_depth
    code, w, h, top = section.params
    return network_normal_depth(code, w, h, top, n, slope, q)


def steady_depth(q, n, slope, distance, section=SECTION):
    """The steady 1D depth (m) ``distance`` (m) above the free outlet: the drawdown curve
    from the critical depth at the brink on a mild slope, the normal depth on a steep one
    (``floodnet.geometry.backwater_depth``)."""
    from floodnet.geometry import backwater_depth
    code, w, h, top = section.params
    return backwater_depth(code, w, h, top, n, slope, q, distance)


def manning_n_of(depth, q, slope, section=SECTION):
    from floodnet.geometry import face_area_radius
    code, w, h, top = section.params
    A, R = face_area_radius(code, w, h, top, depth)
    return A * R ** (2 / 3) * math.sqrt(slope) / q


def roadway(q, n, slope, length):
    m = Mine(name="uniform_flow")
    m.nodes = [Node("IN", 0, 0, 0.0), Node("END", length, 0, -slope * length, "outlet", outlet="free")]
    m.roadways = [Roadway("R", "IN", "END", SECTION, manning_n=n)]
    m.inrushes = [Inrush("IN", Hydrograph("constant", rate=q))]
    return m


def run_case(q, n, slope, length, duration, dx):
    from coupling import detail
    from mines.pieces import build_piece
    from sph import schemes
    pc = build_piece(roadway(q, n, slope, length), "IN", stub_lengths={"R": length})
    scheme = schemes.get("stable")
    lay = detail.layout(pc, dx, scheme)
    lay.start_fluid = np.zeros((0, 3))
    sim = detail.build_simulation(lay, scheme)
    st, sh = pc.stubs[0], lay.shapes[0]
    secs = [detail.ProbeSection("R", sh, lay.back[0] + f * length * math.hypot(1.0, slope), st.width, 1.0)
            for f in PROBES]
    means = detail.ProbeMeans(secs)
    w0 = time.perf_counter()
    sim.run(duration - AVG_S)
    means.take()
    sim.run(duration, observers=[means])
    wall = time.perf_counter() - w0
    v = np.array(means.take())
    depth, dis = v[0::2], v[1::2]
    yn = normal_depth(q, n, slope)
    y1 = np.array([steady_depth(q, n, slope, (1.0 - f) * length) for f in PROBES])
    return {"q_m3s": q, "manning_n": n, "slope": slope, "length_m": length, "duration_s": duration, "dx_m": dx,
            "probes_m": [f * length for f in PROBES], "depth_m": depth.tolist(), "discharge_m3s": dis.tolist(),
            "normal_depth_m": yn, "depth_error": (depth / yn - 1).tolist(),
            "steady_depth_m": y1.tolist(), "steady_error": (depth / y1 - 1).tolist(),
            "n_read": [manning_n_of(y, qq, slope) for y, qq in zip(depth, dis)],
            "depth_particles": float(yn / dx), "wall_s": wall, "steps": sim.steps, "particles": int(sim.particles.n)}


def report(rows, facts):
    lines = [f"Measured {facts}.", "",
             "| Q m³/s | n | slope | normal depth (particles) | SPH depth at 40 / 55 / 70 / 85 % | error | "
             "error against the steady 1D depth | n read | steps | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['q_m3s']:g} | {r['manning_n']:g} | {r['slope']:g} | | {r['error']} | | | | | |")
            continue
        d = " / ".join(f"{y:.3f}" for y in r["depth_m"])
        e = " / ".join(f"{100 * x:+.1f}" for x in r["depth_error"])
        e1 = " / ".join(f"{100 * x:+.1f}" for x in r["steady_error"])
        nr = f"{np.median(r['n_read']):.4f}"
        lines.append(f"| {r['q_m3s']:g} | {r['manning_n']:g} | {r['slope']:g} | {r['normal_depth_m']:.3f} m "
                     f"({r['depth_particles']:.2f}) | {d} m | {e} % | {e1} % | {nr} | {r['steps']} | "
                     f"{r['wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--dx", type=float, default=0.25)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    t0 = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    la0 = load_average()
    rows = []
    for name in a.cases:
        q, n, slope, length, duration = CASES[name]
        try:
            r = run_case(q, n, slope, length, duration, a.dx)
        except Exception as e:     # an unstable run is a result too: report it
            r = {"q_m3s": q, "manning_n": n, "slope": slope, "error": f"{type(e).__name__}: {e}"}
        r["case"] = name
        rows.append(r)
        print(json.dumps(r), flush=True)
    mf = ", ".join(f"{k} {v}" for k, v in machine_facts().items())
    facts = (f"{t0}, {mf}, load {la0} before and {load_average()} after, "
             f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'unset')}, dx {a.dx:g} m")
    md = report(rows, facts)
    tmp = Path(a.out) / "uniform_flow.json.tmp"
    tmp.write_text(json.dumps({"facts": facts, "rows": rows}, indent=1))
    os.replace(tmp, Path(a.out) / "uniform_flow.json")
    tmp = Path(a.out) / "uniform_flow.md.tmp"
    tmp.write_text(md)
    os.replace(tmp, Path(a.out) / "uniform_flow.md")
    print(md)


if __name__ == "__main__":
    main()
