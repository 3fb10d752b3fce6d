//! Linear stability of steady drilling (the full nonlinear model with its drive, linearised
//! about steady rotation at ω_d with the bit sliding on bottom). An eigenvalue with positive
//! real part predicts stick-slip growing from steady drilling, without a time simulation.

use super::linear::jacobian_of;
use crate::model::{Drillstring, ModelError};
use crate::scenario::{InitialKind, Scenario};
use crate::sim::{drive_for, start_state, Simulation};
use crate::solver::HybridSystem;
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct Eigenvalue {
    pub re: f64,
    pub im: f64,
    /// −re / |λ|.
    pub damping_ratio: f64,
}

/// An unstable mode: its eigenvalue and the magnitudes of its node speeds along the string
/// (largest 1), torsional and axial.
#[derive(Clone, Debug, Serialize)]
pub struct UnstableMode {
    pub eigenvalue: Eigenvalue,
    pub torsional_speed_shape: Vec<f64>,
    pub axial_speed_shape: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct StabilityReport {
    pub rotary_speed_rad_s: f64,
    pub wob_n: f64,
    pub stable: bool,
    /// Largest real part among the non-neutral eigenvalues (1/s).
    pub max_growth_rate: f64,
    /// Eigenvalues with |λ| below 1e-9 ‖J‖: the angle and depth integrators.
    pub neutral: usize,
    /// Every other eigenvalue, ascending in |im| (the upper half plane and real ones).
    pub eigenvalues: Vec<Eigenvalue>,
    pub unstable: Vec<UnstableMode>,
    pub node_depth_m: Vec<f64>,
}

/// The closed-loop Jacobian at steady drilling, and the model and state it was taken at.
pub fn linearise(
    s: &Scenario,
    rel_step: f64,
) -> Result<(faer::Mat<f64>, Drillstring, Vec<f64>), ModelError> {
    let mut s = s.clone();
    s.initial.state = InitialKind::Steady;
    let m = Drillstring::new(&s)?;
    let init = m.initial_state()?;
    let mut drive = drive_for(&m, &init).map_err(|e| {
        ModelError::Equilibrium(crate::model::equilibrium::EquilibriumError(e.to_string()))
    })?;
    // The law in force after a switch-on (the LQR of Fig. 11 from 40 s), not the
    // conventional drive before it; its angle reference starts at the table angle.
    drive.switch_on();
    let x = start_state(&m, &init, &drive);
    let jac = {
        let mut sim = Simulation::new(&m, drive, false)?;
        sim.set_profile(false);
        jacobian_of(&x, &m.nominal_scales(), rel_step, |x, dx| {
            sim.rhs(0.0, x, dx)
        })
    };
    Ok((jac, m, x))
}

pub fn stability(s: &Scenario) -> Result<StabilityReport, ModelError> {
    let (jac, m, _) = linearise(s, 1e-6)?;
    let n = m.n_states();
    // Similarity-scale by the states' nominal sizes, D⁻¹ J D: same eigenvalues, balanced
    // entries (momenta of 20 t nodes beside millimetre spring deflections otherwise span
    // fifteen decades).
    let d = m.nominal_scales();
    let jac = faer::Mat::<f64>::from_fn(n, n, |i, j| jac[(i, j)] * d[j] / d[i]);
    let norm = (0..n)
        .map(|j| (0..n).map(|i| jac[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let err = |e| {
        ModelError::Equilibrium(crate::model::equilibrium::EquilibriumError(format!(
            "eigen solver: {e:?}"
        )))
    };
    let eig = jac.eigen().map_err(err)?;
    let (vals, vecs) = (eig.S(), eig.U());
    let mut eigenvalues = vec![];
    let mut unstable = vec![];
    let mut neutral = 0;
    let mut growth = f64::NEG_INFINITY;
    let st = |e: usize| m.plan.state_index(e).unwrap();
    for k in 0..n {
        let l = vals[k];
        let mag = (l.re * l.re + l.im * l.im).sqrt();
        if mag <= 1e-9 * norm {
            neutral += 1;
            continue;
        }
        growth = growth.max(l.re);
        if l.im < 0.0 {
            continue; // its conjugate is listed
        }
        let ev = Eigenvalue {
            re: l.re,
            im: l.im,
            damping_ratio: -l.re / mag,
        };
        if l.re > 0.0 {
            let shape = |inertias: &[usize]| -> Vec<f64> {
                let v: Vec<f64> = inertias
                    .iter()
                    .map(|&e| {
                        let c = vecs[(st(e), k)];
                        // Back to momentum, then to speed.
                        (c.re * c.re + c.im * c.im).sqrt()
                            * d[st(e)]
                            * m.speed(&unit(n, st(e)), st(e))
                    })
                    .collect();
                let big = v.iter().copied().fold(0.0, f64::max).max(1e-300);
                v.iter().map(|x| x / big).collect()
            };
            unstable.push(UnstableMode {
                eigenvalue: ev.clone(),
                torsional_speed_shape: shape(&m.handles.torsional_inertia),
                axial_speed_shape: shape(&m.handles.axial_mass),
            });
        }
        eigenvalues.push(ev);
    }
    eigenvalues.sort_by(|a, b| a.im.total_cmp(&b.im));
    unstable.sort_by(|a, b| b.eigenvalue.re.total_cmp(&a.eigenvalue.re));
    let mut depth: Vec<f64> = m.segments.iter().map(|g| g.top_m).collect();
    depth.push(m.segments.last().map_or(0.0, |g| g.top_m + g.length_m));
    Ok(StabilityReport {
        rotary_speed_rad_s: s.operation.rotary_speed_rad_s,
        wob_n: s.operation.wob_n,
        stable: growth < 0.0,
        max_growth_rate: growth,
        neutral,
        eigenvalues,
        unstable,
        node_depth_m: depth,
    })
}

fn unit(n: usize, i: usize) -> Vec<f64> {
    let mut x = vec![0.0; n];
    x[i] = 1.0;
    x
}
