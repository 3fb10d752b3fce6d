//! The bond-graph core against hand-derived state equations, causality errors, power
//! balance and energy conservation.

use drillsim::bondgraph::{
    CLaw, Graph, GraphError, Kind, Modulus, NoLaw, Plan, RLaw, Signal, Source,
};
use drillsim::solver::{integrate, Crossing, HybridSystem, Method, Options};

mod common;
use common::{check_power_balance, Rng};

/// A plan without events as a system for the integrator.
struct PlanSystem<'p> {
    plan: &'p Plan<NoLaw>,
    ws: drillsim::bondgraph::Workspace,
    energies: Vec<f64>,
}
impl HybridSystem for PlanSystem<'_> {
    fn dim(&self) -> usize {
        self.plan.n_states()
    }
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.plan.rhs(t, x, &[], &mut self.ws, dx);
    }
    fn n_events(&self) -> usize {
        0
    }
    fn crossing(&self, _: usize) -> Crossing {
        Crossing::Any
    }
    fn events(&mut self, _: f64, _: &[f64], _: &mut [f64], _: bool) {}
    fn handle_event(&mut self, _: usize, _: f64, _: &mut [f64]) {}
    fn output(&mut self, _t: f64, x: &[f64]) {
        self.energies.push(self.plan.stored_energy(x));
    }
}

#[test]
fn driven_mass_spring_damper_matches_hand_equations() {
    // Se(F) → 1 {I m, R b, C k}: ṗ = F − b p/m − k q, q̇ = p/m.
    let (f, m, b, k) = (3.0, 2.0, 0.5, 7.0);
    let mut g: Graph<NoLaw> = Graph::new();
    let j = g.one("node");
    let se = g.se("force", Source::Constant(f));
    g.bond(se, j);
    let i = g.inertia("mass", m);
    g.bond(j, i);
    let r = g.damper("damper", b);
    g.bond(j, r);
    let c = g.spring("spring", k);
    g.bond(j, c);
    let plan = Plan::compile(&g).unwrap();
    let (ip, iq) = (plan.state_index(i).unwrap(), plan.state_index(c).unwrap());
    let mut ws = plan.workspace();
    let mut rng = Rng(7);
    for _ in 0..20 {
        let mut x = vec![0.0; 2];
        x[ip] = rng.next() * 5.0;
        x[iq] = rng.next() * 5.0;
        let mut dx = vec![0.0; 2];
        plan.rhs(0.0, &x, &[], &mut ws, &mut dx);
        assert!((dx[ip] - (f - b * x[ip] / m - k * x[iq])).abs() < 1e-12);
        assert!((dx[iq] - x[ip] / m).abs() < 1e-12);
    }
}

#[test]
fn two_masses_through_a_zero_junction_spring() {
    // m1 —k— m2, both on 1-junctions, spring on the 0-junction between them.
    let mut g: Graph<NoLaw> = Graph::new();
    let (j1, j2, j0) = (g.one("n1"), g.one("n2"), g.zero("rel"));
    let i1 = g.inertia("m1", 1.5);
    let i2 = g.inertia("m2", 4.0);
    g.bond(j1, i1);
    g.bond(j2, i2);
    g.bond(j1, j0);
    g.bond(j0, j2);
    let c = g.spring("k", 10.0);
    g.bond(j0, c);
    let plan = Plan::compile(&g).unwrap();
    let ix = |e| plan.state_index(e).unwrap();
    let mut x = vec![0.0; 3];
    x[ix(i1)] = 0.3;
    x[ix(i2)] = -1.2;
    x[ix(c)] = 0.05;
    let mut dx = vec![0.0; 3];
    plan.rhs(0.0, &x, &[], &mut plan.workspace(), &mut dx);
    let (v1, v2) = (0.3 / 1.5, -1.2 / 4.0);
    assert!((dx[ix(c)] - (v1 - v2)).abs() < 1e-14);
    assert!((dx[ix(i1)] + 10.0 * 0.05).abs() < 1e-14);
    assert!((dx[ix(i2)] - 10.0 * 0.05).abs() < 1e-14);
}

