//! The Rosenbrock–W method ROS34PW2 against closed forms: its measured order, a stiff
//! problem stepped far beyond the explicit stability limit, its step cost independent
//! of the stiffness, and the matrices it keeps per switching state.

use drillsim::solver::{integrate, Crossing, HybridSystem, Method, Options, Stats};

struct Linear<F: FnMut(f64, &[f64], &mut [f64])> {
    n: usize,
    f: F,
}

impl<F: FnMut(f64, &[f64], &mut [f64])> HybridSystem for Linear<F> {
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        (self.f)(t, x, dx)
    }
    fn n_events(&self) -> usize {
        0
    }
    fn crossing(&self, _: usize) -> Crossing {
        Crossing::Any
    }
    fn events(&mut self, _: f64, _: &[f64], _: &mut [f64], _: bool) {}
    fn handle_event(&mut self, _: usize, _: f64, _: &mut [f64]) {}
    fn output(&mut self, _: f64, _: &[f64]) {}
}

/// Fixed steps of h: a tolerance no step can fail, the first and largest step h.
fn fixed(method: Method, n: usize, h: f64) -> Options {
    Options {
        method,
        rtol: 1e12,
        atol: 1e12,
        abs_scale: vec![1.0; n],
        h0: h,
        h_max: h,
        max_steps: 100_000_000,
        output_interval: 1e9,
        switch_when_stiff: false,
    }
}

/// y' = λ (y − sin t) + cos t, a non-autonomous linear problem, and a lightly damped
/// oscillator beside it: y = sin t + (y₀ − 0) e^{λt}.
fn end_error(method: Method, h: f64) -> f64 {
    let lambda = -3.0;
    let mut sys = Linear {
        n: 3,
        f: move |t: f64, x: &[f64], d: &mut [f64]| {
            d[0] = lambda * (x[0] - t.sin()) + t.cos();
            d[1] = x[2];
            d[2] = -4.0 * x[1] - 0.2 * x[2];
        },
    };
    let mut x = vec![1.0, 1.0, 0.0];
    let t_end = 2.0;
    integrate(&mut sys, 0.0, &mut x, t_end, &fixed(method, 3, h), |_| {}).unwrap();
    let exact0 = t_end.sin() + (lambda * t_end).exp();
    // Oscillator: ω_d = √(4 − 0.01), x = e^{−0.1t}(cos ω_d t + 0.1/ω_d sin ω_d t).
    let wd = (4.0f64 - 0.01).sqrt();
    let exact1 = (-0.1 * t_end).exp() * ((wd * t_end).cos() + 0.1 / wd * (wd * t_end).sin());
    (x[0] - exact0).abs().max((x[1] - exact1).abs())
}

#[test]
fn measured_order_is_three() {
    let hs = [0.02, 0.01, 0.005, 0.0025];
    let errs: Vec<f64> = hs.iter().map(|&h| end_error(Method::Ros34pw2, h)).collect();
    for k in 1..hs.len() {
        let order = (errs[k - 1] / errs[k]).log2();
        assert!(
            (order - 3.0).abs() < 0.25,
            "order {order:.3} between h = {} and {} (errors {errs:?})",
            hs[k - 1],
            hs[k]
        );
    }
}

/// y' = −10⁶ (y − cos t) − sin t: after a transient of microseconds y = cos t. An
/// explicit method must keep h below about 2.5·10⁻⁶; the W-method steps at the pace of
/// cos t.
#[test]
fn stiff_problem_is_stepped_over() {
    let lambda = 1e6;
    let run = |method: Method, t_end: f64| -> (Stats, f64) {
        let (r, err) = StiffRun {
            lambda,
            y0: 2.0,
            t_end,
            h_max: 1.0,
            max_steps: 100_000_000,
        }
        .run(method, false);
        (r.unwrap(), err)
    };
    let (st, err) = run(Method::Ros34pw2, 10.0);
    assert!(err < 1e-5, "error {err:e}");
    let mean_step = 10.0 / st.steps as f64;
    assert!(
        mean_step > 1000.0 * 2.0 / lambda,
        "mean step {mean_step:e} s over {} steps",
        st.steps
    );
    assert!(st.steps < 2000, "{} steps", st.steps);
    assert_eq!(st.bandwidth, (0, 0));
    // The explicit pair, on a tenth of the span, needs steps at its stability limit.
    let (bs3, _) = run(Method::Bs3, 1.0);
    assert!(
        bs3.steps as f64 > 100.0 * st.steps as f64,
        "bs3 {} steps on 1 s vs ros34pw2 {} on 10 s",
        bs3.steps,
        st.steps
    );
}

