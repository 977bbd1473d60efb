//! RODAS4 (Hairer & Wanner, *Solving ODEs II*, §VI.4; coefficients of `rodas.f`): a
//! 6-stage, order-4(3), stiffly accurate, L-stable Rosenbrock method with an order-3
//! continuous extension; and Rodas5P (Steinebach 2023), 8 stages, order 5(4), through the
//! same stage loop (`run.method`).

use super::linalg::{with_size, Lu};
use super::{OdeSystem, SolverStats, MAX_DYN, MAX_EVENTS, MAX_STATES};
use crate::error::SimError;

const GAMMA: f64 = 0.25;
const A21: f64 = 1.544;
const A31: f64 = 0.9466785280815826;
const A32: f64 = 0.2557011698983284;
const A41: f64 = 3.314825187068521;
const A42: f64 = 2.896124015972201;
const A43: f64 = 0.9986419139977817;
const A51: f64 = 1.221224509226641;
const A52: f64 = 6.019134481288629;
const A53: f64 = 12.53708332932087;
const A54: f64 = -0.6878860361058950;
const C21: f64 = -5.6688;
const C31: f64 = -2.430093356833875;
const C32: f64 = -0.2063599157091915;
const C41: f64 = -0.1073529058151375;
const C42: f64 = -9.594562251023355;
const C43: f64 = -20.47028614809616;
const C51: f64 = 7.496443313967647;
const C52: f64 = -10.24680431464352;
const C53: f64 = -33.99990352819905;
const C54: f64 = 11.70890893206160;
const C61: f64 = 8.083246795921522;
const C62: f64 = -7.981132988064893;
const C63: f64 = -31.52159432874371;
const C64: f64 = 16.31930543123136;
const C65: f64 = -6.058818238834054;
const CC2: f64 = 0.386;
const CC3: f64 = 0.21;
const CC4: f64 = 0.63;
const D1: f64 = 0.25;
const D2: f64 = -0.1043;
const D3: f64 = 0.1035;
const D4: f64 = -0.03620000000000023;
const H21: f64 = 10.12623508344586;
const H22: f64 = -7.487995877610167;
const H23: f64 = -34.80091861555747;
const H24: f64 = -7.992771707568823;
const H25: f64 = 1.025137723295662;
const H31: f64 = -0.6762803392801253;
const H32: f64 = 6.087714651680015;
const H33: f64 = 16.43084320892478;
const H34: f64 = 24.76722511418386;
const H35: f64 = -6.594389125716872;

/// The coefficients of a stiffly accurate Rosenbrock method in Hairer's form (`rodas.f`):
/// stage `s` evaluates `f` at `y + Σ a_sj·k_j`, solves `(I/(γh) − J)·k_s = f + Σ (c_sj/h)·k_j
/// + h·d_s·∂f/∂t`, the last stages' `a` rows are the previous stage's point plus its `k`, and
/// `y1` adds the last `k`, which is also the error estimate. `dense` gives the continuous
/// extension `y(θ) = (1−θ)·y0 + θ·(y1 + (1−θ)·(d1 + θ·(d2 + θ·d3)))`, `d_m = Σ dense[m]_j·k_j`.
struct Tableau {
    gamma: f64,
    /// Rows of `a` for stages 2..=s.
    a: &'static [&'static [f64]],
    /// Rows of `c` for stages 2..=s.
    c: &'static [&'static [f64]],
    /// Stage times (fractions of h) for stages 2..=s.
    t: &'static [f64],
    /// `d` of stage 1, then of stages 2..=s.
    d1: f64,
    d: &'static [f64],
    /// Rows of the continuous extension (`d1`, `d2`, and `d3` or none).
    dense: &'static [&'static [f64]],
    /// Exponent of the step-size controller, 1/(embedded order + 1).
    exponent: f64,
}

const RODAS4: Tableau = Tableau {
    gamma: GAMMA,
    a: &[
        &[A21],
        &[A31, A32],
        &[A41, A42, A43],
        &[A51, A52, A53, A54],
        &[A51, A52, A53, A54, 1.0],
    ],
    c: &[
        &[C21],
        &[C31, C32],
        &[C41, C42, C43],
        &[C51, C52, C53, C54],
        &[C61, C62, C63, C64, C65],
    ],
    t: &[CC2, CC3, CC4, 1.0, 1.0],
    d1: D1,
    d: &[D2, D3, D4, 0.0, 0.0],
    dense: &[&[H21, H22, H23, H24, H25], &[H31, H32, H33, H34, H35]],
    exponent: 0.25,
};

