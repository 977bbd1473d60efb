//! Dense LU with partial pivoting on fixed-size stack storage.
//!
//! The factorisation and the substitutions are written once, for a size known at compile
//! time (`N`, a const generic), and dispatched on the run's size: the systems here are
//! small (6 dynamic states of 15 for the paper's ICE motorcycle), and with the loops' lengths
//! known the compiler unrolls them and drops their bound checks. The operations and their
//! order are those of the plain loops, so the results do not depend on the dispatch
//! (`docs/performance.md`, "The LU at the system's size").

use super::MAX_DYN;

/// LU factors of an n×n matrix, n ≤ [`MAX_DYN`], row-major.
#[derive(Debug, Clone, Copy)]
pub struct Lu {
    n: usize,
    a: [[f64; MAX_DYN]; MAX_DYN],
    piv: [usize; MAX_DYN],
}

/// `$f::<N>($arg, …)` with `N` the const equal to `$n` (0 ..= 16 = [`MAX_DYN`]); `$other`
/// for any other size.
macro_rules! with_size {
    ($n:expr, $f:ident($($arg:expr),*), $other:expr) => {
        match $n {
            0 => $f::<0>($($arg),*),
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            9 => $f::<9>($($arg),*),
            10 => $f::<10>($($arg),*),
            11 => $f::<11>($($arg),*),
            12 => $f::<12>($($arg),*),
            13 => $f::<13>($($arg),*),
            14 => $f::<14>($($arg),*),
            15 => $f::<15>($($arg),*),
            16 => $f::<16>($($arg),*),
            _ => $other,
        }
    };
}
pub(crate) use with_size;

const _: () = assert!(MAX_DYN == 16, "with_size! lists the sizes 1..=MAX_DYN");

impl Lu {
    /// An empty factorisation whose matrix [`Lu::matrix_mut`] fills before
    /// [`Lu::refactor`] (no copy of the matrix per step).
    pub fn zeroed() -> Self {
        Self {
            n: 0,
            a: [[0.0; MAX_DYN]; MAX_DYN],
            piv: [0; MAX_DYN],
        }
    }

    /// The matrix to factorise (row-major, first n rows/columns used).
    pub fn matrix_mut(&mut self) -> &mut [[f64; MAX_DYN]; MAX_DYN] {
        &mut self.a
    }

    /// Factorise the first `n` rows and columns of the matrix in place (`n ≤`
    /// [`MAX_DYN`]); `false` if singular (the matrix is then spoilt).
    pub fn refactor(&mut self, n: usize) -> bool {
        self.n = n;
        with_size!(n, refactor_n(&mut self.a, &mut self.piv), {
            panic!("LU of size {n}: at most {MAX_DYN}")
        })
    }

    /// Solve in place `A·x = b` (first n entries of `b`).
    pub fn solve(&self, b: &mut [f64]) {
        with_size!(
            self.n,
            solve_n(self, b),
            unreachable!("refactor took the size")
        )
    }

