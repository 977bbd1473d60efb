//! The Rosenbrock integrator (RODAS4 and Rodas5P) against closed-form solutions.

use motodyn::chassis::body::{Body, BodyParams};
use motodyn::solver::{Method, OdeSystem, Rosenbrock, SolverOptions};

const METHODS: [Method; 2] = [Method::Rodas4, Method::Rodas5p];

/// Prothero–Robinson: y' = λ·(y − cos t) − sin t, exact y = cos t for y(0) = 1.
struct ProtheroRobinson {
    lambda: f64,
}

impl OdeSystem for ProtheroRobinson {
    fn dyn_dim(&self) -> usize {
        1
    }
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = self.lambda * (y[0] - t.cos()) - t.sin();
        // quadrature: z' = y, exact z = sin t
        dy[1] = y[0];
    }
    fn autonomous(&self) -> bool {
        false
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
}

fn max_dense_error(lambda: f64, rtol: f64, method: Method) -> (f64, f64, usize) {
    let sys = ProtheroRobinson { lambda };
    let solver = Rosenbrock::new(SolverOptions {
        rtol,
        method,
        ..Default::default()
    });
    let mut err_y: f64 = 0.0;
    let mut err_z: f64 = 0.0;
    let mut buf = [0.0; 2];
    let stats = solver
        .integrate(&sys, 0.0, &[1.0, 0.0], 10.0, |s| {
            for j in 0..=8 {
                let t = s.t0 + s.h * j as f64 / 8.0;
                s.interpolate(t, &mut buf);
                err_y = err_y.max((buf[0] - t.cos()).abs());
                err_z = err_z.max((buf[1] - t.sin()).abs());
            }
            true
        })
        .unwrap();
    (err_y, err_z, stats.stats.steps)
}

#[test]
fn stiff_prothero_robinson_is_accurate_with_few_steps() {
    // λ = −1e6: an explicit method would need ~1e6 steps over 10 s
    for method in METHODS {
        let (ey, ez, steps) = max_dense_error(-1e6, 1e-6, method);
        assert!(ey < 3e-5, "{method:?}: dense-output error {ey:e}");
        assert!(ez < 1e-5, "{method:?}: quadrature error {ez:e}");
        assert!(steps < 300, "{method:?}: {steps} steps");
    }
}

#[test]
fn error_falls_with_tolerance() {
    let (e6, _, n6) = max_dense_error(-10.0, 1e-6, Method::Rodas4);
    let (e9, _, n9) = max_dense_error(-10.0, 1e-9, Method::Rodas4);
    assert!(e6 < 5e-5, "{e6:e}");
    assert!(
        e9 < e6 / 50.0,
        "rtol 1e-9 error {e9:e} vs 1e-6 error {e6:e}"
    );
    // order 4: 1000× tighter tolerance needs about 1000^(1/4) ≈ 5.6× more steps
    let ratio = n9 as f64 / n6 as f64;
    assert!((3.0..10.0).contains(&ratio), "step ratio {ratio}");
}

#[test]
fn rodas5p_has_order_five_and_a_dense_output_to_the_tolerance() {
    // the error estimate of an order-5(4) pair: the step count grows as rtol^(−1/5), 1000^(1/5)
    // ≈ 4.0 for 1000× tighter (RODAS4's 5.6 would fail the upper bound), and the dense output
    // (quartic, sampled at 9 points per step) stays at the tolerance's level
    let mut rows = Vec::new();
    for rtol in [1e-5, 1e-8, 1e-11] {
        rows.push((rtol, max_dense_error(-10.0, rtol, Method::Rodas5p)));
    }
    eprintln!("rtol, (dense error y, quadrature error z, steps): {rows:?}");
    for w in rows.windows(2) {
        let ((_, (e_lo, _, n_lo)), (_, (e_hi, _, n_hi))) = (w[0], w[1]);
        let ratio = n_hi as f64 / n_lo as f64;
        assert!((3.0..5.0).contains(&ratio), "step ratio {ratio}: {rows:?}");
        assert!(e_hi < e_lo / 100.0, "{rows:?}");
    }
    for (rtol, (ey, ez, _)) in &rows {
        assert!(*ey < 30.0 * rtol && *ez < 30.0 * rtol, "{rows:?}");
    }
    // and it needs fewer steps than RODAS4 at a tight tolerance
    let (_, _, n4) = max_dense_error(-10.0, 1e-11, Method::Rodas4);
    assert!(rows[2].1 .2 < n4, "{n4} RODAS4 steps vs {rows:?}");
}

