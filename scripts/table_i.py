#!/usr/bin/env python3
"""Writes our Table I from the runs of `dss table` (results/table-i/<task>/*.json) into
docs/results.md and README.md, between the lines `<!-- table-i:start -->` and
`<!-- table-i:end -->`.

One row per task x mode x optimizer x preset: the seeds run, the completion over them (mean and
min-max), the collisions (totals over the seeds), the mean trajectory cost and wall time, and the
paper's row (Table I of the paper: completion / inter-agent / obstacle collisions). Rows never run
say "not run"; the method rows of a task without method keys (where the two presets are the same
run) say so.

Run: python3 scripts/table_i.py [RESULTS_DIR]   (default results/table-i)
"""
import glob
import json
import os
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
START, END = "<!-- table-i:start -->", "<!-- table-i:end -->"
# The paper's Table I tasks in its order, then the circle swaps (no paper row).
TASKS = [
    ("circle-30-discs", "unicycle swap 30"),
    ("unicycle-formation-48", "unicycle formation 48"),
    ("dubins-formation-64", "Dubins formation 64"),
    ("quadcopter-formation-24", "quadcopter formation 24"),
    ("circle-8", None),
    ("circle-16", None),
    ("circle-30", None),
]
MODES = ["distributed", "centralized"]
OPTIMIZERS = ["tsallis", "cem", "mppi"]
PRESETS = ["paper", "method"]
# The paper's Table I: (task, mode, optimizer) -> (completion %, inter-agent, obstacle collisions).
PAPER = {
    ("circle-30-discs", "centralized", "mppi"): (3.3, 0, 0),
    ("circle-30-discs", "centralized", "cem"): (13.3, 0, 0),
    ("circle-30-discs", "centralized", "tsallis"): (13.3, 0, 0),
    ("circle-30-discs", "distributed", "mppi"): (53.3, 18, 0),
    ("circle-30-discs", "distributed", "cem"): (33.3, 0, 0),
    ("circle-30-discs", "distributed", "tsallis"): (53.3, 0, 0),
    ("unicycle-formation-48", "centralized", "mppi"): (2.08, 0, 2),
    ("unicycle-formation-48", "centralized", "cem"): (8.33, 0, 0),
    ("unicycle-formation-48", "centralized", "tsallis"): (8.33, 0, 0),
    ("unicycle-formation-48", "distributed", "mppi"): (87.5, 0, 0),
    ("unicycle-formation-48", "distributed", "cem"): (89.6, 0, 0),
    ("unicycle-formation-48", "distributed", "tsallis"): (89.6, 0, 0),
    ("dubins-formation-64", "centralized", "mppi"): (0, 0, 23),
    ("dubins-formation-64", "centralized", "cem"): (0, 0, 9),
    ("dubins-formation-64", "centralized", "tsallis"): (0, 0, 0),
    ("dubins-formation-64", "distributed", "mppi"): (95.3, 0, 0),
    ("dubins-formation-64", "distributed", "cem"): (100, 0, 0),
    ("dubins-formation-64", "distributed", "tsallis"): (100, 0, 0),
    ("quadcopter-formation-24", "centralized", "mppi"): (0, 0, 4),
    ("quadcopter-formation-24", "centralized", "cem"): (0, 0, 0),
    ("quadcopter-formation-24", "centralized", "tsallis"): (4.2, 0, 0),
    ("quadcopter-formation-24", "distributed", "mppi"): (12.5, 130, 0),
    ("quadcopter-formation-24", "distributed", "cem"): (25, 32, 0),
    ("quadcopter-formation-24", "distributed", "tsallis"): (25, 6, 0),
}


def load(results):
    """Every run's JSON under results/<task>/, keyed by (task, mode, optimizer, preset)."""
    runs = {}
    for path in sorted(glob.glob(os.path.join(results, "*", "*.json"))):
        with open(path) as f:
            r = json.load(f)
        key = (r["scenario"], r["mode"], r["optimizer"], r["settings"]["preset"])
        runs.setdefault(key, []).append(r)
    return runs


