#!/usr/bin/env python3
"""Footprint and cost of the firmware builds, checked against firmware-sim/sizes.toml.

Usage: sizes.py [--bless] [--limit BYTES] [--build TEXT] SIZES_TOML RUN...
  RUN is TARGET:VARIANT:MACHINE:ELF:STDOUT (one QEMU run of one build).
  --limit BYTES: flash and RAM (static + stack high-water) of every run must each be at most
  BYTES (a hard target, checked with --bless too). --build TEXT: what the runs are (the build
  profile), written into SIZES_TOML's header by --bless.

Flash is every allocated section with contents (vector table or boot code, .text, .rodata, and
the initial values of .data); static RAM is .data + .bss + .uninit. The stack figures are the
firmware's `measure stack-high-water*` lines (stack painted at reset, scanned after each phase),
the instruction counts its `measure tick ...` lines (QEMU -icount shift=0). A footprint figure
(flash, static RAM, stack, total RAM) more than 10 % above sizes.toml fails; instruction counts
are compared and reported only. --bless rewrites sizes.toml from the runs. A build VARIANT-f32
next to VARIANT (the Cortex-M0 in soft-float f32 and in Fix32) is also printed side by side with
it: instructions per SS iteration, per tick, for the reference solve, and their ratio.
"""

import struct
import sys
import textwrap
import tomllib

SHF_WRITE, SHF_ALLOC = 0x1, 0x2
SHT_NOBITS = 8
GROWTH = 1.10
CHECKED = ["flash", "ram_static", "stack_high_water", "ram"]
# Not memory: riscv-rt's fictitious regions for the heap and the stack.
FICTITIOUS = {".stack", ".heap", ".text.dummy"}
MHZ = 168


def sections(path):
    """(name, flags, type, size) of every section of a 32-bit little-endian ELF."""
    data = open(path, "rb").read()
    if data[:4] != b"\x7fELF" or data[4] != 1 or data[5] != 1:
        raise SystemExit(f"{path}: not a 32-bit little-endian ELF")
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x2E)
    headers = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)]
    strtab = headers[shstrndx][4]

    def name(off):
        end = data.index(b"\0", strtab + off)
        return data[strtab + off:end].decode()

    return [(name(h[0]), h[2], h[1], h[5]) for h in headers]


def footprint(path):
    flash = ram = 0
    for name, flags, kind, size in sections(path):
        if not flags & SHF_ALLOC or name in FICTITIOUS:
            continue
        if kind != SHT_NOBITS:
            flash += size  # in flash, .data's initial values included
        if flags & SHF_WRITE:
            ram += size
    return flash, ram


def measures(path):
    """The figures of the `measure` lines of one run."""
    out = {}
    for line in open(path, errors="replace"):
        w = line.split()
        if not w or w[0] != "measure":
            continue
        if w[1] == "stack-high-water":
            out["stack_high_water"] = int(w[2])
        elif w[1].startswith("stack-high-water-"):
            out["stack_" + w[1][len("stack-high-water-"):].replace("-", "_")] = int(w[2])
        elif w[1] == "reference-solve":
            out["instructions_reference_solve"] = int(w[3])
        elif w[1] == "tick":
            # measure tick T neighbours K instructions N rounds R ss S ...
            k, n, r, s = int(w[4]), int(w[6]), int(w[8]), int(w[10])
            out[f"instructions_tick_k{k}"] = n  # the last tick with k neighbours
            out[f"instructions_round_k{k}"] = r
            out[f"instructions_ss_iteration_k{k}"] = s // 2
    return out


