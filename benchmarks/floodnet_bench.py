"""floodnet speed and accuracy benchmark, with EPA SWMM 5 (swmm-toolkit) as the peer.

    python benchmarks/floodnet_bench.py            # default: demo, 1,000 and 10,000 roadways
    python benchmarks/floodnet_bench.py --big      # also 100,000 roadways (hours on 2 cores)

What it measures and how (the numbers land in docs/benchmarks.md, section "floodnet", and
docs/floodnet_speed_error.png):

1. Wall time for 24 h of flooding (each mine's own inrush) with floodnet's default settings
   (Saint-Venant, van Leer face depth, dx = Settings.dx, 12 m): the demo mine and mines.synthetic(n, 0) of n = 1,000, 10,000
   (and, with --big, 100,000) roadways. The Numba kernels are compiled by a warm-up run
   first; its time is reported, not counted. Each case is built (FloodModel(), reported
   apart) and run (FloodModel.run(), reports every hour) --repeats times (default 3) and the
   median is taken; 10,000 and 100,000 roadways are run once (--repeats-large).
2. The same networks exported with write_inp (DYNWAVE, variable step 0.75, routing step
   capped at 1 s, SLOT surcharge, conduits split at the floodnet cell spacing, 12 m, so
   both models resolve the roadways alike) and run through swmm-toolkit. SWMM's routing
   step cannot be raised: at 2 s and above it blows up on the demo mine (continuity error
   of millions of %). SWMM steps every conduit, dry or wet, at that 1 s cap, so its cost
   per simulated hour is constant: the demo runs the full 24 h (and 2 h, to check that
   scaling), the synthetic mines run --swmm-window seconds (default 30 min) and the wall
   time is scaled to 24 h (said so in the table). The ratio is SWMM / floodnet, with
   floodnet's build time included (SWMM's time includes reading its input). Both run on
   one thread (SWMM: THREADS 1; floodnet's kernels are serial).
3. Error against wall time on the demo mine for --error-duration (default 2 h: the
   reference costs ~100x a default run): both schemes ("saint-venant" = advection on,
   "local-inertial" = off) with the default van Leer face depth, and Saint-Venant with the
   first-order upwind face depth, at dx = 40, 28, 20, 14, 12, 10, 7, 6, 5 m (--error-dx), and
   SWMM (conduits split at 20 m, and unsplit), each against a refined floodnet reference
   (default settings at dx = 1.25 m (--ref-dx), a quarter of the finest run's, wave_courant
   0.5). Errors over every node the reference reaches (depth >= 5 cm): arrival time
   |t - t_ref| (a node a run never reaches counts duration - t_ref) and peak depth
   |d - d_ref| (floodnet: its per-step maxima; SWMM: its 10 s reports), mean and max.
   Wall times are medians of --repeats runs (floodnet: build + run; SWMM: open/run/close).

The machine is shared: the load average is printed before and after each part.
"""
from __future__ import annotations

import argparse
import importlib.metadata
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mines  # noqa: E402
from floodnet.model import FloodModel, Scenario, Settings, SolverError  # noqa: E402
from mines.formats.swmm import write_inp  # noqa: E402
from mines.formats.swmm_run import run_swmm  # noqa: E402

DAY = 86400.0
ARRIVAL = 0.05          # m, arrival depth
DX = Settings().dx      # m, floodnet's default cell length: SWMM's conduits are split at it
SECTION = "## floodnet"


