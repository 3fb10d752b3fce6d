//! The implicit method's Jacobian: its sparsity, a bandwidth-reducing order of the states,
//! differences by column groups, and the banded LU of the iteration matrix `d·I − J`.
//!
//! Why this works at any segment count: the drillstring couples each segment to its
//! neighbours only (the torsional and the axial chain, joined at the bit), so in reverse
//! Cuthill–McKee order the Jacobian is a band a few entries wide. The columns then fall
//! into a handful of groups that share no row, so a difference Jacobian costs that many
//! right-hand sides, and the LU and each solve are O(n). A row or column that touches
//! many states (a controller reading the whole string) is left out of the iteration
//! matrix: the W-method keeps its order with any matrix, and such couplings are not stiff.

use crate::linalg::banded::{BandedLu, Singular};

/// For each derivative i, the states j with ∂f_i/∂x_j possibly nonzero.
pub type Pattern = Vec<Vec<usize>>;

/// Rows whose derivative changes when one state is perturbed, at (t, x): the
/// pattern by differences (n evaluations). Entries that vanish at this point (a contact
/// that is open) are missed, so callers join it with a structural pattern where one exists.
pub fn detect_pattern(
    x: &[f64],
    scale: &[f64],
    f0: &[f64],
    mut f: impl FnMut(&[f64], &mut [f64]),
) -> Pattern {
    let n = x.len();
    let mut rows = vec![Vec::new(); n];
    let mut xp = x.to_vec();
    let mut fp = vec![0.0; n];
    for j in 0..n {
        xp[j] = x[j] + step(x[j], scale[j]);
        f(&xp, &mut fp);
        xp[j] = x[j];
        for i in 0..n {
            if fp[i] != f0[i] {
                rows[i].push(j);
            }
        }
    }
    rows
}

/// The difference step of a state: √ε times its size or its nominal scale.
#[inline]
fn step(x: f64, scale: f64) -> f64 {
    1.5e-8 * x.abs().max(scale).max(1e-300)
}

/// A Jacobian's values and factors kept aside ([`BandJacobian::save`]).
#[derive(Clone, Debug, Default)]
pub struct SavedMatrix {
    values: Vec<f64>,
    lu: Option<BandedLu>,
}

/// A sparse difference Jacobian in band form and the LU of `d·I − J`.
#[derive(Clone, Debug)]
pub struct BandJacobian {
    n: usize,
    /// `order[k]` is the state in position k of the band; `position[j]` its inverse.
    order: Vec<usize>,
    position: Vec<usize>,
    /// Kept entries by column (state indices): rows `rows[ptr[j]..ptr[j + 1]]`.
    ptr: Vec<usize>,
    rows: Vec<usize>,
    values: Vec<f64>,
    /// Columns perturbed together.
    groups: Vec<Vec<usize>>,
    lu: BandedLu,
    /// The states' nominal sizes: the LU is of D⁻¹(d·I − J)D, so that pivots compare
    /// like with like (momenta of tonnes beside millimetre deflections otherwise).
    scale: Vec<f64>,
    /// `scale` in band order, and its reciprocals: a solve's gather and scatter multiply.
    scale_ordered: Vec<f64>,
    inv_scale_ordered: Vec<f64>,
    dropped: usize,
    xp: Vec<f64>,
    fp: Vec<f64>,
    scratch: Vec<f64>,
}

