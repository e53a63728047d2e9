"""dss: distributed stochastic search for multi-agent model predictive control, from Python.

Two entry points, both running the Rust core:

- ``dss.run(scenario, **overrides) -> Result``: one swarm run of a scenario (what ``dss run``
  does), its metrics as attributes and its trajectories and telemetry as numpy arrays;
- ``dss.Mpc(system, goal, ...)``: single-agent MPC of a built-in robot model, stepped from a
  Python loop (``step(state) -> control``, ``plan()``, ``reset()``).

Errors are ``ValueError`` with the messages of the ``dss`` command line (a bad scenario names
its file, line and key).
"""

from __future__ import annotations

import csv
import io
import json
import os
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Union

import numpy as np

from . import _dss

__all__ = ["run", "Result", "Mpc", "quick_default"]

# Run options that are not scenario keys.
_RUN_OPTIONS = ("mode", "seed", "threads", "paper")


def quick_default() -> str:
    """The built-in quick default scenario (``scenarios/quick-swap-4.toml``) as TOML text."""
    return _dss.quick_default()


def _scenario_text(scenario: Union[str, os.PathLike, Mapping[str, Any], None]) -> "tuple[str, str]":
    """(name, TOML text) of a scenario given as a path, as TOML text, as a dict, or None."""
    if scenario is None:
        return "quick-swap-4 (built in)", _dss.quick_default()
    if isinstance(scenario, Mapping):
        return "<dict>", _dss.toml_of_json(json.dumps(scenario))
    text = os.fspath(scenario)
    if "\n" not in text and (text.endswith(".toml") or os.path.exists(text)):
        try:
            with open(text, encoding="utf-8") as f:
                return text, f.read()
        except OSError as e:
            raise ValueError(f"{text}: cannot read: {e}") from None
    return "<text>", text


def _key(name: str) -> str:
    """A keyword argument's scenario key: ``radio__loss`` is ``radio.loss``."""
    return name.replace("__", ".")


def run(
    scenario: Union[str, os.PathLike, Mapping[str, Any], None] = None,
    *,
    mode: str = "distributed",
    seed: int = 1,
    threads: Optional[int] = None,
    paper: bool = False,
    **overrides: Any,
) -> "Result":
    """Runs a scenario and returns its :class:`Result`.

    ``scenario`` is a path to a scenario file (TOML), TOML text, a dict of the same tables, or
    ``None`` for the built-in quick default. Every other keyword argument sets a scenario key as
    ``dss run --set`` does, checked as if written in the file, with ``__`` for the dot:
    ``ticks=100``, ``radio__loss=0.1``, ``search__optimizer="mppi"``; ``None`` removes a key.
    ``mode`` is ``"distributed"`` or ``"centralized"``; ``paper=True`` runs the method as
    published (``dss run --paper``). The result does not depend on ``threads`` (default: every
    core).
    """
    name, text = _scenario_text(scenario)
    pairs = [(_key(k), json.dumps(v)) for k, v in overrides.items()]
    if threads is None:
        threads = max(1, min(256, os.cpu_count() or 1))
    request = dict(
        src=text, name=name, overrides=pairs, mode=mode, seed=seed, threads=threads, paper=paper
    )
    results, trajectories, timeseries, residuals = _dss.run(request)
    return Result(json.loads(results), trajectories, timeseries, residuals)


