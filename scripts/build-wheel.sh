#!/usr/bin/env bash
# Builds the Python package as a manylinux2014 (glibc >= 2.17) abi3 wheel that an index
# takes, into target/wheels: maturin links with zig against the old glibc and checks every
# versioned symbol. Needs maturin and ziglang (pip install maturin ziglang; both from PyPI).
# The one command:
#   cd python && maturin build --release --zig --compatibility manylinux2014 --out ../target/wheels
set -euo pipefail
cd "$(dirname "$0")/../python"
rm -f ../target/wheels/geso-*.whl
maturin build --release --zig --compatibility manylinux2014 --out ../target/wheels
ls ../target/wheels/geso-*manylinux2014_x86_64*.whl
