"""The CUDA backend gives the CPU backend's results: small cases run on both, the
CUDA kernels under numba-cuda's simulator (CI has no GPU).

The simulator must be switched on before numba.cuda is first imported
(numba-cuda reads ``NUMBA_ENABLE_CUDASIM`` once, at import), and it would turn
numba.cuda into the simulator for every other test of the session.  So the
runs happen in one subprocess (this file run as a script) that prints its
measurements as JSON; the tests below judge them.

Precision and tolerance.  Both backends compute in float64 and, by design,
evaluate the same pair functions on the same cell-sorted order with the same
neighbour lists, so every sum has the same terms.  What can differ is their
order (the CPU takes each pair once and adds the partner's share from a chunk
buffer, ``sph.backends.cpu.HalfPairs``; CUDA sums each particle's list), how
each compiled body fuses multiply-adds and (CPU fast-math) reassociates: a few
ulp (~1e-16 relative) per operation.  Over the few steps
run here that stays far below 1e-12 of each quantity's scale (dx for
positions, c0 for velocities, rho0 for densities, rho0 dp/drho for pressures:
``benchmarks/gpu_check.py``'s ``scales``); measured: at most 5e-15, and 4.3e-15 once the CPU took
each pair once (the report printed by ``NUMBA_ENABLE_CUDASIM=1 python
tests/test_sph_cuda_sim.py OUT_DIR``).  Any real
defect (a missed or extra neighbour, a wrong sort, a kernel that skips
particles) moves results by 1e-4 or more.
"""
import json
import os
import subprocess
import sys

import pytest

TOL = 1e-12          # of each quantity's scale: see the module docstring
STEPS = 3


def _cases():
    """(name, CPU simulation factory) -- a few hundred particles each: the
    simulator runs each GPU thread as a Python thread."""
    import numpy as np

    from sph import schemes
    from sph.cases import dam_break as db
    from sph.cases import hydrostatic as hs
    from sph.cases import roadway as rw
    from sph.open_boundaries import Absorber
    from sph.particles import BUFFER

    def dam(name, wall_manning_n=None):
        def make():
            return db.setup(schemes.get(name), dim=2, dx=0.01, width=0.03, wall_manning_n=wall_manning_n)
        return make

    def tank_3d():
        return hs.setup(schemes.paper(), dim=3, dx=0.01, depth=0.02, width=0.02)

    def inflow():
        """Roadway with an emitter and absorbers; the buffer is moved almost onto the
        emitter face and an extra absorber cuts the fluid, so that particles are
        emitted and absorbed within the first steps."""
        sim = rw.setup(schemes.stable(), piece="straight", dim=2, dx=0.05, length=0.6)
        pa = sim.particles
        em = sim.emitters[0]
        pa.pos[pa.kind == BUFFER] += 0.49 * sim.dx * em.n
        sim.absorbers.append(Absorber(np.median(pa.pos[pa.kind == 0], axis=0), (1.0, 0.0, 0.0), name="cut"))
        sim.particles = pa
        return sim

    def level_outlet():
        """A lake running past a LevelOutlet held below its surface: in the first steps
        the water above the level spills (removed) and the water below it beyond the
        plane is set moving at the downstream speed (converted)."""
        from sph import geometry as geo
        from sph.open_boundaries import LevelOutlet
        from sph.simulation import Domain, Simulation
        s, dx = schemes.stable(), 0.02
        nl = geo.n_layers(s, dx)
        walls = np.vstack([geo.lattice((-nl * dx, 0, -nl * dx), (1.2, 0, 0), dx, 2),
                           geo.lattice((-nl * dx, 0, 0), (0.0, 0, 0.3), dx, 2)])
        fluid = geo.fluid_block((0, 0, 0), (0.8, 0, 0.1), dx, 2)
        parts = geo.build_particles(fluid, walls, s, dx, 2, 1000.0, s.c0_factor * 2.0, 9.81, surface_z=0.1)
        out = LevelOutlet((0.6, 0, 0), (1, 0, 0), (0, 0, 1), zone=0.3, interval=0.05)
        out.set_downstream(0.06, 0.3)
        return Simulation(parts, s, Domain((-0.3, 0, -0.2), (1.3, 0, 0.6)), 2, dx, u_max=2.0, absorbers=[out])

    return {"stable_2d": dam("stable"), "rough_walls_2d": dam("stable", 0.03), "paper_2d": dam("paper"),
            "paper_3d": tank_3d,
            "open_boundaries_2d": inflow, "level_outlet_2d": level_outlet}