#[test]
fn dc_motor_through_gyrator_and_transformer() {
    // Se(V) → 1 {L, R} → GY(K) → TF(n) → 1 {J, b}:
    // λ̇ = V − R λ/L − n K ω,   ṗ = n K λ/L − b ω.
    let (v, l, r, km, n, jm, b) = (100.0, 0.005, 0.01, 6.0, 7.2, 900.0, 400.0);
    let mut g: Graph<NoLaw> = Graph::new();
    let circuit = g.one("circuit");
    let se = g.se("V", Source::Scaled(1.0, Signal::External(0)));
    g.bond(se, circuit);
    let il = g.inertia("L", l);
    g.bond(circuit, il);
    let rr = g.damper("R", r);
    g.bond(circuit, rr);
    let gy = g.add("K", Kind::GY(Modulus::Constant(km)));
    g.bond(circuit, gy);
    let tf = g.add("n", Kind::TF(Modulus::Constant(n)));
    g.bond(gy, tf);
    let table = g.one("table");
    g.bond(tf, table);
    let ij = g.inertia("J", jm);
    g.bond(table, ij);
    let rb = g.damper("b", b);
    g.bond(table, rb);
    let plan = Plan::compile(&g).unwrap();
    let (a, p) = (plan.state_index(il).unwrap(), plan.state_index(ij).unwrap());
    let mut x = vec![0.0; 2];
    x[a] = 2.0; // flux → current 400 A
    x[p] = 900.0 * 1.3; // ω = 1.3
    let mut dx = vec![0.0; 2];
    plan.rhs(0.0, &x, &[v], &mut plan.workspace(), &mut dx);
    let (i, w) = (x[a] / l, x[p] / jm);
    assert!((dx[a] - (v - r * i - n * km * w)).abs() < 1e-9);
    assert!((dx[p] - (n * km * i - b * w)).abs() < 1e-9);
}

#[test]
fn rigidly_coupled_inertias_are_derivative_causality() {
    // A motor rotor inertia on the far side of a gearbox from the table inertia.
    let mut g: Graph<NoLaw> = Graph::new();
    let shaft = g.one("motor shaft");
    let rotor = g.inertia("rotor", 23.0);
    g.bond(shaft, rotor);
    let se = g.se("torque", Source::Constant(1.0));
    g.bond(se, shaft);
    let tf = g.add("gearbox", Kind::TF(Modulus::Constant(7.2)));
    g.bond(shaft, tf);
    let table = g.one("table");
    g.bond(tf, table);
    let ti = g.inertia("table inertia", 930.0);
    g.bond(table, ti);
    match Plan::compile(&g) {
        Err(GraphError::DerivativeCausality { element, .. }) => {
            assert_eq!(element, "table inertia")
        }
        other => panic!("expected derivative causality, got {other:?}"),
    }
}

#[test]
fn two_flow_sources_on_one_junction_conflict() {
    let mut g: Graph<NoLaw> = Graph::new();
    let j = g.one("node");
    let a = g.sf("belt A", Source::Constant(1.0));
    let b = g.sf("belt B", Source::Constant(2.0));
    g.bond(a, j);
    g.bond(b, j);
    let err = Plan::compile(&g).unwrap_err();
    assert!(matches!(err, GraphError::CausalConflict { .. }), "{err}");
    assert!(err.to_string().contains("'node'"), "{err}");
}

#[test]
fn resistor_network_without_storage_is_an_algebraic_loop() {
    let mut g: Graph<NoLaw> = Graph::new();
    let j1 = g.one("series");
    let se = g.se("V", Source::Constant(1.0));
    g.bond(se, j1);
    let r1 = g.damper("R1", 1.0);
    g.bond(j1, r1);
    let j0 = g.zero("parallel");
    g.bond(j1, j0);
    let r2 = g.damper("R2", 2.0);
    let r3 = g.damper("R3", 3.0);
    g.bond(j0, r2);
    g.bond(j0, r3);
    match Plan::compile(&g) {
        Err(GraphError::AlgebraicLoop { elements }) => {
            assert!(elements.contains("R1"), "{elements}")
        }
        other => panic!("expected an algebraic loop, got {other:?}"),
    }
}

