//! Scenario files: presets as files, key set documented, every key settable, all problems
//! reported at once with their keys.

use motodyn::scenario::{all_keys, from_preset, parse, preset_params, PRESET_FILES};
use motodyn::vehicle::{DriveLayout, ModelParams};

fn messages(text: &str, overrides: &[&str]) -> Vec<String> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    parse(text, &o)
        .expect_err("should fail")
        .0
        .iter()
        .map(|e| e.message())
        .collect()
}

#[test]
fn preset_files_are_the_spec_presets() {
    assert_eq!(
        preset_params("paper-icem").unwrap(),
        ModelParams::paper_icem()
    );
    assert_eq!(preset_params("paper-em").unwrap(), ModelParams::paper_em());
}

/// Each base's parameters are serialised once and the table reused (`scenario::base_table`):
/// every preset, then the two defaults, each parsed twice and interleaved with the others,
/// gives its own parameters, and an override on one parse leaves the next one untouched.
#[test]
fn every_base_keeps_its_own_table() {
    for round in 0..2 {
        for (name, _, _) in PRESET_FILES {
            let sc = from_preset(name, &[]).expect("preset parses");
            assert_eq!(
                sc.params,
                preset_params(name).unwrap(),
                "{name}, round {round}"
            );
            let heavier = from_preset(name, &["body.mass_kg=400".to_string()]).unwrap();
            assert_eq!(heavier.params.body.mass_kg, 400.0, "{name}");
        }
        let icem = parse("format = 2\n", &[]).expect("default base");
        assert_eq!(icem.params, ModelParams::paper_icem(), "round {round}");
        let em = parse("format = 2\npowertrain = \"em\"\n", &[]).expect("em base");
        assert_eq!(em.params, ModelParams::paper_em(), "round {round}");
    }
}

/// A scenario that writes no parameter takes its base as it is, without the base's table
/// round trip (`scenario::parse`): the same scenario, to the bit, as when a key that changes
/// nothing (the base's own mass, in its shortest round-trip text) sends it through the table,
/// for every preset and both defaults.
#[test]
fn every_base_is_its_own_round_trip() {
    let same_mass = |p: &ModelParams| vec![format!("body.mass_kg={}", p.body.mass_kg)];
    for (name, _, _) in PRESET_FILES {
        let direct = from_preset(name, &[]).expect("preset parses");
        let through = from_preset(name, &same_mass(&direct.params)).expect("preset parses");
        assert_eq!(direct, through, "{name}");
    }
    for text in ["format = 2\n", "format = 2\npreset = \"paper-em\"\n"] {
        let direct = parse(text, &[]).expect("default base");
        let through = parse(text, &same_mass(&direct.params)).expect("default base");
        assert_eq!(direct, through, "{text}");
    }
}

#[test]
fn documented_keys_are_the_real_keys() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/scenario-format.md"
    ))
    .unwrap();
    let mut documented: Vec<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(str::to_string)
        .collect();
    documented.sort();
    documented.dedup();
    assert_eq!(
        documented,
        all_keys(),
        "docs/scenario-format.md and the parser disagree"
    );
}

#[test]
fn every_key_round_trips_through_toml() {
    // a non-default value for every numeric leaf, written as a scenario, read back
    let mut p = ModelParams::paper_em();
    p.layout = DriveLayout::Front;
    p.body.mass_kg = 91.5;
    p.tire.relaxation_length_m = 0.25;
    p.motor.armature_inductance_h = 2e-4;
    p.torque_converter.capacity_factor[3] = 13.7;
    p.surface.name = "gravel".into();
    p.surface.coefficients.b = 7.5;
    let text = format!("format = 1\n{}", toml::to_string(&p).unwrap());
    let back = parse(&text, &[]).unwrap();
    assert_eq!(back.params, p);
}

