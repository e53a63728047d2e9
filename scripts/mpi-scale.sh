#!/usr/bin/env bash
# Scale of the MPI transport (issue 19, docs/mpi.md): a field of 8-unicycle circle swaps,
# generated here, run by `dss run --mpi` on 1, 2 and 4 ranks, and 10,000 agents for a few ticks.
# Every rank runs one worker thread (--threads 1), so ranks are the only parallelism.
# Writes results/mpi-scale/<run>/ (results.json, mpi-ranks.json; the other outputs are deleted),
# the generated scenario results/mpi-scale/field-<agents>.toml and the table
# results/mpi-scale/scale.md. Usage: scripts/mpi-scale.sh [agents ticks ranks...] (default
# 1024 8 1 2 4), e.g. scripts/mpi-scale.sh 10000 2 2 for the large run.
# Needs `cargo build -p dss-host --release --features mpi` and Open MPI's mpirun.
set -euo pipefail
cd "$(dirname "$0")/.."
agents="${1:-1024}"
ticks="${2:-8}"
shift $(($# > 2 ? 2 : $#))
ranks=("$@")
((${#ranks[@]})) || ranks=(1 2 4)
dss=target/release/dss
out=results/mpi-scale
mkdir -p "$out"
scenario="$out/field-$agents.toml"

# Circles of 8 on a square grid 6 m apart (radius 1.5 m), each agent swapping to its antipode;
# the radio reaches 4 m, so an agent hears its own circle and the edges of the next ones. The
# rest is quick-circle-8's settings.
python3 - "$agents" "$scenario" <<'PY'
import math, sys
agents, path = int(sys.argv[1]), sys.argv[2]
circles = math.ceil(agents / 8)
side = math.ceil(math.sqrt(circles))
head = open("scenarios/quick-circle-8.toml").read().split("[[agents]]")[0]
head = head.replace('name = "quick-circle-8"', f'name = "field-{agents}"')
lines = [l for l in head.splitlines() if not l.startswith("#")]
lines.insert(0, f"# {agents} unicycles: circles of 8 (1.5 m) on a {side}-wide grid 6 m apart (scripts/mpi-scale.sh)")
lines.append("\n[radio]\nrange = 4.0\n")
out = "\n".join(lines)
for i in range(agents):
    c, k = divmod(i, 8)
    cx, cy = 6.0 * (c % side), 6.0 * (c // side)
    a = 2 * math.pi * k / 8
    x, y = 1.5 * math.cos(a), 1.5 * math.sin(a)
    out += f"\n[[agents]]\nstart = [{cx + x:.4f}, {cy + y:.4f}, {a - math.pi:.4f}]\ngoal = [{cx - x:.4f}, {cy - y:.4f}, {a - math.pi:.4f}]\n"
open(path, "w").write(out)
PY

for np in "${ranks[@]}"; do
  dir="$out/n$agents-t$ticks-np$np"
  echo "== $agents agents, $ticks ticks, $np ranks"
  /usr/bin/time -f "elapsed %e s" mpirun --allow-run-as-root --oversubscribe -np "$np" \
    "$dss" run "$scenario" --mpi --threads 1 --ticks "$ticks" --out "$dir" 2>&1 |
    grep -E '^(rank|elapsed|completion|radio)'
  # Kept: results.json and mpi-ranks.json (the pictures and telemetry of a few ticks are not
  # what this measures).
  find "$dir" -type f ! -name results.json ! -name mpi-ranks.json -delete
done

python3 - "$out" <<'PY'
import glob, json, os, re, sys
out = sys.argv[1]
def outcome(d):
    r = json.load(open(f"{d}/results.json"))
    for k in ("wall_time_s", "git_commit", "threads"):
        r.pop(k, None)
    return r
runs = []
for d in glob.glob(f"{out}/n*-t*-np*"):
    n, t, np_ = map(int, re.search(r"n(\d+)-t(\d+)-np(\d+)$", d).groups())
    runs.append((n, t, np_, d))
rows = []
for n, t, np_, d in sorted(runs):
    r = json.load(open(f"{d}/mpi-ranks.json"))
    res = json.load(open(f"{d}/results.json"))
    ranks = r["per_rank"]
    one = next((d1 for n1, t1, p1, d1 in runs if (n1, t1, p1) == (n, t, 1)), None)
    same = "-" if one is None or one == d else ("yes" if outcome(one) == outcome(d) else "NO")
    sent = [p["bytes_sent"] for p in ranks]
    rows.append((n, np_, t, res["wall_time_s"] / t,
                 max(p.get("cpu_s", 0) for p in ranks) / t,
                 sum(p.get("cpu_s", 0) for p in ranks) / t,
                 max(p["exchanges"] for p in ranks) / t,
                 max(sent) / t / 1e6, (sum(sent) - min(sent)) / t / 1e6,
                 max(p["peak_rss_kib"] for p in ranks) / 1024,
                 res["radio"]["messages_sent"] / t, same))
with open(f"{out}/scale.md", "w") as f:
    f.write("| agents | ranks | ticks | wall s per tick | CPU s per tick, busiest rank | CPU s per tick, all ranks | exchanges per tick | MB sent per tick, a rank | MB received per tick, most of a rank | peak RSS per rank (MiB) | radio messages per tick | result = 1 rank |\n")
    f.write("|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    for row in rows:
        f.write("| {} | {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.0f} | {:.2f} | {:.2f} | {:.1f} | {:.0f} | {} |\n".format(*row))
print(open(f"{out}/scale.md").read())
PY
