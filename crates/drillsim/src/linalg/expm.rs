//! The matrix exponential, for the exact zero-order-hold discretisation of the observers
//! (faer has none). Scaling and squaring with a Taylor series: the matrix is scaled by 2^-s
//! until its 1-norm is below 1/2, the series is summed to round-off (its terms fall at
//! least geometrically by 1/2 per order), then squared s times. For the small, well-scaled
//! matrices of the observers (n ≲ 100) this is accurate to a few ulps of ‖e^A‖ times the
//! condition of the squaring; `tests` check it against closed forms.

use faer::Mat;

fn norm1(m: &Mat<f64>) -> f64 {
    (0..m.ncols())
        .map(|j| (0..m.nrows()).map(|i| m[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// e^A for a square matrix A.
pub fn expm(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "expm of a square matrix");
    let norm = norm1(a);
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scaled = a * faer::Scale(0.5f64.powi(s));
    let mut sum = Mat::<f64>::identity(n, n);
    let mut term = Mat::<f64>::identity(n, n);
    for k in 1..40 {
        term = &term * &scaled * faer::Scale(1.0 / k as f64);
        sum += &term;
        if norm1(&term) <= 1e-17 * norm1(&sum) {
            break;
        }
    }
    for _ in 0..s {
        sum = &sum * &sum;
    }
    sum
}

/// Zero-order-hold discretisation of ẋ = A x + B u over h: (Φ, Γ) with Φ = e^{Ah},
/// Γ = ∫₀ʰ e^{As} ds B, from one exponential of the block matrix [[A, B], [0, 0]] h.
pub fn zoh(a: &Mat<f64>, b: &Mat<f64>, h: f64) -> (Mat<f64>, Mat<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let big = Mat::<f64>::from_fn(n + m, n + m, |i, j| {
        if i < n && j < n {
            a[(i, j)] * h
        } else if i < n {
            b[(i, j - n)] * h
        } else {
            0.0
        }
    });
    let e = expm(&big);
    (
        Mat::from_fn(n, n, |i, j| e[(i, j)]),
        Mat::from_fn(n, m, |i, j| e[(i, n + j)]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_and_scalar_closed_forms() {
        // e^{[[0, w], [-w, 0]] t} is a rotation by w t; large w t exercises the squaring.
        for wt in [0.1, 3.0, 40.0] {
            let a = Mat::<f64>::from_fn(2, 2, |i, j| match (i, j) {
                (0, 1) => wt,
                (1, 0) => -wt,
                _ => 0.0,
            });
            let e = expm(&a);
            let (c, s) = (wt.cos(), wt.sin());
            for (got, want) in [
                (e[(0, 0)], c),
                (e[(0, 1)], s),
                (e[(1, 0)], -s),
                (e[(1, 1)], c),
            ] {
                assert!((got - want).abs() < 1e-12, "{wt}: {got} vs {want}");
            }
        }
        let a = Mat::<f64>::from_fn(1, 1, |_, _| -7.5);
        assert!((expm(&a)[(0, 0)] / (-7.5f64).exp() - 1.0).abs() < 1e-13);
    }

    #[test]
    fn zoh_of_a_first_order_lag() {
        // ẋ = -a x + b u: Φ = e^{-ah}, Γ = b (1 - e^{-ah}) / a.
        let (a, b, h) = (3.0, 2.0, 0.1);
        let (phi, gam) = zoh(
            &Mat::from_fn(1, 1, |_, _| -a),
            &Mat::from_fn(1, 1, |_, _| b),
            h,
        );
        assert!((phi[(0, 0)] - (-a * h).exp()).abs() < 1e-15);
        assert!((gam[(0, 0)] - b * (1.0 - (-a * h).exp()) / a).abs() < 1e-15);
    }
}
