"""Test configuration.

The tests run in float64: the modal analysis and the IK oracle are checked against closed forms
to 1e-9, which float32 (eps ~1.2e-7) cannot resolve. Tests that exercise float32 explicitly
cast their inputs.
"""

import gc
import os
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
# JAX's persistent compilation cache (below, and the CLI's) lives in this session's directory.
os.environ["FLEXGPS_CACHE_DIR"] = tempfile.mkdtemp(prefix="flexgps-test-cache-")

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
# JAX's persistent compilation cache, as the CLI sets it (flexgps.cli._main.configure_jax), on
# for the whole session from the start: the same executable built again in a later test (a new
# jit wrapper, the planner after _executables_do_not_pile_up dropped it) is read back, not
# recompiled. The session's own directory: nothing read from or written to ~/.cache.
jax.config.update("jax_compilation_cache_dir", os.environ["FLEXGPS_CACHE_DIR"])
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
# Strict like equinox's tests: implicit rank promotion (a (n,) array silently broadcast against a
# (n, 1) one) is an error, so every broadcast in flexgps is written out.
jax.config.update("jax_numpy_rank_promotion", "raise")


#: Memory mappings of this process above which the compiled executables are dropped between
#: test modules. Each XLA:CPU executable holds a few mappings of JIT code (measured: 3.2 per
#: small function), and the kernel's vm.max_map_count is 65 530 by default: a full run of the
#: suite in one process reached it at 83 % and died in XLA (a segfault in compile, an abort in
#: executable.serialize), in the same test twice.
MAX_MAPS = 20_000


def _mappings() -> int:
    try:
        with open("/proc/self/maps", encoding="ascii", errors="replace") as fh:
            return sum(1 for _ in fh)
    except OSError:  # not Linux: nothing to count, nothing to drop
        return 0


@pytest.fixture(autouse=True, scope="module")
def _executables_do_not_pile_up():
    """After a test module, drop the compiled executables when the process holds many
    mappings (:data:`MAX_MAPS`); later modules recompile what they use."""
    yield
    if _mappings() > MAX_MAPS:
        from flexgps.planning._compile import clear_compiled

        clear_compiled()
        jax.clear_caches()
        gc.collect()
