#!/usr/bin/env bash
# Regenerates every figure and table under docs/figures that the README, the guide and
# docs/results.md show: the linear-motor axis of the README's tour, the paper
# scenario (realistic set-up and --setup paper), hold vs interval compensation vs the
# continuous-time loop, the five sweeps, the Bode figure and design table of geso
# analyze, and the identification's residual over position. Takes about 20 s after the release build.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --release -p geso
geso=./target/release/geso
$geso simulate --scenario paper --out docs/figures
(cd examples/linear-motor && ../../$geso simulate --plant lm.toml --trajectory move.csv \
  --design design.json --out ../../docs/figures/linear-motor)
$geso simulate --scenario paper --setup paper --out docs/figures/paper-setup
$geso simulate --scenario paper --compensation hold --out docs/figures/hold
$geso simulate --scenario paper --observer continuous --timing continuous --out docs/figures/continuous
$geso sweep eps --values 0.5,0.8,1,1.25,2 --out docs/figures
$geso sweep bandwidth --values 100,200,300,500,1000 --out docs/figures
$geso sweep order --values 1,2,3,5,7 --out docs/figures
$geso sweep sample-time --values 5e-5,1e-4,2e-4,5e-4,1e-3 --out docs/figures
$geso sweep noise --values 0,1e-9,1e-8,1e-7 --out docs/figures
python3 scripts/compensation_table.py
$geso analyze --out docs/figures/analyze
# the identification's pictures: the linear-motor axis along its designed experiment,
# identified without --ripple-period (its 8 mm cogging shows in the residual over position)
work=$(mktemp -d)
$geso identify --design-experiment --mass 2.3 --force-limit 80 --duration 2 -o "$work/exp.csv"
$geso simulate --plant examples/linear-motor/lm.toml --trajectory "$work/exp.csv" --out "$work/run"
$geso identify --data "$work/run/trace.csv" --figures "$work/fig" > /dev/null
cp "$work/fig/residual_position.png" docs/figures/identify/
rm -rf "$work"
python3 scripts/analyze_table.py
$geso tune --top 5
