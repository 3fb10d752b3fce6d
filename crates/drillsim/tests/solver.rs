//! The integrators (DOPRI5, BS3, ROS34PW2) against closed-form solutions: accuracy, dense
//! output, event location, and a clear error when a solution blows up.

use drillsim::solver::{
    integrate, Crossing, HybridSystem, Integrator, Method, Options, SolveError, SolverCache,
};

/// A test system given by closures.
struct Sys<F: FnMut(f64, &[f64], &mut [f64])> {
    n: usize,
    f: F,
    outputs: Vec<(f64, Vec<f64>)>,
    /// Event: position state crossing zero downward; restitution.
    bounce: Option<f64>,
    impacts: Vec<f64>,
}

impl<F: FnMut(f64, &[f64], &mut [f64])> HybridSystem for Sys<F> {
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        (self.f)(t, x, dx)
    }
    fn n_events(&self) -> usize {
        usize::from(self.bounce.is_some())
    }
    fn crossing(&self, _: usize) -> Crossing {
        Crossing::Falling
    }
    fn events(&mut self, _: f64, x: &[f64], g: &mut [f64], _: bool) {
        if self.bounce.is_some() {
            g[0] = x[0];
        }
    }
    fn handle_event(&mut self, _: usize, t: f64, x: &mut [f64]) {
        self.impacts.push(t);
        x[0] = 1e-12; // just above the floor, so the next fall is a new crossing
        x[1] *= -self.bounce.unwrap();
    }
    fn output(&mut self, t: f64, x: &[f64]) {
        self.outputs.push((t, x.to_vec()));
    }
}

const METHODS: [Method; 3] = [Method::Dopri5, Method::Bs3, Method::Ros34pw2];

fn opts(method: Method, n: usize, tol: f64, dt: f64) -> Options {
    Options {
        method,
        rtol: tol,
        atol: tol,
        abs_scale: vec![1.0; n],
        h0: 1e-4,
        h_max: 1.0,
        max_steps: 10_000_000,
        output_interval: dt,
        switch_when_stiff: false,
    }
}

#[test]
fn exponential_decay_error_follows_the_tolerance() {
    for method in METHODS {
        let mut errs = vec![];
        for tol in [1e-6, 1e-8, 1e-10] {
            let mut s = Sys {
                n: 1,
                f: |_, x: &[f64], d: &mut [f64]| d[0] = -x[0],
                outputs: vec![],
                bounce: None,
                impacts: vec![],
            };
            let mut x = vec![1.0];
            integrate(&mut s, 0.0, &mut x, 5.0, &opts(method, 1, tol, 1.0), |_| {}).unwrap();
            let e = (x[0] - (-5.0f64).exp()).abs();
            assert!(e < 20.0 * tol, "{method:?} tol {tol}: error {e}");
            errs.push(e);
        }
        assert!(
            errs[2] < errs[0] * 1e-2,
            "{method:?}: error must shrink with the tolerance: {errs:?}"
        );
    }
}

#[test]
fn dense_output_of_a_harmonic_oscillator() {
    for method in METHODS {
        let mut s = Sys {
            n: 2,
            f: |_, x: &[f64], d: &mut [f64]| {
                d[0] = x[1];
                d[1] = -x[0];
            },
            outputs: vec![],
            bounce: None,
            impacts: vec![],
        };
        let mut x = vec![1.0, 0.0];
        integrate(
            &mut s,
            0.0,
            &mut x,
            20.0,
            &opts(method, 2, 1e-9, 0.01),
            |_| {},
        )
        .unwrap();
        assert_eq!(s.outputs.len(), 2001);
        for (t, y) in &s.outputs {
            assert!(
                (y[0] - t.cos()).abs() < 1e-7,
                "{method:?}: x({t}) = {} vs {}",
                y[0],
                t.cos()
            );
            assert!((y[1] + t.sin()).abs() < 1e-7);
        }
    }
}