def _gpu_check():
    """benchmarks/gpu_check.py: its state comparison is the one judged here, too."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
    import gpu_check

    return gpu_check


def _compare(make, steps):
    import time

    import numpy as np

    gc = _gpu_check()
    out = {}
    res = {}
    for backend in ("cpu", "cuda"):
        t0 = time.perf_counter()
        sim = make()
        sim.use_backend(backend)
        sim.evaluate()
        first_order = sim.particles.ids.copy()
        for k in range(steps):
            sim.step()
            if k == 1:               # a second cell sort, of moved particles
                sim.invalidate()
                sim.evaluate()
        res[backend] = (sim, gc.state(sim), first_order, sim.energies())
        out[f"{backend}_s"] = time.perf_counter() - t0
    (a, sa, oa, ea), (b, sb, ob, eb) = res["cpu"], res["cuda"]
    out.update(n=int(a.particles.n), n_cuda=int(b.particles.n), steps=a.steps, rebuilds=a.rebuilds,
               rebuilds_cuda=b.rebuilds, same_sort=bool(np.array_equal(oa, ob)),
               same_ids=bool(np.array_equal(sa["ids"], sb["ids"])), t=a.t, t_cuda=b.t,
               emitted=sum(e.n_emitted for e in a.emitters),
               emitted_cuda=sum(e.n_emitted for e in b.emitters),
               absorbed_kg=sum(ab.mass_total for ab in a.absorbers),
               absorbed_kg_cuda=sum(ab.mass_total for ab in b.absorbers),
               # energies against the largest of them (the potential energy): the kinetic
               # and elastic energies of a nearly resting start are themselves near zero
               energy_rel=max(abs(ea[k] - eb[k]) for k in ea) / max(abs(v) for v in ea.values()))
    out.update({f"{f}_rel_scale": v for f, v in gc.compare(sa, sb, a).items()})
    return out


def main():
    """Runs in the subprocess, with NUMBA_ENABLE_CUDASIM=1."""
    # the simulator hands the GIL between its thread per GPU thread; a short switch
    # interval makes that 2-3x faster (measured), and changes no arithmetic
    sys.setswitchinterval(1e-4)
    import numba

    import sph.backends.cuda as cb

    assert cb.SIMULATOR, "run with NUMBA_ENABLE_CUDASIM=1"
    launched = {}
    run = cb._run

    def recording_run(kernel, blocks, tpb, *args):
        sig = tuple(numba.typeof(a) for a in args)
        launched.setdefault(kernel.py_func.__name__, set()).add(str(sig))
        return run(kernel, blocks, tpb, *args)

    cb._run = recording_run
    report = {name: _compare(make, STEPS) for name, make in _cases().items()}
    report["launched"] = {k: sorted(v) for k, v in launched.items()}
    report["gpu_check"] = _gpu_check_smoke(sys.argv[1])
    print(json.dumps(report))


def _gpu_check_smoke(out):
    """benchmarks/gpu_check.py --smoke, in this simulator process."""
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):     # stdout carries the JSON report
        rc = _gpu_check().main(["--smoke", out])
    return {"rc": rc, "files": sorted(os.listdir(out))}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("gpu_check"))
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", NUMBA_NUM_THREADS="1")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    p = subprocess.run([sys.executable, os.path.abspath(__file__), out], env=env, capture_output=True, text=True,
                       timeout=600, cwd=root)
    assert p.returncode == 0, p.stderr[-4000:]
    r = json.loads(p.stdout.strip().splitlines()[-1])
    r["gpu_check_out"] = out
    return r


CASES = ("stable_2d", "rough_walls_2d", "paper_2d", "paper_3d", "open_boundaries_2d", "level_outlet_2d")


@pytest.mark.parametrize("case", CASES)
def test_cuda_sorts_particles_into_the_cpu_order(report, case):
    # the device counting sort (atomics, then each cell sorted by old index) must give
    # exactly the CPU's stable counting sort: the same order, hence the same sums
    r = report[case]
    assert r["same_sort"] and r["same_ids"]
    assert r["rebuilds"] == r["rebuilds_cuda"] >= 2


@pytest.mark.parametrize("case", CASES)
def test_cuda_state_matches_cpu_to_rounding(report, case):
    r = report[case]
    assert r["steps"] == STEPS and r["n"] == r["n_cuda"]
    assert abs(r["t"] - r["t_cuda"]) <= TOL * r["t"]      # the same adaptive steps
    for f in ("pos", "vel", "rho", "p"):
        assert r[f"{f}_rel_scale"] <= TOL, (f, r[f"{f}_rel_scale"])
    assert r["energy_rel"] <= TOL


def test_open_boundaries_emit_and_absorb_the_same_particles(report):
    r = report["open_boundaries_2d"]
    assert r["emitted"] > 0 and r["emitted"] == r["emitted_cuda"]
    assert r["absorbed_kg"] > 0 and r["absorbed_kg"] == r["absorbed_kg_cuda"]


def test_a_level_outlet_spills_and_holds_the_same_particles(report):
    # the water above the held level spills in the first steps, on both backends alike
    r = report["level_outlet_2d"]
    assert r["absorbed_kg"] > 0 and r["absorbed_kg"] == r["absorbed_kg_cuda"]


def test_every_kernel_runs_with_its_declared_signature(report):
    # the PTX test compiles cuda.signatures(); a run must launch every kernel with
    # exactly those argument types, or that test would check something else
    import sph.backends.cuda as cb   # imports numba.cuda, not the simulator: only names are read

    declared = {k: {str(tuple(s)) for s in sigs} for k, sigs in cb.signatures().items()}
    launched = {k: set(v) for k, v in report["launched"].items()}
    assert set(launched) == set(declared) == set(cb.KERNELS)
    for k, sigs in launched.items():
        assert sigs <= declared[k], (k, sigs - declared[k])


def test_gpu_check_smoke_run_checks_cuda_against_cpu_and_writes_its_table(report):
    # benchmarks/gpu_check.py --smoke: the GPU script end to end on a tiny case
    # (exit 0 only if its CUDA-vs-CPU check passed), table and JSON in the directory given
    assert report["gpu_check"] == {"rc": 0, "files": ["gpu_check.json", "gpu_check.md"]}
    with open(os.path.join(report["gpu_check_out"], "gpu_check.json")) as f:
        res = json.load(f)
    (row,) = res["rows"]
    assert res["ok"] and max(row["max_diff_over_scale"].values()) <= TOL
    with open(os.path.join(report["gpu_check_out"], "gpu_check.md")) as f:
        assert "| particles |" in f.read()


if __name__ == "__main__":
    main()
