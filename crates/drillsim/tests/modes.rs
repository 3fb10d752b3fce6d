//! Natural frequencies: the discrete chain's exact dispersion, convergence to the continuous
//! rod, and the paper's Sec. V frequencies for the Table C1 string.

use drillsim::analysis::linear::{jacobian, sparse_jacobian, SparseJacobian};
use drillsim::analysis::modes::{chain_modes, chain_modes_with, modes, modes_with, EigenPath};
use drillsim::bondgraph::{Graph, NoLaw, Plan};
use drillsim::scenario::Scenario;
use std::f64::consts::PI;

#[test]
fn uniform_fixed_free_chain_matches_the_discrete_dispersion() {
    // N masses m; spring k to the wall above the first, between neighbours; last mass free.
    let (n, m, k) = (12, 3.0, 50.0);
    let mut g: Graph<NoLaw> = Graph::new();
    let nodes: Vec<_> = (0..n).map(|i| g.one(format!("n{i}"))).collect();
    let masses: Vec<_> = (0..n)
        .map(|i| {
            let e = g.inertia(format!("m{i}"), m);
            g.bond(nodes[i], e);
            e
        })
        .collect();
    let wall = g.spring("wall spring", k);
    g.bond(nodes[0], wall);
    let mut springs = vec![wall];
    for i in 0..n - 1 {
        let z = g.zero(format!("z{i}"));
        g.bond(nodes[i], z);
        g.bond(z, nodes[i + 1]);
        let c = g.spring(format!("k{i}"), k);
        g.bond(z, c);
        springs.push(c);
    }
    let plan = Plan::compile(&g).unwrap();
    let x = vec![0.0; plan.n_states()];
    let jac = jacobian(&plan, 0.0, &x, &[], &vec![1.0; plan.n_states()]);
    let p: Vec<usize> = masses
        .iter()
        .map(|&e| plan.state_index(e).unwrap())
        .collect();
    let q: Vec<usize> = springs
        .iter()
        .map(|&e| plan.state_index(e).unwrap())
        .collect();
    // The sparse Jacobian holds the dense one's entries, and both eigensolvers give the
    // discrete dispersion.
    let sparse = sparse_jacobian(&plan, 0.0, &x, &[], &vec![1.0; plan.n_states()]);
    for i in 0..plan.n_states() {
        for j in 0..plan.n_states() {
            assert_eq!(sparse.get(i, j), jac[(i, j)], "entry ({i}, {j})");
        }
    }
    let jac = SparseJacobian::from_dense(&jac);
    let (modes, _) = chain_modes(&jac, &p, &vec![m; n], &q, 0).unwrap();
    let (tri, _) = chain_modes_with(&jac, &p, &vec![m; n], &q, 0, EigenPath::Tridiagonal).unwrap();
    for j in 1..=n {
        let exact =
            2.0 * (k / m).sqrt() * ((2 * j - 1) as f64 * PI / (2.0 * (2 * n + 1) as f64)).sin();
        assert!(
            (tri.omega_rad_s[j - 1] - exact).abs() <= 1e-12 * exact.max(1.0),
            "bisection, mode {j}: {} vs {exact}",
            tri.omega_rad_s[j - 1]
        );
    }
    for j in 1..=n {
        let exact =
            2.0 * (k / m).sqrt() * ((2 * j - 1) as f64 * PI / (2.0 * (2 * n + 1) as f64)).sin();
        let got = modes.omega_rad_s[j - 1];
        assert!(
            (got - exact).abs() <= 1e-12 * exact.max(1.0),
            "mode {j}: {got} vs {exact}"
        );
    }
}

/// A uniform pipe string with negligible table and bit inertia: a free–free torsional rod.
fn uniform_rod(refine: u32) -> Scenario {
    let mut s = Scenario::default();
    s.string.depth_m = 2200.0;
    s.string.kelly.length_m = 20.0;
    for (od, id) in [
        (
            &mut s.string.kelly.outer_diameter_m,
            &mut s.string.kelly.inner_diameter_m,
        ),
        (
            &mut s.string.collar.outer_diameter_m,
            &mut s.string.collar.inner_diameter_m,
        ),
    ] {
        *od = 0.101;
        *id = 0.0848;
    }
    s.string.kelly.segments = refine;
    s.string.pipe.segments = 100 * refine;
    s.string.collar.segments = 10 * refine;
    s.motor.table_inertia_kg_m2 = 1e-6;
    s.motor.rotor_inertia_kg_m2 = 0.0;
    s.bit.polar_inertia_kg_m2 = 1e-6;
    s
}

