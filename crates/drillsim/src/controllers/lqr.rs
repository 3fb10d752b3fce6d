//! LQR design on the reduced torsional model of Sec. III (Eqs. 11–20, SPEC §5).

use crate::linalg::care::{self, CareError};
use crate::model::geometry::SectionKind;
use crate::model::Params;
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
    /// Diagonal of the state weight Q, on [I, φ_rt, φ̇_rt, φ_rt − φ_b, φ̇_b].
    pub q: [f64; 5],
    /// The input weight R on the voltage.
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
    /// The string depth the gains are designed for (m).
    pub depth_m: f64,
    /// K₁…K₅ of Eq. 16.
    pub gains: [f64; 5],
    /// [re, im] of eig(A − B K), sorted by real part.
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// The reduced model's parameters.
    pub params: ReducedParams,
    /// The Riccati solution's relative residual.
    pub care_relative_residual: f64,
}

/// The reduced model of Sec. III (Eqs. 11–15) of a validated string.
pub fn reduced_params(s: &Params) -> ReducedParams {
    let segs = s.segments();
    let top_inertia = s.surface_inertia_kg_m2();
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
        bottom_inertia: collar + s.bit().inertia() + pipe / 3.0,
        mud_damping: segs.iter().map(|g| g.mud_torque).sum(),
    }
}

/// A and B of Eqs. 12 and 14, states X = [I, φ_rt, φ̇_rt, φ_rt − φ_b, φ̇_b], input V_c.
pub fn state_space(s: &Params, p: &ReducedParams) -> (Mat<f64>, Mat<f64>) {
    let m = s.motor();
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
pub fn design(s: &Params, w: &Weights) -> Result<Design, CareError> {
    let p = reduced_params(s);
    let (a, b) = state_space(s, &p);
    let (k, poles, residual) = solve(&a, &b, &w.q, w.r)?;
    Ok(Design {
        depth_m: s.string().depth_m,
        gains: [k[0], k[1], k[2], k[3], k[4]],
        closed_loop_poles: poles,
        params: p,
        care_relative_residual: residual,
    })
}

/// The LQR of (a, b) with Q = diag(q), R = r: the gains, the closed-loop poles sorted by real
/// part, and the CARE's relative residual.
/// What [`solve`] gives: the gains, the sorted closed-loop poles, the CARE's relative residual.
type LqrSolution = (Vec<f64>, Vec<[f64; 2]>, f64);

fn solve(a: &Mat<f64>, b: &Mat<f64>, q: &[f64], r: f64) -> Result<LqrSolution, CareError> {
    let n = q.len();
    let q = Mat::<f64>::from_fn(n, n, |i, j| if i == j { q[i] } else { 0.0 });
    let r = Mat::<f64>::from_fn(1, 1, |_, _| r);
    let sol = care::solve(a, b, &q, &r)?;
    let k = care::lqr_gain(b, &r, &sol.x)?;
    let closed = a - b * &k;
    let mut poles: Vec<[f64; 2]> = closed
        .eigenvalues()
        .map_err(|e| CareError::Check(format!("{e:?}")))?
        .iter()
        .map(|c| [c.re, c.im])
        .collect();
    poles.sort_by(|x, y| x[0].total_cmp(&y[0]).then(x[1].total_cmp(&y[1])));
    Ok((
        (0..n).map(|i| k[(0, i)]).collect(),
        poles,
        sol.relative_residual,
    ))
}

/// The two-mode reduced model (beyond the paper; docs/controllers.md): the pipe's middle
/// as a third inertia between the top and the bottom, so that the design sees the string's
/// second torsional mode, which the one-mode LQR leaves with ζ ≈ 0.004 on the full string.
/// Lumping: the pipe in two halves, each half's inertia split between its ends — the
/// middle node takes J_p / 2, the bottom J_p / 4 (the top's J_p / 4 is left out, as the
/// paper's one-mode model leaves the pipe out of the top); the springs are the kelly and
/// the upper half of the pipe in series (k₁), and the lower half and the collars (k₂); the
/// mud damping of the upper half on the middle node, the rest on the bottom.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct TwoModeParams {
    /// The surface body: kelly, table and geared rotor (kg m²).
    pub top_inertia: f64,
    /// The pipe's middle as one inertia (kg m²).
    pub middle_inertia: f64,
    /// Collars, bit and the lower pipe (kg m²).
    pub bottom_inertia: f64,
    /// Torsional stiffness from the table to the middle (N m/rad).
    pub upper_stiffness: f64,
    /// Torsional stiffness from the middle to the bit (N m/rad).
    pub lower_stiffness: f64,
    /// Mud damping on the middle inertia (N m s/rad).
    pub middle_damping: f64,
    /// Mud damping on the bottom inertia (N m s/rad).
    pub bottom_damping: f64,
}

