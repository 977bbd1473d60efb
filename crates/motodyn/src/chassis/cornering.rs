//! Quasi-static cornering (`docs/model.md` §8.6): the lateral force a steady turn asks of
//! each tire, the lean angle it takes, and the friction ellipse by which that lateral force
//! reduces the longitudinal force the tire can give.
//!
//! The turn is taken as steady at each instant: lateral acceleration `ay = v²/R` at the
//! centre of gravity, no yaw acceleration, no roll rate. The longitudinal model keeps its
//! states; only the tire forces and the lean it implies change.

use crate::real::Real;

/// Lateral force per wheel of the front and the rear axle in a steady turn, N: the yaw
/// moment balance about the centre of gravity, `Fyf·a = Fyr·b`, with `n·(Fyf + Fyr) = m·ay`,
/// gives `Fyf = m·ay·b/(n·(a + b))`, `Fyr = m·ay·a/(n·(a + b))` (Cossalter, *Motorcycle
/// Dynamics*, 2nd ed., §4.1: the static load shares, whatever the longitudinal load transfer).
#[inline]
pub fn lateral_forces<S: Real>(mass_kg: f64, a_m: f64, b_m: f64, n: f64, ay: S) -> (S, S) {
    let k = mass_kg / (n * (a_m + b_m));
    (ay * (k * b_m), ay * (k * a_m))
}

/// Lean angle of a steady turn, rad: `φ0 = atan(ay/g)` for a zero-width tire; a tire whose
/// crown has radius `t` rolls on the side of its section, which asks for more lean,
/// `φ = φ0 + asin(t·sin φ0/(h − t))` (Cossalter §4.1.2; `h` the centre of gravity's height,
/// `t < h`).
pub fn lean_angle(ay_m_s2: f64, gravity_m_s2: f64, cg_height_m: f64, crown_radius_m: f64) -> f64 {
    let phi0 = (ay_m_s2 / gravity_m_s2).atan();
    if crown_radius_m <= 0.0 {
        return phi0;
    }
    let s = (crown_radius_m * phi0.sin() / (cg_height_m - crown_radius_m)).clamp(-1.0, 1.0);
    phi0 + s.asin()
}

/// Share of a tire's grip its lateral force uses, `u = |Fy|/Fp` (`Fp` its peak longitudinal
/// force at the present load; the tire is taken as isotropic, with the same peak friction
/// sideways). A tire without load or grip that is asked for a lateral force has none to
/// give: 2 (past the limit).
#[inline]
pub fn lateral_use<S: Real>(fy: S, peak: S) -> S {
    if fy.re() == 0.0 {
        S::cst(0.0)
    } else if peak.re() <= 0.0 {
        S::cst(2.0)
    } else {
        (fy / peak).abs()
    }
}

/// The friction ellipse: the longitudinal force `Fx0` of the tire law at its slip, reduced by
/// the grip the lateral force uses, `Fx = Fx0·√(1 − u²)`, `u = Fy/Fp`; so that
/// `(Fx/Fp)² + u² ≤ 1` whenever `|Fx0| ≤ Fp`. Takes and gives the forces with their
/// derivatives by the normal load (`(Fx0, ∂Fx0/∂Fz)`, `(Fp, ∂Fp/∂Fz)`), as the load-transfer
/// solve needs: `∂Fx/∂Fz = ∂Fx0/∂Fz·r + Fx0·u²·(∂Fp/∂Fz)/(Fp·r)`, `r = √(1 − u²)`. Past the
/// limit (`u ≥ 1`) the tire gives nothing (the slide event ends the run before that).
#[inline]
pub fn ellipse<S: Real>(fx0: (S, S), peak: (S, S), fy: S) -> (S, S) {
    let u = lateral_use(fy, peak.0);
    if u.re() >= 1.0 {
        return (S::cst(0.0), S::cst(0.0));
    }
    let r = (u * u).sub_from(1.0).sqrt();
    if u.re() == 0.0 {
        return fx0;
    }
    let dr = u * u * peak.1 / (peak.0 * r);
    (fx0.0 * r, fx0.1 * r + fx0.0 * dr)
}