    /// [`Lu::solve`] for a factorisation of size `N` (the caller's dispatch).
    #[inline(always)]
    pub(crate) fn solve_fixed<const N: usize>(&self, b: &mut [f64]) {
        debug_assert_eq!(self.n, N);
        let b: &mut [f64; N] = (&mut b[..N]).try_into().expect("N entries");
        for k in 0..N {
            b.swap(k, self.piv[k]);
        }
        for i in 0..N {
            let mut s = b[i];
            for j in 0..i {
                s -= self.a[i][j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..N).rev() {
            let mut s = b[i];
            for j in i + 1..N {
                s -= self.a[i][j] * b[j];
            }
            b[i] = s / self.a[i][i];
        }
    }
}

fn solve_n<const N: usize>(lu: &Lu, b: &mut [f64]) {
    lu.solve_fixed::<N>(b)
}

fn refactor_n<const N: usize>(
    a: &mut [[f64; MAX_DYN]; MAX_DYN],
    piv: &mut [usize; MAX_DYN],
) -> bool {
    for k in 0..N {
        let mut p = k;
        let mut best = a[k][k].abs();
        for (i, row) in a.iter().enumerate().take(N).skip(k + 1) {
            if row[k].abs() > best {
                best = row[k].abs();
                p = i;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return false;
        }
        piv[k] = p;
        if p != k {
            let (head, tail) = a.split_at_mut(p);
            head[k][..N].swap_with_slice(&mut tail[0][..N]);
        }
        let inv = 1.0 / a[k][k];
        let (top, below) = a.split_at_mut(k + 1);
        let pivot_row = &top[k];
        for row in below.iter_mut().take(N - k - 1) {
            let f = row[k] * inv;
            row[k] = f;
            if f != 0.0 {
                for j in k + 1..N {
                    row[j] -= f * pivot_row[j];
                }
            }
        }
    }
    true
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The plain loops the fixed-size code replaced (the reference for bit-identity).
    fn reference(m: &[[f64; MAX_DYN]; MAX_DYN], n: usize, b: &mut [f64]) -> bool {
        let mut a = *m;
        let mut piv = [0usize; MAX_DYN];
        for k in 0..n {
            let mut p = k;
            let mut best = a[k][k].abs();
            for (i, row) in a.iter().enumerate().take(n).skip(k + 1) {
                if row[k].abs() > best {
                    best = row[k].abs();
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            piv[k] = p;
            a.swap(k, p);
            let inv = 1.0 / a[k][k];
            for i in k + 1..n {
                let f = a[i][k] * inv;
                a[i][k] = f;
                if f != 0.0 {
                    for j in k + 1..n {
                        a[i][j] -= f * a[k][j];
                    }
                }
            }
        }
        for k in 0..n {
            b.swap(k, piv[k]);
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= a[i][j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= a[i][j] * b[j];
            }
            b[i] = s / a[i][i];
        }
        true
    }

    /// A fixed pseudo-random sequence in [−1, 1) (splitmix64); the solver's tests share it.
    pub(crate) fn numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    #[test]
    fn a_3x3_system_solved_by_hand() {
        // 2x + y − z = 8, −3x − y + 2z = −11, −2x + y + 2z = −3: x = 2, y = 3, z = −1
        // (needs a row exchange: the first pivot is −3)
        let mut lu = Lu::zeroed();
        let rows = [[2.0, 1.0, -1.0], [-3.0, -1.0, 2.0], [-2.0, 1.0, 2.0]];
        for (row, r) in lu.matrix_mut().iter_mut().zip(rows) {
            row[..3].copy_from_slice(&r);
        }
        assert!(lu.refactor(3));
        let mut b = [8.0, -11.0, -3.0];
        lu.solve(&mut b);
        for (x, want) in b.iter().zip([2.0, 3.0, -1.0]) {
            assert!((x - want).abs() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn every_size_gives_the_plain_loops_bits() {
        let mut r = numbers(7);
        for n in 1..=MAX_DYN {
            for _ in 0..20 {
                let mut m = [[0.0; MAX_DYN]; MAX_DYN];
                for (i, row) in m.iter_mut().enumerate().take(n) {
                    for v in row.iter_mut().take(n) {
                        *v = r();
                    }
                    row[i] += 0.5 * r(); // some rows need a pivot exchange, some do not
                }
                let b: Vec<f64> = (0..n).map(|_| r()).collect();
                let mut want = b.clone();
                assert!(reference(&m, n, &mut want));
                let mut lu = Lu::zeroed();
                *lu.matrix_mut() = m;
                assert!(lu.refactor(n));
                let mut got = b.clone();
                lu.solve(&mut got);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "n = {n}");
                // and the solution solves the system
                for (i, row) in m.iter().enumerate().take(n) {
                    let ax: f64 = row[..n].iter().zip(&got).map(|(a, x)| a * x).sum();
                    assert!(
                        (ax - b[i]).abs() < 1e-9 * (1.0 + b[i].abs()),
                        "n = {n}, row {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_singular_matrix_is_refused() {
        let mut lu = Lu::zeroed();
        // the second row is twice the first
        let rows = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 5.0]];
        for (row, r) in lu.matrix_mut().iter_mut().zip(rows) {
            row[..3].copy_from_slice(&r);
        }
        assert!(!lu.refactor(3));
        let mut lu = Lu::zeroed();
        lu.matrix_mut()[0][0] = f64::NAN;
        assert!(!lu.refactor(1));
    }
}
