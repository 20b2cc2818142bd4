#!/usr/bin/env bash
# The README's main job from a fresh clone: how long the release build of `geso` takes, and
# where the time goes (cargo's --timings report). Prints the build time, the crate count,
# the ten longest compilations and the run time of the job itself.
#
#   bash scripts/main-job-build-time.sh          # clones this checkout's HEAD into a temp dir
#   KEEP=1 bash scripts/main-job-build-time.sh   # keep the clone (its cargo-timing.html)
#
# Sources are fetched first (not timed); the build starts from an empty target folder.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d)"
[ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT
git clone -q "$root" "$work/geso"
cd "$work/geso"
cargo fetch -q
start=$(date +%s.%N)
cargo build --release -p geso --bin geso --timings 2> build.log || { cat build.log; exit 1; }
built=$(date +%s.%N)
./target/release/geso simulate --scenario paper --out "$work/out" > run.log 2>&1 || { cat run.log; exit 1; }
ran=$(date +%s.%N)
printf 'main job from a fresh clone: build %.1f s (%d crates), run %.1f s (%s, %s CPUs, load %s)\n' \
  "$(awk "BEGIN{print $built - $start}")" "$(grep -c '^ *Compiling ' build.log)" \
  "$(awk "BEGIN{print $ran - $built}")" \
  "$(lscpu | sed -n 's/^Model name: *//p' | head -1)" "$(nproc)" "$(cut -d' ' -f1 /proc/loadavg)"
python3 - target/cargo-timings/cargo-timing.html <<'PY'
import json, re, sys
html = open(sys.argv[1]).read()
m = re.search(r"const UNIT_DATA = (\[.*?\]);", html, re.S)
units = json.loads(m.group(1)) if m else []
units.sort(key=lambda u: -u["duration"])
print("longest compilations (s):")
for u in units[:10]:
    print(f"  {u['duration']:6.1f}  {u['name']} {u['version']}{' (' + u['mode'] + ')' if u.get('mode') not in (None, 'todo') else ''}")
PY
[ -z "${KEEP:-}" ] || echo "kept: $work/geso/target/cargo-timings/cargo-timing.html"
