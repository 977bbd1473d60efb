"""The FMU (issue 17) checked by a real FMI client, FMPy: it validates the model description,
and its runs match `motodyn run` — constant full throttle, inputs that close the throttle and
brake at 10 s, a parameter set through FMI — within 1e-7 relative after 0.5 s at rtol 1e-10;
and a state got, set back and serialised into another instance continues bit for bit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

from _common import ROOT, cli  # noqa: E402

TOL = 1e-7
INPUTS = ["throttle_command", "brake_command_front", "brake_command_rear", "grade_percent",
          "friction_scale"]


def export(tmp: Path, *args: str) -> Path:
    out = tmp / "bike.fmu"
    subprocess.run([cli(), "export-fmu", *args, "--out", str(out), "--force"], check=True,
                   capture_output=True)
    return out


def cli_run(tmp: Path, *args: str) -> pd.DataFrame:
    out = tmp / "cli"
    subprocess.run([cli(), "run", *args, "--no-plots", "--force", "--out", str(out)],
                   check=True, capture_output=True)
    return pd.read_csv(out / "timeseries.csv")


def worst(fmu_result, csv: pd.DataFrame, floor_km_h: float = 1e-3) -> float:
    """Largest speed difference after 0.5 s, relative to the CLI's speed (or to `floor_km_h`)."""
    assert np.abs(fmu_result["time"] - csv["time_s"].to_numpy()).max() < 1e-9
    after = fmu_result["time"] > 0.5
    a = fmu_result["speed_km_per_h"][after]
    b = csv["speed_km_per_h"].to_numpy()[after]
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), floor_km_h)))


@pytest.fixture(scope="module")
def paper_fmu(tmp_path_factory) -> Path:
    return export(tmp_path_factory.mktemp("fmu"), "--preset", "paper-icem")


def test_the_model_description_is_valid_fmi_2(paper_fmu):
    assert validate_fmu(str(paper_fmu)) == []
    md = fmpy.read_model_description(str(paper_fmu), validate=True)
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "motodyn"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    v = {x.name: x for x in md.modelVariables}
    assert [n for n in INPUTS if v[n].causality == "input"] == INPUTS
    assert v["throttle_command"].start == "1.0" and v["friction_scale"].start == "1.0"
    for name, unit in [("speed_km_per_h", "km/h"), ("wheel_speed_rear_rad_per_s", "rad/s"),
                       ("normal_load_front_n", "N"), ("force_rear_n", "N"),
                       ("engine_speed_rpm", "rpm"), ("engine_torque_n_m", "N.m"),
                       ("energy.source_j", "J")]:
        assert v[name].causality == "output" and v[name].unit == unit, name
    for name in ["slip_front", "slip_rear", "energy.tire_slip_j", "energy.brakes_j"]:
        assert v[name].causality == "output", name
    mass = v["body.mass_kg"]
    assert (mass.causality, mass.variability, mass.start, mass.unit) == \
        ("parameter", "fixed", "165.0", "kg")
    assert v["run.max_steps"].type == "Integer"
    assert "throttle" in v and v["throttle"].causality == "output"  # the engine's lagged throttle


def test_full_throttle_matches_the_cli(paper_fmu, tmp_path):
    r = fmpy.simulate_fmu(str(paper_fmu), stop_time=20.0, output_interval=0.01,
                          start_values={"run.rtol": 1e-10}, output=["speed_km_per_h"])
    csv = cli_run(tmp_path, "--preset", "paper-icem", "--rtol", "1e-10")
    assert worst(r, csv) < TOL
    # the experiment's tolerance is the solver's when run.rtol is not set
    r2 = fmpy.simulate_fmu(str(paper_fmu), stop_time=20.0, output_interval=0.01,
                           relative_tolerance=1e-10, output=["speed_km_per_h"])
    assert worst(r2, csv) < TOL
    assert r["speed_km_per_h"][-1] > 80.0


