//! Generic engine — docs/model.md §5, paper eqs. (1)–(7).

use super::pieces;
use crate::error::Check;
use crate::real::Real;
use crate::units::rpm_to_rad_s;
use serde::{Deserialize, Serialize};

/// Engine type, choosing the power coefficients p = (p1, p2, p3) of eq. (3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EngineKind {
    /// Spark ignition, p = (1, 1, 1).
    SparkIgnition,
    /// Diesel, p = (0.6526, 1.6948, 1.3474).
    Diesel,
    /// User coefficients from `power_coefficients`.
    Custom,
}

/// Engine parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineParams {
    /// Engine type.
    pub kind: EngineKind,
    /// Power coefficients (p1, p2, p3), used when `kind = "custom"`.
    pub power_coefficients: [f64; 3],
    /// Maximum power Pmax, W.
    pub max_power_w: f64,
    /// Speed at maximum power Ω0, rpm.
    pub speed_at_max_power_rpm: f64,
    /// Maximum speed, rpm.
    pub max_speed_rpm: f64,
    /// Stall speed, rpm.
    pub stall_speed_rpm: f64,
    /// Width ωthr of the linear torque fades at stall and maximum speed, rpm.
    pub speed_threshold_rpm: f64,
    /// Engine inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// Throttle time constant τe, s (0 = no lag).
    pub throttle_time_constant_s: f64,
    /// Initial throttle u(0) ∈ [0, 1].
    pub initial_throttle: f64,
    /// Initial engine speed, rpm (the paper's Ω = 800 rpm).
    pub initial_speed_rpm: f64,
    /// Swept volume Vd, cm³, for the friction torque (0 = no friction, the study's engine).
    pub displacement_cm3: f64,
    /// Friction mean effective pressure `fmep = a0 + a1·N + a2·N²` (N in 1000 rpm), kPa:
    /// `[a0, a1, a2]` (docs/model.md §5).
    pub friction_mep_kpa: [f64; 3],
    /// Idle speed the idle governor holds with the throttle closed, rpm (0 = no governor).
    pub idle_speed_rpm: f64,
    /// Speed band below idle over which the governor opens the throttle fully, rpm.
    pub idle_band_rpm: f64,
}

impl Default for EngineParams {
    /// The paper preset values (docs/model.md §5).
    fn default() -> Self {
        Self {
            kind: EngineKind::SparkIgnition,
            power_coefficients: [1.0, 1.0, 1.0],
            max_power_w: 100e3,
            speed_at_max_power_rpm: 5500.0,
            max_speed_rpm: 7000.0,
            stall_speed_rpm: 200.0,
            speed_threshold_rpm: 20.0,
            inertia_kg_m2: 0.2,
            throttle_time_constant_s: 0.2,
            initial_throttle: 0.0,
            initial_speed_rpm: 800.0,
            displacement_cm3: 0.0,
            friction_mep_kpa: [97.0, 15.0, 5.0],
            idle_speed_rpm: 0.0,
            idle_band_rpm: 200.0,
        }
    }
}

impl EngineParams {
    /// Coefficients p actually used.
    pub fn coefficients(&self) -> [f64; 3] {
        match self.kind {
            EngineKind::SparkIgnition => [1.0, 1.0, 1.0],
            EngineKind::Diesel => [0.6526, 1.6948, 1.3474],
            EngineKind::Custom => self.power_coefficients,
        }
    }

    /// Check ranges and eqs. (4)–(5) (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.positive("max_power_w", self.max_power_w);
        c.positive("speed_at_max_power_rpm", self.speed_at_max_power_rpm);
        c.positive("max_speed_rpm", self.max_speed_rpm);
        c.non_negative("stall_speed_rpm", self.stall_speed_rpm);
        c.positive("speed_threshold_rpm", self.speed_threshold_rpm);
        c.positive("inertia_kg_m2", self.inertia_kg_m2);
        c.non_negative("throttle_time_constant_s", self.throttle_time_constant_s);
        c.within("initial_throttle", self.initial_throttle, 0.0, 1.0);
        c.non_negative("initial_speed_rpm", self.initial_speed_rpm);
        c.within("displacement_cm3", self.displacement_cm3, 0.0, 1e5);
        if !self
            .friction_mep_kpa
            .iter()
            .all(|a| a.is_finite() && (0.0..=1e4).contains(a))
        {
            c.fail(
                "friction_mep_kpa",
                format!("{:?}", self.friction_mep_kpa),
                "three numbers in [0, 1e4] (kPa, kPa per 1000 rpm, kPa per (1000 rpm)²)",
            );
        }
        c.within("idle_speed_rpm", self.idle_speed_rpm, 0.0, 1e5);
        c.within("idle_band_rpm", self.idle_band_rpm, 1.0, 1e5);
        if self.max_speed_rpm.is_finite()
            && self.stall_speed_rpm.is_finite()
            && self.max_speed_rpm <= self.stall_speed_rpm
        {
            c.fail_pair(
                ("stall_speed_rpm", self.stall_speed_rpm),
                ("max_speed_rpm", self.max_speed_rpm),
                "stall_speed_rpm < max_speed_rpm",
            );
        }
        let [p1, p2, p3] = self.coefficients();
        if ![p1, p2, p3].iter().all(|p| p.is_finite()) {
            c.fail(
                "power_coefficients",
                format!("{:?}", [p1, p2, p3]),
                "three finite numbers",
            );
        } else {
            // eq. (4): p1 + p2 − p3 = 1 (torque at Ω0 equals Pmax/Ω0); eq. (5): p1 + 2p2 − 3p3 = 0
            // (power has its maximum at Ω0). Tolerance covers the 4-digit diesel values.
            let e4 = p1 + p2 - p3 - 1.0;
            let e5 = p1 + 2.0 * p2 - 3.0 * p3;
            if e4.abs() > 1e-3 || e5.abs() > 1e-3 {
                c.fail(
                    "power_coefficients",
                    format!("[{p1}, {p2}, {p3}]"),
                    "p1 + p2 - p3 = 1 and p1 + 2*p2 - 3*p3 = 0 (paper eqs. 4-5)",
                );
            }
        }
        c
    }
}

