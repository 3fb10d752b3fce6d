//! The library's co-simulation surface: the step API and a controller of one's own.

use drillsim::controllers::{Controller, DriveInput, Measurements};
use drillsim::model::Drillstring;
use drillsim::scenario::Scenario;
use drillsim::sim::{column, Stepper};

fn scenario(text: &str) -> Scenario {
    let s = Scenario::from_toml(text, "test").unwrap();
    drillsim::scenario::validate(&s).unwrap();
    s
}

/// The conventional law as a user's controller: the constant V_ref.
struct ConstantVoltage {
    volts: f64,
    period: f64,
    calls: usize,
}

impl Controller for ConstantVoltage {
    fn period_s(&self) -> f64 {
        self.period
    }
    fn command(&mut self, _m: &Measurements, _input: &DriveInput) -> Result<f64, String> {
        self.calls += 1;
        Ok(self.volts)
    }
}

#[test]
fn a_custom_controller_reproduces_the_built_in_drive_it_copies() {
    // The built-in conventional drive sampled at 100 Hz against a user's controller that
    // returns the same V_ref at 100 Hz: the same trajectory, to the last bit.
    let text = "[measurement]\ndrive_rate_hz = 100.0\n[simulation]\nduration_s = 30.0\nmetrics_window_s = 10.0\n";
    let s = scenario(text);
    let m = Drillstring::new(&s).unwrap();
    let builtin = drillsim::sim::run(&m, |_| {}).unwrap();
    let v_ref = m.initial_state().unwrap().steady.voltage_v;
    let mut stepper = Stepper::new(&m).unwrap();
    stepper
        .set_controller(Box::new(ConstantVoltage {
            volts: v_ref,
            period: 0.01,
            calls: 0,
        }))
        .unwrap();
    stepper.advance_to(30.0, |_| {}).unwrap();
    let custom = stepper.finish();
    let w = column("bit_speed_rad_s");
    assert_eq!(builtin.rows.len(), custom.rows.len());
    let worst = builtin
        .rows
        .iter()
        .zip(&custom.rows)
        .map(|(a, b)| (a[w] - b[w]).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-9, "bit speed differs by {worst} rad/s");
    assert_eq!(builtin.metrics.stick_slip, custom.metrics.stick_slip);
    // And the controller is what drives: 5 % more voltage turns the table faster.
    let mut stepper = Stepper::new(&m).unwrap();
    stepper
        .set_controller(Box::new(ConstantVoltage {
            volts: 1.05 * v_ref,
            period: 0.01,
            calls: 0,
        }))
        .unwrap();
    stepper.advance_to(5.0, |_| {}).unwrap();
    assert!(stepper.measurements().table_speed > 15.3);
}

#[test]
fn stepping_continues_the_run_and_set_points_take_effect() {
    // STRS at 24 rad/s (Fig. 13: smooth drilling): two steps give the one run's metrics to
    // the solver's tolerance; a new set point moves the bit to it.
    let text = "[drive]\nkind = \"strs\"\n[operation]\nrotary_speed_rad_s = 24.0\n[simulation]\nduration_s = 40.0\nmetrics_window_s = 10.0\n";
    let s = scenario(text);
    let m = Drillstring::new(&s).unwrap();
    let one = drillsim::sim::run(&m, |_| {}).unwrap();
    let mut stepper = Stepper::new(&m).unwrap();
    stepper.advance_to(17.3, |_| {}).unwrap();
    assert_eq!(stepper.time(), 17.3);
    assert!((stepper.measurements().table_speed - 24.0).abs() < 1.0);
    stepper.advance_to(40.0, |_| {}).unwrap();
    let two = stepper.finish();
    assert_eq!(
        one.rows.len(),
        two.rows.len(),
        "no duplicated output row at the restart"
    );
    let rel = (one.metrics.bit_speed_mean_rad_s - two.metrics.bit_speed_mean_rad_s).abs() / 24.0;
    assert!(rel < 1e-5, "mean bit speed differs by {rel} relative");
    // A step of the set point to 30 rad/s at 10 s: the bit follows.
    let mut stepper = Stepper::new(&m).unwrap();
    stepper.advance_to(10.0, |_| {}).unwrap();
    stepper.set_rotary_speed(30.0);
    stepper.advance_to(40.0, |_| {}).unwrap();
    let r = stepper.finish();
    assert!(
        (r.metrics.bit_speed_mean_rad_s - 30.0).abs() < 0.5,
        "{:?}",
        r.metrics
    );
}

