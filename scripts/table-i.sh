#!/usr/bin/env bash
# Reproduces our Table I (docs/results.md, "Table I"): the paper's tasks at the paper's
# settings, distributed mode, all three optimizers, seed 1, release build, 2 threads. Hours of
# compute on a 2-core machine; not part of CI. Outputs: out/table-i/<run>/results.json (and
# trajectories, pictures) and the markdown table on stdout (also out/table-i/table.md).
#   scripts/table-i.sh                      # circle-30-discs (swap 30) and Dubins formation 64
#   scripts/table-i.sh scenarios/X.toml ... # other tasks
#   MODES="distributed centralized" scripts/table-i.sh   # add the centralised rows
set -euo pipefail
cd "$(dirname "$0")/.."
scenarios=("$@")
if ((${#scenarios[@]} == 0)); then
  scenarios=(scenarios/circle-30-discs.toml scenarios/dubins-formation-64.toml)
fi
read -r -a modes <<<"${MODES:-distributed}"
cargo build --release -p dss-host
mkdir -p out/table-i
target/release/dss table "${scenarios[@]}" --modes "${modes[@]}" --threads 2 --out out/table-i \
  | tee out/table-i/table.md
