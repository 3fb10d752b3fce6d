//! Undamped natural frequencies and mode shapes of the model's own chains (SPEC §1, Sec. V).
//!
//! The mass and stiffness come from the same compiled graph the simulator runs, with every
//! dissipative and bit-rock term set to zero: for a chain of I (momenta p) and C
//! (displacements q) states, ṗ = J_pq q and q̇ = J_qp p, so the node displacements u obey
//! M ü = −K u with K M⁻¹ = −J_pq J_qp. The symmetric form M^{-½} K M^{-½} is tridiagonal for
//! a chain (neighbours only): above [`DENSE_NODES`] nodes it is solved as one, by bisection
//! and inverse iteration in O(n²) (`linalg::tridiagonal`); below, and for any coupling
//! beyond neighbours, by faer's dense self-adjoint eigensolver — the reference path. The
//! Jacobian is sparse throughout (central differences over the plan's pattern).

use super::linear::{sparse_jacobian, SparseJacobian};
use crate::model::{Drillstring, ModelError};
use crate::scenario::{InitialKind, Scenario};
use faer::{Mat, Side};
use serde::Serialize;

/// Modes of one chain, ascending in frequency.
#[derive(Clone, Debug, Serialize)]
pub struct ChainModes {
    /// rad/s.
    pub omega_rad_s: Vec<f64>,
    /// Node displacement (or twist) per mode, largest magnitude +1.
    pub shapes: Vec<Vec<f64>>,
}

#[derive(Clone, Debug, Serialize)]
/// Natural frequencies and mode shapes of the string's axial and torsional chains.
pub struct ModeReport {
    /// Distance of each node below the top of the kelly (m); the last is the bit.
    pub node_depth_m: Vec<f64>,
    /// Axial modes with the bit free (off bottom).
    pub axial_off_bottom: ChainModes,
    /// Axial modes with the bit on the rock spring (on bottom).
    pub axial_on_bottom: ChainModes,
    /// Elastic torsional modes with the top inertia free.
    pub torsional: ChainModes,
    /// The rigid-body rotation's computed frequency (0 in exact arithmetic).
    pub torsional_rigid_body_rad_s: f64,
}

/// Chains up to this many nodes take the dense eigensolver; longer tridiagonal ones the
/// bisection (both agree to 1e-10 of the largest frequency where both run: tests/modes.rs).
pub const DENSE_NODES: usize = 400;

/// Which eigensolver a chain's modes come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigenPath {
    /// Dense up to [`DENSE_NODES`] nodes or when the chain is not tridiagonal, bisection above.
    Auto,
    /// faer's dense self-adjoint solver.
    Dense,
    /// Bisection and inverse iteration (the chain must be tridiagonal).
    Tridiagonal,
}

/// The scenario with everything that is not mass or stiffness removed.
fn conservative(s: &Scenario) -> Scenario {
    let mut c = s.clone();
    c.material.damping_ratio = 0.0;
    c.mud.viscosity_pa_s = 0.0;
    c.mud.flow_mean_m3_s = 0.0;
    c.mud.flow_amplitude_m3_s = 0.0;
    c.motor.table_damping_n_m_s = 0.0;
    c.rock.contact_damping_n_s_m = 0.0;
    c.rock.friction_mu0 = 0.0;
    c.rock.cutting_xi = 0.0;
    c.bit.mud_torque_n_m_s = 0.0;
    c.initial.state = InitialKind::Static;
    c
}

/// Modes of one chain of a linearised conservative graph: `p` are the momentum states with
/// their inertias, `q` the displacement states, `jac` the Jacobian of the whole graph. The
/// `rigid` lowest modes (structurally zero: a free–free torsional chain has one) are
/// returned apart, as frequencies.
pub fn chain_modes(
    jac: &SparseJacobian,
    p: &[usize],
    inertia: &[f64],
    q: &[usize],
    rigid: usize,
) -> Result<(ChainModes, Vec<f64>), ModelError> {
    chain_modes_with(jac, p, inertia, q, rigid, EigenPath::Auto)
}

