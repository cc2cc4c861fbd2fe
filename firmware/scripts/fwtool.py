#!/usr/bin/env python3
"""Analysis of the firmware ELF and of its QEMU runs.

Subcommands (the ELF is firmware/target/thumbv7em-none-eabihf/release/mfnlc-firmware):
  markers ELF                      print the plugin arguments start=..,end=..
  decisions STDOUT                 the decision lines of a QEMU run (drops '# ' lines)
  size ELF GOLDEN [--bless]        text/data/bss from llvm-size; fails on >5% growth
  callgraph ELF                    no panic reachable from mfnlc_fw_step; static stack bound
  noalloc ELF                      no allocator symbol and no code of the alloc crate in the ELF
  wcet ELF REPORT STDOUT [--table] instructions and estimated cycles per window
  profile ELF REPORT WINDOW        instructions and upper-bound cycles by function, one window

Cycle estimates follow the Cortex-M4 TRM (ARM DDI 0439D, Tables 3-1, 3-2 and
7-1) with zero wait states. Two bounds are given, both estimates until
calibrated on hardware with the DWT cycle counter:
  upper: every single load/store 2 cycles, pipeline refill P = 3,
         divides 12, IT 1 cycle;
  lower: a single load/store that follows another in program order 1 cycle,
         P = 1, divides 2, IT folded (0).
Only the standard library is used.
"""
import argparse
import os
import re
import subprocess
import sys
from collections import defaultdict

ROOT = "mfnlc_fw_step"
START, END = "wcet_start", "wcet_end"
CLOCK_HZ = 168_000_000
# MACs of one Lyapunov evaluation with the shared first-layer partial:
# goal columns of layer 0 (64 x 2), layer 1 (64 x 64), output (1 x 64).
V_MACS = 64 * 2 + 64 * 64 + 64
# The worst-case scene of each robot: its robot, scene name and line search.
WORST_SCENES = (
    ("point", "worst", "K=49 all evaluated"),
    ("sweeping", "sweeping_worst", "K=20 all evaluated"),
)
PANIC_PATTERNS = (
    "panic",
    "unwrap_failed",
    "expect_failed",
    "assert_failed",
    "slice_index",
    "slice_start_index",
    "slice_end_index",
    "str_index",
    "rust_begin_unwind",
    "index_out_of_bounds",
)


def llvm_tool(name):
    sysroot = subprocess.run(
        ["rustc", "--print", "sysroot"], capture_output=True, text=True, check=True
    ).stdout.strip()
    host = "x86_64-unknown-linux-gnu"
    for line in subprocess.run(["rustc", "-vV"], capture_output=True, text=True, check=True).stdout.splitlines():
        if line.startswith("host: "):
            host = line.split()[1]
    path = os.path.join(sysroot, "lib", "rustlib", host, "bin", name)
    if not os.path.exists(path):
        sys.exit(f"{name} not found: rustup component add llvm-tools")
    return path


def symbols(elf):
    """name -> (address without the Thumb bit, size) for functions."""
    out = subprocess.run(
        [llvm_tool("llvm-nm"), "-S", "--demangle", "--defined-only", elf],
        capture_output=True, text=True, check=True,
    ).stdout
    table = {}
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in "tT":
            table[parts[3]] = (int(parts[0], 16) & ~1, int(parts[1], 16))
    return table


# ---------------------------------------------------------------- disassembly

LINE = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)(?:\s+(.*))?$")
HEADER = re.compile(r"^([0-9a-f]+) <(.+)>:$")
TARGET = re.compile(r"0x([0-9a-f]+)\s+<([^>]+)>")


class Insn:
    __slots__ = ("addr", "mnemonic", "ops", "func")

    def __init__(self, addr, mnemonic, ops, func):
        self.addr, self.mnemonic, self.ops, self.func = addr, mnemonic, ops, func


def disassemble(elf):
    out = subprocess.run(
        [llvm_tool("llvm-objdump"), "-d", "--no-show-raw-insn", "--demangle", elf],
        capture_output=True, text=True, check=True,
    ).stdout
    insns, funcs, func = [], {}, None
    for line in out.splitlines():
        h = HEADER.match(line)
        if h:
            func = h.group(2)
            funcs.setdefault(func, []).append(int(h.group(1), 16))
            continue
        m = LINE.match(line)
        if m and func is not None:
            mnemonic = m.group(2).lower()
            if mnemonic.startswith("."):
                continue  # literal pool data
            ops = (m.group(3) or "").split("@")[0].strip()
            insns.append(Insn(int(m.group(1), 16), mnemonic, ops, func))
    return insns


