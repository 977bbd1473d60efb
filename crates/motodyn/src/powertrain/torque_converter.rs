//! Torque converter — docs/model.md §6, paper eqs. (8)–(12).

use super::pieces;
use crate::error::Check;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// Torque-converter parameters as written in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TorqueConverterParams {
    /// Speed-ratio grid Rw = ωT/ωI, strictly increasing, in [0, 1].
    pub speed_ratio: Vec<f64>,
    /// Torque ratio RT = TT/TI at each grid point, > 0.
    pub torque_ratio: Vec<f64>,
    /// Capacity factor K = ωI/√TI at each grid point, (rad/s)/√(N·m); `inf` allowed (coupling).
    pub capacity_factor: Vec<f64>,
    /// Impeller inertia, kg·m².
    pub impeller_inertia_kg_m2: f64,
    /// Turbine inertia, kg·m².
    pub turbine_inertia_kg_m2: f64,
}

impl Default for TorqueConverterParams {
    /// The table of docs/model.md §6.
    fn default() -> Self {
        Self {
            speed_ratio: vec![0.0, 0.5, 0.6, 0.7, 0.8, 0.87, 0.92, 0.94, 0.96, 0.97, 1.0],
            torque_ratio: vec![
                2.232, 1.5462, 1.4058, 1.2746, 1.1528, 1.0732, 1.0192, 0.9983, 0.9983, 0.9983,
                0.9983,
            ],
            capacity_factor: vec![
                12.2938,
                12.8588,
                13.1452,
                13.6285,
                14.6163,
                16.2675,
                19.3503,
                22.1046,
                29.9986,
                50.0,
                f64::INFINITY,
            ],
            impeller_inertia_kg_m2: 0.01,
            turbine_inertia_kg_m2: 0.01,
        }
    }
}

impl TorqueConverterParams {
    /// Check the tables (keys under `prefix`).
    pub fn check(&self, prefix: &str) -> Check {
        let mut c = Check::new(prefix);
        let n = self.speed_ratio.len();
        if !(2..=MAX_TABLE).contains(&n) {
            c.fail(
                "speed_ratio",
                format!("{n} points"),
                &format!("between 2 and {MAX_TABLE} grid points"),
            );
        }
        if self.torque_ratio.len() != n {
            c.fail(
                "torque_ratio",
                format!("{} values", self.torque_ratio.len()),
                &format!("as many values as speed_ratio ({n})"),
            );
        }
        if self.capacity_factor.len() != n {
            c.fail(
                "capacity_factor",
                format!("{} values", self.capacity_factor.len()),
                &format!("as many values as speed_ratio ({n})"),
            );
        }
        for (i, &r) in self.speed_ratio.iter().enumerate() {
            if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
                c.fail(
                    &format!("speed_ratio[{i}]"),
                    crate::error::num(r),
                    "a number in [0, 1]",
                );
            }
        }
        for i in 1..n {
            if self.speed_ratio[i] <= self.speed_ratio[i - 1] || self.speed_ratio[i].is_nan() {
                c.fail(
                    &format!("speed_ratio[{i}]"),
                    self.speed_ratio[i],
                    "a strictly increasing grid",
                );
            }
        }
        for (i, &r) in self.torque_ratio.iter().enumerate() {
            if !(r.is_finite() && r > 0.0) {
                c.fail(
                    &format!("torque_ratio[{i}]"),
                    crate::error::num(r),
                    "a finite number > 0",
                );
            }
        }
        for (i, &k) in self.capacity_factor.iter().enumerate() {
            if k.is_nan() || k <= 0.0 {
                c.fail(
                    &format!("capacity_factor[{i}]"),
                    k,
                    "a number > 0 (inf allowed)",
                );
            }
        }
        c.positive("impeller_inertia_kg_m2", self.impeller_inertia_kg_m2);
        c.positive("turbine_inertia_kg_m2", self.turbine_inertia_kg_m2);
        c
    }
}

/// Maximum grid size of the converter tables (keeps the component `Copy` and allocation-free).
pub const MAX_TABLE: usize = 32;