impl BandJacobian {
    /// Orders, bands and groups the columns. `seen` is the pattern by differences at the
    /// start: it decides the order and the band. `structure` (the system's own, mode-
    /// independent pattern) adds the entries that fall inside that band — a contact open at
    /// the start — and leaves out those that would widen it: a feedback from the bit to the
    /// hook that is zero at the start would close the two chains into a ring and double the
    /// band. `scale` holds the states' nominal sizes.
    pub fn new(seen: &Pattern, structure: Option<&Pattern>, scale: &[f64]) -> Self {
        let n = seen.len();
        let pattern = seen;
        let mut row_deg = vec![0usize; n];
        let mut col_deg = vec![0usize; n];
        for (i, cols) in pattern.iter().enumerate() {
            for &j in cols {
                if j != i {
                    row_deg[i] += 1;
                    col_deg[j] += 1;
                }
            }
        }
        // A row or column this full is a controller's or a probe's, not the chain's.
        let dense = 16usize.max((n as f64).sqrt().ceil() as usize);
        let dense_row: Vec<bool> = row_deg.iter().map(|&d| d > dense).collect();
        let dense_col: Vec<bool> = col_deg.iter().map(|&d| d > dense).collect();
        let keep = |i: usize, j: usize| !dense_row[i] && !dense_col[j];
        let mut by_col = vec![Vec::new(); n];
        let mut adj = vec![Vec::new(); n];
        for (i, cols) in pattern.iter().enumerate() {
            for &j in cols {
                if !keep(i, j) {
                    continue;
                }
                by_col[j].push(i);
                if i != j {
                    adj[i].push(j);
                    adj[j].push(i);
                }
            }
        }
        // The full pattern, for the column groups: a left-out entry can still spoil a
        // difference if its column shares a group.
        let mut full: Pattern = pattern.clone();
        if let Some(st) = structure {
            for (row, extra) in full.iter_mut().zip(st) {
                row.extend_from_slice(extra);
                row.sort_unstable();
                row.dedup();
            }
        }
        let pattern = &full;
        for a in &mut adj {
            a.sort_unstable();
            a.dedup();
        }
        let order = reverse_cuthill_mckee(&adj);
        let mut position = vec![0; n];
        for (k, &j) in order.iter().enumerate() {
            position[j] = k;
        }
        let (mut kl, mut ku) = (0, 0);
        for (j, col) in by_col.iter().enumerate() {
            for &i in col {
                let (pi, pj) = (position[i], position[j]);
                kl = kl.max(pi.saturating_sub(pj));
                ku = ku.max(pj.saturating_sub(pi));
            }
        }
        // Inside the band: the structure's entries (a contact open at the start), and the
        // dense rows' and columns' near ones — a controller's stiff local loop (the motor
        // current on the table speed) stays implicit while its reach along the string does not.
        let in_band = |i: usize, j: usize| {
            let (pi, pj) = (position[i], position[j]);
            pi <= pj + kl && pj <= pi + ku
        };
        for (i, cols) in pattern.iter().enumerate() {
            for &j in cols {
                if in_band(i, j) && (!keep(i, j) || !seen[i].contains(&j)) {
                    by_col[j].push(i);
                }
            }
        }
        let mut ptr = vec![0];
        let mut rows = vec![];
        let mut kept_of_row: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (j, col) in by_col.iter_mut().enumerate() {
            col.sort_unstable();
            col.dedup();
            for &i in col.iter() {
                kept_of_row[i].push(j);
            }
            rows.extend_from_slice(col);
            ptr.push(rows.len());
        }
        let total: usize = pattern.iter().map(Vec::len).sum();
        let dropped = total - rows.len();
        // Column groups in band order. A column read in a row conflicts with every other
        // column that row depends on (in the full pattern: a left-out entry would still
        // spoil the difference). A dense row is read at its in-band columns only; a dense
        // column is perturbed alone.
        let readers: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let cols = if dense_row[i] {
                    &kept_of_row[i]
                } else {
                    &pattern[i]
                };
                cols.iter().copied().filter(|&j| !dense_col[j]).collect()
            })
            .collect();
        let touching: Vec<Vec<usize>> = pattern
            .iter()
            .map(|cols| cols.iter().copied().filter(|&j| !dense_col[j]).collect())
            .collect();
        let mut groups = greedy_groups(&order, &readers, &touching, &dense_col);
        for &j in &order {
            if dense_col[j] && !by_col[j].is_empty() {
                groups.push(vec![j]);
            }
        }
        let scale_ordered: Vec<f64> = order.iter().map(|&j| scale[j].max(1e-300)).collect();
        let inv_scale_ordered = scale_ordered.iter().map(|s| 1.0 / s).collect();
        BandJacobian {
            n,
            order,
            position,
            values: vec![0.0; rows.len()],
            ptr,
            rows,
            groups,
            lu: BandedLu::new(n, kl, ku),
            scale_ordered,
            inv_scale_ordered,
            scale: scale.iter().map(|&s| s.max(1e-300)).collect(),
            dropped,
            xp: vec![0.0; n],
            fp: vec![0.0; n],
            scratch: vec![0.0; n],
        }
    }

    /// The band of a given sparse matrix (rows of (column, value), sorted by column), for
    /// solves with `d·I − A`; `dropped()` tells whether all of it fit.
    pub fn from_rows(rows: &[Vec<(usize, f64)>], scale: &[f64]) -> Self {
        let pattern: Pattern = rows
            .iter()
            .map(|r| r.iter().map(|e| e.0).collect())
            .collect();
        let mut jac = Self::new(&pattern, None, scale);
        for j in 0..jac.n {
            for k in jac.ptr[j]..jac.ptr[j + 1] {
                let r = &rows[jac.rows[k]];
                jac.values[k] = r
                    .binary_search_by_key(&j, |e| e.0)
                    .map_or(0.0, |at| r[at].1);
            }
        }
        jac
    }

    /// Sub- and superdiagonals of the band.
    pub fn bandwidths(&self) -> (usize, usize) {
        self.lu.bandwidths()
    }

    /// Right-hand sides one Jacobian costs.
    pub fn groups(&self) -> usize {
        self.groups.len()
    }

    /// Entries of the pattern left out of the iteration matrix (dense rows and columns).
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    /// Kept entries.
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }

    /// Forward differences at x, where f(x) = f0, one evaluation per column group.
    /// Returns the number of evaluations.
    pub fn evaluate(
        &mut self,
        x: &[f64],
        f0: &[f64],
        scale: &[f64],
        mut f: impl FnMut(&[f64], &mut [f64]),
    ) -> u64 {
        self.xp.copy_from_slice(x);
        for g in 0..self.groups.len() {
            for &j in &self.groups[g] {
                self.xp[j] = x[j] + step(x[j], scale[j]);
            }
            f(&self.xp, &mut self.fp);
            for &j in &self.groups[g] {
                // The step as represented, not as intended: less rounding in the quotient.
                let d = self.xp[j] - x[j];
                for k in self.ptr[j]..self.ptr[j + 1] {
                    let i = self.rows[k];
                    self.values[k] = (self.fp[i] - f0[i]) / d;
                }
                self.xp[j] = x[j];
            }
        }
        self.groups.len() as u64
    }

    /// The Jacobian's values and the last factors, to restore later with
    /// [`restore`](Self::restore) (the matrix cache of the implicit method).
    pub fn save(&self, into: &mut SavedMatrix) {
        into.values.clear();
        into.values.extend_from_slice(&self.values);
        match &mut into.lu {
            Some(lu) => lu.copy_from(&self.lu),
            None => into.lu = Some(self.lu.clone()),
        }
    }

    /// Takes back values and factors kept by [`save`](Self::save) on this Jacobian.
    pub fn restore(&mut self, from: &SavedMatrix) {
        self.values.copy_from_slice(&from.values);
        if let Some(lu) = &from.lu {
            self.lu.copy_from(lu);
        }
    }

    /// Factors `d·I − J` (scaled by the states' sizes).
    pub fn factor(&mut self, d: f64) -> Result<(), Singular> {
        self.lu.clear();
        for j in 0..self.n {
            let pj = self.position[j];
            for k in self.ptr[j]..self.ptr[j + 1] {
                let i = self.rows[k];
                let v = -self.values[k] * self.scale[j] / self.scale[i];
                self.lu.add(self.position[i], pj, v);
            }
            self.lu.add(pj, pj, d);
        }
        self.lu.factor()
    }

    /// b ← (d·I − J)⁻¹ b with the last factors.
    #[inline]
    pub fn solve(&mut self, b: &mut [f64]) {
        let n = self.n;
        let b = &mut b[..n];
        let (order, inv, sc) = (
            &self.order[..n],
            &self.inv_scale_ordered[..n],
            &self.scale_ordered[..n],
        );
        let scratch = &mut self.scratch[..n];
        for k in 0..n {
            scratch[k] = b[order[k]] * inv[k];
        }
        self.lu.solve(scratch);
        for k in 0..n {
            b[order[k]] = scratch[k] * sc[k];
        }
    }
}