CONDITIONS = {"eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al"}
BRANCHES = {"b", "bl", "bx", "blx", "cbz", "cbnz"}
LOADS = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "ldrt", "ldrbt", "ldrht", "ldrsbt", "ldrsht", "ldrex", "ldrexb", "ldrexh"}
STORES = {"str", "strb", "strh", "strt", "strbt", "strht", "strex", "strexb", "strexh"}
MULTIPLE = {"push", "pop", "ldm", "ldmia", "ldmfd", "ldmdb", "stm", "stmia", "stmea", "stmdb", "stmfd"}
DATA = {"mov", "mvn", "add", "adc", "sub", "sbc", "rsb", "mul", "mla", "mls", "cmp", "cmn", "tst", "teq",
        "lsl", "lsr", "asr", "ror", "rrx", "and", "orr", "orn", "eor", "bic", "adr"}
KNOWN = BRANCHES | LOADS | STORES | MULTIPLE | DATA | {"tbb", "tbh", "ldrd", "strd", "sdiv", "udiv"}


def base_mnemonic(mnemonic):
    """The mnemonic without width (.w/.n) or type (.f32) suffix, condition or S flag."""
    m = mnemonic.split(".")[0]
    if m.startswith("v"):
        return m
    if m.startswith("it"):
        return "it"
    if m[:1] == "b" and m[1:] in CONDITIONS:
        return "b"
    candidates = [m]
    if len(m) > 2 and m[-2:] in CONDITIONS:
        candidates.append(m[:-2])
    for c in candidates:
        if c in KNOWN:
            return c
        if c.endswith("s") and c[:-1] in KNOWN:
            return c[:-1]
    return m


def register_count(ops):
    inside = ops[ops.find("{") + 1 : ops.find("}")] if "{" in ops else ""
    n = 0
    for part in inside.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-")
            n += int(b.strip()[1:]) - int(a.strip()[1:]) + 1
        elif part:
            n += 1
    return n


def has_pc(ops):
    inside = ops[ops.find("{") + 1 : ops.find("}")] if "{" in ops else ""
    return "pc" in [p.strip() for p in inside.split(",")]


def is_single_ldst(insn):
    return base_mnemonic(insn.mnemonic) in LOADS | STORES


def insn_cycles(insn, count, taken, previous, bound):
    """Estimated cycles of `count` executions, `taken` of them with a taken branch."""
    p = 3 if bound == "upper" else 1
    b = base_mnemonic(insn.mnemonic)
    m = insn.mnemonic.split(".")[0]
    ops = insn.ops
    if b in BRANCHES:
        return count + taken * p
    if b in ("tbb", "tbh"):
        return count * (2 + p)
    if b in MULTIPLE:
        n = register_count(ops)
        return count * (1 + n + (p if has_pc(ops) else 0))
    if b in ("ldrd", "strd"):
        return count * 3
    if b in LOADS or b in STORES:
        dest_pc = b in LOADS and ops.split(",")[0].strip() == "pc"
        if dest_pc:
            return count * (2 + p)
        if bound == "lower" and previous is not None and is_single_ldst(previous):
            return count
        return count * 2
    if b in ("sdiv", "udiv"):
        return count * (12 if bound == "upper" else 2)
    if b == "it":
        return count if bound == "upper" else 0
    if m.startswith("v"):
        v = m
        if v in ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"):
            return count * 3
        if v in ("vdiv", "vsqrt"):
            return count * 14
        if v in ("vldr", "vstr"):
            return count * (3 if ".64" in insn.mnemonic or re.match(r"d\d", ops) else 2)
        if v in ("vpush", "vpop", "vldm", "vldmia", "vldmdb", "vstm", "vstmia", "vstmdb"):
            n = register_count(ops)
            doubles = "{d" in ops.replace(" ", "")
            return count * (1 + (2 * n if doubles else n))
        if v == "vmov" and ops.count(",") >= 2:
            return count * 2  # two core registers
        return count
    # Data processing: 1 cycle, plus a refill when it writes the PC.
    if ops.split(",")[0].strip() == "pc":
        return count * (1 + p)
    return count


# ---------------------------------------------------------------- subcommands


def cmd_markers(args):
    table = symbols(args.elf)
    for name in (START, END):
        if name not in table:
            sys.exit(f"marker {name} not found in {args.elf}")
    print(f"start=0x{table[START][0]:x},end=0x{table[END][0]:x}")


