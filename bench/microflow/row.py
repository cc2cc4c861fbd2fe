#!/usr/bin/env python3
"""Prints the microflow comparison row from a QEMU run of bench/microflow.

    python3 bench/microflow/row.py ELF REPORT STDOUT

Uses firmware/scripts/fwtool.py's disassembly and Cortex-M4 TRM cycle
estimate unchanged (its `wcet` subcommand labels the firmware's own windows).
Window 0 is the marker overhead, 1 `predict_quantized`, 2 `predict`.
"""
import os
import struct
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "firmware", "scripts"))
import fwtool  # noqa: E402

# Every layer in full: 14 x 64 + 64 x 64 + 64 x 1.
MACS = 14 * 64 + 64 * 64 + 64
# The firmware's window 1 (bash firmware/wcet.sh, firmware/results/wcet.txt).
FIRMWARE = (9245, 12978, 11649, fwtool.V_MACS)


def f32(hex_bits):
    return struct.unpack("<f", bytes.fromhex(hex_bits)[::-1])[0]


def main():
    elf, report, stdout = sys.argv[1:4]
    insns = fwtool.disassemble(elf)
    by_addr = {i.addr: i for i in insns}
    previous_of = {b.addr: a for a, b in zip(insns, insns[1:]) if a.func == b.func}
    totals, hist = fwtool.parse_report(report)
    if sorted(totals) != [0, 1, 2]:
        sys.exit(f"expected windows 0..2, got {sorted(totals)}")
    cycles = {w: [fwtool.estimate(hist[w], by_addr, previous_of, b) for b in ("upper", "lower")] for w in totals}
    size = fwtool.sizes(elf)
    print(f"marker overhead (window 0): {totals[0]} instructions")
    for w, what in ((1, "predict_quantized, int8 in"), (2, "predict, f32 in")):
        up, lo = cycles[w]
        print(
            f"microflow V evaluation, {what} (14->64->64->1, {MACS} MACs): {totals[w]} instructions, "
            f"est. {up} cycles upper / {lo} lower = {up / MACS:.2f} / {lo / MACS:.2f} cycles per MAC"
        )
    n, up, lo, macs = FIRMWARE
    print(
        f"firmware V evaluation, one candidate ({macs} MACs after the shared layer-0 partial): {n} instructions, "
        f"est. {up} / {lo} cycles = {up / macs:.2f} / {lo / macs:.2f} cycles per MAC"
    )
    print(f"microflow / firmware, window 1: {totals[1] / n:.1f}x instructions, {cycles[1][0] / up:.1f}x upper cycles")
    print(f"microflow binary: text {size['text']} data {size['data']} bss {size['bss']} (flash {size['text'] + size['data']} B)")

    # Agreement: microflow on the target against the float V and the TFLite interpreter.
    lines = open(stdout).read().splitlines()
    bound = f32(next(l.split()[2] for l in lines if l.startswith("# max_error ")))
    worst, ok = 0.0, True
    print("case  microflow      float V   TFLite int8  |mf - float|")
    for line in lines:
        if line.startswith("# case "):
            _, _, i, mf, fl, tfl = line.split()
            mf, fl, tfl = f32(mf), f32(fl), f32(tfl)
            worst = max(worst, abs(mf - fl))
            ok &= abs(mf - fl) <= bound and mf == tfl
            print(f"{i:>4} {mf:10.4f} {fl:12.4f} {tfl:13.4f} {abs(mf - fl):12.4f}")
    print(f"largest |microflow - float V| {worst:.4f}; the TFLite model's largest over 2000 box states {bound:.4f}")
    if not ok:
        sys.exit("microflow disagrees with the TFLite interpreter or exceeds the quantization error")
    print("microflow equals the TFLite interpreter bit for bit on every case, within the int8 model's error of the float V")


if __name__ == "__main__":
    main()
