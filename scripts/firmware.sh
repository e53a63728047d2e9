#!/usr/bin/env bash
# Builds the firmware (firmware-sim) for Cortex-M4F, Cortex-M0 and RISC-V, runs each under QEMU
# and checks it: its output against firmware-sim/expected/<target>[.paper-size][.f32].txt (lines
# starting `measure ` excluded), the reference plan against the host's (bit-identical), the
# control ticks and the UART bytes against the host run of the same firmware program, each in
# the build's number type, and flash / RAM / stack against firmware-sim/sizes.toml (fails on
# > 10 % growth). These are release builds (opt-level 3: the speed figures). The flashed build
# is the profile `firmware` (opt-level "s"): the Cortex-M4F is built and checked a second time
# with it (firmware-sim/sizes-opt-s.toml), and fails when its flash or its RAM (static + stack
# high-water) is over 64 KiB. Number types: f32 on the Cortex-M4F and RISC-V, Fix32 (Q16.16) on the
# Cortex-M0; the M0 is built a second time with feature `float` (soft-float f32, builds
# `reference-f32`, `paper-size-f32`, expected files `*.f32.txt`) to compare the two: sizes.py
# prints their instruction counts side by side with the ratio. The host binary runs both types.
# Then the firmware swarm: feature `swarm` on the Cortex-M4F, 4 QEMU agents joined over loopback
# TCP to `dss firmware` (the host's world and radio model), on firmware-sim/swarm-quick-swap-4.toml;
# its trajectories and radio counters must be bit-identical to the thread swarm's (--compare).
# Installs QEMU (apt) and the rustup targets when missing.
#
# Usage: scripts/firmware.sh [--bless]   (--bless rewrites expected/ and sizes.toml)
set -euo pipefail
cd "$(dirname "$0")/.."

bless=0
case "${1:-}" in
  --bless) bless=1 ;;
  "") ;;
  *) echo "usage: scripts/firmware.sh [--bless]" >&2; exit 2 ;;
esac

step() { printf '\n==> %s\n' "$*"; }
fail=0
problem() { echo "FAIL: $*" >&2; fail=1; }

# target -> QEMU command (the ELF is appended after -kernel).
declare -A machine=(
  [thumbv7em-none-eabihf]=mps2-an386
  [thumbv6m-none-eabi]=mps2-an385
  [riscv32imac-unknown-none-elf]=virt
)
targets=(thumbv7em-none-eabihf thumbv6m-none-eabi riscv32imac-unknown-none-elf)
qemu_cmd() {
  local t=$1
  case "$t" in
    thumbv*) echo "qemu-system-arm -machine ${machine[$t]}" ;;
    riscv32*) echo "qemu-system-riscv32 -machine virt -bios none" ;;
  esac
}

step "tools"
if ! command -v qemu-system-arm >/dev/null || ! command -v qemu-system-riscv32 >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q
  if ! apt-get install -y -q qemu-system-arm qemu-system-misc; then
    # A QEMU package from bookworm-backports (e.g. qemu-utils) blocks the release's own
    # version: take QEMU from backports too.
    codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-}")"
    [[ -n "$codename" ]] || { echo "cannot install QEMU" >&2; exit 1; }
    # The machine's own Debian mirror (the first URI of its main source).
    mirror="$(grep -hoE '^URIs: *[^ ]+' /etc/apt/sources.list.d/*.sources 2>/dev/null | head -1 | sed 's/^URIs: *//')"
    [[ -n "$mirror" ]] || mirror="$(grep -hoE '^deb +[^ ]+' /etc/apt/sources.list 2>/dev/null | head -1 | awk '{print $2}')"
    [[ -n "$mirror" ]] || { echo "cannot find the Debian mirror for backports" >&2; exit 1; }
    echo "deb ${mirror} ${codename}-backports main" >/etc/apt/sources.list.d/dss-backports.list
    apt-get update -q
    apt-get install -y -q -t "${codename}-backports" qemu-system-arm qemu-system-misc
  fi
fi
qemu-system-arm --version | head -1
installed="$(rustup target list --installed)"
for t in "${targets[@]}"; do
  grep -qx "$t" <<<"$installed" || rustup target add "$t"
done

target_dir="$(cargo metadata --format-version 1 --no-deps |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
work="$target_dir/firmware-check"
rm -rf "$work"
mkdir -p "$work" firmware-sim/expected

# Builds, one per run: target:variant:scalar (scalar: the number type, f32 or fix32). A build is
# named by its variant, with "-f32" for the M0's extra soft-float build.
variants=(reference paper-size)
default_scalar() { [[ $1 == thumbv6m* ]] && echo fix32 || echo f32; }
builds=()
for v in "${variants[@]}"; do
  for t in "${targets[@]}"; do
    builds+=("$t:$v:$(default_scalar "$t")")
    if [[ $t == thumbv6m* ]]; then builds+=("$t:$v:f32"); fi
  done