def decision_lines(text):
    return [line for line in text.splitlines(keepends=True) if not line.startswith("# ")]


def cmd_decisions(args):
    with open(args.stdout) as f:
        sys.stdout.write("".join(decision_lines(f.read())))


def sizes(elf):
    out = subprocess.run([llvm_tool("llvm-size"), elf], capture_output=True, text=True, check=True).stdout
    fields = out.splitlines()[1].split()
    return {"text": int(fields[0]), "data": int(fields[1]), "bss": int(fields[2])}


def cmd_size(args):
    now = sizes(args.elf)
    print(f"text {now['text']}  data {now['data']}  bss {now['bss']}  "
          f"(flash {now['text'] + now['data']} B, static RAM {now['data'] + now['bss']} B)")
    if args.bless:
        with open(args.golden, "w") as f:
            f.write("# llvm-size of the release firmware; regenerate with BLESS=1 firmware/ci.sh\n")
            for k in ("text", "data", "bss"):
                f.write(f"{k} {now[k]}\n")
        print(f"blessed {args.golden}")
        return
    golden = {}
    with open(args.golden) as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                k, v = line.split()
                golden[k] = int(v)
    failed = False
    for k in ("text", "data", "bss"):
        limit = golden[k] * 1.05
        change = (now[k] - golden[k]) / golden[k] * 100 if golden[k] else 0.0
        status = "ok"
        if now[k] > limit and now[k] - golden[k] > 64:
            status, failed = "GREW MORE THAN 5%", True
        print(f"  {k:5} {now[k]:8} golden {golden[k]:8} ({change:+.1f}%) {status}")
    if failed:
        sys.exit(f"size grew more than 5% over {args.golden}: rerun with BLESS=1 if intended")


def call_graph(elf):
    table = symbols(elf)
    insns = disassemble(elf)
    ranges = sorted((addr, addr + size, name) for name, (addr, size) in table.items() if size > 0)
    starts = [r[0] for r in ranges]

    def function_at(addr):
        import bisect

        i = bisect.bisect_right(starts, addr) - 1
        if i >= 0 and ranges[i][0] <= addr < ranges[i][1]:
            return ranges[i][2]
        return None

    by_func = defaultdict(list)
    for insn in insns:
        owner = function_at(insn.addr) or insn.func
        insn.func = owner
        by_func[owner].append(insn)
    edges, indirect, frames, dynamic = defaultdict(set), defaultdict(list), {}, set()
    for func, body in by_func.items():
        frame = 0
        for insn in body:
            b = base_mnemonic(insn.mnemonic)
            m = insn.mnemonic.split(".")[0]
            if b in BRANCHES:
                t = TARGET.search(insn.ops)
                if t:
                    callee = function_at(int(t.group(1), 16))
                    if callee and callee != func:
                        edges[func].add(callee)
                elif b in ("bx", "blx") and insn.ops.strip() != "lr":
                    indirect[func].append(f"{insn.mnemonic} {insn.ops} @0x{insn.addr:x}")
            if b == "push" or (b in ("stmdb", "stmfd") and insn.ops.startswith("sp!")):
                frame += 4 * register_count(insn.ops)
            elif m == "vpush":
                n = register_count(insn.ops)
                frame += (8 if "{d" in insn.ops.replace(" ", "") else 4) * n
            elif b == "sub" and re.match(r"sp,\s*(sp,\s*)?#", insn.ops):
                frame += int(re.search(r"#(0x[0-9a-f]+|\d+)", insn.ops).group(1), 0)
            elif b == "sub" and insn.ops.startswith("sp"):
                dynamic.add(func)
        frames[func] = frame
    return table, edges, indirect, frames, dynamic


