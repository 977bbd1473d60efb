//! The FMI 2.0 C interface called in-process, as an importer calls it: the life cycle, the
//! values, and every misuse answered by `fmi2Error` (or a null instance) and a message, never
//! a panic.

use motodyn::cosim::INPUTS;
use motodyn_fmu::description::{
    guid, model_description, scenario_text, RealVar, Variables, SCENARIO_RESOURCE,
};
use motodyn_fmu::*;
use std::ffi::{c_void, CString};
use std::ptr::null;

/// An unpacked FMU's resources for the preset `name` with `overrides`: (directory, its
/// `file:` URI, the scenario text).
fn resources(name: &str, overrides: &[&str]) -> (tempdir::Dir, CString, String) {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let sc = motodyn::scenario::from_preset(name, &o).unwrap();
    let text = scenario_text(&sc).unwrap();
    let dir = tempdir::Dir::new();
    std::fs::write(dir.0.join(SCENARIO_RESOURCE), &text).unwrap();
    let uri = CString::new(format!("file://{}", dir.0.display())).unwrap();
    (dir, uri, text)
}

/// The variable table and the model description of the FMU carrying `text`.
fn described(text: &str) -> (Variables, String) {
    let sc = motodyn::scenario::parse(text, &[]).unwrap();
    let vars = Variables::of(&sc).unwrap();
    let xml = model_description(text, &sc, "test").unwrap();
    (vars, xml)
}

