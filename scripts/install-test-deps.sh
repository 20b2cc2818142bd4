#!/usr/bin/env bash
# Installs what the tests need beyond the Rust toolchain, where it is missing (idempotent):
# * gcc, g++: the generated-C tests compile and run the C on the host, also from C++;
# * libopenblas-dev, libgfortran-12-dev: the `lmi` feature (clarabel's SDP cones);
# * qemu-system-arm, gcc-arm-none-eabi, libnewlib-arm-none-eabi: the processor-in-the-loop
#   test (tests/pil) runs the firmware on QEMU's MPS2 boards and cross-compiles the C;
# * the Rust target thumbv7em-none-eabihf (Cortex-M4F, Cortex-M7);
# * python3 with venv: the Python package's tests (scripts/test-python.sh).
# System packages come from Debian's apt (as root, or through sudo).
set -euo pipefail
need=()
command -v gcc >/dev/null 2>&1 || need+=(gcc libc6-dev)
command -v g++ >/dev/null 2>&1 || need+=(g++)
dpkg -s libopenblas-dev >/dev/null 2>&1 || need+=(libopenblas-dev)
dpkg -s libgfortran-12-dev >/dev/null 2>&1 || need+=(libgfortran-12-dev)
command -v qemu-system-arm >/dev/null 2>&1 || need+=(qemu-system-arm)
command -v arm-none-eabi-gcc >/dev/null 2>&1 || need+=(gcc-arm-none-eabi binutils-arm-none-eabi)
dpkg -s libnewlib-arm-none-eabi >/dev/null 2>&1 || need+=(libnewlib-arm-none-eabi)
command -v python3 >/dev/null 2>&1 || need+=(python3)
{ command -v python3 >/dev/null 2>&1 && python3 -c 'import ensurepip, venv' >/dev/null 2>&1; } || need+=(python3-venv python3-pip)
if [ ${#need[@]} -gt 0 ]; then
  sudo=()
  [ "$(id -u)" -eq 0 ] || sudo=(sudo)
  echo "installing ${need[*]}"
  "${sudo[@]}" apt-get update
  "${sudo[@]}" apt-get install -y --no-install-recommends "${need[@]}"
fi
if ! rustup target list --installed | grep -qx thumbv7em-none-eabihf; then
  rustup target add thumbv7em-none-eabihf
fi
