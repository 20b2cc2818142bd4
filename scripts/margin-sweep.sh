#!/usr/bin/env bash
# The margins of `geso analyze` against a dense grid with a second evaluation of the loop
# gain, on 300 random loops (150 draws, sampled and continuous) over every documented range.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release -p geso-lib --test margin_methods -- --ignored --nocapture
