//! Undamped natural frequencies and mode shapes of the model's own chains (SPEC §1, Sec. V).
//!
//! The mass and stiffness come from the same compiled graph the simulator runs, with every
//! dissipative and bit-rock term set to zero: for a chain of I (momenta p) and C
//! (displacements q) states, ṗ = J_pq q and q̇ = J_qp p, so the node displacements u obey
//! M ü = −K u with K M⁻¹ = −J_pq J_qp. The symmetric form M^{-½} K M^{-½} is solved by faer's
//! self-adjoint eigensolver.

use super::linear::jacobian;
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
    jac: &Mat<f64>,
    p: &[usize],
    inertia: &[f64],
    q: &[usize],
    rigid: usize,
) -> Result<(ChainModes, Vec<f64>), faer::linalg::evd::EvdError> {
    let n = p.len();
    // −J_pq J_qp = K M⁻¹, and S = M^{-½} K M^{-½} = M^{-½} (K M⁻¹) M^{½}, symmetric.
    // A chain couples only neighbours, so the product runs over the nonzeros alone.
    let nz = |rows: &[usize], cols: &[usize]| -> Vec<Vec<(usize, f64)>> {
        rows.iter()
            .map(|&r| {
                cols.iter()
                    .enumerate()
                    .filter_map(|(j, &c)| {
                        let v = jac[(r, c)];
                        (v != 0.0).then_some((j, v))
                    })
                    .collect()
            })
            .collect()
    };
    let (jpq, jqp) = (nz(p, q), nz(q, p));
    let mut kminv = Mat::<f64>::zeros(n, n);
    for (a, row) in jpq.iter().enumerate() {
        for &(c, v) in row {
            for &(b, w) in &jqp[c] {
                kminv[(a, b)] -= v * w;
            }
        }
    }
    let sym = Mat::<f64>::from_fn(n, n, |a, b| {
        let v = kminv[(a, b)] * inertia[b].sqrt() / inertia[a].sqrt();
        let w = kminv[(b, a)] * inertia[a].sqrt() / inertia[b].sqrt();
        0.5 * (v + w)
    });
    let eig = sym.self_adjoint_eigen(Side::Lower)?;
    let (lam, u) = (eig.S(), eig.U());
    let mut out = ChainModes {
        omega_rad_s: vec![],
        shapes: vec![],
    };
    let mut rigid_w = vec![];
    for k in 0..n {
        if k < rigid {
            rigid_w.push(lam[k].abs().sqrt());
            continue;
        }
        let mut shape: Vec<f64> = (0..n).map(|a| u[(a, k)] / inertia[a].sqrt()).collect();
        let big = shape
            .iter()
            .copied()
            .fold(0.0f64, |acc, v| if v.abs() > acc.abs() { v } else { acc });
        shape.iter_mut().for_each(|v| *v /= big);
        out.omega_rad_s.push(lam[k].max(0.0).sqrt());
        out.shapes.push(shape);
    }
    Ok((out, rigid_w))
}

fn chain(
    m: &Drillstring,
    jac: &Mat<f64>,
    masses: &[usize],
    springs: &[usize],
    rigid: usize,
) -> Result<(ChainModes, Vec<f64>), ModelError> {
    let st = |e: usize| m.plan().state_index(e).expect("state");
    let p: Vec<usize> = masses.iter().map(|&e| st(e)).collect();
    let q: Vec<usize> = springs.iter().map(|&e| st(e)).collect();
    let inertia: Vec<f64> = p
        .iter()
        .map(|&i| 1.0 / m.speed(&one_at(m.n_states(), i), i))
        .collect();
    chain_modes(jac, &p, &inertia, &q, rigid).map_err(|e| ModelError::Eigen(format!("{e:?}")))
}

fn one_at(n: usize, i: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[i] = 1.0;
    x
}

/// Natural frequencies of the scenario's string: axial off and on bottom, torsional.
pub fn modes(s: &Scenario) -> Result<ModeReport, ModelError> {
    let c = conservative(s);
    let m = Drillstring::new(&c)?;
    let init = m.initial_state()?;
    let mut u = init.u.clone();
    u[crate::model::laws::external::STICK] = 0.0;
    u[crate::model::laws::external::PROFILE] = 0.0;
    let jac = jacobian(m.plan(), 0.0, &init.x, &u, &m.nominal_scales());
    let h = m.handles();
    let mut axial_springs = h.axial_spring.clone();
    axial_springs.push(h.derrick);
    let (off, _) = chain(&m, &jac, &h.axial_mass, &axial_springs, 0)?;
    axial_springs.push(h.contact);
    let (on, _) = chain(&m, &jac, &h.axial_mass, &axial_springs, 0)?;
    let (tor, rigid) = chain(&m, &jac, &h.torsional_inertia, &h.torsional_spring, 1)?;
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
