#!/usr/bin/env bash
# The Python package's tests: builds and installs it into a fresh virtual environment with
# the README's command (`pip install ./python`, which runs maturin), adds the test
# dependencies (pytest, scipy, python-control, pandas, matplotlib, nbclient) and runs the
# pytest suite, from the root and from python/, and executes python/examples/your_axis.ipynb. The round-trip
# tests call the `geso` binary of target/debug (built here if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
rm -rf "$venv"
python3 -m venv "$venv"
# shellcheck disable=SC1091
. "$venv/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q ./python
python -m pip install -q pytest scipy control pandas matplotlib nbclient nbformat ipykernel
cargo build -q -p geso --bin geso
python -m pytest -q python/tests
# from inside python/ as well (the source folder must not shadow the installed package)
(cd python && python -m pytest -q tests -k "names_itself")
# the notebook, executed (it cannot go stale)
python - <<'PY'
import nbformat
from nbclient import NotebookClient

nb = nbformat.read("python/examples/your_axis.ipynb", as_version=4)
NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": "python/examples"}}).execute()
print("python/examples/your_axis.ipynb: executed,", sum(c.cell_type == "code" for c in nb.cells), "code cells")
PY
