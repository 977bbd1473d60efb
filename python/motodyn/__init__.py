"""motodyn: longitudinal dynamics of motorcycles (ICE and electric) on any road.

The simulation is motodyn's Rust library; this package calls it in-process (no CLI, no
files) and returns pandas DataFrames and dicts. Units are in the column and key names, as in
the CLI's ``timeseries.csv`` and ``summary.json``.

    >>> import motodyn
    >>> r = motodyn.run(preset="paper-icem")
    >>> r.summary["final_speed_km_per_h"]          # doctest: +SKIP
    >>> r.timeseries[["time_s", "speed_km_per_h"]]  # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import numbers
import os
import re
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import pandas as pd

from . import _motodyn
from ._motodyn import ScenarioError, SimulationError, __version__

__all__ = [
    "Result",
    "ScenarioError",
    "SimulationError",
    "advise",
    "cycle",
    "fit",
    "parameters",
    "presets",
    "run",
    "schema",
    "sweep",
    "__version__",
]


@dataclass
class Result:
    """A finished run.

    Attributes:
        timeseries: one row per output step, the columns of ``timeseries.csv`` (units in the
            names, e.g. ``speed_km_per_h``); a copy of the rows, built column by column.
        summary: the run's summary, as in ``summary.json`` (speeds, slips, settle times, the
            energy ledger, lift-off and slide events, solver work).
        parameters: every parameter of the run with its run options (as ``parameters.toml``).
        error: ``None``, or the message of a run the solver could not finish (then the rows
            and the summary go up to where it stopped, and ``summary["complete"]`` is False).
        report: a drive cycle's report (band, excursions and their causes, energy per km, as
            ``following`` in the CLI's ``summary.json``), a look-ahead ride's plan (each
            stretch's speed and what set it), or ``None``.
    """

    timeseries: pd.DataFrame
    summary: dict[str, Any]
    parameters: dict[str, Any]
    error: str | None = field(default=None)
    report: Any = field(default=None)


def _overrides(set: Mapping[str, Any] | Iterable[str] | None, duration: float | None,
               surface: str | None) -> list[str]:
    """``--set`` overrides as ``KEY=VALUE`` texts (values written as TOML)."""
    out: list[str] = []
    if surface is not None:
        out.append(f"surface={json.dumps(surface)}")
    if duration is not None:
        out.append(f"run.duration_s={float(duration)!r}")
    if set is None:
        return out
    if isinstance(set, Mapping):
        for key, value in set.items():
            out.append(f"{key}={_motodyn.toml_value(value, str(key))}")
    else:
        out.extend(str(s) for s in set)
    return out


def _scenario_args(scenario: str | os.PathLike | Mapping[str, Any] | None) -> dict[str, str]:
    if scenario is None:
        return {}
    if isinstance(scenario, Mapping):
        return {"table": scenario}
    if not isinstance(scenario, (str, os.PathLike)):
        raise ScenarioError(f"scenario = {scenario!r:.80}: expected a scenario file (a path) or a dict "
                            "of its keys")
    path = Path(scenario)
    try:
        return {"toml_text": path.read_text(encoding="utf-8"), "toml_path": str(path)}
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{path}: not UTF-8 text (invalid byte at offset {e.start}); scenario files are UTF-8 TOML") from None


def _result(out) -> Result:
    columns, data, summary, parameters, error, report = out
    frame = pd.DataFrame({name: col for name, col in zip(columns, data)}, columns=columns)
    return Result(frame, json.loads(summary), tomllib.loads(parameters), error,
                  None if report is None else json.loads(report))


def _read(path: str | os.PathLike, what: str) -> str:
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"{p}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{p}: not UTF-8 text (invalid byte at offset {e.start}); {what}") from None


def run(preset: str | None = None,
        scenario: str | os.PathLike | Mapping[str, Any] | None = None,
        set: Mapping[str, Any] | Sequence[str] | None = None,
        duration: float | None = None,
        surface: str | None = None,
        route: str | os.PathLike | pd.DataFrame | Mapping[str, Sequence[Any]] | None = None,
        look_ahead: bool = False,
        to_m: float | None = None) -> Result:
    """Run a preset or a scenario, as ``motodyn run`` does.

    Args:
        preset: a built-in preset (see :func:`presets`), used when no scenario is given.
        scenario: a scenario file (path) or a dict of the same keys (``{"format": 2,
            "preset": "paper-em", "body": {"mass_kg": 200}}``).
        set: overrides by dotted key, ``{"body.mass_kg": 200}`` or ``["body.mass_kg=200"]``.
        duration: simulated time, s (``run.duration_s``).
        surface: ``dry``, ``wet``, ``snow`` or ``ice``.
        route: a route file (``.csv``, or TOML with ``[[route.segment]]``), as ``--route``,
            or its columns (``distance_m``, ``surface``, …) as a DataFrame or a dict of
            sequences (a problem names its row from 0: ``route row 1: surface = "lava": …``).
        look_ahead: the look-ahead rider rides the route (``--look-ahead``); ``report`` is his
            plan.
        to_m: where the look-ahead ride ends, m (default: 100 m past the last segment's start).

    Raises:
        ScenarioError: a key, a value or a combination motodyn refuses (the message names
            the key, the value and what is accepted).
        KeyboardInterrupt: Ctrl-C while it runs (seen at the next output row).
    """
    kw, table = _route_args(route)
    try:
        return _result(_motodyn.run(preset=preset, set=_overrides(set, duration, surface),
                                    look_ahead=look_ahead, to_m=to_m, **kw,
                                    **_scenario_args(scenario)))
    except ScenarioError as e:
        if table:
            raise _by_row(e, "route") from None
        raise


_TRACE_COLUMNS = ("time_s", "speed_km_per_h", "grade_percent")
_ROUTE_COLUMNS = ("distance_m", "surface", "grade_percent", "elevation_m", "friction_scale",
                  "curve_radius_m", "speed_limit_km_per_h")


def _table_csv(what: str, table: Any, accepted: Sequence[str], required: Sequence[str],
               nan_is_empty: bool = False) -> str:
    """A table given as a DataFrame or a mapping of columns, as the CSV text of the file it
    stands for (a trace, a route): the ``accepted`` columns in their order, every number written
    exactly (``repr``), ``None`` as an empty cell, and NaN too when ``nan_is_empty`` (a route's
    empty cell is a straight or no limit, and NaN is how pandas reads one)."""
    if isinstance(table, pd.DataFrame):
        columns = {str(c): table[c].tolist() for c in table.columns}
    else:
        columns = {str(k): list(v) for k, v in table.items()}
    unknown = [c for c in columns if c not in accepted]
    if unknown:
        raise ScenarioError(f"{what}: column {unknown[0]!r}: expected columns among "
                            f"{', '.join(accepted)}")
    names = [c for c in accepted if c in columns]
    if any(c not in columns for c in required):
        raise ScenarioError(f"{what}: columns {', '.join(names) or 'none'}: expected "
                            f"{' and '.join(required)} (and optionally the others of "
                            f"{', '.join(accepted)})")
    lengths = {len(columns[c]) for c in names}
    if len(lengths) != 1:
        raise ScenarioError(f"{what}: columns of " + ", ".join(
            f"{c} {len(columns[c])}" for c in names) + " values: expected as many in each")

    def cell(x: Any) -> str:
        if x is None or (nan_is_empty and isinstance(x, float) and math.isnan(x)):
            return ""
        if isinstance(x, numbers.Real) and not isinstance(x, bool):
            return repr(float(x))
        return '"' + str(x).replace('"', '""') + '"'

    rows = [",".join(names)]
    rows += [",".join(cell(columns[c][i]) for c in names) for i in range(lengths.pop())]
    return "\n".join(rows) + "\n"


def _by_row(e: ScenarioError, what: str) -> ScenarioError:
    """``e`` of the CSV text `_table_csv` made, its ``what:LINE:COLUMN:`` places written as the
    table's rows from 0 (line L is row L - 2, after the header)."""
    return ScenarioError(re.sub(rf"^{what}:(\d+):\d+:",
                                lambda m: f"{what} row {int(m.group(1)) - 2}:", str(e),
                                flags=re.M))


def _route_args(route: Any) -> tuple[dict[str, Any], bool]:
    """The Rust side's route arguments for ``route=`` (a file, or a table of its columns), and
    whether it was a table (whose problems are then named by row)."""
    if route is None:
        return {}, False
    if isinstance(route, (pd.DataFrame, Mapping)):
        text = _table_csv("route", route, _ROUTE_COLUMNS, _ROUTE_COLUMNS[:2], nan_is_empty=True)
        return {"route_text": text, "route_csv": True, "route_path": "route"}, True
    return {"route_text": _read(route, "route files are UTF-8 CSV or TOML"),
            "route_csv": str(route).lower().endswith(".csv"), "route_path": str(route)}, False


def cycle(cycle: str | os.PathLike | pd.DataFrame | Mapping[str, Sequence[float]],
          preset: str | None = None,
          scenario: str | os.PathLike | Mapping[str, Any] | None = None,
          set: Mapping[str, Any] | Sequence[str] | None = None,
          surface: str | None = None,
          interval_s: float = 0.1,
          route: str | os.PathLike | pd.DataFrame | Mapping[str, Sequence[Any]] | None = None
          ) -> Result:
    """Ride a drive cycle with the speed follower, as ``motodyn cycle`` does.

    Args:
        cycle: a built-in cycle (``wmtc-part1``, ``wmtc-part2``, ``wmtc-part3``), a CSV file
            with ``time_s``, ``speed_km_per_h`` and optionally ``grade_percent``, or those
            columns as a DataFrame or a dict of sequences (the trace is then named ``cycle``,
            and a problem names its row from 0: ``cycle row 2: time_s = 1: …``).
        interval_s: interval of the rows, s.
        route: the road the cycle is ridden on, as :func:`run` takes it (a CSV or TOML file,
            or its columns as a DataFrame or a dict), as ``cycle --route`` rides it; not with
            a trace that has a ``grade_percent`` column.

    ``report`` holds the cycle report: rows outside the band, excursions and their causes,
    energy per km. Ctrl-C stops it (``KeyboardInterrupt``).
    """
    kw, route_table = _route_args(route)
    if isinstance(cycle, (pd.DataFrame, Mapping)):
        name, text, table = "cycle", _table_csv("cycle", cycle, _TRACE_COLUMNS,
                                                _TRACE_COLUMNS[:2]), True
    else:
        name, text, table = str(cycle), None, False
        if Path(name).suffix.lower() == ".csv" or Path(name).exists():
            text = _read(cycle, "cycle files are UTF-8 CSV")
    try:
        return _result(_motodyn.cycle(name, cycle_csv=text, preset=preset,
                                      set=_overrides(set, None, surface), interval_s=interval_s,
                                      **kw, **_scenario_args(scenario)))
    except ScenarioError as e:
        if table:
            e = _by_row(e, "cycle")
        if route_table:
            e = _by_row(e, "route")
        if table or route_table:
            raise e from None
        raise


def advise(preset: str | None = None,
           scenario: str | os.PathLike | Mapping[str, Any] | None = None,
           set: Mapping[str, Any] | Sequence[str] | None = None,
           sight_distances_m: Sequence[float] = (50.0, 100.0, 150.0),
           surface: str | None = None,
           route: str | os.PathLike | pd.DataFrame | Mapping[str, Sequence[Any]] | None = None,
           step_m: float | None = None,
           to_m: float | None = None,
           abs: bool = False) -> dict[str, Any]:
    """The suitable-speed advice of ``motodyn advise`` (as ``advice.json``): per surface the
    study's metric, acceleration times, stops with and without ABS, and the highest speed that
    stops within each sight distance.

    With ``route`` (a file or its columns as a DataFrame, as :func:`run` takes it), the advice
    along the route, as ``advise --route`` gives it (``route_advice.json``): at every ``step_m``
    (default 25 m) up to ``to_m`` (default: 100 m past the last segment's start) and just after each segment
    start, the suitable speed and what sets it; ``abs`` brakes with ABS. A scenario with
    ``[[route.segment]]`` tables is advised along its own route without ``route``. Ctrl-C stops
    it (``KeyboardInterrupt``, seen between its simulated stops)."""
    kw, table = _route_args(route)
    try:
        text = _motodyn.advise(preset=preset, set=_overrides(set, None, surface),
                               sight_distances_m=[float(d) for d in sight_distances_m],
                               step_m=None if step_m is None else float(step_m),
                               to_m=None if to_m is None else float(to_m),
                               abs=bool(abs), **kw, **_scenario_args(scenario))
    except ScenarioError as e:
        if table:
            raise _by_row(e, "route") from None
        raise
    return json.loads(text)


def fit(params: Mapping[str, Sequence[float]],
        targets: Mapping[str, float] | None = None,
        trace: str | os.PathLike | pd.DataFrame | Mapping[str, Sequence[float]] | None = None,
        preset: str | None = None,
        scenario: str | os.PathLike | Mapping[str, Any] | None = None,
        set: Mapping[str, Any] | Sequence[str] | None = None,
        duration: float | None = None,
        surface: str | None = None) -> dict[str, Any]:
    """Calibrate scenario parameters to targets, as ``motodyn fit`` does; returns what it
    writes to ``fit.json``.

    Args:
        params: each parameter to fit and its bounds, ``{"body.mass_kg": (60, 200)}`` or with a
            start, ``(60, 200, 100)``.
        targets: summary values to meet, ``{"final_speed_km_per_h": 74.77}``.
        trace: a measured speed trace to follow: a CSV file or a DataFrame (or a dict) with the
            columns ``time_s`` and ``speed_km_per_h``.

    The result's ``values`` are the fitted parameters, ``residuals`` each target's model and
    target values, ``converged`` whether every target is met within ``tolerance_relative``;
    ``failure`` says in words why not (``None`` when it converged). Ctrl-C stops it
    (``KeyboardInterrupt``).
    """
    param_texts = []
    for key, bounds in params.items():
        try:
            values = [float(b) for b in bounds]
        except (TypeError, ValueError):
            values = []
        if len(values) not in (2, 3):
            raise ScenarioError(f"params: {key} = {bounds!r}: expected (LO, HI) or "
                                "(LO, HI, START), numbers")
        param_texts.append(f"{key}=" + ":".join(repr(v) for v in values))
    target_texts = []
    for key, value in (targets or {}).items():
        try:
            target_texts.append(f"{key}={float(value)!r}")
        except (TypeError, ValueError):
            raise ScenarioError(f"targets: {key} = {value!r}: expected a number") from None
    trace_kw: dict[str, Any] = {}
    if isinstance(trace, (pd.DataFrame, Mapping)):
        trace_kw = {"trace_csv": _table_csv("trace", trace, _TRACE_COLUMNS[:2],
                                            _TRACE_COLUMNS[:2]), "trace_name": "trace"}
    elif trace is not None:
        trace_kw = {"trace_csv": _read(trace, "trace files are UTF-8 CSV with the columns "
                                              "time_s and speed_km_per_h"),
                    "trace_name": str(trace)}
    try:
        text = _motodyn.fit(param_texts, targets=target_texts, preset=preset,
                            set=_overrides(set, duration, surface), **trace_kw,
                            **_scenario_args(scenario))
    except ScenarioError as e:
        if isinstance(trace, (pd.DataFrame, Mapping)):
            raise _by_row(e, "trace") from None
        raise
    return json.loads(text)


def presets() -> list[dict[str, Any]]:
    """The built-in presets: ``[{"name": ..., "description": ..., "sources": [...]}, ...]``.

    ``sources`` are the citation lines of the preset file's header and its published-performance
    paragraph, as ``motodyn presets`` prints them."""
    return [{"name": n, "description": d, "sources": list(src)}
            for n, d, src in _motodyn.presets()]


def parameters(preset: str | None = None,
               scenario: str | os.PathLike | Mapping[str, Any] | None = None,
               set: Mapping[str, Any] | Sequence[str] | None = None,
               duration: float | None = None,
               surface: str | None = None) -> dict[str, Any]:
    """Every parameter of a preset or a scenario, with its overrides and run options, as a
    dict: what :func:`run` would simulate (its ``Result.parameters``) and the CLI writes to
    ``parameters.toml``, checked the same way (a bad key or value raises
    :class:`ScenarioError`), without running it."""
    text = _motodyn.parameters(preset=preset, set=_overrides(set, duration, surface),
                               **_scenario_args(scenario))
    return tomllib.loads(text)


def schema() -> dict[str, Any]:
    """The JSON Schema of scenario files (``motodyn schema``)."""
    return json.loads(_motodyn.schema())


def _frame(header: list[str], rows: list[list[str]]) -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=header)
    for c in frame.columns:
        if c == "status":
            continue
        converted = pd.to_numeric(frame[c], errors="coerce")
        # a column of numbers (empty cells: NaN) becomes numeric; words stay words
        if converted.notna().sum() == (frame[c] != "").sum():
            frame[c] = converted
    return frame


def _shard(spec_text: str, base_dir: str, shard: int, shards: int, spec_path: str | None = None,
           placed: bool = True, progress: Any = None):
    return _motodyn.sweep_rows(spec_text, base_dir, shard, shards, spec_path, placed, progress)


def _progress_line(done: int, total: int) -> None:
    """``progress=True`` of :func:`sweep`: one line on stderr, rewritten in place."""
    sys.stderr.write(f"\rmotodyn sweep: {done} of {total} cases ({100 * done // total} %)")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def sweep(spec: str | os.PathLike | Mapping[str, Any], client: Any = None,
          chunks: int | None = None,
          base_dir: str | os.PathLike | None = None,
          progress: bool | Callable[[int, int], Any] = False) -> pd.DataFrame:
    """Run a sweep file (as ``motodyn sweep``) and return one row per case, sorted by case.

    Without ``client`` the cases run here on all cores. Given a ``dask.distributed.Client``,
    they are split into ``chunks`` shards (default: twice the workers' threads) that the
    workers run (each shard on all of its worker's cores), gathered into one DataFrame equal
    to the local sweep row for row.

    Args:
        spec: a sweep file (path), the TOML text of one, or a dict of its keys (``{"format": 1,
            "base": {"preset": "naked-650"}, "axes": {"body.mass_kg": np.linspace(200, 300,
            11)}}``; values as in a scenario dict).
        client: a ``dask.distributed.Client`` (None: run locally).
        chunks: number of shards for the cluster.
        base_dir: where base scenarios named by path are read (default: the spec file's folder,
            or the working directory for TOML text).
        progress: ``True`` for a line on stderr, or a callable ``progress(done, total)`` (e.g.
            a tqdm bar's update), called on this thread every 50 ms that the count rose, last
            with ``done == total``; an exception it raises stops the sweep. A local sweep only: on a cluster, Dask's dashboard or
            ``distributed.progress`` shows the shards.

    A local sweep stops on Ctrl-C (``KeyboardInterrupt``) within a few cases.
    """
    table = isinstance(spec, Mapping)
    path = Path(spec) if not (table or isinstance(spec, str) and "\n" in spec) else None
    if table:
        text = _motodyn.dict_toml(spec)
        base = str(base_dir if base_dir is not None else Path.cwd())
    elif path is not None:
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError(f"{path}: cannot read: {e.strerror or e}") from None
        base = str(base_dir if base_dir is not None else path.parent)
    else:
        text = str(spec)
        base = str(base_dir if base_dir is not None else Path.cwd())
    name = "sweep dict" if table else None if path is None else str(path)
    report = _progress_line if progress is True else progress or None
    if report is not None and not callable(report):
        raise ScenarioError(f"progress = {progress!r}: expected True or a callable "
                            "progress(done, total)")
    if client is None:
        header, rows = _shard(text, base, 0, 1, name, not table, report)
        return _frame(header, rows)
    if report is not None:
        raise ScenarioError("progress: a local sweep's only; on a cluster, Dask's dashboard or "
                            "distributed.progress shows the shards")
    if chunks is None:
        threads = sum(client.nthreads().values()) or 1
        chunks = 2 * threads
    chunks = max(1, int(chunks))
    futures = client.map(_shard, [text] * chunks, [base] * chunks, list(range(chunks)),
                         [chunks] * chunks, [name] * chunks, [not table] * chunks, pure=False)
    parts = client.gather(futures)
    header = parts[0][0]
    rows = [r for _, part in parts for r in part]
    rows.sort(key=lambda r: int(r[0]))
    return _frame(header, rows)