done
name_of() { # target variant scalar -> the build's name (sizes.toml)
  if [[ $3 == "$(default_scalar "$1")" ]]; then echo "$2"; else echo "$2-$3"; fi
}
features() { # variant [scalar target] -> cargo's feature arguments
  local f=()
  [[ $1 == paper-size ]] && f+=(paper-size)
  if [[ -n "${2:-}" && $2 != "$(default_scalar "$3")" ]]; then
    if [[ $2 == f32 ]]; then f+=(float); else f+=(fixed-point); fi
  fi
  if ((${#f[@]})); then
    local IFS=,
    echo "--features ${f[*]}"
  fi
}

step "build (release): host, three targets (the M0 in Fix32 and in f32), reference and paper-size"
for v in "${variants[@]}"; do
  # shellcheck disable=SC2046
  cargo build -q -p firmware-sim --release $(features "$v")
  for s in f32 fix32; do
    "$target_dir/release/firmware-sim" firmware "$s" "$work/host-$v-$s.uart" >"$work/host-$v-$s.out"
  done
done
for b in "${builds[@]}"; do
  IFS=: read -r t v s <<<"$b"
  # shellcheck disable=SC2046
  cargo build -q -p firmware-sim --release --target "$t" $(features "$v" "$s" "$t")
  cp "$target_dir/$t/release/firmware-sim" "$work/$t-$(name_of "$t" "$v" "$s").elf"
done
cargo build -q -p firmware-sim --release
declare -A host_plan=(
  [f32]="$("$target_dir/release/firmware-sim" plan f32)"
  [fix32]="$("$target_dir/release/firmware-sim" plan fix32)"
)

step "run under QEMU (-icount shift=0)"
runs=()
for b in "${builds[@]}"; do
  IFS=: read -r t v s <<<"$b"
  n="$(name_of "$t" "$v" "$s")"
  base="$work/$t-$n"
  start=$SECONDS
  rc=0
  # shellcheck disable=SC2046
  timeout 900 $(qemu_cmd "$t") -nographic -monitor none -serial "file:$base.uart" \
    -semihosting-config enable=on,target=native -icount shift=0 \
    -kernel "$base.elf" >"$base.out" 2>"$base.err" </dev/null || rc=$?
  echo "$t $n ($s) on ${machine[$t]}: exit $rc, $((SECONDS - start)) s"
  if ((rc != 0)); then
    problem "$t $n exited $rc"; cat "$base.out" "$base.err" >&2; continue
  fi
  runs+=("$t:$n:${machine[$t]}:$base.elf:$base.out")
done

step "compare outputs"
for b in "${builds[@]}"; do
  IFS=: read -r t v s <<<"$b"
  n="$(name_of "$t" "$v" "$s")"
  base="$work/$t-$n"
  [[ -s "$base.out" ]] || continue
  suffix=""
  [[ $v == paper-size ]] && suffix=".paper-size"
  [[ $n != "$v" ]] && suffix+=".$s"
  expected="firmware-sim/expected/$t$suffix.txt"
  grep -v '^measure ' "$base.out" >"$base.txt" || true
  if ((bless)); then
    cp "$base.txt" "$expected"
  elif ! diff -u "$expected" "$base.txt"; then
    problem "$t $n: output differs from $expected"
  fi
  # Bit-identical to the host in the same number type: the reference plan, every control tick.
  if [[ $v == reference ]]; then
    if [[ "$(grep '^plan ' "$base.out")" == "plan ${host_plan[$s]}" ]]; then
      echo "$t $n: $s plan bit-identical to the host's"
    else
      problem "$t $n: $s plan differs from the host's (cargo run -p firmware-sim --release -- plan $s)"
    fi
  fi
  host="$work/host-$v-$s"
  if diff <(grep '^tick ' "$host.out") <(grep '^tick ' "$base.out") >/dev/null; then
    echo "$t $n: $s control ticks identical to the host run"
  else
    problem "$t $n: $s control ticks differ from the host run (firmware-sim firmware $s)"
  fi
  # The UART carries exactly the frames counted, the bytes of the host run.
  bytes="$(sed -n 's/^uart .*tx-bytes=\([0-9]*\).*/\1/p' "$base.out")"
  size="$(stat -c %s "$base.uart")"
  [[ "$bytes" == "$size" ]] || problem "$t $n: UART carried $size bytes, firmware sent ${bytes:-?}"
  if cmp -s "$host.uart" "$base.uart"; then
    echo "$t $n: UART bytes identical to the host run's"
  else
    problem "$t $n: UART bytes differ from the host run's ($(basename "$host.uart"))"
  fi
done

step "firmware swarm: 4 QEMU agents (mps2-an386, f32) on loopback TCP vs the thread swarm"
# Feature `swarm` builds to the same path as the reference firmware: copy it away (all the
# builds above are copied already).
cargo build -q -p firmware-sim --release --target thumbv7em-none-eabihf --features swarm
cp "$target_dir/thumbv7em-none-eabihf/release/firmware-sim" "$work/thumbv7em-none-eabihf-swarm.elf"
cargo build -q -p dss-host --release
start=$SECONDS
rc=0
# Every wait for a firmware reply is bounded by --reply-timeout (then dss kills its QEMUs); the
# outer timeout is a backstop.
timeout -k 10 600 "$target_dir/release/dss" firmware firmware-sim/swarm-quick-swap-4.toml \
  --elf "$work/thumbv7em-none-eabihf-swarm.elf" --reply-timeout 60 --compare --out "$work/swarm" \
  >"$work/swarm.out" 2>&1 </dev/null || rc=$?
cat "$work/swarm.out"
if ((rc == 0)); then
  echo "firmware swarm: bit-identical to the thread swarm, $((SECONDS - start)) s"
else
  problem "firmware swarm (firmware-sim/swarm-quick-swap-4.toml) failed: exit $rc$( ((rc == 124)) && echo ' (timed out after 600 s)'), $((SECONDS - start)) s; output $work/swarm.out, QEMU consoles $work/swarm/firmware/agent-*.log"
fi

step "footprint and cost (firmware-sim/sizes.toml)"
bless_arg=()
((bless)) && bless_arg=(--bless)
python3 firmware-sim/sizes.py "${bless_arg[@]}" \
  --build 'Build: release (opt-level 3), the speed figures; the flashed build is profile `firmware`, firmware-sim/sizes-opt-s.toml.' \
  firmware-sim/sizes.toml "${runs[@]}" || fail=1

step "footprint target: Cortex-M4F at opt-level \"s\" (profile firmware), flash and RAM <= 64 KiB each, bit-identical"
# The builds above are release (opt-level 3: the speed figures). The profile `firmware` (root
# Cargo.toml) is the flashed build: same checks of outputs and bits, sizes in
# firmware-sim/sizes-opt-s.toml (the same 10 % rule), and flash and RAM (static + stack
# high-water) at most 64 KiB each, for both builds (paper-size: the target; reference).
t=thumbv7em-none-eabihf
os_runs=()
for v in "${variants[@]}"; do
  # shellcheck disable=SC2046
  cargo build -q -p firmware-sim --profile firmware --target "$t" $(features "$v")
  base="$work/$t-$v-opt-s"
  cp "$target_dir/$t/firmware/firmware-sim" "$base.elf"
  rc=0
  # shellcheck disable=SC2046
  timeout 900 $(qemu_cmd "$t") -nographic -monitor none -serial "file:$base.uart" \
    -semihosting-config enable=on,target=native -icount shift=0 \
    -kernel "$base.elf" >"$base.out" 2>"$base.err" </dev/null || rc=$?
  if ((rc != 0)); then
    problem "$t $v (opt-level s) exited $rc"; cat "$base.out" "$base.err" >&2; continue
  fi
  suffix=""
  [[ $v == paper-size ]] && suffix=".paper-size"
  diff -u "firmware-sim/expected/$t$suffix.txt" <(grep -v '^measure ' "$base.out") ||
    problem "$t $v (opt-level s): output differs from firmware-sim/expected/$t$suffix.txt"
  if [[ $v == reference && "$(grep '^plan ' "$base.out")" != "plan ${host_plan[f32]}" ]]; then
    problem "$t $v (opt-level s): plan differs from the host's"
  fi
  diff <(grep '^tick ' "$work/host-$v-f32.out") <(grep '^tick ' "$base.out") >/dev/null ||
    problem "$t $v (opt-level s): control ticks differ from the host run"
  cmp -s "$work/host-$v-f32.uart" "$base.uart" ||
    problem "$t $v (opt-level s): UART bytes differ from the host run's"
  echo "$t $v (opt-level s): output, plan, ticks and UART bytes as the host's"
  os_runs+=("$t:$v:${machine[$t]}:$base.elf:$base.out")
done
if ((${#os_runs[@]})); then
  python3 firmware-sim/sizes.py "${bless_arg[@]}" --limit 65536 \
    --build 'Build: profile `firmware` (root Cargo.toml: release at opt-level "s"), the flashed build; scripts/firmware.sh also fails when flash or ram is over 65536 B (64 KiB).' \
    firmware-sim/sizes-opt-s.toml "${os_runs[@]}" || fail=1
fi
if ((fail)); then
  echo "firmware check FAILED" >&2
  exit 1
fi
echo "firmware check passed"