/// Rodas5P (Steinebach, 2023, "Construction of Rosenbrock–Wanner method Rodas5P and numerical
/// benchmarks within the Julia Differential Equations package", BIT 63): 8 stages, order
/// 5(4), stiffly accurate, with an order-4 continuous extension. The coefficients (stages
/// and dense output) are those of OrdinaryDiffEq's `Rodas5PTableau` (SciML), the paper's
/// reference implementation, in the same Hairer form as RODAS4's; `tests/solver.rs` checks
/// the order they give (5, from the step ratio) and the dense output.
const P5A: [f64; 5] = [
    -7.502846399306121,
    2.561846144803919,
    -11.627539656261098,
    -0.18268767659942256,
    0.030198172008377946,
];
const RODAS5P: Tableau = Tableau {
    gamma: 0.21193756319429014,
    a: &[
        &[3.0],
        &[2.849394379747939, 0.45842242204463923],
        &[-6.954028509809101, 2.489845061869568, -10.358996098473584],
        &[
            2.8029986275628964,
            0.5072464736228206,
            -0.3988312541770524,
            -0.04721187230404641,
        ],
        &P5A,
        &[P5A[0], P5A[1], P5A[2], P5A[3], P5A[4], 1.0],
        &[P5A[0], P5A[1], P5A[2], P5A[3], P5A[4], 1.0, 1.0],
    ],
    c: &[
        &[-14.155112264123755],
        &[-17.97296035885952, -2.859693295451294],
        &[147.12150275711716, -1.41221402718213, 71.68940251302358],
        &[
            165.43517024871676,
            -0.4592823456491126,
            42.90938336958603,
            -5.961986721573306,
        ],
        &[
            24.854864614690072,
            -3.0009227002832186,
            47.4931110020768,
            5.5814197821558125,
            -0.6610691825249471,
        ],
        &[
            30.91273214028599,
            -3.1208243349937974,
            77.79954646070892,
            34.28646028294783,
            -19.097331116725623,
            -28.087943162872662,
        ],
        &[
            37.80277123390563,
            -3.2571969029072276,
            112.26918849496327,
            66.9347231244047,
            -40.06618937091002,
            -54.66780262877968,
            -9.48861652309627,
        ],
    ],
    t: &[
        0.6358126895828704,
        0.4095798393397535,
        0.9769306725060716,
        0.4288403609558664,
        1.0,
        1.0,
        1.0,
    ],
    d1: 0.21193756319429014,
    d: &[
        -0.42387512638858027,
        -0.3384627126235924,
        1.8046452872882734,
        2.325825639765069,
        0.0,
        0.0,
        0.0,
    ],
    dense: &[
        &[
            25.948786856663858,
            -2.5579724845846235,
            10.433815404888879,
            -2.3679251022685204,
            0.524948541321073,
            1.1241088310450404,
            0.4272876194431874,
            -0.17202221070155493,
        ],
        &[
            -9.91568850695171,
            -0.9689944594115154,
            3.0438037242978453,
            -24.495224566215796,
            20.176138334709044,
            15.98066361424651,
            -6.789040303419874,
            -6.710236069923372,
        ],
        &[
            11.419903575922262,
            2.8879645146136994,
            72.92137995996029,
            80.12511834622643,
            -52.072871366152654,
            -59.78993625266729,
            -0.15582684282751913,
            4.883087185713722,
        ],
    ],
    exponent: 0.2,
};

/// Largest number of stages of the methods here.
const MAX_STAGES: usize = 8;

/// Options of the integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Relative tolerance (absolute tolerance per state is `rtol·scale_i`).
    pub rtol: f64,
    /// First trial step, s.
    pub initial_step_s: f64,
    /// Largest step, s.
    pub max_step_s: f64,
    /// Step budget (accepted + rejected).
    pub max_steps: usize,
    /// How the Jacobian is formed.
    pub jacobian: JacobianKind,
    /// Which Rosenbrock method steps.
    pub method: Method,
}

/// The Rosenbrock method of an integration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// RODAS4 (Hairer & Wanner): 6 stages, order 4(3), cubic continuous extension.
    #[default]
    Rodas4,
    /// Rodas5P (Steinebach 2023): 8 stages, order 5(4), quartic continuous extension.
    Rodas5p,
}

/// How the solver forms the Jacobian `∂f/∂y` of the dynamic states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JacobianKind {
    /// The system's own exact Jacobian ([`super::OdeSystem::jacobian`]; the vehicle's is
    /// forward-mode automatic differentiation of its right-hand side), finite differences
    /// for a system without one.
    #[default]
    Exact,
    /// Forward differences, one right-hand side per dynamic state (`δ = √ε·max(|y|, scale)`).
    FiniteDifference,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            initial_step_s: 1e-6,
            max_step_s: f64::INFINITY,
            max_steps: 5_000_000,
            jacobian: JacobianKind::Exact,
            method: Method::Rodas4,
        }
    }
}

/// One accepted step with its continuous extension.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// Start of the step, s.
    pub t0: f64,
    /// Step size, s.
    pub h: f64,
    n: usize,
    y0: [f64; MAX_STATES],
    y1: [f64; MAX_STATES],
    d1: [f64; MAX_STATES],
    d2: [f64; MAX_STATES],
    d3: [f64; MAX_STATES],
}

impl Step {
    /// End of the step, s.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// State at the end of the step.
    pub fn end_state(&self) -> &[f64] {
        &self.y1[..self.n]
    }

