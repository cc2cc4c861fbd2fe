#!/usr/bin/env bash
# Every closed-loop run behind Tables I and II, clean and with sensor noise, then the tables
# (results/tables.py). 100 seeded episodes per cell, seeds 0-99, the same maps for every method.
#
#   bash results/tables.sh [ROBOT ...] | tee results/tables-run.txt     default: sweeping point car
#   RUNS=noise bash results/tables.sh point car                          only the noisy cells
#
# Every run prints its summary row with its wall time; the machine comes first.
#
# H-Lyapunov is the shipped int8 model through monitor-core (sim-harness eval); E2E and H-E2E
# are the committed E2E controllers (models/e2e/<robot>, results/e2e.md) through
# `host-trainer baseline`. Noise, as in results/faults.md: the position reading σ 0.02 m for
# the sweeping robot, σ 0.05 m and every other sensor σ 0.02 for point and car. Every robot
# reads its position through the board's estimate (`--position-filter 0.05`, the reading fused
# with the odometry: point and car their velocimeter and magnetometer, the sweeping robot the
# displacement its applied action commands; sim_harness::estimator), every method alike. Under
# noise the monitor's runtime checks are set for a noisy sensor, as results/faults.md advises:
# the Lyapunov tolerance 4b.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p sim-harness -p host-trainer
bin="${CARGO_TARGET_DIR:-target}/release"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
robots=("$@")
[[ ${#robots[@]} -gt 0 ]] || robots=(sweeping point car)

noise_flags() {
  if [[ $1 == sweeping ]]; then
    echo "--position-noise 0.02 --position-filter 0.05"
  else
    echo "--position-noise 0.05 --sensor-noise 0.02 --position-filter 0.05"
  fi
}
lyapunov_csv() {
  if [[ $1 == sweeping ]]; then echo "results/sweeping-analytic-l$2$3.csv"; else echo "results/$1-shipped-l$2$3.csv"; fi
}

for run in ${RUNS:-}; do
  [[ $run == clean || $run == noise ]] || { echo "RUNS: '$run' is neither clean nor noise" >&2; exit 2; }
done

for robot in "${robots[@]}"; do
  for level in 1 2 3; do
    for run in ${RUNS:-clean noise}; do
      flags="" checks="" suffix=""
      if [[ $run == noise ]]; then flags="$(noise_flags "$robot")" checks="--v-rise-bounds 4" suffix="-noise"; fi
      echo "== $robot level $level $run"
      # shellcheck disable=SC2086
      "$bin/sim-harness" eval --robot "$robot" --level "$level" --episodes 100 --seed 0 $flags $checks \
        --csv "$(lyapunov_csv "$robot" "$level" "$suffix")" | tail -1
      [[ -d models/e2e/$robot ]] || continue
      for method in e2e h-e2e; do
        # shellcheck disable=SC2086
        "$bin/host-trainer" baseline --model "models/e2e/$robot" --method "$method" --level "$level" \
          --episodes 100 --seed 0 $flags --csv "results/e2e/$robot-$method-l$level$suffix.csv" | tail -1
      done
    done
  done
done
python3 results/tables.py
