"""`mineflood ensemble` without a cluster: the distributions, the seeded sampling, one scenario
on the network model (pump failures, the flooded-by times), the order-free reduction, the
NetCDF file on the forecast's mesh and the command's bad-input exits.

The Dask runs (local cluster, a real scheduler and workers, a killed worker) are in
test_ensemble_dask.py. Runs here are 30 min of the demo mine (~0.1 s each once compiled).
"""
from __future__ import annotations

import glob
import math
import os
import socket

import netCDF4
import numpy as np
import pytest
from click.testing import CliRunner

import mines
from coupling import ensemble as E
from coupling.cli import main
from coupling.units import parse_duration
from coupling.writers import NetCDFWriter
from coupling.writers.ensemble_netcdf import write_ensemble
from floodnet.model import FloodModel, Scenario

NEVER = math.inf
SETUP = E.RunSetup(duration=1800.0, report_interval=300.0)


@pytest.fixture(scope="module")
def demo():
    return mines.load("demo")


# ----------------------------------------------------------------------- distributions
def test_distributions_parse_fixed_uniform_lognormal_and_never():
    assert E.parse_distribution("2.5", "--rate") == E.Distribution("fixed", 2.5)
    assert E.parse_distribution("uniform:1,3", "--rate") == E.Distribution("uniform", 1.0, 3.0)
    assert E.parse_distribution("lognormal:2,0.5", "--rate") == E.Distribution("lognormal", 2.0, 0.5)
    hours = E.parse_distribution("uniform:1h,6h", "--stop", parse=parse_duration, never="never")
    assert hours == E.Distribution("uniform", 3600.0, 21600.0)
    assert E.parse_distribution("never", "--stop", parse=parse_duration, never="never").a == NEVER


@pytest.mark.parametrize("text", ["-1", "uniform:-1,2", "uniform:3,1", "lognormal:0,0.5", "lognormal:2,-1",
                                  "normal:1,2", "uniform:1", "nan", "inf", "two"])
def test_bad_distributions_are_refused_naming_the_option(text):
    with pytest.raises(mines.MineError, match="--rate"):
        E.parse_distribution(text, "--rate")


def test_lognormal_median_is_the_given_median():
    # 4000 draws: the sample median of ln X has a standard error of 1.25 * 0.5 / sqrt(4000) = 0.01,
    # so 5 % (about 5 standard errors) cannot fail by chance but catches a mean/median mix-up
    # (which would shift the median by exp(0.125) = 13 %).
    rng = np.random.default_rng(3)
    d = E.Distribution("lognormal", 2.0, 0.5)
    x = np.array([d.sample(rng) for _ in range(4000)])
    assert np.median(x) == pytest.approx(2.0, rel=0.05)
    assert np.std(np.log(x)) == pytest.approx(0.5, rel=0.05)


# ----------------------------------------------------------------------- sampling
def spec_for(mine, **kw):
    base = dict(inrush_nodes=tuple(E.nodes_within(mine, 1300.0, -460.0, 200.0)),
                rate=E.Distribution("lognormal", 2.0, 0.5), decay=E.Distribution("uniform", 3600.0, 8 * 3600.0),
                stop=E.Distribution("uniform", 600.0, 7200.0), pump_failure=E.Distribution("uniform", 0.0, 3600.0))
    base.update(kw)
    return E.EnsembleSpec(**base)


def test_nodes_within_a_distance_of_a_point(demo):
    near = E.nodes_within(demo, 1300.0, -460.0, 200.0)
    assert near and all(math.hypot(demo.node(n).x - 1300.0, demo.node(n).y + 460.0) <= 200.0 for n in near)
    outside = [n.id for n in demo.nodes if n.id not in near]
    assert all(math.hypot(demo.node(n).x - 1300.0, demo.node(n).y + 460.0) > 200.0 for n in outside)


def test_sampling_is_seeded_and_scenario_i_does_not_depend_on_the_sample_count(demo):
    spec = spec_for(demo)
    a = E.sample_scenarios(spec, 40, seed=7, n_pumps=1)
    assert a == E.sample_scenarios(spec, 40, seed=7, n_pumps=1)
    assert a[:15] == E.sample_scenarios(spec, 15, seed=7, n_pumps=1)
    assert a != E.sample_scenarios(spec, 40, seed=8, n_pumps=1)
    assert [s.index for s in a] == list(range(40))
    assert {s.inrush_node for s in a} <= set(spec.inrush_nodes) and len({s.inrush_node for s in a}) > 1
    assert all(3600.0 <= s.tau <= 8 * 3600.0 and 600.0 <= s.stop_time <= 7200.0 and 0 <= s.pump_failure[0] <= 3600
               for s in a)


