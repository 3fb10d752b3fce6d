//! Eigenvalues and eigenvectors of a symmetric tridiagonal matrix: Sturm-sequence
//! bisection and inverse iteration, O(n) memory and O(n²) work for all of them.
//!
//! Why by hand: a lumped chain's `M^{-½} K M^{-½}` is tridiagonal, and at 2000 segments the
//! dense self-adjoint solver (faer's, O(n³) after an O(n³) tridiagonalisation of a matrix
//! that already is one) takes seconds and a dense n × n; faer keeps its tridiagonal
//! stage private.

use super::banded::BandedLu;

/// Number of eigenvalues below x (Sturm count of T − xI by its LDLᵀ pivots).
fn count_below(d: &[f64], e2: &[f64], x: f64, tiny: f64) -> usize {
    let mut count = 0;
    let mut q = d[0] - x;
    for i in 0..d.len() {
        if i > 0 {
            q = d[i] - x - e2[i - 1] / q;
        }
        if q.abs() < tiny {
            q = -tiny;
        }
        if q < 0.0 {
            count += 1;
        }
    }
    count
}

/// Eigenvalues of T (diagonal `d`, off-diagonal `e`, len n − 1), ascending, each to the
/// last bits that bisection resolves (an absolute error of a few ε‖T‖).
pub fn eigenvalues(d: &[f64], e: &[f64]) -> Vec<f64> {
    bisect(d, e, 2.0 * f64::EPSILON)
}

/// Every eigenpair of T, ascending: bisection to 1e-7 relative isolates each eigenvalue,
/// inverse iteration from there gives its vector, and the Rayleigh quotient of that vector
/// the eigenvalue to a few ε‖T‖ — a third of the bisection steps [`eigenvalues`] takes,
/// whose Sturm recurrences (a division each, in sequence) are what the work is.
pub fn eigenpairs(d: &[f64], e: &[f64]) -> Vec<(f64, Vec<f64>)> {
    let n = d.len();
    let mut lu = BandedLu::new(n, 1, 1);
    bisect(d, e, 1e-7)
        .into_iter()
        .map(|guess| {
            let v = eigenvector(d, e, guess, &mut lu);
            let rq = (0..n).map(|i| v[i] * row_times(d, e, &v, i)).sum();
            (rq, v)
        })
        .collect()
}

/// (T v)_i.
#[inline]
fn row_times(d: &[f64], e: &[f64], v: &[f64], i: usize) -> f64 {
    let mut tv = d[i] * v[i];
    if i > 0 {
        tv += e[i - 1] * v[i - 1];
    }
    if i + 1 < v.len() {
        tv += e[i] * v[i + 1];
    }
    tv
}

/// Bisection of every eigenvalue until its bracket is `rel` of its size (or a few ε‖T‖).
fn bisect(d: &[f64], e: &[f64], rel: f64) -> Vec<f64> {
    let n = d.len();
    if n == 0 {
        return vec![];
    }
    let e2: Vec<f64> = e.iter().map(|v| v * v).collect();
    // Gershgorin bounds.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let r = if i > 0 { e[i - 1].abs() } else { 0.0 } + if i + 1 < n { e[i].abs() } else { 0.0 };
        lo = lo.min(d[i] - r);
        hi = hi.max(d[i] + r);
    }
    let norm = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
    let tiny = f64::EPSILON * norm * 1e-3;
    lo -= 2.0 * f64::EPSILON * norm;
    hi += 2.0 * f64::EPSILON * norm;
    // What each Sturm count teaches is kept for the eigenvalues still to come: a count c
    // at x says λ_{c−1} < x (so every λ_j, j < c) and λ_c ≥ x (so every λ_j, j ≥ c).
    // `below[c]` holds the largest such x for λ_c, `above[c − 1]` the smallest for λ_{c−1}.
    let mut below = vec![lo; n + 1];
    let mut above = vec![hi; n + 1];
    let mut out = Vec::with_capacity(n);
    let mut floor = lo;
    for k in 0..n {
        // The k-th eigenvalue (0-based): count_below(a) ≤ k < count_below(b).
        let a0 = floor.max(below[k]);
        let b0 = above[k..n].iter().copied().fold(hi, f64::min);
        let (mut a, mut b) = (a0, b0.max(a0));
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if mid <= a || mid >= b || b - a <= rel * a.abs().max(b.abs()) + 4.0 * tiny {
                break;
            }
            let c = count_below(d, &e2, mid, tiny);
            if c > k {
                b = mid;
                above[c - 1] = above[c - 1].min(mid);
            } else {
                a = mid;
            }
            if c < n {
                below[c] = below[c].max(mid);
            }
        }
        let v = 0.5 * (a + b);
        out.push(v);
        floor = a;
        // λ_{k+1} ≥ λ_k's bracket start; the `below` entries of later indices stay valid
        // for them (λ_j ≥ x for j ≥ c) and rise as prefix maxima.
        if k + 1 < n {
            below[k + 1] = below[k + 1].max(below[k]);
        }
    }
    out
}

