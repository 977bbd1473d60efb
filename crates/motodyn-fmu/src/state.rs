//! A serialised FMU state (`fmi2SerializeFMUstate`, `docs/fmu.md`): the FMU's GUID, the
//! instance's phase, every parameter's value (and whether the importer set it), the inputs,
//! the experiment's tolerance and start time, and the co-simulation's [`CoState`] (time,
//! states, mode, the solver's next step and statistics). The vehicle itself is not in the bytes: it is rebuilt
//! from the FMU's scenario and those parameters when the bytes are read back, so a state
//! is about a kilobyte (ten bytes a parameter), and only the FMU that wrote it reads it.
//!
//! Layout, little-endian: the 16 bytes `motodyn FMUstate`, the format version (`u32`), the
//! GUID (`u32` length, UTF-8), then the fields in the order of [`Saved`]; an `Option` is a
//! `u8` 0 or 1 before its value, a list a `u32` count before its items, a real its IEEE-754
//! bits (every value comes back to the bit).

use motodyn::chassis::body::LiftOff;
use motodyn::cosim::{CoInputs, CoState, ParamValue};
use motodyn::solver::SolverStats;
use motodyn::vehicle::Mode;

const MAGIC: &[u8; 16] = b"motodyn FMUstate";
/// Version of the layout.
pub const VERSION: u32 = 3;

/// What a serialised state holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Saved {
    /// GUID of the FMU that saved it.
    pub guid: String,
    /// The instance's phase (the code of `lib.rs`'s `Phase`).
    pub phase: u8,
    /// Parameters set since the co-simulation was built.
    pub dirty: bool,
    /// `fmi2SetupExperiment`'s tolerance, if defined.
    pub tolerance: Option<f64>,
    /// The experiment's start time, s.
    pub start_time: f64,
    /// Every parameter's value, and whether the importer set it.
    pub params: Vec<(ParamValue, bool)>,
    /// The inputs as the importer set them.
    pub inputs: CoInputs,
    /// The co-simulation's state.
    pub co: CoState,
}

fn put_u8(out: &mut Vec<u8>, v: u8) {
    out.push(v);
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_u64(out: &mut Vec<u8>, v: u64) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_f64(out: &mut Vec<u8>, v: f64) {
    put_u64(out, v.to_bits());
}

fn put_opt_f64(out: &mut Vec<u8>, v: Option<f64>) {
    match v {
        Some(x) => {
            put_u8(out, 1);
            put_f64(out, x);
        }
        None => put_u8(out, 0),
    }
}

fn put_inputs(out: &mut Vec<u8>, i: &CoInputs) {
    for v in i.to_array() {
        put_f64(out, v);
    }
}

/// The bytes of `s`.
pub fn encode(s: &Saved) -> Vec<u8> {
    let mut out = Vec::with_capacity(512);
    out.extend_from_slice(MAGIC);
    put_u32(&mut out, VERSION);
    put_u32(&mut out, s.guid.len() as u32);
    out.extend_from_slice(s.guid.as_bytes());
    put_u8(&mut out, s.phase);
    put_u8(&mut out, s.dirty as u8);
    put_opt_f64(&mut out, s.tolerance);
    put_f64(&mut out, s.start_time);
    put_u32(&mut out, s.params.len() as u32);
    for (v, set) in &s.params {
        match *v {
            ParamValue::Real(x) => {
                put_u8(&mut out, 0);
                put_f64(&mut out, x);
            }
            ParamValue::Integer(i) => {
                put_u8(&mut out, 1);
                put_u64(&mut out, i as u64);
            }
        }
        put_u8(&mut out, *set as u8);
    }
    put_inputs(&mut out, &s.inputs);
    let co = &s.co;
    put_u64(&mut out, co.layout);
    put_f64(&mut out, co.t);
    put_u32(&mut out, co.y.len() as u32);
    for &v in &co.y {
        put_f64(&mut out, v);
    }
    let m = &co.mode;
    put_u8(
        &mut out,
        match m.lift {
            LiftOff::None => 0,
            LiftOff::Front => 1,
            LiftOff::Rear => 2,
        },
    );
    for g in m.seg {
        put_u64(&mut out, g as u64);
    }
    put_u64(&mut out, m.phase as u64);
    put_f64(&mut out, m.phase_start_s);
    put_u64(&mut out, m.gear as u64);
    put_opt_f64(&mut out, m.shift_end_s);
    put_opt_f64(&mut out, m.ramp_end_s);
    put_u8(&mut out, m.downshift as u8);
    put_u64(&mut out, m.converter as u64);
    put_u64(&mut out, m.window as u64);
    put_f64(&mut out, co.next_step_s);
    put_f64(&mut out, co.rtol);
    let st = &co.stats;
    for v in [
        st.events,
        st.steps,
        st.rejected_steps,
        st.rhs_evaluations,
        st.jacobians,
        st.factorisations,
    ] {
        put_u64(&mut out, v as u64);
    }
    put_inputs(&mut out, &co.inputs);
    for v in co.commands {
        put_f64(&mut out, v);
    }
    match co.road_inputs {
        Some((grade, scale)) => {
            put_u8(&mut out, 1);
            put_f64(&mut out, grade);
            put_f64(&mut out, scale);
        }
        None => put_u8(&mut out, 0),
    }
    out
}

/// Reads the fields of [`encode`] in order; each error says which field and where.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(format!(
                "the state ends after {} bytes, in the middle of {what} (truncated?)",
                self.bytes.len()
            ));
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.take(1, what)?[0])
    }

    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        let b = self.take(8, what)?;
        Ok(u64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    fn usize(&mut self, what: &str) -> Result<usize, String> {
        let v = self.u64(what)?;
        usize::try_from(v).map_err(|_| format!("{what} = {v}: too large"))
    }

    fn f64(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64(what)?))
    }

    fn flag(&mut self, what: &str) -> Result<bool, String> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(format!(
                "{what} = {v} at byte {}: expected 0 or 1",
                self.at - 1
            )),
        }
    }

    fn opt_f64(&mut self, what: &str) -> Result<Option<f64>, String> {
        Ok(if self.flag(what)? {
            Some(self.f64(what)?)
        } else {
            None
        })
    }

    fn inputs(&mut self, what: &str) -> Result<CoInputs, String> {
        Ok(CoInputs {
            throttle: self.f64(what)?,
            brake_front: self.f64(what)?,
            brake_rear: self.f64(what)?,
            grade_percent: self.f64(what)?,
            friction_scale: self.f64(what)?,
            gear: self.f64(what)?,
            clutch: self.f64(what)?,
        })
    }
}