#[test]
fn a_controller_is_refused_on_a_drive_without_a_motor_and_with_a_bad_period() {
    let m = Drillstring::new(&scenario("[drive]\nkind = \"strs\"\n")).unwrap();
    let mut stepper = Stepper::new(&m).unwrap();
    let e = stepper
        .set_controller(Box::new(ConstantVoltage {
            volts: 600.0,
            period: 0.01,
            calls: 0,
        }))
        .unwrap_err()
        .to_string();
    assert!(e.contains("drive.kind = strs"), "{e}");
    let m = Drillstring::new(&Scenario::default()).unwrap();
    let mut stepper = Stepper::new(&m).unwrap();
    let e = stepper
        .set_controller(Box::new(ConstantVoltage {
            volts: 600.0,
            period: 0.0,
            calls: 0,
        }))
        .unwrap_err()
        .to_string();
    assert!(e.contains("period_s() = 0"), "{e}");
}

/// Fails from a given time on.
struct FailsAt(f64);

impl Controller for FailsAt {
    fn period_s(&self) -> f64 {
        0.01
    }
    fn command(&mut self, m: &Measurements, _input: &DriveInput) -> Result<f64, String> {
        if m.t >= self.0 {
            Err("no voltage today".into())
        } else {
            Ok(650.0)
        }
    }
}

#[test]
fn a_failing_controller_stops_the_run_at_its_time() {
    let m = Drillstring::new(&Scenario::default()).unwrap();
    let mut stepper = Stepper::new(&m).unwrap();
    stepper.set_controller(Box::new(FailsAt(2.0))).unwrap();
    match stepper.advance_to(5.0, |_| {}) {
        Err(drillsim::sim::SimError::Solve(drillsim::solver::SolveError::ControllerFailed {
            t,
            message,
        })) => {
            assert!((t - 2.0).abs() < 0.011, "{t}");
            assert_eq!(message, "no voltage today");
        }
        other => panic!("expected the controller's failure, got {other:?}"),
    }
}

/// The implicit method through the step API: advanced in 200 short intervals it finds the
/// Jacobian's pattern once (the cache), and the trajectory is one run's within tolerance.
/// At 60 rad/s steady drilling is stable (docs/analysis.md), so differences at the
/// tolerance's level stay there instead of growing into a different stick-slip phase.
#[test]
fn the_implicit_method_advanced_in_short_intervals_matches_one_run() {
    let text = "[operation]\nrotary_speed_rad_s = 60.0\n[simulation]\nmethod = \"ros34pw2\"\nduration_s = 20.0\nmetrics_window_s = 5.0\n";
    let s = scenario(text);
    let m = Drillstring::new(&s).unwrap();
    let whole = drillsim::sim::run(&m, |_| {}).unwrap();
    let mut stepper = Stepper::new(&m).unwrap();
    for k in 1..=200 {
        stepper.advance_to(0.1 * k as f64, |_| {}).unwrap();
    }
    let parts = stepper.finish();
    let n = m.n_states() as u64;
    // One pattern search (n evaluations) for the 200 calls, not 200: the calls go on with
    // the matrices and the step size kept (about 4 evaluations a call more, measured; 22
    // when each call restarted), far below n = 95.
    assert!(
        parts.solver.rhs_evals < whole.solver.rhs_evals + 2 * n + 200 * 30,
        "{} evaluations in parts vs {} whole",
        parts.solver.rhs_evals,
        whole.solver.rhs_evals
    );
    // One row per output time, none doubled at the 200 seams.
    assert_eq!(whole.rows.len(), parts.rows.len());
    let worst = worst_difference(&whole.rows, &parts.rows);
    // Five times the tolerance on 60 rad/s: the steps cut at the 200 stops differ from the
    // whole's, and so do the trajectories at that level (1.7e-3 rad/s measured).
    assert!(
        worst < 5.0 * 1e-5 * 60.0,
        "time or bit speed differs by {worst}"
    );
}

