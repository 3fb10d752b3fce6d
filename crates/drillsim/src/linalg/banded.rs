//! LU factorization of a banded matrix with partial pivoting (the LAPACK `gbtrf`/`gbtrs`
//! scheme), for the implicit solver's iteration matrix.
//!
//! Why by hand: once its states are ordered along the string, the drillstring's Jacobian is
//! a narrow band (half-bandwidth 2–4 at any segment count), so its LU costs O(n b²) and
//! needs no fill-reducing analysis; faer's sparse LU would do the same work through a
//! symbolic phase and a general supernodal kernel. The factorization here allocates once,
//! at construction, and nothing afterwards (the integrator refactors at step-size changes).

/// A square banded matrix and, after [`factor`](Self::factor), its LU factors in place.
///
/// Invariant: entry (i, j) is stored only for `j − ku ≤ i ≤ j + kl`; the factorization
/// needs `kl` more superdiagonals for the row interchanges, which the storage holds.
#[derive(Clone, Debug)]
pub struct BandedLu {
    n: usize,
    kl: usize,
    ku: usize,
    /// Column-major, `ld` entries per column; entry (i, j) at `j * ld + kl + ku + i − j`.
    ab: Vec<f64>,
    ld: usize,
    pivot: Vec<usize>,
    /// 1 / U's diagonal: the back substitution multiplies (a division's latency on its
    /// dependency chain, column after column, was most of a solve's time).
    inv_diag: Vec<f64>,
    /// Superdiagonals of U after the interchanges: `ku` without any, at most `kl + ku`.
    u_width: usize,
    /// The factors again, for the windowed solve of narrow bands (`kl ≤ FAST_KL`,
    /// `u_width ≤ FAST_W`): column j's multipliers (rows j+1 ..= j+FAST_KL), column j of
    /// D⁻¹U above the diagonal (rows j−FAST_W .. j, D = U's diagonal), zero-padded, and each row's interchange as
    /// an offset. Empty when the band is wider.
    lcols: Vec<[f64; FAST_KL]>,
    ucols: Vec<[f64; FAST_W]>,
    pivot_offset: Vec<u8>,
}

/// The windowed solve's widths: the drillstring's bands are 3/3 (U 3–6 wide with the
/// interchanges) at every segment count.
const FAST_KL: usize = 4;
const FAST_W: usize = 8;

/// The matrix was singular to working precision at this column.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("the banded matrix is singular at column {column}")]
pub struct Singular {
    /// The column whose pivot vanished.
    pub column: usize,
}

impl BandedLu {
    /// An n × n zero matrix with `kl` sub- and `ku` superdiagonals.
    pub fn new(n: usize, kl: usize, ku: usize) -> Self {
        let ld = 2 * kl + ku + 1;
        BandedLu {
            n,
            kl,
            ku,
            ab: vec![0.0; ld * n],
            ld,
            pivot: vec![0; n],
            inv_diag: vec![0.0; n],
            u_width: ku,
            lcols: Vec::new(),
            ucols: Vec::new(),
            pivot_offset: Vec::new(),
        }
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Sub- and superdiagonal counts.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    /// Sets every entry to zero (before a new matrix is assembled).
    pub fn clear(&mut self) {
        self.ab.fill(0.0);
    }

    /// True when (i, j) lies inside the band.
    #[inline]
    pub fn in_band(&self, i: usize, j: usize) -> bool {
        i + self.ku >= j && i <= j + self.kl && i < self.n && j < self.n
    }

    #[inline(always)]
    fn at(&self, i: usize, j: usize) -> usize {
        j * self.ld + self.kl + self.ku + i - j
    }

    /// Adds `v` to entry (i, j), which must lie inside the band.
    #[inline]
    pub fn add(&mut self, i: usize, j: usize, v: f64) {
        debug_assert!(self.in_band(i, j), "({i}, {j}) outside the band");
        let k = self.at(i, j);
        self.ab[k] += v;
    }

    /// Copies another matrix's entries (or factors) and pivots into this one, of the same
    /// shape: a cached factorisation restored without refactoring.
    pub fn copy_from(&mut self, other: &BandedLu) {
        debug_assert_eq!((self.n, self.kl, self.ku), (other.n, other.kl, other.ku));
        self.ab.copy_from_slice(&other.ab);
        self.pivot.copy_from_slice(&other.pivot);
        self.inv_diag.copy_from_slice(&other.inv_diag);
        self.u_width = other.u_width;
        self.lcols.clone_from(&other.lcols);
        self.ucols.clone_from(&other.ucols);
        self.pivot_offset.clone_from(&other.pivot_offset);
    }

    /// Factors the matrix in place: P A = L U.
    pub fn factor(&mut self) -> Result<(), Singular> {
        let (n, kl, ku, ld) = (self.n, self.kl, self.ku, self.ld);
        let kv = kl + ku;
        // The fill rows above the band are zero before elimination starts.
        for j in 0..n {
            for r in 0..kl {
                self.ab[j * ld + r] = 0.0;
            }
        }
        let ab = &mut self.ab;
        let mut ju = 0usize; // last column that row interchanges have reached
        let mut u_width = ku;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let diag = j * ld + kv;
            let mut p = 0;
            let mut big = ab[diag].abs();
            for r in 1..=km {
                let v = ab[diag + r].abs();
                if v > big {
                    big = v;
                    p = r;
                }
            }
            self.pivot[j] = j + p;
            if big == 0.0 || !big.is_finite() {
                return Err(Singular { column: j });
            }
            ju = ju.max((j + ku + p).min(n - 1));
            u_width = u_width.max(ju - j);
            if p != 0 {
                for c in j..=ju {
                    let base = c * ld + kv - c;
                    ab.swap(base + j, base + j + p);
                }
            }
            let inv = 1.0 / ab[diag];
            self.inv_diag[j] = inv;
            for r in 1..=km {
                ab[diag + r] *= inv;
            }
            if km > 0 {
                // The multipliers sit in column j, the updated entries in later columns:
                // split the storage there so both can be borrowed.
                let (head, tail) = ab.split_at_mut((j + 1) * ld);
                let l = &head[diag + 1..diag + 1 + km];
                for c in j + 1..=ju {
                    let base = (c - j - 1) * ld + kv - c + j;
                    let a = tail[base];
                    if a != 0.0 {
                        for (x, &li) in tail[base + 1..base + 1 + km].iter_mut().zip(l) {
                            *x -= li * a;
                        }
                    }
                }
            }
        }
        self.u_width = u_width;
        self.pack_narrow();
        Ok(())
    }

