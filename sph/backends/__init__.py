"""Compute backends.  Each backend module exposes the same loop functions
(``summation_density``, ``eos_update``, ``wall_pressure``, ``forces``,
``density_rate``, ``extrema``, ``first_bad``, ``kick``, ``kick_density``,
``drift``, ``energies``) over flat particle arrays, and the state and
neighbour functions (``upload``, ``download``, ``sort_by_cell``,
``build_lists``, ``active_sets``, ``force_pairs``, ``max_displacement``,
``copy``, ``constant_array``, ``reciprocal``); ``sph.Simulation`` only calls those.
``force_pairs`` gives the pairs the force and density-rate passes walk, in the
backend's own form (the CPU: each pair once; CUDA: each particle's whole list).

* ``cpu``: Numba-parallel loops (``sph.backends.cpu``).
* ``cuda``: the same loop bodies as CUDA kernels (``sph.backends.cuda``); needs
  numba-cuda (``pip install 'mineflood[cuda]'``) and an NVIDIA GPU, or
  numba-cuda's simulator (``NUMBA_ENABLE_CUDASIM=1``, slow, for tests).
  numba.cuda is imported only when this backend is asked for.
"""
from __future__ import annotations

import importlib

BACKENDS = ("cpu", "cuda")


def cuda_unavailable() -> str | None:
    """Why the CUDA backend cannot run here (a message naming the fix), or None if it can."""
    try:
        from numba import cuda
    except ImportError as e:
        return (f"backend 'cuda' needs numba-cuda, which is not installed ({e}); "
                "install it with: pip install 'mineflood[cuda]' -- or use backend 'cpu'")
    if not cuda.is_available():
        return ("backend 'cuda' needs an NVIDIA GPU with a working driver, and numba.cuda finds none "
                "on this machine; use backend 'cpu' (--backend cpu), or run on a GPU machine "
                "(NUMBA_ENABLE_CUDASIM=1 runs numba-cuda's slow simulator instead, for tests)")
    return None


def get(name: str = "cpu"):
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; available: {', '.join(BACKENDS)}")
    if name == "cuda":
        why = cuda_unavailable()
        if why:
            raise ValueError(why)
    return importlib.import_module(f"sph.backends.{name}")
