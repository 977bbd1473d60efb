//! Sequential gearbox — docs/model.md §7 (issue 13 item 2): a primary reduction and N gear
//! ratios, shifted by engine speed with a shift time during which the drive is interrupted.

use crate::error::Check;
use crate::units::rpm_to_rad_s;
use serde::{Deserialize, Serialize};

/// Most gears a gearbox may have.
pub const MAX_GEARS: usize = 8;

/// Gearbox parameters as written in scenario files (`[transmission]`, ICEM).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GearboxParams {
    /// Gear ratios (input over output speed), first gear first, strictly falling; empty: no
    /// gearbox (the study's simple gear `gear.ratio`).
    pub ratios: Vec<f64>,
    /// Primary reduction between the crankshaft side and the gearbox input (the total ratio
    /// in gear i is `primary_ratio·ratios[i]`).
    pub primary_ratio: f64,
    /// Efficiency η of the gear mesh (whole gearbox, on the driven side).
    pub efficiency: f64,
    /// Shift time: the drive is interrupted (ignition cut, gearbox in neutral) for this long, s.
    pub shift_time_s: f64,
    /// Engine speed at which the schedule shifts up at full throttle, rpm (0: no automatic
    /// upshift).
    pub upshift_rpm: f64,
    /// Engine speed at which the schedule shifts up at closed throttle, rpm; between closed and
    /// full throttle the upshift speed is linear in the throttle (0: `upshift_rpm` at every
    /// throttle).
    pub part_throttle_upshift_rpm: f64,
    /// Engine speed below which the schedule shifts down, rpm (0: no automatic downshift).
    pub downshift_rpm: f64,
    /// Gear at the start (1 = first).
    pub initial_gear: u32,
}

impl Default for GearboxParams {
    /// No gearbox.
    fn default() -> Self {
        Self {
            ratios: Vec::new(),
            primary_ratio: 1.0,
            efficiency: 1.0,
            shift_time_s: 0.1,
            upshift_rpm: 0.0,
            part_throttle_upshift_rpm: 0.0,
            downshift_rpm: 0.0,
            initial_gear: 1,
        }
    }
}

impl GearboxParams {
    /// Whether a gearbox is configured.
    pub fn present(&self) -> bool {
        !self.ratios.is_empty()
    }

    /// Check ranges and the shift schedule (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        let n = self.ratios.len();
        let shown = || format!("{:?}", self.ratios);
        if n > MAX_GEARS
            || !self
                .ratios
                .iter()
                .all(|r| r.is_finite() && *r > 0.0 && *r <= 100.0)
        {
            c.fail("ratios", shown(), "1 to 8 ratios, each in (0, 100]");
        } else if self.ratios.windows(2).any(|w| w[1] >= w[0]) {
            c.fail(
                "ratios",
                shown(),
                "strictly falling ratios, first gear first",
            );
        }
        c.within("primary_ratio", self.primary_ratio, 1e-3, 1e3);
        c.efficiency("efficiency", self.efficiency);
        c.within("shift_time_s", self.shift_time_s, 0.0, 5.0);
        c.within("upshift_rpm", self.upshift_rpm, 0.0, 1e5);
        c.within("downshift_rpm", self.downshift_rpm, 0.0, 1e5);
        c.within(
            "part_throttle_upshift_rpm",
            self.part_throttle_upshift_rpm,
            0.0,
            1e5,
        );
        if self.part_throttle_upshift_rpm > 0.0
            && !(self.upshift_rpm > 0.0 && self.part_throttle_upshift_rpm <= self.upshift_rpm)
        {
            c.fail_pair(
                ("part_throttle_upshift_rpm", self.part_throttle_upshift_rpm),
                ("upshift_rpm", self.upshift_rpm),
                "part_throttle_upshift_rpm <= upshift_rpm, with an upshift_rpm > 0 (the closed-throttle end of the upshift line)",
            );
        }
        if n > 0 && !(1..=n as u32).contains(&self.initial_gear) {
            c.fail(
                "initial_gear",
                self.initial_gear,
                &format!("an integer in [1, {n}] (the number of ratios)"),
            );
        }
        // no hunting: after an upshift at `up` the engine turns at up·r(i+1)/r(i), which must
        // stay above `down` — for the lowest upshift speed, the closed throttle's if it is set
        let (lowest, key) = if self.part_throttle_upshift_rpm > 0.0 {
            (self.part_throttle_upshift_rpm, "part_throttle_upshift_rpm")
        } else {
            (self.upshift_rpm, "upshift_rpm")
        };
        if lowest > 0.0 && self.downshift_rpm > 0.0 && n >= 2 {
            let worst = self
                .ratios
                .windows(2)
                .map(|w| w[1] / w[0])
                .fold(f64::INFINITY, f64::min);
            if self.downshift_rpm >= lowest * worst {
                c.fail_pair(
                    ("downshift_rpm", self.downshift_rpm),
                    (key, lowest),
                    &format!(
                        "downshift_rpm < {key} × {worst:.4} (the smallest step ratio), so that an upshift does not fall below the downshift speed"
                    ),
                );
            }
        }
        c
    }
}

