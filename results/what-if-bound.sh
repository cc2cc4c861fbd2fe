#!/usr/bin/env bash
# What a finer V would buy: the shipped point and car networks certified with a
# smaller V error bound b than the int8 V earns (`certify --what-if-bound`, whose
# bundles are uncertified and only for this), then run in the closed loop on levels
# 1-3, 100 seeded episodes each (seed 0), clean. Each b runs twice: with the default
# Lyapunov tolerance 2b, and with the tolerance held at the shipped model's 2b, so
# that only the circles shrink.
#
#   bash results/what-if-bound.sh | tee results/what-if-bound-<robot>.txt
#   ROBOTS=car LEVELS=1 bash results/what-if-bound.sh   one robot, one level
#
# Writes results/what-if-bound-<robot>.csv; results/point-shipped.md reads them.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
cargo build --release -q -p sim-harness -p host-trainer
bin="$CARGO_TARGET_DIR/release"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
# One row per level: the summary row's safety, reach, timeouts, faults, circle and V-rise
# alarms, alarmed episodes.
run() { # robot b violations misses v_rise_bounds model
  local tolerance
  tolerance=$(awk -v k="$5" -v b="$2" 'BEGIN { printf "%.4f", k * b }')
  for level in ${LEVELS:-1 2 3}; do
    row=$("$bin/sim-harness" eval --robot "$1" --level "$level" --episodes 100 --seed 0 \
      --model "$6" --v-rise-bounds "$5" | tail -1)
    echo "b $2 (check violations $3, bound misses $4), tolerance $tolerance: $row"
    awk -F'|' -v p="$1,$2,$3,$4,$5,$tolerance,$level" '{
      gsub(/ /, ""); print p "," $6 "," $7 "," $9 "," $13 "," $17 "," $16 "," $19 }' <<< "$row" >> "$csv"
  done
}
for robot in ${ROBOTS:-point car}; do
  csv="$tmp/what-if-bound-$robot.csv"
  echo "robot,b,check_violations,bound_misses,v_rise_bounds,tolerance,level,safety_violation,reach_rate,timeouts,faults,circle_alarms,v_rise_alarms,alarmed_episodes" > "$csv"
  shipped=$(grep -o 'Stored V error bound b = [0-9.]*' "results/certify-$robot.md" | awk '{print $NF}')
  run "$robot" "$shipped" 0 0 2 "models/$robot.mfnl"
  for b in 0.05 0.025 0.0125 0.005; do
    # The box each shipped bundle was certified on (results/certify-<robot>.md).
    margin=(); [[ $robot == point ]] && margin=(--box-margin 0)
    line=$("$bin/certify" --robot "$robot" --model "models/trained/$robot" ${margin[@]+"${margin[@]}"} \
      --what-if-bound "$b" --out "$tmp/m.mfnl" --report "$tmp/r")
    violations=$(grep -o 'check violations [0-9]*' <<< "$line" | awk '{print $NF}')
    misses=$(grep -o 'bound misses [0-9]*' <<< "$line" | awk '{print $NF}')
    held=$(awk -v s="$shipped" -v b="$b" 'BEGIN { printf "%.4f", 2 * s / b }')
    run "$robot" "$b" "$violations" "$misses" 2 "$tmp/m.mfnl"
    run "$robot" "$b" "$violations" "$misses" "$held" "$tmp/m.mfnl"
  done
  mv "$csv" "results/what-if-bound-$robot.csv"
done