#[test]
fn torsional_modes_converge_to_the_continuous_rod() {
    let c = (80e9f64 / 7800.0).sqrt();
    let length = 2220.0;
    let mut errors = vec![];
    for refine in [1, 2, 4] {
        let r = modes(&uniform_rod(refine)).unwrap();
        let err: Vec<f64> = (1..=3)
            .map(|j| {
                let exact = j as f64 * PI * c / length;
                (r.torsional.omega_rad_s[j - 1] - exact).abs() / exact
            })
            .collect();
        errors.push(err);
    }
    for j in 0..3 {
        // Second order in the segment length: each halving cuts the error about fourfold.
        assert!(
            errors[1][j] < errors[0][j] / 3.5 && errors[2][j] < errors[1][j] / 3.5,
            "mode {}: {:?}",
            j + 1,
            errors
        );
    }
    assert!(errors[2][0] < 1e-5, "{errors:?}");
}

const PAPER: [(&str, [f64; 8]); 3] = [
    (
        "axial off bottom",
        [2.3, 8.7, 15.7, 20.9, 25.7, 32.7, 40.0, 47.3],
    ),
    ("torsional", [1.2, 5.3, 10.1, 14.9, 19.8, 24.4, 28.9, 33.3]),
    (
        "axial on bottom",
        [7.7, 15.1, 20.5, 25.1, 31.8, 37.9, 42.1, 48.0],
    ),
];

fn table_c1(preset: &str) -> [Vec<f64>; 3] {
    let mut s = Scenario::from_file(
        &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .join("scenarios/table-c1.toml"),
    )
    .unwrap();
    s.apply_preset(preset).unwrap();
    let r = modes(&s).unwrap();
    [
        r.axial_off_bottom.omega_rad_s,
        r.torsional.omega_rad_s,
        r.axial_on_bottom.omega_rad_s,
    ]
}

#[test]
fn paper_frequencies_preset_reproduces_all_24_frequencies() {
    let got = table_c1("paper-frequencies");
    for ((name, paper), got) in PAPER.iter().zip(&got) {
        for k in 0..8 {
            let rel = (got[k] - paper[k]).abs() / paper[k];
            assert!(
                rel < 0.015,
                "{name} mode {}: {:.3} vs paper {} ({:.1} %)",
                k + 1,
                got[k],
                paper[k],
                100.0 * rel
            );
        }
    }
}

#[test]
fn paper_text_preset_reproduces_the_first_four() {
    let got = table_c1("paper-text");
    for ((name, paper), got) in PAPER.iter().zip(&got) {
        for k in 0..4 {
            let rel = (got[k] - paper[k]).abs() / paper[k];
            assert!(
                rel < 0.04,
                "{name} mode {}: {:.3} vs paper {} ({:.1} %)",
                k + 1,
                got[k],
                paper[k],
                100.0 * rel
            );
        }
        // Modes 5–8 fall low: the 10-segment pipe's dispersion (docs/analysis.md).
        assert!(got[7] < paper[7]);
    }
}

/// The bisection path against the dense one on a long string (1/150/150, 302 nodes per
/// chain): every frequency to 1e-10 of the largest, and the shapes of the lowest modes.
#[test]
fn long_string_bisection_agrees_with_the_dense_solver() {
    let mut s = Scenario::default();
    s.string.pipe.segments = 150;
    s.string.collar.segments = 150;
    let dense = modes_with(&s, EigenPath::Dense).unwrap();
    let tri = modes_with(&s, EigenPath::Tridiagonal).unwrap();
    for (a, b, what) in [
        (&dense.torsional, &tri.torsional, "torsional"),
        (
            &dense.axial_off_bottom,
            &tri.axial_off_bottom,
            "axial off bottom",
        ),
        (
            &dense.axial_on_bottom,
            &tri.axial_on_bottom,
            "axial on bottom",
        ),
    ] {
        let top = a.omega_rad_s.last().copied().unwrap();
        let mut worst_rel: f64 = 0.0;
        for (k, (x, y)) in a.omega_rad_s.iter().zip(&b.omega_rad_s).enumerate() {
            assert!((x - y).abs() <= 1e-10 * top, "{what} mode {k}: {x} vs {y}");
            worst_rel = worst_rel.max((x - y).abs() / x);
        }
        assert!(
            worst_rel < 1e-8,
            "{what}: worst relative difference {worst_rel:e}"
        );
        for k in 0..5 {
            let d = a.shapes[k]
                .iter()
                .zip(&b.shapes[k])
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(d < 1e-8, "{what} shape {k}: differs by {d:e}");
        }
    }
}