def test_samples_below_one_and_unknown_nodes_are_bad_input(demo):
    with pytest.raises(mines.MineError, match="--samples 0"):
        E.sample_scenarios(spec_for(demo), 0, seed=1, n_pumps=1)
    with pytest.raises(mines.MineError, match="NOPE"):
        spec_for(demo, inrush_nodes=("NOPE",)).check(demo)


# ----------------------------------------------------------------------- one scenario
def test_a_pump_failing_stops_its_outflow_at_the_failure_time(demo):
    # 3 m3/s into the sump: its pump starts within minutes and runs until it fails.
    def run(t_fail):
        return E.run_sample(demo, E.Sample(0, "SUMP", 3.0, NEVER, NEVER, (t_fail,)), SETUP)

    pumped = FloodModel(demo, Scenario(duration=1800, report_interval=300,
                                       inrushes=[E.Sample(0, "SUMP", 3.0, NEVER, NEVER, ()).inrush()])).run()
    out_at = dict(zip(pumped.times, pumped.series("outflow_volume")))
    never, at_600, at_0 = run(NEVER), run(600.0), run(0.0)
    assert out_at[1800.0] > 50.0                        # the pump does run in this scenario
    # Same arithmetic up to the failure (both stop at the 600 s report), nothing pumped after:
    # equal to rounding; 1e-12 relative leaves room for nothing else.
    assert never.outflow_volume == pytest.approx(out_at[1800.0], rel=1e-12)
    assert at_600.outflow_volume == pytest.approx(out_at[600.0], rel=1e-12)
    assert at_0.outflow_volume == 0.0
    assert at_0.flooded_volume[-1] > at_600.flooded_volume[-1] > never.flooded_volume[-1]


def test_scenarios_that_force_water_into_a_full_mine_are_named():
    """A closed 100 m heading (1,200 m^3, no way out) under 1 m^3/s for 2 h is full after
    20 min; the 6,000 m^3 after that only compress the slot. The scenario says so, and the
    summary names it; a scenario that stops at 10 minutes does not."""
    from floodnet_cases import straight
    from coupling.ensemble_cmd import confinement_warnings
    m = straight(length=100.0, width=4.0, height=3.0, n=0.03, inflow=1.0)
    setup = E.RunSetup(duration=7200.0, report_interval=600.0)
    full = E.run_sample(m, E.Sample(0, "A", 1.0, NEVER, NEVER, ()), setup)
    short = E.run_sample(m, E.Sample(1, "A", 1.0, NEVER, 600.0, ()), setup)
    assert full.confined and not short.confined
    acc = E.Accumulator(2, len(m.nodes), setup.report_times())
    acc.add(full)
    acc.add(short)
    res = acc.result()
    assert res.confined == (0,)
    w = confinement_warnings(res)
    assert len(w) == 1 and "in 1 of 2 scenarios (scenario 0)" in w[0]


def test_scenarios_whose_head_surged_far_over_every_roof_are_named(demo, tmp_path):
    """1,000 m^3 in about a second into the demo (open to the surface, so never full
    everywhere) reads a head of about 1,700 m at the inrush node: the forecast's summary
    names that as not a forecast (test_floodnet_confinement), and so must the ensemble's,
    naming the scenario; the demo's own 2 m^3/s does not surge."""
    from coupling.ensemble_cmd import surge_warnings
    node = demo.inrushes[0].node
    surged = E.run_sample(demo, E.Sample(0, node, 1000.0, 1.0, NEVER, (NEVER,)), SETUP)
    calm = E.run_sample(demo, E.Sample(1, node, 2.0, NEVER, NEVER, (NEVER,)), SETUP)
    assert surged.surged and not surged.confined
    assert not calm.surged
    acc = E.Accumulator(2, len(demo.nodes), SETUP.report_times())
    acc.add(calm)
    acc.add(surged)
    res = acc.result()
    assert res.surged == (0,) and res.confined == ()
    w = surge_warnings(res)
    assert len(w) == 1 and "in 1 of 2 scenarios (scenario 0)" in w[0] and "not a forecast" in w[0]
    # and the ensemble file says which scenarios these are
    samples = [E.Sample(0, node, 1000.0, 1.0, NEVER, (NEVER,)), E.Sample(1, node, 2.0, NEVER, NEVER, (NEVER,))]
    path = tmp_path / "surge.nc"
    write_ensemble(path, E.build_model(demo, samples[0], SETUP).mesh(), res, samples)
    with netCDF4.Dataset(path) as ds:
        assert ds.surged_scenarios == "0" and ds.confined_scenarios == ""