#[test]
fn bad_parameters_and_ports_are_named() {
    let mut g: Graph<NoLaw> = Graph::new();
    let j = g.one("node");
    let i = g.inertia("heavy", -1.0);
    g.bond(j, i);
    let c = g.add("stiff", Kind::C(CLaw::Linear { stiffness: 1.0 }));
    g.bond(j, c);
    let err = Plan::compile(&g).unwrap_err();
    assert!(err.to_string().contains("heavy"), "{err}");
    let mut g: Graph<NoLaw> = Graph::new();
    let j = g.one("lonely junction");
    let i = g.inertia("m", 1.0);
    g.bond(j, i);
    let err = Plan::compile(&g).unwrap_err();
    assert!(
        matches!(err, GraphError::PortCount { ref element, .. } if element == "lonely junction"),
        "{err}"
    );
}

/// A chain of n masses and springs, fixed at the top by a spring to ground.
fn chain(n: usize, damping: f64) -> (Graph<NoLaw>, Vec<usize>) {
    let mut g: Graph<NoLaw> = Graph::new();
    let mut nodes = vec![];
    for i in 0..n {
        let j = g.one(format!("node {i}"));
        let m = g.inertia(format!("m{i}"), 1.0 + 0.1 * i as f64);
        g.bond(j, m);
        nodes.push(j);
    }
    let top = g.spring("top spring", 50.0);
    g.bond(nodes[0], top);
    for i in 0..n - 1 {
        let z = g.zero(format!("rel {i}"));
        g.bond(nodes[i], z);
        g.bond(z, nodes[i + 1]);
        let one = g.one(format!("comp {i}"));
        g.bond(z, one);
        let c = g.spring(format!("k{i}"), 40.0 + i as f64);
        g.bond(one, c);
        if damping > 0.0 {
            let r = g.damper(format!("c{i}"), damping);
            g.bond(one, r);
        }
    }
    (g, nodes)
}

/// The largest relative energy drift of the lossless 8-mass chain over `t_end`, and the
/// solver's work.
fn lossless_drift(method: Method, t_end: f64) -> (f64, drillsim::solver::Stats) {
    let (g, _) = chain(8, 0.0);
    let plan = Plan::compile(&g).unwrap();
    let mut x: Vec<f64> = (0..plan.n_states())
        .map(|i| 0.1 * ((i * 7 % 5) as f64 - 2.0))
        .collect();
    let e0 = plan.stored_energy(&x);
    let mut sys = PlanSystem {
        plan: &plan,
        ws: plan.workspace(),
        energies: vec![],
    };
    let opts = Options {
        method,
        rtol: 1e-10,
        atol: 1e-12,
        abs_scale: vec![1.0; plan.n_states()],
        h0: 1e-3,
        h_max: 0.1,
        max_steps: 10_000_000,
        output_interval: 1.0,
        switch_when_stiff: false,
    };
    let stats = integrate(&mut sys, 0.0, &mut x, t_end, &opts, |_| {}).unwrap();
    let drift = sys
        .energies
        .iter()
        .map(|e| (e - e0).abs() / e0)
        .fold(0.0, f64::max);
    (drift, stats)
}

#[test]
fn lossless_chain_keeps_its_energy() {
    let (drift, stats) = lossless_drift(Method::Dopri5, 2000.0);
    assert!(stats.steps > 100_000, "only {} steps", stats.steps);
    assert!(
        drift < 1e-6,
        "energy drift {drift:e} over {} steps",
        stats.steps
    );
}

