"""The notebooks under notebooks/ run top to bottom on a fresh kernel, and are committed clean.

Each notebook is executed with nbclient on a new IPython kernel started from *this* interpreter
(``sys.executable -m ipykernel_launcher``), so nothing needs to be registered with Jupyter and a
fresh ``pip install -e '.[dev]'`` is enough. The kernel runs in a temporary directory, with
IPython's and Jupyter's runtime directories there too, and the test checks that the notebook
left no file behind. A failing cell (the notebooks assert their own claims) fails the test.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpec
from jupyter_client.manager import AsyncKernelManager
from nbclient import NotebookClient

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
#: Every notebook, in order (one per line: add a new one here).
EXPECTED = (
    "01_reproduce_paper.ipynb",
    "02_weight_sweep.ipynb",
    "03_obstacles.ipynb",
    "04_dynamics.ipynb",
    "05_fast_moves.ipynb",
    "06_explore.ipynb",
)
NOTEBOOKS = [NOTEBOOK_DIR / name for name in EXPECTED]

#: Per-cell limit. The slowest cell (the 44-member sweep of notebook 02) takes ~30 s on a busy
#: 2-core machine; 300 s only catches a hang, not a slow CI runner.
CELL_TIMEOUT_S = 300


class ThisInterpreterKernelManager(AsyncKernelManager):
    """A kernel manager whose ``python3`` kernel is ipykernel on ``sys.executable``.

    Bypasses kernelspec lookup, so a kernel registered elsewhere (e.g. a global ``python3``
    pointing at another Python) can never be picked up instead of this environment.
    """

    @property
    def kernel_spec(self) -> KernelSpec:
        return KernelSpec(
            argv=[sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            display_name=f"Python {sys.version_info.major} (this interpreter)",
            language="python",
        )


def code_cells(nb):
    return [c for c in nb.cells if c.cell_type == "code"]


def test_the_expected_notebooks_exist():
    found = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))
    assert found == sorted(EXPECTED)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_clean(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    cells = code_cells(nb)
    dirty = [i for i, c in enumerate(cells) if c.outputs or c.execution_count is not None]
    assert dirty == [], f"{path.name}: code cells {dirty} have outputs; clear them"
    first = cells[0].source
    assert "%matplotlib inline" in first and 'jax.config.update("jax_enable_x64", True)' in first
    assert nb.metadata.kernelspec.name == "python3"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    work = tmp_path / "cwd"
    work.mkdir()
    # The kernel inherits the environment: keep IPython's profile and the connection file here.
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("MPLBACKEND", "Agg")  # only matters before %matplotlib inline
    before = sorted(p.name for p in NOTEBOOK_DIR.iterdir())

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        kernel_name="python3",
        kernel_manager_class=ThisInterpreterKernelManager,
        timeout=CELL_TIMEOUT_S,
        startup_timeout=120,
        allow_errors=False,  # any exception, including a failed assert, raises CellExecutionError
        resources={"metadata": {"path": str(work)}},
    )
    t0 = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - t0

    cells = code_cells(nb)
    assert all(c.execution_count is not None for c in cells), "not every code cell ran"
    errors = [o for c in cells for o in c.outputs if o.output_type == "error"]
    assert errors == []
    figures = sum("image/png" in o.get("data", {}) for c in cells for o in c.outputs)
    assert figures >= 3, f"{path.name}: expected at least 3 figures, got {figures}"
    # The notebooks write no files at all: not in their working directory, not next to them.
    assert sorted(p.name for p in work.iterdir()) == []
    assert sorted(p.name for p in NOTEBOOK_DIR.iterdir()) == before
    print(f"{path.name}: {elapsed:.1f} s, {figures} figures")