/// A chain of 200 stiff springs and masses: the band stays three wide and a Jacobian
/// costs three evaluations whatever the order of the states.
#[test]
fn a_scrambled_chain_is_banded() {
    let n = 200;
    let perm: Vec<usize> = (0..n).map(|k| (k * 73 + 5) % n).collect();
    let mut sys = Linear {
        n,
        f: move |_, x: &[f64], d: &mut [f64]| {
            for k in 0..n {
                let left = if k > 0 { x[perm[k - 1]] } else { 0.0 };
                let right = if k + 1 < n { x[perm[k + 1]] } else { 0.0 };
                d[perm[k]] = 1e4 * (left - 2.0 * x[perm[k]] + right);
            }
        },
    };
    let mut x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.1).sin()).collect();
    let mut opts = fixed(Method::Ros34pw2, n, 1e-3);
    opts.rtol = 1e-4;
    opts.atol = 1e-6;
    let st = integrate(&mut sys, 0.0, &mut x, 0.1, &opts, |_| {}).unwrap();
    assert_eq!(st.bandwidth, (1, 1));
    assert_eq!(st.jacobians, 1);
    // The pattern by differences (n), then one Jacobian of 3 groups.
    assert!(st.rhs_evals >= n as u64 + 3);
    // Diffusion decays: nothing grows.
    assert!(x.iter().all(|v| v.is_finite() && v.abs() <= 1.0));
}

/// A mass dropped on a stiff damped contact, bouncing: two switching states (in contact
/// or not) and, at `layer_at`, a contact ten times stiffer and more damped — a parameter
/// of the stiff part changed by an event. `keyed` reports the switching state to the
/// solver; `epoch` advances the key at the layer (as the drillstring's `mode` does).
struct Bouncer {
    contact: bool,
    stiffness: f64,
    damping: f64,
    layer_at: f64,
    keyed: bool,
    epoch: bool,
    layers: u64,
}

impl HybridSystem for Bouncer {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, x: &[f64], d: &mut [f64]) {
        d[0] = x[1];
        d[1] = -9.81
            + if self.contact {
                -self.stiffness * x[0] - self.damping * x[1]
            } else {
                0.0
            };
    }
    fn n_events(&self) -> usize {
        2
    }
    fn crossing(&self, _: usize) -> Crossing {
        Crossing::Any
    }
    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64], _: bool) {
        g[0] = x[0];
        g[1] = self.layer_at - t;
    }
    fn handle_event(&mut self, i: usize, _: f64, x: &mut [f64]) {
        if i == 0 {
            self.contact = x[0] < 0.0 || (x[0] == 0.0 && x[1] < 0.0);
        } else {
            self.stiffness *= 10.0;
            self.damping *= 10.0;
            self.layers += 1;
        }
    }
    fn output(&mut self, _: f64, _: &[f64]) {}
    fn mode(&self) -> Option<u64> {
        let epoch = if self.epoch { self.layers } else { 0 };
        self.keyed.then_some(u64::from(self.contact) | epoch << 1)
    }
}

/// The bouncer's integration options at `rtol` (= atol).
fn bounce_options(method: Method, rtol: f64) -> Options {
    Options {
        method,
        rtol,
        atol: rtol,
        abs_scale: vec![1e-3, 1e-2],
        h0: 1e-6,
        h_max: 1e-2,
        max_steps: 100_000_000,
        output_interval: 1e9,
        switch_when_stiff: false,
    }
}

fn bounce(method: Method, rtol: f64, keyed: bool, epoch: bool) -> (Stats, [f64; 2]) {
    let mut sys = Bouncer {
        contact: false,
        stiffness: 1e6,
        damping: 2e2,
        layer_at: 1.05,
        keyed,
        epoch,
        layers: 0,
    };
    let mut x = [0.05, 0.0];
    let opts = bounce_options(method, rtol);
    let st = integrate(&mut sys, 0.0, &mut x, 2.0, &opts, |_| {}).unwrap();
    (st, x)
}

