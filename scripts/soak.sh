#!/usr/bin/env bash
# Soak run (docs/reliability.md, "Soak"): the quick swarm for 100,000 ticks (or $1) in release
# under loss, duplication, reordering, corruption, the MAC, the attacker, reboots and a crash;
# fails on a panic, a stall, a collision, memory growth beyond what the run records, or
# inconsistent counters. Prints the measured time, resident set and counters.
set -euo pipefail
cd "$(dirname "$0")/.."
ticks="${1:-100000}"
DSS_SOAK_TICKS="$ticks" cargo test --release -p dss-host --test soak -- --nocapture