    /// Shorten the step to end at `t` (an event), keeping its continuous extension: the
    /// quartic `y0 + a·θ + b·θ² + c·θ³ + e·θ⁴` (with `a = y1 − y0 + d1`, `b = d2 − d1`,
    /// `c = d3 − d2`, `e = −d3`; RODAS4's `d3` is 0) is re-expressed in `θ' = θ/s`,
    /// `s = (t − t0)/h`, so the cut step interpolates exactly as the whole one did on `[t0, t]`.
    pub fn cut(&mut self, t: f64) {
        let s = ((t - self.t0) / self.h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let s4 = s2 * s2;
        for i in 0..self.n {
            let a = self.y1[i] - self.y0[i] + self.d1[i];
            let b = self.d2[i] - self.d1[i];
            let c = self.d3[i] - self.d2[i];
            let e = -self.d3[i];
            let (a, b, c, e) = (a * s, b * s2, c * s3, e * s4);
            self.y1[i] = self.y0[i] + a + b + c + e;
            self.d3[i] = -e;
            self.d2[i] = -c - e;
            self.d1[i] = -c - e - b;
        }
        self.h = t - self.t0;
    }

    /// State at the start of the step.
    pub fn start_state(&self) -> &[f64] {
        &self.y0[..self.n]
    }

    /// Dense output `y(t0 + θh) = (1−θ)·y0 + θ·(y1 + (1−θ)·(d1 + θ·(d2 + θ·d3)))`, t in
    /// [t0, t0 + h] (`d3` = 0 for RODAS4's cubic).
    pub fn interpolate(&self, t: f64, out: &mut [f64]) {
        let th = ((t - self.t0) / self.h).clamp(0.0, 1.0);
        with_states!(self.n, interpolate_fixed(self, th, out));
    }
}

/// [`Step::interpolate`] at `θ = th` over the step's `N` states (a loop of known length).
#[inline(always)]
fn interpolate_fixed<const N: usize>(step: &Step, th: f64, out: &mut [f64]) {
    let th1 = 1.0 - th;
    let out: &mut [f64; N] = (&mut out[..N]).try_into().expect("N states");
    for i in 0..N {
        let d = step.d1[i] + th * (step.d2[i] + th * step.d3[i]);
        out[i] = th1 * step.y0[i] + th * (step.y1[i] + th1 * d);
    }
}

/// How an integration ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// At the requested end time.
    Reached,
    /// The step callback asked to stop.
    Stopped,
    /// Event `index` occurred at `t` (the state there is [`Outcome::y`]).
    Event {
        /// Which event function rose through zero.
        index: usize,
    },
}

/// Result of an integration: the work, where it ended, the state there, and the last
/// step size (a good first step to continue with).
#[derive(Debug, Clone, Copy)]
pub struct Outcome {
    /// Work done.
    pub stats: SolverStats,
    /// Why it ended.
    pub end: End,
    /// Time at the end, s.
    pub t: f64,
    y: [f64; MAX_STATES],
    n: usize,
    /// Last accepted step size, s.
    pub last_step_s: f64,
}

impl Outcome {
    /// State at the end.
    pub fn y(&self) -> &[f64] {
        &self.y[..self.n]
    }
}

/// The Rosenbrock integrator: RODAS4 or Rodas5P by [`SolverOptions::method`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Rosenbrock {
    /// Options.
    pub options: SolverOptions,
}

/// Failure of an integration: the error and the work done until then.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// What went wrong.
    pub error: SimError,
    /// Work done.
    pub stats: SolverStats,
}

/// `f` and the event functions `g` at `(t, y)` in one evaluation, and the exact Jacobian with
/// them when `with_jacobian` and the system has one ([`OdeSystem::jacobian_events`]; `true`:
/// the next step's Jacobian is ready), counted in `stats`. The solver's evaluation at an
/// integration's start and at every accepted step's end.
#[allow(clippy::too_many_arguments)]
fn f_and_events<S: OdeSystem>(
    sys: &S,
    with_jacobian: bool,
    t: f64,
    y: &[f64],
    f: &mut [f64],
    jac: &mut [[f64; MAX_STATES]; MAX_DYN],
    g: &mut [f64],
    stats: &mut SolverStats,
) -> bool {
    let ready = with_jacobian && sys.jacobian_events(t, y, f, jac, g);
    if ready {
        stats.jacobians += 1;
    } else {
        sys.rhs_events(t, y, f, g);
    }
    stats.rhs_evaluations += 1;
    ready
}

#[inline]
fn all_finite(v: &[f64]) -> bool {
    // without a branch per element (the vectors are short and almost always finite)
    v.iter().fold(true, |all, x| all & x.is_finite())
}

impl Rosenbrock {
    /// Integrator with the given options.
    pub fn new(options: SolverOptions) -> Self {
        Self { options }
    }

    /// Integrate `sys` from `(t0, y0)` to `t_end`, calling `on_step` after every accepted
    /// step (return `false` from it to stop early). Stops at the first event of `sys`
    /// (the step that contains it is cut at the event time before `on_step` sees it).
    pub fn integrate<S: OdeSystem, F: FnMut(&Step) -> bool>(
        &self,
        sys: &S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        on_step: F,
    ) -> Result<Outcome, Failure> {
        // one copy of the step loop per method, its tableau a constant (loops of known length)
        match self.options.method {
            Method::Rodas4 => self.integrate_with(&RODAS4, sys, t0, y0, t_end, on_step),
            Method::Rodas5p => self.integrate_with(&RODAS5P, sys, t0, y0, t_end, on_step),
        }
    }

