//! Linear stability of steady drilling: the finite-difference Jacobian's accuracy, the
//! Fig. 10 instability, and the prediction against time simulations on both sides of the
//! boundary.

use drillsim::analysis::stability::{linearise, stability};
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;

#[test]
fn finite_difference_jacobian_is_accurate() {
    let s = Scenario::default();
    let (j6, m, _) = linearise(&s, 1e-6).unwrap();
    let (j7, _, _) = linearise(&s, 1e-7).unwrap();
    let n = m.n_states();
    let d = m.nominal_scales();
    let mut diff: f64 = 0.0;
    let mut norm: f64 = 0.0;
    for i in 0..n {
        for k in 0..n {
            let (a, b) = (j6[(i, k)] * d[k] / d[i], j7[(i, k)] * d[k] / d[i]);
            diff = diff.max((a - b).abs());
            norm = norm.max(a.abs());
        }
    }
    assert!(
        diff <= 1e-6 * norm,
        "Jacobians at two step sizes differ by {diff:e} (norm {norm:e})"
    );
}

#[test]
fn fig10_steady_drilling_is_unstable_in_the_first_torsional_mode() {
    let r = stability(&Scenario::default()).unwrap();
    assert!(!r.stable);
    assert_eq!(
        r.unstable.len(),
        1,
        "{:?}",
        r.unstable.iter().map(|u| &u.eigenvalue).collect::<Vec<_>>()
    );
    let u = &r.unstable[0];
    // README.md: "λ = 0.135 ± 0.747i 1/s", each to half a unit of its last printed digit.
    assert!(
        (u.eigenvalue.re - 0.135).abs() <= 5e-4 && (u.eigenvalue.im - 0.747).abs() <= 5e-4,
        "{:?}",
        u.eigenvalue
    );
    // README.md and docs/solver.md: the eigenvalue of largest modulus is the bit on the rock
    // spring, −2422 ± 3895i 1/s.
    let fastest = r
        .eigenvalues
        .iter()
        .max_by(|a, b| a.re.hypot(a.im).total_cmp(&b.re.hypot(b.im)))
        .unwrap();
    assert!(
        (fastest.re + 2422.0).abs() <= 0.5 && (fastest.im - 3895.0).abs() <= 0.5,
        "{fastest:?}"
    );
    // The bit end moves most; the heavy top barely.
    assert!(u.torsional_speed_shape.last().unwrap() > &0.99 && u.torsional_speed_shape[0] < 0.05);
}

/// Range of the 2 s moving average of the bit speed in [t0, t1]: the slow torsional
/// oscillation without the fast forced response.
fn slow_amplitude(rows: &[[f64; drillsim::sim::NCOL]], t0: f64, t1: f64) -> f64 {
    let c = drillsim::sim::column("bit_speed_rad_s");
    let avg = |i: usize| {
        let (a, b) = (i.saturating_sub(100), (i + 100).min(rows.len() - 1));
        (a..=b).map(|k| rows[k][c]).sum::<f64>() / (b - a + 1) as f64
    };
    let v: Vec<f64> = (0..rows.len())
        .filter(|&i| rows[i][0] >= t0 && rows[i][0] <= t1)
        .map(avg)
        .collect();
    v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
}

#[test]
fn prediction_matches_simulation_on_both_sides_of_the_boundary() {
    // A flat rock (s₀ = 0) makes steady drilling an exact equilibrium of the model, so the
    // linearisation is the whole story; the boundary is near 44 rad/s (docs/analysis.md).
    for (omega, grows) in [(30.0, true), (60.0, false)] {
        let mut s = Scenario::default();
        s.rock.surface_amplitude_m = 0.0;
        s.operation.rotary_speed_rad_s = omega;
        s.simulation.duration_s = 200.0;
        let r = stability(&s).unwrap();
        assert_eq!(
            !r.stable, grows,
            "{omega} rad/s: growth rate {}",
            r.max_growth_rate
        );
        let m = Drillstring::new(&s).unwrap();
        let run = drillsim::sim::run(&m, |_| {}).unwrap();
        let (early, late) = (
            slow_amplitude(&run.rows, 20.0, 60.0),
            slow_amplitude(&run.rows, 160.0, 198.0),
        );
        if grows {
            assert!(
                late > 3.0 * early,
                "{omega} rad/s: predicted growth {}, simulated {early} → {late}",
                r.max_growth_rate
            );
        } else {
            assert!(
                late < 0.5 * early,
                "{omega} rad/s: predicted decay {}, simulated {early} → {late}",
                r.max_growth_rate
            );
        }
    }
}

#[test]
fn stability_takes_the_law_in_force_after_switch_on() {
    // Fig. 11 switches the LQR on at 40 s: steady drilling under it is the LQR's closed
    // loop (stable at 15 rad/s), not the conventional drive's (unstable, Fig. 10).
    let path = format!(
        "{}/scenarios/fig11.toml",
        concat!(env!("CARGO_MANIFEST_DIR"), "/../..")
    );
    let fig11 = drillsim::scenario::Scenario::from_file(std::path::Path::new(&path)).unwrap();
    let later = drillsim::analysis::stability::stability(&fig11).unwrap();
    let mut from_start = fig11.clone();
    from_start.set("drive.switch_on_s=0").unwrap();
    let now = drillsim::analysis::stability::stability(&from_start).unwrap();
    assert!(later.stable, "{}", later.max_growth_rate);
    assert!((later.max_growth_rate - now.max_growth_rate).abs() < 1e-9);
    let fig10 =
        drillsim::analysis::stability::stability(&drillsim::scenario::Scenario::default()).unwrap();
    assert!(!fig10.stable);
}

