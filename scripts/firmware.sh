#!/usr/bin/env bash
# Builds the firmware (firmware-sim) for Cortex-M4F, Cortex-M0 and RISC-V, runs each under QEMU
# and checks it: its output against firmware-sim/expected/<target>[.paper-size].txt (lines
# starting `measure ` excluded), the reference plan against the host's (bit-identical), the
# control ticks against the host run of the same firmware program, the UART bytes across
# targets, and flash / RAM / stack against firmware-sim/sizes.toml (fails on > 10 % growth).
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

step "build (release): host and three targets, reference and paper-size"
variants=(reference paper-size)
features() { [[ $1 == paper-size ]] && echo "--features paper-size" || true; }
for v in "${variants[@]}"; do
  # shellcheck disable=SC2046
  cargo build -q -p firmware-sim --release $(features "$v")
  "$target_dir/release/firmware-sim" firmware >"$work/host-$v.out"
  for t in "${targets[@]}"; do
    # shellcheck disable=SC2046
    cargo build -q -p firmware-sim --release --target "$t" $(features "$v")
    cp "$target_dir/$t/release/firmware-sim" "$work/$t-$v.elf"
  done
done
cargo build -q -p firmware-sim --release
host_plan="$("$target_dir/release/firmware-sim")"

step "run under QEMU (-icount shift=0)"
runs=()
for v in "${variants[@]}"; do
  for t in "${targets[@]}"; do
    base="$work/$t-$v"
    start=$SECONDS
    rc=0
    # shellcheck disable=SC2046
    timeout 900 $(qemu_cmd "$t") -nographic -monitor none -serial "file:$base.uart" \
      -semihosting-config enable=on,target=native -icount shift=0 \
      -kernel "$base.elf" >"$base.out" 2>"$base.err" </dev/null || rc=$?
    echo "$t $v on ${machine[$t]}: exit $rc, $((SECONDS - start)) s"
    if ((rc != 0)); then
      problem "$t $v exited $rc"; cat "$base.out" "$base.err" >&2; continue
    fi
    runs+=("$t:$v:${machine[$t]}:$base.elf:$base.out")
  done
done

step "compare outputs"
for v in "${variants[@]}"; do
  suffix=""; [[ $v == paper-size ]] && suffix=".paper-size"
  first_uart=""
  for t in "${targets[@]}"; do
    base="$work/$t-$v"
    [[ -s "$base.out" ]] || continue
    expected="firmware-sim/expected/$t$suffix.txt"
    grep -v '^measure ' "$base.out" >"$base.txt" || true
    if ((bless)); then
      cp "$base.txt" "$expected"
    elif ! diff -u "$expected" "$base.txt"; then
      problem "$t $v: output differs from $expected"
    fi
    # Bit-identical to the host: the reference plan, and every control tick.
    if [[ $v == reference ]]; then
      if [[ "$(grep '^plan ' "$base.out")" == "plan $host_plan" ]]; then
        echo "$t: plan bit-identical to the host's"
      else
        problem "$t: plan differs from the host's (cargo run -p firmware-sim --release)"
      fi
    fi
    if diff <(grep '^tick ' "$work/host-$v.out") <(grep '^tick ' "$base.out") >/dev/null; then
      echo "$t $v: control ticks identical to the host run"
    else
      problem "$t $v: control ticks differ from the host run (firmware-sim firmware)"
    fi
    # The UART carries exactly the frames counted, the same bytes on every target.
    bytes="$(sed -n 's/^uart .*tx-bytes=\([0-9]*\).*/\1/p' "$base.out")"
    size="$(stat -c %s "$base.uart")"
    [[ "$bytes" == "$size" ]] || problem "$t $v: UART carried $size bytes, firmware sent ${bytes:-?}"
    if [[ -z "$first_uart" ]]; then
      first_uart="$base.uart"
    elif ! cmp -s "$first_uart" "$base.uart"; then
      problem "$t $v: UART bytes differ from $(basename "$first_uart")"
    fi
  done
done

step "footprint and cost (firmware-sim/sizes.toml)"
bless_arg=()
((bless)) && bless_arg=(--bless)
python3 firmware-sim/sizes.py "${bless_arg[@]}" firmware-sim/sizes.toml "${runs[@]}" || fail=1

if ((fail)); then
  echo "firmware check FAILED" >&2
  exit 1
fi
echo "firmware check passed"