def number(x, digits=1):
    return f"{x:,.{digits}f}"


def measured(rs):
    """The measured cells of a row: seeds, completion, collisions, cost, wall time."""
    rs = sorted(rs, key=lambda r: r["seed"])
    completion = [r["completion_percent"] for r in rs]
    mean = sum(completion) / len(completion)
    spread = f"{number(min(completion))}-{number(max(completion))}" if len(rs) > 1 else ""
    return [
        ", ".join(str(r["seed"]) for r in rs),
        f"{number(mean)} ({spread})" if spread else number(mean),
        str(sum(r["inter_agent_collisions"] for r in rs)),
        str(sum(r["obstacle_collisions"] for r in rs)),
        number(sum(r["trajectory_cost"] for r in rs) / len(rs), 0),
        number(sum(r["wall_time_s"] for r in rs) / len(rs), 0),
    ]


def paper_cell(task, mode, optimizer):
    p = PAPER.get((task, mode, optimizer))
    return "—" if p is None else f"{p[0]:g} / {p[1]} / {p[2]}"


def rows(runs):
    names = dict(TASKS)
    tasks = [t for t, _ in TASKS] + sorted({k[0] for k in runs} - set(names))
    out = []
    for task in tasks:
        of_task = [r for k, rs in runs.items() if k[0] == task for r in rs]
        no_method_keys = bool(of_task) and not any(r["settings"]["method_keys"] for r in of_task)
        label = f"`{task}`" + (f" ({names[task]})" if names.get(task) else "")
        for mode in MODES:
            for optimizer in OPTIMIZERS:
                for preset in PRESETS:
                    rs = runs.get((task, mode, optimizer, preset))
                    if rs:
                        cells = measured(rs)
                    elif preset == "method" and no_method_keys:
                        cells = ["the paper row: the task has no method keys"] + [""] * 5
                    else:
                        cells = ["not run"] + [""] * 5
                    out.append([label, mode, optimizer, preset] + cells + [paper_cell(task, mode, optimizer)])
    return out


def markdown(runs, results, ran_only=False):
    """The table; with `ran_only` (the README's) only the rows with runs, and a pointer to the
    full table in docs/results.md."""
    n = sum(len(rs) for rs in runs.values())
    head = ["task", "mode", "optimizer", "preset", "seeds", "completion % mean (min-max)",
            "inter-agent coll. (total)", "obstacle coll. (total)", "trajectory cost (mean)",
            "wall time s (mean)", "paper: completion / inter / obstacle"]
    lines = [
        f"Generated by `scripts/table_i.py` from the {n} runs in `{results}/` (`dss table`). "
        "Presets: `paper` is the method as published (`--paper`), `method` the scenario as "
        "written; collisions are totals over the seeds run.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    table = rows(runs)
    if ran_only:
        table = [r for r in table if r[4] != "not run"]
        lines[0] += (" Only the rows with runs; every row, also those not yet run, is in "
                     "[docs/results.md](docs/results.md#table-i).")
    lines += ["| " + " | ".join(r) + " |" for r in table]
    return "\n".join(lines) + "\n"


def splice(path, table):
    with open(path) as f:
        text = f.read()
    if START not in text or END not in text:
        sys.exit(f"{path}: no {START} ... {END} markers")
    before, rest = text.split(START, 1)
    _, after = rest.split(END, 1)
    with open(path, "w") as f:
        f.write(before + START + "\n" + table + END + after)


def main():
    results = sys.argv[1] if len(sys.argv) > 1 else "results/table-i"
    shown = os.path.relpath(os.path.abspath(results), os.path.abspath(ROOT))
    runs = load(results)
    table = markdown(runs, shown)
    splice(os.path.join(ROOT, "docs/results.md"), table)
    splice(os.path.join(ROOT, "README.md"), markdown(runs, shown, ran_only=True))
    print(table, end="")


if __name__ == "__main__":
    main()
