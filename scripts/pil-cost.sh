#!/usr/bin/env bash
# The embedded cost table of docs/guide/controller.md: instructions, FPU
# operations and estimated cycles of one observer step on the Cortex-M4F and Cortex-M7, the
# generated code beside nalgebra's SMatrix, counted in the firmware under QEMU (see
# tests/pil/src/host/cost.rs). Needs scripts/install-test-deps.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --release -q -p pil --example pil_cost
