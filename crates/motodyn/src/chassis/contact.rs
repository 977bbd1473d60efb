//! The ground contact of both wheels at one instant: slips, friction, the load-transfer loop,
//! drag and rolling resistance — the part of the balance equations every assembly shares.

use super::body::{Body, LiftOff, LoadTransfer};
use super::cornering;
use super::tire::{Tire, TireLaw};
use crate::real::Real;
use crate::road::{Grade, RoadCondition};

/// Everything the ground does to the motorcycle at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact<S = f64> {
    /// Kinematic front slip.
    pub slip_front: S,
    /// Kinematic rear slip.
    pub slip_rear: S,
    /// Loads, forces, acceleration, lift-off.
    pub lt: LoadTransfer<S>,
    /// Rolling-resistance torque per front wheel, N·m.
    pub rolling_front_n_m: S,
    /// Rolling-resistance torque per rear wheel, N·m.
    pub rolling_rear_n_m: S,
    /// Displacement drag torque of the loose layer on the road per front wheel, N·m.
    pub contaminant_front_n_m: S,
    /// Same per rear wheel, N·m.
    pub contaminant_rear_n_m: S,
    /// Aerodynamic drag, N.
    pub drag_n: S,
    /// Lateral acceleration of the turn `ay = v²/R`, m/s² (0 on a straight).
    pub lateral_accel: S,
    /// Lateral force per front wheel, N.
    pub lateral_front_n: S,
    /// Lateral force per rear wheel, N.
    pub lateral_rear_n: S,
    /// Share of the front tire's grip its lateral force uses, `|Fyf|/Fpf`.
    pub lateral_use_front: S,
    /// Same for the rear.
    pub lateral_use_rear: S,
}

impl<S: Real> Contact<S> {
    /// Ground reaction torque on a front wheel, `r·Fxf + Trf + Tcf`, N·m.
    #[inline]
    pub fn load_front(&self, tire: &Tire) -> S {
        self.lt.fx_front_n * tire.radius_m + self.rolling_front_n_m + self.contaminant_front_n_m
    }

    /// Ground reaction torque on a rear wheel, `r·Fxr + Trr + Tcr`, N·m.
    #[inline]
    pub fn load_rear(&self, tire: &Tire) -> S {
        self.lt.fx_rear_n * tire.radius_m + self.rolling_rear_n_m + self.contaminant_rear_n_m
    }

    /// Power spent displacing the loose layer on the road, `n·Σ Tc·ω`, W.
    #[inline]
    pub fn contaminant_power(&self, body: &Body, wf: S, wr: S) -> S {
        (self.contaminant_front_n_m * wf + self.contaminant_rear_n_m * wr) * body.n
    }

    /// The displacement drag of both wheels as a force at the road, `n·Σ Tc/r`, N.
    #[inline]
    pub fn contaminant_force(&self, body: &Body, tire: &Tire) -> S {
        (self.contaminant_front_n_m + self.contaminant_rear_n_m) * (body.n / tire.radius_m)
    }

    /// Power dissipated by tire slip, `n·Σ Fx·(r·ω − vx)`, W.
    #[inline]
    pub fn slip_power(&self, body: &Body, tire: &Tire, wf: S, wr: S, vx: S) -> S {
        let r = tire.radius_m;
        (self.lt.fx_front_n * (wf * r - vx) + self.lt.fx_rear_n * (wr * r - vx)) * body.n
    }

    /// Power dissipated by rolling resistance, W.
    #[inline]
    pub fn rolling_power(&self, body: &Body, wf: S, wr: S) -> S {
        (self.rolling_front_n_m * wf + self.rolling_rear_n_m * wr) * body.n
    }
}

/// The motion the contact depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion<S = f64> {
    /// Vehicle speed, m/s.
    pub vx: S,
    /// Front wheel speed, rad/s.
    pub omega_front: S,
    /// Rear wheel speed, rad/s.
    pub omega_rear: S,
    /// Relaxed slips κ'f, κ'r the forces use when the relaxation length is on.
    pub lagged: Option<(S, S)>,
}