mod tempdir {
    /// A directory removed when dropped.
    pub struct Dir(pub std::path::PathBuf);
    impl Dir {
        pub fn new() -> Self {
            use std::sync::atomic::{AtomicUsize, Ordering};
            static N: AtomicUsize = AtomicUsize::new(0);
            let p = std::env::temp_dir().join(format!(
                "motodyn-fmu-test-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::SeqCst)
            ));
            std::fs::create_dir_all(&p).unwrap();
            Self(p)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn instantiate(uri: &CString, text: &str) -> *mut c_void {
    let g = CString::new(guid(text)).unwrap();
    // SAFETY: valid C strings; no callbacks (the messages are read from the instance)
    unsafe {
        fmi2Instantiate(
            c"test".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            uri.as_ptr(),
            null(),
            0,
            0,
        )
    }
}

fn last_error(c: *mut c_void) -> String {
    // SAFETY: a live instance from fmi2Instantiate
    unsafe {
        (*(c as *mut Instance))
            .last_error
            .clone()
            .unwrap_or_default()
    }
}

fn vr_of(vars: &Variables, name: &str) -> u32 {
    vars.reals
        .iter()
        .position(|v| match *v {
            RealVar::Input(i) => INPUTS[i].name == name,
            RealVar::Output(i) => vars.interface.outputs[i].name == name,
            RealVar::Parameter(i) => vars.interface.parameters[i].0 == name,
        })
        .unwrap_or_else(|| panic!("{name}")) as u32
}

fn get(c: *mut c_void, vr: u32) -> f64 {
    let mut v = f64::NAN;
    // SAFETY: one value reference, room for one value
    assert_eq!(unsafe { fmi2GetReal(c, &vr, 1, &mut v) }, FMI2_OK);
    v
}

fn set(c: *mut c_void, vr: u32, v: f64) -> i32 {
    // SAFETY: one value reference, one value
    unsafe { fmi2SetReal(c, &vr, 1, &v) }
}

#[test]
fn the_life_cycle_steps_the_vehicle_and_reads_its_outputs() {
    let (_dir, uri, text) = resources("paper-icem", &[]);
    // the model description's value references are the binary's
    let (vars, xml) = described(&text);
    assert!(xml.contains(&format!(
        "name=\"speed_km_per_h\" valueReference=\"{}\"",
        vr_of(&vars, "speed_km_per_h")
    )));
    assert!(xml.contains(&guid(&text)));
    let c = instantiate(&uri, &text);
    assert!(!c.is_null());
    let (speed, mass, brake) = (
        vr_of(&vars, "speed_km_per_h"),
        vr_of(&vars, "body.mass_kg"),
        vr_of(&vars, "brake_command_front"),
    );
    assert_eq!(get(c, mass), 165.0);
    assert_eq!(set(c, mass, 250.0), FMI2_OK);
    assert_eq!(fmi2SetupExperiment(c, 1, 1e-8, 0.0, 0, 0.0), FMI2_OK);
    assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
    assert_eq!(fmi2ExitInitializationMode(c), FMI2_OK);
    // a fixed parameter cannot change any more
    assert_eq!(set(c, mass, 300.0), FMI2_ERROR);
    assert!(
        last_error(c).contains("body.mass_kg is a fixed parameter"),
        "{}",
        last_error(c)
    );
    let mut t = 0.0;
    for _ in 0..200 {
        assert_eq!(fmi2DoStep(c, t, 0.01, 1), FMI2_OK);
        t += 0.01;
    }
    let v2 = get(c, speed);
    // the same vehicle run in one piece (250 kg, rtol 1e-8)
    let heavy = motodyn::scenario::from_preset(
        "paper-icem",
        &[
            "body.mass_kg=250".into(),
            "run.rtol=1e-8".into(),
            "run.duration_s=2".into(),
        ],
    )
    .unwrap();
    let whole = motodyn::simulate::simulate(&heavy.vehicle().unwrap(), &heavy.run).unwrap();
    let v_whole = motodyn::units::m_s_to_km_h(whole.samples.last().unwrap().obs.vx_m_s);
    assert!((v2 - v_whole).abs() < 1e-6 * v_whole, "{v2} vs {v_whole}");
    // an input out of its range is refused and the one held stays
    assert_eq!(set(c, brake, 2.0), FMI2_ERROR);
    assert_eq!(
        last_error(c),
        "fmi2SetReal: brake_command_front = 2: expected a number in [0, 1]"
    );
    assert_eq!(get(c, brake), 0.0);
    // communication points follow each other
    assert_eq!(fmi2DoStep(c, 5.0, 0.01, 1), FMI2_ERROR);
    assert!(
        last_error(c).contains("the FMU is at t = 2"),
        "{}",
        last_error(c)
    );
    assert_eq!(fmi2DoStep(c, t, -1.0, 1), FMI2_ERROR);
    assert_eq!(fmi2Terminate(c), FMI2_OK);
    // reset: back to the start values
    assert_eq!(fmi2Reset(c), FMI2_OK);
    assert_eq!(get(c, mass), 165.0);
    // SAFETY: the instance from fmi2Instantiate, not used afterwards
    unsafe { fmi2FreeInstance(c) };
}

#[test]
fn misuse_is_an_fmi_error_with_a_message_never_a_panic() {
    let (_dir, uri, text) = resources("paper-icem", &[]);
    // a wrong GUID, a model-exchange instance, no resources: no instance
    let bad = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    // SAFETY: valid C strings, no callbacks
    let c = unsafe {
        fmi2Instantiate(
            c"x".as_ptr(),
            FMI2_CO_SIMULATION,
            bad.as_ptr(),
            uri.as_ptr(),
            null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
    let g = CString::new(guid(&text)).unwrap();
    // SAFETY: as above
    let c = unsafe { fmi2Instantiate(c"x".as_ptr(), 0, g.as_ptr(), uri.as_ptr(), null(), 0, 0) };
    assert!(c.is_null());
    let nowhere = CString::new("file:///nonexistent/motodyn/resources").unwrap();
    // SAFETY: as above
    let c = unsafe {
        fmi2Instantiate(
            c"x".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            nowhere.as_ptr(),
            null(),
            0,
            0,
        )
    };
    assert!(c.is_null());
    // a null instance
    assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 1), FMI2_ERROR);
    let c = instantiate(&uri, &text);
    let (vars, _) = described(&text);
    // stepping before initialisation, an unknown value reference, a value the scenario refuses
    assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), FMI2_ERROR);
    assert!(last_error(c).contains("not allowed in the Instantiated state"));
    let mut v = 0.0;
    // SAFETY: one value reference, room for one value
    assert_eq!(unsafe { fmi2GetReal(c, &100_000, 1, &mut v) }, FMI2_ERROR);
    assert!(last_error(c).contains("Real value reference 100000"));
    // SAFETY: null arrays with a count are refused, not read
    assert_eq!(
        unsafe { fmi2GetReal(c, null(), 3, std::ptr::null_mut()) },
        FMI2_ERROR
    );
    assert_eq!(set(c, vr_of(&vars, "body.mass_kg"), -5.0), FMI2_OK);
    assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
    assert_eq!(fmi2ExitInitializationMode(c), FMI2_ERROR);
    let e = last_error(c);
    assert!(e.contains("body.mass_kg") && e.contains("-5"), "{e}");
    // a state needs a place to go
    // SAFETY: a null place is refused, not written
    assert_eq!(
        unsafe { fmi2GetFMUstate(c, std::ptr::null_mut()) },
        FMI2_ERROR
    );
    assert!(last_error(c).contains("no place for the state"));
    // unsupported services say so
    assert_eq!(fmi2CancelStep(c), FMI2_ERROR);
    assert!(last_error(c).contains("not supported"));
    assert_eq!(fmi2GetBoolean(c, null(), 0, std::ptr::null_mut()), FMI2_OK);
    assert_eq!(fmi2GetBoolean(c, &0, 1, std::ptr::null_mut()), FMI2_ERROR);
    // SAFETY: the instance, not used afterwards
    unsafe { fmi2FreeInstance(c) };
}

/// Initialise `c` at rtol 1e-8 from t = 0.
fn initialise(c: *mut c_void) {
    assert_eq!(fmi2SetupExperiment(c, 1, 1e-8, 0.0, 0, 0.0), FMI2_OK);
    assert_eq!(fmi2EnterInitializationMode(c), FMI2_OK);
    assert_eq!(fmi2ExitInitializationMode(c), FMI2_OK);
}

/// `n` steps of 0.02 s from `t`; the time reached.
fn step_on(c: *mut c_void, mut t: f64, n: usize) -> f64 {
    for _ in 0..n {
        assert_eq!(fmi2DoStep(c, t, 0.02, 1), FMI2_OK, "{}", last_error(c));
        t += 0.02;
    }
    t
}

/// Input `vr` set to `bad` is refused with a message that contains `says`, and the value it
/// held, `held`, stays.
fn refused(c: *mut c_void, vr: u32, bad: f64, says: &str, held: f64) {
    assert_eq!(set(c, vr, bad), FMI2_ERROR);
    assert!(last_error(c).contains(says), "{}", last_error(c));
    assert_eq!(get(c, vr), held, "the value held stays");
}

/// The FMU of `preset` has no variable `name`.
fn absent(preset: &str, name: &str) {
    let (_d, _u, text) = resources(preset, &[]);
    assert!(!described(&text).1.contains(name), "{preset} has {name}");
}

/// Steps of 0.02 s from `t` to `t + 1` with the front brake at 0.5 after 0.3 s: the bits of
/// the speed and the rear slip after each.
fn brake_from(c: *mut c_void, vars: &Variables, mut t: f64) -> Vec<[u64; 2]> {
    let (speed, slip, brake, throttle) = (
        vr_of(vars, "speed_km_per_h"),
        vr_of(vars, "slip_rear"),
        vr_of(vars, "brake_command_front"),
        vr_of(vars, "throttle_command"),
    );
    let mut seen = Vec::new();
    for k in 0..50 {
        if k == 15 {
            assert_eq!(set(c, throttle, 0.0), FMI2_OK);
            assert_eq!(set(c, brake, 0.5), FMI2_OK);
        }
        assert_eq!(fmi2DoStep(c, t, 0.02, 1), FMI2_OK, "{}", last_error(c));
        t += 0.02;
        seen.push([get(c, speed).to_bits(), get(c, slip).to_bits()]);
    }
    seen
}

#[test]
fn a_state_got_set_and_serialised_rolls_the_fmu_back_bit_for_bit() {
    // the six-speed bike mid-launch: its gear and shift are part of the state
    let (_dir, uri, text) = resources("naked-650", &[]);
    let (vars, xml) = described(&text);
    assert!(xml.contains("canGetAndSetFMUstate=\"true\""));
    assert!(xml.contains("canSerializeFMUstate=\"true\""));
    let c = instantiate(&uri, &text);
    initialise(c);
    let t = step_on(c, 0.0, 100);
    let mut state: *mut c_void = std::ptr::null_mut();
    // SAFETY: a place for a state; the state is this FMU's
    assert_eq!(unsafe { fmi2GetFMUstate(c, &mut state) }, FMI2_OK);
    assert!(!state.is_null());
    let first = brake_from(c, &vars, t);
    // rolled back: the same second again, to the bit
    // SAFETY: the state got above
    assert_eq!(unsafe { fmi2SetFMUstate(c, state) }, FMI2_OK);
    assert_eq!(brake_from(c, &vars, t), first);
    // serialised, and read back by another instance of the same FMU, not yet initialised
    let mut size = 0usize;
    // SAFETY: the state and a place for its size
    assert_eq!(
        unsafe { fmi2SerializedFMUstateSize(c, state, &mut size) },
        FMI2_OK
    );
    assert!(size > 100 && size < 2000, "{size} bytes");
    let mut bytes = vec![0 as std::ffi::c_char; size];
    // too small a buffer is refused with the size needed
    // SAFETY: a buffer of size - 1 bytes, said so
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr(), size - 1) },
        FMI2_ERROR
    );
    assert!(
        last_error(c).contains(&format!("the state takes {size}")),
        "{}",
        last_error(c)
    );
    // SAFETY: a buffer of size bytes
    assert_eq!(
        unsafe { fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr(), size) },
        FMI2_OK
    );
    // SAFETY: the state, freed once; the pointer is set to null
    assert_eq!(unsafe { fmi2FreeFMUstate(c, &mut state) }, FMI2_OK);
    assert!(state.is_null());
    // SAFETY: freeing nothing is nothing
    assert_eq!(unsafe { fmi2FreeFMUstate(c, &mut state) }, FMI2_OK);
    let d = instantiate(&uri, &text);
    let mut read: *mut c_void = std::ptr::null_mut();
    // SAFETY: the bytes written above, and a place for the state
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(d, bytes.as_ptr(), size, &mut read) },
        FMI2_OK,
        "{}",
        last_error(d)
    );
    // SAFETY: the state read above
    assert_eq!(unsafe { fmi2SetFMUstate(d, read) }, FMI2_OK);
    assert_eq!(brake_from(d, &vars, t), first);
    // a state of this instance got again into the same place (overwritten, not leaked)
    let held = read;
    // SAFETY: the place holds this FMU's state
    assert_eq!(unsafe { fmi2GetFMUstate(d, &mut read) }, FMI2_OK);
    assert_eq!(read, held);
    // bytes that are not a state, cut short, or of another FMU: refused with the reason
    let mut other: *mut c_void = std::ptr::null_mut();
    let garbage = [7 as std::ffi::c_char; 64];
    // SAFETY: 64 readable bytes
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(d, garbage.as_ptr(), 64, &mut other) },
        FMI2_ERROR
    );
    assert!(last_error(d).contains("not a motodyn FMU state"));
    // SAFETY: the first half of the bytes
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(d, bytes.as_ptr(), size / 2, &mut other) },
        FMI2_ERROR
    );
    assert!(last_error(d).contains("(truncated?)"), "{}", last_error(d));
    assert!(other.is_null());
    let (_dir2, uri2, text2) = resources("paper-icem", &[]);
    let e = instantiate(&uri2, &text2);
    // SAFETY: the bytes of the six-speed bike's FMU
    assert_eq!(
        unsafe { fmi2DeSerializeFMUstate(e, bytes.as_ptr(), size, &mut other) },
        FMI2_ERROR
    );
    assert!(
        last_error(e).contains(&format!("this one is {}", guid(&text2))),
        "{}",
        last_error(e)
    );
    // and its in-memory state cannot be set on another FMU either
    // SAFETY: a live state of the FMU d (a state of another FMU, refused by its GUID)
    assert_eq!(unsafe { fmi2SetFMUstate(e, read) }, FMI2_ERROR);
    assert!(last_error(e).contains("the state is of the FMU"));
    // SAFETY: the states and instances, each freed once
    unsafe {
        assert_eq!(fmi2FreeFMUstate(d, &mut read), FMI2_OK);
        fmi2FreeInstance(c);
        fmi2FreeInstance(d);
        fmi2FreeInstance(e);
    }
}