/// A validated engine (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Engine {
    /// Tpp = Pmax/Ω0, N·m.
    pub torque_at_max_power_n_m: f64,
    /// Ω0, rad/s.
    pub omega0: f64,
    /// Maximum speed, rad/s.
    pub omega_max: f64,
    /// Stall speed, rad/s.
    pub omega_stall: f64,
    /// Fade width, rad/s.
    pub omega_thr: f64,
    /// p1, p2, p3.
    pub p: [f64; 3],
    /// Inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// τe, s.
    pub tau_s: f64,
    /// Friction torque per unit fmep, `Vd/(4π)` (four-stroke), m³; 0 without friction.
    pub friction_volume_m3: f64,
    /// fmep coefficients in Pa per (1000 rpm)^k.
    pub fmep_pa: [f64; 3],
    /// Idle speed, rad/s (0: no governor).
    pub omega_idle: f64,
    /// Governor band, rad/s.
    pub omega_band: f64,
}

/// Speed of the sign regularisation of the engine friction torque, rad/s: the friction of an
/// engine at rest is zero and rises to its full value within a few rad/s (docs/model.md §5).
pub const ENGINE_FRICTION_REFERENCE_SPEED_RAD_S: f64 = 1.0;

impl Engine {
    /// Build from checked parameters.
    pub fn new(p: &EngineParams) -> Self {
        let omega0 = rpm_to_rad_s(p.speed_at_max_power_rpm);
        Self {
            torque_at_max_power_n_m: p.max_power_w / omega0,
            omega0,
            omega_max: rpm_to_rad_s(p.max_speed_rpm),
            omega_stall: rpm_to_rad_s(p.stall_speed_rpm),
            omega_thr: rpm_to_rad_s(p.speed_threshold_rpm),
            p: p.coefficients(),
            inertia_kg_m2: p.inertia_kg_m2,
            tau_s: p.throttle_time_constant_s,
            friction_volume_m3: p.displacement_cm3 * 1e-6 / (4.0 * std::f64::consts::PI),
            fmep_pa: p.friction_mep_kpa.map(|a| a * 1e3),
            omega_idle: rpm_to_rad_s(p.idle_speed_rpm),
            omega_band: rpm_to_rad_s(p.idle_band_rpm),
        }
    }

    /// Whether the engine has friction (a displacement).
    #[inline]
    pub fn has_friction(&self) -> bool {
        self.friction_volume_m3 > 0.0
    }

    /// Friction and pumping torque `Tf = Vd·fmep(N)/(4π)·tanh(ω/ωf)`, `fmep = a0 + a1·N +
    /// a2·N²` with N the speed in 1000 rpm (the Barnes-Moss form, Heywood 1988 §13.6), N·m;
    /// it opposes rotation and vanishes at rest (docs/model.md §5).
    #[inline]
    pub fn friction_torque<S: Real>(&self, omega: S) -> S {
        if !self.has_friction() {
            return S::cst(0.0);
        }
        let n = omega.abs() * (60.0 / (2.0 * std::f64::consts::PI * 1000.0));
        let [a0, a1, a2] = self.fmep_pa;
        let fmep = (n * a2 + a1) * n + a0;
        fmep * self.friction_volume_m3 * (omega / ENGINE_FRICTION_REFERENCE_SPEED_RAD_S).tanh()
    }