    /// Copies the factors into the windowed solve's layout, when the band is narrow enough.
    fn pack_narrow(&mut self) {
        let (n, kl, ld) = (self.n, self.kl, self.ld);
        let kv = kl + self.ku;
        self.lcols.clear();
        self.ucols.clear();
        self.pivot_offset.clear();
        if kl > FAST_KL || self.u_width > FAST_W {
            return;
        }
        for j in 0..n {
            let mut l = [0.0; FAST_KL];
            for r in 1..=kl.min(n - 1 - j) {
                l[r - 1] = self.ab[j * ld + kv + r];
            }
            let mut u = [0.0; FAST_W];
            for i in j.saturating_sub(self.u_width)..j {
                // Row i of U over its diagonal: the back substitution then needs no
                // multiplication on its dependency chain.
                u[FAST_W - (j - i)] = self.ab[j * ld + kv - (j - i)] * self.inv_diag[i];
            }
            self.lcols.push(l);
            self.ucols.push(u);
            self.pivot_offset.push((self.pivot[j] - j) as u8);
        }
    }

    /// Solves A x = b with the factors, overwriting `b` with x.
    pub fn solve(&self, b: &mut [f64]) {
        if self.lcols.len() == self.n {
            self.solve_narrow(b);
        } else {
            self.solve_general(b);
        }
    }

    /// The solve of a narrow band with the rows it works on held in a window of locals:
    /// each column's update reads what the last one wrote, and through memory that costs a
    /// store-to-load forwarding per entry, the most of a solve before (53 % of a 1/100/100
    /// run). The padded widths do a few more multiplications and no more waiting.
    fn solve_narrow(&self, b: &mut [f64]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let b = &mut b[..n];
        let at = |b: &[f64], i: usize| if i < n { b[i] } else { 0.0 };
        // Forward: L with the interchanges, rows j ..= j + FAST_KL in the window.
        let mut w = [0.0; FAST_KL + 1];
        for (k, v) in w.iter_mut().enumerate() {
            *v = at(b, k);
        }
        for j in 0..n {
            // Constant indices only, so that the window stays in registers.
            match self.pivot_offset[j] {
                0 => {}
                1 => w.swap(0, 1),
                2 => w.swap(0, 2),
                3 => w.swap(0, 3),
                _ => w.swap(0, 4),
            }
            let bj = w[0];
            b[j] = bj * self.inv_diag[j];
            let l = &self.lcols[j];
            for k in 0..FAST_KL {
                w[k] = w[k + 1] - l[k] * bj;
            }
            w[FAST_KL] = at(b, j + FAST_KL + 1);
        }
        // Back: D⁻¹U (unit diagonal) on D⁻¹y, rows j − FAST_W ..= j in the window.
        let below = |b: &[f64], j: usize, k: usize| {
            if j + k >= FAST_W {
                b[j + k - FAST_W]
            } else {
                0.0
            }
        };
        let mut v = [0.0; FAST_W + 1];
        let last = n - 1;
        for (k, x) in v.iter_mut().enumerate() {
            *x = below(b, last, k);
        }
        for j in (0..n).rev() {
            let x = v[FAST_W];
            b[j] = x;
            let u = &self.ucols[j];
            for k in (1..=FAST_W).rev() {
                v[k] = v[k - 1] - u[k - 1] * x;
            }
            v[0] = if j > FAST_W { b[j - FAST_W - 1] } else { 0.0 };
        }
    }

