"""Test configuration.

The tests run in float64: the modal analysis and the IK oracle are checked against closed forms
to 1e-9, which float32 (eps ~1.2e-7) cannot resolve. Tests that exercise float32 explicitly
cast their inputs.
"""

import os
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
# The CLI's persistent compilation cache goes to a directory of this test session, not the
# user's ~/.cache (nor another session's entries).
os.environ.setdefault("FLEXGPS_CACHE_DIR", tempfile.mkdtemp(prefix="flexgps-test-cache-"))

import jax  # noqa: E402
import pytest  # noqa: E402
from jax.experimental.compilation_cache import compilation_cache  # noqa: E402

jax.config.update("jax_enable_x64", True)
# Strict like equinox's tests: implicit rank promotion (a (n,) array silently broadcast against a
# (n, 1) one) is an error, so every broadcast in flexgps is written out.
jax.config.update("jax_numpy_rank_promotion", "raise")


@pytest.fixture(autouse=True)
def _persistent_cache_stays_off():
    """A CLI call without ``--no-cache`` switches JAX's persistent compilation cache on for the
    whole process; switch it off after the test, so that later tests compile as they would alone
    and never serialise their executables for it (a native abort in ``executable.serialize()``
    while writing the cache killed one full local run, in a test unrelated to the cache)."""
    yield
    if jax.config.jax_compilation_cache_dir is not None:
        jax.config.update("jax_compilation_cache_dir", None)
        compilation_cache.reset_cache()