#[test]
fn every_documented_key_can_be_set() {
    // --set each numeric key to a value inside its range and see it arrive
    const EM: [&str; 6] = ["battery", "pwm", "h_bridge", "motor", "gearbox", "pmsm"];
    let icem = toml::Value::try_from(ModelParams::paper_icem()).unwrap();
    let em = toml::Value::try_from(ModelParams::paper_em()).unwrap();
    for key in all_keys() {
        let is_em = EM.iter().any(|s| key.starts_with(&format!("{s}.")));
        let (preset, base_v) = if is_em {
            ("paper-em", &em)
        } else {
            ("paper-icem", &icem)
        };
        let mut cur = base_v;
        for part in key.split('.') {
            cur = match cur.get(part) {
                Some(v) => v,
                None => break,
            };
        }
        let Some(x) = cur.as_float() else { continue };
        if !x.is_finite() {
            continue;
        }
        // nudge by 1 % (or to a small positive value from zero), staying in range
        let new = if x == 0.0 { 1e-3 } else { x * 0.99 };
        // a section that needs its layout
        let mut sets = vec![format!("{key}={new:?}")];
        if key.starts_with("chain.") {
            sets.insert(0, "layout=chain".into());
        }
        if key.starts_with("clutch.") {
            sets.insert(0, "coupling=clutch".into());
        }
        if key.starts_with("transmission.") {
            sets.insert(0, "transmission.ratios=[2.0, 1.5]".into());
        }
        if key == "transmission.part_throttle_upshift_rpm" {
            // the closed-throttle end of a line needs its full-throttle end
            sets.insert(1, "transmission.upshift_rpm=9000.0".into());
        }
        if key.starts_with("cvt.") {
            sets.insert(0, "cvt.ratio_map=[2.0, 1.0]".into());
            sets.insert(0, "cvt.ratio_map_rpm=[3000.0, 6000.0]".into());
        }
        if key.starts_with("fuel.") {
            sets.insert(0, "fuel.model=\"per-revolution\"".into());
            if key != "fuel.per_revolution_mg" {
                sets.insert(0, "fuel.per_revolution_mg=1.0".into());
            }
        }
        if key.starts_with("pmsm.") {
            sets.insert(0, "electric_drive=pmsm".into());
        }
        if key == "look_ahead.obstacle_at_m" {
            sets.insert(0, "look_ahead.sight_distance_m=10.0".into());
        }
        let s = from_preset(preset, &sets).unwrap_or_else(|e| panic!("--set {key}={new}: {e}"));
        let v = toml::Value::try_from(&s.params).unwrap();
        let mut got = &v;
        for part in key.split('.') {
            got = got.get(part).unwrap();
        }
        assert_eq!(got.as_float(), Some(new), "{key}");
    }
}

#[test]
fn a_hub_component_is_a_scenario_section_with_checked_keys() {
    // the registry line of the wheel bearings gives [hub.wheel_bearing]: read, checked,
    // misspelt keys suggested
    let ok = parse(
        "format = 2\npreset = \"paper-icem\"\n[hub.wheel_bearing]\nfriction_coefficient = 0.0015\nseal_torque_n_m = 0.2\n",
        &[],
    )
    .unwrap();
    assert_eq!(ok.params.hub.wheel_bearing.friction_coefficient, 0.0015);
    assert_eq!(ok.params.hub.wheel_bearing.seal_torque_n_m, 0.2);
    let m = messages(
        "format = 2\npreset = \"paper-icem\"\n[hub.wheel_bearing]\nfriction_coeficient = 0.0015\nseal_torque_n_m = -1\n",
        &[],
    );
    assert_eq!(m.len(), 2, "{m:?}");
    assert!(
        m.iter()
            .any(|x| x.contains("did you mean `hub.wheel_bearing.friction_coefficient`")),
        "{m:?}"
    );
    assert!(
        m.iter()
            .any(|x| x.starts_with("hub.wheel_bearing.seal_torque_n_m = -1")),
        "{m:?}"
    );
}

#[test]
fn unknown_keys_get_a_suggestion() {
    let m = messages("format = 1\n[body]\nmass_kgg = 200\n", &[]);
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(m[0].starts_with("body.mass_kgg"), "{m:?}");
    assert!(m[0].contains("did you mean `body.mass_kg`"), "{m:?}");
    let m = messages("format = 1\nmass_kg = 200\n", &[]);
    assert!(m[0].contains("body.mass_kg"), "{m:?}");
}