/// Greedy column groups (a distance-2 colouring): no row outside `skip_row` holds two
/// columns of one group, so one evaluation per group gives every column's differences.
/// Columns are taken in `order`; those in `skip_col`, or in no read row, are left out.
pub fn column_groups(
    pattern: &Pattern,
    order: &[usize],
    skip_row: &[bool],
    skip_col: &[bool],
) -> Vec<Vec<usize>> {
    let rows: Vec<Vec<usize>> = pattern
        .iter()
        .enumerate()
        .map(|(i, cols)| {
            if skip_row[i] {
                vec![]
            } else {
                cols.iter().copied().filter(|&j| !skip_col[j]).collect()
            }
        })
        .collect();
    greedy_groups(order, &rows, &rows, skip_col)
}

/// Greedy groups where row i is read at the columns `readers[i]` and depends on the
/// columns `touching[i]` (readers ⊆ touching): a reader may share its group with no other
/// column the row depends on.
fn greedy_groups(
    order: &[usize],
    readers: &[Vec<usize>],
    touching: &[Vec<usize>],
    skip_col: &[bool],
) -> Vec<Vec<usize>> {
    let n = readers.len();
    let mut reads: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut touches: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for &j in &readers[i] {
            reads[j].push(i);
        }
        for &j in &touching[i] {
            touches[j].push(i);
        }
    }
    let mut color = vec![usize::MAX; n];
    let mut groups: Vec<Vec<usize>> = vec![];
    let mut taken = vec![usize::MAX; n + 1];
    for &j in order {
        if skip_col[j] || (reads[j].is_empty() && touches[j].is_empty()) {
            continue;
        }
        // j read in row i: no other column of row i beside it; j touching row i: no
        // reader of row i beside it.
        for &i in &reads[j] {
            for &c in &touching[i] {
                if color[c] != usize::MAX {
                    taken[color[c]] = j;
                }
            }
        }
        for &i in &touches[j] {
            for &c in &readers[i] {
                if color[c] != usize::MAX {
                    taken[color[c]] = j;
                }
            }
        }
        let g = (0..).find(|&g| taken[g] != j).unwrap_or(0);
        color[j] = g;
        if g == groups.len() {
            groups.push(vec![]);
        }
        groups[g].push(j);
    }
    groups
}