def signal(rows):
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in INPUTS])


def test_throttle_off_and_full_brake_at_10_s_match_the_cli_schedule(paper_fmu, tmp_path):
    u = signal([(0, 1, 0, 0, 0, 1), (10, 1, 0, 0, 0, 1), (10, 0, 1, 1, 0, 1),
                (20, 0, 1, 1, 0, 1)])
    r = fmpy.simulate_fmu(str(paper_fmu), stop_time=20.0, output_interval=0.01, input=u,
                          start_values={"run.rtol": 1e-10},
                          output=["speed_km_per_h", "brake_torque_front_n_m",
                                  "energy.brakes_j"])
    sched = tmp_path / "brake.toml"
    sched.write_text('format = 2\npreset = "paper-icem"\n'
                     '[[rider.phase]]\nthrottle = 1.0\n'
                     '[[rider.phase]]\nstart_s = 10.0\nthrottle = 0.0\n'
                     'brake_front = 1.0\nbrake_rear = 1.0\n')
    csv = cli_run(tmp_path, str(sched), "--rtol", "1e-10")
    # relative to the speed, or to 1 km/h once stopped (the bike then creeps at mm/h)
    assert worst(r, csv, floor_km_h=1.0) < TOL
    t = r["time"]
    assert r["brake_torque_front_n_m"][t < 10.0].max() == 0.0
    # the front brake rises to its 1200 N·m through the actuator lag (then holds the locked wheel)
    assert 1150.0 < r["brake_torque_front_n_m"][(t > 10.0) & (t < 10.5)].max() <= 1200.0
    assert r["speed_km_per_h"][t > 15.0].max() < 0.01
    # the brakes take more than half the kinetic energy at 10 s (the rest goes into the
    # locked tires' slip; the idling engine still pushes through the converter)
    kinetic = 0.5 * 165.0 * (r["speed_km_per_h"][t == 10.0][0] / 3.6) ** 2
    assert r["energy.brakes_j"][-1] > 0.5 * kinetic


def test_a_parameter_set_through_fmi_matches_the_cli_set(paper_fmu, tmp_path):
    r = fmpy.simulate_fmu(str(paper_fmu), stop_time=20.0, output_interval=0.01,
                          start_values={"run.rtol": 1e-10, "body.mass_kg": 250.0},
                          output=["speed_km_per_h"])
    csv = cli_run(tmp_path, "--preset", "paper-icem", "--rtol", "1e-10",
                  "--set", "body.mass_kg=250")
    assert worst(r, csv) < TOL
    base = cli_run(tmp_path / "base", "--preset", "paper-icem", "--rtol", "1e-10")
    # the parameter took effect: the heavier bike is slower at 2 s (by 0.35 km/h only: the
    # launch is traction-limited, and the tires' grip grows with the load)
    assert r["speed_km_per_h"][200] < base["speed_km_per_h"][200] - 0.2


def test_bad_values_are_fmi_errors_with_the_message_logged(paper_fmu, tmp_path):
    logged = []
    # fmpy removes the directory it unzips an FMU into only when the simulation returns; for
    # one that raises, unzip it here (simulate_fmu takes the directory)
    from fmpy import extract
    unzipped = extract(str(paper_fmu), unzipdir=str(tmp_path / "unzipped"))

    def logger(env, instance, status, category, message):
        logged.append((status, category.decode(), message.decode()))

    with pytest.raises(Exception):
        fmpy.simulate_fmu(unzipped, stop_time=1.0, start_values={"body.mass_kg": -5.0},
                          logger=logger)
    assert any(s == 3 and "body.mass_kg" in m and "-5" in m for s, _, m in logged), logged
    logged.clear()
    with pytest.raises(Exception):
        fmpy.simulate_fmu(unzipped, stop_time=1.0, input=signal(
            [(0, 1.5, 0, 0, 0, 1), (1, 1.5, 0, 0, 0, 1)]), logger=logger)
    assert any("throttle_command = 1.5: expected a number in [0, 1]" in m
               for _, _, m in logged), logged


