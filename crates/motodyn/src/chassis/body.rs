//! Vehicle body: longitudinal motion, aerodynamic drag and quasi-static load transfer —
//! docs/model.md §11, paper eqs. (17)–(22).

use crate::error::Check;
use crate::real::Real;
use crate::road::Grade;
use serde::{Deserialize, Serialize};

/// Body parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyParams {
    /// Vehicle mass m (rider included), kg.
    pub mass_kg: f64,
    /// Height h of the centre of gravity above the ground, m.
    pub cg_height_m: f64,
    /// Horizontal distance a from the CG to the front axle, m.
    pub cg_to_front_axle_m: f64,
    /// Horizontal distance b from the CG to the rear axle, m.
    pub cg_to_rear_axle_m: f64,
    /// Number n of wheels on each axle (1 for a motorcycle).
    pub wheels_per_axle: u32,
    /// Frontal area A, m².
    pub frontal_area_m2: f64,
    /// Drag coefficient Cd.
    pub drag_coefficient: f64,
    /// Air density ρ, kg/m³.
    pub air_density_kg_m3: f64,
    /// Gravitational acceleration g, m/s².
    pub gravity_m_s2: f64,
    /// Road grade β, degrees (uphill positive).
    pub grade_deg: f64,
    /// Headwind speed vw, km/h (positive blows against the vehicle).
    pub headwind_km_per_h: f64,
}

impl Default for BodyParams {
    /// The paper's values (docs/model.md §11) with the ICEM mass.
    fn default() -> Self {
        Self {
            mass_kg: 165.0,
            cg_height_m: 0.5,
            cg_to_front_axle_m: 1.4,
            cg_to_rear_axle_m: 1.6,
            wheels_per_axle: 1,
            frontal_area_m2: 3.0,
            drag_coefficient: 0.4,
            air_density_kg_m3: 1.18,
            gravity_m_s2: 9.81,
            grade_deg: 0.0,
            headwind_km_per_h: 0.0,
        }
    }
}

impl BodyParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.positive("mass_kg", self.mass_kg);
        c.non_negative("cg_height_m", self.cg_height_m);
        c.finite("cg_to_front_axle_m", self.cg_to_front_axle_m);
        c.finite("cg_to_rear_axle_m", self.cg_to_rear_axle_m);
        if self.cg_to_front_axle_m.is_finite() && self.cg_to_rear_axle_m.is_finite() {
            if self.cg_to_front_axle_m < 0.0 {
                c.fail(
                    "cg_to_front_axle_m",
                    crate::error::num(self.cg_to_front_axle_m),
                    "a number >= 0 (CG behind the front axle)",
                );
            }
            if self.cg_to_rear_axle_m < 0.0 {
                c.fail(
                    "cg_to_rear_axle_m",
                    crate::error::num(self.cg_to_rear_axle_m),
                    "a number >= 0 (CG ahead of the rear axle)",
                );
            }
            if self.cg_to_front_axle_m + self.cg_to_rear_axle_m <= 0.0 {
                c.fail_pair(
                    ("cg_to_front_axle_m", self.cg_to_front_axle_m),
                    ("cg_to_rear_axle_m", self.cg_to_rear_axle_m),
                    "a wheelbase cg_to_front_axle_m + cg_to_rear_axle_m > 0",
                );
            }
        }
        if !(1..=4).contains(&self.wheels_per_axle) {
            c.fail(
                "wheels_per_axle",
                self.wheels_per_axle,
                "an integer in [1, 4]",
            );
        }
        c.non_negative("frontal_area_m2", self.frontal_area_m2);
        c.non_negative("drag_coefficient", self.drag_coefficient);
        c.non_negative("air_density_kg_m3", self.air_density_kg_m3);
        c.positive("gravity_m_s2", self.gravity_m_s2);
        c.within("grade_deg", self.grade_deg, -45.0, 45.0);
        c.within("headwind_km_per_h", self.headwind_km_per_h, -400.0, 400.0);
        c
    }
}

/// Which axle, if any, has left the ground (docs/model.md §11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LiftOff {
    /// Both wheels on the ground.
    #[default]
    None,
    /// Front wheel off the ground (wheelie).
    Front,
    /// Rear wheel off the ground (stoppie).
    Rear,
}