/// ∂f/∂x at x by central differences, one pair of evaluations per column group of
/// `pattern` (rows → columns, a superset of the nonzeros): row i holds (j, ∂f_i/∂x_j).
/// The step of state j is `rel · max(|x_j|, scale_j)`, as in the dense
/// `analysis::linear::jacobian_of`, so the two agree entry by entry.
pub fn central_differences(
    x: &[f64],
    scale: &[f64],
    rel: f64,
    pattern: &Pattern,
    mut f: impl FnMut(&[f64], &mut [f64]),
) -> Vec<Vec<(usize, f64)>> {
    let n = x.len();
    let order: Vec<usize> = (0..n).collect();
    let none = vec![false; n];
    let groups = column_groups(pattern, &order, &none, &none);
    let mut rows_of_col: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, cols) in pattern.iter().enumerate() {
        for &j in cols {
            rows_of_col[j].push(i);
        }
    }
    let mut out: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let (mut xp, mut fp, mut fm) = (x.to_vec(), vec![0.0; n], vec![0.0; n]);
    for g in &groups {
        for &j in g {
            xp[j] = x[j] + rel * x[j].abs().max(scale[j]);
        }
        f(&xp, &mut fp);
        for &j in g {
            xp[j] = x[j] - rel * x[j].abs().max(scale[j]);
        }
        f(&xp, &mut fm);
        for &j in g {
            let h = rel * x[j].abs().max(scale[j]);
            xp[j] = x[j];
            for &i in &rows_of_col[j] {
                let v = (fp[i] - fm[i]) / (2.0 * h);
                if v != 0.0 {
                    out[i].push((j, v));
                }
            }
        }
    }
    for row in &mut out {
        row.sort_unstable_by_key(|e| e.0);
        row.dedup_by_key(|e| e.0);
    }
    out
}

