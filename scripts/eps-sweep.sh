#!/usr/bin/env bash
# The second-method check of `geso analyze`'s stable eps range in full: 400 random loops
# drawn log-uniformly over every documented range and 400 engineering loops, each sampled
# and continuous, the crossing conditions against a dense scan of the poles (nalgebra's
# solver). Prints one table per population; fails on any disagreement.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release -p geso-lib --test eps_methods -- --ignored --nocapture --test-threads 1 2>/dev/null \
  | grep -E '^\|'
