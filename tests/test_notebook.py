"""The example notebook runs from top to bottom without a deprecation warning and shows every
figure it draws (needs the notebook extra)."""

import json
import re
import shutil
import subprocess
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


def test_the_notebooks_run_leaves_nothing_for_git_to_track():
    """The README runs the notebook into examples/explore.out.ipynb: git ignores it."""
    root = NOTEBOOK.parents[1]
    if shutil.which("git") is None or not (root / ".git").exists():
        pytest.skip("not a git checkout")
    done = subprocess.run(
        ["git", "check-ignore", "-q", "examples/explore.out.ipynb"], cwd=root, check=False
    )
    assert done.returncode == 0, "examples/explore.out.ipynb is not ignored"


def test_the_notebook_prints_the_pose_std_in_centimetres_and_degrees(capsys):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    cells = json.loads(NOTEBOOK.read_text(encoding="utf-8"))["cells"]
    code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    exec(compile(code, str(NOTEBOOK), "exec"), {"__name__": "__main__"})
    import matplotlib.pyplot as plt

    plt.close("all")
    out = capsys.readouterr().out
    std = re.search(r"^std +x (\d+\.\d) cm +y (\d+\.\d) cm +heading (\d+\.\d\d) deg$", out, re.M)
    assert std, out
    pose = re.search(r"^pose +x (-?\d+\.\d+) m", out, re.M)
    assert pose and float(std.group(1)) < 10  # centimetres: the std of a 5-mark fix
