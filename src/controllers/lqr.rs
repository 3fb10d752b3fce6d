//! LQR design on the reduced torsional model of Sec. III (Eqs. 11–20, SPEC §5).

use crate::linalg::care::{self, CareError};
use crate::model::geometry::{segments, SectionKind};
use crate::scenario::Scenario;
use faer::Mat;
use serde::Serialize;

/// Parameters of the reduced model, derived from the full string.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ReducedParams {
    /// Top inertia J_k + J_rt + n² J_m (kg m²).
    pub top_inertia: f64,
    /// Series torsional stiffness of kelly, pipe and collars (N m/rad).
    pub stiffness: f64,
    /// Collar + bit inertia plus one third of the pipe inertia (kg m²).
    pub bottom_inertia: f64,
    /// Sum of the B4 mud coefficients of pipe and collars (N m s/rad).
    pub mud_damping: f64,
}

/// Weights of Eq. 15: Q = diag(q), r.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Weights {
    pub q: [f64; 5],
    pub r: f64,
}

impl Default for Weights {
    /// The paper's Eqs. 19–20.
    fn default() -> Self {
        Weights {
            q: [1.0, 20000.0, 1.0, 80000.0, 950000.0],
            r: 950.0,
        }
    }
}

/// A design: gains K₁…K₅ of V_c = V_ref − K (x − x_d) and the closed-loop poles.
#[derive(Clone, Debug, Serialize)]
pub struct Design {
    pub depth_m: f64,
    pub gains: [f64; 5],
    /// [re, im] of eig(A − B K), sorted by real part.
    pub closed_loop_poles: Vec<[f64; 2]>,
    pub params: ReducedParams,
    pub care_relative_residual: f64,
}

pub fn reduced_params(s: &Scenario) -> ReducedParams {
    let segs = segments(s);
    let m = &s.motor;
    let top_inertia = segs
        .iter()
        .filter(|g| g.section == SectionKind::Kelly)
        .map(|g| g.inertia_kg_m2)
        .sum::<f64>()
        + m.table_inertia_kg_m2
        + m.gear_ratio * m.gear_ratio * m.rotor_inertia_kg_m2;
    let flex: f64 = segs
        .iter()
        .map(|g| 1.0 / g.torsional_stiffness_n_m_rad)
        .sum();
    let pipe: f64 = segs
        .iter()
        .filter(|g| g.section == SectionKind::Pipe)
        .map(|g| g.inertia_kg_m2)
        .sum();
    let collar: f64 = segs
        .iter()
        .filter(|g| g.section == SectionKind::Collar)
        .map(|g| g.inertia_kg_m2)
        .sum();
    ReducedParams {
        top_inertia,
        stiffness: 1.0 / flex,
        bottom_inertia: collar + s.bit.inertia() + pipe / 3.0,
        mud_damping: segs.iter().map(|g| g.mud_torque).sum(),
    }
}

/// A and B of Eqs. 12 and 14, states X = [I, φ_rt, φ̇_rt, φ_rt − φ_b, φ̇_b], input V_c.
pub fn state_space(s: &Scenario, p: &ReducedParams) -> (Mat<f64>, Mat<f64>) {
    let m = &s.motor;
    let (l, r, nk) = (
        m.inductance_h,
        m.resistance_ohm,
        m.gear_ratio * m.torque_constant_n_m_a,
    );
    let jt = p.top_inertia;
    let rows = [
        [-r / l, 0.0, -nk / l, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0],
        [
            nk / jt,
            0.0,
            -m.table_damping_n_m_s / jt,
            -p.stiffness / jt,
            0.0,
        ],
        [0.0, 0.0, 1.0, 0.0, -1.0],
        [
            0.0,
            0.0,
            0.0,
            p.stiffness / p.bottom_inertia,
            -p.mud_damping / p.bottom_inertia,
        ],
    ];
    let a = Mat::<f64>::from_fn(5, 5, |i, j| rows[i][j]);
    let b = Mat::<f64>::from_fn(5, 1, |i, _| if i == 0 { 1.0 / l } else { 0.0 });
    (a, b)
}

/// LQR gains for the scenario's string (Eqs. 17–18).
pub fn design(s: &Scenario, w: &Weights) -> Result<Design, CareError> {
    let p = reduced_params(s);
    let (a, b) = state_space(s, &p);
    let q = Mat::<f64>::from_fn(5, 5, |i, j| if i == j { w.q[i] } else { 0.0 });
    let r = Mat::<f64>::from_fn(1, 1, |_, _| w.r);
    let sol = care::solve(&a, &b, &q, &r)?;
    let k = care::lqr_gain(&b, &r, &sol.x)?;
    let closed = &a - &b * &k;
    let mut poles: Vec<[f64; 2]> = closed
        .eigenvalues()
        .map_err(|e| CareError::Check(format!("{e:?}")))?
        .iter()
        .map(|c| [c.re, c.im])
        .collect();
    poles.sort_by(|x, y| x[0].total_cmp(&y[0]).then(x[1].total_cmp(&y[1])));
    Ok(Design {
        depth_m: s.string.depth_m,
        gains: [k[(0, 0)], k[(0, 1)], k[(0, 2)], k[(0, 3)], k[(0, 4)]],
        closed_loop_poles: poles,
        params: p,
        care_relative_residual: sol.relative_residual,
    })
}
