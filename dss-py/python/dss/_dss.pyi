"""Type stubs of the extension module `dss._dss` (dss-py/src): use the package `dss` instead."""

from typing import Any, Dict, List, Sequence, Tuple

def run(request: Dict[str, Any]) -> Tuple[str, List[List[Tuple[float, float, float]]], str, str]:
    """Runs a scenario: `request` has `src` (TOML text), `name`, `overrides` (pairs of a dotted
    key and a JSON value), `mode`, `seed`, `threads` and `paper`. Returns the text of
    results.json, the trajectories, and the text of timeseries.csv and residuals.csv."""

def toml_of_json(json: str) -> str:
    """A scenario table given as JSON, as TOML text."""

def quick_default() -> str:
    """The built-in quick default scenario, as TOML text."""

class Mpc:
    """Single-agent MPC of a built-in model with every setting given (see `dss.Mpc`)."""

    def __init__(self, settings: Dict[str, Any]) -> None: ...
    def step(self, state: Sequence[float]) -> List[float]: ...
    def plan(self) -> List[List[float]]: ...
    def reset(self) -> None: ...
    def set_goal(self, goal: Sequence[float]) -> None: ...
    @property
    def ticks(self) -> int: ...