/// Solution of the load-transfer loop Fz ↔ Fx ↔ dvx/dt (docs/model.md §11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadTransfer<S = f64> {
    /// Normal load per front wheel, N.
    pub fz_front_n: S,
    /// Normal load per rear wheel, N.
    pub fz_rear_n: S,
    /// Ground force per front wheel, N.
    pub fx_front_n: S,
    /// Ground force per rear wheel, N.
    pub fx_rear_n: S,
    /// Longitudinal acceleration dvx/dt, m/s².
    pub accel_m_s2: S,
    /// Lift-off state.
    pub lift_off: LiftOff,
    /// Resultant ground force `S = n·(Fxf + Fxr)`, N.
    pub resultant_n: S,
}

impl<S: Real> LoadTransfer<S> {
    /// The values (derivatives dropped).
    #[inline]
    pub fn values(&self) -> LoadTransfer {
        LoadTransfer {
            fz_front_n: self.fz_front_n.re(),
            fz_rear_n: self.fz_rear_n.re(),
            fx_front_n: self.fx_front_n.re(),
            fx_rear_n: self.fx_rear_n.re(),
            accel_m_s2: self.accel_m_s2.re(),
            lift_off: self.lift_off,
            resultant_n: self.resultant_n.re(),
        }
    }
}

/// A validated body (SI). Gravity, air density, wind and grade belong to the road
/// ([`crate::road::Environment`], [`crate::road::Segment`]) and are passed in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Mass, kg.
    pub mass_kg: f64,
    /// CG height, m.
    pub h_m: f64,
    /// CG to front axle, m.
    pub a_m: f64,
    /// CG to rear axle, m.
    pub b_m: f64,
    /// Wheels per axle.
    pub n: f64,
    /// ½·Cd·ρ·A, kg/m (the environment's air density included).
    pub drag_factor_kg_m: f64,
    /// g, m/s² (the environment's).
    pub g_m_s2: f64,
    /// Headwind, m/s (the environment's).
    pub headwind_m_s: f64,
}

/// Resultant `S = Fd + m·g·sin β + m·dvx/dt = n·(Fxf + Fxr)` and the loads it gives.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Resultant<S> {
    s: S,
    fz_front: S,
    fz_rear: S,
}

impl Body {
    /// Build from checked parameters and the environment.
    pub fn new(p: &BodyParams, env: &crate::road::Environment) -> Self {
        Self {
            mass_kg: p.mass_kg,
            h_m: p.cg_height_m,
            a_m: p.cg_to_front_axle_m,
            b_m: p.cg_to_rear_axle_m,
            n: p.wheels_per_axle as f64,
            drag_factor_kg_m: 0.5 * p.drag_coefficient * env.air_density_kg_m3 * p.frontal_area_m2,
            g_m_s2: env.gravity_m_s2,
            headwind_m_s: env.headwind_m_s,
        }
    }

    /// Aerodynamic drag `Fd = ½·Cd·ρ·A·(vx + vw)²·sgn(vx + vw)` — paper eq. (19) with the ½
    /// and the headwind sign (`docs/model.md` §Body).
    #[inline]
    pub fn drag_force<S: Real>(&self, vx: S) -> S {
        let va = vx + self.headwind_m_s;
        va * self.drag_factor_kg_m * va.abs()
    }

    /// Grade resistance `m·g·sin β`, N.
    #[inline]
    pub fn grade_force(&self, grade: impl Into<Grade>) -> f64 {
        self.mass_kg * self.g_m_s2 * grade.into().sin
    }

    /// Weight component normal to the road `W = m·g·cos β`, N.
    #[inline]
    pub fn normal_weight(&self, grade: impl Into<Grade>) -> f64 {
        self.mass_kg * self.g_m_s2 * grade.into().cos
    }

    /// Normal loads per wheel from `S = Fd + m·g·sin β + m·dvx/dt` — paper eqs. (20)–(21)
    /// with `a` in the rear numerator (`docs/model.md` §Load transfer), before any lift-off.
    #[inline]
    pub fn normal_loads<S: Real>(&self, s: S, grade: impl Into<Grade>) -> (S, S) {
        let grade: Grade = grade.into();
        let w = self.normal_weight(grade);
        let den = self.n * (self.a_m + self.b_m);
        (
            (-(s * self.h_m) + self.b_m * w) / den,
            (s * self.h_m + self.a_m * w) / den,
        )
    }