    #[inline(always)]
    fn integrate_with<S: OdeSystem, F: FnMut(&Step) -> bool>(
        &self,
        tab: &'static Tableau,
        sys: &S,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        mut on_step: F,
    ) -> Result<Outcome, Failure> {
        let n = sys.dim();
        let nd = sys.dyn_dim();
        let ne = sys.event_count();
        assert!(n <= MAX_STATES && nd <= MAX_DYN && nd <= n && y0.len() == n && ne <= MAX_EVENTS);
        let rtol = self.options.rtol;
        let mut scale = [0.0; MAX_STATES];
        for (i, s) in scale.iter_mut().enumerate().take(n) {
            *s = sys.scale(i);
        }
        let mut stats = SolverStats::default();
        let mut t = t0;
        let mut y = [0.0; MAX_STATES];
        y[..n].copy_from_slice(y0);
        let mut h = self
            .options
            .initial_step_s
            .min(t_end - t0)
            .min(self.options.max_step_s);
        let autonomous = sys.autonomous();
        let mut f0 = [0.0; MAX_STATES];
        let mut jac = [[0.0; MAX_STATES]; MAX_DYN]; // jac[j][i] = ∂f_i/∂y_j (column j)
        let mut dfdt = [0.0; MAX_STATES];
        let last = tab.a.len(); // index of the last stage's k
        let mut k = [[0.0; MAX_STATES]; MAX_STAGES];
        let mut ynew = [0.0; MAX_STATES];
        let mut dy = [0.0; MAX_STATES];
        let mut tmp = [0.0; MAX_STATES];
        let mut need_jac = true;
        // the Jacobian at the step's start came with the last step's end
        let mut jac_ready = false;
        let mut lu = Lu::zeroed();
        let mut last_rejected = false;
        let mut last_accepted: Option<(f64, f64)> = None;
        let eps_sqrt = f64::EPSILON.sqrt();
        let mut g0 = [0.0; MAX_EVENTS];
        let mut g1 = [0.0; MAX_EVENTS];
        let mut f0_ready = false;
        let done = |stats: SolverStats, end: End, t: f64, y: &[f64], h: f64| {
            let mut yy = [0.0; MAX_STATES];
            yy[..n].copy_from_slice(&y[..n]);
            Outcome {
                stats,
                end,
                t,
                y: yy,
                n,
                last_step_s: h,
            }
        };
        if t_end <= t0 {
            return Ok(done(stats, End::Reached, t0, y0, h));
        }
        // an interval shorter than the smallest step admitted at t0 is the rounding between
        // two clocks (a shift's end and a communication point, each a sum of its own): there
        // is nothing to integrate, the state at t0 is the state at t_end; the step proposed is
        // handed on
        if t_end - t0 < 1e-14 * t0.abs().max(1.0) {
            return Ok(done(
                stats,
                End::Reached,
                t_end,
                y0,
                self.options.initial_step_s,
            ));
        }
        let exact_jacobian = self.options.jacobian == JacobianKind::Exact;
        if ne > 0 {
            // the events at the start, with f0 and (exact) the first step's Jacobian
            jac_ready = f_and_events(
                sys,
                exact_jacobian,
                t,
                &y[..n],
                &mut f0[..n],
                &mut jac,
                &mut g0[..ne],
                &mut stats,
            );
            f0_ready = true;
        }
        loop {
            if stats.steps + stats.rejected_steps >= self.options.max_steps {
                return Err(Failure {
                    error: SimError::TooManySteps {
                        time_s: t,
                        max_steps: self.options.max_steps,
                    },
                    stats,
                });
            }
            let hmin = 1e-14 * t.abs().max(1.0);
            if h < hmin {
                return Err(Failure {
                    error: SimError::StepSizeTooSmall {
                        time_s: t,
                        step_s: h,
                    },
                    stats,
                });
            }
            if need_jac {
                // the exact Jacobian also gives f(t, y) (its value part); it may have come with
                // the last step's end already (`jacobian_events`)
                let ready = std::mem::take(&mut jac_ready);
                let exact =
                    ready || (exact_jacobian && sys.jacobian(t, &y[..n], &mut dy[..n], &mut jac));
                if !f0_ready {
                    if exact {
                        f0[..n].copy_from_slice(&dy[..n]);
                    } else {
                        sys.rhs(t, &y[..n], &mut f0[..n]);
                    }
                    stats.rhs_evaluations += 1;
                }
                f0_ready = false;
                if !all_finite(&f0[..n])
                    || (exact && !jac[..nd].iter().all(|c| all_finite(&c[..n])))
                {
                    return Err(Failure {
                        error: SimError::NonFinite { time_s: t },
                        stats,
                    });
                }
                if !exact {
                    let mut yp = y;
                    for j in 0..nd {
                        let delta = eps_sqrt * y[j].abs().max(scale[j]);
                        yp[j] = y[j] + delta;
                        let dj = yp[j] - y[j];
                        sys.rhs(t, &yp[..n], &mut dy[..n]);
                        yp[j] = y[j];
                        for i in 0..n {
                            jac[j][i] = (dy[i] - f0[i]) / dj;
                        }
                    }
                    stats.rhs_evaluations += nd;
                }
                if !autonomous {
                    let dt = eps_sqrt * t.abs().max(1e-3);
                    sys.rhs(t + dt, &y[..n], &mut dy[..n]);
                    stats.rhs_evaluations += 1;
                    for i in 0..n {
                        dfdt[i] = (dy[i] - f0[i]) / dt;
                    }
                }
                if !ready {
                    stats.jacobians += 1;
                }
                need_jac = false;
            }
            // a step that would end past the end time, or leave a sliver of rounding size
            // before it, ends on it — but a step just rejected is not stretched back (it
            // would be rejected again, for ever, when the right-hand side jumps on the end)
            if t + h > t_end || (!last_rejected && (t_end - (t + h)) < 1e-12 * t_end.abs().max(1.0))
            {
                h = t_end - t;
            }
            // E = I/(γh) − J on the dynamic block
            let fac = 1.0 / (tab.gamma * h);
            {
                let e = lu.matrix_mut();
                for (i, row) in e.iter_mut().enumerate().take(nd) {
                    for (j, v) in row.iter_mut().enumerate().take(nd) {
                        *v = -jac[j][i];
                    }
                    row[i] += fac;
                }
            }
            stats.factorisations += 1;
            if !lu.refactor(nd) {
                h *= 0.25;
                stats.rejected_steps += 1;
                if stats.rejected_steps > 50 && h < hmin {
                    return Err(Failure {
                        error: SimError::Singular { time_s: t },
                        stats,
                    });
                }
                continue;
            }
            let lu = &lu;
            // solve (I/(γh) − J)·k = rhs; quadrature rows: k_z = (rhs_z + J_zy·k_y)/fac
            let solve = |rhs: &mut [f64; MAX_STATES]| {
                with_size!(
                    nd,
                    stage_solve(lu, &jac, rhs, n, fac),
                    unreachable!("nd ≤ MAX_DYN")
                )
            };
            let inv_h = 1.0 / h;
            let mut ok = true;
            // stage 1
            for i in 0..n {
                k[0][i] = f0[i]
                    + if autonomous {
                        0.0
                    } else {
                        h * tab.d1 * dfdt[i]
                    };
            }
            solve(&mut k[0]);
            // stages 2..=s; each state's sums run over the stages in order, as written out
            // (`y_i + a_1·k_1i + a_2·k_2i + …`), one stage at a time over all the states
            for s in 0..last {
                let a = tab.a[s];
                let c = tab.c[s];
                ynew[..n].copy_from_slice(&y[..n]);
                with_states!(n, accumulate(&mut ynew, a.iter().copied().zip(&k)));
                if !all_finite(&ynew[..n]) {
                    ok = false;
                    break;
                }
                sys.rhs(t + tab.t[s] * h, &ynew[..n], &mut dy[..n]);
                stats.rhs_evaluations += 1;
                if !all_finite(&dy[..n]) {
                    ok = false;
                    break;
                }
                let (done, next) = k.split_at_mut(s + 1);
                let ks = &mut next[0];
                ks[..n].copy_from_slice(&dy[..n]);
                with_states!(
                    n,
                    accumulate(ks, c.iter().map(|cj| cj * inv_h).zip(done.iter()))
                );
                if !autonomous && tab.d[s] != 0.0 {
                    let hd = h * tab.d[s];
                    for (v, di) in ks[..n].iter_mut().zip(&dfdt[..n]) {
                        *v += hd * di;
                    }
                }
                solve(ks);
            }
            // y1 = the last stage's point + its k (stiffly accurate); error estimate that k
            let mut err = 0.0;
            if ok {
                err = with_states!(n, step_end(&mut ynew, &k[last], &y, &scale, rtol));
                err = (err / n as f64).sqrt();
                ok = err.is_finite() && all_finite(&ynew[..n]);
            }
            if !ok {
                h *= 0.25;
                stats.rejected_steps += 1;
                last_rejected = true;
                continue;
            }
            let factor = (0.9 * err.max(1e-10).powf(-tab.exponent)).clamp(0.2, 6.0);
            if err <= 1.0 {
                let mut step = Step {
                    t0: t,
                    h,
                    n,
                    y0: y,
                    y1: ynew,
                    d1: [0.0; MAX_STATES],
                    d2: [0.0; MAX_STATES],
                    d3: [0.0; MAX_STATES],
                };
                for (m, row) in tab.dense.iter().enumerate() {
                    let d = match m {
                        0 => &mut step.d1,
                        1 => &mut step.d2,
                        _ => &mut step.d3,
                    };
                    // summed over the stages in order, each state's sum as written out
                    with_states!(n, accumulate(d, row.iter().copied().zip(&k)));
                }
                stats.steps += 1;
                need_jac = true;
                let mut event = None;
                if ne > 0 {
                    // f at the step's end is the next step's f0: one evaluation serves both,
                    // and the next step's exact Jacobian with them when the integration goes
                    // on from there (its value part is that f)
                    jac_ready = f_and_events(
                        sys,
                        exact_jacobian && t + h < t_end,
                        t + h,
                        &ynew[..n],
                        &mut f0[..n],
                        &mut jac,
                        &mut g1[..ne],
                        &mut stats,
                    );
                    f0_ready = true;
                    event = locate_event(sys, &step, &g0[..ne], &g1[..ne], &mut tmp);
                }
                if let Some((index, te)) = event {
                    // the integration ends on the state the event was located on (its g > 0
                    // there: the dense output at te, or the step's own end): the cut step's
                    // re-expressed end may differ from it by a rounding error, on the other
                    // side of the crossing
                    if te < step.t1() {
                        step.interpolate(te, &mut tmp[..n]);
                        step.cut(te);
                        step.y1[..n].copy_from_slice(&tmp[..n]);
                    }
                    on_step(&step);
                    return Ok(done(stats, End::Event { index }, te, &step.y1, h));
                }
                t += h;
                y = ynew;
                g0 = g1;
                let go_on = on_step(&step);
                if !go_on {
                    return Ok(done(stats, End::Stopped, t, &y, h));
                }
                if t >= t_end {
                    return Ok(done(stats, End::Reached, t, &y, h));
                }
                // predictive (Gustafsson) control as in Hairer's RODAS: also use the error
                // trend over the last two accepted steps, which cuts rejections
                let mut factor = factor;
                if let Some((h_acc, err_acc)) = last_accepted {
                    let e = err.max(1e-10);
                    let gus = (0.9 * (h / h_acc) * (err_acc / (e * e)).powf(tab.exponent))
                        .clamp(0.2, 6.0);
                    factor = factor.min(gus);
                }
                last_accepted = Some((h, err.max(1e-2)));
                if last_rejected {
                    factor = factor.min(1.0);
                }
                last_rejected = false;
                h = (h * factor).min(self.options.max_step_s);
            } else {
                stats.rejected_steps += 1;
                last_rejected = true;
                h *= factor.min(1.0);
            }
        }
    }
}

