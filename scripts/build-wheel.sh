#!/usr/bin/env bash
# Builds the Python package as a manylinux2014 (glibc >= 2.17) abi3 wheel that an index
# takes, into target/wheels: maturin links with zig against the old glibc and checks every
# versioned symbol. Needs maturin and ziglang (pip install maturin ziglang; both from PyPI).
# The one command:
#   cd python && maturin build --release --zig --compatibility manylinux2014 --out ../target/wheels
# WHEEL_PROFILE=test builds it with the test profile instead (opt-level 2, no release
# settings): .ci/run does, the same wheel in 124 s instead of 206 s on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../python"
rm -f ../target/wheels/geso-*.whl
maturin build --profile "${WHEEL_PROFILE:-release}" --zig --compatibility manylinux2014 --out ../target/wheels
ls ../target/wheels/geso-*manylinux2014_x86_64*.whl