#[test]
fn bouncing_ball_impacts_are_located() {
    for method in METHODS {
        let g = 9.81;
        let e = 0.8;
        let mut s = Sys {
            n: 2,
            f: move |_, x: &[f64], d: &mut [f64]| {
                d[0] = x[1];
                d[1] = -g;
            },
            outputs: vec![],
            bounce: Some(e),
            impacts: vec![],
        };
        let mut x = vec![1.0, 0.0];
        let mut o = opts(method, 2, 1e-8, 0.1);
        o.h_max = 0.05; // events are seen at step ends: the step must be shorter than a flight
        integrate(&mut s, 0.0, &mut x, 2.0, &o, |_| {}).unwrap();
        let t1 = (2.0 / g).sqrt();
        let v1 = g * t1;
        let t2 = t1 + 2.0 * e * v1 / g;
        let t3 = t2 + 2.0 * e * e * v1 / g;
        assert!(
            s.impacts.len() >= 3 && s.impacts.len() < 40,
            "{:?}",
            s.impacts
        );
        for (got, want) in s.impacts.iter().zip([t1, t2, t3]) {
            assert!(
                (got - want).abs() < 1e-9,
                "{method:?}: impact at {got}, expected {want}: {:?}",
                s.impacts
            );
        }
    }
}

#[test]
fn blow_up_names_time_and_state() {
    // y' = y², y(0) = 1: y = 1/(1 − t), infinite at t = 1.
    let mut s = Sys {
        n: 1,
        f: |_, x: &[f64], d: &mut [f64]| d[0] = x[0] * x[0],
        outputs: vec![],
        bounce: None,
        impacts: vec![],
    };
    let mut x = vec![1.0];
    let err = integrate(
        &mut s,
        0.0,
        &mut x,
        2.0,
        &opts(Method::Bs3, 1, 1e-8, 0.5),
        |_| {},
    )
    .unwrap_err();
    let (SolveError::NonFinite { t, ref state, .. }
    | SolveError::StepCollapse { t, ref state, .. }) = err
    else {
        panic!("unexpected {err:?}")
    };
    assert!((t - 1.0).abs() < 1e-3, "blow-up reported at t = {t}");
    assert_eq!(state, "state 0");
    assert!(
        err.to_string().contains("t = 0.99") || err.to_string().contains("t = 1.00"),
        "{err}"
    );
}

#[test]
fn a_run_that_starts_to_crawl_is_stopped_by_its_budget() {
    // y' = −λ(t) (y − cos t): λ = 1 until t = 1, then 10⁷, where BS3's step falls to
    // 10⁻⁷ s. Under a budget of 100 times what the first second costs, the run stops a
    // hundredth of its span after the crawl begins, long before the budget is spent; the
    // same run stiff from its start (no pace of its own to compare) goes on to the budget.
    let lam = |t: f64| if t < 1.0 { 1.0 } else { 1e7 };
    let mut s = Sys {
        n: 1,
        f: move |t: f64, x: &[f64], d: &mut [f64]| d[0] = -lam(t) * (x[0] - t.cos()),
        outputs: vec![],
        bounce: None,
        impacts: vec![],
    };
    // A step limit far off, so that the budget, not the work watch's projection, stops it.
    let o = Options {
        max_steps: 1_000_000_000,
        ..opts(Method::Bs3, 1, 1e-6, 0.1)
    };
    let mut first = Integrator::new(&mut s, 0.0, &[1.0], &o, SolverCache::default());
    first.advance_to(&mut s, 1.0, |_| {}).unwrap();
    let per_second = first.stats().rhs_evals;
    let budget = 100 * per_second;
    let mut run = Integrator::new(&mut s, 0.0, &[1.0], &o, SolverCache::default());
    run.set_evaluation_budget(budget);
    match run.advance_to(&mut s, 10.0, |_| {}) {
        Err(SolveError::OverBudget { t, evaluations, .. }) => {
            assert!(t > 1.0 && t < 1.25, "stopped at {t}");
            assert!(evaluations < budget / 4, "{evaluations} of {budget}");
        }
        other => panic!("expected the budget's stop, got {other:?}"),
    }
    let stiff = |t: f64, x: &[f64], d: &mut [f64]| d[0] = -1e7 * (x[0] - t.cos());
    let mut s2 = Sys {
        n: 1,
        f: stiff,
        outputs: vec![],
        bounce: None,
        impacts: vec![],
    };
    let mut run = Integrator::new(&mut s2, 0.0, &[1.0], &o, SolverCache::default());
    run.set_evaluation_budget(budget);
    match run.advance_to(&mut s2, 10.0, |_| {}) {
        Err(SolveError::OverBudget { evaluations, .. }) => assert!(evaluations >= budget),
        other => panic!("expected the budget's stop, got {other:?}"),
    }
}
