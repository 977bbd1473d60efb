//! Time integration: an L-stable Rosenbrock method (RODAS4 of Hairer & Wanner, or Rodas5P
//! of Steinebach) with
//! embedded error control and a continuous (dense) output, written for small stiff systems
//! without heap allocation in the step loop. See `docs/decisions.md` for why it is written
//! here rather than taken from a crate.

pub mod linalg;
pub mod rosenbrock;

pub use rosenbrock::{End, JacobianKind, Method, Outcome, Rosenbrock, SolverOptions, Step};

/// Largest number of states a system may have (dynamic + quadrature).
pub const MAX_STATES: usize = 32;
/// Largest number of dynamic states (those in the Jacobian / linear solves).
pub const MAX_DYN: usize = 16;
/// Largest number of event functions of a system.
pub const MAX_EVENTS: usize = 20;

/// A system `dy/dt = f(t, y)` whose first [`OdeSystem::dyn_dim`] components are dynamic
/// states and whose remaining components are quadratures: states that no derivative depends
/// on (positions, energy accumulators). Quadratures are integrated with the same stages but
/// stay out of the LU factorisation.
pub trait OdeSystem {
    /// Number of dynamic states.
    fn dyn_dim(&self) -> usize;
    /// Total number of states (dynamic + quadrature), ≤ [`MAX_STATES`].
    fn dim(&self) -> usize;
    /// Evaluate `dy = f(t, y)`; both slices have length [`OdeSystem::dim`].
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);
    /// Whether `f` is independent of `t` (skips the ∂f/∂t evaluation).
    fn autonomous(&self) -> bool {
        true
    }
    /// Typical magnitude of each state: absolute tolerance is `rtol·scale`, and the
    /// finite-difference Jacobian perturbs by at least `√ε·scale`.
    fn scale(&self, i: usize) -> f64;
    /// Number of event functions (≤ [`MAX_EVENTS`]).
    fn event_count(&self) -> usize {
        0
    }
    /// Event functions `g_i(t, y)`: event `i` occurs where `g_i` rises through zero (from
    /// `≤ 0` to `> 0`). Between events the right-hand side must be smooth; the solver
    /// locates the earliest event on the dense output and stops there (no step crosses it).
    fn events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
    /// Event function `index` alone (what [`OdeSystem::events`] gives for it): the solver
    /// bisects an event on it. Systems with costly event functions override it for those
    /// that are cheap alone.
    fn event(&self, index: usize, t: f64, y: &[f64]) -> f64 {
        let mut g = [0.0; MAX_EVENTS];
        self.events(t, y, &mut g[..self.event_count()]);
        g[index]
    }
    /// The exact Jacobian of the dynamic states, if the system has one: fill `f = f(t, y)`
    /// and `jac[j][i] = ∂f_i/∂y_j` for every row `i < dim` and dynamic column `j < dyn_dim`
    /// (quadrature rows included), and return `true`. The default returns `false` and the
    /// solver differentiates by finite differences ([`JacobianKind`]).
    fn jacobian(
        &self,
        _t: f64,
        _y: &[f64],
        _f: &mut [f64],
        _jac: &mut [[f64; MAX_STATES]; MAX_DYN],
    ) -> bool {
        false
    }
    /// [`OdeSystem::jacobian`] and [`OdeSystem::events`] at the same point, if the system
    /// has an exact Jacobian (`true`; `f` and `jac` as there, `g` as `events` gives them):
    /// the solver calls it at the end of an accepted step the integration goes on from,
    /// where it needs the next step's `f0` and Jacobian and the events, so that one
    /// evaluation serves the three. The default returns `false` (the solver then calls
    /// [`OdeSystem::rhs_events`] there and the Jacobian at the next step's start).
    fn jacobian_events(
        &self,
        _t: f64,
        _y: &[f64],
        _f: &mut [f64],
        _jac: &mut [[f64; MAX_STATES]; MAX_DYN],
        _g: &mut [f64],
    ) -> bool {
        false
    }
    /// `rhs` and `events` at the same point; systems whose events share work with the
    /// right-hand side override it (the solver calls it once per accepted step).
    fn rhs_events(&self, t: f64, y: &[f64], dy: &mut [f64], g: &mut [f64]) {
        self.rhs(t, y, dy);
        self.events(t, y, g);
    }
}

/// Work statistics of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SolverStats {
    /// Events located (the integration restarted at each).
    #[serde(default)]
    pub events: usize,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Right-hand-side evaluations: the finite-difference Jacobian's columns included; an
    /// exact (dual-number) Jacobian evaluation counts once when its value part serves as `f`.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations: with an exact Jacobian, one at every accepted step's end the
    /// integration goes on from ([`OdeSystem::jacobian_events`]), so also one for a step that
    /// an event then ends.
    pub jacobians: usize,
    /// LU factorisations.
    pub factorisations: usize,
}

impl std::ops::AddAssign for SolverStats {
    fn add_assign(&mut self, o: Self) {
        self.events += o.events;
        self.steps += o.steps;
        self.rejected_steps += o.rejected_steps;
        self.rhs_evaluations += o.rhs_evaluations;
        self.jacobians += o.jacobians;
        self.factorisations += o.factorisations;
    }
}
