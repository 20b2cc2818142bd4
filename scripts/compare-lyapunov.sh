#!/usr/bin/env bash
# Lyapunov solve, this crate vs scipy/LAPACK, measured back to back in one run on one core.
# Needs python3 with numpy and scipy (pip install numpy scipy).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p observer-design --example lyapunov_timing
ours=$(taskset -c 0 ./target/release/examples/lyapunov_timing 2>/dev/null || ./target/release/examples/lyapunov_timing)
theirs=$(taskset -c 0 python3 scripts/scipy_lyapunov.py 2>/dev/null || python3 scripts/scipy_lyapunov.py)
echo "n    ours_ms    scipy_ms   ratio   ours_residual  scipy_residual"
paste <(echo "$ours") <(echo "$theirs") | awk '{ printf "%-4s %9.3f %10.3f %7.2f   %s       %s\n", $1, $2, $5, $2 / $5, $3, $6 }'
