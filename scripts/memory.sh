#!/usr/bin/env bash
# Peak resident memory of the distributed swarm per agent at the paper's settings: rings of N
# unicycles (the settings of scenarios/circle-8.toml: M = 1024, H = 30, [ADMM, SS] = [50, 2],
# Tsallis, the default radio: unlimited range, MTU 251, no loss) swap to the antipodes for one
# tick, each run alone under `/usr/bin/time -v` on 2 threads; prints a markdown row per N with
# the maximum resident set size (MB = 10^6 bytes, KB = 10^3 bytes). The ring's radius grows with N (0.25 m of arc per agent, as
# `dss bench`'s ring), so the agents start apart.
#
# Usage: scripts/memory.sh [N ...]   (default: 500 1000 2000; 2000 takes about 10 min here)
set -euo pipefail
cd "$(dirname "$0")/.."
agents=("$@")
((${#agents[@]})) || agents=(500 1000 2000)
cargo build --release -q -p dss-host
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
commit=$(git rev-parse --short HEAD)
echo "| date | commit | command | agents | max RSS (MB) | per agent (KB) |"
echo "|---|---|---|---|---|---|"
for n in "${agents[@]}"; do
  python3 - "$n" "$dir/ring-$n.toml" <<'PY'
import math, re, sys
n, path = int(sys.argv[1]), sys.argv[2]
base = open("scenarios/circle-8.toml").read()
head = base[:base.index("[[agents]]")]
head = re.sub(r"ticks = \d+", "ticks = 1", head).replace('name = "circle-8"', f'name = "ring-{n}"')
radius = 0.25 * n / math.pi + 1.0
for i in range(n):
    a = 2 * math.pi * i / n
    x, y = radius * math.cos(a), radius * math.sin(a)
    th = math.atan2(-y, -x)
    head += f"\n[[agents]]\nstart = [{x:.4f}, {y:.4f}, {th:.4f}]\ngoal = [{-x:.4f}, {-y:.4f}, {th:.4f}]\n"
open(path, "w").write(head)
PY
  /usr/bin/time -v target/release/dss run "$dir/ring-$n.toml" --threads 2 --out "$dir/out-$n" \
    >"$dir/log-$n.txt" 2>&1
  kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$dir/log-$n.txt")
  printf '| %s | %s | `scripts/memory.sh %s` | %s | %.0f | %.0f |\n' "$(date -u +%F)" "$commit" "$n" "$n" \
    "$(echo "$kb * 1024 / 1000000" | bc -l)" "$(echo "$kb * 1.024 / $n" | bc -l)"
done
