"""Bitwise determinism on the CPU: the gather loops write only their own particle,
the pairwise passes add partners' shares into the rows of a fixed number of
chunks summed in chunk order (``sph.backends.cpu.HalfPairs``), and the cell sort
is stable, so the result does not depend on the run or on the thread count."""
import numba
import numpy as np
import pytest

from sph import schemes
from sph.cases import dam_break as db


def state(threads, name):
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        sim = db.setup(schemes.get(name), dim=2, dx=0.1 / 10, width=0.1)
        sim.threads = threads      # no automatic 1-thread choice for small runs
        sim.run(0.03)
    finally:
        numba.set_num_threads(old)
    pa = sim.particles
    o = np.argsort(pa.ids)
    return pa.pos[o], pa.vel[o], pa.rho[o], sim.steps


@pytest.mark.parametrize("name", ["stable", "paper"])
def test_same_run_twice_is_bitwise_identical(name):
    n = numba.get_num_threads()
    a, b = state(n, name), state(n, name)
    assert a[3] == b[3]
    for x, y in zip(a[:3], b[:3]):
        assert np.array_equal(x, y)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_thread_count_does_not_change_the_result():
    a, b = state(1, "stable"), state(2, "stable")
    for x, y in zip(a[:3], b[:3]):
        assert np.array_equal(x, y)
