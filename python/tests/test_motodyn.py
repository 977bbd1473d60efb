"""The Python package against the CLI (issue 16): the same summary and rows, the same errors,
sweeps that are equal locally, on a Dask cluster of two worker processes, and as merged
shards of the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest

import motodyn
from _common import ROOT, cli


@pytest.fixture
def ctrl_c():
    """Python's own Ctrl-C handler (KeyboardInterrupt) for the test's length, whatever the
    process was started with: a shell starts a background job (`.ci/run &`, nohup) with SIGINT
    ignored, and Python then installs no handler, so SIGINT would do nothing at all."""
    import signal
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)



def test_run_gives_the_cli_summary_and_rows(tmp_path):
    r = motodyn.run(preset="paper-icem", surface="wet")
    subprocess.run([cli(), "run", "--preset", "paper-icem", "--surface", "wet", "--no-plots",
                    "--out", str(tmp_path / "out")], check=True, capture_output=True)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for key, value in r.summary.items():
        assert summary[key] == value, key
    csv = pd.read_csv(tmp_path / "out" / "timeseries.csv", keep_default_na=False)
    assert list(csv.columns) == list(r.timeseries.columns)
    pd.testing.assert_frame_equal(csv, r.timeseries, check_exact=True, check_dtype=False)
    assert r.error is None and r.summary["complete"]
    assert r.parameters["surface"]["name"] == "wet" and r.parameters["powertrain"] == "icem"


def test_the_readme_line_prints_the_cli_value(tmp_path):
    out = subprocess.run(
        [sys.executable, "-c",
         "import motodyn; print(motodyn.run(preset='paper-icem').summary['final_speed_km_per_h'])"],
        check=True, capture_output=True, text=True).stdout.strip()
    subprocess.run([cli(), "run", "--preset", "paper-icem", "--no-plots", "--out",
                    str(tmp_path / "o")], check=True, capture_output=True)
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert out == repr(summary["final_speed_km_per_h"])


def test_a_dict_scenario_and_overrides_are_the_files():
    a = motodyn.run(scenario={"format": 2, "preset": "paper-em", "body": {"mass_kg": 200.0}},
                    duration=5)
    b = motodyn.run(preset="paper-em", set={"body.mass_kg": 200, "run.duration_s": 5.0})
    c = motodyn.run(preset="paper-em", set=["body.mass_kg=200", "run.duration_s=5"])
    assert a.summary == b.summary == c.summary
    assert a.parameters["body"]["mass_kg"] == 200.0
    assert a.timeseries["time_s"].iloc[-1] == 5.0


@pytest.mark.parametrize("kwargs, words", [
    ({"preset": "paper-icem", "set": {"body.mass_kg": -5}}, ["body.mass_kg", "-5", "> 0"]),
    ({"preset": "paper-icem", "set": {"body.massy": 1}}, ["body.massy", "mass_kg"]),
    ({"preset": "nope"}, ["nope", "paper-icem"]),
    ({"preset": "paper-icem", "surface": "lava"}, ["lava", "dry"]),
    ({}, ["preset="]),
    ({"scenario": "/no/such/file.toml"}, ["/no/such/file.toml", "cannot read"]),
])
def test_bad_input_raises_a_scenario_error_naming_the_key(kwargs, words):
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(**kwargs)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
    # and it is a ValueError, as Python code expects of bad arguments
    assert isinstance(e.value, ValueError)


def test_a_scenario_files_problems_are_located_as_the_cli_locates_them(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('format = 2\npreset = "paper-icem"\n\n[body]\nmass_kgg = 3\nmass_kg = -5\n')
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(scenario=bad)
    assert str(e.value).splitlines() == [
        f"{bad}:5:1: body.mass_kgg = 3: expected a known key (did you mean `body.mass_kg`?); "
        "every key is listed in docs/scenario-format.md",
        f"{bad}:6:1: body.mass_kg = -5: expected a finite number > 0",
    ]
    # the same lines as `motodyn validate` (after its count of the problems)
    cli_out = subprocess.run([cli(), "validate", str(bad)], capture_output=True, text=True)
    assert cli_out.returncode == 2
    assert cli_out.stderr.splitlines()[1:] == str(e.value).splitlines()
    # a preset's problem names the preset, as `motodyn run --preset` does
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.cycle("wmtc-part1", preset="paper-icem", set={"body.mass_kg": -5})
    assert str(e.value) == "preset paper-icem: body.mass_kg = -5: expected a finite number > 0"


DICT_BASE = {"format": 2, "preset": "paper-em"}


@pytest.mark.parametrize("scenario, message", [
    # a dict has no lines: its problems are not located in the TOML it is turned into
    ({**DICT_BASE, "body": {"mass_kg": -3}},
     "scenario dict: body.mass_kg = -3: expected a finite number > 0"),
    # NaN reaches the scenario's own check (JSON, the former transport, has no NaN)
    ({**DICT_BASE, "body": {"mass_kg": float("nan")}},
     "scenario dict: body.mass_kg = NaN: expected a finite number > 0"),
    ({**DICT_BASE, "body": {"mass_kg": float("-inf")}},
     "scenario dict: body.mass_kg = -inf: expected a finite number > 0"),
    ({**DICT_BASE, "body": {"mass_kg": None}},
     "scenario dict: body.mass_kg = None: expected a dict, a list, a number, a string or a "
     "boolean (the values of a scenario file)"),
    ({**DICT_BASE, "body": {3: 1.0}},
     "scenario dict: key 3 under body: expected a string (the key names of a scenario file)"),
    ({**DICT_BASE, "transmission": {"ratios": {2.0, 1.0}}},
     "scenario dict: transmission.ratios = {1.0, 2.0}: expected a list (a set has no order)"),
    ({**DICT_BASE, "rider": {"phase": [{"throttle": 1.0}, {"start_s": 1.0, "throttle": "x"}]}},
     'scenario dict: rider.phase[1].throttle = "x": expected a number'),
    ({**DICT_BASE, "body": {"mass_kg": 10**30}},
     "scenario dict: body.mass_kg = 1000000000000000000000000000000: expected an integer of at "
     "most 64 bits"),
    ([DICT_BASE], "scenario = [{'format': 2, 'preset': 'paper-em'}]: expected a scenario file "
     "(a path) or a dict of its keys"),
])
def test_a_dict_scenarios_problems_name_its_keys(scenario, message):
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(scenario=scenario)
    assert str(e.value) == message


@pytest.mark.parametrize("stub, module", [
    ("__init__.pyi", motodyn), ("_motodyn.pyi", motodyn._motodyn)])
def test_the_type_stubs_are_the_functions(stub, module):
    """Every function of a stub has the parameters, in order, and the defaults of the function
    it describes (`...` in a stub stands for any default), and every public function has one:
    the stubs editors and type checkers read are the functions that run."""
    import ast
    import inspect
    tree = ast.parse((ROOT / "python" / "motodyn" / stub).read_text())
    stubs = {f.name: f for f in tree.body if isinstance(f, ast.FunctionDef)}
    public = [n for n in (module.__all__ if hasattr(module, "__all__") else dir(module))
              if callable(getattr(module, n)) and not n.startswith("_")
              and not isinstance(getattr(module, n), type)]
    assert sorted(stubs) == sorted(public)
    for name, f in stubs.items():
        params = inspect.signature(getattr(module, name)).parameters
        assert [a.arg for a in f.args.args] == list(params), name
        defaults = [None] * (len(f.args.args) - len(f.args.defaults)) + f.args.defaults
        for a, d in zip(f.args.args, defaults):
            real = params[a.arg].default
            if d is None:
                assert real is inspect.Parameter.empty, (name, a.arg)
            elif not (isinstance(d, ast.Constant) and d.value is Ellipsis) and real is not ...:
                # (PyO3 writes `...` for a default that is no Python literal)
                assert ast.literal_eval(d) == real, (name, a.arg, real)


def test_advice_along_a_route_is_the_clis(tmp_path):
    route = ROOT / "scenarios" / "route-bends.csv"
    a = motodyn.advise(preset="naked-650", route=route, to_m=400, step_m=50)
    subprocess.run([cli(), "advise", "--preset", "naked-650", "--route", str(route), "--to",
                    "400", "--step", "50", "--out", str(tmp_path / "a")],
                   check=True, capture_output=True)
    assert a == json.loads((tmp_path / "a" / "route_advice.json").read_text())
    # every 50 m to 400 m, and just after the segment starts at 300 m
    assert [round(p["distance_m"]) for p in a["points"]][:3] == [0, 50, 100]
    # the same route as a DataFrame gives the same advice; its problems by row
    assert motodyn.advise(preset="naked-650", route=pd.read_csv(route), to_m=400,
                          step_m=50) == a
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.advise(preset="naked-650", route=route, step_m=0.5)
    assert str(e.value) == ("step_m = 0.5: expected a step of at least 1 m and at most 20 000 "
                            "points up to to_m = 1600 m")
    # a scenario with its own [[route.segment]] road is advised along it, as by the CLI
    own = ROOT / "scenarios" / "route-dry-then-wet.toml"
    b = motodyn.advise(scenario=own, step_m=50)
    subprocess.run([cli(), "advise", str(own), "--step", "50", "--out", str(tmp_path / "b")],
                   check=True, capture_output=True)
    assert b == json.loads((tmp_path / "b" / "route_advice.json").read_text())
    assert [p["distance_m"] for p in b["points"]] == [0, 50, 100, 150, 200]
    # a route advice's options without a route
    for kw in [{"abs": True}, {"step_m": 10}, {"to_m": 300}]:
        with pytest.raises(motodyn.ScenarioError) as e:
            motodyn.advise(preset="naked-650", **kw)
        assert str(e.value) == (f"{next(iter(kw))}: expected a route to advise along: give "
                                "route=, or a scenario with [[route.segment]] tables")


def test_the_parameters_are_the_runs_without_running_it():
    kw = dict(scenario={"format": 2, "preset": "naked-650", "body": {"mass_kg": 230}},
              set={"tire.rolling_radius_m": 0.3}, duration=2, surface="wet")
    p = motodyn.parameters(**kw)
    assert p == motodyn.run(**kw).parameters
    assert p["body"]["mass_kg"] == 230.0 and p["surface"]["name"] == "wet"
    assert p["run"]["duration_s"] == 2.0
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.parameters(preset="paper-em", set={"body.mass_kg": -1})
    assert str(e.value) == "preset paper-em: body.mass_kg = -1: expected a finite number > 0"


def test_numpy_values_are_numbers_in_a_dict_and_in_overrides():
    ratios = [2.846, 2.125, 1.632, 1.300, 1.091, 0.964]
    plain = motodyn.run(scenario={"format": 2, "preset": "naked-650", "body": {"mass_kg": 250},
                                  "transmission": {"ratios": ratios}}, duration=3)
    numpy = motodyn.run(scenario={"format": 2, "preset": "naked-650",
                                  "body": {"mass_kg": np.int64(250)},
                                  "transmission": {"ratios": np.array(ratios)}}, duration=3)
    assert numpy.summary == plain.summary
    assert numpy.parameters["transmission"]["ratios"] == ratios
    over = motodyn.run(preset="naked-650", set={"body.mass_kg": np.int64(250),
                                                "transmission.ratios": np.array(ratios)},
                       duration=3)
    assert over.summary == plain.summary
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(preset="paper-em", set={"body.mass_kg": float("nan")})
    assert str(e.value) == "preset paper-em: body.mass_kg = NaN: expected a finite number > 0"
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(preset="paper-em", set={"body.mass_kg": None})
    assert str(e.value) == ("set: body.mass_kg = None: expected a dict, a list, a number, a "
                            "string or a boolean (the values of a scenario file)")


def test_presets_schema_and_advice():
    names = [p["name"] for p in motodyn.presets()]
    assert names[:2] == ["paper-icem", "paper-em"]
    by_name = {p["name"]: p for p in motodyn.presets()}
    ce04 = " ".join(by_name["e-scooter-31kw"]["sources"])
    assert "[ce04-power]" in ce04 and "Published performance" in ce04
    assert all(any(line.startswith("[") for line in p["sources"]) for p in by_name.values())
    s = motodyn.schema()
    assert "body" in s["properties"] and "mass_kg" in s["properties"]["body"]["properties"]
    adv = motodyn.advise(preset="paper-icem", sight_distances_m=[50])
    surfaces = [x["surface"] for x in adv["surfaces"]]
    assert "dry" in surfaces and "wet" in surfaces


def test_the_gil_is_released_during_a_run():
    # a run at a tight tolerance (tens of ms of Rust) in a thread: the main thread keeps
    # running meanwhile. With the GIL held, its longest pause would be the whole run.
    kw = dict(preset="paper-icem", surface="wet", set={"run.rtol": 1e-12})
    start = time.perf_counter()
    motodyn.run(**kw)
    alone = time.perf_counter() - start
    assert alone > 0.03, f"the run takes {alone:.3f} s: too short to tell"
    done = threading.Event()
    result = {}

    def work():
        result["r"] = motodyn.run(**kw)
        done.set()

    t = threading.Thread(target=work)
    last = time.perf_counter()
    longest = 0.0
    t.start()
    while not done.is_set():
        time.sleep(0.0005)
        now = time.perf_counter()
        longest = max(longest, now - last)
        last = now
    t.join()
    assert result["r"].summary["complete"]
    assert longest < 0.5 * alone, f"the main thread paused {longest:.3f} s of a {alone:.3f} s run"


SWEEP = """format = 1
[base]
preset = "paper-icem"
set = ["run.duration_s=3"]
[axes]
surface = ["dry", "wet", "snow"]
"body.mass_kg" = [150.0, 180.0]
"""


def test_a_sweep_is_the_same_locally_on_dask_and_as_cli_shards(tmp_path):
    from dask.distributed import Client, LocalCluster

    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP)
    local = motodyn.sweep(spec)
    assert len(local) == 6 and (local["status"] == "ok").all()
    assert list(local["case"]) == list(range(6))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        on_dask = motodyn.sweep(spec, client=client, chunks=3)
    pd.testing.assert_frame_equal(local, on_dask, check_exact=True)
    # the CLI's job-array shards, merged by case, are the same rows
    rows = []
    header = None
    for i in range(2):
        subprocess.run([cli(), "sweep", str(spec), "--out", str(tmp_path / "shards"),
                        "--shard", f"{i}/2", "--force"], check=True, capture_output=True)
        part = pd.read_csv(tmp_path / "shards" / f"summary-shard-{i}-of-2.csv",
                           keep_default_na=False, dtype=str)
        header = list(part.columns)
        rows.extend(part.values.tolist())
    rows.sort(key=lambda r: int(r[0]))
    merged = motodyn._frame(header, rows)
    pd.testing.assert_frame_equal(local, merged, check_exact=True)


def test_a_sweep_that_rides_a_cycle_is_the_cli_one_and_its_rows_the_cycle_reports(tmp_path):
    # a dict whose base rides a trace file (read from base_dir) over two surfaces and two
    # masses: the frame is the CLI's summary.csv of the same sweep file; each row's energy
    # columns are motodyn.cycle()'s report of that case
    (tmp_path / "trace.csv").write_text("time_s,speed_km_per_h\n0,0\n15,40\n45,40\n60,0\n")
    spec = {"format": 1, "base": {"preset": "e-scooter-31kw", "cycle": "trace.csv"},
            "axes": {"surface": ["dry", "wet"], "body.mass_kg": [150.0, 250.0]}}
    frame = motodyn.sweep(spec, base_dir=tmp_path)
    assert len(frame) == 4 and (frame["status"] == "ok").all()
    (tmp_path / "s.toml").write_text(
        'format = 1\n[base]\npreset = "e-scooter-31kw"\ncycle = "trace.csv"\n[axes]\n'
        'surface = ["dry", "wet"]\n"body.mass_kg" = [150.0, 250.0]\n')
    subprocess.run([cli(), "sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")],
                   check=True, capture_output=True)
    part = pd.read_csv(tmp_path / "o" / "summary.csv", keep_default_na=False, dtype=str)
    pd.testing.assert_frame_equal(frame, motodyn._frame(list(part.columns), part.values.tolist()),
                                  check_exact=True)
    for _, row in frame.iterrows():
        c = motodyn.cycle(tmp_path / "trace.csv", preset="e-scooter-31kw", surface=row["surface"],
                          set={"body.mass_kg": row["body.mass_kg"]})
        for key in ["net_wh_per_km", "drawn_wh_per_km", "regenerated_wh_per_km", "range_km"]:
            assert row[key] == c.report["energy"][key], key
        assert row["rows_outside"] == c.report["rows_outside"]
    assert frame["fuel_l_per_100km"].isna().all()
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.sweep({"format": 1, "base": {"cycle": "wmtc-part9"}, "axes": {"surface": ["dry"]}},
                      base_dir=tmp_path)
    assert str(e.value).startswith('sweep dict: base.cycle = "wmtc-part9": expected a built-in '
                                   "cycle (wmtc-part1, wmtc-part2, wmtc-part3) or a readable "
                                   "cycle CSV file (")


def test_a_bad_sweep_is_placed_as_the_cli_places_it(tmp_path):
    bad = tmp_path / "bad-sweep.toml"
    bad.write_text('format = 1\n[axes]\nsurface = ["dry", "lava"]\n"body.mass_kg" = [100, -1]\n')
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.sweep(bad)
    assert str(e.value).splitlines() == [
        f'{bad}:3:19: axes."surface"[1] = "lava": expected one of dry, wet, snow, ice, or a '
        "table with name, b, c, d, e",
        f'{bad}:4:24: axes."body.mass_kg"[1] = -1: expected a finite number > 0',
    ]
    cli_out = subprocess.run([cli(), "sweep", str(bad), "--out", str(tmp_path / "o")],
                             capture_output=True, text=True)
    assert cli_out.returncode == 2
    assert cli_out.stderr == "error: " + str(e.value) + "\n"
    # TOML text has no file: its problems are the sweep's
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.sweep(bad.read_text())
    assert str(e.value).startswith('sweep:3:19: axes."surface"[1]')
    # a dict is the file (NumPy's values too), its problems named without places
    text = ('format = 1\n[base]\npreset = "paper-em"\nset = ["run.duration_s=2"]\n[axes]\n'
            'surface = ["dry", "wet"]\n"body.mass_kg" = [60.0, 70.0, 80.0]\n')
    spec = {"format": 1, "base": {"preset": "paper-em", "set": ["run.duration_s=2"]},
            "axes": {"surface": ["dry", "wet"], "body.mass_kg": np.linspace(60, 80, 3)}}
    assert motodyn.sweep(spec).equals(motodyn.sweep(text))
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.sweep({"format": 1, "axes": {"surface": ["dry", "lava"]}})
    assert str(e.value) == ('sweep dict: axes."surface"[1] = "lava": expected one of dry, wet, '
                            "snow, ice, or a table with name, b, c, d, e")
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.sweep({"format": 1, "axes": {"surface": None}})
    assert str(e.value).startswith("sweep dict: axes.surface = None: expected a dict, a list")


def test_a_sweep_reports_its_progress_and_stops_on_an_exception_or_ctrl_c(capsys, ctrl_c):
    import os
    import signal
    # long enough for several progress calls (every 50 ms) and for the stops below to come
    # before the end on a fast machine: 1000 runs of 60 s, about 0.5 s on 2 cores (300 runs of
    # 5 s took 25 ms once the solver got faster, and finished before the first call)
    spec = {"format": 1, "base": {"preset": "paper-em", "set": ["run.duration_s=60"]},
            "axes": {"body.mass_kg": np.linspace(60, 120, 1000)}}
    seen = []
    frame = motodyn.sweep(spec, progress=lambda done, total: seen.append((done, total)))
    assert frame.equals(motodyn.sweep(spec))
    assert seen[-1] == (1000, 1000) and all(t == 1000 for _, t in seen)
    assert all(a < b for (a, _), (b, _) in zip(seen, seen[1:])), seen

    class Enough(Exception):
        pass

    def enough(done, total):
        seen.append(done)
        if done >= 30:
            raise Enough(done)

    seen.clear()
    with pytest.raises(Enough):
        motodyn.sweep(spec, progress=enough)
    assert max(seen) < 1000

    # Ctrl-C (SIGINT to this process, once 30 cases are done): a KeyboardInterrupt, the rest
    # skipped
    def interrupt(done, total):
        seen.append(done)
        if done >= 30:
            os.kill(os.getpid(), signal.SIGINT)

    seen.clear()
    with pytest.raises(KeyboardInterrupt):
        motodyn.sweep(spec, progress=interrupt)
    assert max(seen) < 1000
    # progress=True: a line on stderr, rewritten in place
    motodyn.sweep(spec, progress=True)
    assert capsys.readouterr().err.endswith("\rmotodyn sweep: 1000 of 1000 cases (100 %)\n")
    with pytest.raises(motodyn.ScenarioError, match="progress = 3"):
        motodyn.sweep(spec, progress=3)


def test_a_long_run_a_fit_and_a_long_route_advice_stop_on_ctrl_c(ctrl_c):
    # Ctrl-C half a second in: a KeyboardInterrupt within seconds, not when the work is done.
    # Uninterrupted, the run of 40 000 s with a throttle-brake rhythm every 10 s took 51 s on
    # the 2-core development machine and the advice every 5 m along 50 km of the route 273 s
    # (79 s since its searches start at the neighbouring point's answer, measured with the CLI).
    # Before, the interpreter saw the signal only once the call returned.
    import os
    import signal
    import threading
    import time
    phases = [{"throttle": 1.0}]
    for k in range(4000):
        if k:
            phases.append({"start_s": 10.0 * k, "throttle": 1.0})
        phases.append({"start_s": 10.0 * k + 6, "throttle": 0.0, "brake_front": 0.6,
                       "brake_rear": 0.3, "brake_ramp_s": 0.2})
    rhythm = {"format": 2, "preset": "naked-650", "rider": {"phase": phases},
              "run": {"duration_s": 40000.0, "output_interval_s": 1.0}}
    long_calls = [
        lambda: motodyn.run(scenario=rhythm),
        # a fit whose every simulation is the rhythm (interrupted inside one)
        lambda: motodyn.fit({"body.mass_kg": (200, 300)},
                            targets={"final_speed_km_per_h": 50.0}, scenario=rhythm),
        lambda: motodyn.advise("naked-650", route=ROOT / "scenarios" / "route-bends.csv",
                               step_m=5, to_m=50_000),
    ]
    for call in long_calls:
        timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
        start = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            call()
        elapsed = time.perf_counter() - start
        timer.join()
        assert elapsed < 10, f"interrupted after {elapsed:.1f} s"
    # an uninterrupted short run is not held back by the 50 ms poll
    assert motodyn.run("paper-em").summary["complete"]


def test_a_fit_recovers_the_mass_that_made_a_run_and_is_the_clis(tmp_path):
    # the truth: paper-icem at 120 kg (the preset has 165); its time to 50 km/h is the target
    truth = motodyn.run("paper-icem", set={"body.mass_kg": 120})
    t50 = truth.summary["time_to_50_km_per_h_s"]
    f = motodyn.fit({"body.mass_kg": (60, 250)}, targets={"time_to_50_km_per_h_s": t50},
                    preset="paper-icem")
    assert f["converged"] and f["failure"] is None
    # the time to 50 km/h is about proportional to the mass: a residual within the fit's
    # 1e-3 is a mass within about 0.12 kg
    assert abs(f["values"]["body.mass_kg"] - 120) < 0.5, f["values"]
    assert abs(f["residuals"][0]["relative"]) <= f["tolerance_relative"]
    subprocess.run([cli(), "fit", "--preset", "paper-icem", "--param", "body.mass_kg=60:250",
                    "--target", f"time_to_50_km_per_h_s={t50!r}", "--out", str(tmp_path / "f")],
                   check=True, capture_output=True)
    assert f == json.loads((tmp_path / "f" / "fit.json").read_text())
    # the measured trace: the true run's speed every half second, as a DataFrame
    rows = truth.timeseries.iloc[::50]
    trace = pd.DataFrame({"time_s": rows["time_s"], "speed_km_per_h": rows["speed_km_per_h"]})
    g = motodyn.fit({"body.mass_kg": (60, 250)}, trace=trace, preset="paper-icem")
    assert g["converged"] and abs(g["values"]["body.mass_kg"] - 120) < 0.5, g["values"]
    # problems are named after the arguments
    for kw, message in [
        ({"params": {"body.mass_kg": (200,)}},
         "params: body.mass_kg = (200,): expected (LO, HI) or (LO, HI, START), numbers"),
        ({"params": {"body.mass_kg": (200, 60)}, "targets": {"final_speed_km_per_h": 3}},
         "params body.mass_kg = 200:60: expected finite bounds with LO < HI"),
        ({"params": {"body.mass_kg": (60, 200)}},
         "targets = none: expected at least one targets= or a trace="),
    ]:
        with pytest.raises(motodyn.ScenarioError) as e:
            motodyn.fit(preset="paper-em", **kw)
        assert str(e.value) == message
    # a trace's problem is placed as a cycle's: FILE:LINE:COLUMN in a file, the row from 0 in
    # a table
    bad = tmp_path / "measured.csv"
    bad.write_text("time_s,speed_km_per_h\n0,0\n0.5,abc\n")
    for trace, message in [
        (bad, f"{bad}:3:5: speed_km_per_h = `abc`: expected a finite number"),
        ({"time_s": [0, 1, 1], "speed_km_per_h": [0, 10, 20]},
         "trace row 2: time_s = 1: expected a time after the previous row's 1"),
        ({"time_s": [0.0], "speed_km_per_h": [0.0]},
         "trace: expected at least 2 data rows (found 1)"),
    ]:
        with pytest.raises(motodyn.ScenarioError) as e:
            motodyn.fit({"body.mass_kg": (60, 250)}, trace=trace, preset="paper-icem")
        assert str(e.value) == message


def test_the_example_script_writes_its_figure(tmp_path):
    out = tmp_path / "fig.png"
    subprocess.run([sys.executable, str(ROOT / "examples" / "plot_run.py"), str(out)], check=True,
                   capture_output=True)
    assert out.stat().st_size > 10_000


def test_a_cycle_and_a_look_ahead_ride_are_the_cli_ones(tmp_path):
    scen = ROOT / "scenarios" / "electric-35kw.toml"
    c = motodyn.cycle("wmtc-part1", scenario=scen)
    subprocess.run([cli(), "cycle", "wmtc-part1", str(scen), "--no-plots", "--out",
                    str(tmp_path / "c")], check=True, capture_output=True)
    s = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert c.report["energy"] == s["following"]["energy"]
    assert c.report["rows_outside"] == s["following"]["rows_outside"]
    assert c.summary["distance_m"] == s["run"]["distance_m"]
    route = ROOT / "scenarios" / "route-bends.csv"
    r = motodyn.run(scenario=scen, route=route, look_ahead=True, duration=150)
    subprocess.run([cli(), "run", str(scen), "--route", str(route), "--look-ahead",
                    "--duration", "150", "--no-plots", "--out", str(tmp_path / "r")],
                   check=True, capture_output=True)
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert r.summary["final_speed_km_per_h"] == s["final_speed_km_per_h"]
    assert [x["limit"] for x in r.report][4] == "curve"
    # the ride ends at the route's end (the END event), between two sampled rows
    assert r.summary["distance_m"] == s["distance_m"]
    assert abs(r.summary["distance_m"] - 1600.0) < 1e-6
    assert r.timeseries["position_m"].iloc[-1] <= r.summary["distance_m"]
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(preset="paper-icem", look_ahead=True)
    assert str(e.value) == ("look_ahead=True: expected a route for the look-ahead rider to ride: "
                            "give route=, or a scenario with [[route.segment]] tables")
    # a scenario's own [[route.segment]] road is ridden without route=, as by the CLI
    own = tmp_path / "own.toml"
    own.write_text('format = 2\npreset = "naked-650"\n[[route.segment]]\nstart_m = 0.0\n'
                   'surface = "dry"\n[[route.segment]]\nstart_m = 100.0\nsurface = "wet"\n'
                   'grade_percent = 5.0\n[run]\nduration_s = 60.0\n')
    o = motodyn.run(scenario=own, look_ahead=True)
    subprocess.run([cli(), "run", str(own), "--look-ahead", "--no-plots", "--out",
                    str(tmp_path / "o")], check=True, capture_output=True)
    clis = json.loads((tmp_path / "o" / "summary.json").read_text())
    for key, value in o.summary.items():
        assert clis[key] == value, key
    assert len(o.report) == 2 and abs(o.summary["distance_m"] - 200.0) < 1e-6
    # a route file's problem is placed as the CLI places it: the file, its line and column
    bad_route = tmp_path / "bad-route.csv"
    bad_route.write_text("distance_m,surface\n0,dry\n50,lava\n")
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(preset="paper-icem", route=bad_route)
    assert str(e.value) == f'{bad_route}:3:4: surface = "lava": expected one of dry, wet, snow, ice'
    # the route as a DataFrame (empty cells: None, or NaN) is the file's ride; its problems by row
    route_frame = pd.read_csv(route)
    framed = motodyn.run(scenario=scen, route=route_frame, look_ahead=True, duration=150)
    assert framed.summary == r.summary
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.run(preset="paper-icem", route={"distance_m": [0, 50], "surface": ["dry", "lava"]})
    assert str(e.value) == 'route row 1: surface = "lava": expected one of dry, wet, snow, ice'
    # a bad trace file: the message names the file as given, and its line
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_km_per_h\n0,0\n1,10\n1,20\n")
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.cycle(bad, scenario=scen)
    assert f"{bad}:4:1: time_s = 1: expected a time after the previous row's 1" in str(e.value)
    # a good one is named by its stem, as the CLI names it
    good = tmp_path / "short.csv"
    good.write_text("time_s,speed_km_per_h\n0,0\n10,20\n20,0\n")
    assert motodyn.cycle(good, scenario=scen).report["cycle"] == "short"
    # the same trace as a DataFrame (or a dict of columns) is the same ride, named "cycle";
    # a problem names its row from 0
    frame = pd.DataFrame({"time_s": [0.0, 10.0, 20.0], "speed_km_per_h": [0, 20, 0]})
    from_frame = motodyn.cycle(frame, scenario=scen)
    assert from_frame.summary == motodyn.cycle(good, scenario=scen).summary
    assert from_frame.report["cycle"] == "cycle"
    assert motodyn.cycle(dict(frame), scenario=scen).summary == from_frame.summary
    for trace, message in [
        ({"time_s": [0, 1, 1], "speed_km_per_h": [0, 10, 20]},
         "cycle row 2: time_s = 1: expected a time after the previous row's 1"),
        ({"time_s": [0, 1, 2], "speed_km_per_h": [0, np.nan, 20]},
         "cycle row 1: speed_km_per_h = NaN: expected a speed in [0, 500]"),
        ({"time_s": [0, 1], "speed": [0, 1]},
         "cycle: column 'speed': expected columns among time_s, speed_km_per_h, grade_percent"),
        ({"time_s": [0, 1, 2], "speed_km_per_h": [0, 1]},
         "cycle: columns of time_s 3, speed_km_per_h 2 values: expected as many in each"),
    ]:
        with pytest.raises(motodyn.ScenarioError) as e:
            motodyn.cycle(trace, scenario=scen)
        assert str(e.value) == message


def test_a_cycle_on_a_route_is_the_cli_ones(tmp_path):
    # a short trace on a road that turns wet and climbs 5 % from 100 m: the file's ride is the
    # CLI's `cycle --route`, its columns as a table the same ride
    trace = tmp_path / "trace.csv"
    trace.write_text("time_s,speed_km_per_h\n0,0\n15,40\n45,40\n60,0\n")
    road = tmp_path / "road.csv"
    road.write_text("distance_m,surface,grade_percent\n0,dry,0\n100,wet,5\n")
    c = motodyn.cycle(trace, preset="naked-650", route=road)
    subprocess.run([cli(), "cycle", str(trace), "--preset", "naked-650", "--route", str(road),
                    "--no-plots", "--out", str(tmp_path / "c")], check=True, capture_output=True)
    s = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert c.report["energy"] == s["following"]["energy"]
    assert c.summary["distance_m"] == s["run"]["distance_m"]
    ledger = dict(c.report["energy"]["ledger_wh_per_km"])
    assert ledger["grade"] > 0 and ledger["contaminant"] > 0
    framed = motodyn.cycle(trace, preset="naked-650", route=pd.read_csv(road))
    assert framed.summary == c.summary
    # a trace with its own grades takes no route; a route table's problem names its row
    graded = {"time_s": [0, 10], "speed_km_per_h": [0, 30], "grade_percent": [2, 2]}
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.cycle(graded, preset="naked-650", route=road)
    assert str(e.value) == ("cycle `cycle` has a grade_percent column and route= is a road: "
                            "give the grades in one of them")
    with pytest.raises(motodyn.ScenarioError) as e:
        motodyn.cycle(trace, preset="naked-650",
                      route={"distance_m": [0, 50], "surface": ["dry", "lava"]})
    assert str(e.value) == 'route row 1: surface = "lava": expected one of dry, wet, snow, ice'
