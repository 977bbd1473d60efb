//! The ground contact of both wheels at one instant: slips, friction, the load-transfer loop,
//! drag and rolling resistance — the part of the balance equations every assembly shares.

use super::body::{Body, LiftOff, LoadTransfer};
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
    let lt = if law.load_independent() {
        body.solve_load_transfer(
            law.friction(kf_force, ground.front),
            law.friction(kr_force, ground.rear),
            drag,
            ground.grade,
            ground.lift,
        )
    } else {
        body.solve_load_transfer_general(
            |fz| law.force(kf_force, fz, ground.front),
            |fz| law.force(kr_force, fz, ground.rear),
            drag,
            ground.grade,
            ground.lift,
        )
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
    }
}
