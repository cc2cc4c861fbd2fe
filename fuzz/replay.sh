#!/usr/bin/env bash
# Replays every committed corpus input once through its fuzz target, on the
# stable toolchain: no sanitizer and no coverage instrumentation, so it finds
# no new inputs; it checks that the inputs the fuzzer kept still pass every
# invariant of the current code. A broken invariant panics, libFuzzer reports
# the crash and the script fails. Fuzzing itself: docs/RELIABILITY.md.
set -euo pipefail
fuzz="$(cd "$(dirname "$0")" && pwd)"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$fuzz/target}"
# libfuzzer-sys compiles libFuzzer, which is C++.
if ! command -v c++ >/dev/null; then
  [[ "$(id -u)" -eq 0 ]] || { echo "a C++ compiler is missing and installing one needs root" >&2; exit 1; }
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends g++ >/dev/null
fi
cargo build --manifest-path "$fuzz/Cargo.toml" --release --bins
crashes="$(mktemp -d)"
trap 'rm -rf "$crashes"' EXIT
for target in step bundle_decode codegen; do
  inputs=$(find "$fuzz/corpus/$target" -type f | wc -l)
  "$CARGO_TARGET_DIR/release/$target" -runs=0 -artifact_prefix="$crashes/" \
    "$fuzz/corpus/$target" 2>"$crashes/$target.log" ||
    { tail -n 30 "$crashes/$target.log"; echo "fuzz corpus replay: $target failed" >&2; exit 1; }
  echo "$target: $inputs corpus inputs replayed, no invariant broken"
done