/// `$f::<N>($arg, …)` with `N` the const equal to the state count `$n` (1 ..= 32 =
/// [`MAX_STATES`]): the loops over the states of a step's stage sums run to a known length.
macro_rules! with_states {
    ($n:expr, $f:ident($($arg:expr),*)) => {
        match $n {
            1 => $f::<1>($($arg),*), 2 => $f::<2>($($arg),*), 3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*), 5 => $f::<5>($($arg),*), 6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*), 8 => $f::<8>($($arg),*), 9 => $f::<9>($($arg),*),
            10 => $f::<10>($($arg),*), 11 => $f::<11>($($arg),*), 12 => $f::<12>($($arg),*),
            13 => $f::<13>($($arg),*), 14 => $f::<14>($($arg),*), 15 => $f::<15>($($arg),*),
            16 => $f::<16>($($arg),*), 17 => $f::<17>($($arg),*), 18 => $f::<18>($($arg),*),
            19 => $f::<19>($($arg),*), 20 => $f::<20>($($arg),*), 21 => $f::<21>($($arg),*),
            22 => $f::<22>($($arg),*), 23 => $f::<23>($($arg),*), 24 => $f::<24>($($arg),*),
            25 => $f::<25>($($arg),*), 26 => $f::<26>($($arg),*), 27 => $f::<27>($($arg),*),
            28 => $f::<28>($($arg),*), 29 => $f::<29>($($arg),*), 30 => $f::<30>($($arg),*),
            31 => $f::<31>($($arg),*), 32 => $f::<32>($($arg),*),
            _ => unreachable!("a system has 1 ..= MAX_STATES states"),
        }
    };
}
use with_states;

