"""The kernels still run where numba has nowhere to write its cache (compiled per process)."""

from __future__ import annotations

import os
import subprocess
import sys

import numba
import pytest

CODE = """
import warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    from ost_env import ost_v0
    from ost_env.capabilities import navigation
env = ost_v0.parallel_env()
env.reset(seed=0)
for _ in range(5):
    env.step({a: 0 for a in env.agents})
print(env.tick, type(navigation._schema._cache).__name__,
      sum("NUMBA_CACHE_DIR" in str(w.message) for w in caught))
"""


@pytest.mark.skipif(
    not hasattr(numba.core.config, "CACHE_LOCATOR_CLASSES"),
    reason="this numba has no NUMBA_CACHE_LOCATOR_CLASSES to take every cache location away",
)
def test_no_writable_cache_compiles_per_process_with_one_warning() -> None:
    # IPythonCacheLocator finds no place outside IPython: numba then has no locator at all.
    env = {**os.environ, "NUMBA_CACHE_LOCATOR_CLASSES": "IPythonCacheLocator"}
    out = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    ticks, cache, warned = out.stdout.split()
    assert ticks == "5" and cache == "NullCache" and warned == "1"
