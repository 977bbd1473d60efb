//! Magic Formula tire and wheel — docs/model.md §8, paper eq. (23).

use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Reference speed of the rolling-resistance sign regularisation, m/s (docs/model.md §8).
pub const ROLLING_RESISTANCE_REFERENCE_SPEED_M_S: f64 = 0.001;

/// Longitudinal Magic Formula coefficients (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagicFormula {
    /// Stiffness factor B.
    pub b: f64,
    /// Shape factor C.
    pub c: f64,
    /// Peak value D.
    pub d: f64,
    /// Curvature factor E.
    pub e: f64,
}

impl MagicFormula {
    /// Friction coefficient `μ(κ) = D·sin(C·atan(B·κ − E·(B·κ − atan(B·κ))))` — eq. (23)
    /// in its full form with E (the paper prints it without E).
    #[inline]
    pub fn friction_coefficient<S: Real>(&self, kappa: S) -> S {
        let bk = kappa * self.b;
        ((bk - (bk - bk.atan()) * self.e).atan() * self.c).sin() * self.d
    }

    /// The slip `κ ∈ (0, κ*]` on the rising branch at which `μ(κ)` reaches `share` of its
    /// peak (bisection; `μ` rises monotonically from 0 to the peak there).
    pub fn slip_at_share(&self, share: f64) -> f64 {
        let (k_peak, mu_peak) = self.peak();
        let target = share.clamp(0.0, 1.0) * mu_peak;
        let (mut lo, mut hi) = (0.0, k_peak);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.friction_coefficient(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Slip ratio `κ* ∈ (0, 1]` of the peak of `μ(κ)` for driving, and the peak `μ(κ*)`.
    ///
    /// Found from the law itself (golden-section search on a bracketing grid), so custom
    /// surfaces get their own peak.
    pub fn peak(&self) -> (f64, f64) {
        // the search costs 561 evaluations of the law (about 0.13 M instructions, 2 % of a
        // sweep's case, which builds its road anew): the last few answers of this thread are
        // kept, keyed by the coefficients' bits (the answer is a function of them alone)
        type Known = [Option<([u64; 4], (f64, f64))>; 4];
        thread_local! {
            static KNOWN: std::cell::Cell<(Known, usize)> = const { std::cell::Cell::new(([None; 4], 0)) };
        }
        let key = [self.b, self.c, self.d, self.e].map(f64::to_bits);
        let (mut known, next) = KNOWN.get();
        if let Some((_, peak)) = known.iter().flatten().find(|(k, _)| *k == key) {
            return *peak;
        }
        let peak = self.search_peak();
        known[next] = Some((key, peak));
        KNOWN.set((known, (next + 1) % known.len()));
        peak
    }

    /// [`MagicFormula::peak`] searched afresh.
    fn search_peak(&self) -> (f64, f64) {
        // coarse scan to bracket the first maximum, then golden section
        let n = 400;
        let mut best = (0.0, f64::NEG_INFINITY);
        for i in 1..=n {
            let k = i as f64 / n as f64;
            let mu = self.friction_coefficient(k);
            if mu > best.1 {
                best = (k, mu);
            }
        }
        let step = 1.0 / n as f64;
        let (mut lo, mut hi) = ((best.0 - step).max(0.0), (best.0 + step).min(1.0));
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..80 {
            let x1 = hi - g * (hi - lo);
            let x2 = lo + g * (hi - lo);
            if self.friction_coefficient(x1) < self.friction_coefficient(x2) {
                lo = x1;
            } else {
                hi = x2;
            }
        }
        let k = 0.5 * (lo + hi);
        (k, self.friction_coefficient(k))
    }
}

/// Longitudinal tire force `Fx = Fz·μ(κ)`; zero for a wheel off the ground (`Fz ≤ 0`) — eq. (23).
#[inline]
pub fn longitudinal_force<S: Real>(mf: &MagicFormula, normal_load_n: S, kappa: S) -> S {
    if normal_load_n.re() <= 0.0 {
        S::cst(0.0)
    } else {
        normal_load_n * mf.friction_coefficient(kappa)
    }
}

/// The tire's force law: the seam between a tire model and the road (`docs/model.md`
/// §Tire force law). It takes the slip, the normal load and the road condition under the
/// wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TireLaw {
    /// The study's law: `Fx = Fz·λμ·μ_road(κ)` with the surface's own Magic-Formula set
    /// (load-independent, so the load transfer has a closed form).
    Surface,
    /// A load-dependent test law: peak friction falling linearly with load,
    /// `Fx = Fz·λμ·μ_road(κ)·(1 − s·(Fz − Fz0)/Fz0)`. With `s = 0` it is [`TireLaw::Surface`].
    LinearLoadSensitivity {
        /// Nominal load Fz0, N.
        nominal_load_n: f64,
        /// Sensitivity s (dimensionless, 0 ≤ s < 1).
        sensitivity: f64,
    },
}

impl TireLaw {
    /// Check the law's parameters (keys under `prefix`, as in `[tire_law]`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        if let TireLaw::LinearLoadSensitivity {
            nominal_load_n,
            sensitivity,
        } = *self
        {
            c.within("nominal_load_n", nominal_load_n, 1.0, 1e6);
            if !(sensitivity.is_finite() && (0.0..1.0).contains(&sensitivity)) {
                c.fail(
                    "sensitivity",
                    crate::error::num(sensitivity),
                    "a number in [0, 1)",
                );
            }
        }
        c
    }

    /// Whether `Fx/Fz` is independent of `Fz` (then the closed-form load transfer holds).
    #[inline]
    pub fn load_independent(&self) -> bool {
        match *self {
            TireLaw::Surface => true,
            TireLaw::LinearLoadSensitivity { sensitivity, .. } => sensitivity == 0.0,
        }
    }

    /// Friction coefficient `Fx/Fz` of a load-independent law at slip `κ`.
    #[inline]
    pub fn friction<S: Real>(&self, kappa: S, road: &crate::road::RoadCondition) -> S {
        road.friction(kappa)
    }

    /// Force `Fx` at slip `κ` and normal load `Fz`, and `∂Fx/∂Fz`; zero for a wheel off
    /// the ground (`Fz ≤ 0`).
    #[inline]
    pub fn force<S: Real>(&self, kappa: S, fz: S, road: &crate::road::RoadCondition) -> (S, S) {
        if fz.re() <= 0.0 {
            return (S::cst(0.0), S::cst(0.0));
        }
        self.force_at(self.friction(kappa, road), fz)
    }

    /// [`TireLaw::force`] from the road's friction coefficient `mu` at the slip
    /// ([`TireLaw::friction`], which does not depend on the load): the load transfer's Newton
    /// iterations vary the load at one slip, and evaluate the Magic Formula once, not once per
    /// iteration (the same numbers bit for bit).
    #[inline]
    pub fn force_at<S: Real>(&self, mu: S, fz: S) -> (S, S) {
        if fz.re() <= 0.0 {
            return (S::cst(0.0), S::cst(0.0));
        }
        match *self {
            TireLaw::Surface => (fz * mu, mu),
            TireLaw::LinearLoadSensitivity {
                nominal_load_n: f0,
                sensitivity: k,
            } => (
                fz * mu * ((fz - f0) * k / f0).sub_from(1.0),
                mu * ((fz * 2.0 - f0) * k / f0).sub_from(1.0),
            ),
        }
    }
}