def test_an_electric_bike_regenerates_through_the_fmu_as_in_the_cli(tmp_path):
    fmu = export(tmp_path, str(ROOT / "scenarios" / "electric-35kw.toml"))
    u = signal([(0, 1, 0, 0, 0, 1), (8, 1, 0, 0, 0, 1), (8, 0, 0.2, 0.4, 0, 1),
                (14, 0, 0.2, 0.4, 0, 1)])
    r = fmpy.simulate_fmu(str(fmu), stop_time=14.0, output_interval=0.01, input=u,
                          start_values={"run.rtol": 1e-10},
                          output=["speed_km_per_h", "energy.regenerated_j", "energy.source_j"])
    sched = tmp_path / "regen.toml"
    text = (ROOT / "scenarios" / "electric-35kw.toml").read_text()
    sched.write_text(text + '\n[[rider.phase]]\nthrottle = 1.0\n'
                     '[[rider.phase]]\nstart_s = 8.0\nthrottle = 0.0\n'
                     'brake_front = 0.2\nbrake_rear = 0.4\n')
    out = tmp_path / "cli"
    subprocess.run([cli(), "run", str(sched), "--rtol", "1e-10", "--duration", "14",
                    "--no-plots", "--force", "--out", str(out)], check=True, capture_output=True)
    csv = pd.read_csv(out / "timeseries.csv")
    assert worst(r, csv, floor_km_h=1.0) < TOL
    summary = json.loads((out / "summary.json").read_text())
    regen = summary["energy"]["regenerated_j"]
    assert regen > 1e3
    assert abs(r["energy.regenerated_j"][-1] - regen) < 1e-6 * regen


def test_the_fmu_example_script_writes_its_figure(paper_fmu, tmp_path):
    out = tmp_path / "fmu-brake.png"
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "fmu_brake.py"), str(paper_fmu),
                        str(out)], check=True, capture_output=True, text=True)
    assert out.stat().st_size > 20_000
    # it stops between the brake onset and the end of the run
    stop = float(p.stdout.split("stopped at ")[1].split(" s")[0])
    assert 11.0 < stop < 16.0, p.stdout


def test_the_clutch_example_stops_with_the_engine_running_and_launches_again(tmp_path):
    fmu = export(tmp_path, "--preset", "naked-650")
    out = tmp_path / "fmu-clutch.png"
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "fmu_clutch.py"), str(fmu),
                        str(out)], check=True, capture_output=True, text=True)
    assert out.stat().st_size > 20_000
    words = p.stdout.split()
    onset = float(p.stdout.split("braked from ")[1].split(" km/h")[0]) / 3.6
    stop = float(p.stdout.split("stopped at ")[1].split(" s")[0])
    held = int(words[words.index("gear") + 1].rstrip(";"))
    idle = float(p.stdout.split("engine ")[1].split(" rpm")[0])
    end_speed = float(p.stdout.split(" km/h at ")[0].split()[-1])
    # braked to a stop with the lever in: shifted down to first by the road's speed (the
    # schedule reads the clutch hub), the engine at its idle governor (1300 rpm less its
    # droop), not stalled; then off again
    # the stop by hand (scenarios/naked-650.toml): brakes 0.5 · 1200 + 0.2 · 400 N·m on
    # 0.31 m wheels, 2194 N, on 257 kg, two 0.6 kg·m² wheels and at most the clutch hub's
    # 0.01 kg·m² through first gear (1.925 · 2.846 · 43/16 = 14.7): at least 7.5 m/s², and
    # the 30 ms actuator lag; drag (Cd·A 0.45 m²) and rolling resistance (< 0.02 g) only
    # shorten it, at most by what they take at the onset speed
    wheels = 2 * 0.6 / 0.31**2
    hub = 0.01 * (1.925 * 2.846 * 43 / 16) ** 2 / 0.31**2
    brakes = (0.5 * 1200 + 0.2 * 400) / 0.31
    a_least = brakes / (257 + wheels + hub)
    a_most = (brakes + 0.5 * 1.2 * 0.45 * onset**2) / (257 + wheels) + 0.02 * 9.81
    assert 10.0 + onset / a_most < stop < 10.03 + onset / a_least + 0.01, p.stdout
    assert held == 1, p.stdout
    assert 1100 < idle < 1300, p.stdout
    assert end_speed > 30.0, p.stdout