/// A body coasting against drag only: m·dv/dt = −½·Cd·ρ·A·v².
struct Coast(Body);

impl OdeSystem for Coast {
    fn dyn_dim(&self) -> usize {
        1
    }
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -self.0.drag_force(y[0]) / self.0.mass_kg;
        dy[1] = y[0];
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
}

#[test]
fn coasting_body_follows_closed_form() {
    let bp = BodyParams::default();
    let body = Body::new(&bp, &motodyn::road::Environment::of(&bp));
    let k = body.drag_factor_kg_m / body.mass_kg;
    let v0 = 30.0;
    let solver = Rosenbrock::new(SolverOptions {
        rtol: 1e-8,
        ..Default::default()
    });
    let mut worst: f64 = 0.0;
    let mut buf = [0.0; 2];
    solver
        .integrate(&Coast(body), 0.0, &[v0, 0.0], 60.0, |s| {
            for j in 0..=4 {
                let t = s.t0 + s.h * j as f64 / 4.0;
                s.interpolate(t, &mut buf);
                // v = v0/(1 + k·v0·t), x = ln(1 + k·v0·t)/k
                let v = v0 / (1.0 + k * v0 * t);
                let x = (1.0 + k * v0 * t).ln() / k;
                worst = worst
                    .max(((buf[0] - v) / v).abs())
                    .max(((buf[1] - x) / x.max(1.0)).abs());
            }
            true
        })
        .unwrap();
    assert!(worst < 1e-7, "relative error {worst:e}");
}

#[test]
fn events_are_located_and_the_cut_step_keeps_its_dense_output() {
    for method in METHODS {
        event_and_cut_step(method);
    }
}

fn event_and_cut_step(method: Method) {
    let solver = Rosenbrock::new(SolverOptions {
        rtol: 1e-10,
        method,
        ..Default::default()
    });
    let mut last = None;
    let mut worst: f64 = 0.0;
    let mut buf = [0.0; 1];
    let out = solver
        .integrate(&DecayThrough(0.5), 0.0, &[1.0], 10.0, |s| {
            for j in 0..=8 {
                let t = s.t0 + s.h * j as f64 / 8.0;
                s.interpolate(t, &mut buf);
                worst = worst.max((buf[0] - (-t).exp()).abs());
            }
            last = Some((s.t1(), s.end_state()[0]));
            true
        })
        .unwrap();
    assert_eq!(out.end, motodyn::solver::End::Event { index: 0 });
    // located at ln 2, the step cut there, its end state the event state
    assert!((out.t - std::f64::consts::LN_2).abs() < 1e-9, "{}", out.t);
    assert!((out.y()[0] - 0.5).abs() < 1e-9);
    let (t1, y1) = last.unwrap();
    assert_eq!(t1, out.t);
    assert_eq!(y1, out.y()[0]);
    // the cut step's continuous extension is the whole step's: accurate to the tolerance
    assert!(worst < 1e-8, "dense output error {worst:e}");
}

/// y' = −y with the event `c − y` (y falling through c; at t = −ln c).
struct DecayThrough(f64);

impl OdeSystem for DecayThrough {
    fn dyn_dim(&self) -> usize {
        1
    }
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = -y[0];
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
    fn event_count(&self) -> usize {
        1
    }
    fn events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = self.0 - y[0];
    }
}

