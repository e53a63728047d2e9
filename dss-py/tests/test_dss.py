"""Tests of the Python package: swarm runs, their outputs as arrays, errors, single-agent MPC."""

import math
import os

import numpy as np
import pytest

import dss

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
QUICK_CIRCLE = os.path.join(ROOT, "scenarios", "quick-circle-4.toml")


@pytest.fixture(scope="module")
def short_run():
    return dss.run(QUICK_CIRCLE, ticks=30, seed=2, threads=1)


def test_a_run_has_its_metrics_as_attributes_and_its_trajectories_as_an_array(short_run):
    r = short_run
    assert r.agents == 4 and r.ticks == 30 and r.mode == "distributed"
    assert r.trajectories.shape == (4, 31, 3)
    # The first row is the start of each agent, as written in the scenario.
    starts = [a["start"][:2] for a in r.raw["resolved_scenario"]["agents"]]
    assert np.allclose(r.trajectories[:, 0, :2], starts, atol=1e-6)
    assert len(r.per_agent) == 4 and 0.0 <= r.completion_percent <= 100.0
    assert r.inbox["accepted"] > 0
    # Telemetry: a row per agent and tick; its state is the one after the tick's step, the
    # trajectory's position at the next tick.
    ts = r.timeseries
    assert len(ts["agent"]) == 4 * 30
    rows = (ts["agent"] == 1) & (ts["tick"] == 10)
    assert np.allclose(ts["px_m"][rows], r.trajectories[1, 11, 0], atol=1e-5)
    assert "round" in r.residuals or len(r.residuals) > 0
    assert "completion" in repr(r)
    with pytest.raises(AttributeError):
        r.no_such_metric


def test_runs_repeat_bit_for_bit_whatever_the_thread_count(short_run):
    again = dss.run(QUICK_CIRCLE, ticks=30, seed=2, threads=2)
    assert np.array_equal(again.trajectories, short_run.trajectories)
    other_seed = dss.run(QUICK_CIRCLE, ticks=30, seed=3, threads=1)
    assert not np.array_equal(other_seed.trajectories, short_run.trajectories)


def test_the_scenario_as_a_dict_or_as_text_is_the_same_run(short_run):
    with open(QUICK_CIRCLE, encoding="utf-8") as f:
        text = f.read()
    by_text = dss.run(text, ticks=30, seed=2, threads=1)
    assert np.array_equal(by_text.trajectories, short_run.trajectories)
    table = short_run.raw["resolved_scenario"]
    by_dict = dss.run(table, seed=2, threads=1)
    assert np.array_equal(by_dict.trajectories, short_run.trajectories)


def test_overrides_are_scenario_keys_with_double_underscores_for_dots():
    r = dss.run(None, ticks=5, radio__loss=0.5, seed=1, threads=1)
    assert r.ticks == 5 and r.radio["lost"] > 0
    assert r.raw["resolved_scenario"]["radio"]["loss"] == 0.5
    c = dss.run(None, ticks=3, mode="centralized", threads=1)
    assert c.mode == "centralized" and c.inbox is None


def test_bad_input_raises_value_error_with_the_cli_message():
    with pytest.raises(ValueError, match="radio.loss"):
        dss.run(None, radio__loss=1.5)
    with pytest.raises(ValueError, match="nosuchkey"):
        dss.run(None, nosuchkey=1)
    with pytest.raises(ValueError, match="mode"):
        dss.run(None, mode="sideways")
    with pytest.raises(ValueError, match="threads"):
        dss.run(None, threads=0)
    with pytest.raises(ValueError, match="cannot read"):
        dss.run("/no/such/file.toml")
    with pytest.raises(ValueError):
        dss.run("this is not = [toml")


def unicycle_step(x, u, dt=0.02):
    return [
        x[0] + dt * u[0] * math.cos(x[2]),
        x[1] + dt * u[0] * math.sin(x[2]),
        x[2] + dt * u[1],
    ]


def test_a_unicycle_mpc_drives_around_a_disc_to_its_goal():
    mpc = dss.Mpc("unicycle", goal=[3.0, 0.0], obstacles=[(1.5, 0.05, 0.4)], samples=256, iterations=3)
    x = [0.0, 0.0, 0.0]
    closest = math.inf
    for _ in range(300):
        u = mpc.step(x)
        assert u.shape == (2,) and abs(u[0]) <= 1.5 + 1e-9 and abs(u[1]) <= 3.0 + 1e-9
        x = unicycle_step(x, u)
        closest = min(closest, math.hypot(x[0] - 1.5, x[1] - 0.05) - 0.4 - 0.1)
    assert math.hypot(x[0] - 3.0, x[1]) < 0.1, x
    assert closest > 0.0, closest
    assert mpc.ticks == 300
    assert mpc.plan().shape == (30, 2)


def test_mpc_is_replayable_and_reset_starts_over():
    a = dss.Mpc("dubins", goal=[1.0, 0.5], samples=128, seed=4)
    first = [a.step([0.0, 0.0, 0.0, 0.0]) for _ in range(3)]
    a.reset()
    assert a.ticks == 0
    again = [a.step([0.0, 0.0, 0.0, 0.0]) for _ in range(3)]
    assert all(np.array_equal(p, q) for p, q in zip(first, again))
    a.set_goal([2.0, 0.0, 0.0, 0.0])
    assert a.step([0.0, 0.0, 0.0, 0.0]).shape == (2,)
    q = dss.Mpc("quadcopter", goal=[1.0, 0.0, 1.0], samples=64, horizon=10)
    assert q.step([0.0, 0.0, 1.0] + [0.0] * 9).shape == (4,)


def test_bad_mpc_settings_raise_value_error():
    with pytest.raises(ValueError, match="system"):
        dss.Mpc("hovercraft")
    with pytest.raises(ValueError, match="goal"):
        dss.Mpc("unicycle", goal=[1, 2, 3, 4])
    with pytest.raises(ValueError, match="unknown settings"):
        dss.Mpc("unicycle", gains=[1, 2])
    with pytest.raises(ValueError, match="sigma"):
        dss.Mpc("unicycle", sigma=[1.0])
    with pytest.raises(ValueError):
        dss.Mpc("unicycle", samples=0)
    with pytest.raises(ValueError, match="horizon"):
        dss.Mpc("unicycle", horizon=500)
    with pytest.raises(ValueError, match="obstacle"):
        dss.Mpc("unicycle", obstacles=[(1.0, 2.0)])
    m = dss.Mpc("unicycle", goal=[1.0, 0.0])
    with pytest.raises(ValueError, match="state"):
        m.step([0.0, 0.0])
    with pytest.raises(ValueError):
        m.step([float("nan"), 0.0, 0.0])


def test_the_example_runs_and_draws_its_picture(tmp_path):
    import subprocess
    import sys

    pytest.importorskip("matplotlib")
    out = tmp_path / "swap.png"
    example = os.path.join(ROOT, "dss-py", "examples", "swap.py")
    done = subprocess.run(
        [sys.executable, example, str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert "distributed" in done.stdout and "centralized" in done.stdout
    assert out.stat().st_size > 10_000
