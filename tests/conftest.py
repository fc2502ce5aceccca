import glob
import hashlib
import os
import sys

HERE = os.path.dirname(__file__)
ROOT = os.path.dirname(HERE)

# test helpers (floodnet_cases, writer_helpers) live beside the tests
sys.path.insert(0, HERE)


def _drop_stale_numba_caches(packages):
    """Delete the packages' Numba disk caches when any of their sources changed.

    Numba keys a cached function on its own file's time stamp and size only. The kernels
    inline functions from other files (floodnet.kernels from floodnet.geometry and
    mines.sections; sph.backends from sph.kernels), so after a checkout or edit that
    touches only those, the tests would run the old machine code with no sign of it.
    One digest over every source of the group decides; a fresh clone has nothing to drop.
    Caches kept elsewhere (NUMBA_CACHE_DIR) are not looked at."""
    files = sorted(f for p in packages for f in glob.glob(os.path.join(ROOT, p, "**", "*.py"), recursive=True))
    if not files:
        return
    h = hashlib.sha256()
    for f in files:
        h.update(os.path.relpath(f, ROOT).encode())
        with open(f, "rb") as fh:
            h.update(fh.read())
    digest = h.hexdigest()
    stamp = os.path.join(ROOT, packages[0], "__pycache__", "numba-sources.sha256")
    try:
        with open(stamp) as fh:
            if fh.read().strip() == digest:
                return
    except OSError:
        pass
    for p in packages:
        for f in glob.glob(os.path.join(ROOT, p, "**", "__pycache__", "*.nb[ic]"), recursive=True):
            try:
                os.remove(f)
            except OSError:
                pass
    try:
        os.makedirs(os.path.dirname(stamp), exist_ok=True)
        with open(stamp, "w") as fh:
            fh.write(digest + "\n")
    except OSError:
        pass   # a read-only tree: nothing cached beside it either


for _group in (("floodnet", "mines"), ("sph",)):
    _drop_stale_numba_caches(_group)