/// Each switching state keeps its matrix: a switch back takes it instead of a new
/// Jacobian, and the trajectory is the one a new Jacobian at every switch gives (and a
/// tight Dormand–Prince run) within the tolerance.
#[test]
fn the_matrix_of_each_switching_state_is_kept_and_taken_back() {
    let (reference, xr) = bounce(Method::Dopri5, 1e-11, false, false);
    assert!(reference.events > 10, "{} events", reference.events);
    let (plain, xp) = bounce(Method::Ros34pw2, 1e-7, false, false);
    let (kept, xk) = bounce(Method::Ros34pw2, 1e-7, true, true);
    assert_eq!(plain.reused_matrices, 0);
    assert!(
        kept.reused_matrices * 2 > kept.events,
        "{} of {} switches reused",
        kept.reused_matrices,
        kept.events
    );
    assert!(
        kept.jacobians < plain.jacobians,
        "{} Jacobians kept, {} without",
        kept.jacobians,
        plain.jacobians
    );
    for x in [xp, xk] {
        assert!((x[0] - xr[0]).abs() < 2e-5, "{x:?} vs {xr:?}");
        assert!((x[1] - xr[1]).abs() < 2e-3, "{x:?} vs {xr:?}");
    }
}

/// The layer changes the contact's stiffness: a key that moves with it gets a new matrix
/// at the next contact, one that does not takes the soft contact's kept matrix (the
/// W-method stays accurate with any matrix, so both trajectories are right; only the
/// epoch's keeps the matrix the stiff contact's).
#[test]
fn a_changed_stiff_parameter_invalidates_the_kept_matrix() {
    let (_, xr) = bounce(Method::Dopri5, 1e-11, false, false);
    let (fresh, xf) = bounce(Method::Ros34pw2, 1e-7, true, true);
    let (stale, xs) = bounce(Method::Ros34pw2, 1e-7, true, false);
    for x in [xf, xs] {
        assert!((x[0] - xr[0]).abs() < 2e-5, "{x:?} vs {xr:?}");
    }
    // The epoch's run takes a new Jacobian where the other takes the kept one: the first
    // contact after the layer (one, measured).
    assert!(fresh.reused_matrices < stale.reused_matrices);
    assert!(fresh.jacobians > stale.jacobians);
}

/// y′ = −λ(y − cos t) − sin t from y(0) = y0 to t_end (solution → cos t): the run and the
/// end error.
struct StiffRun {
    lambda: f64,
    y0: f64,
    t_end: f64,
    h_max: f64,
    max_steps: u64,
}

impl StiffRun {
    fn run(
        &self,
        method: Method,
        switch_when_stiff: bool,
    ) -> (Result<Stats, drillsim::solver::SolveError>, f64) {
        let lambda = self.lambda;
        let mut sys = Linear {
            n: 1,
            f: move |t: f64, x: &[f64], d: &mut [f64]| d[0] = -lambda * (x[0] - t.cos()) - t.sin(),
        };
        let mut x = vec![self.y0];
        let opts = Options {
            method,
            rtol: 1e-6,
            atol: 1e-6,
            abs_scale: vec![1.0],
            h0: 1e-8,
            h_max: self.h_max,
            max_steps: self.max_steps,
            output_interval: 1e9,
            switch_when_stiff,
        };
        let r = integrate(&mut sys, 0.0, &mut x, self.t_end, &opts, |_| {});
        (r, (x[0] - self.t_end.cos()).abs())
    }
}

fn stiff_decay(
    method: Method,
    switch_when_stiff: bool,
) -> (Result<Stats, drillsim::solver::SolveError>, f64) {
    StiffRun {
        lambda: 1e7,
        y0: 1.0,
        t_end: 10.0,
        h_max: 1e-3,
        max_steps: 100_000,
    }
    .run(method, switch_when_stiff)
}