def test_flood_times_are_the_solvers_per_step_first_crossing(demo):
    sample = E.Sample(0, "DH1300E3_1", 2.0, 8 * 3600.0, NEVER, (NEVER,))
    r = E.run_sample(demo, sample, SETUP)
    ref = FloodModel(demo, Scenario(duration=1800, report_interval=300, inrushes=[sample.inrush()],
                                    impassable_depth=0.5)).run()
    depth = ref.series("node_depth")
    flooded = r.flooded_by(ref.times)
    # Flooded at a report time implies flooded by it; once flooded, always "flooded by".
    assert np.all(flooded[depth >= 0.5])
    assert np.all(np.diff(flooded.astype(int), axis=0) >= 0)
    assert np.isfinite(r.flood_time).sum() >= 3
    assert np.all(r.max_depth[np.isfinite(r.flood_time)] >= 0.5)
    assert np.all(r.arrival_time <= r.flood_time)       # 5 cm comes before 50 cm
    assert r.flooded_volume[-1] == pytest.approx(ref.snapshots[-1].flooded_volume, rel=1e-12)


def test_a_solver_failure_names_the_scenario_and_survives_pickling(demo, monkeypatch):
    import pickle

    from floodnet.model import FloodModel as Model, SolverError

    def fail(self, t_end, max_steps=200_000):
        raise SolverError("the level solver did not converge at t = 12 s in node 'SUMP'", 12.0, "node 'SUMP'")

    monkeypatch.setattr(Model, "advance_to", fail)
    with pytest.raises(E.ScenarioFailed) as info:
        E.run_sample(demo, E.Sample(3, "SUMP", 1.0, NEVER, NEVER, (NEVER,)), SETUP)
    back = pickle.loads(pickle.dumps(info.value))          # as it travels from a worker to the client
    assert "scenario 3" in str(back) and "SUMP" in str(back) and "12 s" in str(back)


# ----------------------------------------------------------------------- reduction
def test_quantiles_with_never_count_never_as_later_than_any_time():
    a = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, NEVER], [4.0, NEVER]])
    q = E.quantiles_with_never(a, (0.1, 0.5, 0.9))
    assert np.allclose(q[:, 0], np.quantile(a[:, 0], (0.1, 0.5, 0.9)))
    assert q[0, 1] == pytest.approx(1.3) and q[1, 1] == NEVER and q[2, 1] == NEVER
    assert E.quantiles_with_never(np.array([[NEVER]]), (0.5,))[0, 0] == NEVER


def fake_result(i, n_nodes, times, rng):
    flood = np.where(rng.random(n_nodes) < 0.5, rng.uniform(0, times[-1] * 1.2, n_nodes), NEVER)
    arrival = np.minimum(flood, rng.uniform(0, times[-1], n_nodes))
    return E.SampleResult(i, arrival, flood, rng.random(n_nodes), rng.random(len(times)) * 1e3, 1.0, 0.5, 10,
                          0.1, True)


