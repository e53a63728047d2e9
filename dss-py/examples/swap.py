"""A swap of four unicycles on a circle, run from Python and plotted with matplotlib.

    python dss-py/examples/swap.py [OUT.png]

Runs the quick circle (scenarios/quick-circle-4.toml) in both modes, prints the outcome, and
draws each agent's path (dots at its start, crosses at its goal) beside its distance to the
nearest other agent over time.
"""

import os
import sys

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import dss  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIO = os.path.join(HERE, "..", "..", "scenarios", "quick-circle-4.toml")


def main(out: str) -> None:
    runs = {mode: dss.run(SCENARIO, mode=mode, seed=1) for mode in ("distributed", "centralized")}
    fig, axes = plt.subplots(2, 2, figsize=(10, 9))
    for row, (mode, r) in zip(axes, runs.items()):
        print(r)
        path, clearance = row
        goals = np.array([a["goal"][:2] for a in r.raw["resolved_scenario"]["agents"]])
        for a, traj in enumerate(r.trajectories):
            line, = path.plot(traj[:, 0], traj[:, 1], label=f"agent {a}")
            path.plot(traj[0, 0], traj[0, 1], "o", color=line.get_color())
            path.plot(goals[a, 0], goals[a, 1], "x", color=line.get_color())
        path.set_aspect("equal")
        path.set_title(f"{mode}: {r.completion_percent:.0f} % arrived")
        path.legend(fontsize=8)
        ts = r.timeseries
        for a in range(r.agents):
            rows = ts["agent"] == a
            clearance.plot(ts["tick"][rows] * r.raw["resolved_scenario"]["dt"], ts["nearest_m"][rows])
        clearance.axhline(2 * r.raw["resolved_scenario"]["agent_radius"], color="k", lw=0.8, ls="--")
        clearance.set_xlabel("time (s)")
        clearance.set_ylabel("distance to the nearest agent (m)")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "swap.png")