const _: () = assert!(
    MAX_STATES == 32,
    "with_states! lists the sizes 1..=MAX_STATES"
);

/// `out[i] += c_j·k_j[i]` for each term `(c_j, k_j)` in order and each of the `N` states:
/// one stage at a time over all the states, each state's sum as written out
/// (`out_i + c_1·k_1i + c_2·k_2i + …`), the same operations as loops over the run-time count.
#[inline(always)]
fn accumulate<'a, const N: usize>(
    out: &mut [f64; MAX_STATES],
    terms: impl Iterator<Item = (f64, &'a [f64; MAX_STATES])>,
) {
    let out: &mut [f64; N] = (&mut out[..N]).try_into().expect("N ≤ MAX_STATES");
    for (c, kj) in terms {
        for (v, kji) in out.iter_mut().zip(&kj[..N]) {
            *v += c * kji;
        }
    }
}

/// The step's end `y1 = ynew + k_last` over the `N` states, and the sum of the squared
/// scaled error estimates `(k_last,i / (rtol·scale_i + rtol·max(|y0,i|, |y1,i|)))²` in state
/// order (a loop of known length).
#[inline(always)]
fn step_end<const N: usize>(
    ynew: &mut [f64; MAX_STATES],
    k_last: &[f64; MAX_STATES],
    y: &[f64; MAX_STATES],
    scale: &[f64; MAX_STATES],
    rtol: f64,
) -> f64 {
    let mut err = 0.0;
    for i in 0..N {
        ynew[i] += k_last[i];
        let sc = rtol * scale[i] + rtol * y[i].abs().max(ynew[i].abs());
        let r = k_last[i] / sc;
        err += r * r;
    }
    err
}

/// Solve `(I/(γh) − J)·k = rhs` for one stage: the dynamic block by the LU at its size
/// `ND` (known at compile time through `with_size!`), then the quadrature rows, which stay
/// out of the factorisation: `k_z = (rhs_z + J_zy·k_y)/fac`.
#[inline(always)]
fn stage_solve<const ND: usize>(
    lu: &Lu,
    jac: &[[f64; MAX_STATES]; MAX_DYN],
    rhs: &mut [f64; MAX_STATES],
    n: usize,
    fac: f64,
) {
    lu.solve_fixed::<ND>(&mut rhs[..ND]);
    for i in ND..n {
        let mut s = rhs[i];
        for (col, kj) in jac[..ND].iter().zip(&rhs[..ND]) {
            s += col[i] * kj;
        }
        rhs[i] = s / fac;
    }
}

/// The earliest event in `step`: every `g_i` that rose through zero (from `≤ 0` at the start
/// to `> 0` at the end) is bracketed on the dense output and narrowed to the last bit of
/// time; returns the index and the first time at or after the crossing.
fn locate_event<S: OdeSystem>(
    sys: &S,
    step: &Step,
    g0: &[f64],
    g1: &[f64],
    buf: &mut [f64; MAX_STATES],
) -> Option<(usize, f64)> {
    let ne = g0.len();
    let mut best: Option<(usize, f64)> = None;
    for i in 0..ne {
        if !(g0[i] <= 0.0 && g1[i] > 0.0) {
            continue;
        }
        let mut g = |t: f64| {
            step.interpolate(t, &mut buf[..step.n]);
            sys.event(i, t, &buf[..step.n])
        };
        let (lo, mut hi, mut g_hi) = (step.t0, step.t0 + step.h, g1[i]);
        if let Some((_, tb)) = best {
            // only an earlier crossing matters
            let gb = g(tb);
            if gb <= 0.0 {
                continue;
            }
            (hi, g_hi) = (tb, gb);
        }
        best = Some((i, narrow(lo, g0[i], hi, g_hi, g)));
    }
    best
}

