//! The Riccati solver and the LQR design against closed forms, random systems, and
//! reference solutions of an independent solver (SciPy; scripts/care_reference.py).

mod common;

use common::Rng;
use drillsim::controllers::lqr::{design, reduced_params, state_space, Weights};
use drillsim::linalg::care::{lqr_gain, solve, CareError};
use drillsim::scenario::Scenario;
use faer::Mat;

/// The validated parameters of a test scenario.
fn params(s: &drillsim::scenario::Scenario) -> drillsim::model::Params {
    drillsim::model::Params::new(s.clone()).expect("a valid scenario")
}

fn mat(v: &serde_json::Value) -> Mat<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn max_rel_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut scale: f64 = 0.0;
    let mut diff: f64 = 0.0;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            scale = scale.max(b[(i, j)].abs());
            diff = diff.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    diff / scale
}

#[test]
fn scalar_riccati_closed_form() {
    // 2 a x − b² x² / r + q = 0  →  x = r (a + √(a² + b² q / r)) / b².
    for (a, b, q, r) in [
        (1.0, 1.0, 1.0, 1.0),
        (-2.0, 0.5, 3.0, 0.1),
        (0.0, 2.0, 5.0, 7.0),
        (10.0, 1e-2, 1e-3, 1e2),
    ] {
        let m = |v: f64| Mat::<f64>::from_fn(1, 1, |_, _| v);
        let sol = solve(&m(a), &m(b), &m(q), &m(r)).unwrap();
        let exact = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!(
            (sol.x[(0, 0)] - exact).abs() <= 1e-12 * exact.abs(),
            "({a}, {b}, {q}, {r}): {} vs {exact}",
            sol.x[(0, 0)]
        );
    }
}

#[test]
fn agrees_with_the_independent_reference_solver() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/care_reference.json"
    ))
    .unwrap();
    let data: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = data["cases"].as_array().unwrap();
    assert!(cases.len() >= 7);
    for c in cases {
        let (a, b, q, r) = (mat(&c["a"]), mat(&c["b"]), mat(&c["q"]), mat(&c["r"]));
        let sol = solve(&a, &b, &q, &r).unwrap();
        let x_ref = mat(&c["x"]);
        let k_ref = mat(&c["k"]);
        let k = lqr_gain(&b, &r, &sol.x).unwrap();
        assert!(
            max_rel_diff(&sol.x, &x_ref) < 1e-8,
            "{}: X differs by {:e}",
            c["name"],
            max_rel_diff(&sol.x, &x_ref)
        );
        assert!(max_rel_diff(&k, &k_ref) < 1e-8, "{}: K differs", c["name"]);
    }
    // The reduced model derived twice (Rust from the segments, Python from Table C1) agrees.
    for (c, depth) in cases[..2].iter().zip([2200.0, 4200.0]) {
        let mut s = Scenario::default();
        s.string.depth_m = depth;
        let (a, b) = state_space(&params(&s), &reduced_params(&params(&s)));
        assert!(
            max_rel_diff(&a, &mat(&c["a"])) < 1e-12,
            "reduced A at {depth} m"
        );
        assert!(max_rel_diff(&b, &mat(&c["b"])) < 1e-12);
    }
}

