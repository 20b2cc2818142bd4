#!/usr/bin/env bash
# The Python package's tests: builds and installs it into a fresh virtual environment with
# the README's command (`pip install ./python`, which runs maturin), adds the test
# dependencies (pytest, scipy, python-control) and runs the pytest suite. The round-trip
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
python -m pip install -q pytest scipy control
cargo build -q -p geso --bin geso
python -m pytest -q python/tests