/// Reverse Cuthill–McKee order of an undirected graph (adjacency lists): breadth-first
/// from a peripheral node of each component, neighbours by rising degree, reversed.
fn reverse_cuthill_mckee(adj: &[Vec<usize>]) -> Vec<usize> {
    let n = adj.len();
    let mut order = Vec::with_capacity(n);
    let mut seen = vec![false; n];
    let mut level = vec![usize::MAX; n];
    let bfs_far = |start: usize, level: &mut [usize]| -> usize {
        // The node farthest from `start` (of least degree among the farthest).
        let mut queue = std::collections::VecDeque::from([start]);
        let mut touched = vec![start];
        level[start] = 0;
        let mut far = start;
        while let Some(v) = queue.pop_front() {
            if level[v] > level[far] || (level[v] == level[far] && adj[v].len() < adj[far].len()) {
                far = v;
            }
            for &w in &adj[v] {
                if level[w] == usize::MAX {
                    level[w] = level[v] + 1;
                    touched.push(w);
                    queue.push_back(w);
                }
            }
        }
        for v in touched {
            level[v] = usize::MAX;
        }
        far
    };
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&v| adj[v].len());
    for &s in &by_degree {
        if seen[s] {
            continue;
        }
        // Two sweeps find a pseudo-peripheral start.
        let start = bfs_far(bfs_far(s, &mut level), &mut level);
        let first = order.len();
        order.push(start);
        seen[start] = true;
        let mut head = first;
        while head < order.len() {
            let v = order[head];
            head += 1;
            let mut next: Vec<usize> = adj[v].iter().copied().filter(|&w| !seen[w]).collect();
            next.sort_by_key(|&w| adj[w].len());
            for w in next {
                seen[w] = true;
                order.push(w);
            }
        }
    }
    order.reverse();
    order
}