#[test]
fn random_stabilisable_systems() {
    let mut rng = Rng(99);
    for trial in 0..40 {
        let n = 2 + trial % 9;
        // At least n/2 inputs keeps X moderate, so the residual's round-off floor
        // (about ε‖XGX‖) stays below 1e-9‖Q‖; single-input systems are in the reference set.
        let m = (n / 2).max(1) + trial % 2;
        let a = Mat::<f64>::from_fn(n, n, |_, _| rng.next());
        let b = Mat::<f64>::from_fn(n, m, |_, _| rng.next());
        let c = Mat::<f64>::from_fn(n, n, |_, _| rng.next());
        let q = &c * c.transpose() + Mat::<f64>::identity(n, n) * 0.01;
        let r = Mat::<f64>::identity(m, m) * (1.0 + rng.next().abs());
        let sol = solve(&a, &b, &q, &r).unwrap_or_else(|e| panic!("trial {trial}: {e}"));
        assert!(
            sol.relative_residual <= 1e-12,
            "trial {trial}: relative residual {:e}",
            sol.relative_residual
        );
        assert!(
            sol.residual_over_q <= 1e-9,
            "trial {trial}: residual {:e}",
            sol.residual_over_q
        );
        assert!(sol.max_closed_loop_real < 0.0);
        // X symmetric positive definite.
        for i in 0..n {
            for j in 0..n {
                assert!(
                    (sol.x[(i, j)] - sol.x[(j, i)]).abs() <= 1e-12 * sol.x[(i, i)].abs().max(1.0)
                );
            }
        }
        let eig = sol.x.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        assert!(
            eig.iter().all(|&l| l > 0.0),
            "trial {trial}: X not positive definite: {eig:?}"
        );
    }
}

#[test]
fn an_unstable_uncontrollable_mode_is_an_error() {
    let a = Mat::<f64>::from_fn(2, 2, |i, j| if i == j { [1.0, -1.0][i] } else { 0.0 });
    let b = Mat::<f64>::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
    let q = Mat::<f64>::identity(2, 2);
    let r = Mat::<f64>::identity(1, 1);
    let err = solve(&a, &b, &q, &r).unwrap_err();
    assert!(
        matches!(
            err,
            CareError::Check(_) | CareError::NoStabilisingSolution | CareError::NoConvergence(_)
        ),
        "{err}"
    );
}

#[test]
fn the_readme_gains_hold_to_their_printed_digits() {
    // README.md: "at 4200 m K = [0.02645, 4.5883, 0.9626, 22.591, 11.795]", each to half a
    // unit of its last printed digit.
    let d = design(&params(&Scenario::default()), &Weights::default()).unwrap();
    let printed = [
        (0.02645, 5e-6),
        (4.5883, 5e-5),
        (0.9626, 5e-5),
        (22.591, 5e-4),
        (11.795, 5e-4),
    ];
    for (k, (got, (want, half_unit))) in d.gains.iter().zip(printed).enumerate() {
        assert!(
            (got - want).abs() <= half_unit,
            "K{}: {got}, README says {want}",
            k + 1
        );
    }
}

#[test]
fn paper_gains_at_4200_and_2200_m() {
    let w = Weights::default();
    for (depth, reference) in [
        (4200.0, [0.0265, 4.588, 0.963, 22.59, 11.80]),
        (2200.0, [0.0278, 4.588, 1.500, 34.23, 10.48]),
    ] {
        let mut s = Scenario::default();
        s.string.depth_m = depth;
        let d = design(&params(&s), &w).unwrap();
        for (k, (got, want)) in d.gains.iter().zip(reference).enumerate() {
            assert!(
                (got - want).abs() <= 0.005 * want,
                "{depth} m, K{}: {got} vs {want}",
                k + 1
            );
        }
        // K₂ = √(q₂ / r) at every depth.
        assert!((d.gains[1] - (20000.0f64 / 950.0).sqrt()).abs() < 1e-9);
        assert!(d.closed_loop_poles.iter().all(|p| p[0] < 0.0));
        // The closed-loop poles are eig(A − B K) of the reduced model.
        let (a, b) = state_space(&params(&s), &d.params);
        let k = Mat::<f64>::from_fn(1, 5, |_, j| d.gains[j]);
        let mut e: Vec<[f64; 2]> = (&a - &b * &k)
            .eigenvalues()
            .unwrap()
            .iter()
            .map(|c| [c.re, c.im])
            .collect();
        e.sort_by(|x, y| x[0].total_cmp(&y[0]).then(x[1].total_cmp(&y[1])));
        for (p, q) in e.iter().zip(&d.closed_loop_poles) {
            assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
        }
    }
}