/// A validated torque converter. Tables hold `RT` and `1/K²` on the `Rw` grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueConverter {
    n: usize,
    rw: [f64; MAX_TABLE],
    rt: [f64; MAX_TABLE],
    inv_k2: [f64; MAX_TABLE],
    /// Number of kinks.
    nk: usize,
    /// The kinks of the law as values of the speed ratio Rw = ωT/ωI, increasing: the grid
    /// points (drive), 1 (drive ↔ coast) and the grid's inner points seen from the coast side
    /// (`Rw = 1/x`, where the coast ratio ωI/ωT crosses `x`).
    kinks: [f64; MAX_KINKS],
    /// The law on each piece between two kinks (piece `j` lies between `kinks[j − 1]` and
    /// `kinks[j]`; `nk + 1` pieces).
    pieces: [Piece; MAX_KINKS + 1],
    /// Impeller inertia, kg·m².
    pub impeller_inertia_kg_m2: f64,
    /// Turbine inertia, kg·m².
    pub turbine_inertia_kg_m2: f64,
}

/// Most kinks of a converter's law (`docs/model.md` §6.1).
const MAX_KINKS: usize = 2 * MAX_TABLE;

/// Which side of a table a piece of the law reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Along {
    /// Before the grid's first point (the first value held).
    #[default]
    Below,
    /// On grid interval `i` (`x[i] ≤ v ≤ x[i + 1]`), and its linear extension beyond.
    In(usize),
    /// After the grid's last point (the last value held).
    Above,
}

impl Along {
    /// The table position of `v` on this piece: its interval and fraction, extended
    /// linearly past the interval's ends (what [`locate`] gives inside it).
    #[inline(always)]
    fn at<S: Real>(self, x: &[f64], v: S) -> (usize, S) {
        match self {
            Along::Below => (0, S::cst(0.0)),
            Along::In(i) => (i, (v - x[i]) / (x[i + 1] - x[i])),
            Along::Above => (x.len() - 1, S::cst(0.0)),
        }
    }
}

/// One smooth piece of the converter's law: drive (`Rw ≤ 1`, tables read at Rw) or coast
/// (`Rw > 1`, the coupling read at ωI/ωT), and where on the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Piece {
    coast: bool,
    along: Along,
}

/// Impeller and turbine torques of the converter, N·m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConverterTorques<S = f64> {
    /// Torque absorbed by the impeller (a load on the engine shaft).
    pub impeller_n_m: S,
    /// Torque delivered to the turbine.
    pub turbine_n_m: S,
    /// Speed ratio ωT/ωI (0 when ωI = 0).
    pub speed_ratio: S,
}

/// Where `v` falls on the grid `x`: the interval `i` and the fraction `t` along it, so that
/// a table `y` interpolates linearly to `y[i] + t·(y[i+1] − y[i])` (held constant outside:
/// `t = 0` at the ends). A point exactly on an end of the grid belongs to the end interval,
/// so that its derivative is the table's slope there (the speed ratio of a converter in
/// drive reaches 1 from below, where the held value beyond would give a zero slope).
#[inline]
fn locate<S: Real>(x: &[f64], v: S) -> (usize, S) {
    let n = x.len();
    let r = v.re();
    if n < 2 || r < x[0] {
        return (0, S::cst(0.0));
    }
    if r > x[n - 1] {
        return (n - 1, S::cst(0.0));
    }
    // grids are short (≤ 32): a linear scan beats a binary search
    let mut i = 1;
    while x[i] < r {
        i += 1;
    }
    (i - 1, (v - x[i - 1]) / (x[i] - x[i - 1]))
}

/// Linear interpolation of `y` at a located point.
#[inline]
fn at<S: Real>(y: &[f64], (i, t): (usize, S)) -> S {
    // the held ends (and a one-point table) have no slope
    if i + 1 >= y.len() {
        return S::cst(y[i]);
    }
    // on a grid point the value is the table's own (no rounding), the slope the interval's
    if t.re() == 1.0 {
        return S::cst(y[i + 1]) + (t - 1.0) * (y[i + 1] - y[i]);
    }
    S::cst(y[i]) + t * (y[i + 1] - y[i])
}

