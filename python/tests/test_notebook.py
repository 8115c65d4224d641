"""The design-study notebook of docs/python.md, executed by nbclient."""

import nbclient
import nbformat


def test_the_design_study_notebook_runs_and_draws(root):
    path = root / "docs/notebooks/station_study.ipynb"
    nb = nbformat.read(str(path), as_version=4)
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 2
    assert sum("text/html" in o.get("data", {}) for o in outputs) >= 1
