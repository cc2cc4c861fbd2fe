#!/usr/bin/env bash
# Full co-learning updates per second: host-trainer against PyTorch, same machine, same run.
# Usage: bash bench/run.sh [iters]   (appends to results/training-bench.csv)
set -euo pipefail
cd "$(dirname "$0")/.."
iters="${1:-300}"
target="${CARGO_TARGET_DIR:-target}"
cargo build --release -p host-trainer --bin host-trainer
out=results/training-bench.csv
[ -f "$out" ] || echo "date,host,robot,batch,rust_updates_per_s,torch_updates_per_s,speedup,torch_version,load" > "$out"
for robot in sweeping point car; do
  rust=$("$target/release/host-trainer" bench --robot "$robot" --iters "$iters")
  torch=$(python3 bench/colearn_update.py --robot "$robot" --iters "$iters" --threads 1 2>/dev/null)
  r=$(sed -n 's/.*updates_per_s=\([0-9.]*\).*/\1/p' <<<"$rust")
  t=$(sed -n 's/.*updates_per_s=\([0-9.]*\).*/\1/p' <<<"$torch")
  batch=$(sed -n 's/.*batch=\([0-9]*\).*/\1/p' <<<"$rust")
  ver=$(sed -n 's/.*torch=\([^ ]*\).*/\1/p' <<<"$torch")
  speedup=$(python3 -c "print(f'{$r/$t:.2f}')")
  load=$(cut -d' ' -f1 /proc/loadavg)
  echo "$(date -u +%FT%TZ),$(uname -m) $(nproc) cores,$robot,$batch,$r,$t,$speedup,$ver,$load" | tee -a "$out"
done