def cmd_callgraph(args):
    table, edges, indirect, frames, dynamic = call_graph(args.elf)
    if ROOT not in table:
        sys.exit(f"{ROOT} not found")
    reachable, stack = set(), [ROOT]
    while stack:
        f = stack.pop()
        if f in reachable:
            continue
        reachable.add(f)
        stack.extend(edges.get(f, ()))
    panics = sorted(f for f in reachable if any(p in f.lower() for p in PANIC_PATTERNS))
    anywhere = sorted(f for f in table if any(p in f.lower() for p in PANIC_PATTERNS))
    code = sum(table[f][1] for f in reachable if f in table)
    print(f"functions reachable from {ROOT}: {len(reachable)}, {code} B of code")
    for f in sorted(reachable):
        print(f"  {frames.get(f, 0):5} B  {f}")
    bad_indirect = {f: v for f, v in indirect.items() if f in reachable}

    # Static stack bound: the deepest frame sum along the call graph.
    memo, on_path = {}, set()

    def depth(f):
        if f in memo:
            return memo[f]
        if f in on_path:
            raise RecursionError(f)
        on_path.add(f)
        d = frames.get(f, 0) + max((depth(c) for c in edges.get(f, ())), default=0)
        on_path.discard(f)
        memo[f] = d
        return d

    try:
        bound = depth(ROOT)
        print(f"static stack bound of {ROOT}: {bound} B (frames summed along the deepest call path)")
    except RecursionError as e:
        print(f"recursion through {e}: no static stack bound")
    if dynamic & reachable:
        print(f"dynamic stack adjustment in: {sorted(dynamic & reachable)}")
    print(f"panic symbols anywhere in the binary: {anywhere if anywhere else 'none'}")
    if bad_indirect:
        for f, v in bad_indirect.items():
            print(f"indirect branch in {f}: {v}")
        sys.exit("indirect branches reachable from the step: the call graph is incomplete")
    if panics:
        sys.exit(f"panic paths reachable from {ROOT}: {panics}")
    print(f"no panic symbol reachable from {ROOT}")


# The allocator shim (`__rust_alloc`, `__rdl_alloc` of the default allocator,
# `__rg_alloc` of a `#[global_allocator]`, the OOM handler) and any item of
# the `alloc` crate: a binary that allocates carries at least one of them.
ALLOC_PREFIXES = (
    "__rust_alloc",
    "__rust_dealloc",
    "__rust_realloc",
    "__rust_no_alloc_shim",
    "__rdl_",
    "__rg_",
    "alloc::",
    "<alloc::",
)


def cmd_noalloc(args):
    out = subprocess.run(
        [llvm_tool("llvm-nm"), "--demangle", "--format=just-symbols", args.elf],
        capture_output=True, text=True, check=True,
    ).stdout
    names = out.split("\n")
    found = sorted({n for n in names if n.startswith(ALLOC_PREFIXES)})
    print(f"symbols: {sum(1 for n in names if n)}, allocator or alloc-crate symbols: {len(found) or 'none'}")
    for name in found[:10]:
        print(f"  {name}")
    if found:
        sys.exit(f"{args.elf} links an allocator")


def parse_report(path):
    totals, hist = {}, defaultdict(dict)
    with open(path) as f:
        for line in f:
            parts = line.split()
            if parts[0] == "window":
                totals[int(parts[1])] = int(parts[3])
            elif parts[0] == "hist":
                hist[int(parts[1])][int(parts[2], 16)] = (int(parts[3]), int(parts[4]))
    return totals, hist


def estimate(hist_window, by_addr, previous_of, bound):
    total = 0
    for addr, (count, taken) in hist_window.items():
        insn = by_addr.get(addr)
        if insn is None:
            total += count  # not in the disassembly: 1 cycle each
            continue
        total += insn_cycles(insn, count, taken, previous_of.get(addr), bound)
    return total


def window_labels(stdout_text):
    labels, stacks = ["markers only", "V eval, 1 candidate"], {}
    for line in stdout_text.splitlines():
        if line.startswith("# window "):
            parts = dict(p.split("=") for p in line.split()[3:])
            stacks[int(line.split()[2])] = int(parts["stack"])
        elif re.match(r"^\w+:\d+ ", line):
            labels.append(line.split()[0] + " " + line.split()[1])
    return labels, stacks


