#!/usr/bin/env bash
# Firmware CI, runnable locally: `bash firmware/ci.sh` (as root on a fresh
# machine, for apt-get). Installs QEMU, builds the release firmware, runs the
# recorded scenario on QEMU's Cortex-M4F and checks
#   - the decisions against firmware/expected/replay.run (the golden QEMU output),
#   - the host's decisions against QEMU's, byte for byte (tests/firmware_bit_exact.rs),
#   - that the generated scenario is fresh (tests/firmware_codegen.rs),
#   - flash/RAM against firmware/expected/size.txt (fails on >5% growth),
#   - that no panic symbol is reachable from the step,
#   - that nothing allocates: no `#[global_allocator]` or `extern crate alloc`
#     in the firmware or monitor-core, no allocator symbol in the ELF,
# and prints the instruction-count table.
#
#   BLESS=1 bash firmware/ci.sh        regenerate the golden files
#   bash firmware/ci.sh --no-host-test skip the cargo tests (when the caller runs
#                                      `cargo test --workspace`, which includes them)
set -euo pipefail
fw="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$fw")"
host_test=1
[[ "${1:-}" == "--no-host-test" ]] && host_test=0
step() { printf '\n== firmware: %s\n' "$*"; }

step "qemu-system-arm"
if ! command -v qemu-system-arm >/dev/null; then
  if [[ "$(id -u)" -ne 0 ]]; then
    echo "qemu-system-arm is missing and installing it needs root" >&2
    exit 1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends qemu-system-arm >/dev/null
fi
qemu-system-arm --version | head -1

step "toolchain (rust-toolchain.toml: 1.95.0, thumbv7em-none-eabihf, llvm-tools)"
(cd "$root" && rustup component add llvm-tools >/dev/null && rustup target add thumbv7em-none-eabihf >/dev/null)

step "build and run the replay on QEMU (mps2-an386, cortex-m4)"
out="$fw/target/ci"
mkdir -p "$out"
elf="$fw/target/thumbv7em-none-eabihf/release/mfnlc-firmware"
WCET_REPORT="$out/report.txt" "$fw/run-qemu.sh" > "$out/stdout.txt"
python3 "$fw/scripts/fwtool.py" decisions "$out/stdout.txt" > "$out/replay.run"
if [[ -n "${BLESS:-}" ]]; then
  cp "$out/replay.run" "$fw/expected/replay.run"
  echo "blessed firmware/expected/replay.run"
elif ! diff -u "$fw/expected/replay.run" "$out/replay.run" > "$out/replay.diff"; then
  head -n 40 "$out/replay.diff"
  echo "QEMU decisions differ from firmware/expected/replay.run (BLESS=1 regenerates it)" >&2
  exit 1
fi
echo "$(grep -vc '^scene\|^end' "$out/replay.run") decisions equal firmware/expected/replay.run"

step "the DSP kernel against the portable one on QEMU, beyond the replay's shapes"
# run-qemu.sh built every binary of the crate.
timeout "${QEMU_TIMEOUT:-120}" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
  -monitor none -serial none -semihosting-config enable=on,target=native \
  -kernel "$fw/target/thumbv7em-none-eabihf/release/kernel-check"

step "size (llvm-size; fails on >5% growth over firmware/expected/size.txt)"
python3 "$fw/scripts/fwtool.py" size "$elf" "$fw/expected/size.txt" ${BLESS:+--bless}

step "no panic reachable from the step"
python3 "$fw/scripts/fwtool.py" callgraph "$elf" > "$out/callgraph.txt" || { cat "$out/callgraph.txt"; exit 1; }
grep -v "^  " "$out/callgraph.txt"

step "no allocator"
# Without a `#[global_allocator]` a no_std binary that uses `alloc` does not
# link; the symbol scan also catches an allocator a dependency would bring.
if grep -rnE '#\[global_allocator\]|extern crate alloc' "$fw/src" "$root/monitor-core/src"; then
  echo "the firmware or monitor-core declares an allocator or uses the alloc crate" >&2
  exit 1
fi
python3 "$fw/scripts/fwtool.py" noalloc "$elf"

step "instructions per step (QEMU TCG plugin) and estimated cycles"
python3 "$fw/scripts/fwtool.py" wcet "$elf" "$out/report.txt" "$out/stdout.txt"

if [[ "$host_test" -eq 1 ]]; then
  step "host decisions equal QEMU's byte for byte; generated data is fresh"
  (cd "$root" && cargo test --test firmware_bit_exact --test firmware_codegen)
fi
step "done"
