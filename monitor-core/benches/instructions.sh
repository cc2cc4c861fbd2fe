#!/usr/bin/env bash
# Exact x86-64 instruction counts of one monitor step, per bench of
# `benches/step.rs`, from callgrind. Unlike the criterion times, they are the
# same on every run of one build, so they tell a change of work from the
# noise of a shared machine.
#
#   bash monitor-core/benches/instructions.sh [extra cargo bench args]
#
# Counts the instructions inclusive of `Monitor::step` over the calls made
# from the timing loop; the setup (cloning the monitor) is outside it.
set -euo pipefail
cd "$(dirname "$0")/../.."
command -v valgrind >/dev/null || { echo "needs valgrind (apt-get install -y valgrind)" >&2; exit 2; }
export RUSTFLAGS="${RUSTFLAGS:--C target-cpu=native}"
bin=$(cargo bench -p monitor-core --bench step --features simd --no-run "$@" 2>&1 |
  grep -o '(\S*/deps/step-[0-9a-f]*)' | tr -d '()' | tail -1)
[ -x "$bin" ] || { echo "bench binary not found" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-34s %12s %8s\n' bench instructions calls
for bench in point_worst_case_k49_h128 point_first_step_k49_h128; do
  valgrind --tool=callgrind --callgrind-out-file="$out/$bench" \
    "$bin" --bench --profile-time 1 "step/$bench" >/dev/null 2>"$out/$bench.err"
  # The caller line "N < …iter_batched_ref (Cx)" of the block of Monitor::step.
  callgrind_annotate --inclusive=yes --tree=caller "$out/$bench" | awk -v b="$bench" '
    /< .*iter_batched_ref \(/ { caller = $0 }
    !found && /\* .*Monitor<_,_,_>::step( |$)/ && caller != "" {
      match(caller, /\(([0-9,]+)x\)/); calls = substr(caller, RSTART + 1, RLENGTH - 3)
      ir = caller; sub(/^ */, "", ir); sub(/ .*/, "", ir)
      gsub(/,/, "", calls); gsub(/,/, "", ir)
      printf "%-34s %12d %8d\n", b, ir / calls, calls; found = 1
    }
    /^ *$/ { caller = "" }'
done