/// The state in `bytes`, as [`encode`] wrote it. Only the layout is checked here; the
/// values are checked where they are put back (the GUID against the FMU's, the parameters
/// against its list, the co-simulation's state by [`motodyn::cosim::CoSimulation::restore`]).
pub fn decode(bytes: &[u8]) -> Result<Saved, String> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(
            "these bytes are not a motodyn FMU state (they do not start with `motodyn FMUstate`)"
                .into(),
        );
    }
    let mut r = Reader {
        bytes,
        at: MAGIC.len(),
    };
    let version = r.u32("the version")?;
    if version != VERSION {
        return Err(format!(
            "a state of layout version {version}: this FMU reads version {VERSION}"
        ));
    }
    let n = r.u32("the GUID's length")? as usize;
    let guid = std::str::from_utf8(r.take(n, "the GUID")?)
        .map_err(|_| "the GUID is not UTF-8".to_string())?
        .to_string();
    let phase = r.u8("the phase")?;
    let dirty = r.flag("the parameters' flag")?;
    let tolerance = r.opt_f64("the tolerance")?;
    let start_time = r.f64("the start time")?;
    let count = r.u32("the number of parameters")? as usize;
    let mut params = Vec::with_capacity(count.min(bytes.len()));
    for k in 0..count {
        let what = format!("parameter {k}");
        let v = match r.u8(&what)? {
            0 => ParamValue::Real(r.f64(&what)?),
            1 => ParamValue::Integer(r.u64(&what)? as i64),
            t => {
                return Err(format!(
                    "{what}: type {t}: expected 0 (Real) or 1 (Integer)"
                ))
            }
        };
        params.push((v, r.flag(&what)?));
    }
    let inputs = r.inputs("the inputs")?;
    let layout = r.u64("the state layout")?;
    let t = r.f64("the time")?;
    let n = r.u32("the number of states")? as usize;
    let mut y = Vec::with_capacity(n.min(bytes.len()));
    for k in 0..n {
        y.push(r.f64(&format!("state {k}"))?);
    }
    let lift = match r.u8("the lift-off mode")? {
        0 => LiftOff::None,
        1 => LiftOff::Front,
        2 => LiftOff::Rear,
        v => return Err(format!("lift-off mode {v}: expected 0, 1 or 2")),
    };
    let mut seg = [0; 3];
    for s in &mut seg {
        *s = r.usize("a route segment")?;
    }
    let mode = Mode {
        lift,
        seg,
        phase: r.usize("the rider's phase")?,
        phase_start_s: r.f64("the phase's start")?,
        gear: r.usize("the gear")?,
        shift_end_s: r.opt_f64("the shift's end")?,
        ramp_end_s: r.opt_f64("the ramp's end")?,
        downshift: r.flag("the last shift's direction")?,
        converter: r.usize("the converter's piece")?,
        window: r.usize("the engine's speed-window piece")?,
    };
    let next_step_s = r.f64("the next step")?;
    let rtol = r.f64("the tolerance in use")?;
    let stats = SolverStats {
        events: r.usize("the statistics")?,
        steps: r.usize("the statistics")?,
        rejected_steps: r.usize("the statistics")?,
        rhs_evaluations: r.usize("the statistics")?,
        jacobians: r.usize("the statistics")?,
        factorisations: r.usize("the statistics")?,
    };
    let co_inputs = r.inputs("the inputs held")?;
    let commands = [
        r.f64("the commands")?,
        r.f64("the commands")?,
        r.f64("the commands")?,
        r.f64("the commands")?,
        r.f64("the commands")?,
    ];
    let road_inputs = if r.flag("the road's inputs")? {
        Some((r.f64("the road's grade")?, r.f64("the road's friction")?))
    } else {
        None
    };
    if r.at != bytes.len() {
        return Err(format!(
            "{} bytes after the end of the state (at byte {})",
            bytes.len() - r.at,
            r.at
        ));
    }
    Ok(Saved {
        guid,
        phase,
        dirty,
        tolerance,
        start_time,
        params,
        inputs,
        co: CoState {
            layout,
            t,
            y,
            mode,
            next_step_s,
            rtol,
            stats,
            inputs: co_inputs,
            commands,
            road_inputs,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Saved {
        Saved {
            guid: "{01234567-89ab-cdef-0123-456789abcdef}".into(),
            phase: 2,
            dirty: false,
            tolerance: Some(1e-8),
            start_time: 0.5,
            params: vec![
                (ParamValue::Real(165.0), true),
                (ParamValue::Integer(-3), false),
                (ParamValue::Real(f64::MIN_POSITIVE), false),
            ],
            inputs: CoInputs {
                throttle: 1.0,
                brake_front: 0.25,
                brake_rear: 0.0,
                grade_percent: -4.0,
                friction_scale: 0.7,
                gear: 4.0,
                clutch: 0.25,
            },
            co: CoState {
                layout: 0x0123_4567_89ab_cdef,
                t: 2.0000000000000004,
                y: vec![0.1, -0.0, 1.0 / 3.0, 1e300],
                mode: Mode {
                    lift: LiftOff::Rear,
                    seg: [0, 0, 0],
                    phase: 0,
                    phase_start_s: 0.0,
                    gear: 3,
                    shift_end_s: Some(2.05),
                    ramp_end_s: None,
                    downshift: true,
                    converter: 7,
                    window: 3,
                },
                next_step_s: 1.5e-3,
                rtol: 1e-8,
                stats: SolverStats {
                    events: 4,
                    steps: 250,
                    rejected_steps: 30,
                    rhs_evaluations: 1600,
                    jacobians: 250,
                    factorisations: 280,
                },
                inputs: CoInputs {
                    throttle: 0.5,
                    brake_front: 0.25,
                    brake_rear: 0.0,
                    grade_percent: -4.0,
                    friction_scale: 0.7,
                    gear: 4.0,
                    clutch: 0.25,
                },
                commands: [1.0, 0.0, 0.0, 4.0, 0.25],
                road_inputs: Some((-4.0, 0.7)),
            },
        }
    }

    #[test]
    fn a_state_reads_back_to_the_bit_and_its_size_is_the_fields() {
        let s = example();
        let bytes = encode(&s);
        // 16 magic + 4 version + 4 + 38 GUID + 2 + 9 tolerance + 8 start + 4 + 3 × 10 params
        // + 56 inputs + 8 layout + 8 t + 4 + 4 × 8 y + 1 + 24 + 8 + 8 + 8 + 9 + 1 + 1 + 8 + 8
        // + 8 + 8 + 48 stats
        // + 56 inputs + 40 commands + 17 road
        let fields = [
            16, 4, 4, 38, 2, 9, 8, 4, 30, 56, 8, 8, 4, 32, 1, 24, 8, 8, 8, 9, 1, 1, 8, 8, 8, 8, 48,
            56, 40, 17,
        ];
        assert_eq!(bytes.len(), fields.iter().sum::<usize>());
        let back = decode(&bytes).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.co.y[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(encode(&back), bytes);
    }

    #[test]
    fn bytes_that_are_not_a_whole_state_are_refused_with_the_reason() {
        let bytes = encode(&example());
        assert!(decode(b"PK\x03\x04")
            .unwrap_err()
            .contains("not a motodyn FMU state"));
        // every truncation says where it ends; none panics
        for n in 0..bytes.len() {
            let e = decode(&bytes[..n]).unwrap_err();
            assert!(
                e.contains("not a motodyn FMU state") || e.contains("(truncated?)"),
                "{n}: {e}"
            );
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode(&longer)
            .unwrap_err()
            .contains("1 bytes after the end"));
        let mut other = bytes.clone();
        other[16..20].copy_from_slice(&1u32.to_le_bytes());
        assert_eq!(
            decode(&other).unwrap_err(),
            "a state of layout version 1: this FMU reads version 3"
        );
        // a flag that is neither 0 nor 1 (the `dirty` byte after the GUID and the phase)
        let mut flag = bytes.clone();
        flag[16 + 4 + 4 + 38 + 1] = 7;
        assert!(decode(&flag).unwrap_err().contains("expected 0 or 1"));
    }
}
