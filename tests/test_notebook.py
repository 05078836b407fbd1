"""notebooks/tour.ipynb runs from top to bottom in a kernel of the suite's own interpreter."""

import json
import sys

import nbformat
from nbclient import NotebookClient

from conftest import ROOT

TOUR = ROOT / "notebooks" / "tour.ipynb"


def test_the_tour_is_stored_without_outputs():
    notebook = nbformat.read(TOUR, as_version=4)
    nbformat.validate(notebook)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert code and all(cell.outputs == [] and cell.execution_count is None for cell in code)


def test_the_tour_runs_and_shows_images_and_the_simulation(tmp_path, monkeypatch):
    # A kernel spec of our own, found first on JUPYTER_PATH, runs this very interpreter (whatever "python3" is).
    spec = tmp_path / "jupyter" / "kernels" / "whitted-suite"
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    (spec / "kernel.json").write_text(json.dumps({"argv": argv, "display_name": "whitted suite", "language": "python"}))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # no debugger notice in the outputs

    notebook = nbformat.read(TOUR, as_version=4)
    notebook.cells.append(nbformat.v4.new_code_cell("import sys\nprint(sys.executable)"))
    client = NotebookClient(
        notebook, kernel_name="whitted-suite", timeout=120, resources={"metadata": {"path": str(ROOT / "notebooks")}}
    )
    client.execute()  # raises CellExecutionError, with the cell and traceback, if a cell fails

    outputs = [output for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs]
    shown = [output["data"] for output in outputs if output.output_type == "execute_result"]
    assert sum("image/png" in data for data in shown) == 3  # the render, the depth-1 render, the built scene
    assert sum("image/svg+xml" in data for data in shown) == 1  # the trace
    errors = [o for o in outputs if o.output_type == "error" or (o.output_type == "stream" and o.name == "stderr")]
    assert errors == []
    assert notebook.cells[-1].outputs[0]["text"].strip() == sys.executable
