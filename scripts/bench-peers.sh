#!/usr/bin/env bash
# dss and its peers (../shared/peers: the same problems in NumPy) side by side in one run, with
# the ratios:
#   1. kernel: the `cargo bench -p dss-core` lines (one SS iteration, M = 1024, H = 30, f32, per
#      model, MPPI, the widest instruction set the CPU has) against numpy_mppi_unicycle.py (one
#      MPPI iteration of the unicycle, K = 1024, T = 30, float32);
#   2. swarm: a few ticks of the 8-agent circle swap at the paper's settings (scenarios/circle-8.toml
#      under `dss run --paper`: M = 1024, [ADMM, SS] = [50, 2], Tsallis, distributed) on 1 and
#      2 threads, against numpy_dss.py --scenario swap --agents 8 with the same settings, per tick.
# The peers run single-threaded (OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1) from a venv with
# NumPy (target/peers-venv, made with pip on first use). Quote ratios, not absolute times: the
# machine may be shared (the script prints the load average before and after).
#
# Usage: scripts/bench-peers.sh [--ticks N] [--peers DIR]   (defaults: 3 ticks, ../shared/peers)
set -euo pipefail
cd "$(dirname "$0")/.."

ticks=3
peers=../shared/peers
while (($#)); do
  case "$1" in
    --ticks) ticks=$2; shift 2 ;;
    --peers) peers=$2; shift 2 ;;
    *) echo "usage: scripts/bench-peers.sh [--ticks N] [--peers DIR]" >&2; exit 2 ;;
  esac
done
[[ -f $peers/numpy_mppi_unicycle.py && -f $peers/numpy_dss.py ]] ||
  { echo "no peers in $peers (numpy_mppi_unicycle.py, numpy_dss.py)" >&2; exit 1; }

target_dir="$(cargo metadata --format-version 1 --no-deps |
  python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
venv="$target_dir/peers-venv"
if ! "$venv/bin/python" -c 'import numpy' 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy
fi
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
work="$target_dir/bench-peers"
rm -rf "$work"
mkdir -p "$work"

echo "date: $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "cpu: $(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1), $(grep -c ^processor /proc/cpuinfo) cpus"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"

# The headline lines only: the filter matches no criterion benchmark.
cargo bench -q -p dss-core --bench ss -- headlines-only 2>"$work/dss-kernel.err" |
  grep '^ss-iteration' | tee "$work/dss-kernel.txt"
rate() { sed -n "s/^ss-iteration $1 f32 M=1024 H=30: \([0-9.e+]*\) sample-steps.*/\1/p" "$work/dss-kernel.txt"; }
dss_mppi="$(rate unicycle)"

"$venv/bin/python" "$peers/numpy_mppi_unicycle.py" --threads 1 >"$work/numpy-mppi.txt"
numpy_mppi="$(sed -n 's/^throughput: \([0-9.e+]*\) sample-steps.*/\1/p' "$work/numpy-mppi.txt")"
echo "numpy_mppi_unicycle.py --threads 1: $numpy_mppi sample-steps/s"

cargo build -q --release -p dss-host
sed "s/^ticks = .*/ticks = $ticks/" scenarios/circle-8.toml >"$work/circle-8-short.toml"
declare -A dss_tick
for threads in 1 2; do
  "$target_dir/release/dss" run "$work/circle-8-short.toml" --paper --threads "$threads" \
    --out "$work/dss-$threads" >/dev/null
  dss_tick[$threads]="$(python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); print("%.4f" % (r["wall_time_s"] / r["ticks"]))' \
    "$work/dss-$threads/results.json")"
  echo "dss run circle-8 --paper, $ticks ticks, $threads thread(s): ${dss_tick[$threads]} s per tick"
done

"$venv/bin/python" "$peers/numpy_dss.py" --scenario swap --agents 8 --optimizer tsallis \
  --mode distributed --samples 1024 --admm 50 --ss 2 --steps "$ticks" --seed 0 --dtype float32 \
  >"$work/numpy-dss.json"
numpy_tick="$(python3 -c 'import json, sys; print(json.loads(open(sys.argv[1]).read().splitlines()[-1])["time_per_step_s"])' \
  "$work/numpy-dss.json")"
echo "numpy_dss.py swap 8 agents, $ticks ticks: $numpy_tick s per tick"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"

ratio() { python3 -c "import sys; print(f'{float(sys.argv[1]) / float(sys.argv[2]):.1f}')" "$1" "$2"; }
echo
echo "| what | dss | NumPy peer | ratio |"
echo "|---|---|---|---|"
printf '| MPPI iteration, unicycle, M = 1024, H = 30, f32, 1 core (sample-steps/s) | %.3g | %.3g | %sx |\n' \
  "$dss_mppi" "$numpy_mppi" "$(ratio "$dss_mppi" "$numpy_mppi")"
for model in dubins quadcopter; do
  printf '| MPPI iteration, %s, 1 core (sample-steps/s) | %.3g | | |\n' "$model" "$(rate $model)"
done
for threads in 1 2; do
  printf '| 8-agent circle swap, paper settings, %s thread(s) (s per tick) | %.3f | %.3f (1 thread) | %sx |\n' \
    "$threads" "${dss_tick[$threads]}" "$numpy_tick" "$(ratio "$numpy_tick" "${dss_tick[$threads]}")"
done