/// A unit eigenvector of T for the eigenvalue `lambda` by inverse iteration.
pub fn eigenvector(d: &[f64], e: &[f64], lambda: f64, lu: &mut BandedLu) -> Vec<f64> {
    let n = d.len();
    let norm = d
        .iter()
        .map(|v| v.abs())
        .chain(e.iter().map(|v| 2.0 * v.abs()))
        .fold(f64::MIN_POSITIVE, f64::max);
    let mut shift = lambda;
    // A start vector with no special relation to the chain's shapes.
    let mut v: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.1 * ((i as f64 * 0.618_034).fract() - 0.5))
        .collect();
    for attempt in 0..4 {
        lu.clear();
        for i in 0..n {
            lu.add(i, i, d[i] - shift);
            if i + 1 < n {
                lu.add(i, i + 1, e[i]);
                lu.add(i + 1, i, e[i]);
            }
        }
        if lu.factor().is_err() {
            // Exactly singular: nudge the shift by a rounding of ‖T‖.
            shift += f64::EPSILON * norm * (attempt + 1) as f64;
            continue;
        }
        for _ in 0..3 {
            lu.solve(&mut v);
            let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(len.is_finite() && len > 0.0) {
                break;
            }
            v.iter_mut().for_each(|x| *x /= len);
        }
        return v;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::{Mat, Side};

    /// Against faer's dense self-adjoint solver on a chain-like matrix with widely spread
    /// entries (a graded chain, as a string of thin pipe over heavy collars gives).
    #[test]
    fn agrees_with_the_dense_solver() {
        let n = 300;
        let d: Vec<f64> = (0..n)
            .map(|i| 2.0 * (1.0 + 10.0 * (i as f64 / n as f64).powi(2)))
            .collect();
        let e: Vec<f64> = (0..n - 1)
            .map(|i| -(1.0 + 10.0 * ((i as f64 + 0.5) / n as f64).powi(2)))
            .collect();
        let dense = Mat::<f64>::from_fn(n, n, |i, j| {
            if i == j {
                d[i]
            } else if i + 1 == j {
                e[i]
            } else if j + 1 == i {
                e[j]
            } else {
                0.0
            }
        });
        let eig = dense.self_adjoint_eigen(Side::Lower).unwrap();
        let vals = eigenvalues(&d, &e);
        let norm = 44.0;
        for (k, v) in vals.iter().enumerate() {
            let want = eig.S()[k];
            assert!((v - want).abs() <= 1e-12 * norm, "λ{k}: {v} vs {want}");
        }
        // The eigenpairs' Rayleigh quotients are as good.
        for (k, (v, _)) in eigenpairs(&d, &e).iter().enumerate() {
            let want = eig.S()[k];
            assert!((v - want).abs() <= 1e-12 * norm, "pair λ{k}: {v} vs {want}");
        }
        let mut lu = BandedLu::new(n, 1, 1);
        for k in [0, 1, 7, n / 2, n - 1] {
            let v = eigenvector(&d, &e, vals[k], &mut lu);
            // Residual of T v = λ v, and the same vector as the dense one up to sign.
            let r = (0..n)
                .map(|i| (row_times(&d, &e, &v, i) - vals[k] * v[i]).abs())
                .fold(0.0, f64::max);
            assert!(r < 1e-10 * norm, "mode {k}: residual {r:e}");
            let dot: f64 = (0..n).map(|i| v[i] * eig.U()[(i, k)]).sum();
            assert!(
                (dot.abs() - 1.0).abs() < 1e-9,
                "mode {k}: |v·u| = {}",
                dot.abs()
            );
        }
    }

    #[test]
    fn one_by_one_and_two_by_two() {
        assert!((eigenvalues(&[3.0], &[])[0] - 3.0).abs() < 1e-15);
        let v = eigenvalues(&[2.0, 2.0], &[1.0]);
        assert!(
            (v[0] - 1.0).abs() < 1e-15 && (v[1] - 3.0).abs() < 1e-15,
            "{v:?}"
        );
    }
}
