//! Continuous algebraic Riccati equation AᵀX + XA − X G X + Q = 0, G = B R⁻¹ Bᵀ.
//!
//! Written here because no Rust crate solves it trustworthily (../shared/notes/rust-crates.md:
//! one hangs beyond 45 states, one fails on every test system, the rest are not CARE
//! solvers). Method: the matrix sign function of the Hamiltonian (Newton iteration with
//! determinant scaling; Roberts 1971, Byers 1987), X from the stable invariant subspace by a
//! least-squares solve, then Newton–Kleinman refinement (Kleinman 1968) with the Lyapunov
//! equations solved in Kronecker form while the state count is small. Every solution is
//! checked: symmetric, residual, closed loop stable.

use faer::linalg::solvers::{DenseSolveCore, SolveLstsq};
use faer::Mat;

#[derive(Debug, thiserror::Error, PartialEq)]
/// Failures of the Riccati solver, each with its reason.
pub enum CareError {
    #[error("CARE: matrix sizes do not fit: {0}")]
    /// A, B, Q, R do not fit together.
    Shape(String),
    #[error("CARE: R is not positive definite")]
    /// R is not positive definite.
    NotPositiveR,
    #[error("CARE: the Hamiltonian has eigenvalues on the imaginary axis (an uncontrollable or unobservable mode there); no stabilising solution")]
    /// No stabilising solution exists.
    NoStabilisingSolution,
    #[error("CARE: the sign iteration did not converge in {0} steps")]
    /// The matrix sign iteration did not converge in the given steps.
    NoConvergence(usize),
    #[error("CARE: the solution fails its check: {0}")]
    /// The solution fails its residual or stability check.
    Check(String),
}

/// A stabilising solution and its checks.
#[derive(Clone, Debug)]
pub struct Care {
    /// The stabilising solution X.
    pub x: Mat<f64>,
    /// ‖AᵀX + XA − XGX + Q‖_F / (‖Q‖_F + 2‖AᵀX‖_F + ‖XGX‖_F).
    pub relative_residual: f64,
    /// ‖residual‖_F / ‖Q‖_F.
    pub residual_over_q: f64,
    /// Largest real part of the eigenvalues of A − G X.
    pub max_closed_loop_real: f64,
    /// Steps of the matrix sign iteration.
    pub sign_iterations: usize,
    /// Newton refinement steps after it.
    pub refinements: usize,
}

fn fro(m: &Mat<f64>) -> f64 {
    let mut s = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            s += m[(i, j)] * m[(i, j)];
        }
    }
    s.sqrt()
}

fn residual(a: &Mat<f64>, g: &Mat<f64>, q: &Mat<f64>, x: &Mat<f64>) -> (Mat<f64>, f64) {
    let atx = a.transpose() * x;
    let xgx = x * g * x;
    let r = &atx + atx.transpose() - &xgx + q;
    let denom = fro(q) + 2.0 * fro(&atx) + fro(&xgx);
    let rel = fro(&r) / denom.max(1e-300);
    (r, rel)
}