impl TorqueConverter {
    /// Build from checked parameters (tables of at most [`MAX_TABLE`] points).
    pub fn new(p: &TorqueConverterParams) -> Self {
        let n = p.speed_ratio.len().min(MAX_TABLE);
        let mut rw = [0.0; MAX_TABLE];
        let mut rt = [0.0; MAX_TABLE];
        let mut inv_k2 = [0.0; MAX_TABLE];
        for i in 0..n {
            rw[i] = p.speed_ratio[i];
            rt[i] = p.torque_ratio[i];
            let k = p.capacity_factor[i];
            inv_k2[i] = if k.is_infinite() { 0.0 } else { 1.0 / (k * k) };
        }
        // the kinks in Rw: the grid points, 1, and 1/x of the inner grid points (coast)
        let mut kinks = [0.0; MAX_KINKS];
        let mut nk = 0;
        let mut push = |v: f64| {
            if nk < MAX_KINKS && (nk == 0 || v > kinks[nk - 1]) {
                kinks[nk] = v;
                nk += 1;
            }
        };
        for &x in &rw[..n] {
            if x < 1.0 {
                push(x);
            }
        }
        push(1.0);
        for &x in rw[..n].iter().rev() {
            if x > 0.0 && x < 1.0 {
                push(1.0 / x);
            }
        }
        // each piece's law, read at a point inside it
        let mut pieces = [Piece::default(); MAX_KINKS + 1];
        for (j, piece) in pieces.iter_mut().enumerate().take(nk + 1) {
            let inside = if j == 0 {
                kinks[0] - 1.0
            } else if j == nk {
                kinks[nk - 1] + 1.0
            } else {
                0.5 * (kinks[j - 1] + kinks[j])
            };
            let coast = inside > 1.0;
            let v = if coast { 1.0 / inside } else { inside };
            let along = if v < rw[0] {
                Along::Below
            } else if v > rw[n - 1] || n < 2 {
                Along::Above
            } else {
                Along::In(locate(&rw[..n], v).0)
            };
            *piece = Piece { coast, along };
        }
        Self {
            n,
            rw,
            rt,
            inv_k2,
            nk,
            kinks,
            pieces,
            impeller_inertia_kg_m2: p.impeller_inertia_kg_m2,
            turbine_inertia_kg_m2: p.turbine_inertia_kg_m2,
        }
    }

    /// The kinks of the law as speed ratios Rw = ωT/ωI, increasing (`docs/model.md` §6.1):
    /// piece `j` lies between kinks `j − 1` and `j`.
    pub fn kinks(&self) -> &[f64] {
        &self.kinks[..self.nk]
    }

    /// The piece of the law that holds at impeller speed ωI and turbine speed ωT: the first
    /// whose upper kink is at or above the speed ratio (0 when ωI ≤ 0, where the law is read
    /// as a whole by [`TorqueConverter::torques`]). Read in the events' own terms, `ωT − c·ωI`,
    /// not `ωT/ωI`, so that a state an event put on a kink lies on the piece the event gave,
    /// to the last bit.
    pub fn piece_at(&self, omega_i: f64, omega_t: f64) -> usize {
        if omega_i <= 0.0 {
            return 0;
        }
        pieces::piece_of(self.kinks(), |c| omega_t - c * omega_i)
    }

    /// Whether piece `piece` holds at (ωI, ωT), its kinks included: neither of its events
    /// ([`TorqueConverter::piece_events`]) is above zero.
    pub fn holds(&self, piece: usize, omega_i: f64, omega_t: f64) -> bool {
        if omega_i <= 0.0 {
            return piece == 0;
        }
        pieces::holds(self.kinks(), piece, |c| omega_t - c * omega_i)
    }

    /// The two event functions of piece `piece` (`docs/model.md` §6.1): the speed ratio
    /// falling through the piece's lower kink (`c_lo·ωI − ωT`) and rising through its upper
    /// one (`ωT − c_hi·ωI`); −1 where there is no such kink, or ωI ≤ 0.
    pub fn piece_events(&self, piece: usize, omega_i: f64, omega_t: f64) -> (f64, f64) {
        if omega_i <= 0.0 {
            return (-1.0, -1.0);
        }
        pieces::events(self.kinks(), piece, |c| omega_t - c * omega_i)
    }