/// [`chain_modes`] with the eigensolver chosen.
pub fn chain_modes_with(
    jac: &SparseJacobian,
    p: &[usize],
    inertia: &[f64],
    q: &[usize],
    rigid: usize,
    path: EigenPath,
) -> Result<(ChainModes, Vec<f64>), ModelError> {
    let n = p.len();
    // −J_pq J_qp = K M⁻¹, and S = M^{-½} K M^{-½} = M^{-½} (K M⁻¹) M^{½}, symmetric.
    // A chain couples only neighbours, so the product runs over the nonzeros alone.
    let index_of = |states: &[usize]| {
        let mut at = vec![usize::MAX; jac.n()];
        for (k, &i) in states.iter().enumerate() {
            at[i] = k;
        }
        at
    };
    let (p_at, q_at) = (index_of(p), index_of(q));
    let restrict = |rows: &[usize], cols_at: &[usize]| -> Vec<Vec<(usize, f64)>> {
        rows.iter()
            .map(|&r| {
                jac.row(r)
                    .iter()
                    .filter(|e| cols_at[e.0] != usize::MAX)
                    .map(|&(c, v)| (cols_at[c], v))
                    .collect()
            })
            .collect()
    };
    let (jpq, jqp) = (restrict(p, &q_at), restrict(q, &p_at));
    let mut kminv: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (a, row) in jpq.iter().enumerate() {
        for &(c, v) in row {
            for &(b, w) in &jqp[c] {
                match kminv[a].iter_mut().find(|e| e.0 == b) {
                    Some(e) => e.1 -= v * w,
                    None => kminv[a].push((b, -v * w)),
                }
            }
        }
    }
    let k_at = |a: usize, b: usize| kminv[a].iter().find(|e| e.0 == b).map_or(0.0, |e| e.1);
    let sym = |a: usize, b: usize| {
        let v = k_at(a, b) * inertia[b].sqrt() / inertia[a].sqrt();
        let w = k_at(b, a) * inertia[a].sqrt() / inertia[b].sqrt();
        0.5 * (v + w)
    };
    let tridiagonal = kminv
        .iter()
        .enumerate()
        .all(|(a, row)| row.iter().all(|&(b, _)| a.abs_diff(b) <= 1));
    let use_tridiagonal = match path {
        EigenPath::Auto => tridiagonal && n > DENSE_NODES,
        EigenPath::Dense => false,
        EigenPath::Tridiagonal if tridiagonal => true,
        EigenPath::Tridiagonal => {
            return Err(ModelError::Eigen(
                "the chain couples more than neighbours: it is not tridiagonal".into(),
            ))
        }
    };
    // (eigenvalue, unit eigenvector of S) in ascending order.
    let pairs: Vec<(f64, Vec<f64>)> = if use_tridiagonal {
        let d: Vec<f64> = (0..n).map(|a| sym(a, a)).collect();
        let e: Vec<f64> = (0..n.saturating_sub(1)).map(|a| sym(a, a + 1)).collect();
        crate::linalg::tridiagonal::eigenpairs(&d, &e)
    } else {
        let dense = Mat::<f64>::from_fn(n, n, sym);
        let eig = dense
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| ModelError::Eigen(format!("{e:?}")))?;
        (0..n)
            .map(|k| (eig.S()[k], (0..n).map(|a| eig.U()[(a, k)]).collect()))
            .collect()
    };
    let mut out = ChainModes {
        omega_rad_s: vec![],
        shapes: vec![],
    };
    let mut rigid_w = vec![];
    for (k, (lam, u)) in pairs.into_iter().enumerate() {
        if k < rigid {
            rigid_w.push(lam.abs().sqrt());
            continue;
        }
        let mut shape: Vec<f64> = (0..n).map(|a| u[a] / inertia[a].sqrt()).collect();
        let big = shape
            .iter()
            .copied()
            .fold(0.0f64, |acc, v| if v.abs() > acc.abs() { v } else { acc });
        shape.iter_mut().for_each(|v| *v /= big);
        out.omega_rad_s.push(lam.max(0.0).sqrt());
        out.shapes.push(shape);
    }
    Ok((out, rigid_w))
}

fn chain(
    m: &Drillstring,
    jac: &SparseJacobian,
    masses: &[usize],
    springs: &[usize],
    rigid: usize,
    path: EigenPath,
) -> Result<(ChainModes, Vec<f64>), ModelError> {
    let st = |e: usize| m.plan().state_index(e).expect("state");
    let p: Vec<usize> = masses.iter().map(|&e| st(e)).collect();
    let q: Vec<usize> = springs.iter().map(|&e| st(e)).collect();
    let inertia: Vec<f64> = p
        .iter()
        .map(|&i| 1.0 / m.speed(&one_at(m.n_states(), i), i))
        .collect();
    chain_modes_with(jac, &p, &inertia, &q, rigid, path)
}

fn one_at(n: usize, i: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[i] = 1.0;
    x
}

/// Natural frequencies of the scenario's string: axial off and on bottom, torsional.
pub fn modes(s: &Scenario) -> Result<ModeReport, ModelError> {
    modes_with(s, EigenPath::Auto)
}

/// [`modes`] with the eigensolver chosen (the dense one is the reference for short strings).
pub fn modes_with(s: &Scenario, path: EigenPath) -> Result<ModeReport, ModelError> {
    let c = conservative(s);
    let m = Drillstring::new(&c)?;
    let init = m.initial_state()?;
    let mut u = init.u.clone();
    u[crate::model::laws::external::STICK] = 0.0;
    u[crate::model::laws::external::PROFILE] = 0.0;
    let jac = sparse_jacobian(m.plan(), 0.0, &init.x, &u, &m.nominal_scales());
    let h = m.handles();
    let mut axial_springs = h.axial_spring.clone();
    axial_springs.push(h.derrick);
    let (off, _) = chain(&m, &jac, &h.axial_mass, &axial_springs, 0, path)?;
    axial_springs.push(h.contact);
    let (on, _) = chain(&m, &jac, &h.axial_mass, &axial_springs, 0, path)?;
    let (tor, rigid) = chain(&m, &jac, &h.torsional_inertia, &h.torsional_spring, 1, path)?;
    let mut depth: Vec<f64> = m.segments().iter().map(|g| g.top_m).collect();
    depth.push(m.segments().last().map_or(0.0, |g| g.top_m + g.length_m));
    Ok(ModeReport {
        node_depth_m: depth,
        axial_off_bottom: off,
        axial_on_bottom: on,
        torsional: tor,
        torsional_rigid_body_rad_s: rigid[0],
    })
}