/// The implicit method on the same chain: L-stable methods damp what they do not
/// resolve, so a drift at the tolerance's level shows it resolves the chain's modes.
#[test]
fn lossless_chain_keeps_its_energy_under_the_implicit_method() {
    let (drift, stats) = lossless_drift(Method::Ros34pw2, 200.0);
    assert!(
        drift < 1e-6,
        "energy drift {drift:e} over {} steps",
        stats.steps
    );
    // A chain: the band is narrow and one Jacobian serves (the system is linear).
    assert!(
        stats.bandwidth.0 <= 2 && stats.bandwidth.1 <= 2,
        "{:?}",
        stats.bandwidth
    );
    assert_eq!(stats.jacobians, 1);
}

#[test]
fn power_balance_of_a_damped_driven_chain() {
    let (mut g, nodes) = chain(5, 0.7);
    let se = g.se("push", Source::Constant(2.0));
    g.bond(se, nodes[4]);
    let drag = g.add("drag", Kind::R(RLaw::Quadratic(0.3)));
    g.bond(nodes[2], drag);
    let plan = Plan::compile(&g).unwrap();
    check_power_balance(&plan, &[], &[], 11);
}

#[test]
fn dot_output_has_every_element_and_bond() {
    let (g, _) = chain(3, 0.5);
    let plan = Plan::compile(&g).unwrap();
    let dot = drillsim::bondgraph::dot::to_dot(&g, &plan, "chain");
    assert!(dot.starts_with("digraph"));
    assert_eq!(dot.matches("dir=both").count(), g.bonds.len());
    for el in &g.elements {
        assert!(dot.contains(&el.name), "{} missing", el.name);
    }
    // Every bond has exactly one causal stroke ("tee").
    assert_eq!(dot.matches("tee").count(), g.bonds.len());
}

#[test]
fn a_workspace_or_probe_of_another_plan_is_refused() {
    // Two plans of different sizes: reading the small plan's workspace with the large plan's
    // rows would index past its atoms (the rows' reads are unchecked). Every entry checks the
    // plan's identity and panics with a message that names the mix-up, instead.
    let (small, _) = chain(1, 0.1);
    let (large, _) = chain(6, 0.1);
    let (small, large) = (
        Plan::compile(&small).unwrap(),
        Plan::compile(&large).unwrap(),
    );
    let mut ws_small = small.workspace();
    let probe_large = large.probe(Signal::Time);
    let message = |f: Box<dyn FnOnce() + std::panic::UnwindSafe>| -> String {
        let e = std::panic::catch_unwind(f).expect_err("a mismatch must panic");
        e.downcast_ref::<String>().cloned().unwrap_or_default()
    };
    let x = vec![0.0; large.n_states()];
    let mut dx = vec![0.0; large.n_states()];
    let ws = ws_small.clone();
    let l = large.clone();
    let m = message(Box::new(move || l.derivatives(&ws, &mut dx)));
    assert!(m.contains("workspace of plan"), "{m}");
    let ws = ws_small.clone();
    let l = large.clone();
    let m = message(Box::new(move || {
        let mut ws = ws;
        l.evaluate(0.0, &x, &[], &mut ws)
    }));
    assert!(m.contains("workspace of plan"), "{m}");
    let s = small.clone();
    small.evaluate(0.0, &vec![0.0; small.n_states()], &[], &mut ws_small);
    let m = message(Box::new(move || {
        s.read(probe_large, &ws_small);
    }));
    assert!(m.contains("probe of plan"), "{m}");
    // A clone is the same plan: its workspace fits.
    let copy = large.clone();
    let mut ws = copy.workspace();
    large.evaluate(0.0, &vec![0.0; large.n_states()], &[], &mut ws);
    assert_eq!(large.read(probe_large, &ws), 0.0);
}

/// Laws for the test of a law of two outputs: `Pair` gives (s₀ s₁, s₀ + s₁), `Gain(c)`
/// gives c s₀.
#[derive(Clone, Debug)]
enum PairLaw {
    Pair,
    Gain(f64),
}
impl drillsim::bondgraph::Law for PairLaw {
    fn eval(&self, _input: f64, s: &[f64]) -> f64 {
        match self {
            PairLaw::Gain(c) => c * s[0],
            PairLaw::Pair => unreachable!("two outputs"),
        }
    }
    fn outputs(&self) -> usize {
        match self {
            PairLaw::Pair => 2,
            PairLaw::Gain(_) => 1,
        }
    }
    fn eval_outputs(&self, input: f64, s: &[f64], out: &mut [f64]) {
        match self {
            PairLaw::Pair => {
                out[0] = s[0] * s[1];
                out[1] = s[0] + s[1];
            }
            _ => out[0] = self.eval(input, s),
        }
    }
}

