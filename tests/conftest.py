"""Test configuration.

The tests run in float64: the modal analysis and the IK oracle are checked against closed forms
to 1e-9, which float32 (eps ~1.2e-7) cannot resolve. Tests that exercise float32 explicitly
cast their inputs.
"""

import gc
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
# Strict like equinox's tests: implicit rank promotion (a (n,) array silently broadcast against a
# (n, 1) one) is an error, so every broadcast in flexgps is written out.
jax.config.update("jax_numpy_rank_promotion", "raise")


#: Memory mappings of this process above which the compiled executables are dropped between
#: test modules. Each XLA:CPU executable holds a few mappings of JIT code (measured: 3.2 per
#: small function), and the kernel's vm.max_map_count is 65 530 by default: a full run of the
#: suite in one process reached it at 83 % and died in XLA (a segfault in compile, an abort in
#: executable.serialize), in the same test twice. 40 000 leaves room for the largest module
#: (about 10 000 mappings measured) and clears rarely: each clear costs later modules recompiles.
MAX_MAPS = 40_000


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
