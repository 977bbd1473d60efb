"""Type stubs of the Rust extension (see motodyn/__init__.py for the documented API)."""

from typing import Any, Callable, Mapping, Sequence

__version__: str

class ScenarioError(ValueError): ...
class SimulationError(RuntimeError): ...

_RunOutput = tuple[list[str], list[list[float] | list[str]], str, str, str | None, str | None]

def run(
    preset: str | None = None,
    toml_text: str | None = None,
    table: Mapping[str, Any] | None = None,
    toml_path: str | None = None,
    set: Sequence[str] = ...,
    route_text: str | None = None,
    route_path: str | None = None,
    route_csv: bool = False,
    look_ahead: bool = False,
    to_m: float | None = None,
) -> _RunOutput: ...
def cycle(
    cycle: str,
    cycle_csv: str | None = None,
    preset: str | None = None,
    toml_text: str | None = None,
    table: Mapping[str, Any] | None = None,
    toml_path: str | None = None,
    set: Sequence[str] = ...,
    interval_s: float = 0.1,
    route_text: str | None = None,
    route_path: str | None = None,
    route_csv: bool = False,
) -> _RunOutput: ...
def advise(
    preset: str | None = None,
    toml_text: str | None = None,
    table: Mapping[str, Any] | None = None,
    toml_path: str | None = None,
    set: Sequence[str] = ...,
    sight_distances_m: Sequence[float] = ...,
    route_text: str | None = None,
    route_path: str | None = None,
    route_csv: bool = False,
    step_m: float | None = None,
    to_m: float | None = None,
    abs: bool = False,
) -> str: ...
def fit(
    params: Sequence[str],
    targets: Sequence[str] = ...,
    trace_csv: str | None = None,
    trace_name: str | None = None,
    preset: str | None = None,
    toml_text: str | None = None,
    table: Mapping[str, Any] | None = None,
    toml_path: str | None = None,
    set: Sequence[str] = ...,
) -> str: ...
def presets() -> list[tuple[str, str, list[str]]]: ...
def schema() -> str: ...
def parameters(
    preset: str | None = None,
    toml_text: str | None = None,
    table: Mapping[str, Any] | None = None,
    toml_path: str | None = None,
    set: Sequence[str] = ...,
) -> str: ...
def sweep_rows(
    spec_text: str,
    base_dir: str = ".",
    shard: int = 0,
    shards: int = 1,
    spec_path: str | None = None,
    placed: bool = True,
    progress: Callable[[int, int], Any] | None = None,
) -> tuple[list[str], list[list[str]]]: ...
def dict_toml(dict: Mapping[str, Any]) -> str: ...
def toml_value(value: Any, key: str) -> str: ...
