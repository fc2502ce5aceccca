"""Asking for the CUDA backend where it cannot run is a clear error, not a crash,
and importing sph never needs numba-cuda."""
import os
import subprocess
import sys

import numba
import pytest

from sph import backends, schemes
from sph.cases import __main__ as cli
from sph.cases import hydrostatic


def _no_gpu():
    return backends.cuda_unavailable() is not None


needs_no_gpu = pytest.mark.skipif(not _no_gpu(), reason="this machine can run the CUDA backend")


@needs_no_gpu
def test_cuda_backend_without_a_gpu_raises_a_value_error_naming_the_fix():
    with pytest.raises(ValueError, match=r"GPU.*backend 'cpu'"):
        backends.get("cuda")


@needs_no_gpu
def test_simulation_with_backend_cuda_without_a_gpu_raises_value_error():
    sim = hydrostatic.setup(schemes.stable(), dim=2, dx=0.02, depth=0.1)
    with pytest.raises(ValueError, match="--backend cpu"):
        sim.use_backend("cuda")
    assert sim.backend.NAME == "cpu"     # the run can go on where it was


@needs_no_gpu
def test_cli_backend_cuda_without_a_gpu_exits_2_with_a_message(tmp_path, capsys):
    assert cli.main(["hydrostatic", "--backend", "cuda", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: backend 'cuda' needs an NVIDIA GPU") and "--backend cpu" in err
    assert not (tmp_path / "out").exists()   # refused before any work


def test_cuda_backend_without_numba_cuda_names_the_package(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba.cuda", None)     # as if numba-cuda were not installed
    monkeypatch.delattr(numba, "cuda", raising=False)
    with pytest.raises(ValueError, match=r"pip install 'mineflood\[cuda\]'"):
        backends.get("cuda")


def test_importing_sph_and_running_on_the_cpu_does_not_import_numba_cuda():
    code = ("import sys; import sph, sph.cases.__main__, sph.backends; sph.backends.get('cpu'); "
            "print('numba.cuda' in sys.modules)")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "False"