/// A validated gearbox (SI, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gearbox {
    ratios: [f64; MAX_GEARS],
    /// Number of gears.
    pub gears: usize,
    /// Primary reduction.
    pub primary_ratio: f64,
    /// Mesh efficiency.
    pub efficiency: f64,
    /// Shift time, s.
    pub shift_time_s: f64,
    /// Upshift engine speed at full throttle, rad/s (0: none).
    pub omega_up: f64,
    /// Upshift engine speed at closed throttle, rad/s (0: `omega_up` at every throttle).
    pub omega_up_closed: f64,
    /// Downshift engine speed, rad/s (0: none).
    pub omega_down: f64,
    /// Initial gear index (0 = first).
    pub initial: usize,
}

impl Gearbox {
    /// Build from checked parameters (`None` without ratios).
    pub fn new(p: &GearboxParams) -> Option<Self> {
        if !p.present() {
            return None;
        }
        let mut ratios = [0.0; MAX_GEARS];
        ratios[..p.ratios.len()].copy_from_slice(&p.ratios);
        Some(Self {
            ratios,
            gears: p.ratios.len(),
            primary_ratio: p.primary_ratio,
            efficiency: p.efficiency,
            shift_time_s: p.shift_time_s,
            omega_up: rpm_to_rad_s(p.upshift_rpm),
            omega_up_closed: rpm_to_rad_s(p.part_throttle_upshift_rpm),
            omega_down: rpm_to_rad_s(p.downshift_rpm),
            initial: p.initial_gear as usize - 1,
        })
    }

    /// Total ratio in gear index `g` (0 = first): `primary·ratios[g]`.
    #[inline]
    pub fn total_ratio(&self, g: usize) -> f64 {
        self.primary_ratio * self.ratios[g.min(self.gears - 1)]
    }

    /// The upshift speed at throttle `u`, rad/s: `ω_up` without a closed-throttle speed, else
    /// the line `ω_c + (ω_up − ω_c)·u` (u clamped to [0, 1]; docs/model.md §7).
    #[inline]
    pub fn upshift_speed(&self, u: f64) -> f64 {
        if self.omega_up_closed > 0.0 {
            self.omega_up_closed + (self.omega_up - self.omega_up_closed) * u.clamp(0.0, 1.0)
        } else {
            self.omega_up
        }
    }

    /// Upshift event function at engine speed ω and throttle u in gear `g`: rises through zero
    /// when ω reaches the upshift speed at that throttle (−1 in top gear or without an upshift
    /// speed).
    #[inline]
    pub fn upshift_event(&self, omega: f64, u: f64, g: usize) -> f64 {
        if self.omega_up > 0.0 && g + 1 < self.gears {
            omega - self.upshift_speed(u)
        } else {
            -1.0
        }
    }

    /// Downshift event function: rises through zero when ω falls to the downshift speed (−1
    /// in first gear or without a downshift speed).
    #[inline]
    pub fn downshift_event(&self, omega: f64, g: usize) -> f64 {
        if self.omega_down > 0.0 && g > 0 {
            self.omega_down - omega
        } else {
            -1.0
        }
    }
}
