#!/usr/bin/env bash
# Regenerates our Table I (docs/results.md, "Table I"; README.md): builds dss, runs `dss table` on
# the paper's four tasks (circle-30-discs, unicycle-formation-48, dubins-formation-64,
# quadcopter-formation-24) and the circle swaps (circle-8, circle-16, circle-30), every
# optimizer, both modes, both presets (paper: the method as published; method: the scenario as
# written), seeds 1-3, into results/table-i/ (a JSON per run and summary.csv), then writes the
# markdown table with scripts/table_i.py. Days of compute on a 2-core machine; not part of CI.
# Runs whose JSON exists are kept, so an interrupted run resumes where it stopped (FORCE=1 reruns
# everything).
#   scripts/table-i.sh                                  # everything
#   scripts/table-i.sh scenarios/circle-8.toml ...      # some tasks only (the table shows all)
#   SEEDS="1 2 3 4 5" MODES=distributed PRESETS=method scripts/table-i.sh
set -euo pipefail
cd "$(dirname "$0")/.."
scenarios=("$@")
if ((${#scenarios[@]} == 0)); then
  for task in circle-30-discs unicycle-formation-48 dubins-formation-64 quadcopter-formation-24 \
    circle-8 circle-16 circle-30; do
    scenarios+=("scenarios/$task.toml")
  done
fi
read -r -a seeds <<<"${SEEDS:-1 2 3}"
read -r -a modes <<<"${MODES:-distributed centralized}"
read -r -a presets <<<"${PRESETS:-paper method}"
force=()
if [[ "${FORCE:-0}" == 1 ]]; then force=(--force); fi
cargo build --release -p dss-host
target/release/dss table "${scenarios[@]}" --seeds "${seeds[@]}" --modes "${modes[@]}" \
  --presets "${presets[@]}" --optimizers tsallis cem mppi --threads 2 --out results/table-i \
  "${force[@]}"
python3 scripts/table_i.py results/table-i