/// The two-mode reduced model (the pipe's middle as a third inertia) of a validated string.
pub fn two_mode_params(s: &Params) -> TwoModeParams {
    let one = reduced_params(s);
    let segs = s.segments();
    let sum = |kind: SectionKind, f: &dyn Fn(&crate::model::geometry::Segment) -> f64| -> f64 {
        segs.iter().filter(|g| g.section == kind).map(f).sum()
    };
    let flex = |g: &crate::model::geometry::Segment| 1.0 / g.torsional_stiffness_n_m_rad;
    let pipe_flex = sum(SectionKind::Pipe, &flex);
    let pipe_inertia = sum(SectionKind::Pipe, &|g| g.inertia_kg_m2);
    let pipe_mud = sum(SectionKind::Pipe, &|g| g.mud_torque);
    let collar = sum(SectionKind::Collar, &|g| g.inertia_kg_m2);
    TwoModeParams {
        top_inertia: one.top_inertia,
        middle_inertia: pipe_inertia / 2.0,
        bottom_inertia: collar + s.bit().inertia() + pipe_inertia / 4.0,
        upper_stiffness: 1.0 / (sum(SectionKind::Kelly, &flex) + pipe_flex / 2.0),
        lower_stiffness: 1.0 / (pipe_flex / 2.0 + sum(SectionKind::Collar, &flex)),
        middle_damping: pipe_mud / 2.0,
        bottom_damping: one.mud_damping - pipe_mud / 2.0,
    }
}

/// A and B of the two-mode model: X = [I, φ_rt, φ̇_rt, φ_rt − φ_m, φ̇_m, φ_m − φ_b, φ̇_b],
/// input V_c (Eq. 12's motor, the chain extended by the middle node).
pub fn two_mode_state_space(s: &Params, p: &TwoModeParams) -> (Mat<f64>, Mat<f64>) {
    let m = s.motor();
    let (l, r, nk) = (
        m.inductance_h,
        m.resistance_ohm,
        m.gear_ratio * m.torque_constant_n_m_a,
    );
    let (jt, jm, jb) = (p.top_inertia, p.middle_inertia, p.bottom_inertia);
    let (k1, k2) = (p.upper_stiffness, p.lower_stiffness);
    let rows = [
        [-r / l, 0.0, -nk / l, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [
            nk / jt,
            0.0,
            -m.table_damping_n_m_s / jt,
            -k1 / jt,
            0.0,
            0.0,
            0.0,
        ],
        [0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0],
        [
            0.0,
            0.0,
            0.0,
            k1 / jm,
            -p.middle_damping / jm,
            -k2 / jm,
            0.0,
        ],
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, k2 / jb, -p.bottom_damping / jb],
    ];
    let a = Mat::<f64>::from_fn(7, 7, |i, j| rows[i][j]);
    let b = Mat::<f64>::from_fn(7, 1, |i, _| if i == 0 { 1.0 / l } else { 0.0 });
    (a, b)
}

/// The two-mode weights: the paper's on the motor and table, its twist and bit-speed weights
/// on each of the two twists and on both the middle and the bit speed.
pub const TWO_MODE_WEIGHTS: ([f64; 7], f64) = (
    [1.0, 20000.0, 1.0, 80000.0, 950000.0, 80000.0, 950000.0],
    950.0,
);

/// LQR gains K₁…K₇ on the two-mode model and the closed-loop poles.
pub fn two_mode_design(s: &Params) -> Result<(Vec<f64>, Vec<[f64; 2]>), CareError> {
    let p = two_mode_params(s);
    let (a, b) = two_mode_state_space(s, &p);
    let (q, r) = TWO_MODE_WEIGHTS;
    let (k, poles, _) = solve(&a, &b, &q, r)?;
    Ok((k, poles))
}