/// The state an integration ends on at an event is the one the event was located on: its
/// event function is above zero there, to the bit, for every threshold — a restart from it
/// cannot see the same crossing again (the cut step's re-expressed end alone was a rounding
/// error to either side of it; `docs/model.md` §13).
#[test]
fn an_event_ends_the_integration_past_its_crossing() {
    for method in METHODS {
        let solver = Rosenbrock::new(SolverOptions {
            rtol: 1e-8,
            method,
            ..Default::default()
        });
        let mut short = Vec::new();
        for k in 1..1000 {
            let sys = DecayThrough(k as f64 / 1000.0);
            let out = solver.integrate(&sys, 0.0, &[1.0], 20.0, |_| true).unwrap();
            assert_eq!(out.end, motodyn::solver::End::Event { index: 0 });
            let mut g = [0.0];
            sys.events(out.t, out.y(), &mut g);
            if g[0] <= 0.0 {
                short.push(k);
            }
        }
        assert!(
            short.is_empty(),
            "{method:?}: thresholds k/1000 not crossed: {short:?}"
        );
    }
}

/// y' = 0 before t = 1 and 1000 from t = 1 on: a jump of the right-hand side exactly at the
/// end of the integration, as when a switch of the commands falls on a time the integration
/// stops at.
struct JumpAtTheEnd;

impl OdeSystem for JumpAtTheEnd {
    fn dyn_dim(&self) -> usize {
        1
    }
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, t: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = if t >= 1.0 { 1000.0 } else { 0.0 };
    }
    fn autonomous(&self) -> bool {
        false
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
}

#[test]
fn a_jump_at_the_end_time_is_reached_in_a_bounded_number_of_steps() {
    // the steps that end on the jump are rejected (their last stage sees it) until one is
    // short enough for the tolerance; a rejected step must then get shorter, not be stretched
    // back to the end time over and over (it was: 5 million rejections at t = 402 s of a
    // drive cycle, where a stop of the trace began on a restart time)
    for method in METHODS {
        for rtol in [1e-6, 1e-10] {
            let solver = Rosenbrock::new(SolverOptions {
                rtol,
                method,
                max_steps: 100_000,
                ..Default::default()
            });
            let out = solver
                .integrate(&JumpAtTheEnd, 0.5, &[0.0], 1.0, |_| true)
                .unwrap_or_else(|f| panic!("{method:?} rtol {rtol}: {:?}", f.error));
            let steps = out.stats.steps + out.stats.rejected_steps;
            assert_eq!(out.t, 1.0);
            // y stays 0 before the jump; what the last step takes of it is of the order of the
            // tolerance (its error estimate, which sees the jump, is within it)
            assert!(
                out.y()[0].abs() <= 100.0 * rtol,
                "{method:?} {rtol}: y {}",
                out.y()[0]
            );
            eprintln!(
                "{method:?} rtol {rtol}: {steps} step attempts, y {:e}",
                out.y()[0]
            );
            assert!(steps < 500, "{method:?} rtol {rtol}: {steps} step attempts");
        }
    }
}

#[test]
fn an_interval_of_rounding_size_is_reached_without_a_step() {
    // 3.08 reached by two sums (a shift's end, a communication point): 1.8e-15 s apart, below
    // the smallest step admitted at that time (1e-14·t); the state is kept, no failure
    let (a, b): (f64, f64) = (3.0799999999999783, 3.07999999999998);
    assert!(b > a && b - a < 1e-14 * a);
    for method in METHODS {
        let solver = Rosenbrock::new(SolverOptions {
            method,
            initial_step_s: 0.01,
            ..Default::default()
        });
        let sys = ProtheroRobinson { lambda: -1e6 };
        let y0 = [a.cos(), a.sin()];
        let out = solver.integrate(&sys, a, &y0, b, |_| true).unwrap();
        assert_eq!(out.t, b);
        assert_eq!(out.y(), &y0);
        assert_eq!(out.stats.steps + out.stats.rejected_steps, 0);
        assert_eq!(out.last_step_s, 0.01, "the step proposed is handed on");
    }
}

