"""Every CUDA kernel of the SPH backend compiles to real PTX for an H100/H200
(compute capability 9.0).  ``numba.cuda.compile_ptx`` needs numba-cuda's NVVM,
not a GPU, so this runs in CI; the argument types are the ones a run launches
the kernels with (``test_sph_cuda_sim`` checks that)."""
import re

import pytest

cuda = pytest.importorskip("numba.cuda")
cb = pytest.importorskip("sph.backends.cuda")

SIGNATURES = [(name, i, sig) for name, sigs in cb.signatures().items() for i, sig in enumerate(sigs)]


def test_every_kernel_has_a_signature():
    assert set(cb.signatures()) == set(cb.KERNELS)


@pytest.fixture(scope="module")
def ptx():
    out = {}
    for name, i, sig in SIGNATURES:
        out[name, i], _ = cuda.compile_ptx(cb.KERNELS[name].py_func, sig, cc=(9, 0))
    return out


@pytest.mark.parametrize("name,i", [(n, i) for n, i, _ in SIGNATURES])
def test_kernel_compiles_to_ptx_for_sm90(ptx, name, i):
    text = ptx[name, i]
    assert re.search(r"^\.target sm_90", text, re.M)
    assert re.search(r"^\.visible \.entry ", text, re.M)    # a kernel entry point, not only device code


@pytest.mark.parametrize("name", ["forces_k", "density_rate_k", "wall_pressure_k", "summation_density_k"])
def test_pair_kernels_compute_in_float64(ptx, name):
    # the backend's precision choice (fp64, like the CPU; docs/sph.md): no fp32 arithmetic
    text = ptx[name, 0]
    assert re.search(r"\b(fma\.rn|mul\.rn|add\.rn|mul|add)\.f64\b", text)
    assert not re.search(r"\b(fma\.rn|mul|add|sub|div\.rn)\.f32\b", text)