def cmd_wcet(args):
    insns = disassemble(args.elf)
    by_addr = {i.addr: i for i in insns}
    previous_of = {b.addr: a for a, b in zip(insns, insns[1:]) if a.func == b.func}
    totals, hist = parse_report(args.report)
    with open(args.stdout) as f:
        text = f.read()
    labels, stacks = window_labels(text)
    overhead = totals.get(0, 0)
    rows = []
    for w in sorted(totals):
        upper = estimate(hist.get(w, {}), by_addr, previous_of, "upper") if w in hist else None
        lower = estimate(hist.get(w, {}), by_addr, previous_of, "lower") if w in hist else None
        label = labels[w] if w < len(labels) else "?"
        rows.append((w, label, totals[w], upper, lower, stacks.get(w)))
    if args.table:
        print(f"{'win':>3}  {'what':34} {'insns':>8} {'cyc upper':>10} {'cyc lower':>10} {'us@168 up':>9} {'stack B':>7}")
        for w, label, n, up, lo, st in rows:
            us = f"{up / CLOCK_HZ * 1e6:9.1f}" if up is not None else "        -"
            print(f"{w:3}  {label:34} {n:8} {up or 0:10} {lo or 0:10} {us} {st if st is not None else '-':>7}")
    print(f"marker overhead (window 0): {overhead} instructions")
    v = rows[1]
    print(
        f"V evaluation, one candidate (14->64->64->1 with the shared layer-0 partial, {V_MACS} MACs): "
        f"{v[2]} instructions, est. {v[3]} cycles upper / {v[4]} lower "
        f"= {v[3] / V_MACS:.2f} / {v[4] / V_MACS:.2f} cycles per MAC (architectural limit 0.5 with SMLAD)"
    )
    steps = [r for r in rows if r[0] >= 2]
    if steps:
        top = max(steps, key=lambda r: r[2])
        print(f"largest step: {top[1]}: {top[2]} instructions")
    for robot, scene, search in WORST_SCENES:
        # A certified sink adds the runtime checks' V evaluation: the worst
        # case is the largest step of the scene, not its first.
        worst = sorted((r for r in rows if r[1].startswith(scene + ":")), key=lambda r: -r[2])
        if not worst:
            continue
        w = worst[0]
        print(
            f"{robot} worst case ({w[1].split()[0]}: {search}, 128 hazards): {w[2]} instructions "
            f"({w[2] - overhead} without markers), est. {w[3]} cycles upper / {w[4]} lower "
            f"= {w[3] / CLOCK_HZ * 1e6:.0f} / {w[4] / CLOCK_HZ * 1e6:.0f} us at 168 MHz, stack {w[5]} B"
        )
    stack_max = re.search(r"# stack_max=(\d+)", text)
    if stack_max:
        print(f"stack high-water over all steps (painted): {stack_max.group(1)} B")


def cmd_profile(args):
    insns = disassemble(args.elf)
    by_addr = {i.addr: i for i in insns}
    previous_of = {b.addr: a for a, b in zip(insns, insns[1:]) if a.func == b.func}
    _, hist = parse_report(args.report)
    per_func, per_class = defaultdict(lambda: [0, 0]), defaultdict(int)
    for addr, (count, taken) in hist[args.window].items():
        insn = by_addr.get(addr)
        name = re.sub(r"::h[0-9a-f]{16}$", "", insn.func) if insn else "?"
        cycles = insn_cycles(insn, count, taken, previous_of.get(addr), "upper") if insn else count
        per_func[name][0] += count
        per_func[name][1] += cycles
        if insn:
            per_class[base_mnemonic(insn.mnemonic)] += count
    total = sum(v[0] for v in per_func.values())
    print(f"window {args.window}: {total} instructions")
    for name, (n, c) in sorted(per_func.items(), key=lambda kv: -kv[1][0]):
        print(f"  {n:9} insns {c:9} cycles (upper)  {100 * n / total:5.1f}%  {name}")
    top = sorted(per_class.items(), key=lambda kv: -kv[1])[:12]
    print("  most executed: " + ", ".join(f"{m} {n}" for m, n in top))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("markers"); p.add_argument("elf"); p.set_defaults(f=cmd_markers)
    p = sub.add_parser("decisions"); p.add_argument("stdout"); p.set_defaults(f=cmd_decisions)
    p = sub.add_parser("size"); p.add_argument("elf"); p.add_argument("golden")
    p.add_argument("--bless", action="store_true"); p.set_defaults(f=cmd_size)
    p = sub.add_parser("callgraph"); p.add_argument("elf"); p.set_defaults(f=cmd_callgraph)
    p = sub.add_parser("noalloc"); p.add_argument("elf"); p.set_defaults(f=cmd_noalloc)
    p = sub.add_parser("wcet"); p.add_argument("elf"); p.add_argument("report"); p.add_argument("stdout")
    p.add_argument("--table", action="store_true"); p.set_defaults(f=cmd_wcet)
    p = sub.add_parser("profile"); p.add_argument("elf"); p.add_argument("report")
    p.add_argument("window", type=int); p.set_defaults(f=cmd_profile)
    args = parser.parse_args()
    args.f(args)


if __name__ == "__main__":
    main()
