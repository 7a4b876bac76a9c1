"""docs/tutorial.ipynb runs from top to bottom without a cell error (nbclient, the
``python3`` kernel of the ipykernel installed beside the test environment), in a
temporary folder, and produces its figures and files."""

import sys
import time
from pathlib import Path

import pytest

import nbclient  # the [test] extra: nbclient, nbformat, ipykernel (whose "python3" kernel runs it)
import nbformat

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "tutorial.ipynb"


@pytest.mark.slow  # in the default suite; ~25 s once earlier tests have filled the Numba cache (docs/ecosystem.md)
def test_the_tutorial_notebook_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")  # figures as outputs
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=300, resources={"metadata": {"path": str(tmp_path)}})
    started = time.perf_counter()
    client.execute()  # raises CellExecutionError on the first failing cell
    elapsed = time.perf_counter() - started
    print(f"docs/tutorial.ipynb executed in {elapsed:.1f} s", file=sys.stderr)
    images = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])
              if "image/png" in o.get("data", {})]
    assert len(images) >= 3  # ⟨Δr²_NA⟩(R), the two flow fields, the pooled curves
    assert {p.name for p in tmp_path.iterdir()} >= {"run-seed1.nc", "run-seed2.nc", "run-seed3.nc",
                                                     "pooled-results.nc"}
    errors = [o for cell in nb.cells for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