def _columns(text: str) -> Dict[str, np.ndarray]:
    """A CSV text as a dict of numpy columns (float; empty cells are NaN)."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    out = {}
    for i, name in enumerate(header):
        out[name] = np.array(
            [float(r[i]) if i < len(r) and r[i] != "" else np.nan for r in body],
            dtype=float,
        )
    return out


class Result:
    """A swarm run: every key of its ``results.json`` as an attribute (``completion_percent``,
    ``inter_agent_collisions``, ``per_agent``, ``radio``, ...), plus

    - ``trajectories``: a ``(agents, ticks + 1, 3)`` array of positions (m);
    - ``timeseries``: the columns of ``timeseries.csv`` (state, control, cost, distances and
      solver status per agent and tick) as a dict of arrays;
    - ``residuals``: the columns of ``residuals.csv`` (ADMM residuals per tick and round);
    - ``raw``: the ``results.json`` dict itself.
    """

    def __init__(
        self,
        raw: Dict[str, Any],
        trajectories: Sequence[Sequence[Sequence[float]]],
        timeseries: str,
        residuals: str,
    ) -> None:
        self.raw = raw
        self.trajectories = np.asarray(trajectories, dtype=float).reshape(
            len(trajectories), -1, 3
        )
        self.timeseries = _columns(timeseries)
        self.residuals = _columns(residuals)

    def __getattr__(self, name: str) -> Any:
        raw = self.__dict__.get("raw", {})
        if name in raw:
            return raw[name]
        raise AttributeError(f"Result has no attribute {name!r} (results.json keys: {sorted(raw)})")

    def __dir__(self) -> Iterable[str]:
        return sorted(set(super().__dir__()) | set(self.raw))

    def __repr__(self) -> str:
        r = self.raw
        return (
            f"<dss.Result {r.get('scenario', '?')}: {r.get('agents')} agents, "
            f"{r.get('mode')} {r.get('optimizer')}, completion {r.get('completion_percent')} %, "
            f"collisions {r.get('inter_agent_collisions')} / {r.get('obstacle_collisions')}>"
        )


# Per-model defaults: the paper's weights, sampling spread and control bounds (Sec. IV-A), as in
# the single-agent tasks of `dss run --single` (dss-host/src/single.rs), and MPPI's temperature
# per model (its cost scale).
_FIELDS = ("q", "qf", "r", "sigma", "lower", "upper", "eta")
_QUAD_Q = [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0, 1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
_MODELS: Dict[str, "tuple[int, list, list, list, list, list, list, float]"] = {
    # system: (states, q, qf, r, sigma, lower, upper, eta)
    "unicycle": (3, [0.8, 0.8, 0.0], [10.0, 10.0, 0.0], [0.1, 0.05], [0.8, 0.8], [-1.5, -3.0], [1.5, 3.0], 2.0),
    "dubins": (4, [6.0, 6.0, 0.0, 1.0], [6.0, 6.0, 0.0, 1.0], [0.1, 0.05], [0.8, 0.8], [-3.0, -3.0], [3.0, 3.0], 10.0),
    "quadcopter": (
        12, _QUAD_Q, [100.0 * w for w in _QUAD_Q], [1.0] * 4, [2.0, 1.0, 1.0, 1.0],
        [0.0, -10.0, -10.0, -10.0], [20.0, 10.0, 10.0, 10.0], 5000.0,
    ),
}


class Mpc:
    """Single-agent MPC of a built-in model (``"unicycle"``, ``"dubins"``, ``"quadcopter"``)
    in double precision.

    ``goal`` is the goal state (a full state of the model; shorter lists are padded with
    zeros). Unset settings take the model's defaults (the paper's weights ``q``, ``qf``, ``r``,
    sampling spread ``sigma``, control bounds ``lower`` / ``upper``, MPPI temperature ``eta``;
    the control reference ``u_ref`` defaults to the model's rest control, hover for the
    quadcopter);
    ``obstacles`` are ``(x, y, radius)`` discs or ``(x, y, radius, z_min, z_max)`` cylinders.
    ``dt`` is the control period (s), ``horizon`` the planning steps (at most 60), ``samples``
    per iteration (at most 4096), ``iterations`` of the search per step, ``optimizer`` one of
    ``"tsallis"``, ``"cem"``, ``"cem-soft"``, ``"mppi"``. Each ``step`` is one control tick with
    its own noise, the same for the same seed.
    """

    def __init__(
        self,
        system: str = "unicycle",
        goal: Sequence[float] = (),
        *,
        obstacles: Sequence[Sequence[float]] = (),
        agent_radius: float = 0.1,
        dt: float = 0.02,
        horizon: int = 30,
        samples: int = 1024,
        iterations: int = 2,
        optimizer: str = "tsallis",
        seed: int = 1,
        **settings: Any,
    ) -> None:
        if system not in _MODELS:
            raise ValueError(f"system: {system!r}, expected one of {sorted(_MODELS)}")
        nx, *defaults = _MODELS[system]
        model: Dict[str, Any] = dict(zip(_FIELDS, defaults))
        unknown = set(settings) - set(model)
        if unknown:
            raise ValueError(f"unknown settings {sorted(unknown)}; known: {sorted(model)}")
        model.update({k: [float(v) for v in x] if k != "eta" else float(x) for k, x in settings.items()})
        goal = [float(v) for v in goal]
        if len(goal) > nx:
            raise ValueError(f"goal: {len(goal)} values, the {system} has {nx} states")
        model.update(
            system=system,
            goal=goal + [0.0] * (nx - len(goal)),
            obstacles=[[float(v) for v in o] for o in obstacles],
            agent_radius=float(agent_radius),
            dt=float(dt),
            horizon=int(horizon),
            samples=int(samples),
            iterations=int(iterations),
            optimizer=optimizer,
            seed=int(seed),
        )
        model.setdefault("u_ref", None)
        self.system = system
        self._mpc = _dss.Mpc(model)

    def step(self, state: Sequence[float]) -> np.ndarray:
        """Plans from the measured ``state`` and returns the control to apply now."""
        return np.asarray(self._mpc.step([float(v) for v in state]), dtype=float)

    def plan(self) -> np.ndarray:
        """The planned controls of the horizon, ``(horizon, controls)``, from the next tick."""
        return np.asarray(self._mpc.plan(), dtype=float)

    def reset(self) -> None:
        """Forgets the plan and the tick count: the controller as just built."""
        self._mpc.reset()

    def set_goal(self, goal: Sequence[float]) -> None:
        """Moves the goal (a full state); the rest of the cost is unchanged."""
        self._mpc.set_goal([float(v) for v in goal])

    @property
    def ticks(self) -> int:
        """Control ticks run since it was built or reset."""
        return self._mpc.ticks
