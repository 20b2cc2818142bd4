#!/usr/bin/env bash
# `geso place` against scipy's Tits-Yang on 50 random observable MIMO pairs (see
# scripts/place_vs_scipy.py): builds geso, makes a virtual environment with numpy and scipy
# in target/place-venv, prints the table and the summary; exit 1 on a refusal where YT
# places to 1e-8 or a condition above 1.1x YT's.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p geso --bin geso
venv=target/place-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy scipy
fi
"$venv/bin/python" scripts/place_vs_scipy.py target/release/geso "$@"
