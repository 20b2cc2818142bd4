#!/usr/bin/env bash
# Instructions per observer step (paper design, m = 5, 3 axes) with valgrind's callgrind,
# which counts exactly and repeats on a busy machine. Each implementation runs 1000 and
# 11000 steps; the difference / 10000 is one step without start-up and design.
# Then the generated step with and without `fma = true`, built with the target's FMA enabled
# (-C target-feature=+fma, in target/fma) where `mul_add` is one instruction.
# Needs valgrind (apt-get install valgrind).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p tests --example observer_step_count
RUSTFLAGS="-C target-feature=+fma" cargo build -q --release -p tests --example observer_step_count --target-dir target/fma
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" "$2" "$3" 2>&1 \
        | sed -n 's/.*Collected : *\([0-9]*\).*/\1/p'
}
table() {
    local exe=$1
    shift
    local gen=""
    for impl in "$@"; do
        a=$(count "$exe" "$impl" 1000)
        b=$(count "$exe" "$impl" 11000)
        per=$(( (b - a) / 10000 ))
        [ -z "$gen" ] && gen=$per
        awk -v n="$impl" -v p="$per" -v g="$gen" 'BEGIN { printf "%-16s %10d          %6.2fx\n", n, p, p / g }'
    done
}
fma=$(cargo run -q -p geso --bin geso -- codegen -m 5 -n 3 -t 1e-4 | sed -n 's/.*step (correct + predict): \([0-9]*\) multiplications.*/\1/p')
echo "default x86-64 build (SSE2)"
echo "implementation   instructions/step   vs generated"
table ./target/release/examples/observer_step_count generated smatrix dmatrix dmatrix-alloc faer generated-fma
echo "floor: $fma multiply-adds per step (one FMA instruction each where the target has FMA)"
echo
echo "built with -C target-feature=+fma"
echo "implementation   instructions/step   vs generated"
table ./target/fma/release/examples/observer_step_count generated generated-fma smatrix