#[test]
fn all_problems_are_reported_at_once() {
    let text = r#"
format = 1
layout = "sideways"
[body]
mass_kg = -5
cg_height_m = "tall"
[tire]
rolling_radius_m = 0
[run]
rtol = 1.0
"#;
    let m = messages(text, &[]);
    let keys: Vec<&str> = m.iter().map(|s| s.split(' ').next().unwrap()).collect();
    // names, types and ranges together, in the order of the file
    assert_eq!(
        keys,
        [
            "layout",
            "body.mass_kg",
            "body.cg_height_m",
            "tire.rolling_radius_m",
            "run.rtol"
        ],
        "{m:?}"
    );
    let text =
        "format = 1\n[body]\nmass_kg = -5\n[tire]\nrolling_radius_m = 0\n[run]\nrtol = 1.0\n";
    let m = messages(text, &[]);
    assert_eq!(m.len(), 3, "{m:?}");
    assert!(
        m.iter()
            .any(|s| s.starts_with("body.mass_kg = -5: expected")),
        "{m:?}"
    );
    assert!(
        m.iter().any(|s| s.starts_with("tire.rolling_radius_m = 0")),
        "{m:?}"
    );
    assert!(
        m.iter()
            .any(|s| s.starts_with("run.rtol = 1: expected a number in [1e-12, 0.01]")),
        "{m:?}"
    );
}

#[test]
fn format_surface_and_syntax_errors() {
    assert!(messages("[body]\nmass_kg = 1\n", &[])[0].starts_with("format = missing"));
    assert!(messages("format = 3\n", &[])[0].starts_with("format = 3"));
    // a key of another section, found in the list of every key (built on the first unknown
    // key only)
    let m = messages("format = 2\nmass_kg = 200\n", &[]);
    assert!(m[0].contains("did you mean `body.mass_kg`"), "{m:?}");
    let m = messages("format = 1\nsurface = \"wett\"\n", &[]);
    assert!(m[0].contains("did you mean \"wet\""), "{m:?}");
    let m = messages("format = 1\n[surface]\nname = \"gravel\"\nb = 5\n", &[]);
    assert_eq!(m.len(), 3, "c, d, e missing: {m:?}");
    let m = messages("format = 1\n[body\n", &[]);
    assert!(m[0].starts_with("(file) = line 2, column 6"), "{m:?}");
    let m = messages("format = 1\n", &["body.mass_kg"]);
    assert!(m[0].starts_with("--set"), "{m:?}");
    let m = messages("format = 1\n", &["body.mass_kg=heavy"]);
    assert!(
        m[0].starts_with("body.mass_kg = \"heavy\": expected a number"),
        "{m:?}"
    );
}

#[test]
fn named_surface_can_be_tweaked_and_presets_extended() {
    let s = parse(
        "format = 1\npreset = \"paper-em\"\n[surface]\nname = \"wet\"\nd = 0.7\n",
        &[],
    )
    .unwrap();
    assert_eq!(s.params.surface.name, "wet");
    assert_eq!(s.params.surface.coefficients.d, 0.7);
    assert_eq!(s.params.surface.coefficients.b, 12.0);
    assert_eq!(s.params.body.mass_kg, 80.0, "the preset's own values stay");
    let s = from_preset(
        "paper-em",
        &["surface=snow".into(), "surface.d=0.25".into()],
    )
    .unwrap();
    assert_eq!(s.params.surface.coefficients.d, 0.25);
    assert_eq!(s.params.surface.coefficients.b, 5.0);
}

#[test]
fn shipped_scenario_files_parse() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read_to_string(&p).unwrap();
            parse(&text, &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= PRESET_FILES.len());
}

