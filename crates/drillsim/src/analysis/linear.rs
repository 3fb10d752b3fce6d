//! Linearisation of the compiled drillstring graph.

use crate::bondgraph::{Law, Plan};
use faer::Mat;

/// ∂(dx/dt)/∂x at (t, x, u) by central differences. The step of state j is
/// `1e-6 · max(|x_j|, scale_j)`: the plan is piecewise affine-plus-smooth, so the linear
/// parts are exact and the smooth laws are accurate to about 1e-10 relative.
pub fn jacobian<L: Law>(plan: &Plan<L>, t: f64, x: &[f64], u: &[f64], scale: &[f64]) -> Mat<f64> {
    let mut ws = plan.workspace();
    jacobian_of(x, scale, 1e-6, |x, dx| plan.rhs(t, x, u, &mut ws, dx))
}

/// ∂f/∂x at x by central differences with steps `rel · max(|x_j|, scale_j)`.
pub fn jacobian_of(
    x: &[f64],
    scale: &[f64],
    rel: f64,
    mut f: impl FnMut(&[f64], &mut [f64]),
) -> Mat<f64> {
    let n = x.len();
    let mut xp = x.to_vec();
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut jac = Mat::<f64>::zeros(n, n);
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
