#!/usr/bin/env bash
# The microflow comparison row: builds bench/microflow (the point model's V by
# microflow 0.1.3), runs it on QEMU's mps2-an386 under the firmware's
# instruction-count plugin, and prints instructions, estimated Cortex-M4
# cycles, cycles per MAC, flash and the agreement with the float V.
# One-off measurement, not run by CI. Outputs go to bench/microflow/target/wcet/.
# The model (v_int8.tflite, cases.rs) is committed; convert.py regenerates it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
fw="$here/../../firmware"
export CARGO_TARGET_DIR="$here/target"
unset RUSTFLAGS CARGO_ENCODED_RUSTFLAGS CARGO_BUILD_TARGET CARGO_BUILD_RUSTFLAGS
out="$CARGO_TARGET_DIR/wcet"
elf="$CARGO_TARGET_DIR/thumbv7em-none-eabihf/release/microflow-v"
so="$CARGO_TARGET_DIR/libwcet.so"
mkdir -p "$out"

echo "machine: $(uname -m), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "qemu:    $(qemu-system-arm --version | head -1)"
echo "rustc:   $(rustc -V)"
echo
# microflow's model macro reads the .tflite relative to the crate root.
(cd "$here" && cargo build --release --quiet)
gcc -O2 -Wall -Wextra -shared -fPIC -o "$so" "$fw/plugin/wcet.c"
timeout "${QEMU_TIMEOUT:-60}" qemu-system-arm \
  -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native \
  -plugin "$so,$(python3 "$fw/scripts/fwtool.py" markers "$elf"),out=$out/report.txt" \
  -kernel "$elf" > "$out/stdout.txt"
python3 "$here/row.py" "$elf" "$out/report.txt" "$out/stdout.txt"