/// A damped Duffing oscillator `x'' = −x − x³ − 0.5·x'` with its exact Jacobian and one
/// event `g = sign·x + offset`; `with_events` says whether it also offers
/// `jacobian_events` (the Jacobian and the events from one evaluation).
struct Duffing {
    sign: f64,
    offset: f64,
    with_events: bool,
}

impl Duffing {
    fn f(y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = -y[0] - y[0] * y[0] * y[0] - 0.5 * y[1];
    }
}

impl OdeSystem for Duffing {
    fn dyn_dim(&self) -> usize {
        2
    }
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        Self::f(y, dy);
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
    fn event_count(&self) -> usize {
        1
    }
    fn events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = self.sign * y[0] + self.offset;
    }
    fn jacobian(
        &self,
        _t: f64,
        y: &[f64],
        f: &mut [f64],
        jac: &mut [[f64; motodyn::solver::MAX_STATES]; motodyn::solver::MAX_DYN],
    ) -> bool {
        Self::f(y, f);
        // jac[j][i] = ∂f_i/∂y_j
        jac[0][0] = 0.0;
        jac[0][1] = -1.0 - 3.0 * y[0] * y[0];
        jac[1][0] = 1.0;
        jac[1][1] = -0.5;
        true
    }
    fn jacobian_events(
        &self,
        t: f64,
        y: &[f64],
        f: &mut [f64],
        jac: &mut [[f64; motodyn::solver::MAX_STATES]; motodyn::solver::MAX_DYN],
        g: &mut [f64],
    ) -> bool {
        if !self.with_events {
            return false;
        }
        self.events(t, y, g);
        self.jacobian(t, y, f, jac)
    }
}

/// The Jacobian that comes with a step's end (`jacobian_events`) is the one the next step
/// would compute at its start: the same steps to the bit, the same right-hand-side count,
/// and one Jacobian more only when an event ends the integration (the step's end had one
/// for a next step that does not come).
#[test]
fn the_jacobian_with_the_steps_end_gives_the_same_integration() {
    for method in METHODS {
        let solver = Rosenbrock::new(SolverOptions {
            rtol: 1e-8,
            method,
            ..Default::default()
        });
        // (sign, offset): an event that never fires (g = −x − 2 < 0 for |x| ≤ 1), and x
        // falling through zero
        for ((sign, offset), at_event) in [((-1.0, -2.0), false), ((-1.0, 0.0), true)] {
            let run = |with_events| {
                let sys = Duffing {
                    sign,
                    offset,
                    with_events,
                };
                let mut steps = Vec::new();
                let out = solver
                    .integrate(&sys, 0.0, &[1.0, 0.0], 10.0, |s| {
                        steps.push((
                            s.t1().to_bits(),
                            s.end_state()
                                .iter()
                                .map(|v| v.to_bits())
                                .collect::<Vec<_>>(),
                        ));
                        true
                    })
                    .unwrap();
                (steps, out)
            };
            let (plain_steps, plain) = run(false);
            let (steps, with) = run(true);
            assert_eq!(steps, plain_steps, "{method:?}, event {at_event}");
            assert_eq!(
                matches!(with.end, motodyn::solver::End::Event { .. }),
                at_event,
                "{method:?}"
            );
            assert!(plain.stats.steps > 10, "{method:?}");
            assert_eq!(with.stats.steps, plain.stats.steps);
            assert_eq!(with.stats.rejected_steps, plain.stats.rejected_steps);
            assert_eq!(with.stats.rhs_evaluations, plain.stats.rhs_evaluations);
            assert_eq!(
                with.stats.jacobians,
                plain.stats.jacobians + usize::from(at_event),
                "{method:?}, event {at_event}"
            );
        }
    }
}