/// Tire and wheel parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TireParams {
    /// Rolling radius r, m.
    pub rolling_radius_m: f64,
    /// Wheel spin inertia Jw (each wheel), kg·m².
    pub wheel_inertia_kg_m2: f64,
    /// Low-speed slip threshold vth, m/s.
    pub low_speed_threshold_m_s: f64,
    /// Longitudinal relaxation length σ, m (0 = off).
    pub relaxation_length_m: f64,
    /// Rolling-resistance coefficient Crr (0 = off).
    pub rolling_resistance_coefficient: f64,
    /// Width of the tire's contact with the loose layer on the road (water film, snow) that
    /// it displaces, b, m (0 = off: the study's surfaces cost no energy of their own).
    pub contaminant_width_m: f64,
    /// Displacement drag coefficient Cc of that layer (0.75: EASA AMC 25.1591, water and
    /// slush).
    pub contaminant_drag_coefficient: f64,
    /// Radius of the tire's crown section t, m: in a lean the contact point moves to the side
    /// of the section, which asks for more lean (0 = a zero-width tire; docs/model.md §8.6).
    pub crown_radius_m: f64,
}

impl Default for TireParams {
    /// The paper preset values (docs/model.md §8).
    fn default() -> Self {
        Self {
            rolling_radius_m: 0.3,
            wheel_inertia_kg_m2: 0.5,
            low_speed_threshold_m_s: 0.1,
            relaxation_length_m: 0.0,
            rolling_resistance_coefficient: 0.0,
            contaminant_width_m: 0.0,
            contaminant_drag_coefficient: CONTAMINANT_DRAG_COEFFICIENT,
            crown_radius_m: 0.0,
        }
    }
}

