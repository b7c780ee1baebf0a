"""The notebooks of examples/: committed without outputs, and each runs top
to bottom at its reduced size (SNSGRASP_NOTEBOOK_SMALL=1), so a failing cell
fails the suite. Running them needs nbclient and ipykernel (CI installs them);
without nbclient they are skipped unless SNSGRASP_REQUIRE_CLI is set (CI)."""

import json
import os
import shutil
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def test_the_three_notebooks_are_there():
    assert [p.name for p in NOTEBOOKS] == [
        "fig5_table1.ipynb",
        "gymnasium_policies.ipynb",
        "layer2_training.ipynb",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    assert nb["cells"], path
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "code":
            continue
        assert cell.get("outputs") == [], f"{path.name} cell {i} has outputs: clear them"
        assert cell.get("execution_count") is None, f"{path.name} cell {i} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_runs_top_to_bottom_at_reduced_size(path, monkeypatch):
    try:
        import nbformat
        from nbclient import NotebookClient
    except ImportError:
        if os.environ.get("SNSGRASP_REQUIRE_CLI"):
            pytest.fail("nbclient is not installed (pip install nbclient ipykernel matplotlib)")
        pytest.skip("nbclient is not installed")
    if "snsgrasp layer2" in path.read_text():
        exe = os.environ.get("SNSGRASP_BIN") or str(EXAMPLES.parent / "target" / "release" / "snsgrasp")
        if not Path(exe).exists() and not shutil.which("snsgrasp"):
            if os.environ.get("SNSGRASP_REQUIRE_CLI"):
                pytest.fail(f"{path.name} runs the snsgrasp binary, which is not at {exe}")
            pytest.skip(f"{path.name} runs the snsgrasp binary (cargo build --release -p snsgrasp)")
    # The kernel inherits the environment: the reduced size, a non-GUI backend.
    monkeypatch.setenv("SNSGRASP_NOTEBOOK_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    # A last cell the test adds: the backend in effect and the figures drawn
    # (Agg's plt.show() leaves them open).
    probe = "import matplotlib, matplotlib.pyplot as plt; print(matplotlib.get_backend(), len(plt.get_fignums()))"
    nb.cells.append(nbformat.v4.new_code_cell(probe))
    client = NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(EXAMPLES)}})
    client.execute()  # raises CellExecutionError naming the cell that failed
    ran = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in ran)
    backend, figures = nb.cells[-1].outputs[0]["text"].split()
    assert backend.lower() == "agg"
    drawn = sum("plt.subplots(" in c.source for c in ran)
    assert drawn >= 1 and int(figures) == drawn, f"{path.name}: {figures} figures open, {drawn} drawn"