    /// The lift-off event function of `mode` for a resultant `s` (`docs/model.md`
    /// §Lift-off): it rises through zero when a wheel leaves the ground (both on the ground:
    /// `−min(Fzf, Fzr)`) or when the lifted wheel would carry load again (front up:
    /// `b·W − h·S`; rear up: `a·W + h·S`).
    #[inline]
    pub fn lift_event(&self, mode: LiftOff, lt: &LoadTransfer, grade: impl Into<Grade>) -> f64 {
        let grade: Grade = grade.into();
        let w = self.normal_weight(grade);
        match mode {
            LiftOff::None => -lt.fz_front_n.min(lt.fz_rear_n),
            LiftOff::Front => self.b_m * w - self.h_m * lt.resultant_n,
            LiftOff::Rear => self.a_m * w + self.h_m * lt.resultant_n,
        }
    }

    /// Which wheel lifts first from the loads of the both-wheels solution: the one whose
    /// load is negative (sign of the load transfer); `None` when both carry load.
    pub fn lift_from_loads(lt: &LoadTransfer) -> LiftOff {
        if lt.fz_front_n < 0.0 && lt.fz_front_n <= lt.fz_rear_n {
            LiftOff::Front
        } else if lt.fz_rear_n < 0.0 {
            LiftOff::Rear
        } else {
            LiftOff::None
        }
    }

    fn finish<S: Real>(
        &self,
        r: Resultant<S>,
        fxf: S,
        fxr: S,
        drag_n: S,
        grade: Grade,
        mode: LiftOff,
    ) -> LoadTransfer<S> {
        let accel = ((fxf + fxr) * self.n - drag_n - self.grade_force(grade)) / self.mass_kg;
        LoadTransfer {
            fz_front_n: r.fz_front,
            fz_rear_n: r.fz_rear,
            fx_front_n: fxf,
            fx_rear_n: fxr,
            accel_m_s2: accel,
            lift_off: mode,
            resultant_n: (fxf + fxr) * self.n,
        }
    }

    /// Solve the load-transfer loop exactly for load-independent friction coefficients
    /// `μf = Fxf/Fzf`, `μr = Fxr/Fzr` in lift-off `mode` (`docs/model.md` §Load transfer):
    /// both wheels down, `S = W·(μf·b + μr·a)/(a + b + h·(μf − μr))`; one wheel up, the other
    /// carries `W/n`. Returns the loads, forces and the acceleration of paper eqs. (17)–(18).
    /// Which mode holds is decided by events on [`Body::lift_event`], not here, so the
    /// right-hand side is smooth between events.
    #[inline(always)]
    pub fn solve_load_transfer<S: Real>(
        &self,
        mu_front: S,
        mu_rear: S,
        drag_n: S,
        grade: impl Into<Grade>,
        mode: LiftOff,
    ) -> LoadTransfer<S> {
        let grade: Grade = grade.into();
        let w = self.normal_weight(grade);
        let (a, b, h) = (self.a_m, self.b_m, self.h_m);
        let r = match mode {
            LiftOff::None => {
                let den = (mu_front - mu_rear) * h + (a + b);
                let num = mu_front * b + mu_rear * a;
                // Both loads are ≥ 0 for S in [−a·W/h, b·W/h]; beyond, a wheel has lifted and
                // the lift event (located before) changes the mode. The closed form has a
                // pole at den = 0 past that point, which only trial stages that overshoot
                // the event reach: S is kept within 1.5 × the range there (and for den ≤ 0,
                // where no both-wheels solution exists) so that they stay bounded and the
                // solver can step up to the event.
                let (s_lo, s_hi) = if h > 0.0 {
                    (-1.5 * a * w / h, 1.5 * b * w / h)
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                };
                let s = if den.re() > 0.0 {
                    (num * w / den).clamp(s_lo, s_hi)
                } else if num.re() >= 0.0 {
                    S::cst(s_hi)
                } else {
                    S::cst(s_lo)
                };
                let (fzf, fzr) = self.normal_loads(s, grade);
                Resultant {
                    s,
                    fz_front: fzf,
                    fz_rear: fzr,
                }
            }
            LiftOff::Front => Resultant {
                s: S::cst(0.0),
                fz_front: S::cst(0.0),
                fz_rear: S::cst(w / self.n),
            },
            LiftOff::Rear => Resultant {
                s: S::cst(0.0),
                fz_front: S::cst(w / self.n),
                fz_rear: S::cst(0.0),
            },
        };
        let fxf = if mode == LiftOff::Front {
            S::cst(0.0)
        } else {
            r.fz_front * mu_front
        };
        let fxr = if mode == LiftOff::Rear {
            S::cst(0.0)
        } else {
            r.fz_rear * mu_rear
        };
        self.finish(r, fxf, fxr, drag_n, grade, mode)
    }