/// Where the wheels touch the road at one instant: the condition under each wheel, the
/// grade the body stands on, and which wheel (if any) is in the air.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground<'a> {
    /// Road condition under the front wheel.
    pub front: &'a RoadCondition,
    /// Road condition under the rear wheel.
    pub rear: &'a RoadCondition,
    /// Grade under the centre of gravity.
    pub grade: Grade,
    /// Lift-off mode (decided by events).
    pub lift: LiftOff,
    /// Curvature of the path under the centre of gravity 1/R, 1/m (0: straight).
    pub curvature_per_m: f64,
    /// The road's friction at its peak-friction slip under the front and the rear wheel (the
    /// segments' `peak_friction`): the lateral grip is the tire law's force there.
    pub peak_friction: (f64, f64),
}

/// Evaluate the contact (`docs/model.md` §Load transfer, §Tire): slips, the tire law on the
/// road under each wheel, the load-transfer loop (closed form for load-independent laws,
/// Newton otherwise), drag and rolling resistance.
#[inline(always)]
pub fn contact<S: Real>(
    body: &Body,
    tire: &Tire,
    law: &TireLaw,
    ground: Ground<'_>,
    m: Motion<S>,
) -> Contact<S> {
    let (vx, wf, wr) = (m.vx, m.omega_front, m.omega_rear);
    let kf = tire.slip_ratio(wf, vx);
    let kr = tire.slip_ratio(wr, vx);
    let (kf_force, kr_force) = m.lagged.unwrap_or((kf, kr));
    let drag = body.drag_force(vx);
    let zero = S::cst(0.0);
    // a turn: each tire's lateral force takes part of its grip (the friction ellipse), so
    // the longitudinal force depends on the load through that share too (docs/model.md §8.6)
    let (ay, fy_front, fy_rear) = if ground.curvature_per_m != 0.0 {
        let ay = vx * vx * ground.curvature_per_m;
        let (f, r) = cornering::lateral_forces(body.mass_kg, body.a_m, body.b_m, body.n, ay);
        (ay, f, r)
    } else {
        (zero, zero, zero)
    };
    let (mpf, mpr) = ground.peak_friction;
    // the road's friction at each slip, once: it does not depend on the load, which the load
    // transfer's iterations vary (each was a Magic Formula evaluation per iteration)
    let mu_front = law.friction(kf_force, ground.front);
    let mu_rear = law.friction(kr_force, ground.rear);
    let lt = if ground.curvature_per_m != 0.0 {
        let (peak_front, peak_rear) = (S::cst(mpf), S::cst(mpr));
        let lt = body.solve_load_transfer_general(
            |fz| {
                cornering::ellipse(
                    law.force_at(mu_front, fz),
                    law.force_at(peak_front, fz),
                    fy_front,
                )
            },
            |fz| {
                cornering::ellipse(
                    law.force_at(mu_rear, fz),
                    law.force_at(peak_rear, fz),
                    fy_rear,
                )
            },
            drag,
            ground.grade,
            ground.lift,
        );
        (lt, Some((peak_front, peak_rear)))
    } else if law.load_independent() {
        let lt = body.solve_load_transfer(mu_front, mu_rear, drag, ground.grade, ground.lift);
        (lt, None)
    } else {
        let lt = body.solve_load_transfer_general(
            |fz| law.force_at(mu_front, fz),
            |fz| law.force_at(mu_rear, fz),
            drag,
            ground.grade,
            ground.lift,
        );
        (lt, None)
    };
    let (lt, peaks) = lt;
    let (use_front, use_rear) = match peaks {
        Some((peak_front, peak_rear)) => (
            cornering::lateral_use(fy_front, law.force_at(peak_front, lt.fz_front_n).0),
            cornering::lateral_use(fy_rear, law.force_at(peak_rear, lt.fz_rear_n).0),
        ),
        None => (zero, zero),
    };
    Contact {
        slip_front: kf,
        slip_rear: kr,
        lt,
        rolling_front_n_m: tire.rolling_resistance_torque(lt.fz_front_n, vx),
        rolling_rear_n_m: tire.rolling_resistance_torque(lt.fz_rear_n, vx),
        contaminant_front_n_m: tire.contaminant_torque(
            ground.front.contaminant_kg_per_m2,
            lt.fz_front_n,
            vx,
        ),
        contaminant_rear_n_m: tire.contaminant_torque(
            ground.rear.contaminant_kg_per_m2,
            lt.fz_rear_n,
            vx,
        ),
        drag_n: drag,
        lateral_accel: ay,
        lateral_front_n: fy_front,
        lateral_rear_n: fy_rear,
        lateral_use_front: use_front,
        lateral_use_rear: use_rear,
    }
}
