#!/usr/bin/env bash
# The exact worst case (impulse-response L1 norms) against the second method of
# tests/src/impulse_reference.rs on 200 random lightly damped, wide-spread pole sets: every
# value within its stated accuracy of the reference, never below it by more.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release -p tests --test impulse_l1_reference -- --ignored --nocapture