/// The largest deceleration in a steady turn at which the rear tire's lateral force stays
/// within `grip_use` of its grip, m/s²: braking moves load to the front,
/// `Zr = m·(g·cos β·a − h·ax)/(a + b)`, while the rear's share of the turn's lateral force stays
/// `m·ay·a/(a + b)` ([`lateral_forces`]), so `|Fyr| ≤ grip_use·μ·Zr` holds while
/// `ax ≤ a·(g·cos β − |ay|/(grip_use·μ))/h` (0 when the turn alone asks for more; `μ` the rear
/// tire's peak friction coefficient, `a` the centre of gravity's distance to the front axle,
/// `h` its height). The emergency stop's brake limit in a curve (`docs/model.md` §10).
#[inline]
pub fn curve_brake_deceleration<S: Real>(
    ay: S,
    mu: f64,
    grip_use: f64,
    g_normal_m_s2: f64,
    a_m: f64,
    h_m: f64,
) -> S {
    let turn = ay.abs() / (grip_use * mu);
    let ax = turn.sub_from(g_normal_m_s2) * (a_m / h_m);
    if ax.re() > 0.0 {
        ax
    } else {
        S::cst(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn braking_in_a_curve_stops_where_the_rear_keeps_its_share_of_the_turn() {
        // naked-650-like: a = 0.70 m, h = 0.65 m, μ = 1.1, grip use 0.9, 36 km/h in an 80 m
        // bend: ay = 10²/80 = 1.25 m/s²; ax = 0.70·(9.81 − 1.25/0.99)/0.65 = 9.2049 m/s²
        let ax = curve_brake_deceleration(1.25, 1.1, 0.9, 9.81, 0.70, 0.65);
        assert!((ax - 0.70 * (9.81 - 1.25 / 0.99) / 0.65).abs() < 1e-12);
        assert!((ax - 9.2049).abs() < 1e-4, "{ax}");
        // at that deceleration the rear's lateral force uses exactly 0.9 of its grip
        let (m, a, b, h, g) = (257.0, 0.70, 0.70, 0.65, 9.81);
        let zr = m * (g * a - h * ax) / (a + b);
        let (_, fyr) = lateral_forces(m, a, b, 1.0, 1.25);
        assert!((fyr / (1.1 * zr) - 0.9).abs() < 1e-12);
        // a left turn is the same; a turn that alone needs more than the margin (|ay| beyond
        // 0.9·1.1·9.81 = 9.71 m/s²): no braking
        assert_eq!(
            curve_brake_deceleration(-1.25, 1.1, 0.9, 9.81, 0.70, 0.65),
            ax
        );
        assert_eq!(
            curve_brake_deceleration(10.0, 1.1, 0.9, 9.81, 0.70, 0.65),
            0.0
        );
        // on a straight: the stoppie limit g·a/h
        assert!(
            (curve_brake_deceleration(0.0, 1.1, 0.9, 9.81, 0.70, 0.65) - 9.81 * 0.7 / 0.65).abs()
                < 1e-12
        );
    }

    #[test]
    fn hand_values() {
        // 200 kg, a = 0.6, b = 0.8, one wheel per axle, ay = 7 m/s²: m·ay = 1400 N split
        // 0.8/1.4 front, 0.6/1.4 rear
        let (f, r) = lateral_forces(200.0, 0.6, 0.8, 1.0, 7.0);
        assert!((f - 800.0).abs() < 1e-12 && (r - 600.0).abs() < 1e-12);
        // 45° for ay = g; a 6 cm crown under a 0.6 m high centre of gravity: + asin(0.06·√½/0.54)
        let g = 9.81;
        assert!((lean_angle(g, g, 0.6, 0.0) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        let extra = (0.06 * std::f64::consts::FRAC_1_SQRT_2 / 0.54).asin();
        assert!((lean_angle(g, g, 0.6, 0.06) - std::f64::consts::FRAC_PI_4 - extra).abs() < 1e-15);
        // u = 0.6: √(1 − 0.36) = 0.8 of the longitudinal force
        let (fx, _) = ellipse((500.0, 0.5), (1000.0, 1.0), 600.0);
        assert!((fx - 400.0).abs() < 1e-12);
        assert_eq!(ellipse((500.0, 0.5), (1000.0, 1.0), 1000.0), (0.0, 0.0));
        assert_eq!(lateral_use(10.0, 0.0), 2.0);
    }

    #[test]
    fn load_derivative_is_the_derivative() {
        // Fx0 = 0.8·Fz, Fp = 1.1·Fz, Fy = 700 N: central difference of Fx(Fz) at 1500 N
        let fx = |fz: f64| ellipse((0.8 * fz, 0.8), (1.1 * fz, 1.1), 700.0);
        let h = 1e-3;
        let fd = (fx(1500.0 + h).0 - fx(1500.0 - h).0) / (2.0 * h);
        assert!(
            (fx(1500.0).1 - fd).abs() < 1e-8 * fd.abs(),
            "{} vs {fd}",
            fx(1500.0).1
        );
    }
}