/// The crossing of `g` in `[lo, hi]` (`g(lo) = g_lo ≤ 0 < g(hi) = g_hi`) to the last bit:
/// the `hi` of a bracket whose two ends are adjacent floating-point numbers, as bisection
/// ends (the same bracket where `g` is monotone in the last bits). Regula falsi with the
/// Anderson–Björck scaling of an end kept twice (superlinear on a smooth `g`), its point
/// kept four ulps inside the bracket (so that a crossing reached to rounding from one side
/// closes from the other in one step), and a bisection after three steps that did not halve
/// the bracket (a `g` far from linear, or one that jumps: at most four evaluations per
/// halving; 61 against bisection's 52 on a jump, measured). On the paper-ICEM run's events, 7–11
/// evaluations where bisection took 46–55 (docs/performance.md, "The event's last bit").
fn narrow(
    mut lo: f64,
    mut g_lo: f64,
    mut hi: f64,
    mut g_hi: f64,
    mut g: impl FnMut(f64) -> f64,
) -> f64 {
    // which end the last step moved: -1 the lower, 1 the upper, 0 none yet
    let mut moved = 0;
    // the bracket's width three steps ago, and the steps since
    let (mut width_then, mut since) = (hi - lo, 0);
    for _ in 0..400 {
        let half = 0.5 * (lo + hi);
        if half <= lo || half >= hi {
            break;
        }
        let mut t = half;
        // a few ulps in from either end: a secant point that has reached one end's float
        // (the crossing found to rounding from one side) then closes the bracket from the
        // other in one step
        let d = 4.0 * f64::EPSILON * lo.abs().max(hi.abs());
        if since < 3 && hi - lo > 4.0 * d {
            let s = lo + (hi - lo) * (-g_lo / (g_hi - g_lo));
            if s.is_finite() {
                t = s.clamp(lo + d, hi - d);
            }
        }
        let gt = g(t);
        if gt > 0.0 {
            if moved == 1 {
                // Anderson–Björck: the end kept again has its value scaled down
                let m = 1.0 - gt / g_hi;
                g_lo *= if m > 0.0 { m } else { 0.5 };
            }
            hi = t;
            g_hi = gt;
            moved = 1;
        } else {
            if moved == -1 {
                let m = 1.0 - gt / g_lo;
                g_hi *= if m > 0.0 { m } else { 0.5 };
            }
            lo = t;
            g_lo = gt;
            moved = -1;
        }
        since += 1;
        if hi - lo <= 0.5 * width_then || t == half {
            (width_then, since) = (hi - lo, 0);
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cutting a step keeps its continuous extension: the cut step interpolates on [t0, t]
    /// exactly (to rounding) as the whole step did, for a cubic (d3 = 0) and a quartic.
    #[test]
    fn a_cut_step_interpolates_as_the_whole_step() {
        for d3 in [0.0, 0.37] {
            let mut whole = Step {
                t0: 2.0,
                h: 0.5,
                n: 2,
                y0: [0.0; MAX_STATES],
                y1: [0.0; MAX_STATES],
                d1: [0.0; MAX_STATES],
                d2: [0.0; MAX_STATES],
                d3: [0.0; MAX_STATES],
            };
            whole.y0[..2].copy_from_slice(&[1.0, -3.0]);
            whole.y1[..2].copy_from_slice(&[1.5, -2.0]);
            whole.d1[..2].copy_from_slice(&[0.2, -0.7]);
            whole.d2[..2].copy_from_slice(&[-0.4, 1.1]);
            whole.d3[..2].copy_from_slice(&[d3, -d3]);
            let mut cut = whole;
            cut.cut(2.3);
            assert!((cut.t1() - 2.3).abs() < 1e-15);
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            for j in 0..=10 {
                let t = 2.0 + 0.03 * j as f64;
                whole.interpolate(t, &mut a);
                cut.interpolate(t, &mut b);
                for i in 0..2 {
                    assert!(
                        (a[i] - b[i]).abs() < 1e-14,
                        "d3 {d3}, t {t}: {a:?} vs {b:?}"
                    );
                }
            }
            // the end state is the whole step's value at the cut
            whole.interpolate(2.3, &mut a);
            assert!((cut.end_state()[0] - a[0]).abs() < 1e-14);
        }
    }

    /// The smallest time of a bracket `[lo, hi]` at which `g` is positive, and the number of
    /// evaluations `narrow` took to find it.
    fn narrowed(lo: f64, hi: f64, g: impl Fn(f64) -> f64) -> (f64, usize) {
        let mut calls = 0;
        let t = narrow(lo, g(lo), hi, g(hi), |t| {
            calls += 1;
            g(t)
        });
        (t, calls)
    }

    /// The bracket ends on adjacent floats around the crossing, with `g > 0` at its upper end
    /// (the event time) and `≤ 0` at the float below: for a line through an exactly
    /// representable root (the answer is the float above it), a smooth curve (whose root
    /// is known only through `g`), a jump (where the secant is no use) and a root on the
    /// bracket's lower end itself. The evaluation budgets are derived from the method, not
    /// read off a run (`d` = 4·ε·max(|lo|, |hi|), the inset; ulp(x) = ε·2^⌊log2 x⌋):
    /// - a line: the first secant point is the root exactly (10 + 0.5·0.375/0.5); then
    ///   g(lo) = 0 puts the next point at lo + d, above the root, and the bracket of d =
    ///   9.3e-15 ≈ 5.25 ulp(10.375) takes ⌈log2 5.25⌉ = 3 bisections: 1 + 1 + 3 = 5;
    /// - a root on the lower end: lo + d first (d = 2.7e-15 = 6 ulp(2)), then ⌈log2 6⌉ = 3
    ///   bisections: 4;
    /// - a jump: three steps that did not halve the bracket are followed by a bisection, so
    ///   each halving costs at most four evaluations, and bisection needs
    ///   ⌈log2(width/ulp)⌉ halvings: at most 4 × that;
    /// - e^t − 3 from [0.5, 1.5]: Anderson–Björck converges with order about 1.7, so from a
    ///   relative error of 1/2 to one of ε (0.5^(1.7^k) ≤ 2^-52: 1.7^k ≥ 52, k = 8), one step
    ///   across from the inset, and at most 3 bisections of the inset bracket: 12; bisection
    ///   would take 52.
    #[test]
    fn an_event_is_narrowed_to_the_last_bit() {
        let bisection = |lo: f64, hi: f64| ((hi - lo) / (f64::EPSILON * hi)).log2().ceil() as usize;
        // a line: root 10.375 (exact in binary)
        let (t, calls) = narrowed(10.0, 10.5, |t| t - 10.375);
        assert_eq!(t, 10.375f64.next_up());
        assert!(calls <= 5, "{calls} evaluations for a line");
        // a smooth curve: e^t = 3 near t = 1.0986
        let g = |t: f64| t.exp() - 3.0;
        let (t, calls) = narrowed(0.5, 1.5, g);
        assert!(g(t) > 0.0 && g(t.next_down()) <= 0.0, "t = {t}");
        assert!((t - 3f64.ln()).abs() <= 4.0 * f64::EPSILON);
        assert!(calls <= 12, "{calls} evaluations for e^t - 3");
        assert!(bisection(0.5, 1.5) >= 50);
        // a jump at 0.3 (g = -1 up to it, +1 after)
        let jump = |t: f64| if t > 0.3 { 1.0 } else { -1.0 };
        let (t, calls) = narrowed(0.0, 1.0, jump);
        assert_eq!(t, 0.3f64.next_up());
        assert!(
            calls <= 4 * bisection(0.0, 1.0),
            "{calls} evaluations for a jump"
        );
        // g = 0 on the lower end: the float above it
        let (t, calls) = narrowed(2.0, 3.0, |t| t - 2.0);
        assert_eq!(t, 2f64.next_up());
        assert!(calls <= 4, "{calls} evaluations from a root on the end");
    }

    /// The stage sums, the step's end with its error sum and the dense output, run to a
    /// length known at compile time (`with_states!`), give for every state count 1 ..= 32 the
    /// bits of the plain loops over the run-time count they replace, and leave the entries
    /// past the count as they were.
    #[test]
    fn every_state_count_gives_the_plain_loops_bits() {
        let mut r = crate::solver::linalg::tests::numbers(7);
        for n in 1..=MAX_STATES {
            let mut k = [[0.0; MAX_STATES]; MAX_STAGES];
            for row in k.iter_mut() {
                row.iter_mut().for_each(|v| *v = r());
            }
            let coef: Vec<f64> = (0..5).map(|_| r()).collect();
            let base: [f64; MAX_STATES] = std::array::from_fn(|_| r());
            // the stage sums
            let mut fixed = base;
            with_states!(n, accumulate(&mut fixed, coef.iter().copied().zip(&k)));
            let mut plain = base;
            for (c, kj) in coef.iter().zip(&k) {
                for i in 0..n {
                    plain[i] += c * kj[i];
                }
            }
            assert_eq!(fixed.map(f64::to_bits), plain.map(f64::to_bits), "n = {n}");
            // the step's end and its error sum
            let scale: [f64; MAX_STATES] = std::array::from_fn(|_| r().abs() + 0.1);
            let (mut y1_fixed, mut y1_plain) = (fixed, fixed);
            let e_fixed = with_states!(n, step_end(&mut y1_fixed, &k[3], &base, &scale, 1e-6));
            let mut e_plain = 0.0;
            for i in 0..n {
                y1_plain[i] += k[3][i];
                let sc = 1e-6 * scale[i] + 1e-6 * base[i].abs().max(y1_plain[i].abs());
                let q = k[3][i] / sc;
                e_plain += q * q;
            }
            assert_eq!(e_fixed.to_bits(), e_plain.to_bits(), "n = {n}");
            assert_eq!(y1_fixed.map(f64::to_bits), y1_plain.map(f64::to_bits));
            // the dense output
            let step = Step {
                t0: 1.0,
                h: 0.25,
                n,
                y0: base,
                y1: y1_fixed,
                d1: k[0],
                d2: k[1],
                d3: k[2],
            };
            let mut out = [9.0; MAX_STATES];
            step.interpolate(1.1, &mut out);
            let (th, th1) = ((1.1 - 1.0) / 0.25, 1.0 - (1.1 - 1.0) / 0.25);
            for i in 0..MAX_STATES {
                let want = if i < n {
                    let d = k[0][i] + th * (k[1][i] + th * k[2][i]);
                    th1 * base[i] + th * (y1_fixed[i] + th1 * d)
                } else {
                    9.0
                };
                assert_eq!(out[i].to_bits(), want.to_bits(), "n = {n}, state {i}");
            }
        }
    }
}