    /// [`TorqueConverter::torques`] on piece `piece` of the law (docs/model.md §6.1): the
    /// same law, read on that piece's table interval and branch and extended smoothly past its
    /// kinks, so that a solver step that ends on a kink (the events of
    /// [`TorqueConverter::piece_events`]) sees a smooth right-hand side. Inside the piece it is
    /// `torques` to the bit. With ωI ≤ 0, or a speed ratio beyond the neighbouring pieces
    /// (the piece no longer describes the state), it is `torques` itself.
    #[inline]
    pub fn torques_on<S: Real>(&self, omega_i: S, omega_t: S, piece: usize) -> ConverterTorques<S> {
        let (wi, wt) = (omega_i.re(), omega_t.re());
        if wi <= 0.0 || piece > self.nk {
            return self.torques(omega_i, omega_t);
        }
        let p = self.pieces[piece];
        if !pieces::near(self.kinks(), piece, wt / wi) || (p.coast && wt <= 0.0) {
            return self.torques(omega_i, omega_t);
        }
        let x = &self.rw[..self.n];
        if !p.coast {
            let rw = omega_t / omega_i;
            self.drive_at(omega_i, rw, p.along.at(x, rw))
        } else {
            let r = omega_i / omega_t;
            self.coast_at(omega_t, p.along.at(x, r), omega_t / omega_i)
        }
    }

    /// The drive law (§6) at table position `pos` of the speed ratio `rw`: `TI = ωI²/K²`,
    /// `TT = RT·TI` — for [`TorqueConverter::torques`] and, on a piece, `torques_on`.
    #[inline(always)]
    fn drive_at<S: Real>(&self, omega_i: S, rw: S, pos: (usize, S)) -> ConverterTorques<S> {
        let ti = omega_i * omega_i * at(&self.inv_k2[..self.n], pos);
        ConverterTorques {
            impeller_n_m: ti,
            turbine_n_m: at(&self.rt[..self.n], pos) * ti,
            speed_ratio: rw,
        }
    }

    /// The coast law (§6) at table position `pos` of ωI/ωT: `TI = TT = −ωT²/K²`.
    #[inline(always)]
    fn coast_at<S: Real>(
        &self,
        omega_t: S,
        pos: (usize, S),
        speed_ratio: S,
    ) -> ConverterTorques<S> {
        let t = -omega_t * omega_t * at(&self.inv_k2[..self.n], pos);
        ConverterTorques {
            impeller_n_m: t,
            turbine_n_m: t,
            speed_ratio,
        }
    }

    /// Impeller and turbine torques at impeller speed ωI and turbine speed ωT (docs/model.md §6).
    ///
    /// Drive (`ωT ≤ ωI`): `TI = ωI²/K(Rw)²`, `TT = RT(Rw)·TI`. Coast (`ωT > ωI`): fluid
    /// coupling, `TI = TT = −ωT²/K(ωI/ωT)²`. When both shafts turn backwards the law is
    /// mirrored (`T(ωI, ωT) = −T(−ωI, −ωT)`) so that it always opposes the slip.
    #[inline]
    pub fn torques<S: Real>(&self, omega_i: S, omega_t: S) -> ConverterTorques<S> {
        let (wi, wt) = (omega_i.re(), omega_t.re());
        if wi <= 0.0 && wt <= 0.0 {
            if wi == 0.0 && wt == 0.0 {
                return ConverterTorques {
                    impeller_n_m: S::cst(0.0),
                    turbine_n_m: S::cst(0.0),
                    speed_ratio: S::cst(0.0),
                };
            }
            let m = self.torques(-omega_i, -omega_t);
            return ConverterTorques {
                impeller_n_m: -m.impeller_n_m,
                turbine_n_m: -m.turbine_n_m,
                speed_ratio: m.speed_ratio,
            };
        }
        if wt <= wi {
            // here ωI > 0
            let rw = omega_t / omega_i;
            // one grid search serves both tables
            self.drive_at(omega_i, rw, locate(&self.rw[..self.n], rw))
        } else {
            // here ωT > 0
            let r = omega_i / omega_t;
            let speed_ratio = if wi != 0.0 {
                omega_t / omega_i
            } else {
                S::cst(0.0)
            };
            self.coast_at(omega_t, locate(&self.rw[..self.n], r), speed_ratio)
        }
    }
}