    /// Solve the load-transfer loop for load-dependent tire forces `Fx = F(Fz)` given per
    /// wheel with their load derivatives (`force(Fz) → (Fx, dFx/dFz)`), by Newton's method
    /// on `S − n·(Fxf(Fzf(S)) + Fxr(Fzr(S))) = 0` from the closed form at the static-load
    /// friction (`docs/model.md` §Load transfer, general tire). For a load-independent law it
    /// reproduces [`Body::solve_load_transfer`] to rounding.
    pub fn solve_load_transfer_general<S: Real>(
        &self,
        front: impl Fn(S) -> (S, S),
        rear: impl Fn(S) -> (S, S),
        drag_n: S,
        grade: impl Into<Grade>,
        mode: LiftOff,
    ) -> LoadTransfer<S> {
        let grade: Grade = grade.into();
        let w = self.normal_weight(grade);
        let n = self.n;
        match mode {
            LiftOff::Front => {
                let fzr = S::cst(w / n);
                let r = Resultant {
                    s: S::cst(0.0),
                    fz_front: S::cst(0.0),
                    fz_rear: fzr,
                };
                return self.finish(r, S::cst(0.0), rear(fzr).0, drag_n, grade, mode);
            }
            LiftOff::Rear => {
                let fzf = S::cst(w / n);
                let r = Resultant {
                    s: S::cst(0.0),
                    fz_front: fzf,
                    fz_rear: S::cst(0.0),
                };
                return self.finish(r, front(fzf).0, S::cst(0.0), drag_n, grade, mode);
            }
            LiftOff::None => {}
        }
        let (f0, r0) = self.normal_loads(S::cst(0.0), grade);
        let mu = |f: &dyn Fn(S) -> (S, S), fz: S| {
            if fz.re() > 0.0 {
                f(fz).0 / fz
            } else {
                S::cst(0.0)
            }
        };
        let start = self.solve_load_transfer(mu(&front, f0), mu(&rear, r0), drag_n, grade, mode);
        let mut s = start.resultant_n;
        let k = self.h_m / (n * (self.a_m + self.b_m)); // dFzr/dS = −dFzf/dS
        let scale = w.abs().max(1.0);
        // Newton in the number type: a dual's derivatives lag its value by one step, so it
        // takes one more step after the value has converged, which gives the derivatives of
        // the root exactly (implicit function theorem) and keeps the converged value, so the
        // value part is the f64 solve's bit for bit
        let mut converged = false;
        for _ in 0..50 {
            let (fzf, fzr) = self.normal_loads(s, grade);
            let (xf, dxf) = front(fzf);
            let (xr, dxr) = rear(fzr);
            let res = s - (xf + xr) * n;
            let slope = ((-dxf * k) + dxr * k) * n;
            let slope = slope.sub_from(1.0);
            if !(slope.re().is_finite() && slope.re() != 0.0) {
                break;
            }
            let ds = res / slope;
            if converged {
                // (duals only) the step after convergence: derivatives only
                s = (s - ds).with_value(s.re());
                break;
            }
            s -= ds;
            if ds.re().abs() <= 1e-15 * scale {
                if !S::DUAL {
                    break;
                }
                converged = true;
            }
        }
        let (fzf, fzr) = self.normal_loads(s, grade);
        let (xf, xr) = (front(fzf).0, rear(fzr).0);
        self.finish(
            Resultant {
                s,
                fz_front: fzf,
                fz_rear: fzr,
            },
            xf,
            xr,
            drag_n,
            grade,
            mode,
        )
    }
}