def without_rider(text: str) -> str:
    """A scenario's text without its [[rider.phase]] tables (the FMU's rider is its inputs)."""
    out, skipping = [], False
    for line in text.splitlines():
        header = line.strip().startswith("[")
        if header:
            skipping = line.strip().startswith("[[rider.phase]]")
        if not skipping:
            out.append(line)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("vehicle", ["paper-em", "scooter-125", "six-speed"])
def test_every_kind_of_powertrain_matches_the_cli(vehicle, tmp_path):
    # the study's DC-motor EM, the scooter's centrifugal clutch and CVT, the six-speed gearbox
    # shifting inside the communication steps (its launch schedule removed: full throttle)
    if vehicle == "six-speed":
        scen = tmp_path / "six.toml"
        scen.write_text(without_rider((ROOT / "scenarios" / "six-speed-launch.toml").read_text()))
        args = [str(scen)]
    else:
        args = ["--preset", vehicle]
    fmu = export(tmp_path, *args)
    r = fmpy.simulate_fmu(str(fmu), stop_time=20.0, output_interval=0.01,
                          start_values={"run.rtol": 1e-10}, output=["speed_km_per_h"])
    csv = cli_run(tmp_path, *args, "--rtol", "1e-10", "--duration", "20")
    assert worst(r, csv, floor_km_h=1.0) < TOL
    assert r["speed_km_per_h"][-1] > 50.0