def main():
    args = sys.argv[1:]
    bless = "--bless" in args
    args = [a for a in args if a != "--bless"]
    limit, build = None, None
    while args and args[0] in ("--limit", "--build"):
        if args[0] == "--limit":
            limit = int(args[1])
        else:
            build = args[1]
        args = args[2:]
    toml_path, runs = args[0], args[1:]
    try:
        recorded = tomllib.load(open(toml_path, "rb"))
    except FileNotFoundError:
        recorded = {}
    now = {}
    for run in runs:
        target, variant, machine, elf, stdout = run.split(":")
        flash, ram_static = footprint(elf)
        m = measures(stdout)
        if "stack_high_water" not in m:
            raise SystemExit(f"{stdout}: no stack-high-water line")
        fig = {"machine": machine, "flash": flash, "ram_static": ram_static}
        fig.update(m)
        fig["ram"] = ram_static + m["stack_high_water"]
        now.setdefault(target, {})[variant] = fig

    failures = []
    print(f"{'target':<30} {'variant':<14} {'flash':>8} {'static':>7} {'stack':>7} {'ram':>7}"
          f" {'instr/tick (K nbrs)':>22} {'ms @168MHz':>10}")
    for target, variants in now.items():
        for variant, fig in variants.items():
            ticks = sorted((k for k in fig if k.startswith("instructions_tick_k")),
                           key=lambda k: int(k.rsplit("k", 1)[1]))
            last = ticks[-1] if ticks else None
            per_tick = fig.get(last, 0)
            print(f"{target:<30} {variant:<14} {fig['flash']:>8} {fig['ram_static']:>7}"
                  f" {fig['stack_high_water']:>7} {fig['ram']:>7}"
                  f" {per_tick:>16} (K={last.rsplit('k', 1)[1] if last else '-'})"
                  f" {per_tick / (MHZ * 1e3):>10.2f}")
            old = recorded.get(target, {}).get(variant)
            if old is None:
                if not bless:
                    failures.append(f"{target} {variant}: not in {toml_path} (run with --bless)")
                continue
            for key in CHECKED:
                if key in old and fig[key] > old[key] * GROWTH:
                    failures.append(f"{target} {variant}: {key} {fig[key]} is more than 10 % above"
                                    f" {old[key]} ({toml_path})")
            for key, v in fig.items():
                if key.startswith("instructions_") and key in old and v > old[key] * GROWTH:
                    print(f"  note: {target} {variant} {key} {v} vs {old[key]} recorded (+"
                          f"{100 * (v / old[key] - 1):.0f} %)")
    compare(now)
    over = []
    if limit is not None:
        for target, variants in now.items():
            for variant, fig in variants.items():
                for key in ("flash", "ram"):
                    ok = fig[key] <= limit
                    print(f"{target} {variant}: {key} {fig[key]} B, "
                          f"{'within' if ok else 'OVER'} the {limit} B target")
                    if not ok:
                        over.append(f"{target} {variant}: {key} {fig[key]} B is over the"
                                    f" {limit} B target")
    if bless:
        write(toml_path, now, build)
        print(f"wrote {toml_path}")
        for f in over:
            print("FAIL:", f, file=sys.stderr)
        return 1 if over else 0
    failures += over
    for f in failures:
        print("FAIL:", f, file=sys.stderr)
    return 1 if failures else 0


def compare(now):
    """Soft-float f32 against fixed point: builds VARIANT-f32 against VARIANT of one target."""
    for target, variants in now.items():
        for name, f32 in variants.items():
            if not name.endswith("-f32") or name[:-4] not in variants:
                continue
            fix = variants[name[:-4]]
            print(f"\n{target} {name[:-4]}: soft-float f32 vs Fix32 (instructions, ms at {MHZ} MHz CPI 1)")
            keys = sorted(k for k in fix if k.startswith("instructions_") and k in f32)
            for key in keys:
                a, b = f32[key], fix[key]
                print(f"  {key[len('instructions_'):]:<24} f32 {a:>12} ({a / (MHZ * 1e3):>9.2f} ms)"
                      f"  Fix32 {b:>12} ({b / (MHZ * 1e3):>9.2f} ms)  ratio {a / b:.2f}")


def write(path, now, build=None):
    lines = [
        "# Footprint and cost of the firmware per target and build, written by",
        "# `scripts/firmware.sh --bless`; scripts/firmware.sh fails when flash, ram_static,",
        "# stack_high_water or ram grows by more than 10 %. Bytes: flash = allocated sections with",
        "# contents (.vector_table/.init, .text, .rodata, .data's initial values); ram_static =",
        "# .data + .bss + .uninit (the agent itself is a static in .bss, configured in place);",
        "# stack_* = stack high-water marks (painted at reset, scanned and repainted after each",
        "# phase: reference-solve, agent-setup = Agent::reset of the static agent, agent-loop = the",
        "# control ticks); ram = ram_static + stack_high_water. instructions_* under QEMU -icount",
        "# shift=0 for one control tick of 1 ADMM round x 2 SS iterations with K neighbours (k0:",
        "# alone, k4/k8: phantom neighbours), its round, one SS iteration; compared, not checked.",
        "# Number types: Fix32 on thumbv6m-none-eabi (the *-f32 builds: soft-float f32, for",
        "# comparison), f32 elsewhere.",
    ]
    if build:
        lines += [f"# {line}" for line in textwrap.wrap(build, 94)]
    lines.append("")
    for target in sorted(now):
        for variant in sorted(now[target]):
            fig = now[target][variant]
            lines.append(f'[{target}.{variant}]')
            lines.append(f'machine = "{fig["machine"]}"')
            for key in sorted(k for k in fig if k != "machine"):
                lines.append(f"{key} = {fig[key]}")
            lines.append("")
    open(path, "w").write("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
