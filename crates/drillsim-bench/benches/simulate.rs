//! Criterion benchmarks: one right-hand-side evaluation of the drillstring and a 10 s
//! stretch of the Fig. 10 run, at both paper segmentings. `drillsim bench` prints the
//! whole-run figures quoted in the README.

use criterion::{criterion_group, criterion_main, Criterion};
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{drive_for, Simulation};
use drillsim::solver::HybridSystem;
use std::hint::black_box;

fn model(preset: &str, duration: f64) -> Drillstring {
    let mut s = Scenario::default();
    s.apply_preset(preset).unwrap();
    s.simulation.duration_s = duration;
    s.simulation.metrics_window_s = duration.min(5.0);
    Drillstring::new(&s).unwrap()
}

fn rhs(c: &mut Criterion) {
    for preset in ["paper-text", "paper-frequencies"] {
        let m = model(preset, 100.0);
        let init = m.initial_state().unwrap();
        let drive = drive_for(&m, &init).unwrap();
        let x = drillsim::sim::start_state(&m, &init, &drive);
        let mut sim = Simulation::new(&m, drive, init.stuck).unwrap();
        let mut dx = vec![0.0; m.n_states()];
        c.bench_function(&format!("rhs/{preset}"), |b| {
            b.iter(|| sim.rhs(black_box(1.0), black_box(&x), &mut dx))
        });
    }
}

fn run(c: &mut Criterion) {
    let mut g = c.benchmark_group("fig10-10s");
    g.sample_size(10);
    for preset in ["paper-text", "paper-frequencies"] {
        let m = model(preset, 10.0);
        g.bench_function(preset, |b| {
            b.iter(|| drillsim::sim::run(&m, |_| {}).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, rhs, run);
criterion_main!(benches);
