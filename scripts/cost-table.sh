#!/usr/bin/env bash
# The worst-case cost table of the error contract (docs/guide/errors-and-ranges.md) ("Inside the ranges below every command
# finishes within 5 s of CPU and 500 MB"): CPU seconds (user + system) and peak resident
# memory of the costliest requests inside the documented ranges, by /usr/bin/time (GNU
# time: apt-get install time), on whatever machine runs it (print `lscpu` beside it; a
# shared machine varies by about 10 %). Each command runs REPEAT times (default 3) and the
# least CPU time is shown.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p geso --bin geso
geso="$PWD/target/release/geso"
repo=$PWD
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
python3 - <<'PY'
import math
# 60 s on the stage (6e5 samples at the default 1e-4 s), and the largest trajectory file
with open('long60.csv', 'w') as f:
    f.write('t,x,y\n')
    for i in range(6001):
        t = 60 * i / 6000
        f.write(f'{t:.6f},{0.01*math.sin(0.5*t):.9e},{0.01*math.sin(0.3*t):.9e}\n')
with open('rows1e6.csv', 'w') as f:
    f.write('t,x,y\n')
    for i in range(1000000):
        t = 1.5 * i / 999999
        f.write(f'{t:.9f},{0.01*math.sin(2*t):.9e},{0.01*math.sin(1.5*t):.9e}\n')
PY
# a record to identify: the linear-motor example run along its designed experiment of 59 s
# (5.9e5 samples, the longest geso simulate runs at 1e-4 s)
"$geso" identify --design-experiment --plant "$repo/examples/linear-motor/lm.toml" \
  --duration 59 -o exp.csv >/dev/null
"$geso" simulate --plant "$repo/examples/linear-motor/lm.toml" --trajectory exp.csv \
  --out rec >/dev/null
repeat=${REPEAT:-3}
# each at the edge of its documented range (the sample times at the command budget of
# 2.52e6 RK4 steps: six runs of 1.5 s at 3.6e-6 s, seven at 4.2e-6 s, 16 sweep runs at 9.6e-6 s)
cases=(
  "simulate --order 12 --bandwidth 1e6 --sample-time 3.6e-6"
  "simulate --sample-time 3.6e-6"
  "simulate --setup paper --sample-time 4.2e-6"
  "simulate --observer continuous --timing continuous --sample-time 7.2e-6"
  "simulate --trajectory long60.csv"
  "simulate --trajectory rows1e6.csv --sample-time 2.5e-6"
  "sweep eps --values 0.5,0.6,0.7,0.8,0.9,1,1.1,1.2,1.3,1.4,1.5,1.6,1.7,1.8,1.9,2 --order 12 --bandwidth 1e6 --sample-time 9.6e-6"
  "tune --max-order 12 --points 50"
  "analyze -m 12"
  "bound -m 12 -n 16 -w 8e3"
  "design -m 12 -n 1 -w 1e-2 -t 1e-7"
  "identify --data rec/trace.csv"
)
echo "| command | CPU (s) | peak memory (MB) | exit |"
echo "|---|---|---|---|"
for c in "${cases[@]}"; do
  best="" mem="" code=0
  out=()
  case "$c" in simulate* | sweep*) out=(--out out) ;; esac
  for _ in $(seq "$repeat"); do
    rm -rf out
    set +e
    # shellcheck disable=SC2086
    /usr/bin/time -f "%U %S %M" -o t.txt "$geso" $c "${out[@]}" >/dev/null 2>err.txt
    code=$?
    set -e
    read -r u s m < <(tail -1 t.txt)
    cpu=$(python3 -c "print(f'{$u + $s:.2f}')")
    if [ -z "$best" ] || python3 -c "import sys; sys.exit(0 if $cpu < $best else 1)"; then
      best=$cpu mem=$((m / 1024))
    fi
  done
  echo "| \`geso $c\` | $best | $mem | $code |"
done