    /// Throttle command with the idle governor: `max(u_rider, clamp((ωidle − ω)/ωband, 0, 1))`
    /// (a proportional governor; without one, the rider's command).
    #[inline]
    pub fn throttle_command<S: Real>(&self, omega: S, rider: S) -> S {
        if self.omega_idle <= 0.0 {
            return rider;
        }
        let gov = (omega.sub_from(self.omega_idle) / self.omega_band).clamp(0.0, 1.0);
        if gov.re() > rider.re() {
            gov
        } else {
            rider
        }
    }

    /// Full-throttle torque `Tmax(ω) = Tpp·(p1 + p2·w − p3·w²)`, `w = ω/Ω0` — eqs. (2), (3), (7)
    /// (eq. (3) corrected: "=" where the paper prints "+").
    #[inline]
    pub fn full_throttle_torque<S: Real>(&self, omega: S) -> S {
        let w = omega / self.omega0;
        (S::cst(self.p[0]) + w * self.p[1] - w * self.p[2] * w) * self.torque_at_max_power_n_m
    }

    /// Operating-range factor: fades linearly to zero over ωthr below stall and above
    /// the maximum speed (docs/model.md §5).
    #[inline]
    pub fn speed_window<S: Real>(&self, omega: S) -> S {
        self.fade_in(omega).clamp(0.0, 1.0) * self.fade_out(omega).clamp(0.0, 1.0)
    }

    /// The window's rising line `(ω − (ωstall − ωthr))/ωthr` (unclamped).
    #[inline(always)]
    fn fade_in<S: Real>(&self, omega: S) -> S {
        (omega - (self.omega_stall - self.omega_thr)) / self.omega_thr
    }

    /// The window's falling line `((ωmax + ωthr) − ω)/ωthr` (unclamped).
    #[inline(always)]
    fn fade_out<S: Real>(&self, omega: S) -> S {
        (-omega + (self.omega_max + self.omega_thr)) / self.omega_thr
    }

    /// The kinks of the speed window, rad/s, increasing (`docs/model.md` §5.1): the fade-in
    /// `ωstall − ωthr … ωstall` and the fade-out `ωmax … ωmax + ωthr` begin and end there.
    /// Piece `j` of the window lies between kinks `j − 1` and `j` (five pieces).
    #[inline]
    pub fn window_kinks(&self) -> [f64; 4] {
        [
            self.omega_stall - self.omega_thr,
            self.omega_stall,
            self.omega_max,
            self.omega_max + self.omega_thr,
        ]
    }

    /// The piece of the speed window at ω: the first whose upper kink is at or above ω.
    pub fn window_piece_at(&self, omega: f64) -> usize {
        pieces::piece_of(&self.window_kinks(), |k| omega - k)
    }

    /// Whether piece `piece` of the window holds at ω, its kinks included.
    pub fn window_holds(&self, piece: usize, omega: f64) -> bool {
        pieces::holds(&self.window_kinks(), piece, |k| omega - k)
    }

    /// The two event functions of the window's piece `piece`: ω falling through its lower
    /// kink (`k_lo − ω`) and rising through its upper one (`ω − k_hi`); −1 where there is none.
    pub fn window_events(&self, piece: usize, omega: f64) -> (f64, f64) {
        pieces::events(&self.window_kinks(), piece, |k| omega - k)
    }

    /// [`Engine::speed_window`] on piece `piece` (`docs/model.md` §5.1): that piece's line,
    /// extended past its kinks, so that a step ending on a kink sees a smooth law; inside the
    /// piece it is `speed_window` to the bit. Beyond the neighbouring pieces it is
    /// `speed_window` itself.
    #[inline]
    pub fn speed_window_on<S: Real>(&self, omega: S, piece: usize) -> S {
        if !pieces::near(&self.window_kinks(), piece, omega.re()) {
            return self.speed_window(omega);
        }
        match piece {
            1 => self.fade_in(omega),
            2 => S::cst(1.0),
            3 => self.fade_out(omega),
            // 0 and 4: below the fade-in, above the fade-out
            _ => S::cst(0.0),
        }
    }

    /// [`Engine::torque`] with the speed window on piece `piece` ([`Engine::speed_window_on`]).
    #[inline]
    pub fn torque_on<S: Real>(&self, omega: S, throttle: S, piece: usize) -> S {
        throttle * self.full_throttle_torque(omega) * self.speed_window_on(omega, piece)
    }

    /// Shaft torque `T = u·Tmax(ω)·window(ω)` at throttle u, N·m.
    #[inline]
    pub fn torque<S: Real>(&self, omega: S, throttle: S) -> S {
        throttle * self.full_throttle_torque(omega) * self.speed_window(omega)
    }

    /// Throttle lag `du/dt = (u_cmd − u)/τe` (docs/model.md §5); only used when τe > 0.
    #[inline]
    pub fn throttle_rate<S: Real>(&self, throttle: S, command: S) -> S {
        (command - throttle) / self.tau_s
    }
}