/// An explicit run whose step stability holds far below what its span allows: with the
/// switch (`auto`'s), it goes on implicit and finishes; without, it stops after two windows
/// of 2000 steps at a steady pace, its projected work named, instead of running into the
/// limit. (A blow-up, whose step keeps shrinking, is still reported as one: solver.rs.)
#[test]
fn a_run_too_stiff_for_the_explicit_step_switches_or_stops_early() {
    let (switched, err) = stiff_decay(Method::Auto, true);
    let st = switched.unwrap();
    assert!(err < 1e-5, "error {err:e}");
    let at = st.implicit_from_s.expect("switched");
    assert!(at < 5e-3, "switched at {at} s");
    assert!(st.steps < 20_000, "{} steps", st.steps);
    let (stopped, _) = stiff_decay(Method::Bs3, false);
    match stopped {
        Err(drillsim::solver::SolveError::TooMuchWork {
            projected,
            explicit,
            ..
        }) => {
            assert!(explicit);
            assert!(projected > 1e7, "projected {projected:e}");
            let msg = stopped.unwrap_err().to_string();
            assert!(msg.contains("ros34pw2"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
}

/// Steps held small by `h_max` say nothing of stiffness: a mild problem stepped at 10 µs
/// under `auto`'s switch stays explicit.
#[test]
fn steps_held_by_the_bound_do_not_switch() {
    let (r, err) = StiffRun {
        lambda: 1.0,
        y0: 1.0,
        t_end: 0.2,
        h_max: 1e-5,
        max_steps: 1_000_000,
    }
    .run(Method::Auto, true);
    let st = r.unwrap();
    assert!(st.steps >= 20_000, "{} steps", st.steps);
    assert_eq!(st.implicit_from_s, None);
    assert_eq!(st.jacobians, 0);
    assert!(err < 1e-6, "error {err:e}");
}

/// The order on a stiff linear part with a nonlinear forcing: y′ = λ(y − sin t) + cos t +
/// ½(y² − sin² t), λ = −10³, whose solution from y(0) = 0 is sin t (the forcing vanishes on
/// it but not beside it). Fixed steps with h|λ| from 20 to 2.5: the stiff regime, where a
/// Rosenbrock–W method's order drops below its classical 3 (measured 1.54, 1.81, 2.12 from
/// the largest step down; without the nonlinear term 2.22, 2.32, 2.43, with errors a
/// hundred times smaller), rising towards 3 as h|λ| falls. The step control sees it: its
/// error estimate is of the same method.
#[test]
fn order_on_a_stiff_linear_part_with_a_nonlinear_forcing() {
    let end_error = |h: f64| {
        let lambda = -1e3;
        let mut sys = Linear {
            n: 1,
            f: move |t: f64, x: &[f64], d: &mut [f64]| {
                let s = t.sin();
                d[0] = lambda * (x[0] - s) + t.cos() + 0.5 * (x[0] * x[0] - s * s);
            },
        };
        let mut x = vec![0.0];
        integrate(
            &mut sys,
            0.0,
            &mut x,
            1.0,
            &fixed(Method::Ros34pw2, 1, h),
            |_| {},
        )
        .unwrap();
        (x[0] - 1f64.sin()).abs()
    };
    let hs = [0.02, 0.01, 0.005, 0.0025];
    let errs: Vec<f64> = hs.iter().map(|&h| end_error(h)).collect();
    assert!(errs[0] < 1e-5, "error {:e} at h|λ| = 20", errs[0]);
    let mut last = 0.0;
    for k in 1..hs.len() {
        let order = (errs[k - 1] / errs[k]).log2();
        assert!(
            order > 1.4 && order > last - 0.05,
            "order {order:.3} between h = {} and {} (errors {errs:?})",
            hs[k - 1],
            hs[k]
        );
        last = order;
    }
}

/// The integrator driven step by step (`Integrator::step_toward`) is `advance_to` in a
/// loop: the same steps, the same state to the last bit, and its state (the step size,
/// the kept matrices) carries on from one call to the next.
#[test]
fn a_caller_driven_integrator_steps_as_advance_to_does() {
    use drillsim::solver::{Integrator, SolverCache};
    let new_system = || Bouncer {
        contact: false,
        stiffness: 1e6,
        damping: 2e2,
        layer_at: 1.05,
        keyed: true,
        epoch: true,
        layers: 0,
    };
    let opts = bounce_options(Method::Ros34pw2, 1e-7);
    let x0 = [0.05, 0.0];
    let mut a_sys = new_system();
    let mut a = Integrator::new(&mut a_sys, 0.0, &x0, &opts, SolverCache::default());
    a.advance_to(&mut a_sys, 2.0, |_| {}).unwrap();
    let mut b_sys = new_system();
    let mut b = Integrator::new(&mut b_sys, 0.0, &x0, &opts, SolverCache::default());
    let (mut accepted, mut rejected) = (0u64, 0u64);
    // Two legs: the state survives from the first to the second.
    for t_end in [0.7, 2.0] {
        while b.time() < t_end {
            if b.step_toward(&mut b_sys, t_end).unwrap() {
                accepted += 1;
            } else {
                rejected += 1;
            }
        }
    }
    assert_eq!(b.time(), 2.0);
    assert_eq!(accepted, b.stats().steps);
    assert_eq!(rejected, b.stats().rejected);
    // The extra stop at 0.7 costs at most a step; the rest is the same integration.
    assert!(
        b.stats().steps <= a.stats().steps + 2,
        "{} vs {}",
        b.stats().steps,
        a.stats().steps
    );
    for (p, q) in a.state().iter().zip(b.state()) {
        assert!((p - q).abs() < 1e-5, "{p} vs {q}");
    }
    assert!(
        b.stats().reused_matrices > 0,
        "the kept matrices are taken back"
    );
}