#[test]
fn a_section_of_the_other_powertrain_is_refused_key_by_key() {
    // every key written inside the section is named, with the rule
    let text = "format = 2\npreset = \"paper-icem\"\n[battery]\nnominal_voltage_v = 48.0\ncapacity_ah = 20.0\n";
    let m = messages(text, &[]);
    for key in ["battery.nominal_voltage_v", "battery.capacity_ah"] {
        assert!(
            m.iter().any(|s| s.contains(key)
                && s.contains("no [battery] with powertrain = \"icem\" (it has no effect there)")),
            "{key}: {m:?}"
        );
    }
    // the same for an override, and the rule of the electric drive
    let m = messages(
        "format = 2\npreset = \"paper-em\"\n",
        &["engine.inertia_kg_m2=0.2"],
    );
    assert!(
        m.iter().any(|s| s.contains("engine.inertia_kg_m2")
            && s.contains("no [engine] with powertrain = \"em\"")),
        "{m:?}"
    );
    // a section's keys are not caught by a rule whose name they merely start with: `[gear]`
    // is refused for the EM, its `[gearbox]` is its own
    let ok = "format = 2\npreset = \"paper-em\"\n[gearbox]\nratio = 8.0\n";
    assert!(parse(ok, &[]).is_ok(), "{:?}", parse(ok, &[]).err());
}

#[test]
fn an_override_sets_one_item_of_a_list_by_its_index() {
    let o = |v: &[&str]| -> Vec<String> { v.iter().map(|s| s.to_string()).collect() };
    // a rider's phase written in the file: the same as the file edited
    let file = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/throttle-brake-throttle.toml"
    ))
    .unwrap();
    let set = parse(
        &file,
        &o(&[
            "rider.phase[1].brake_front=0.5",
            "rider.phase[2].start_s=13",
        ]),
    )
    .unwrap();
    let edited = file
        .replace("brake_front = 1.0", "brake_front = 0.5")
        .replace("start_s = 12.0", "start_s = 13.0");
    assert_ne!(edited, file);
    let want = parse(&edited, &[]).unwrap();
    assert_eq!(set.sections, want.sections);
    assert_eq!(set.params, want.params);
    // an item of a preset's list: that item changes, the others stay the preset's
    let gears = from_preset("naked-650", &o(&["transmission.ratios[0]=2.9"])).unwrap();
    let preset = preset_params("naked-650").unwrap();
    assert_eq!(gears.params.transmission.ratios[0], 2.9);
    assert_eq!(
        gears.params.transmission.ratios[1..],
        preset.transmission.ratios[1..]
    );
    // and the list's own checks apply to the item, named by its index
    let m = messages(
        "format = 2\npreset = \"paper-icem\"\n",
        &["torque_converter.speed_ratio[3]=0.55"],
    );
    assert_eq!(
        m,
        ["torque_converter.speed_ratio[3] = 0.55: expected a strictly increasing grid"]
    );
}

#[test]
fn an_item_that_is_not_there_is_refused_with_what_is() {
    let m = messages(
        "format = 2\npreset = \"naked-650\"\n",
        &["transmission.ratios[6]=0.9"],
    );
    assert_eq!(
        m,
        ["transmission.ratios[6] = 0.9: expected an index from 0 to 5 (transmission.ratios has 6 items)"]
    );
    let m = messages(
        "format = 2\npreset = \"paper-icem\"\n",
        &["rider.phase[0].throttle=0.5"],
    );
    assert_eq!(
        m,
        ["rider.phase[0].throttle = 0.5: expected an item of a list: rider.phase is no list of the scenario or of its preset (write the list in the file first)"]
    );
    let m = messages(
        "format = 2\n[body]\nmass_kg = 200\n",
        &["body.mass_kg[0]=3"],
    );
    assert_eq!(
        m,
        ["body.mass_kg = 200: expected a list, to take its item [0]"]
    );
    let m = messages("format = 2\n", &["body.mass_kg[0]=3"]);
    assert!(m[0].contains("body.mass_kg is no list"), "{m:?}");
    for bad in [
        "rider.phase[x].throttle=1",
        "rider.phase[1.throttle=1",
        "a[]=1",
        "[0]=1",
    ] {
        let m = messages("format = 2\n", &[bad]);
        assert!(m[0].starts_with("--set = "), "{bad}: {m:?}");
        assert!(m[0].contains("rider.phase[1].brake_front=0.5"), "{m:?}");
    }
}