/// ∂f/∂x at x, dense, by central differences with steps `rel · max(|x_j|, scale_j)`: 2n
/// evaluations. (The linear analyses' Jacobian, and `auto`'s.)
pub fn dense_differences(
    x: &[f64],
    scale: &[f64],
    rel: f64,
    mut f: impl FnMut(&[f64], &mut [f64]),
) -> faer::Mat<f64> {
    let n = x.len();
    let mut xp = x.to_vec();
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut jac = faer::Mat::<f64>::zeros(n, n);
    for j in 0..n {
        let h = rel * x[j].abs().max(scale[j]);
        xp[j] = x[j] + h;
        f(&xp, &mut fp);
        xp[j] = x[j] - h;
        f(&xp, &mut fm);
        xp[j] = x[j];
        for i in 0..n {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// ∂f/∂x at x, dense, similarity-scaled by `scale`: D⁻¹ J D has J's eigenvalues and
/// entries of comparable size.
fn scaled_dense_jacobian(
    x: &[f64],
    scale: &[f64],
    f: impl FnMut(&[f64], &mut [f64]),
) -> faer::Mat<f64> {
    let jac = dense_differences(x, scale, 1e-6, f);
    faer::Mat::<f64>::from_fn(x.len(), x.len(), |i, j| jac[(i, j)] * scale[j] / scale[i])
}

/// The largest eigenvalue modulus of `a` (1/s); None when the eigensolver fails or the
/// result is not finite.
fn spectral_radius(a: &faer::Mat<f64>) -> Option<f64> {
    let rate = a
        .eigenvalues()
        .ok()?
        .iter()
        .map(|l| l.re.hypot(l.im))
        .fold(0.0, f64::max);
    rate.is_finite().then_some(rate)
}

/// An upper bound of the spectral radius of `a`: its largest absolute row sum after a few
/// sweeps of Osborne's diagonal balancing (each a similarity, so the eigenvalues stay and
/// every induced norm bounds them). On Fig. 10 at 1/10/10 it is 1.13·10⁴ against a radius of
/// 4 575, so it settles most models without an eigensolve. `a` is rebalanced in place.
fn balanced_row_sum_bound(a: &mut faer::Mat<f64>) -> f64 {
    let n = a.nrows();
    for _sweep in 0..3 {
        for i in 0..n {
            let (mut col, mut row) = (0.0, 0.0);
            for k in (0..n).filter(|&k| k != i) {
                col += a[(k, i)].abs();
                row += a[(i, k)].abs();
            }
            if col > 0.0 && row > 0.0 {
                let g = (row / col).sqrt();
                for k in 0..n {
                    a[(k, i)] *= g;
                    a[(i, k)] /= g;
                }
            }
        }
    }
    (0..n)
        .map(|i| (0..n).map(|k| a[(i, k)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The largest eigenvalue modulus of ∂f/∂x at x (1/s): the rate that bounds an explicit
/// step. The Jacobian is dense (2n evaluations and an n × n eigensolve), so this is for
/// small systems. None when the eigensolver fails or the result is not finite.
pub fn fastest_rate(x: &[f64], scale: &[f64], f: impl FnMut(&[f64], &mut [f64])) -> Option<f64> {
    spectral_radius(&scaled_dense_jacobian(x, scale, f))
}

/// The fastest rate of ∂f/∂x at x (1/s, as [`fastest_rate`]) if it exceeds `limit`, else
/// None — with the eigensolve only when a cheap upper bound (the balanced row sums) does
/// not settle it: 0.2 ms instead of 2 ms on Fig. 10 at 1/10/10, which matters to sweeps of
/// short runs. A failed eigensolve counts as not exceeding.
pub fn rate_above(
    x: &[f64],
    scale: &[f64],
    limit: f64,
    f: impl FnMut(&[f64], &mut [f64]),
) -> Option<f64> {
    let mut a = scaled_dense_jacobian(x, scale, f);
    if balanced_row_sum_bound(&mut a) <= limit {
        return None;
    }
    spectral_radius(&a).filter(|&rate| rate > limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain scrambled by a permutation comes back as a narrow band, and the difference
    /// Jacobian and the solve agree with the matrix.
    #[test]
    fn scrambled_chain_is_banded_and_solved() {
        let n = 60;
        // Tridiagonal in a scrambled numbering: state p(k) is node k.
        let p: Vec<usize> = (0..n).map(|k| (k * 37 + 11) % n).collect();
        let mut a = vec![vec![0.0; n]; n];
        for k in 0..n {
            a[p[k]][p[k]] = -4.0 - k as f64;
            if k + 1 < n {
                a[p[k]][p[k + 1]] = 1.0 + 0.1 * k as f64;
                a[p[k + 1]][p[k]] = 2.0;
            }
        }
        let f = |x: &[f64], dx: &mut [f64]| {
            for i in 0..n {
                dx[i] = (0..n).map(|j| a[i][j] * x[j]).sum::<f64>() + 0.01 * x[i] * x[i];
            }
        };
        let x: Vec<f64> = (0..n).map(|i| 0.5 + i as f64 * 0.01).collect();
        let mut f0 = vec![0.0; n];
        f(&x, &mut f0);
        let scale = vec![1.0; n];
        let pattern = detect_pattern(&x, &scale, &f0, f);
        let mut jac = BandJacobian::new(&pattern, None, &scale);
        assert_eq!(jac.bandwidths(), (1, 1));
        assert_eq!(jac.groups(), 3);
        assert_eq!(jac.evaluate(&x, &f0, &scale, f), 3);
        // Solve (d I − J) y = b and check the residual with the exact Jacobian.
        let d = 3.0;
        jac.factor(d).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut y = b.clone();
        jac.solve(&mut y);
        for i in 0..n {
            let jy: f64 = (0..n)
                .map(|j| (a[i][j] + if i == j { 0.02 * x[i] } else { 0.0 }) * y[j])
                .sum();
            let r = d * y[i] - jy - b[i];
            assert!(r.abs() < 1e-6, "residual {r} in row {i}");
        }
    }

    /// A full row (a controller reading every state) is left out, and the rest stays banded.
    #[test]
    fn dense_row_is_dropped() {
        let n = 100;
        let mut pattern: Pattern = (0..n)
            .map(|i: usize| (i.saturating_sub(1)..(i + 2).min(n)).collect())
            .collect();
        pattern[0] = (0..n).collect();
        let jac = BandJacobian::new(&pattern, None, &vec![1.0; n]);
        assert_eq!(jac.bandwidths(), (1, 1));
        // Its two entries inside the band stay; the two columns they are read at go in
        // groups of their own (every other column also moves the full row).
        assert_eq!(jac.dropped(), n - 2);
        assert_eq!(jac.groups(), 5);
    }

    #[test]
    fn fastest_rate_of_a_damped_oscillator_is_its_eigenvalue_modulus() {
        // ẍ + 2ζω ẋ + ω² x = 0 as (x, v): λ = −ζω ± iω√(1 − ζ²), |λ| = ω, whatever the
        // scales; a decoupled slow state (rate 3) does not change it.
        let (w, z) = (5000.0, 0.3);
        let f = |x: &[f64], dx: &mut [f64]| {
            dx[0] = x[1];
            dx[1] = -w * w * x[0] - 2.0 * z * w * x[1];
            dx[2] = -3.0 * x[2];
        };
        let (x, scale) = ([1e-3, 0.5, 2.0], [1e-4, 1.0, 1.0]);
        let rate = fastest_rate(&x, &scale, f).unwrap();
        assert!((rate - w).abs() < 1e-6 * w, "{rate}");
        // The shortcut agrees on either side of the rate, whether the bound settles it or
        // the eigensolve has to.
        assert_eq!(rate_above(&x, &scale, 0.99 * w, f), Some(rate));
        assert_eq!(rate_above(&x, &scale, 1.01 * w, f), None);
        assert_eq!(rate_above(&x, &scale, 1e3 * w, f), None);
    }

    #[test]
    fn the_balanced_row_sums_bound_the_spectral_radius() {
        // Random dense matrices with badly scaled rows and columns: the bound holds and,
        // after balancing, is within a small factor of the radius.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [2, 5, 20, 60] {
            let d: Vec<f64> = (0..n).map(|_| 10f64.powf(6.0 * next())).collect();
            let mut a = faer::Mat::<f64>::from_fn(n, n, |i, j| next() * d[i] / d[j]);
            let radius = spectral_radius(&a).unwrap();
            let bound = balanced_row_sum_bound(&mut a);
            // Balancing is a similarity: the radius is unchanged (to the eigensolver's
            // accuracy on the unbalanced matrix, about 1e-7 here).
            let after = spectral_radius(&a).unwrap();
            assert!(
                (after - radius).abs() < 1e-6 * radius,
                "{after} vs {radius}"
            );
            assert!(bound >= after * (1.0 - 1e-12), "n = {n}: {bound} < {after}");
            assert!(bound < 20.0 * after, "n = {n}: {bound} against {after}");
        }
    }
}
