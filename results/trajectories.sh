#!/usr/bin/env bash
# Fig. 1-style pictures, one episode per level for every robot: the first seed that reached
# the goal in the Table I run (results/tables.sh), traced and drawn by sim-harness.
#
#   bash results/trajectories.sh      writes results/fig1-<robot>-l<L>.png
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p sim-harness
bin="${CARGO_TARGET_DIR:-target}/release"
trace="$(mktemp)"
trap 'rm -f "$trace"' EXIT
for robot in sweeping point car; do
  for level in 1 2 3; do
    if [[ $robot == sweeping ]]; then csv=results/sweeping-analytic-l$level.csv; else csv=results/$robot-shipped-l$level.csv; fi
    seed="$(awk -F, '$3 == "reached" { print $2; exit }' "$csv")"
    [[ -n $seed ]] || { echo "$robot level $level: no episode reached in $csv"; continue; }
    "$bin/sim-harness" eval --robot "$robot" --level "$level" --episodes 1 --seed "$seed" --trace "$trace" | tail -1
    "$bin/sim-harness" plot --trace "$trace" --out "results/fig1-$robot-l$level.png"
  done
done
