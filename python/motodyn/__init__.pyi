import os
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import pandas as pd

from ._motodyn import ScenarioError as ScenarioError, SimulationError as SimulationError

__version__: str

# a route or a trace given as its columns
_Table = pd.DataFrame | Mapping[str, Sequence[Any]]

@dataclass
class Result:
    timeseries: pd.DataFrame
    summary: dict[str, Any]
    parameters: dict[str, Any]
    error: str | None = ...
    report: Any = ...

def run(
    preset: str | None = None,
    scenario: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    duration: float | None = None,
    surface: str | None = None,
    route: str | os.PathLike[str] | _Table | None = None,
    look_ahead: bool = False,
    to_m: float | None = None,
) -> Result: ...
def cycle(
    cycle: str | os.PathLike[str] | _Table,
    preset: str | None = None,
    scenario: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    surface: str | None = None,
    interval_s: float = 0.1,
    route: str | os.PathLike[str] | _Table | None = None,
) -> Result: ...
def advise(
    preset: str | None = None,
    scenario: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    sight_distances_m: Sequence[float] = ...,
    surface: str | None = None,
    route: str | os.PathLike[str] | _Table | None = None,
    step_m: float | None = None,
    to_m: float | None = None,
    abs: bool = False,
) -> dict[str, Any]: ...
def fit(
    params: Mapping[str, Sequence[float]],
    targets: Mapping[str, float] | None = None,
    trace: str | os.PathLike[str] | _Table | None = None,
    preset: str | None = None,
    scenario: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    duration: float | None = None,
    surface: str | None = None,
) -> dict[str, Any]: ...
def parameters(
    preset: str | None = None,
    scenario: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    set: Mapping[str, Any] | Sequence[str] | None = None,
    duration: float | None = None,
    surface: str | None = None,
) -> dict[str, Any]: ...
def presets() -> list[dict[str, Any]]: ...
def schema() -> dict[str, Any]: ...
def sweep(
    spec: str | os.PathLike[str] | Mapping[str, Any],
    client: Any = None,
    chunks: int | None = None,
    base_dir: str | os.PathLike[str] | None = None,
    progress: bool | Callable[[int, int], Any] = False,
) -> pd.DataFrame: ...