    /// The solve of any band (LAPACK's `gbtrs` order).
    fn solve_general(&self, b: &mut [f64]) {
        let (n, kl, ld) = (self.n, self.kl, self.ld);
        let kv = kl + self.ku;
        let b = &mut b[..n];
        let pivot = &self.pivot[..n];
        let inv_diag = &self.inv_diag[..n];
        let ab = &self.ab[..n * ld];
        if kl > 0 {
            for j in 0..n {
                let p = pivot[j];
                if p != j {
                    b.swap(j, p);
                }
                let km = kl.min(n - 1 - j);
                let bj = b[j];
                let l = &ab[j * ld + kv + 1..j * ld + kv + 1 + km];
                for (x, &li) in b[j + 1..j + 1 + km].iter_mut().zip(l) {
                    *x -= li * bj;
                }
            }
        }
        let w = self.u_width;
        for j in (0..n).rev() {
            // Column j of U: rows j − w ..= j at offsets kv − (j − i) of the column.
            let col = &ab[j * ld..j * ld + kv];
            let bj = b[j] * inv_diag[j];
            b[j] = bj;
            let top = j.saturating_sub(w);
            let u = &col[kv - (j - top)..kv];
            for (x, &ui) in b[top..j].iter_mut().zip(u) {
                *x -= ui * bj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::solvers::Solve;

    /// A pseudo-random banded matrix, solved against faer's dense LU.
    #[test]
    fn agrees_with_dense_lu() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for &(n, kl, ku) in &[
            (1, 0, 0),
            (7, 1, 2),
            (30, 3, 1),
            (50, 4, 4),
            (12, 0, 3),
            (95, 3, 3),
            (60, 6, 5),
        ] {
            let mut lu = BandedLu::new(n, kl, ku);
            let mut dense = faer::Mat::<f64>::zeros(n, n);
            for j in 0..n {
                for i in 0..n {
                    if lu.in_band(i, j) {
                        // Small diagonal: the pivoting has to work.
                        let v = rnd() + if i == j { 0.01 } else { 0.0 };
                        lu.add(i, j, v);
                        dense[(i, j)] = v;
                    }
                }
            }
            let b: Vec<f64> = (0..n).map(|_| rnd()).collect();
            let mut x = b.clone();
            lu.factor().unwrap();
            lu.solve(&mut x);
            // The windowed and the general solve agree (where the band is narrow).
            let mut general = b.clone();
            lu.solve_general(&mut general);
            for i in 0..n {
                assert!(
                    (x[i] - general[i]).abs() <= 1e-12 * (1.0 + general[i].abs()),
                    "n {n} kl {kl} ku {ku}: narrow {} vs general {}",
                    x[i],
                    general[i]
                );
            }
            assert_eq!(lu.lcols.len() == n, kl <= FAST_KL && lu.u_width <= FAST_W);
            let mut want = faer::Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
            dense.partial_piv_lu().solve_in_place(&mut want);
            for i in 0..n {
                assert!(
                    (x[i] - want[(i, 0)]).abs() < 1e-9 * (1.0 + want[(i, 0)].abs()),
                    "n {n} kl {kl} ku {ku}: x[{i}] = {} vs {}",
                    x[i],
                    want[(i, 0)]
                );
            }
            // Refactoring after clear() gives the same answer: no stale fill.
            lu.clear();
            for j in 0..n {
                for i in 0..n {
                    if lu.in_band(i, j) {
                        lu.add(i, j, dense[(i, j)]);
                    }
                }
            }
            lu.factor().unwrap();
            let mut y = b.clone();
            lu.solve(&mut y);
            assert_eq!(x, y);
        }
    }

    #[test]
    fn singular_is_reported() {
        let mut lu = BandedLu::new(3, 1, 1);
        lu.add(0, 0, 1.0);
        lu.add(2, 2, 1.0);
        assert_eq!(lu.factor(), Err(Singular { column: 1 }));
    }
}
