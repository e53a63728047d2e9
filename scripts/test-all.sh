#!/usr/bin/env bash
# Runs every check of the project: formatting, lints, the whole test suite, the no_std / no-alloc
# cross builds, the firmware under QEMU. Installs what it needs first (rustup targets here, QEMU
# in scripts/firmware.sh). Usage: scripts/test-all.sh
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "toolchain set-up"
targets=(thumbv7em-none-eabihf thumbv6m-none-eabi riscv32imac-unknown-none-elf)
installed="$(rustup target list --installed)"
missing=()
for t in "${targets[@]}"; do
  grep -qx "$t" <<<"$installed" || missing+=("$t")
done
if ((${#missing[@]})); then
  rustup target add "${missing[@]}"
fi
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt
rustup component list --installed | grep -q '^clippy' || rustup component add clippy

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings

step "dss-core for bare targets (no_std, default features)"
for t in thumbv7em-none-eabihf thumbv6m-none-eabi riscv32imac-unknown-none-elf; do
  cargo build -p dss-core --release --target "$t"
done

step "no allocator: link the reference firmware for bare targets"
# A no_std binary without #[global_allocator] fails to build if anything it links uses `alloc`.
for t in thumbv7em-none-eabihf thumbv6m-none-eabi riscv32imac-unknown-none-elf; do
  cargo build -p firmware-sim --release --target "$t"
done
if grep -rn 'extern crate alloc\|extern crate std' dss-core/src | grep -v 'cfg(feature = "std")'; then
  echo "dss-core must not name alloc or std" >&2
  exit 1
fi

step "cargo test --workspace"
cargo test --workspace

step "firmware under QEMU (scripts/firmware.sh)"
scripts/firmware.sh
