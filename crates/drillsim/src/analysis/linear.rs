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

/// ∂f/∂x at x by central differences with steps `rel · max(|x_j|, scale_j)`: the solver's
/// dense difference Jacobian, under the name the analyses use.
pub use crate::solver::jacobian::dense_differences as jacobian_of;

/// A Jacobian by rows of (column, value), the nonzeros only: what the analyses of long
/// strings read (a 1/1000/1000 string has 8000 states; dense, its Jacobian is 512 MB).
#[derive(Clone, Debug, Default)]
pub struct SparseJacobian {
    rows: Vec<Vec<(usize, f64)>>,
}

impl SparseJacobian {
    /// From rows of (column, value), each sorted by column.
    pub fn from_rows(rows: Vec<Vec<(usize, f64)>>) -> Self {
        SparseJacobian { rows }
    }

    /// The nonzeros of a dense matrix.
    pub fn from_dense(m: &Mat<f64>) -> Self {
        let rows = (0..m.nrows())
            .map(|i| {
                (0..m.ncols())
                    .filter_map(|j| (m[(i, j)] != 0.0).then_some((j, m[(i, j)])))
                    .collect()
            })
            .collect();
        SparseJacobian { rows }
    }

    /// Order.
    pub fn n(&self) -> usize {
        self.rows.len()
    }

    /// Row i's nonzeros, by column.
    pub fn row(&self, i: usize) -> &[(usize, f64)] {
        &self.rows[i]
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let r = &self.rows[i];
        r.binary_search_by_key(&j, |e| e.0).map_or(0.0, |k| r[k].1)
    }

    /// Stored nonzeros.
    pub fn nnz(&self) -> usize {
        self.rows.iter().map(Vec::len).sum()
    }

    /// The dense matrix (for the small-N reference paths).
    pub fn to_dense(&self) -> Mat<f64> {
        let n = self.n();
        let mut m = Mat::<f64>::zeros(n, n);
        for (i, r) in self.rows.iter().enumerate() {
            for &(j, v) in r {
                m[(i, j)] = v;
            }
        }
        m
    }
}

/// ∂(dx/dt)/∂x of the plan at (t, x, u) by central differences over the plan's structural
/// pattern: the same entries as [`jacobian`], in O(n) memory and a few dozen evaluations.
pub fn sparse_jacobian<L: Law>(
    plan: &Plan<L>,
    t: f64,
    x: &[f64],
    u: &[f64],
    scale: &[f64],
) -> SparseJacobian {
    let mut ws = plan.workspace();
    let pattern = plan.state_dependencies();
    SparseJacobian::from_rows(crate::solver::jacobian::central_differences(
        x,
        scale,
        1e-6,
        &pattern,
        |x, dx| plan.rhs(t, x, u, &mut ws, dx),
    ))
}