def test_the_reduction_does_not_depend_on_the_order_results_come_in():
    times = SETUP.report_times()
    rng = np.random.default_rng(0)
    results = [fake_result(i, 12, times, rng) for i in range(30)]

    def reduce(order):
        acc = E.Accumulator(30, 12, times)
        for k in order:
            acc.add(results[k])
        return acc.result()

    a, b = reduce(range(30)), reduce(np.random.default_rng(1).permutation(30))
    for name in ("flood_probability", "arrival_probability", "arrival_quantiles", "expected_flooded_volume"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert (a.most_likely, a.worst) == (b.most_likely, b.worst)
    flooded = np.array([r.flooded_by(times) for r in results])
    np.testing.assert_array_equal(a.flood_probability, flooded.mean(axis=0))
    ends = flooded[:, -1].sum(axis=1)
    assert ends[a.worst] == ends.max()


def test_a_scenario_reduced_twice_is_an_error_not_a_bias():
    times = SETUP.report_times()
    r = fake_result(0, 3, times, np.random.default_rng(0))
    acc = E.Accumulator(2, 3, times)
    acc.add(r)
    with pytest.raises(ValueError, match="twice"):
        acc.add(r)
    with pytest.raises(ValueError, match="1 of 2"):
        acc.result()


# ----------------------------------------------------------------------- the file
@pytest.fixture(scope="module")
def ensemble_file(tmp_path_factory, demo):
    spec = spec_for(demo)
    samples = E.sample_scenarios(spec, 4, seed=2, n_pumps=1)
    acc = E.Accumulator(4, len(demo.nodes), SETUP.report_times())
    for r in E.run_serial(demo, samples, SETUP):
        acc.add(r)
    mesh = E.build_model(demo, samples[0], SETUP).mesh()
    path = tmp_path_factory.mktemp("ens") / "ens.nc"
    write_ensemble(path, mesh, acc.result(), samples, pump_ids=["P1"], setup=SETUP, spec=spec, seed=2)
    return path, mesh, acc.result(), samples


def test_file_holds_probabilities_and_quantiles_on_the_mesh_only_1d_or_2d(ensemble_file):
    path, mesh, res, _ = ensemble_file
    with netCDF4.Dataset(path) as ds:
        assert ds.dimensions["time"].size == len(SETUP.report_times())
        assert ds["flood_probability"].dimensions == ("time", "mesh1d_nNodes")
        for name in ("arrival_time_p10", "arrival_time_p50", "arrival_time_p90", "arrival_probability"):
            assert ds[name].dimensions == ("mesh1d_nNodes",)
        for name, var in ds.variables.items():
            if getattr(var, "mesh", None):
                assert var.ndim in (1, 2) and var.location in ("node", "edge"), name
        np.testing.assert_array_equal(ds["flood_probability"][:], res.flood_probability)
        p50 = ds["arrival_time_p50"][:]
        # never (inf) is stored as the fill value, read back masked
        assert np.array_equal(np.ma.getmaskarray(p50), ~np.isfinite(res.quantile[0.5]))
        assert ds["scenario_pump_failure_time"].dimensions == ("scenario", "pump")
        assert ds.Conventions == "CF-1.8 UGRID-1.0" and int(ds.n_samples) == 4


def test_file_shares_the_forecast_mesh_and_reads_as_ugrid(ensemble_file, tmp_path, demo):
    import xugrid
    from ugrid_checks.check import check_dataset

    path, mesh, _, samples = ensemble_file
    fc = tmp_path / "fc.nc"
    model = E.build_model(demo, samples[0], E.RunSetup(60.0, 60.0))
    with NetCDFWriter(fc) as w:
        model.run(observers=[w])
    with netCDF4.Dataset(path) as a, netCDF4.Dataset(fc) as b:
        mesh_vars = [v for v in b.variables if v.startswith("mesh1d")]
        assert len(mesh_vars) >= 12
        for v in mesh_vars:
            assert a[v].dimensions == b[v].dimensions and a[v].ncattrs() == b[v].ncattrs(), v
            np.testing.assert_array_equal(a[v][:], b[v][:])
    grid = xugrid.open_dataset(path).ugrid.grid
    assert isinstance(grid, xugrid.Ugrid1d)
    checker = check_dataset(str(path), print_summary=False)
    # as for the forecast file: the one advisory is DESIGN.md's node_dimension (A106)
    records = checker.logger.report_statement_logrecords()
    assert checker.logger.N_FAILURES == 0 and all("A106" in r.msg for r in records), [r.msg for r in records]


def test_file_is_written_atomically(tmp_path, ensemble_file):
    _, mesh, res, samples = ensemble_file
    target = tmp_path / "bad.nc"
    with pytest.raises(Exception):
        write_ensemble(target, mesh, res, samples[:2])     # 2 scenario rows for 4 results: fails mid-way
    assert not target.exists() and not glob.glob(str(tmp_path / ".*tmp*"))


# ----------------------------------------------------------------------- the command's bad input
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("args, message", [
    (["--inrush", "NOPE"], "NOPE"),
    (["--rate", "-2"], "--rate -2"),
    (["--rate", "uniform:-1,2"], "--rate"),
    (["--samples", "0"], "--samples 0"),
    (["--inrush", "SHAFT_TOP"], "--inrush SHAFT_TOP: node 'SHAFT_TOP' is a shaft top"),
    (["--arrival-depth", "0.6", "--flood-depth", "0.5"], "--arrival-depth 0.6 is deeper than --flood-depth 0.5"),
    (["--near", "5000,5000", "--within", "1"], "no node lies within"),
    (["--scheduler", "tcp://127.0.0.1:{port}", "--connect-timeout", "2s"], "no Dask scheduler answered"),
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers"),
    (["-o", "{tmp}/out.csv"], "NetCDF"),
])
def test_bad_input_exits_2_with_a_message(args, message, tmp_path):
    args = [a.format(port=free_port(), tmp=tmp_path) for a in args]
    r = CliRunner().invoke(main, ["ensemble", "demo", "--duration", "10min", "--samples", "2", *args])
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert not os.listdir(tmp_path)


def test_near_leaves_out_the_boundaries_an_inrush_would_leave_by():
    """--near the demo's shaft top: its collar holds no water, the two shaft stations below do."""
    from coupling.ensemble_cmd import candidate_nodes
    import mines
    mine = mines.load("demo")
    assert candidate_nodes(mine, (), "SHAFT_TOP", 1.0, "demo") == ["L1_SHAFT", "L2_SHAFT"]
