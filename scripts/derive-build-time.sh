#!/usr/bin/env bash
# Cold build of a fresh user crate whose one dependency is gpio-macros: the cost of
# `#[derive(Geso)]` in a user's own CI. Prints the crates compiled and the wall time.
#
#   bash scripts/derive-build-time.sh            # debug build (cargo build)
#   PROFILE=release bash scripts/derive-build-time.sh
#
# Sources are fetched first (not timed); the build uses a fresh target folder.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cargo new -q --lib --vcs none "$work/user-firmware"
cd "$work/user-firmware"
cat >> Cargo.toml <<TOML
gpio-macros = { path = "$root/gpio-macros" }
TOML
cat > src/lib.rs <<'RS'
//! A user's firmware crate: the paper's stage observer from the derive.
use gpio_macros::Geso;

/// m = 5, x, y and phi, 10 kHz.
#[derive(Geso)]
#[geso(order = 5, axes = 3, bandwidth = 300.0, sample_time = 1e-4,
       input_gain = [0.125, 0.125, 10.0])]
pub struct StageObserver {
    x: [[f64; 7]; 3],
}
RS
cargo fetch -q
flag=""
[ "${PROFILE:-dev}" = release ] && flag="--release"
start=$(date +%s.%N)
CARGO_TARGET_DIR="$work/target" cargo build $flag 2> build.log || { cat build.log; exit 1; }
end=$(date +%s.%N)
crates=$(grep -c "^ *Compiling " build.log)
printf 'gpio-macros user crate, cold %s build: %d crates, %.1f s (%s, %s CPUs, load %s)\n' \
  "${PROFILE:-dev}" "$crates" "$(awk "BEGIN{print $end - $start}")" \
  "$(lscpu | sed -n 's/^Model name: *//p' | head -1)" "$(nproc)" \
  "$(cut -d' ' -f1 /proc/loadavg)"
grep "^ *Compiling " build.log | sed 's/^ *Compiling //' | cut -d' ' -f1 | tr '\n' ' '; echo