/// Displacement drag coefficient of a tire in water or slush (EASA CS-25 AMC 25.1591; docs/model.md §8.5).
pub const CONTAMINANT_DRAG_COEFFICIENT: f64 = 0.75;

impl TireParams {
    /// Check ranges (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        c.positive("rolling_radius_m", self.rolling_radius_m);
        c.positive("wheel_inertia_kg_m2", self.wheel_inertia_kg_m2);
        c.positive("low_speed_threshold_m_s", self.low_speed_threshold_m_s);
        c.within("relaxation_length_m", self.relaxation_length_m, 0.0, 10.0);
        c.within(
            "rolling_resistance_coefficient",
            self.rolling_resistance_coefficient,
            0.0,
            0.5,
        );
        // a motorcycle tread is 0.1–0.2 m wide; a car's up to 0.35
        c.within("contaminant_width_m", self.contaminant_width_m, 0.0, 0.5);
        c.within(
            "contaminant_drag_coefficient",
            self.contaminant_drag_coefficient,
            0.0,
            2.0,
        );
        // a motorcycle tire's section is 0.1–0.2 m wide: its crown radius half that
        c.within("crown_radius_m", self.crown_radius_m, 0.0, 0.2);
        c
    }
}

/// A validated wheel/tire (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tire {
    /// Rolling radius, m.
    pub radius_m: f64,
    /// Wheel inertia, kg·m².
    pub inertia_kg_m2: f64,
    /// Low-speed threshold vth, m/s.
    pub vth_m_s: f64,
    /// Relaxation length σ, m; `None` when off.
    pub relaxation_m: Option<f64>,
    /// Rolling-resistance coefficient.
    pub crr: f64,
    /// Displacement drag factor ½·Cc·b of the loose layer on the road, m (0 = off).
    pub contaminant_factor_m: f64,
    /// Crown radius of the section t, m (0: zero width).
    pub crown_radius_m: f64,
}

impl Tire {
    /// Build from checked parameters.
    pub fn new(p: &TireParams) -> Self {
        Self {
            radius_m: p.rolling_radius_m,
            inertia_kg_m2: p.wheel_inertia_kg_m2,
            vth_m_s: p.low_speed_threshold_m_s,
            relaxation_m: (p.relaxation_length_m > 0.0).then_some(p.relaxation_length_m),
            crr: p.rolling_resistance_coefficient,
            contaminant_factor_m: 0.5 * p.contaminant_drag_coefficient * p.contaminant_width_m,
            crown_radius_m: p.crown_radius_m,
        }
    }

    /// Speed that divides the slip velocity: `|vx|` above vth, `(vth + vx²/vth)/2` below
    /// (docs/model.md §8 low-speed slip, continuous at vth and never zero).
    #[inline]
    pub fn slip_reference_speed<S: Real>(&self, vx: S) -> S {
        let v = vx.abs();
        if v.re() >= self.vth_m_s {
            v
        } else {
            (v * v / self.vth_m_s + self.vth_m_s) * 0.5
        }
    }

    /// Slip ratio `κ = (r·ω − vx)/|vx|`, with the low-speed law
    /// `κ = 2·(r·ω − vx)/(vth + vx²/vth)` for `|vx| < vth` (docs/model.md §1, §3.8).
    #[inline]
    pub fn slip_ratio<S: Real>(&self, omega: S, vx: S) -> S {
        (omega * self.radius_m - vx) / self.slip_reference_speed(vx)
    }

    /// Rate of the lagged slip κ' of the relaxation-length model,
    /// `σ·dκ'/dt = (r·ω − vx) − v_ref·κ'` (docs/model.md §8; `v_ref` = [`Self::slip_reference_speed`]
    /// so that the steady state equals the low-speed slip law). Zero when relaxation is off.
    #[inline]
    pub fn lagged_slip_rate<S: Real>(&self, kappa_lag: S, omega: S, vx: S) -> S {
        match self.relaxation_m {
            Some(sigma) => {
                ((omega * self.radius_m - vx) - self.slip_reference_speed(vx) * kappa_lag) / sigma
            }
            None => S::cst(0.0),
        }
    }