/// Runs that could not finish are refused at once: a step past the scenario's end (its
/// rows would grow without bound), a controller at 1 GHz (each update is a step), and a
/// contact damper so stiff that it is clipped at the start and stiff a moment later — `auto`
/// switches to the implicit method there instead of running BS3 for minutes.
#[test]
fn runs_that_could_not_finish_are_refused_or_switched() {
    let s = scenario("[simulation]\nduration_s = 2.0\nmetrics_window_s = 1.0\n");
    let model = Drillstring::new(&s).unwrap();
    let mut stepper = Stepper::new(&model).unwrap();
    let e = stepper.advance_to(1e9, |_| {}).unwrap_err().to_string();
    assert!(e.contains("simulation.duration_s = 2"), "{e}");
    let e = stepper
        .set_controller(Box::new(ConstantVoltage {
            volts: 600.0,
            period: 1e-9,
            calls: 0,
        }))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("period_s() = 0.000000001") && e.contains("0.00001 s"),
        "{e}"
    );
    let s = scenario(
        "[rock]\ncontact_damping_n_s_m = 4.3e9\n[simulation]\nduration_s = 2.0\nmetrics_window_s = 1.0\n",
    );
    let r = drillsim::sim::run(&Drillstring::new(&s).unwrap(), |_| {}).unwrap();
    assert!(
        r.solver.implicit_from_s.is_some_and(|t| t < 0.1),
        "{:?}",
        r.solver
    );
    assert!(r.solver.steps < 100_000, "{} steps", r.solver.steps);
}

/// The integrator's state survives `advance_to`: a run in 200 calls takes about the steps
/// of one and agrees with it to the tolerance, explicit and implicit (measured: 186 and
/// 156 steps more than 40 464 and 11 987; restarting at each call from the first step of
/// 10 µs, as the step API did, 668 and 710 more, ROS34PW2 5.9 %). Steady drilling at
/// 60 rad/s, so that differences stay at the tolerance's level.
#[test]
fn a_run_in_many_calls_takes_the_steps_of_one() {
    for method in ["bs3", "ros34pw2"] {
        let text = format!(
            "[operation]\nrotary_speed_rad_s = 60.0\n[simulation]\nmethod = \"{method}\"\nduration_s = 20.0\nmetrics_window_s = 5.0\n"
        );
        let s = scenario(&text);
        let m = Drillstring::new(&s).unwrap();
        let whole = drillsim::sim::run(&m, |_| {}).unwrap();
        let mut stepper = Stepper::new(&m).unwrap();
        for k in 1..=200 {
            stepper.advance_to(0.1 * k as f64, |_| {}).unwrap();
            assert_eq!(
                stepper.time(),
                0.1 * k as f64,
                "{method}: stops at its time"
            );
        }
        let parts = stepper.finish();
        let (a, b) = (whole.solver.steps as f64, parts.solver.steps as f64);
        // A call's end cuts one step short, so about one step more a call; a restart at
        // each call cost 3.3 (BS3) and 3.6 (ROS34PW2) more.
        assert!(
            (b / a - 1.0).abs() < 0.03 && b - a < 1.5 * 200.0,
            "{method}: {b} steps in 200 calls against {a} in one"
        );
        assert_eq!(whole.rows.len(), parts.rows.len(), "{method}");
        let worst = worst_difference(&whole.rows, &parts.rows);
        assert!(
            worst < 5.0 * s.simulation.rtol * 60.0,
            "{method}: time or bit speed differs by {worst}"
        );
    }
}

/// The largest difference in time or bit speed between two runs' rows, row by row.
fn worst_difference<R: AsRef<[f64]>>(a: &[R], b: &[R]) -> f64 {
    let w = column("bit_speed_rad_s");
    a.iter()
        .zip(b)
        .map(|(p, q)| (p.as_ref(), q.as_ref()))
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[w] - q[w]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn a_run_within_a_budget_stops_when_it_is_spent_and_is_unchanged_within_it() {
    // 10 s of Fig. 10: twice its own evaluations as the budget give the same rows as a
    // plain run; a third of them stops it when they are spent, about a third of the way.
    let s = scenario("[simulation]\nduration_s = 10.0\nmetrics_window_s = 5.0\n");
    let m = Drillstring::new(&s).unwrap();
    let plain = drillsim::sim::run(&m, |_| {}).unwrap();
    let evaluations = plain.solver.rhs_evals;
    let within = drillsim::sim::run_within(&m, 2 * evaluations, |_| {}).unwrap();
    assert_eq!(within.rows, plain.rows);
    let budget = evaluations / 3;
    let e = drillsim::sim::run_within(&m, budget, |_| {}).unwrap_err();
    match &e {
        drillsim::sim::SimError::Solve(drillsim::solver::SolveError::OverBudget {
            t,
            evaluations: spent,
            budget: b,
            ..
        }) => {
            assert_eq!(*b, budget);
            assert!(*spent >= budget && *spent < budget + 100, "{e:?}");
            assert!(*t > 2.0 && *t < 5.0, "{e:?}");
        }
        other => panic!("expected the budget's error, got {other:?}"),
    }
    let text = drillsim::error_chain(&e);
    assert!(
        text.contains("budget") && text.contains("evaluations"),
        "{text}"
    );
}