#[test]
fn the_jacobian_holds_the_chain_parameters_exactly() {
    // An independent derivative: for each torsional spring of stiffness k between nodes of
    // inertias J_a (above) and J_b (below), dq/dt = p_a/J_a − p_b/J_b and the spring pushes
    // the two nodes by ∓k q, so the Jacobian holds ±1/J_a, ∓1/J_b and ∓k, ±k exactly,
    // whatever the finite-difference step.
    use drillsim::bondgraph::{CLaw, Kind};
    let (jac, m, _) = linearise(&Scenario::default(), 1e-6).unwrap();
    let g = m.graph();
    let h = m.handles();
    let st = |e| m.plan().state_index(e).unwrap();
    let inertia = |e: drillsim::bondgraph::ElemId| match g.elements[e].kind {
        Kind::I { inertia } => inertia,
        _ => unreachable!(),
    };
    let mut checked = 0;
    for (i, &c) in h.torsional_spring.iter().enumerate() {
        let k = match g.elements[c].kind {
            Kind::C(CLaw::Linear { stiffness }) => stiffness,
            _ => unreachable!(),
        };
        let (a, b) = (h.torsional_inertia[i], h.torsional_inertia[i + 1]);
        let (q, pa, pb) = (st(c), st(a), st(b));
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-6 * want.abs();
        assert!(
            close(jac[(q, pa)].abs(), 1.0 / inertia(a)),
            "spring {i}: ∂q̇/∂p_a = {}",
            jac[(q, pa)]
        );
        assert!(
            close(jac[(q, pb)].abs(), 1.0 / inertia(b)),
            "spring {i}: ∂q̇/∂p_b = {}",
            jac[(q, pb)]
        );
        assert!(jac[(q, pa)] * jac[(q, pb)] < 0.0);
        assert!(
            close(jac[(pa, q)].abs(), k),
            "spring {i}: ∂ṗ_a/∂q = {} against k = {k}",
            jac[(pa, q)]
        );
        assert!(
            close(jac[(pb, q)].abs(), k),
            "spring {i}: ∂ṗ_b/∂q = {} against k = {k}",
            jac[(pb, q)]
        );
        assert!(jac[(pa, q)] * jac[(pb, q)] < 0.0);
        checked += 1;
    }
    assert_eq!(checked, m.segments().len());
    // The top node's inertia is the derived one (kelly + table + n² rotor).
    assert_eq!(inertia(h.torsional_inertia[0]), m.top_inertia());
}

/// The sparse path (shift-invert Arnoldi on the banded Jacobian) against the dense one at
/// 1/100/100 (815 states): every eigenvalue it reports is one of the dense path's to 1e-8,
/// the rightmost ones are all among them, and the verdict is the same.
#[test]
fn sparse_spectrum_agrees_with_the_dense_one() {
    use drillsim::analysis::stability::{stability_with, SpectrumPath};
    let mut s = Scenario::default();
    s.string.pipe.segments = 100;
    s.string.collar.segments = 100;
    let dense = stability_with(&s, SpectrumPath::Dense).unwrap();
    let sparse = stability_with(&s, SpectrumPath::Sparse).unwrap();
    assert!(
        sparse.eigenvalues.len() >= 20,
        "{}",
        sparse.eigenvalue_search
    );
    let near = |re: f64, im: f64| {
        dense
            .eigenvalues
            .iter()
            .map(|e| ((e.re - re).powi(2) + (e.im - im).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min)
    };
    for e in &sparse.eigenvalues {
        let mag = (e.re * e.re + e.im * e.im).sqrt();
        let d = near(e.re, e.im);
        assert!(
            d <= 1e-8 * mag.max(1.0),
            "λ = {} + {}i: nearest dense one {d:e} away",
            e.re,
            e.im
        );
    }
    // The ten rightmost of the dense spectrum are found.
    let mut right: Vec<_> = dense.eigenvalues.iter().collect();
    right.sort_by(|a, b| b.re.total_cmp(&a.re));
    for e in right.iter().take(10) {
        let found = sparse.eigenvalues.iter().any(|f| {
            ((f.re - e.re).powi(2) + (f.im - e.im).powi(2)).sqrt()
                <= 1e-8 * (e.re.hypot(e.im)).max(1.0)
        });
        assert!(
            found,
            "rightmost λ = {} + {}i missing from the sparse set",
            e.re, e.im
        );
    }
    assert_eq!(dense.stable, sparse.stable);
    assert!(
        (dense.max_growth_rate - sparse.max_growth_rate).abs()
            <= 1e-8 * dense.max_growth_rate.abs().max(1.0)
    );
    assert_eq!(dense.unstable.len(), sparse.unstable.len());
    for (a, b) in dense.unstable.iter().zip(&sparse.unstable) {
        for (x, y) in a.torsional_speed_shape.iter().zip(&b.torsional_speed_shape) {
            assert!((x - y).abs() < 1e-6, "torsional shape {x} vs {y}");
        }
    }
}