    /// Rolling-resistance torque on the wheel `Tr = r·Crr·Fz·tanh(4·vx/vr)` (docs/model.md §8).
    #[inline]
    pub fn rolling_resistance_torque<S: Real>(&self, normal_load_n: S, vx: S) -> S {
        if self.crr == 0.0 || normal_load_n.re() <= 0.0 {
            return S::cst(0.0);
        }
        normal_load_n
            * (self.radius_m * self.crr)
            * (vx * 4.0 / ROLLING_RESISTANCE_REFERENCE_SPEED_M_S).tanh()
    }

    /// Displacement drag torque of the loose layer (water, snow) on a wheel,
    /// `Tc = r·½·Cc·ρc·d·b·vx·|vx|` (docs/model.md §8.5): the momentum the tire gives the
    /// layer it pushes aside, `ρc·d·b·vx` kg/s brought to about the tire's speed. Zero for a
    /// wheel in the air (`normal_load_n ≤ 0`).
    #[inline]
    pub fn contaminant_torque<S: Real>(
        &self,
        contaminant_kg_per_m2: f64,
        normal_load_n: S,
        vx: S,
    ) -> S {
        if self.contaminant_factor_m == 0.0
            || contaminant_kg_per_m2 == 0.0
            || normal_load_n.re() <= 0.0
        {
            return S::cst(0.0);
        }
        vx * vx.abs() * (self.radius_m * self.contaminant_factor_m * contaminant_kg_per_m2)
    }
}

#[cfg(test)]
mod tests {
    use super::MagicFormula;

    /// The kept answers are the search's, to the bit, also once more surfaces than it keeps
    /// have pushed the first ones out, and on another thread (which keeps its own).
    #[test]
    fn the_peaks_kept_are_the_peaks_searched() {
        // the dry coefficients, then each coefficient alone changed (a key that missed one
        // would hand out another surface's peak), seven surfaces for the four kept
        let dry = MagicFormula {
            b: 10.0,
            c: 1.9,
            d: 1.0,
            e: 0.97,
        };
        let surfaces = [
            dry,
            MagicFormula { b: 12.0, ..dry },
            MagicFormula { c: 1.5, ..dry },
            MagicFormula { d: 0.6, ..dry },
            MagicFormula { e: 0.2, ..dry },
            MagicFormula {
                b: 5.0,
                c: 2.0,
                d: 0.3,
                e: 1.0,
            },
            MagicFormula {
                b: 4.0,
                c: 2.0,
                d: 0.1,
                e: 1.0,
            },
        ];
        let searched: Vec<(f64, f64)> = surfaces.iter().map(MagicFormula::search_peak).collect();
        let bits = |p: (f64, f64)| (p.0.to_bits(), p.1.to_bits());
        for _ in 0..3 {
            for (mf, want) in surfaces.iter().zip(&searched) {
                assert_eq!(bits(mf.peak()), bits(*want));
                assert_eq!(bits(mf.peak()), bits(*want), "asked twice in a row");
            }
        }
        let other =
            std::thread::spawn(move || surfaces.iter().map(MagicFormula::peak).collect::<Vec<_>>())
                .join()
                .expect("thread");
        for (got, want) in other.iter().zip(&searched) {
            assert_eq!(bits(*got), bits(*want));
        }
        // and a peak is a maximum of the law
        let mf = dry;
        let (k, mu) = mf.peak();
        assert!(mu >= mf.friction_coefficient(k - 1e-4) && mu >= mf.friction_coefficient(k + 1e-4));
        // by hand: the sine peaks where C·atan(φ) = π/2, φ = Bκ − E·(Bκ − atan Bκ), so μ* = D
        // and φ(κ*) = tan(π/(2C)) (κ* only to the flatness of the peak)
        assert!((mu - mf.d).abs() < 1e-12, "{mu}");
        let phi = |x: f64| mf.b * x - mf.e * (mf.b * x - (mf.b * x).atan());
        let want = (std::f64::consts::PI / (2.0 * mf.c)).tan();
        assert!(
            (phi(k) - want).abs() < 1e-5 * want,
            "{} against {want}",
            phi(k)
        );
    }
}
