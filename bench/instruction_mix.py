#!/usr/bin/env python3
"""What a step's instructions are, system by system, from a callgrind profile.

    RUSTFLAGS= CARGO_TARGET_DIR=target/generic cargo build --release --example step_bench
    valgrind --tool=callgrind --dump-instr=yes --cache-sim=yes --collect-atstart=no \
        --toggle-collect='*measured_steps*' --callgrind-out-file=cg.out \
        target/generic/release/examples/step_bench lattice 10000 2 10 serial
    python3 bench/instruction_mix.py cg.out target/generic/release/examples/step_bench \
        --steps 10 --pairs 30492

For each system (the `run` of each scheduled system, everything inlined into
it) it prints, per step and per listed pair: instructions, double-precision
flops (a scalar add/sub/mul/div/sqrt is 1, a packed SSE2 one 2; min/max,
compares, sign and abs masks are not flops), divisions and square roots,
memory reads and writes (stack spills apart), and, with --cache-sim=yes,
the lines the simulated caches miss: first-level misses (64 B each come from
L2) and last-level misses (64 B each from DRAM). The generic x86-64 build
is what valgrind runs (it cannot run AVX-512), so the flop and memory
counts are those of scalar SSE2 code; the native build executes the same
flops in fewer instructions.
"""
import argparse
import collections
import re
import subprocess
import sys

SYSTEMS = [
    ("contact", r"systems::contact::Contact as"),
    ("wall_contact", r"systems::wall_contact::WallContact as"),
    ("bond law (cohesion)", r"PairForceSystem<"),
    ("kick", r"systems::kick::Kick as"),
    ("drift", r"systems::drift::Drift as"),
    ("bond_break", r"systems::bond_break::BondBreak as"),
    ("neighbour_search", r"neighbour_search::"),
    ("gravity", r"systems::gravity::"),
    ("fragment labels", r"fragment_label::"),
]

FLOP1 = re.compile(r"^(add|sub|mul|div|sqrt)sd$")
FLOP2 = re.compile(r"^(add|sub|mul|div|sqrt)pd$")
DIVSQRT = re.compile(r"^(div|sqrt)(sd|pd)$")
MEM = re.compile(r"(-?0x[0-9a-f]+|-?\d+)?\(%[a-z0-9]+(,%[a-z0-9]+)?(,\d)?\)")


def parse(path):
    """Self cost per (function, instruction address), per event."""
    events = None
    cost = collections.defaultdict(lambda: None)
    names = {"ob": {}, "fn": {}}
    cur = {"ob": None, "fn": None}
    addr = 0
    line = 0
    skip = False
    for raw in open(path):
        s = raw.rstrip("\n")
        if not s:
            continue
        if s.startswith("events:"):
            events = s.split()[1:]
            continue
        m = re.match(r"^(c?)(ob|fn|fl|fi|fe)=\((\d+)\)(?: (.*))?$", s)
        if m:
            called, kind, idx, name = m.groups()
            if kind in names:
                if name:
                    names[kind][idx] = name
                if not called:
                    cur[kind] = names[kind].get(idx)
            continue
        if s.startswith("calls="):
            skip = True
            continue
        if s[0] in "0123456789+-*":
            parts = s.split()

            def pos(tok, prev):
                if tok == "*":
                    return prev
                if tok[0] in "+-":
                    return prev + int(tok, 0)
                return int(tok, 0)

            addr = pos(parts[0], addr)
            line = pos(parts[1], line)
            if skip:
                # An inclusive call cost, not this function's own.
                skip = False
                continue
            vals = [int(v) for v in parts[2:]]
            key = (cur["ob"], cur["fn"], addr)
            c = cost[key]
            if c is None:
                c = [0] * len(events)
                cost[key] = c
            for k, v in enumerate(vals):
                c[k] += v
    return events, cost


def disassemble(binary, addrs):
    """Mnemonic and operands of each address."""
    out = {}
    lo, hi = min(addrs), max(addrs) + 16
    text = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", f"--start-address={hex(lo)}", f"--stop-address={hex(hi)}", binary],
        capture_output=True, text=True, check=True).stdout
    want = set(addrs)
    for l in text.split("\n"):
        m = re.match(r"^\s*([0-9a-f]+):\s*(\S+)\s*(.*)$", l)
        if m and int(m.group(1), 16) in want:
            out[int(m.group(1), 16)] = (m.group(2), m.group(3))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("profile")
    ap.add_argument("binary")
    ap.add_argument("--steps", type=float, required=True, help="measured steps in the profile")
    ap.add_argument("--pairs", type=float, required=True, help="listed pairs (the per-pair divisor)")
    ap.add_argument("--markdown", action="store_true", help="print a markdown table")
    a = ap.parse_args()
    events, cost = parse(a.profile)
    ev = {e: k for k, e in enumerate(events)}
    binname = a.binary.split("/")[-1]
    mine = {k: v for k, v in cost.items() if k[0] and k[0].endswith(binname)}
    dis = disassemble(a.binary, [k[2] for k in mine])
    rows = collections.OrderedDict((name, collections.Counter()) for name, _ in SYSTEMS)
    rows["everything else"] = collections.Counter()
    for (ob, fn, addr), c in mine.items():
        sysname = next((name for name, pat in SYSTEMS if fn and re.search(pat, fn)), "everything else")
        r = rows[sysname]
        ir = c[ev["Ir"]]
        r["instr"] += ir
        op, args = dis.get(addr, ("?", ""))
        if FLOP1.match(op):
            r["flops"] += ir
        elif FLOP2.match(op):
            r["flops"] += 2 * ir
        if DIVSQRT.match(op):
            r["divsqrt"] += ir * (2 if op.endswith("pd") else 1)
        mems = MEM.findall(args) if not op.startswith("lea") and not op.startswith("nop") else []
        if mems:
            stack = "(%rsp" in args or ",%rsp" in args
            ops = [o.strip() for o in re.split(r",(?![^(]*\))", args)]
            is_store = bool(MEM.fullmatch(ops[-1])) if ops else False
            kind = ("stack " if stack else "") + ("writes" if is_store else "reads")
            r[kind] += ir
        for e in ("D1mr", "D1mw", "DLmr", "DLmw"):
            if e in ev:
                r[e] += c[ev[e]]
    total = collections.Counter()
    for r in rows.values():
        total.update(r)
    rows["step"] = total
    s, p = a.steps, a.pairs
    cols = [("instructions", "instr"), ("flops", "flops"), ("div + sqrt", "divsqrt"),
            ("reads", "reads"), ("writes", "writes"), ("stack reads", "stack reads"),
            ("stack writes", "stack writes")]
    cache = "D1mr" in ev
    head = ["system"] + [f"{n} a pair" for n, _ in cols]
    if cache:
        head += ["L1-missed bytes a pair", "LL-missed (DRAM) bytes a pair"]
    head += ["instructions a step"]
    if a.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
    else:
        print("\t".join(head))
    for name, r in rows.items():
        if r["instr"] == 0:
            continue
        vals = [f"{r[k] / s / p:.1f}" for _, k in cols]
        if cache:
            vals += [f"{64 * (r['D1mr'] + r['D1mw']) / s / p:.1f}", f"{64 * (r['DLmr'] + r['DLmw']) / s / p:.1f}"]
        vals += [f"{r['instr'] / s:.4g}"]
        if a.markdown:
            print("| " + " | ".join([name] + vals) + " |")
        else:
            print("\t".join([name] + vals))


if __name__ == "__main__":
    sys.exit(main())
