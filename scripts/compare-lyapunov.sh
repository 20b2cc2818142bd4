#!/usr/bin/env bash
# Lyapunov solve, this crate vs scipy/LAPACK, on one core. The machine is shared, so the two
# programs run alternately in ROUNDS rounds (default 3) and each size reports the best of the
# rounds' median times for each side; the ratio is of those two bests.
# Needs python3 with numpy and scipy (pip install numpy scipy).
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${ROUNDS:-3}
cargo build -q --release -p observer-design --example lyapunov_timing
pin() { taskset -c 0 "$@" 2>/dev/null || "$@"; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for r in $(seq "$rounds"); do
  pin ./target/release/examples/lyapunov_timing >> "$tmp/ours"
  pin python3 scripts/scipy_lyapunov.py >> "$tmp/theirs"
done
best() { sort -k1,1n -k2,2g "$1" | awk '!seen[$1]++'; }
echo "n    ours_ms    scipy_ms   ratio   ours_residual  scipy_residual   (best of $rounds rounds)"
paste <(best "$tmp/ours") <(best "$tmp/theirs") | awk '{ printf "%-4s %9.3f %10.3f %7.2f   %s       %s\n", $1, $2, $5, $2 / $5, $3, $6 }'