/// Solves the CARE for (A, B, Q, R); Q symmetric ≥ 0, R symmetric > 0.
pub fn solve(a: &Mat<f64>, b: &Mat<f64>, q: &Mat<f64>, r: &Mat<f64>) -> Result<Care, CareError> {
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n
        || b.nrows() != n
        || q.nrows() != n
        || q.ncols() != n
        || r.nrows() != m
        || r.ncols() != m
    {
        return Err(CareError::Shape(format!(
            "A {}×{}, B {}×{}, Q {}×{}, R {}×{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            q.nrows(),
            q.ncols(),
            r.nrows(),
            r.ncols()
        )));
    }
    let rchol = r
        .llt(faer::Side::Lower)
        .map_err(|_| CareError::NotPositiveR)?;
    let rinv = rchol.inverse();
    let g = b * &rinv * b.transpose();
    let g = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
    // Hamiltonian H = [[A, −G], [−Q, −Aᵀ]].
    let mut z = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)],
        (true, false) => -g[(i, j - n)],
        (false, true) => -q[(i - n, j)],
        (false, false) => -a[(j - n, i - n)],
    });
    let mut iterations = 0;
    let max_iter = 100;
    loop {
        iterations += 1;
        if iterations > max_iter {
            return Err(CareError::NoConvergence(max_iter));
        }
        let lu = z.partial_piv_lu();
        let u = lu.U();
        let mut logdet = 0.0;
        for i in 0..2 * n {
            logdet += u[(i, i)].abs().ln();
        }
        if !logdet.is_finite() {
            return Err(CareError::NoStabilisingSolution);
        }
        let c = (logdet / (2 * n) as f64).exp();
        let zinv = lu.inverse();
        let znew = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| {
            0.5 * (z[(i, j)] / c + c * zinv[(i, j)])
        });
        let change = fro(&(&znew - &z)) / fro(&znew).max(1e-300);
        z = znew;
        if !change.is_finite() {
            return Err(CareError::NoStabilisingSolution);
        }
        if change < 1e-13 {
            break;
        }
    }
    // The stable subspace [I; X] is the null space of sign(H) + I:
    // [W12; W22 + I] X = −[W11 + I; W21].
    let lhs = Mat::<f64>::from_fn(2 * n, n, |i, j| {
        z[(i, j + n)] + if i >= n && i - n == j { 1.0 } else { 0.0 }
    });
    let mut rhs = Mat::<f64>::from_fn(2 * n, n, |i, j| {
        -(z[(i, j)] + if i == j { 1.0 } else { 0.0 })
    });
    lhs.qr().solve_lstsq_in_place(&mut rhs);
    let mut x = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (rhs[(i, j)] + rhs[(j, i)]));
    if (0..n).any(|i| (0..n).any(|j| !x[(i, j)].is_finite())) {
        return Err(CareError::NoStabilisingSolution);
    }
    // Newton–Kleinman in correction form, while it helps:
    // (A − GX)ᵀ Δ + Δ (A − GX) = −R(X), X ← X + Δ. Solving for the small correction from the
    // residual keeps the relative accuracy that the direct form loses when X is large.
    let (mut res, mut rel) = residual(a, &g, q, &x);
    let mut refinements = 0;
    if n <= 40 {
        for _ in 0..6 {
            let ak = a - &g * &x;
            let Some(delta) = lyapunov(&ak, &(-&res)) else {
                break;
            };
            let xn = Mat::<f64>::from_fn(n, n, |i, j| {
                x[(i, j)] + 0.5 * (delta[(i, j)] + delta[(j, i)])
            });
            let (resn, reln) = residual(a, &g, q, &xn);
            // Stop unless the residual fell (a NaN residual stops too).
            if fro(&resn).partial_cmp(&fro(&res)) != Some(std::cmp::Ordering::Less) {
                break;
            }
            x = xn;
            res = resn;
            rel = reln;
            refinements += 1;
            if rel < 1e-15 {
                break;
            }
        }
    }
    let _ = rel;
    let (res, rel) = residual(a, &g, q, &x);
    let closed = a - &g * &x;
    let eig = closed
        .eigenvalues()
        .map_err(|e| CareError::Check(format!("eigenvalues: {e:?}")))?;
    let max_re = eig.iter().map(|c| c.re).fold(f64::NEG_INFINITY, f64::max);
    let care = Care {
        residual_over_q: fro(&res) / fro(q).max(1e-300),
        x,
        relative_residual: rel,
        max_closed_loop_real: max_re,
        sign_iterations: iterations,
        refinements,
    };
    // NaN fails both checks.
    if max_re.partial_cmp(&0.0) != Some(std::cmp::Ordering::Less) {
        return Err(CareError::Check(format!(
            "closed loop not stable: max Re λ = {max_re:e}"
        )));
    }
    if rel.partial_cmp(&1e-8) != Some(std::cmp::Ordering::Less) {
        return Err(CareError::Check(format!("relative residual {rel:e}")));
    }
    Ok(care)
}

/// Solves Aᵀ X + X A = C by the Kronecker form (I ⊗ Aᵀ + Aᵀ ⊗ I) vec X = vec C.
fn lyapunov(a: &Mat<f64>, c: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let nn = n * n;
    // vec is column-major: X[(i, j)] ↦ i + n j.
    let k = Mat::<f64>::from_fn(nn, nn, |row, col| {
        let (i, j) = (row % n, row / n);
        let (p, q) = (col % n, col / n);
        // (Aᵀ X)_{ij} = Σ_p A_{pi} X_{pj};  (X A)_{ij} = Σ_q X_{iq} A_{qj}.
        let mut v = 0.0;
        if q == j {
            v += a[(p, i)];
        }
        if p == i {
            v += a[(q, j)];
        }
        v
    });
    let mut rhs = Mat::<f64>::from_fn(nn, 1, |row, _| c[(row % n, row / n)]);
    let lu = k.partial_piv_lu();
    faer::linalg::solvers::Solve::solve_in_place(&lu, &mut rhs);
    let x = Mat::<f64>::from_fn(n, n, |i, j| rhs[(i + n * j, 0)]);
    (0..n)
        .all(|i| (0..n).all(|j| x[(i, j)].is_finite()))
        .then_some(x)
}

/// LQR gain K = R⁻¹ Bᵀ X.
pub fn lqr_gain(b: &Mat<f64>, r: &Mat<f64>, x: &Mat<f64>) -> Result<Mat<f64>, CareError> {
    let rinv = r
        .llt(faer::Side::Lower)
        .map_err(|_| CareError::NotPositiveR)?
        .inverse();
    Ok(rinv * b.transpose() * x)
}