#[test]
fn a_failed_step_is_rolled_back_by_the_state_before_it() {
    // the importer's retry: a step that fails (here its budget of solver steps) leaves the
    // instance failed; the state got before it puts it back, and a shorter step goes on
    let (_dir, uri, text) = resources("paper-icem", &["run.max_steps=60"]);
    let c = instantiate(&uri, &text);
    initialise(c);
    let mut state: *mut c_void = std::ptr::null_mut();
    // SAFETY: a place for a state
    assert_eq!(unsafe { fmi2GetFMUstate(c, &mut state) }, FMI2_OK);
    assert_eq!(fmi2DoStep(c, 0.0, 20.0, 1), FMI2_ERROR);
    assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), FMI2_ERROR);
    assert!(
        last_error(c).contains("failed earlier"),
        "{}",
        last_error(c)
    );
    // SAFETY: the state got above
    assert_eq!(unsafe { fmi2SetFMUstate(c, state) }, FMI2_OK);
    assert_eq!(fmi2DoStep(c, 0.0, 0.01, 1), FMI2_OK, "{}", last_error(c));
    // SAFETY: the state and the instance, each freed once
    unsafe {
        assert_eq!(fmi2FreeFMUstate(c, &mut state), FMI2_OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn the_gear_command_is_an_input_of_a_gearbox_fmu_only() {
    let (_dir, uri, text) = resources("naked-650", &[]);
    let (vars, xml) = described(&text);
    let vr = vr_of(&vars, "gear_command");
    assert!(xml.contains(&format!("name=\"gear_command\" valueReference=\"{vr}\"")));
    assert!(xml.contains("causality=\"input\" variability=\"discrete\""));
    let c = instantiate(&uri, &text);
    initialise(c);
    assert_eq!(set(c, vr, 3.0), FMI2_OK);
    step_on(c, 0.0, 50);
    assert_eq!(get(c, vr_of(&vars, "gear")), 3.0, "third gear, held");
    refused(c, vr, 7.0, "a gear from 1 to 6", 3.0);
    // SAFETY: the instance, not used afterwards
    unsafe { fmi2FreeInstance(c) };
    // no gearbox, no gear input
    absent("paper-icem", "gear_command");
}

#[test]
fn the_clutch_command_is_an_input_of_a_lever_clutch_fmu_only() {
    let (_dir, uri, text) = resources("naked-650", &[]);
    let (vars, xml) = described(&text);
    let vr = vr_of(&vars, "clutch_command");
    assert!(xml.contains(&format!("name=\"clutch_command\" valueReference=\"{vr}\"")));
    let c = instantiate(&uri, &text);
    initialise(c);
    assert_eq!(get(c, vr), 0.0, "the lever starts released");
    let (engine, speed) = (
        vr_of(&vars, "engine_speed_rpm"),
        vr_of(&vars, "speed_km_per_h"),
    );
    let (throttle, front) = (
        vr_of(&vars, "throttle_command"),
        vr_of(&vars, "brake_command_front"),
    );
    let t = step_on(c, 0.0, 150);
    // lever pulled, throttle closed, front brake on: the bike stops, the engine runs on (its
    // idle governor holds 1300 rpm less its droop; stalled it would be near 0)
    assert_eq!(set(c, vr, 1.0), FMI2_OK);
    assert_eq!(set(c, throttle, 0.0), FMI2_OK);
    assert_eq!(set(c, front, 0.6), FMI2_OK);
    step_on(c, t, 400);
    assert!(get(c, speed) < 0.1, "{} km/h", get(c, speed));
    assert!(get(c, engine) > 1000.0, "{} rpm", get(c, engine));
    refused(c, vr, 1.5, "clutch_command = 1.5", 1.0);
    // SAFETY: the instance, not used afterwards
    unsafe { fmi2FreeInstance(c) };
    // a torque converter or a centrifugal clutch: no lever
    absent("paper-icem", "clutch_command");
    absent("scooter-125", "clutch_command");
}