# ----------------------------------------------------------------------------- machine
def machine_facts() -> dict:
    facts = {"python": platform.python_version(), "numpy": np.__version__,
             "numba": importlib.metadata.version("numba"), "swmm-toolkit": importlib.metadata.version("swmm-toolkit"),
             "cpus": os.cpu_count()}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            if k.strip() in ("Model name", "CPU(s)", "Core(s) per socket", "Socket(s)", "Thread(s) per core",
                             "Hypervisor vendor"):
                facts[k.strip()] = v.strip()
    except (OSError, subprocess.CalledProcessError):
        facts["Model name"] = platform.processor() or "unknown"
    try:
        rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--", "floodnet", "mines"],
                               capture_output=True, text=True, check=True).stdout.strip()
        facts["commit"] = rev + (" with local changes to floodnet/ or mines/" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        facts["commit"] = "unknown"
    return facts


def load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def log(msg: str):
    print(f"[{time.strftime('%H:%M:%S')} load {load()}] {msg}", flush=True)


# ----------------------------------------------------------------------------- floodnet
class _Abort(Exception):
    pass


@dataclass
class FnRun:
    build_s: float
    run_s: float
    steps: int
    reached: int
    mass_balance_m3: float
    simulated_s: float
    volumes: int
    results: object = None
    error: str | None = None


def floodnet_run(mine, duration: float, settings: Settings, report: float = 3600.0, limit_s: float | None = None,
                 keep=False) -> FnRun:
    t0 = time.perf_counter()
    fm = FloodModel(mine, Scenario(duration=duration, report_interval=report), settings)
    build = time.perf_counter() - t0

    def progress(t, total, steps, wall):
        if limit_s is not None and wall > limit_s:
            raise _Abort()

    t1 = time.perf_counter()
    err = None
    res = None
    try:
        res = fm.run(progress=progress)
    except _Abort:
        err = f"stopped after {limit_s:.0f} s"
    except SolverError as e:
        err = f"SolverError: {e}"
    run = time.perf_counter() - t1
    reached = int(np.isfinite(res.summary.arrival_time).sum()) if res is not None else -1
    return FnRun(build, run, fm.steps, reached, fm.mass_balance_error(), fm.time, fm.net.n_volumes,
                 res if keep else None, err)


def warm_up() -> float:
    """Compile every kernel (both schemes, pumps, storage, shafts) on a short demo run."""
    t0 = time.perf_counter()
    demo = mines.load("demo")
    for adv in (True, False):
        FloodModel(demo, Scenario(duration=600.0, report_interval=300.0), Settings(advection=adv)).run()
    return time.perf_counter() - t0


# ----------------------------------------------------------------------------- SWMM
@dataclass
class SwRun:
    wall_s: float
    window_s: float
    continuity_pct: float
    conduits: int
    result: object = None


def swmm_run(mine, duration: float, max_len: float | None, report: float = 3600.0, keep=False) -> SwRun:
    with tempfile.TemporaryDirectory() as d:
        inp = Path(d) / "mine.inp"
        exp = write_inp(mine, inp, max_conduit_length=max_len, duration_s=duration, report_step_s=report,
                        routing_step_s=1.0, variable_step=0.75)
        res = run_swmm(inp, report_nodes=[n.id for n in mine.nodes], report_links=[])
    return SwRun(res.wall_time_s, duration, res.continuity_error_pct, len(exp.piece_of), res if keep else None)


# ----------------------------------------------------------------------------- errors
def fn_arrival_peak(res) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(res.summary.arrival_time, float), np.asarray(res.summary.max_water_depth, float)


def sw_arrival_peak(res) -> tuple[np.ndarray, np.ndarray]:
    t = np.r_[0.0, res.time]
    d = np.vstack([np.zeros(res.depth.shape[1]), res.depth])
    arr = np.full(d.shape[1], np.nan)
    for j in range(d.shape[1]):
        k = np.nonzero(d[:, j] >= ARRIVAL)[0]
        if len(k):
            k = k[0]
            arr[j] = t[k - 1] + (t[k] - t[k - 1]) * (ARRIVAL - d[k - 1, j]) / (d[k, j] - d[k - 1, j])
    return arr, d.max(axis=0)


def errors(ref, run, duration) -> dict:
    ra, rp = ref
    a, p = run
    m = np.isfinite(ra)
    da = np.where(np.isfinite(a[m]), np.abs(a[m] - ra[m]), duration - ra[m])
    dp = np.abs(p[m] - rp[m])
    return {"nodes": int(m.sum()), "missed": int((~np.isfinite(a[m])).sum()),
            "extra": int((np.isfinite(a) & ~m).sum()), "arr_mean": float(da.mean()), "arr_max": float(da.max()),
            "peak_mean": float(dp.mean()), "peak_max": float(dp.max())}


# ----------------------------------------------------------------------------- output
def section_text(facts, load0, load1, total_s, warm_s, speed_rows, err_rows, ref_info, args, scale_check,
                 verdicts) -> str:
    L = [SECTION, ""]
    L.append(f"Measured by `python benchmarks/floodnet_bench.py{' --big' if args.big else ''}` "
             f"on {time.strftime('%Y-%m-%d')} at commit {facts['commit']}: {facts.get('Model name', '?')}, "
             f"{facts.get('CPU(s)', facts['cpus'])} CPUs ({facts.get('Core(s) per socket', '?')} cores per socket, "
             f"{facts.get('Thread(s) per core', '?')} thread per core"
             f"{', ' + facts['Hypervisor vendor'] + ' virtual machine' if 'Hypervisor vendor' in facts else ''}), "
             f"Python {facts['python']}, NumPy {facts['numpy']}, Numba {facts['numba']}, "
             f"swmm-toolkit {facts['swmm-toolkit']}. The machine was shared with other jobs: load average "
             f"(1/5/15 min) {load0} at the start and {load1} at the end, so the times are upper bounds "
             f"for this machine. The whole run took {total_s / 60:.1f} min; compiling "
             f"the kernels (warm-up, not counted) {warm_s:.0f} s.")
    L.append("")
    L.append(f"**How.** floodnet: default settings (Saint-Venant, van Leer face depth, dx = {DX:g} m), each mine's own inrush, "
             "reports every hour; *run* is `FloodModel.run()` (median of the repeats shown), *build* is "
             f"`FloodModel()`. SWMM 5.2 through swmm-toolkit: `write_inp` with conduits split at {DX:g} m (the "
             "floodnet cell spacing), DYNWAVE, variable step 0.75 capped at 1 s (at 2 s SWMM blows up on the "
             "demo mine), SLOT surcharge; *wall* is its open/run/close. SWMM steps every conduit at the 1 s "
             f"cap whether dry or wet, so its cost per simulated hour is constant: the synthetic mines ran a "
             f"{args.swmm_window / 60:.0f}-minute window scaled to 24 h (checked on the demo: 2 h x 12 = "
             f"{scale_check[0]:.1f} s against {scale_check[1]:.1f} s for the full 24 h, so scaled times "
             f"{'are lower bounds' if scale_check[0] < scale_check[1] else 'may be upper bounds'}). Both models run "
             f"on one thread. Ratio = SWMM / (floodnet build + run).")
    L.append("")
    L.append("| mine | roadways | floodnet cells | runs | build (s) | run, 24 h (s) | steps | nodes reached | "
             "SWMM conduits | SWMM, 24 h (s) | SWMM continuity | SWMM / floodnet |")
    L.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in speed_rows:
        L.append(r["md"])
    L.append("")
    L.append(f"**Speed against error** on the demo mine, the first {args.error_duration / 60:.0f} minutes of its inrush (2 m³/s "
             f"decaying over 8 h); wall = build + run, median of {args.repeats} runs (SWMM: its open/run/close, "
             f"median of {args.repeats}); against a floodnet reference (default settings: Saint-Venant, van Leer face "
             f"depth) at dx = {args.ref_dx:g} m with wave_courant 0.5 ({ref_info}). *face depth*: `Settings.limiter`, "
             f"the default van Leer limited face depth or first-order upwind. Errors over the {err_rows[0]['err']['nodes'] if err_rows else 0} nodes the "
             f"reference reaches (5 cm): arrival |t − t_ref| (never reached: duration − t_ref) and peak depth "
             f"|d − d_ref|, mean / max. Plot: `docs/floodnet_speed_error.png`.")
    L.append("")
    L.append("| model | scheme | face depth | dx or conduit (m) | wall (s) | arrival error mean / max (s) | "
             "peak depth error mean / max (m) | missed | extra |")
    L.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in err_rows:
        e = r["err"]
        if e is None:
            L.append(f"| {r['model']} | {r['scheme']} | {r['limiter']} | {r['dx']} | — | {r['note']} | | | |")
            continue
        L.append(f"| {r['model']} | {r['scheme']} | {r['limiter']} | {r['dx']} | {r['wall']:.2f} | {e['arr_mean']:.1f} / "
                 f"{e['arr_max']:.0f} | {e['peak_mean']:.3f} / {e['peak_max']:.2f} | {e['missed']} | {e['extra']} |")
    L.append("")
    L.append("**Against the targets.** " + " ".join(verdicts))
    L.append("")
    return "\n".join(L)


def write_section(path: Path, text: str):
    """Replace the '## floodnet' section of ``path`` (up to the next '## ' heading), or add it."""
    old = path.read_text() if path.exists() else "# Benchmarks\n\nOne section per component; each is written by its own benchmark script.\n"
    lines = old.splitlines()
    start = next((k for k, ln in enumerate(lines) if ln.strip() == SECTION), None)
    if start is None:
        new = old.rstrip("\n") + "\n\n" + text.rstrip("\n") + "\n"
    else:
        end = next((k for k in range(start + 1, len(lines)) if lines[k].startswith("## ")), len(lines))
        new = "\n".join(lines[:start] + text.rstrip("\n").splitlines() + ([""] if end < len(lines) else [])
                        + lines[end:]) + "\n"
    path.write_text(new)


def plot(err_rows, path: Path, duration, ref_dx):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    style = {("saint-venant", "van-leer"): ("o", "C0"), ("saint-venant", "upwind"): ("D", "C2"),
             ("local-inertial", "van-leer"): ("s", "C1"), ("DYNWAVE", ""): ("^", "C3")}
    for ax, key, label in ((axes[0], "arr_mean", "mean arrival-time error (s)"),
                           (axes[1], "peak_mean", "mean peak-depth error (m)")):
        for (scheme, limiter), (mk, col) in style.items():
            rows = [r for r in err_rows if r["scheme"] == scheme and r["limiter"] == limiter and r["err"] is not None]
            if not rows:
                continue
            x = [r["wall"] for r in rows]
            y = [max(r["err"][key], 1e-4) for r in rows]
            ax.loglog(x, y, mk + ("-" if scheme != "DYNWAVE" else ""), color=col,
                      label="SWMM DYNWAVE" if scheme == "DYNWAVE" else f"floodnet {scheme}, {limiter}")
            for r, xi, yi in zip(rows, x, y):
                ax.annotate(str(r["dx"]), (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"demo mine, first {duration / 60:.0f} min: error against a dx = {ref_dx:g} m reference vs wall time "
                 f"(labels: dx or SWMM conduit length, m)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ----------------------------------------------------------------------------- main
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="also the 100,000-roadway mine (hours)")
    ap.add_argument("--big-limit", type=float, default=4 * 3600.0, help="s; stop the 100,000 run after this")
    ap.add_argument("--repeats", type=int, default=3, help="runs of the demo and 1,000-roadway mines (median)")
    ap.add_argument("--repeats-large", type=int, default=1, help="runs of the 10,000 and 100,000-roadway mines")
    ap.add_argument("--swmm-window", type=float, default=1800.0, help="s simulated by SWMM on synthetic mines")
    ap.add_argument("--error-duration", type=float, default=7200.0, help="s of the speed/error study")
    ap.add_argument("--duration", type=float, default=DAY, help="s of flooding timed (24 h)")
    ap.add_argument("--ref-dx", type=float, default=1.25, help="m; cell spacing of the error study's reference")
    ap.add_argument("--error-dx", type=float, nargs="+", default=[40.0, 28.0, 20.0, 14.0, 12.0, 10.0, 7.0, 6.0, 5.0],
                    help="m; cell spacings of the error study")
    ap.add_argument("--no-docs", action="store_true", help="print only; leave docs/ alone")
    args = ap.parse_args(argv)

    t_start = time.perf_counter()
    facts = machine_facts()
    load0 = load()
    log(f"machine: {facts}")
    warm_s = warm_up()
    log(f"warm-up (compilation) {warm_s:.1f} s")

    # ---- 1 + 2: 24 h wall times, floodnet and SWMM
    cases = [("demo", mines.load("demo"), args.repeats)]
    for n in (1000, 10000) + ((100000,) if args.big else ()):
        t0 = time.perf_counter()
        m = mines.synthetic(n, 0)
        log(f"synthetic({n}) generated in {time.perf_counter() - t0:.1f} s")
        cases.append((f"synthetic {n:,}", m, args.repeats if n <= 1000 else args.repeats_large))
    speed_rows = []
    scale_check = (math.nan, math.nan)
    for name, m, reps in cases:
        big = len(m.roadways) >= 100000
        runs = []
        for k in range(reps):
            r = floodnet_run(m, args.duration, Settings(), limit_s=args.big_limit if big else None)
            log(f"floodnet {name}: build {r.build_s:.2f} s, run {r.run_s:.2f} s, {r.steps} steps, reached "
                f"{r.reached}, balance {r.mass_balance_m3:.2g} m3{', ' + r.error if r.error else ''}")
            runs.append(r)
            if r.error:
                break
        ncells = runs[-1].volumes
        run_med = statistics.median(r.run_s for r in runs)
        build_med = statistics.median(r.build_s for r in runs)
        fn_note = ""
        if runs[-1].error:
            frac = runs[-1].simulated_s / args.duration
            fn_note = f" ({runs[-1].error} at {runs[-1].simulated_s / 3600:.1f} h)"
            run_txt = f"> {run_med:.0f}{fn_note}"
        else:
            run_txt = f"{run_med:.2f}" + (f" ({', '.join(f'{r.run_s:.1f}' for r in runs)})" if reps > 1 else "")
        # SWMM
        if name == "demo":
            sw = swmm_run(m, args.duration, DX)
            sw2 = swmm_run(m, 7200.0, DX)
            scale_check = (sw2.wall_s * args.duration / 7200.0, sw.wall_s)
            sw_wall = sw.wall_s
            sw_txt = f"{sw.wall_s:.1f}"
            log(f"SWMM demo 24 h {sw.wall_s:.1f} s (2 h: {sw2.wall_s:.1f} s), continuity {sw.continuity_pct} %")
        else:
            sw = swmm_run(m, args.swmm_window, DX)
            sw_wall = sw.wall_s * args.duration / args.swmm_window
            sw_txt = f"{sw_wall:.0f} ({args.swmm_window / 60:.0f} min: {sw.wall_s:.1f} s, scaled)"
            log(f"SWMM {name} {args.swmm_window:.0f} s window: {sw.wall_s:.1f} s -> {sw_wall:.0f} s for 24 h, "
                f"continuity {sw.continuity_pct} %")
        ratio = sw_wall / (build_med + run_med) if not runs[-1].error else math.nan
        speed_rows.append({"name": name, "roadways": len(m.roadways), "run": run_med, "build": build_med,
                           "swmm": sw_wall, "ratio": ratio, "error": runs[-1].error,
                           "md": f"| {name} | {len(m.roadways):,} | {ncells:,} | {len(runs)} | {build_med:.2f} | "
                                 f"{run_txt} | {runs[-1].steps:,} | {runs[-1].reached} | {sw.conduits:,} | {sw_txt} | "
                                 f"{sw.continuity_pct:.3f} % | "
                                 f"{'—' if math.isnan(ratio) else f'{ratio:.1f}'} |"})

    # ---- 3: error against wall time
    log("speed/error study on the demo mine")
    demo = mines.load("demo")
    T = args.error_duration
    t0 = time.perf_counter()
    ref_run = floodnet_run(demo, T, Settings(dx=args.ref_dx, wave_courant=0.5), report=T, keep=True)
    log(f"reference dx {args.ref_dx:g} m: {ref_run.run_s:.1f} s, {ref_run.steps} steps"
        f"{', ' + ref_run.error if ref_run.error else ''}")
    ref_info = f"{ref_run.run_s:.0f} s, {ref_run.steps:,} steps"
    ref = fn_arrival_peak(ref_run.results)
    err_rows = []
    for adv, limiter in ((True, "van-leer"), (True, "upwind"), (False, "van-leer")):
        for dx in args.error_dx:
            s = Settings(dx=dx, advection=adv, limiter=limiter)
            runs = [floodnet_run(demo, T, s, report=T, keep=True) for _ in range(args.repeats)]
            r = runs[-1]
            wall = statistics.median(x.build_s + x.run_s for x in runs)
            row = {"model": "floodnet", "scheme": s.scheme, "limiter": limiter, "dx": f"{dx:g}", "wall": wall,
                   "err": None if r.error else errors(ref, fn_arrival_peak(r.results), T), "note": r.error}
            err_rows.append(row)
            log(f"floodnet {s.scheme} {limiter} dx {dx:g}: {row['wall']:.2f} s, {row['err']}")
    for max_len, lab in ((20.0, "20"), (None, "unsplit")):
        sws = [swmm_run(demo, T, max_len, report=10.0, keep=True) for _ in range(args.repeats)]
        sw = sws[-1]
        row = {"model": "SWMM", "scheme": "DYNWAVE", "limiter": "", "dx": lab,
               "wall": statistics.median(x.wall_s for x in sws),
               "err": errors(ref, sw_arrival_peak(sw.result), T), "note": None}
        err_rows.append(row)
        log(f"SWMM conduits {lab}: {sw.wall_s:.2f} s, continuity {sw.continuity_pct} %, {row['err']}")

    # ---- verdicts against the targets (reported, not asserted)
    verdicts = []
    r10k = next((r for r in speed_rows if r["roadways"] == 10000), None)
    if r10k:
        ok = (not r10k["error"]) and r10k["run"] < 10.0
        verdicts.append(f"{args.duration / 3600:g} h of the 10,000-roadway mine in under 10 s: {'met' if ok else 'not met'} "
                        f"({r10k['run']:.2f} s to run, {r10k['run'] / 10:.2f}x the target).")
    ratios = [f"{r['name']} {r['ratio']:.1f}x" for r in speed_rows if not math.isnan(r["ratio"])]
    verdicts.append(f"Faster than SWMM at equal resolution (24 h): {', '.join(ratios)}.")
    fn_rows = [r for r in err_rows if r["model"] == "floodnet" and r["err"]]
    for sw in (r for r in err_rows if r["model"] == "SWMM"):
        e = sw["err"]
        lab = f"SWMM with {sw['dx']} m conduits" if sw["dx"] != "unsplit" else "SWMM with unsplit conduits"
        parts = []
        for keys, what in ((("arr_mean", "peak_mean"), "error on both measures"), (("arr_mean",), "arrival error"),
                           (("peak_mean",), "peak-depth error")):
            ok = [r for r in fn_rows if all(r["err"][k] <= e[k] for k in keys)]
            if ok:
                best = min(ok, key=lambda r: r["wall"])
                parts.append(f"at equal or smaller {what} the fastest floodnet run ({best['scheme']}, "
                             f"{best['limiter']}, dx "
                             f"{best['dx']} m) takes {best['wall']:.2f} s, "
                             + (f"{sw['wall'] / best['wall']:.1f}x faster" if sw["wall"] >= best["wall"]
                                else f"{best['wall'] / sw['wall']:.1f}x slower"))
            else:
                parts.append(f"no floodnet run (dx >= {min(args.error_dx):g} m) is at equal or smaller {what}")
        verdicts.append(f"Against {lab} ({sw['wall']:.2f} s; arrival {e['arr_mean']:.1f} s, peak depth "
                        f"{e['peak_mean']:.3f} m mean): " + "; ".join(parts) + ".")
    sw20 = next(r for r in err_rows if r["model"] == "SWMM" and r["dx"] == "20")
    ok = [r for r in fn_rows if r["err"]["arr_mean"] <= sw20["err"]["arr_mean"]
          and r["err"]["peak_mean"] <= sw20["err"]["peak_mean"]]
    met = bool(ok) and sw20["wall"] / min(r["wall"] for r in ok) >= 5.0
    verdicts.append(f"The target of >= 5x faster than SWMM at equal or smaller error is {'met' if met else 'not met'}.")

    total = time.perf_counter() - t_start
    load1 = load()
    text = section_text(facts, load0, load1, total, warm_s, speed_rows, err_rows, ref_info, args, scale_check,
                        verdicts)
    print()
    print(text)
    if not args.no_docs:
        plot(err_rows, ROOT / "docs" / "floodnet_speed_error.png", T, args.ref_dx)
        write_section(ROOT / "docs" / "benchmarks.md", text)
        log("wrote docs/benchmarks.md (section floodnet) and docs/floodnet_speed_error.png")


if __name__ == "__main__":
    main()
