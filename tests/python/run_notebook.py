"""Executes a notebook with nbclient (run by tests/python.rs): every cell
must run, and the study's cells must draw their figures.

argv: the notebook, the folder to run it in.
"""

import sys

import nbclient
import nbformat

path, cwd = sys.argv[1:3]
nb = nbformat.read(path, as_version=4)
nbclient.NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": cwd}}).execute()
images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if "image/png" in o.get("data", {}))
tables = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if "text/html" in o.get("data", {}))
assert images >= 2, f"{images} figures drawn"
assert tables >= 1, f"{tables} tables shown"
print(f"ok: {len(nb.cells)} cells, {images} figures, {tables} tables")
