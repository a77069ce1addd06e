"""The example notebook runs from top to bottom without a deprecation warning and shows every
figure it draws (needs the notebook extra)."""

from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "explore.ipynb"


def test_explore_notebook_executes():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("matplotlib")
    pytest.importorskip("ipykernel")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    # what the notebook's own code, or the package, warns of as deprecated is an error
    strict = nbformat.v4.new_code_cell(
        "import warnings\n"
        "for module in ('__main__', 'vislandmark'):\n"
        "    warnings.filterwarnings('error', category=DeprecationWarning, module=module)\n"
        "    warnings.filterwarnings('error', category=FutureWarning, module=module)"
    )
    notebook.cells.insert(0, strict)
    nbclient.NotebookClient(
        notebook,
        timeout=120,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    ).execute()
    outputs = "".join(
        o.get("text", "")
        for c in notebook.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
    )
    assert "pose  x" in outputs and "wang-two-bar" in outputs
    assert "Warning" not in outputs, outputs
    drawing = ("plt.", "viz.plot_", "imshow")
    for n, cell in enumerate(notebook.cells):
        if cell.cell_type == "code" and any(d in cell.source for d in drawing):
            kinds = {k for o in cell.get("outputs", []) for k in o.get("data", {})}
            assert "image/png" in kinds, f"cell {n} draws a figure but shows no image"