#[test]
fn a_block_of_two_outputs_gives_the_efforts_of_two_resistors() {
    // Two masses, each on a 1-junction with a spring and an R whose effort is one output
    // of one block: e₁ = a v₁ v₂, e₂ = a v₁ + v₂, with a = v₁ itself (a leaf: the block
    // reads flows alone) or the output of a gain block (a block reading another's output).
    for through_gain in [false, true] {
        let mut g: Graph<PairLaw> = Graph::new();
        let (j1, j2) = (g.one("n1"), g.one("n2"));
        let (i1, i2) = (g.inertia("m1", 2.0), g.inertia("m2", 5.0));
        let b1 = g.bond(j1, i1);
        let b2 = g.bond(j2, i2);
        let (c1, c2) = (g.spring("k1", 3.0), g.spring("k2", 4.0));
        g.bond(j1, c1);
        g.bond(j2, c2);
        let first = if through_gain {
            let gain = g.add(
                "gain",
                Kind::Block(PairLaw::Gain(1.5), vec![Signal::Flow(b1)]),
            );
            Signal::Block(gain)
        } else {
            Signal::Flow(b1)
        };
        let pair = g.add(
            "pair",
            Kind::Block(PairLaw::Pair, vec![first, Signal::Flow(b2)]),
        );
        let r1 = g.add("r1", Kind::R(RLaw::Signal(Signal::Output(pair, 0))));
        g.bond(j1, r1);
        let r2 = g.add("r2", Kind::R(RLaw::Signal(Signal::Output(pair, 1))));
        g.bond(j2, r2);
        let plan = Plan::compile(&g).unwrap();
        let idx = |e| plan.state_index(e).unwrap();
        let mut x = vec![0.0; 4];
        x[idx(i1)] = 2.0 * 0.7;
        x[idx(i2)] = 5.0 * -1.1;
        x[idx(c1)] = 0.2;
        x[idx(c2)] = -0.3;
        let mut ws = plan.workspace();
        let mut dx = vec![0.0; 4];
        plan.rhs(0.0, &x, &[], &mut ws, &mut dx);
        let (v1, v2) = (0.7, -1.1);
        let a = if through_gain { 1.5 * v1 } else { v1 };
        let (e1, e2) = (a * v2, a + v2);
        assert!((dx[idx(i1)] - (-3.0 * 0.2 - e1)).abs() < 1e-12);
        assert!((dx[idx(i2)] - (4.0 * 0.3 - e2)).abs() < 1e-12);
        assert!((plan.read(plan.probe(Signal::Output(pair, 1)), &ws) - e2).abs() < 1e-12);
        assert_eq!(
            plan.read(plan.probe(Signal::Output(pair, 0)), &ws),
            plan.read(plan.probe(Signal::Block(pair)), &ws)
        );
        // Both Rs' efforts depend on both velocities.
        let deps = plan.state_dependencies();
        let both = [idx(i1), idx(i2)];
        for i in [i1, i2] {
            assert!(both.iter().all(|s| deps[idx(i)].contains(s)), "{deps:?}");
        }
        check_power_balance(&plan, &[], &[], 5);
    }
    // An output the law does not give is a bad signal.
    let mut g: Graph<PairLaw> = Graph::new();
    let pair = g.add("pair", Kind::Block(PairLaw::Pair, vec![Signal::Time]));
    g.add(
        "gain",
        Kind::Block(PairLaw::Gain(1.0), vec![Signal::Output(pair, 2)]),
    );
    assert!(matches!(
        Plan::compile(&g),
        Err(GraphError::BadSignal { .. })
    ));
}
