#!/usr/bin/env bash
# Fault injection in the closed loop: every fault alone, sweeping and point,
# levels 1-3, 100 seeded episodes each (seed 0), with the monitor's runtime
# checks on (the default) and, for comparison, off (`--no-checks`).
#
#   bash results/faults.sh                 every cell, checks on and off
#   CHECKS=on bash results/faults.sh       checks on only
#   ROBOTS=point LEVELS=1 bash results/faults.sh
#   BIN=path/to/sim-harness bash ...       use that binary, build nothing
#
# Writes results/faults.csv (one row per cell: the summary row of
# `sim-harness eval`) and results/faults-tolerance.csv (the point robot's
# Lyapunov tolerance against sensor noise and a stuck sensor), and prints
# each row as it finishes. results/faults.md holds the tables made from them.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
bin="${BIN:-}"
if [[ -z $bin ]]; then
  cargo build --release -q -p sim-harness
  bin="$CARGO_TARGET_DIR/release/sim-harness"
fi
out="${OUT:-results/faults.csv}"
tolerance_out="${TOLERANCE_OUT:-results/faults-tolerance.csv}"
robots="${ROBOTS:-sweeping point}"
levels="${LEVELS:-1 2 3}"
case "${CHECKS:-both}" in
  on) modes="on" ;;
  off) modes="off" ;;
  *) modes="on off" ;;
esac

# The faults, one per line: name, then the eval flags. Magnitudes per robot:
# noise and offsets scale with the collision slack (a collision needs the
# centre inside a hazard circle, while the monitor keeps it robot radius +
# hazard radius from every hazard centre: 0.1 m of slack for the sweeping
# robot, 0.3 m for the point).
faults() {
  local robot=$1
  echo "clean|"
  if [[ $robot == sweeping ]]; then
    echo "position noise σ 0.02 m|--position-noise 0.02"
  else
    echo "position noise σ 0.05 m|--position-noise 0.05"
    echo "sensor noise σ 0.02|--sensor-noise 0.02"
  fi
  echo "dropout 0.3 stale|--dropout 0.3 --dropout-mode stale"
  echo "dropout 0.3 NaN|--dropout 0.3 --dropout-mode nan"
  [[ $robot == point ]] && echo "stuck intrinsic from 100|--stuck-at 100 --stuck-sensor intrinsic"
  echo "stuck position from 100|--stuck-at 100 --stuck-sensor position"
  echo "delay 1|--delay 1"
  echo "delay 2|--delay 2"
  echo "saturation 0.5|--saturation 0.5"
  if [[ $robot == sweeping ]]; then
    echo "offset 0.1 m in x and y|--position-offset 0.1,0.1"
  else
    echo "offset 0.3 m in x and y|--position-offset 0.3,0.3"
  fi
}

# One cell: robot, level, fault name, flags; prints the CSV fields after the name.
cell() {
  local robot=$1 level=$2 flags=$3 row
  # shellcheck disable=SC2086
  # The shortest paths, as when these cells were measured (results/faults.md).
  row="$("$bin" eval --robot "$robot" --level "$level" --episodes 100 --seed 0 --planner-room 0 $flags 2>/dev/null | tail -n 1)"
  # | robot | level | episodes | seed | sv | reach | steps | timeouts | plan | map | hold | faults | wall | holds | V | circle | frozen | alarmed | alarmed coll |
  IFS='|' read -r _ _ _ _ _ sv reach steps timeouts plan _ hold nfaults wall holds va ca fa ae ac _ <<< "$row"
  local f fields=""
  for f in "$sv" "$reach" "$steps" "$timeouts" "$plan" "$hold" "$holds" "$nfaults" "$va" "$ca" "$fa" "$ae" "$ac" "$wall"; do
    fields+="$(echo "$f" | xargs),"
  done
  echo "${fields}$(cut -d' ' -f1 /proc/loadavg)"
}

echo "robot,level,fault,checks,safety_violation,reach_rate,steps_to_reach,timeouts,plan_failures,hold_fraction,holds,faults,lyapunov_alarms,circle_alarms,frozen_alarms,alarmed_episodes,alarmed_collisions,wall_s,load" > "$out"
for robot in $robots; do
  for level in $levels; do
    while IFS='|' read -r name flags; do
      for mode in $modes; do
        extra=""
        [[ $mode == off ]] && extra="--no-checks"
        line="$robot,$level,$name,$mode,$(cell "$robot" "$level" "$flags $extra")"
        echo "$line" >> "$out"
        echo "$line"
      done
    done < <(faults "$robot")
  done
done

# The Lyapunov tolerance (multiples of b) against position noise and a
# stuck intrinsic sensor, point robot.
if [[ " $robots " == *" point "* && -z ${NO_TOLERANCE:-} ]]; then
  echo "robot,level,fault,v_rise_bounds,safety_violation,reach_rate,steps_to_reach,timeouts,plan_failures,hold_fraction,holds,faults,lyapunov_alarms,circle_alarms,frozen_alarms,alarmed_episodes,alarmed_collisions,wall_s,load" > "$tolerance_out"
  for level in $levels; do
    for fault in "position noise σ 0.05 m|--position-noise 0.05" "stuck intrinsic from 100|--stuck-at 100 --stuck-sensor intrinsic"; do
      IFS='|' read -r name flags <<< "$fault"
      for k in 4 8; do
        line="point,$level,$name,$k,$(cell point "$level" "$flags --v-rise-bounds $k")"
        echo "$line" >> "$tolerance_out"
        echo "$line"
      done
    done
  done
fi