def test_an_importer_rolls_the_fmu_back_and_carries_its_state_to_another_instance(tmp_path):
    # what a master algorithm with step rejection does: get the state, step, set it back and
    # step again; and a state serialised by one instance, read by another
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    fmu = export(tmp_path, "--preset", "naked-650")
    md = fmpy.read_model_description(str(fmu))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    # into the test's own directory: fmpy's default is a temporary directory that nobody
    # removes (37 MB of a debug build's library per run)
    where = extract(str(fmu), unzipdir=str(tmp_path / "unzipped"))
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def instance(name):
        s = FMU2Slave(guid=md.guid, unzipDirectory=where,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate()
        s.setupExperiment(tolerance=1e-8, startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        return s

    def ride(s, t, n):
        """n steps of 0.02 s from t, braking from the 10th: speed and gear after each."""
        seen = []
        for k in range(n):
            if k == 10:
                s.setReal([vr["throttle_command"], vr["brake_command_front"]], [0.0, 0.6])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.02)
            t += 0.02
            seen.append(tuple(s.getReal([vr["speed_km_per_h"], vr["gear"]])))
        return seen

    a = instance("a")
    t = 0.0
    for _ in range(150):
        a.doStep(currentCommunicationPoint=t, communicationStepSize=0.02)
        t += 0.02
    state = a.getFMUstate()
    first = ride(a, t, 60)
    a.setFMUstate(state)
    assert ride(a, t, 60) == first
    data = a.serializeFMUstate(state)
    a.freeFMUstate(state)
    b = instance("b")
    b.setFMUstate(b.deSerializeFMUstate(data))
    assert ride(b, t, 60) == first
    # it rode on: in gear after the launch, slower after the brakes
    assert max(g for _, g in first) >= 2 and first[-1][0] < first[9][0] - 10
    for s in (a, b):
        s.terminate()
        s.freeInstance()


def test_the_gear_command_holds_a_gear_and_zero_hands_it_back_to_the_schedule(tmp_path):
    fmu = export(tmp_path, "--preset", "naked-650")
    md = fmpy.read_model_description(str(fmu))
    v = {x.name: x for x in md.modelVariables}
    g = v["gear_command"]
    assert (g.causality, g.variability, g.start) == ("input", "discrete", "0.0")
    # second gear held for 8 s at full throttle, then the schedule again
    r = fmpy.simulate_fmu(str(fmu), stop_time=12.0, output_interval=0.05,
                          input=np.array([(0.0, 2.0), (8.0, 0.0)],
                                         dtype=[("time", float), ("gear_command", float)]),
                          output=["gear", "engine_speed_rpm", "speed_km_per_h"])
    held = r[(r["time"] > 0.5) & (r["time"] < 8.0)]
    assert set(held["gear"]) <= {0.0, 2.0} and 2.0 in set(held["gear"])
    after = r[r["time"] > 11.0]
    assert after["gear"].min() >= 3.0, "the schedule shifted up from second"
    # a paper FMU without a gearbox has no such input
    (tmp_path / "p").mkdir()
    paper = fmpy.read_model_description(str(export(tmp_path / "p", "--preset", "paper-icem")))
    assert "gear_command" not in {x.name for x in paper.modelVariables}


def test_the_clutch_lever_pulled_is_a_phase_with_the_drive_disconnected(tmp_path):
    fmu = export(tmp_path, "--preset", "naked-650")
    md = fmpy.read_model_description(str(fmu))
    c = {x.name: x for x in md.modelVariables}["clutch_command"]
    assert (c.causality, c.variability, c.start) == ("input", "continuous", "0.0")
    # full throttle to 4 s; throttle closed, brakes on and the lever pulled to 8 s; the lever
    # let out at part throttle to 12 s (a repeated time is a step)
    names = ["throttle_command", "brake_command_front", "brake_command_rear", "clutch_command"]
    u = np.array([(0, 1, 0, 0, 0), (4, 1, 0, 0, 0), (4, 0, 0.4, 0.2, 1), (8, 0, 0.4, 0.2, 1),
                  (8, 0.3, 0, 0, 0), (12, 0.3, 0, 0, 0)],
                 dtype=[("time", float)] + [(n, float) for n in names])
    r = fmpy.simulate_fmu(str(fmu), stop_time=12.0, output_interval=0.01, input=u,
                          start_values={"run.rtol": 1e-10},
                          output=["speed_km_per_h", "engine_speed_rpm", "gear"])
    scenario = tmp_path / "lever.toml"
    scenario.write_text(
        'format = 2\npreset = "naked-650"\n[run]\nrtol = 1e-10\nduration_s = 12.0\n'
        "[[rider.phase]]\nthrottle = 1.0\n"
        "[[rider.phase]]\nstart_s = 4.0\nthrottle = 0.0\nbrake_front = 0.4\nbrake_rear = 0.2\n"
        'drive = "disconnected"\n'
        "[[rider.phase]]\nstart_s = 8.0\nthrottle = 0.3\n")
    csv = cli_run(tmp_path, str(scenario))
    assert worst(r, csv, floor_km_h=1.0) < TOL
    assert np.max(np.abs(r["engine_speed_rpm"] - csv["engine_speed_rpm"].to_numpy())) < 1e-3
    # the engine ran on while the bike slowed to walking pace; let out, first gear
    at = np.searchsorted(r["time"], 7.9)
    assert r["engine_speed_rpm"][at] > 1300 and r["speed_km_per_h"][at] < 6
    assert r["gear"][np.searchsorted(r["time"], 9.0)] == 1.0
    # a torque converter has no lever
    (tmp_path / "p").mkdir()
    paper = fmpy.read_model_description(str(export(tmp_path / "p", "--preset", "paper-icem")))
    assert "clutch_command" not in {x.name for x in paper.modelVariables}
