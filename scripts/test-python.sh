#!/usr/bin/env bash
# The Python package's tests: builds the manylinux2014 wheel (scripts/build-wheel.sh: the
# same maturin build as `pip install ./python`, linked by zig against glibc 2.17 and checked
# for compliance), installs it into a fresh virtual environment, adds the test
# dependencies (pytest, scipy, python-control, pandas, matplotlib, nbclient) and runs the
# pytest suite, from the root and from python/, and executes python/examples/your_axis.ipynb. The round-trip
# tests call the `geso` binary at $GESO_BIN, or else the one of target/debug, built here
# (.ci/run passes the binary its tests have just built: a dev build of it here compiled 32
# crates again, about 190 s).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-venv
rm -rf "$venv"
python3 -m venv "$venv"
# shellcheck disable=SC1091
. "$venv/bin/activate"
python -m pip install -q --upgrade pip
python -m pip install -q maturin ziglang
start=$(date +%s)
scripts/build-wheel.sh
echo "the wheel built in $(( $(date +%s) - start )) s (cold in a clean clone: the cost of a cold pip install ./python)"
python -m pip install -q target/wheels/geso-*manylinux2014_x86_64*.whl
python -m pip install -q pytest scipy control pandas matplotlib nbclient nbformat ipykernel
if [ -z "${GESO_BIN:-}" ]; then
  cargo build -q -p geso --bin geso
fi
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
