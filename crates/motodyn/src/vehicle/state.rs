//! Layout of the state vector. Dynamic states come first (they enter the Jacobian);
//! the position and the energy accumulators are quadratures (nothing depends on them).

use super::params::PowertrainKind;
use super::ENERGY_NAMES;
use crate::solver::MAX_STATES;

/// Indices of each state in the state vector, and its typical magnitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateIndex {
    /// Throttle u (ICEM with τe > 0).
    pub throttle: Option<usize>,
    /// Engine speed ωe (ICEM).
    pub engine: Option<usize>,
    /// Armature current i (EM).
    pub current: Option<usize>,
    /// Battery charge q (EM).
    pub charge: Option<usize>,
    /// Prime-mover shaft speed (turbine ωT or motor ωm); `None` when the damper is to ground
    /// and the shaft is rigidly tied to the wheels.
    pub prime: Option<usize>,
    /// Front wheel speed ωf.
    pub omega_front: usize,
    /// Rear wheel speed ωr.
    pub omega_rear: usize,
    /// Vehicle speed vx.
    pub vx: usize,
    /// Lagged front slip κ'f (relaxation length on).
    pub lag_front: Option<usize>,
    /// Lagged rear slip κ'r.
    pub lag_rear: Option<usize>,
    /// Position x (first quadrature).
    pub x: usize,
    /// First energy accumulator; [`ENERGY_NAMES`] gives the order.
    pub energy: usize,
    /// Number of dynamic states.
    pub dyn_dim: usize,
    /// Total number of states.
    pub dim: usize,
    /// Typical magnitude of each state (absolute tolerance = rtol·scale).
    pub scale: [f64; MAX_STATES],
}

impl StateIndex {
    /// Lay out the states for a configuration.
    pub fn new(
        kind: PowertrainKind,
        throttle_state: bool,
        series_damper: bool,
        relaxation: bool,
    ) -> Self {
        let mut scale = [1.0; MAX_STATES];
        let mut count = 0usize;
        let mut take = |s: f64| {
            let i = count;
            scale[i] = s;
            count += 1;
            i
        };
        let (mut throttle, mut engine, mut current, mut charge) = (None, None, None, None);
        match kind {
            PowertrainKind::Icem => {
                if throttle_state {
                    throttle = Some(take(1.0));
                }
                engine = Some(take(10.0));
            }
            PowertrainKind::Em => {
                current = Some(take(10.0));
                charge = Some(take(100.0));
            }
        }
        let prime = series_damper.then(|| take(10.0));
        let omega_front = take(1.0);
        let omega_rear = take(1.0);
        let vx = take(1.0);
        let (lag_front, lag_rear) = if relaxation {
            (Some(take(0.1)), Some(take(0.1)))
        } else {
            (None, None)
        };
        let x = take(1.0);
        let dyn_dim = x;
        let energy = x + 1;
        let mut last = x;
        for _ in ENERGY_NAMES {
            last = take(10.0);
        }
        Self {
            throttle,
            engine,
            current,
            charge,
            prime,
            omega_front,
            omega_rear,
            vx,
            lag_front,
            lag_rear,
            x,
            energy,
            dyn_dim,
            dim: last + 1,
            scale,
        }
    }
}
